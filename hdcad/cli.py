"""Command line of hdcad: parse, call, print.

Bad input ends with one line on stderr that names the key and the value, exit
status 2, and nothing written. A failure of the environment on valid input (a
missing solver, a CAD kernel, mesher or solver failure) ends with one line and
exit status 1. CAD and FEM modules are imported only by the commands that need
them, so `analyze` and `optimize` start fast.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

EXIT_BAD_INPUT = 2
EXIT_FAILURE = 1


class UsageError(Exception):
    """A command-line argument that cannot be used."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        raise UsageError(message)


def _positive(name, kind=float, upper=None):
    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected a {kind.__name__}") from None
        if not (value > 0 and math.isfinite(value)) or (upper is not None and value > upper):
            limit = f" and at most {upper}" if upper is not None else ""
            raise argparse.ArgumentTypeError(f"{name} = {text}: must be positive{limit}")
        return value

    return parse


def _number(name):
    def parse(text):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected a number") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{name} = {text}: expected a finite number")
        return value

    return parse


def _algorithm(text):
    from .model.design import ALGORITHMS

    if text not in ALGORITHMS:
        raise argparse.ArgumentTypeError(f"--algorithm = {text!r}: expected one of {', '.join(ALGORITHMS)}")
    return text


def _angle_list(text):
    values = []
    for item in text.split(","):
        try:
            value = float(item)
        except ValueError:
            raise argparse.ArgumentTypeError(f"--thetas = {text!r}: {item!r} is not a number") from None
        if not 0.0 <= value <= 90.0:
            raise argparse.ArgumentTypeError(f"--thetas = {text!r}: {item} is outside 0..90 deg")
        values.append(value)
    return values


def _command(sub, name: str, what: str, json_output: bool = True):
    """A subcommand that reads one design file (and prints JSON on request)."""
    p = sub.add_parser(name, help=what)
    p.add_argument("file", type=Path)
    if json_output:
        p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hdcad", description="Harmonic-drive meshing optimization and CAD.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    out = dict(type=Path, metavar="PATH")

    p = _command(sub, "analyze", "meshing analysis of one design")
    p.add_argument("--theta-step", type=_positive("--theta-step", upper=1.0), default=0.05, metavar="DEG")
    p.add_argument("--plot", **out, help="plot c(theta) and g(theta) into a PNG")

    p = _command(sub, "optimize", "optimization of the meshing parameters")
    p.add_argument("--algorithm", type=_algorithm, metavar="NAME", help="default (GA, then refinement) or seed (GA)")
    p.add_argument("--alpha", type=_number("--alpha"))
    p.add_argument("--beta", type=_number("--beta"))
    p.add_argument("--seed", type=int)
    p.add_argument("--population", type=_positive("--population", int))
    p.add_argument("--generations", type=_positive("--generations", int))
    p.add_argument("--local-starts", type=_positive("--local-starts", int), metavar="N", help="designs refined")
    p.add_argument("-o", "--output", **out, help="write the best design as a design file")
    p.add_argument("--cases", action="store_true", help="run the seed's five weight cases")
    p.add_argument("--robust", action="store_true", help="the robust optimum under the file's [tolerances]")
    p.add_argument("--scheduler", metavar="ADDRESS", help="with --robust: spread its sample evaluation over a cluster")
    p.add_argument("--pareto", **out, help="add a two-objective run and plot its front into a PNG")
    p.add_argument("--no-root-constraints", action="store_true", help="drop g6 and g7 (the seed's constraints only)")
    p.add_argument("--results", **out, help="with --cases: write the cases and the front as JSON (for hdcad report)")

    p = _command(sub, "tolerance", "manufacturing tolerances: Monte Carlo yield, quantiles, sensitivities")
    p.add_argument("--samples", type=_positive("--samples", int))
    p.add_argument("--seed", type=int)
    p.add_argument("--plot", **out, help="histograms and variance shares, a PNG")

    p = _command(sub, "build", "solids of the design: STEP, STL and DXF")
    p.add_argument("-o", "--output", **out, help="output folder (default exports/<design name>/)")
    p.add_argument("--format", default="step,stl", help="comma-separated: step, stl, dxf (default step,stl)")
    p.add_argument("--stl-tolerance", type=_positive("--stl-tolerance"), default=1e-3, metavar="MM")

    p = _command(sub, "check", "interference check on the tessellated solids against the analytic clearance")
    p.add_argument("--thetas", type=_angle_list, metavar="DEG,...", help="cam angles (default: one lobe's teeth)")
    p.add_argument("--wg-angle", type=_number("--wg-angle"), default=0.0, metavar="DEG", help="wave-generator angle")
    p.add_argument("--deflection", type=_positive("--deflection", upper=100.0), default=0.1, metavar="UM")
    p.add_argument("--plot", **out, help="analytic curves with the mesh points, a PNG")
    p.add_argument("--no-angular", action="store_true", help="leave out the angular backlash on the solids")

    p = _command(sub, "report", "self-contained HTML design review of one design", json_output=False)
    p.add_argument("-o", "--output", **out, help="output file (default exports/<design name>/report.html)")
    p.add_argument("--compare", type=Path, metavar="OTHER.toml", help="a second design drawn against this one")
    p.add_argument("--optimization", type=Path, metavar="CASES.json", help="from hdcad optimize --cases --results")
    p.add_argument("--fem", type=Path, action="append", metavar="SUMMARY.json", help="hdcad fem's, once per model")
    p.add_argument("--no-check", action="store_true", help="leave out the mesh interference check")
    p.add_argument("--no-solids", action="store_true", help="leave out the views of the solids")
    p.add_argument("--summary", **out, help="also write the same numbers as a Markdown summary")
    p.add_argument("--robust", type=Path, metavar="ROBUST.toml", help="a robust optimum beside this design")

    p = _command(sub, "sweep", "a product-line sweep: one optimization per point, on Dask distributed")
    p.add_argument("-o", "--output", **out, help="output folder (default exports/<sweep name>/)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing cluster, e.g. tcp://HOST:8786")
    p.add_argument("--workers", type=_positive("--workers", int), metavar="N", help="embedded cluster's workers")

    p = sub.add_parser("freecad", help="install or remove the FreeCAD workbench")
    p.add_argument("action", choices=("install", "uninstall"))
    p.add_argument("--mod-dir", type=Path, metavar="DIR", help="a FreeCAD Mod folder (default: the user's)")

    p = _command(sub, "fem", "finite-element stress of the flexspline (gmsh and CalculiX)")
    p.add_argument("--mesh-size", type=_positive("--mesh-size", upper=4.0), default=None, metavar="MM",
                   help="element size: at the tooth roots (default 0.025), with --torque at the teeth (default 0.2),"
                        " with --cup along the cup (default 2)")  # fmt: skip
    p.add_argument("--torque", type=_positive("--torque"), metavar="NM", help="the whole ring under this torque")
    p.add_argument("--cup", action="store_true", help="the 3D cup pressed onto the rigid bearing in contact")
    p.add_argument("--free-cylinder", action="store_true", help="with --cup: the rim alone (the ring-theory check)")
    p.add_argument("--smooth", action="store_true", help="the rim without teeth (the ring-theory case)")
    p.add_argument("-o", "--output", **out, help="folder of the deck and results (default exports/<design name>/fem*/)")
    p.add_argument("--convergence", action="store_true", help="also at twice and half the mesh size")
    p.add_argument("--compare", type=Path, metavar="OTHER.toml", help="the same model of a second design")
    return parser


def _drive(path: Path):
    from .drive import Drive

    return Drive.from_file(path)


def _output(path: Path | None, what: str, folder: bool = False) -> None:
    """Bad input before anything is made: a file where a folder is expected, or a folder where a file is."""
    if path is not None and path.exists() and path.is_dir() != folder:
        raise UsageError(f"{what} = {path}: is a {'file' if folder else 'folder'}")


def cmd_analyze(args) -> int:
    from .model.analysis import analyze, summary_text

    _output(args.plot, "--plot")
    drive = _drive(args.file)
    report = analyze(drive.design, args.theta_step)
    if args.plot is not None:
        from .plots import backlash_figure, save_atomic

        save_atomic(backlash_figure([(drive.name, report)], drive.criteria, drive.name), args.plot)
    print(json.dumps(report) if args.json else summary_text(drive.design, report))
    return 0


def cmd_optimize(args) -> int:
    from .model.design import write_design, write_text_atomic

    for path, what in ((args.output, "-o"), (args.pareto, "--pareto"), (args.results, "--results")):
        _output(path, what)
    if args.results is not None and not args.cases:
        raise UsageError(f"--results = {args.results}: needs --cases")
    design = _drive(args.file).design
    if args.no_root_constraints:
        design = replace(design, criteria=replace(design.criteria, root_constraints=False))
    run = dict(population=args.population, generations=args.generations, algorithm=args.algorithm,
               local_starts=args.local_starts)  # fmt: skip
    if args.scheduler is not None and not args.robust:
        raise UsageError("--scheduler: only with --robust")
    if args.robust:
        return _robust(args, design, run)
    if args.cases:
        from .model.optimum import weight_cases

        outcome = weight_cases(design, seed_number=args.seed, **run)
        if args.results is not None:
            write_text_atomic(args.results, json.dumps(outcome.results_json(), indent=1))
        print(json.dumps({"cases": outcome.cases_json(), "front": outcome.front_summary()}) if args.json
              else "\n".join(outcome.lines()))  # fmt: skip
        points = [(c.label, c.optimum.report["phi_a_deg"], c.optimum.report["w0_mm"]) for c in outcome.cases]
        front = outcome.front
    else:
        from .model.optimum import find_optimum

        best = find_optimum(design, alpha=args.alpha, beta=args.beta, seed=args.seed, **run)
        if args.output is not None:
            write_design(best.design, args.output)
        starts = design.optimizer.local_starts if args.local_starts is None else args.local_starts
        lines = best.lines(starts) + ([f"  written to {args.output}"] if args.output is not None else [])
        print(json.dumps(best.to_json()) if args.json else "\n".join(lines))
        points = [("optimum", best.report["phi_a_deg"], best.report["w0_mm"])]
        front = None
    if args.pareto is not None:
        from .model.optimize import pareto_front
        from .plots import pareto_figure, save_atomic

        if front is None:
            front = pareto_front(design, seed=args.seed, population=args.population, generations=args.generations)
        save_atomic(pareto_figure(front, points, title=f"{design.name}: Pareto front"), args.pareto)
        if not args.json:
            print(f"Pareto front: {len(front)} feasible non-dominated designs, plotted in {args.pareto}")
    return 0


def _robust(args, design, run) -> int:
    from contextlib import nullcontext

    from .model.design import write_design
    from .model.robust import robust_cases, robust_optimum

    if args.pareto is not None or args.results is not None:
        raise UsageError("--robust: leave out --pareto and --results")
    if args.scheduler is not None:
        from .sweep.cluster import ClusterEvaluator
        from .sweep.run import client_for

        engine = client_for(args.scheduler)
    else:
        engine = nullcontext()
    with engine as client:
        evaluator = ClusterEvaluator(client) if client is not None else None
        if args.cases:
            from .model.optimum import weight_cases

            outcome = robust_cases(design, weight_cases(design, seed_number=args.seed, **run), evaluator)
            print(json.dumps(outcome.to_json()) if args.json else "\n".join(outcome.lines()))
            return 0
        result = robust_optimum(design, args.alpha, args.beta, seed=args.seed, evaluator=evaluator, **run)
    if args.output is not None:
        write_design(result.design, args.output)
    print(json.dumps(result.to_json()) if args.json else "\n".join(result.lines()))
    return 0


def cmd_tolerance(args) -> int:
    _output(args.plot, "--plot")
    drive = _drive(args.file)
    from .model.tolerance import analyze_tolerances

    result = analyze_tolerances(drive.design, drive.design.tolerances, args.samples, args.seed)
    if args.plot is not None:
        from .plots import save_atomic, tolerance_figure

        save_atomic(tolerance_figure(result, drive.analysis), args.plot)
    print(json.dumps(result.to_json()) if args.json else "\n".join(result.lines()))
    return 0


def cmd_build(args) -> int:
    _output(args.output, "-o", folder=True)
    drive = _drive(args.file)
    from .cad.build import build

    formats = tuple(f.strip() for f in args.format.split(",") if f.strip())
    made = build(drive, args.output or Path("exports") / drive.name, formats, args.stl_tolerance)
    print(json.dumps(made.to_json()) if args.json else "\n".join(made.lines()))
    return 0


def cmd_check(args) -> int:
    """Exit status 0 when the solids do not overlap anywhere in the whole-ring check, 1 when they do."""
    _output(args.plot, "--plot")
    drive = _drive(args.file)
    drive.require_solids()
    from .cad.check import check, summary_text

    result = check(drive, args.thetas, args.wg_angle, args.deflection * 1e-3, angular=not args.no_angular)
    if args.plot is not None:
        from .plots import check_figure, save_atomic

        title = f"{drive.name}: mesh check (deflection {args.deflection:g} um)"
        save_atomic(check_figure(drive.analysis, drive.criteria, result, title), args.plot)
    print(json.dumps(result.to_json()) if args.json else f"hdcad check {drive.name}\n{summary_text(result, drive)}")
    return 1 if result.overlapping else 0


def cmd_sweep(args) -> int:
    _output(args.output, "-o", folder=True)
    if args.scheduler is not None and args.workers is not None:
        raise UsageError("--workers: the cluster at --scheduler has its own workers")
    from .sweep import load_sweep, run_sweep

    sweep = load_sweep(args.file)
    outcome = run_sweep(sweep, args.output or Path("exports") / sweep.name, args.scheduler, args.workers)
    print(json.dumps(outcome.to_json()) if args.json else "\n".join(outcome.lines()))
    return 0


def cmd_report(args) -> int:
    from .model.design import write_text_atomic

    if args.output is not None and (args.output.is_dir() or args.output.suffix.lower() not in (".html", ".htm")):
        raise UsageError(f"-o = {args.output}: expected an .html file")
    if args.summary is not None and (args.summary.is_dir() or args.summary.suffix.lower() != ".md"):
        raise UsageError(f"--summary = {args.summary}: expected a .md file")
    drive = _drive(args.file)
    compare = _drive(args.compare) if args.compare is not None else None
    robust = _drive(args.robust) if args.robust is not None else None
    from .report import build_pages, load_fem, load_optimization

    optimization = load_optimization(args.optimization) if args.optimization is not None else None
    fem = [load_fem(path) for path in args.fem or []]
    out = args.output or Path("exports") / drive.name / "report.html"
    html, markdown = build_pages(drive, compare, optimization, not args.no_check, not args.no_solids, fem, robust)
    write_text_atomic(out, html)
    if args.summary is not None:
        write_text_atomic(args.summary, markdown)
    print(f"report written to {out}" + (f", summary to {args.summary}" if args.summary is not None else ""))
    return 0


def cmd_fem(args) -> int:
    _output(args.output, "-o", folder=True)
    if args.json and (args.compare is not None or args.convergence):
        raise UsageError("--json: prints one design's result; leave out --compare and --convergence")
    drive = _drive(args.file)
    from .fem import ccx_command, run_study, study_for

    study = study_for(drive, args.mesh_size, torque=args.torque, cup=args.cup, free_cylinder=args.free_cylinder,
                      smooth=args.smooth, compare=args.compare is not None)  # fmt: skip
    other = _drive(args.compare) if args.compare is not None else None
    study.validate()  # the design can have this model: said before any folder is made
    ccx_command()
    folder = "fem-cylinder" if args.free_cylinder else study.folder
    run = run_study(study, args.output or Path("exports") / drive.name / folder, args.convergence, other)
    print(json.dumps(run.result.to_json()) if args.json else "\n".join(run.lines()))
    return 0


def cmd_freecad(args) -> int:
    from .freecad import InstallError, install, uninstall

    try:
        folder = install(args.mod_dir) if args.action == "install" else uninstall(args.mod_dir)
    except InstallError as err:
        raise UsageError(str(err)) from None
    if args.action == "install":
        print(f"hdcad workbench installed in {folder}: restart FreeCAD, then pick the hdcad workbench")
    else:
        print(f"hdcad workbench removed from {folder}" if folder else "hdcad workbench: not installed there")
    return 0


COMMANDS = {
    "analyze": cmd_analyze, "optimize": cmd_optimize, "tolerance": cmd_tolerance, "build": cmd_build,
    "check": cmd_check, "report": cmd_report, "sweep": cmd_sweep, "fem": cmd_fem, "freecad": cmd_freecad,
}  # fmt: skip


def main(argv=None) -> int:
    from .model.design import DesignError

    try:
        args = _parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except (UsageError, DesignError) as err:
        print(f"hdcad: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RuntimeError as err:  # a missing solver, or a CAD kernel, mesher or solver failure on valid input
        print(f"hdcad: error: {err}", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
