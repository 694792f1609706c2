"""Command line of hdcad: parse, call, print.

Bad input ends with one line on stderr that names the key and the value, exit
status 2, and nothing written. A failure of the environment on valid input (a
missing solver, a CAD kernel, mesher or solver failure) ends with one line and
exit status 1. CAD and FEM modules are imported only by the commands that need
them, so `analyze` and `optimize` start fast.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, replace
from pathlib import Path

from .arguments import UsageError, parser

EXIT_BAD_INPUT = 2
EXIT_FAILURE = 1


def _drive(path: Path, **criteria):
    """The drive of a design file (criteria: [criteria] keys set from the command line); with `[coning] law = "fe"`,
    its coning from the 3D cup, and with a [criteria] min_fatigue_safety, its roots' concentration from the rim
    model (each cached, or solved now)."""
    from .drive import Drive
    from .model.design import load_design, validate_design

    design = load_design(path)
    criteria = {k: v for k, v in criteria.items() if v is not None}
    if criteria:
        design = replace(design, criteria=replace(design.criteria, **criteria))
        validate_design(design)
    if design.coning.law == "fe":
        from .fem.coning import with_fe_coning

        design = with_fe_coning(design)
    if design.criteria.min_fatigue_safety > 0:
        from .fem.roots import with_root_factor

        design = with_root_factor(design)
    return Drive(design)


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
    if args.output is not None and args.cases:  # five weight cases have five optima: --results holds them
        raise UsageError(f"-o = {args.output}: one design; --cases writes its optima with --results")
    design = _drive(args.file, min_ratcheting_torque=args.min_ratcheting_torque,
                    min_fatigue_safety=args.min_fatigue_safety).design
    if args.no_root_constraints:
        design = replace(design, criteria=replace(design.criteria, root_constraints=False))
    run = dict(population=args.population, generations=args.generations, algorithm=args.algorithm,
               local_starts=args.local_starts, objective=args.objective)  # fmt: skip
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
        figures = [(c.label, c.figures(c.optimum.report)) for c in outcome.cases]
        points = [(label, f["phi_a_deg"], f["w0_mm"]) for label, f in figures]
        front = outcome.front
    else:
        from .model.optimum import find_optimum, modification_study, objective_phi_deg

        settings = dict(alpha=args.alpha, beta=args.beta, seed=args.seed, **run)
        best = find_optimum(design, **settings)
        settings.pop("objective")
        study = modification_study(design, best, **settings)
        if args.output is not None:
            write_design(best.design, args.output)
        starts = design.optimizer.local_starts if args.local_starts is None else args.local_starts
        lines = best.lines(starts) + ([f"  written to {args.output}"] if args.output is not None else [])
        lines += study.lines() if study is not None else []
        out = best.to_json() | ({"modifications": study.to_json()} if study is not None else {})
        print(json.dumps(out) if args.json else "\n".join(lines))
        points = [("optimum", objective_phi_deg(best.report), best.report["w0_mm"])]
        front = None
    if args.pareto is not None:
        from .model.optimize import pareto_front
        from .plots import pareto_figure, save_atomic

        if front is None:
            front = pareto_front(design, seed=args.seed, population=args.population, generations=args.generations,
                                 objective=args.objective)  # fmt: skip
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
    planar = _drive(args.planar) if args.planar is not None else None
    from .report import build_pages, load_datasheet, load_fem, load_optimization, load_stiffness

    optimization = load_optimization(args.optimization) if args.optimization is not None else None
    fem = [load_fem(path) for path in args.fem or []]
    stiffness = load_stiffness(args.stiffness) if args.stiffness is not None else None
    sheets = [load_datasheet(path) for path in args.datasheet or []]
    out = args.output or Path("exports") / drive.name / "report.html"
    html, markdown = build_pages(drive, compare, optimization, not args.no_check, not args.no_solids, fem, robust,
                                 planar, stiffness, sheets)  # fmt: skip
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


def cmd_stiffness(args) -> int:
    _output(args.output, "-o", folder=True)
    _output(args.plot, "--plot")
    drive = _drive(args.file)
    other = _drive(args.compare) if args.compare is not None else None
    from .fem import ccx_command
    from .fem.study import staged
    from .fem.windup import LEVELS, lines, windup

    levels = LEVELS if args.levels is None else args.levels
    for d in (drive, other):
        if d is not None:
            d.flexspline_outline  # a design that cannot be meshed is said before any folder is made
    ccx_command()
    out = args.output or Path("exports") / drive.name / "stiffness"

    def run(stage: Path):
        from .model.design import write_text_atomic

        mine = windup(drive, stage / "drive", args.peak, levels, args.friction, args.mesh_size or 0.2, not args.no_split)
        theirs = None
        if other is not None:
            theirs = windup(other, stage / "compare", args.peak, levels, args.friction, args.mesh_size or 0.2,
                            not args.no_split)  # fmt: skip
        summary = {"stiffness": mine.to_json()}
        if theirs is not None:
            summary["compare"] = {"name": other.name, **theirs.to_json(), **_stiffness_ratios(mine, theirs)}
        write_text_atomic(stage / "summary.json", json.dumps(summary, indent=1))
        return replace(mine, directory=stage), theirs, summary

    def staged_run(stage: Path):
        result = run(stage)
        return _Staged(result, stage)

    done = staged(staged_run, out)
    mine, theirs, summary = done.result
    if args.plot is not None:
        from .plots import save_atomic, windup_figure

        curves = [(drive.name, summary["stiffness"])] + ([(other.name, summary["compare"])] if theirs else [])
        save_atomic(windup_figure(curves), args.plot)
    if args.json:
        print(json.dumps(summary["stiffness"] if theirs is None else summary))
        return 0
    text = lines(mine, drive.name)
    if theirs is not None:
        text += [""] + lines(theirs, other.name) + [_ratio_line(drive.name, other.name, summary["compare"])]
    print("\n".join(text + [f"results in {out}/"]))
    return 0


def cmd_datasheet(args) -> int:
    _output(args.output, "-o", folder=True)
    drive = _drive(args.file)
    from . import datasheet
    from .fem.study import staged
    from .model.design import write_text_atomic

    stiffness = None
    if args.stiffness is not None:
        from .report import load_stiffness

        stiffness = load_stiffness(args.stiffness)
    if args.no_fe and args.fe_ratcheting:
        raise UsageError("--fe-ratcheting with --no-fe: the FE ratcheting run is an FE model, which --no-fe turns off")
    if not args.no_fe:
        from .fem import ccx_command, RimStudy

        RimStudy(drive, args.mesh_size).validate()  # the design can have the rim model: said before any folder
        ccx_command()
    out = args.output or Path("exports") / drive.name / "datasheet"

    def run(stage: Path):
        sheet = datasheet.build(drive, None if args.no_fe else stage, args.mesh_size, stiffness,
                                ratcheting_fe=args.fe_ratcheting)  # fmt: skip
        write_text_atomic(stage / "datasheet.json", json.dumps(sheet, indent=1))
        write_text_atomic(stage / "datasheet.md", datasheet.markdown(sheet))
        return _Staged(sheet, stage)

    sheet = staged(run, out).result
    if args.json:
        print(json.dumps(sheet))
        return 0
    print("\n".join(datasheet.lines(sheet) + [f"results in {out}/"]))
    return 0


@dataclass(frozen=True)
class _Staged:
    result: tuple
    directory: Path


def _stiffness_ratios(mine, theirs) -> dict:
    from .model import seed

    return {"stiffness_ratio": mine.secant_stiffness_rated / theirs.secant_stiffness_rated,
            "K3_ratio": mine.fit.K3 / theirs.fit.K3,
            "contact_share_at_rated": [theirs.rated_point.contact_share, mine.rated_point.contact_share],
            "seed_stiffness_ratio": seed.stiffness_ratio(), "seed_contact_share": list(seed.CONTACT_SHARE)}  # fmt: skip


def _ratio_line(mine: str, theirs: str, c: dict) -> str:
    a, b = c["contact_share_at_rated"]
    s0, s1 = c["seed_contact_share"]
    return (f"{mine} against {theirs}: secant stiffness at the rated torque x{c['stiffness_ratio']:.3f}, K3 x{c['K3_ratio']:.3f};"
            f" teeth in contact at the rated torque {100 * a:.0f} % -> {100 * b:.0f} %. The seed's FEM: stiffness"
            f" x{c['seed_stiffness_ratio']:.3f}, contact share {100 * s0:.0f} % -> {100 * s1:.0f} %")  # fmt: skip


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
    "check": cmd_check, "report": cmd_report, "sweep": cmd_sweep, "fem": cmd_fem, "stiffness": cmd_stiffness,
    "datasheet": cmd_datasheet, "freecad": cmd_freecad,
}  # fmt: skip


def main(argv=None) -> int:
    from .model.design import DesignError

    try:
        args = parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except (UsageError, DesignError) as err:
        print(f"hdcad: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RuntimeError as err:  # a missing solver, or a CAD kernel, mesher or solver failure on valid input
        print(f"hdcad: error: {err}", file=sys.stderr)
        return EXIT_FAILURE
    except OSError as err:  # a full disk, an output folder that cannot be written
        where = f"{err.filename}: " if err.filename else ""
        print(f"hdcad: error: {where}{err.strerror or err}", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
