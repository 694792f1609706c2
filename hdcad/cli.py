"""Command line of hdcad.

Bad input ends with one line on stderr that names the key and the value, exit
status 2, and nothing written. CAD modules are imported only by the commands
that need them, so `analyze` and `optimize` start fast.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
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


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hdcad", description="Harmonic-drive meshing optimization and CAD.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("analyze", help="meshing analysis of one design")
    p.add_argument("file", type=Path)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--theta-step", type=_positive("--theta-step", upper=1.0), default=0.05, metavar="DEG",
                   help="cam-angle grid step (default 0.05)")  # fmt: skip
    p.add_argument("--plot", type=Path, metavar="PNG", help="plot c(theta) and g(theta)")

    p = sub.add_parser("optimize", help="optimization of the meshing parameters")
    p.add_argument("file", type=Path)
    p.add_argument("--algorithm", type=_algorithm, metavar="NAME",
                   help="default (the GA, then a local refinement of its best designs) or seed (the GA alone)")  # fmt: skip
    p.add_argument("--local-starts", type=_positive("--local-starts", int), metavar="N",
                   help="distinct designs of the GA's last population the default algorithm refines")  # fmt: skip
    p.add_argument("--alpha", type=_number("--alpha"))
    p.add_argument("--beta", type=_number("--beta"))
    p.add_argument("--seed", type=int)
    p.add_argument("--population", type=_positive("--population", int))
    p.add_argument("--generations", type=_positive("--generations", int))
    p.add_argument("--json", action="store_true")
    p.add_argument("-o", "--output", type=Path, metavar="BEST.toml", help="write the best design as a design file")
    p.add_argument("--cases", action="store_true", help="run the seed's five weight cases")
    p.add_argument("--pareto", type=Path, metavar="PNG", help="add a two-objective run and plot its front")
    p.add_argument("--no-root-constraints", action="store_true", help="drop g6 and g7 (the seed's constraints only)")
    p.add_argument("--results", type=Path, metavar="CASES.json",
                   help="with --cases: write the cases and the Pareto front as JSON (for hdcad report)")  # fmt: skip
    p = sub.add_parser("build", help="solids of the design: STEP, STL and DXF")
    p.add_argument("file", type=Path)
    p.add_argument("-o", "--output", type=Path, metavar="DIR", help="output folder (default exports/<design name>/)")
    p.add_argument("--format", default="step,stl", help="comma-separated: step, stl, dxf (default step,stl)")
    p.add_argument("--stl-tolerance", type=_positive("--stl-tolerance"), default=1e-3, metavar="MM",
                   help="STL chordal deflection (default 0.001)")  # fmt: skip
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("check", help="interference check on the tessellated solids against the analytic clearance")
    p.add_argument("file", type=Path)
    p.add_argument("--thetas", type=_angle_list, metavar="DEG,DEG,...",
                   help="cam angles to compare (default: every FS tooth of one lobe)")  # fmt: skip
    p.add_argument("--wg-angle", type=_number("--wg-angle"), default=0.0, metavar="DEG",
                   help="wave-generator angle of the tooth placement and whole-ring check (default 0)")  # fmt: skip
    p.add_argument("--deflection", type=_positive("--deflection", upper=100.0), default=0.1, metavar="UM",
                   help="linear deflection of the tessellation, um (default 0.1)")  # fmt: skip
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", type=Path, metavar="PNG", help="analytic curves with the mesh points")

    p = sub.add_parser("report", help="self-contained HTML design review of one design")
    p.add_argument("file", type=Path)
    p.add_argument("-o", "--output", type=Path, metavar="report.html",
                   help="output file (default exports/<design name>/report.html)")  # fmt: skip
    p.add_argument("--compare", type=Path, metavar="OTHER.toml", help="a second design drawn against this one")
    p.add_argument("--optimization", type=Path, metavar="CASES.json",
                   help="weight cases and Pareto front from hdcad optimize --cases --results")  # fmt: skip
    p.add_argument("--fem", type=Path, action="append", metavar="SUMMARY.json",
                   help="FEM results from hdcad fem (its summary.json); once per model (deformation, --torque, --cup)")  # fmt: skip
    p.add_argument("--no-check", action="store_true", help="leave out the mesh interference check")
    p.add_argument("--no-solids", action="store_true", help="leave out the views of the solids")

    p = sub.add_parser("fem", help="finite-element stress of the flexspline rim (gmsh and CalculiX)")
    p.add_argument("file", type=Path)
    p.add_argument("--json", action="store_true")
    p.add_argument("--mesh-size", type=_positive("--mesh-size", upper=4.0), default=None, metavar="MM",
                   help="element size at the tooth roots (default 0.025; with --torque, at the teeth, default 0.1;"
                        " with --cup, along the cup, default 1)")  # fmt: skip
    p.add_argument("--torque", type=_positive("--torque"), metavar="NM",
                   help="output torque: the whole ring in contact with the circular spline (stiffness, teeth in contact)")  # fmt: skip
    p.add_argument("-o", "--output", type=Path, metavar="DIR",
                   help="folder for the CalculiX deck and results (default exports/<design name>/fem/)")  # fmt: skip
    p.add_argument("--cup", action="store_true",
                   help="the 3D cup (smooth rim, wall, diaphragm, hub) pressed onto the rigid bearing in contact")  # fmt: skip
    p.add_argument("--free-cylinder", action="store_true",
                   help="with --cup: the rim alone, a free cylinder on the bearing (the check against ring theory)")  # fmt: skip
    p.add_argument("--smooth", action="store_true", help="the rim without teeth (the ring-theory case)")
    p.add_argument("--convergence", action="store_true", help="also at twice and half the mesh size")
    p.add_argument("--compare", type=Path, metavar="OTHER.toml",
                   help="the same FEM of a second design and the stress ratio next to the seed's")  # fmt: skip
    return parser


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
        if not (0.0 <= value <= 90.0):
            raise argparse.ArgumentTypeError(f"--thetas = {text!r}: {item} is outside 0..90 deg")
        values.append(value)
    return values


def _load(path: Path):
    from .model.design import load_design

    return load_design(path)


def _require_solids(design) -> None:
    """A clear one-line error before any CAD call when an outline is pointed or fused."""
    from .model.outline import circular_spline_outline, flexspline_outline

    flexspline_outline(design)
    circular_spline_outline(design)


def _check_output(path: Path | None, what: str):
    if path is not None and path.exists() and path.is_dir():
        raise UsageError(f"{what} = {path}: is a folder")


# --------------------------------------------------------------------------- analyze


def cmd_analyze(args) -> int:
    from .model.analysis import analyze, summary_text

    _check_output(args.plot, "--plot")
    design = _load(args.file)
    report = analyze(design, args.theta_step)
    if args.plot is not None:
        from .plots import backlash_figure, save_atomic

        save_atomic(backlash_figure([(design.name, report)], design.criteria, f"{design.name}"), args.plot)
    if args.json:
        print(json.dumps(report))
    else:
        print(summary_text(design, report))
    return 0


# --------------------------------------------------------------------------- optimize


def _optimum_json(design, result, report, binding) -> dict:
    from .model.design import VARIABLES

    out = {
        "best": {name: getattr(result.mesh, name) for name in VARIABLES},
        "phi_a_deg": report["phi_a_deg"],
        "w0_mm": report["w0_mm"],
        "F": report["objective"]["F"],
        "feasible": report["feasible"],
        "algorithm": result.algorithm,
        "active_constraints": binding.active,
        "at_bounds": binding.at_bounds,
        "bound_gain": binding.bound_gain,
        "binding_bounds": binding.binding_bounds,
        "evaluations": result.evaluations,
        "seconds": result.seconds,
    }
    if result.ga_F is not None:
        out["ga"] = {"F": result.ga_F, "feasible": result.ga_feasible,
                     "best": {name: getattr(result.ga_mesh, name) for name in VARIABLES}}  # fmt: skip
    return out


def _binding_lines(design, result, binding) -> list[str]:
    """What holds the optimum: active constraints, variables on bounds, and the bounds worth widening."""
    from .model.analysis import CONSTRAINT_MEANING

    lines = ["  active constraints (margin under 1 % of the limit): "
             + (", ".join(f"{g} ({CONSTRAINT_MEANING[g]})" for g in binding.active) or "none")]  # fmt: skip
    for name, side in binding.at_bounds.items():
        low, high = design.optimizer.bounds[name]
        value = getattr(result.mesh, name)
        gain = binding.bound_gain[name]
        text = f"  {name} = {value:.4f} on its {side} bound ({low:g} .. {high:g})"
        if name in binding.binding_bounds:
            target = f"{'above ' + format(high, 'g') if side == 'upper' else 'below ' + format(low, 'g')}"
            text += (f": it binds, F would rise by about {gain:.3g} per unit of {name}; widen optimizer.bounds.{name}"
                     f" {target} to gain more")  # fmt: skip
        else:
            text += ": F does not depend on it here (no gain from widening)"
        lines.append(text)
    return lines


def cmd_optimize(args) -> int:
    from .model.analysis import analyze
    from .model.design import write_design
    from .model.optimize import SEED_CASES, SEED_INITIAL, optimize, pareto_front, weight_cases, with_mesh
    from .model.refine import binding

    _check_output(args.output, "-o")
    _check_output(args.pareto, "--pareto")
    _check_output(args.results, "--results")
    if args.results is not None and not args.cases:
        raise UsageError(f"--results = {args.results}: needs --cases")
    design = _load(args.file)
    if args.no_root_constraints:
        design = replace(design, criteria=replace(design.criteria, root_constraints=False))
    run = dict(seed=args.seed, population=args.population, generations=args.generations)
    choice = dict(algorithm=args.algorithm, local_starts=args.local_starts)

    if not args.cases:
        result = optimize(design, alpha=args.alpha, beta=args.beta, **run, **choice)
        best = with_mesh(design, result)
        report = analyze(best)
        bind = binding(design, result.mesh.vector(), result.alpha, result.beta)
        if args.output is not None:
            write_design(best, args.output)
        if args.json:
            print(json.dumps(_optimum_json(design, result, report, bind)))
        else:
            m = result.mesh
            print(f"hdcad optimize {design.name}: algorithm {result.algorithm}, alpha = {result.alpha}, "
                  f"beta = {result.beta}, {result.evaluations} evaluations in {result.seconds:.1f} s")  # fmt: skip
            if result.ga_F is not None:
                starts = design.optimizer.local_starts if args.local_starts is None else args.local_starts
                print(f"  the GA alone: F = {result.ga_F:.4f}; refined from its {starts} best distinct designs")
            print(f"  best x1={m.x1:.4f} x2={m.x2:.4f} h1={m.h1:.4f} h2={m.h2:.4f} w={m.w:.4f} c={m.c:.4f}")
            print(f"  Phi_a = {report['phi_a_deg']:.3f} deg, w0 = {report['w0_mm']:.4f} mm, "
                  f"F = {report['objective']['F']:.4f}, feasible: {'yes' if report['feasible'] else 'no'}")  # fmt: skip
            print("\n".join(_binding_lines(design, result, bind)))
            if args.output is not None:
                print(f"  written to {args.output}")
        if args.pareto is not None:
            front = pareto_front(design, **run)
            _plot_pareto(design, args, front, [("optimum", report["phi_a_deg"], report["w0_mm"])], SEED_CASES,
                         SEED_INITIAL)  # fmt: skip
        return 0

    outcome = weight_cases(design, **run, **choice)
    rows = []
    for case in outcome.cases:
        report = analyze(with_mesh(design, case.result))
        ga = None
        if case.result.ga_mesh is not None:
            ga = analyze(with_mesh(design, replace(case.result, mesh=case.result.ga_mesh)))
        front_report = None
        if case.front is not None:
            from .model.design import Mesh

            front_report = analyze(design.with_mesh(Mesh.from_vector(case.front[:6])))
        bind = binding(design, case.result.mesh.vector(), case.alpha, case.beta)
        rows.append((case, report, ga, front_report, bind))
    seed_figures = {label: (phi, w0, stress) for label, _, _, phi, w0, stress in SEED_CASES}
    constraint_set = "g1..g7" if design.criteria.root_constraints else "g1..g5"

    def figures(r, alpha, beta):
        if r is None:
            return None
        return {"phi_a_deg": r["phi_a_deg"], "w0_mm": r["w0_mm"], "feasible": r["feasible"],
                "F": alpha * r["phi_a_deg"] - beta * r["w0_mm"]}  # fmt: skip

    cases_json = []
    for case, report, ga, fr, bind in rows:
        sp, sw, ss = seed_figures.get(case.label, (None, None, None))
        cases_json.append({
            "case": case.label, "alpha": case.alpha, "beta": case.beta,
            **_optimum_json(design, case.result, report, bind),
            "stress_ring_mpa": report["stress_ring_mpa"],
            "front_seeded": case.result.front_seeded,
            "ga": figures(ga, case.alpha, case.beta),
            "front": figures(fr, case.alpha, case.beta),
            "seed": {"phi_a_deg": sp, "w0_mm": sw, "fem_stress_mpa": ss},
        })  # fmt: skip
    front_info = {"size": int(len(outcome.front)), "largest_gap_deg": outcome.largest_gap_deg}
    if args.results is not None:
        from .model.design import write_text_atomic

        write_text_atomic(args.results, json.dumps({
            "design": design.name,
            "constraints": constraint_set,
            "algorithm": rows[0][0].result.algorithm,
            "cases": cases_json,
            "front": [{"phi_a_deg": float(row[6]), "w0_mm": float(row[7])} for row in outcome.front],
            "front_summary": front_info,
            "seed_initial": {"phi_a_deg": SEED_INITIAL[3], "w0_mm": SEED_INITIAL[4], "fem_stress_mpa": SEED_INITIAL[5]},
        }, indent=1))  # fmt: skip
    if args.json:
        print(json.dumps({"cases": cases_json, "front": front_info}))
    else:
        print(_cases_table(design, rows, constraint_set, outcome, seed_figures))
    if args.pareto is not None:
        cases = [(case.label, report["phi_a_deg"], report["w0_mm"]) for case, report, *_ in rows]
        _plot_pareto(design, args, outcome.front, cases, SEED_CASES, SEED_INITIAL)
    return 0


def _cases_table(design, rows, constraint_set, outcome, seed_figures) -> str:
    from .model.analysis import analyze
    from .model.optimize import SEED_INITIAL

    algorithm = rows[0][0].result.algorithm
    dash = f"{'-':>8} {'-':>7} {'-':>7}"

    def trio(r, alpha, beta):
        if r is None:
            return dash
        return f"{r['phi_a_deg']:>8.3f} {r['w0_mm']:>7.4f} {alpha * r['phi_a_deg'] - beta * r['w0_mm']:>7.3f}"

    lines = [
        f"Weight cases of the seed, this model under {constraint_set}; the seed's figures from its own model",
        f"opt: the {algorithm} algorithm ({'the GA, then a local refinement of its best distinct designs' if algorithm == 'default' else 'the GA alone'});"
        " GA: the GA alone (the seed's algorithm, the same run); front: the best design of the two-objective front for the case",
        f"{'case':<5} {'alpha':>5} {'beta':>5} | {'opt Phi_a':>9} {'w0 mm':>7} {'F':>7} {'feas':>4} {'ring MPa':>8} | "
        f"{'GA Phi_a':>8} {'w0 mm':>7} {'F':>7} | {'fr Phi_a':>8} {'w0 mm':>7} {'F':>7} | {'seed Phi_a':>10} "
        f"{'seed w0':>7} {'seed FEM':>8} | opt x1 x2 h1 h2 w c",
    ]  # fmt: skip
    for case, report, ga, fr, _ in rows:
        m = case.result.mesh
        sp, sw, ss = seed_figures.get(case.label, (None, None, None))
        seed = f"{sp:>10.2f} {sw:>7.3f} {ss:>8.1f}" if sp is not None else f"{'-':>10} {'-':>7} {'-':>8}"
        mark = "*" if case.result.front_seeded else " "
        lines.append(
            f"{case.label:<5} {case.alpha:>5.1f} {case.beta:>5.1f} | {report['phi_a_deg']:>9.3f} {report['w0_mm']:>7.4f} "
            f"{report['objective']['F']:>7.3f}{mark}"
            f"{'yes' if report['feasible'] else 'no':>4} {report['stress_ring_mpa']:>8.2f} | {trio(ga, case.alpha, case.beta)} | "
            f"{trio(fr, case.alpha, case.beta)} | {seed} | {m.x1:.4f} {m.x2:.4f} {m.h1:.4f} {m.h2:.4f} {m.w:.4f} {m.c:.4f}"
        )  # fmt: skip
    _, _, _, sp, sw, ss = SEED_INITIAL
    initial = analyze(design)
    lines.append(
        f"{'init':<5} {'':>5} {'':>5} | {initial['phi_a_deg']:>9.3f} {initial['w0_mm']:>7.4f} {'':>7} "
        f"{'yes' if initial['feasible'] else 'no':>4} {initial['stress_ring_mpa']:>8.2f} | {'':>24} | {'':>24} | "
        f"{sp:>10.2f} {sw:>7.3f} {ss:>8.1f} | (the design file's own mesh)"
    )  # fmt: skip
    if any(case.result.front_seeded for case, *_ in rows):
        lines.append("* refined from the front's design, which was better than the optimizer's own")
    front = outcome.front
    if len(front):
        lines.append(f"front: {len(front)} feasible non-dominated designs, Phi_a {front[:, 6].min():.3f} to "
                     f"{front[:, 6].max():.3f} deg, w0 {front[:, 7].min():.4f} to {front[:, 7].max():.4f} mm; largest gap"
                     f" in Phi_a between neighbours {outcome.largest_gap_deg:.3f} deg")  # fmt: skip
    else:
        lines.append("front: no feasible design")
    for case, _, _, _, bind in rows:
        held = ", ".join(bind.active) or "no constraint"
        bounds = ", ".join(f"{name} ({side}{', binds' if name in bind.binding_bounds else ''})"
                           for name, side in bind.at_bounds.items()) or "none"  # fmt: skip
        lines.append(f"case {case.label}: active {held}; on bounds: {bounds}")
    return "\n".join(lines)


def _plot_pareto(design, args, front, cases, seed_cases, seed_initial):
    from .plots import pareto_figure, save_atomic

    seed_points = [(label, phi, w0) for label, _, _, phi, w0, _ in seed_cases]
    seed_points.append((seed_initial[0], seed_initial[3], seed_initial[4]))
    save_atomic(pareto_figure(front, cases, seed_points, f"{design.name}: Pareto front"), args.pareto)
    if not args.json:
        print(f"Pareto front: {len(front)} feasible non-dominated designs, plotted in {args.pareto}")


def cmd_build(args) -> int:
    formats = tuple(f.strip() for f in args.format.split(",") if f.strip())
    if args.output is not None and args.output.exists() and not args.output.is_dir():
        raise UsageError(f"-o = {args.output}: is a file, expected a folder")
    design = _load(args.file)
    _require_solids(design)
    from .cad.build import FORMATS, build_set, export_set

    for fmt in formats:
        if fmt not in FORMATS:
            raise UsageError(f"--format = {args.format}: unknown format {fmt!r} (expected {', '.join(FORMATS)})")
    from .cad.parts import cad_sizes

    cad_sizes(design)
    out_dir = args.output if args.output is not None else Path("exports") / design.name
    start = time.perf_counter()
    drive = build_set(design)
    files = export_set(drive, out_dir, formats, args.stl_tolerance)
    seconds = time.perf_counter() - start
    parts = {
        "flexspline": drive.flexspline,
        "circular_spline": drive.circular_spline,
        "wave_generator": drive.wave_generator,
    }
    info = {
        "files": [str(f) for f in files],
        "seconds": seconds,
        "parts": {name: {"volume_mm3": p.volume, "valid": p.is_valid} for name, p in parts.items()},
        "flank_deviation_um": max(drive.flexspline.flank_deviation, drive.circular_spline.flank_deviation) * 1e3,
    }
    if args.json:
        print(json.dumps(info))
    else:
        print(f"hdcad build {design.name}: {len(files)} files in {out_dir} ({seconds:.1f} s)")
        for name, p in info["parts"].items():
            print(f"  {name}: volume {p['volume_mm3']:.3f} mm^3, valid: {'yes' if p['valid'] else 'NO'}")
        print(f"  largest flank deviation from the involute: {info['flank_deviation_um']:.4f} um")
    return 0


# --------------------------------------------------------------------------- check


def cmd_check(args) -> int:
    """Exit status 0 when the solids do not overlap anywhere in the whole-ring check, 1 when they do."""
    _check_output(args.plot, "--plot")
    design = _load(args.file)
    _require_solids(design)
    from .cad.check import check, summary_text

    result = check(design, args.thetas, args.wg_angle, args.deflection * 1e-3)
    if args.plot is not None:
        from .model.analysis import analyze
        from .plots import check_figure, save_atomic

        title = f"{design.name}: mesh check (deflection {args.deflection:g} um)"
        fig = check_figure(analyze(design), design.criteria, result.theta_deg, result.mesh_um, title)
        save_atomic(fig, args.plot)
    if args.json:
        print(json.dumps(result.to_json()))
    else:
        print(f"hdcad check {design.name}")
        print(summary_text(result, design))
    return 1 if result.overlapping else 0


# --------------------------------------------------------------------------- report


def cmd_report(args) -> int:
    from .model.design import write_text_atomic

    if args.output is not None and (args.output.is_dir() or args.output.suffix.lower() not in (".html", ".htm")):
        raise UsageError(f"-o = {args.output}: expected an .html file")
    design = _load(args.file)
    compare = _load(args.compare) if args.compare is not None else None
    from .report import build_report, load_fem, load_optimization

    optimization = load_optimization(args.optimization) if args.optimization is not None else None
    fem = [load_fem(path) for path in args.fem or []]
    out = args.output if args.output is not None else Path("exports") / design.name / "report.html"
    html = build_report(design, compare, optimization, check=not args.no_check, solids=not args.no_solids, fem=fem)
    write_text_atomic(out, html)
    print(f"report written to {out}")
    return 0


# --------------------------------------------------------------------------- fem

#: The seed's FEM maximum flexspline stress, initial and optimized (MPa).
SEED_FEM_STRESS = (457.7, 313.5)


def cmd_fem(args) -> int:
    if args.cup and args.torque is not None:
        raise UsageError(f"--torque = {args.torque}: the 3D cup carries no torque (its rim has no teeth); leave out --cup")
    if args.cup and args.smooth:
        raise UsageError("--smooth: the 3D cup's rim is always smooth; leave out --smooth")
    if args.free_cylinder and not args.cup:
        raise UsageError("--free-cylinder: a variant of the 3D cup; give --cup too")
    if args.free_cylinder and args.compare is not None:
        raise UsageError(f"--compare = {args.compare}: the free cylinder is a check, not a design's cup; leave out one")
    if not args.cup and args.mesh_size is not None and args.mesh_size > 1.0:
        raise UsageError(f"--mesh-size = {args.mesh_size:g}: must be at most 1 for the 2D models")
    if args.torque is not None and args.smooth:
        raise UsageError(f"--torque = {args.torque}: a smooth rim has no teeth to carry it; leave out --smooth")
    if args.output is not None and args.output.exists() and not args.output.is_dir():
        raise UsageError(f"-o = {args.output}: is a file, expected a folder")
    if args.json and (args.compare is not None or args.convergence):
        raise UsageError("--json: prints one design's result; leave out --compare and --convergence")
    design = _load(args.file)
    other = _load(args.compare) if args.compare is not None else None
    from .fem import MESH_SIZE_MM, ccx_command, run_fem_staged
    from .model.design import DesignError
    from .model.outline import flexspline_outline

    ccx_command()
    if args.cup:
        return _fem_cup(args, design, other)
    if args.torque is not None:
        return _fem_torque(args, design, other)
    if args.mesh_size is None:
        args.mesh_size = MESH_SIZE_MM
    teeth = not args.smooth
    if teeth:
        flexspline_outline(design)  # fused roots have no outline to mesh: say so before any folder is made
    out_dir = args.output if args.output is not None else Path("exports") / design.name / "fem"
    result = run_fem_staged(design, out_dir, args.mesh_size, teeth)
    summary = {"design": design.name, "model": "2D plane strain, bore displaced by the rigid cam, NLGEOM",
               "result": {**result.to_json(), "teeth": teeth, "mesh_size_mm": args.mesh_size,
                          "max_hoop_mpa": result.max_hoop_mpa}}  # fmt: skip
    if args.json:
        print(json.dumps(result.to_json()))
        _write_summary(out_dir, summary)
        return 0
    print(f"hdcad fem {design.name}: {'toothed' if teeth else 'smooth'} rim, 2D plane strain, "
          f"bore displaced by the rigid cam (neutral-curve kinematics), NLGEOM")  # fmt: skip
    print(_fem_line(result))
    print(f"  deck and results in {out_dir}/")
    if args.convergence:
        print("mesh convergence (max von Mises at three element sizes):")
        runs = [result]
        for size in (2 * args.mesh_size, args.mesh_size / 2):
            runs.append(run_fem_staged(design, out_dir / f"h{size:g}", size, teeth))
            print(_fem_line(runs[-1]))
        summary["convergence"] = [
            {"mesh_size_mm": r.mesh_size_mm, "elements": r.elements, "max_von_mises_mpa": r.max_von_mises_mpa}
            for r in sorted(runs, key=lambda r: -r.mesh_size_mm)
        ]
    if other is not None:
        both_teeth = teeth
        try:
            flexspline_outline(other)
        except DesignError as err:
            both_teeth = False
            print(f"{other.name} has no toothed outline ({err}); both compared as smooth rims")
        mine = result if both_teeth == teeth else run_fem_staged(design, out_dir / "smooth", args.mesh_size, False)
        theirs = run_fem_staged(other, out_dir / other.name, args.mesh_size, both_teeth)
        if mine is not result:
            print(_fem_line(mine))
        print(_fem_line(theirs))
        ratios = _stress_ratio(design, other, mine, theirs, "toothed rims" if both_teeth else "smooth rims")
        summary["compare"] = {"design": other.name, "teeth": both_teeth, "max_von_mises_mpa": theirs.max_von_mises_mpa,
                              **ratios}  # fmt: skip
    _write_summary(out_dir, summary)
    return 0


def _stress_ratio(design, other, mine, theirs, what: str) -> dict:
    """Print the stress ratio of two FE results next to ring theory's and the seed's; the summary's fields."""
    ratio = mine.max_von_mises_mpa / theirs.max_von_mises_mpa
    ring = mine.ring_theory_mpa / theirs.ring_theory_mpa
    seed = SEED_FEM_STRESS[1] / SEED_FEM_STRESS[0]
    print(f"stress ratio {design.name} / {other.name}: {ratio:.3f} ({what}; ring theory {ring:.3f});"
          f" the seed's FEM: {SEED_FEM_STRESS[1]} / {SEED_FEM_STRESS[0]} MPa = {seed:.3f}")  # fmt: skip
    return {"ours_max_von_mises_mpa": mine.max_von_mises_mpa, "ratio": ratio, "ring_theory_ratio": ring,
            "seed_ratio": seed, "seed_mpa": list(SEED_FEM_STRESS)}  # fmt: skip


#: The seed's FEM torsional stiffness, initial and optimized (Nm/rad).
SEED_STIFFNESS = (3.58e4, 3.34e4)


def _fem_torque(args, design, other) -> int:
    """hdcad fem --torque: the loaded whole-ring model (hdcad.fem.torque)."""
    from .fem.torque import TORQUE_MESH_SIZE_MM, run_torque_staged
    from .model.design import DesignError
    from .model.outline import flexspline_outline

    size = TORQUE_MESH_SIZE_MM if args.mesh_size is None else args.mesh_size
    flexspline_outline(design)  # fused roots have no outline to mesh: say so before any folder is made
    out_dir = args.output if args.output is not None else Path("exports") / design.name / "fem-torque"
    result = run_torque_staged(design, out_dir, args.torque, size)
    summary = {"design": design.name, "model": TORQUE_MODEL, "torque": result.summary()}
    if args.json:
        print(json.dumps(result.to_json()))
        _write_summary(out_dir, summary)
        return 0
    print(f"hdcad fem {design.name} --torque {args.torque:g}: {TORQUE_MODEL}")
    print(_torque_lines(result, design))
    print(f"  deck and results in {out_dir}/")
    if args.convergence:
        print("mesh convergence (element size at the teeth):")
        runs = [result]
        for h in (2 * size, size / 2):
            runs.append(run_torque_staged(design, out_dir / f"h{h:g}", args.torque, h))
        runs.sort(key=lambda r: -r.mesh_size_mm)
        for r in runs:
            print(f"  h = {r.mesh_size_mm:g} mm, {r.elements} elements: stiffness {r.torsional_stiffness_nm_per_rad:.4g} Nm/rad,"
                  f" {r.teeth_in_contact} teeth in contact, max von Mises {r.max_von_mises_mpa:.1f} MPa ({r.location}),"
                  f" contact pressure {r.max_contact_pressure_mpa:.0f} MPa; {r.seconds:.0f} s")  # fmt: skip
        summary["convergence"] = [r.summary() for r in runs]
    if other is not None:
        try:
            flexspline_outline(other)
        except DesignError as err:
            print(f"{other.name} has no toothed outline ({err}): no loaded model to compare")
            summary["compare"] = {"design": other.name, "missing": str(err)}
        else:
            theirs = run_torque_staged(other, out_dir / other.name, args.torque, size)
            print(f"{other.name}:")
            print(_torque_lines(theirs, other))
            ratio = result.torsional_stiffness_nm_per_rad / theirs.torsional_stiffness_nm_per_rad
            seed = SEED_STIFFNESS[1] / SEED_STIFFNESS[0]
            print(f"stiffness ratio {design.name} / {other.name}: {ratio:.3f}; the seed's FEM: "
                  f"{SEED_STIFFNESS[1]:.3g} / {SEED_STIFFNESS[0]:.3g} Nm/rad = {seed:.3f}")  # fmt: skip
            summary["compare"] = {"design": other.name, **theirs.summary(), "stiffness_ratio": ratio, "seed_ratio": seed}
    _write_summary(out_dir, summary)
    return 0


def _fem_cup(args, design, other) -> int:
    """hdcad fem --cup: the 3D cup on the rigid bearing (hdcad.fem.cup)."""
    from .fem.cup import CUP_MESH_SIZE_MM, cup_model, run_cup_staged

    size = CUP_MESH_SIZE_MM if args.mesh_size is None else args.mesh_size
    free = args.free_cylinder
    from .model.sizes import cad_sizes

    model = cup_model(cad_sizes(design).bearing_edge_radius, free)
    folder = "fem-cylinder" if free else "fem-cup"
    out_dir = args.output if args.output is not None else Path("exports") / design.name / folder
    result = run_cup_staged(design, out_dir, size, free)
    summary = {"design": design.name, "model": model, "cup": result.summary()}
    if args.json:
        print(json.dumps(result.to_json()))
        _write_summary(out_dir, summary)
        return 0
    print(f"hdcad fem {design.name} --cup: {model}")
    print(_cup_lines(result))
    print(f"  deck and results in {out_dir}/")
    if args.convergence:
        print("mesh convergence (element size along the cup; 1/8 of it at the bearing's edges):")
        runs = [result]
        for h in (2 * size, size / 2):
            runs.append(run_cup_staged(design, out_dir / f"h{h:g}", h, free))
        runs.sort(key=lambda r: -r.mesh_size_mm)
        for r in runs:
            print(f"  h = {r.mesh_size_mm:g} mm, {r.elements} elements: max von Mises {r.max_von_mises_mpa:.1f} MPa"
                  f" ({r.location}), rim hoop {r.rim_hoop_mpa:.1f} MPa, open-end hoop {r.mid_hoop_mpa:.1f} MPa; {r.seconds:.0f} s")  # fmt: skip
        summary["convergence"] = [r.summary() for r in runs]
    if other is not None:
        theirs = run_cup_staged(other, out_dir / other.name, size)
        print(f"{other.name}:")
        print(_cup_lines(theirs))
        ratios = _stress_ratio(design, other, result, theirs, "3D cups, smooth rims")
        summary["compare"] = {"design": other.name, **theirs.summary(), **ratios}
    _write_summary(out_dir, summary)
    return 0


def _cup_lines(r) -> str:
    rr, zz = r.location_rz
    end, edge = r.major_radial_mm
    return "\n".join([
        f"  h = {r.mesh_size_mm:g} mm, {r.elements} elements, {r.seconds:.0f} s",
        f"  max von Mises {r.max_von_mises_mpa:.1f} MPa: {r.location} at radius {rr:.3f} mm, {zz:.3f} mm from the"
        f" {'middle' if r.free_cylinder else 'open end'},"
        f" {abs(r.location_beta_deg):.1f} deg from the major axis",
        f"  rim hoop stress up to {r.rim_hoop_mpa:.1f} MPa; {r.mid_hoop_mpa:.1f} MPa on the outer fibre at the"
        f" {'middle' if r.free_cylinder else 'open end'} on the major axis; ring theory {r.ring_theory_mpa:.1f} MPa",
        f"  bore on the major axis moved out {end * 1e3:.1f} um at the {'middle' if r.free_cylinder else 'open end'} and"
        f" {edge * 1e3:.1f} um at the bearing's inner edge (w0 = {r.w0_mm * 1e3:.1f} um)",
        f"  bearing contact: up to {r.contact_pressure_mpa:.1f} MPa; {_span(r.contact_beta_deg[0])} on the bearing's"
        f" {'outer' if r.free_cylinder else 'open-end'} half, {_span(r.contact_beta_deg[1])} on its inner half",
    ] + ([] if r.free_cylinder else [
        f"  the diaphragm's edge warps axially by +-{abs(r.warp_mm[0]) * 1e3:.1f} um; the wall as an inextensional shell"
        f" (u = -R A'/4 for its ovalization A): {abs(r.warp_mm[1]) * 1e3:.1f} um",
    ]))  # fmt: skip


def _span(span) -> str:
    return "none" if span is None else f"from {span[0]:.1f} to {span[1]:.1f} deg from the major axis"


TORQUE_MODEL = ("whole ring, 2D plane strain over the face width, flexspline and circular spline teeth in "
                "frictionless contact, bore held by the rigid cam and turned along it, circular spline clamped "
                "outside, NLGEOM")  # fmt: skip


def _torque_lines(r, design) -> str:
    ratio = design.gear.z1 / (design.gear.z2 - design.gear.z1)
    x, y = r.location_xy
    teeth = ", ".join(str(k) for k in r.contact_teeth)
    return "\n".join([
        f"  h = {r.mesh_size_mm:g} mm, {r.elements} elements, {r.seconds:.0f} s",
        f"  output rotation {r.rotation_rad * 1e3:.4f} mrad at {r.torque_nm:g} N m, {r.half_rotation_rad * 1e3:.4f} mrad at"
        f" {r.torque_nm / 2:g} N m: torsional stiffness {r.torsional_stiffness_nm_per_rad:.4g} Nm/rad (slope over the"
        " upper half of the load; rim, teeth and circular spline, without the cup's twist)",
        f"  tooth pairs in contact: {r.teeth_in_contact} of {design.gear.z1} ({100 * r.teeth_in_contact / design.gear.z1:.1f} %;"
        f" {r.teeth_in_contact_half} at half the torque): teeth {teeth} (0 on the major axis)",
        f"  max contact pressure {r.max_contact_pressure_mpa:.0f} MPa; max von Mises in the flexspline"
        f" {r.max_von_mises_mpa:.1f} MPa ({r.location} at ({x:.3f}, {y:.3f}) mm, {_from_major_axis(x, y):.2f} deg"
        f" from the major axis); ring theory {r.ring_theory_mpa:.1f} MPa",
        f"  reaction on the circular spline {abs(r.reaction_torque_nm):.3f} N m = {abs(r.reaction_torque_nm) / r.torque_nm:.4f} x the"
        f" output torque (a frictionless drive: 1 + 1/{ratio:g} = {1 + 1 / ratio:.4f}, the cam taking T/{ratio:g})",
        f"  no-load clearance on the meshes against MODEL.md's g, {len(r.clearance_teeth)} tooth pairs under"
        f" {r.window_mm * 1e3:g} um: largest difference {r.clearance_error_um:.3f} um",
    ])  # fmt: skip


def _from_major_axis(x, y) -> float:
    """Polar angle (deg) of a point from the nearer end of the major axis (+y or -y), signed in the beta sense."""
    return (math.degrees(math.atan2(x, y)) + 90.0) % 180.0 - 90.0


def _write_summary(out_dir: Path, summary: dict) -> None:
    from .model.design import write_text_atomic

    write_text_atomic(out_dir / "summary.json", json.dumps(summary, indent=1))


def _fem_line(r) -> str:
    x, y = r.location_xy
    where = f"{r.location} at ({x:.3f}, {y:.3f}) mm, {_from_major_axis(x, y):.2f} deg from the major axis"
    return (f"  h = {r.mesh_size_mm:g} mm, {r.elements} elements: max von Mises {r.max_von_mises_mpa:.1f} MPa"
            f" ({where}); max hoop {r.max_hoop_mpa:.1f} MPa; ring theory {r.ring_theory_mpa:.1f} MPa;"
            f" {'toothed' if r.teeth else 'smooth'} rim; {r.seconds:.1f} s")  # fmt: skip


COMMANDS = {
    "analyze": cmd_analyze, "optimize": cmd_optimize, "build": cmd_build, "check": cmd_check, "report": cmd_report,
    "fem": cmd_fem,
}  # fmt: skip


def main(argv=None) -> int:
    from .model.design import DesignError

    try:
        args = _parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except (UsageError, DesignError) as err:
        print(f"hdcad: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RuntimeError as err:  # a CAD kernel, mesher or solver failure on valid input
        print(f"hdcad: error: {err}", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
