"""What `hdcad optimize` reports: an optimum with its analysis and what holds it, and the weight cases.

:func:`find_optimum` runs an optimizer (hdcad.model.optimize) and analyses its
design; :func:`weight_cases` runs the seed's weight cases next to one Pareto
front. Both results know their JSON and their lines of text, so the command line
only prints them.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from . import seed
from .analysis import analyze
from .constraints import BY_NAME, CONSTRAINTS
from .design import MODIFICATION, PLANAR, VARIABLES, Design, Mesh
from .meshing import ANALYSIS_STEP_DEG
from .optimize import (FRONT_PHI, FRONT_W0, OptimizationResult, best_on_front, local_optimum, optimize, pareto_front,
                       with_mesh)  # fmt: skip
from .problem import SearchProblem
from .refine import Binding, binding


def _mesh_json(mesh: Mesh) -> dict:
    return {name: getattr(mesh, name) for name in VARIABLES}


def _mesh_text(mesh: Mesh) -> str:
    return " ".join(f"{name}={getattr(mesh, name):.4f}" for name in VARIABLES)


def objective_phi_deg(report: dict) -> float:
    """The Phi_a an analysis's objective counts: Phi_a,face where the face objective judges several sections."""
    return report["phi_a_face_deg"] if report["objective"]["kind"] == "face" else report["phi_a_deg"]


def face_line(report: dict) -> str | None:
    """The face's figures of an analysis in one line (None where the sections are all alike)."""
    if "sections" not in report:
        return None
    phis = ", ".join(f"{s['phi_a_deg']:.2f}" for s in report["sections"])
    failing = [f"u = {s['u']:g} ({', '.join(s['failed'])})" for s in report["sections"] if not s["feasible"]]
    return (f"  over the face ({report['coning']['law']} coning): Phi_a,face = {report['phi_a_face_deg']:.3f} deg"
            f" (sections from the open end: {phis}), smallest {report['phi_a_min_deg']:.3f} deg,"
            f" F_face = {report['F_face']:.4f}; " + ("every section feasible" if not failing
                                                     else "FAILS at " + "; ".join(failing)))  # fmt: skip


@dataclass(frozen=True)
class Optimum:
    """An optimizer's design, its analysis (hdcad analyze), and what holds it there."""

    design: Design  # the design file of the result (its weights in [optimizer])
    result: OptimizationResult
    report: dict
    binding: Binding

    @property
    def F(self) -> float:
        return self.report["objective"]["F"]

    def to_json(self) -> dict:
        r = self.result
        out = {
            "best": _mesh_json(r.mesh),
            "objective": r.objective,
            "phi_a_deg": self.report["phi_a_deg"],
            "w0_mm": self.report["w0_mm"],
            "F": self.F,
            "feasible": self.report["feasible"],
            **{k: self.report[k] for k in ("phi_a_face_deg", "phi_a_min_deg", "F_face", "feasible_face")
               if k in self.report},
            "algorithm": r.algorithm,
            "active_constraints": self.binding.active,
            "at_bounds": self.binding.at_bounds,
            "bound_gain": self.binding.bound_gain,
            "binding_bounds": self.binding.binding_bounds,
            "evaluations": r.evaluations,
            "seconds": r.seconds,
        }
        if r.ga_F is not None:
            out["ga"] = {"F": r.ga_F, "feasible": r.ga_feasible, "best": _mesh_json(r.ga_mesh)}
        return out

    def binding_lines(self) -> list[str]:
        """Active constraints, variables on bounds, and the bounds worth widening."""
        b = self.binding
        lines = ["  active constraints (margin under 1 % of the limit): "
                 + (", ".join(f"{g} ({BY_NAME[g].expression})" for g in b.active) or "none")]  # fmt: skip
        for name, side in b.at_bounds.items():
            low, high = self.design.optimizer.bounds[name]
            text = f"  {name} = {getattr(self.result.mesh, name):.4f} on its {side} bound ({low:g} .. {high:g})"
            if name in b.binding_bounds:
                beyond = f"above {high:g}" if side == "upper" else f"below {low:g}"
                text += (f": it binds, F would rise by about {b.bound_gain[name]:.3g} per unit of {name}; widen"
                         f" optimizer.bounds.{name} {beyond} to gain more")  # fmt: skip
            else:
                text += ": F does not depend on it here (no gain from widening)"
            lines.append(text)
        return lines

    def lines(self, local_starts: int) -> list[str]:
        r = self.result
        what = "F_face over the face (MODEL.md 10)" if r.objective == "face" else "the design section's F"
        lines = [f"hdcad optimize {self.design.name}: algorithm {r.algorithm}, objective {r.objective} ({what}),"
                 f" alpha = {r.alpha}, beta = {r.beta}, {r.evaluations} evaluations in {r.seconds:.1f} s"]  # fmt: skip
        if r.ga_F is not None:
            lines.append(f"  the GA alone: F = {r.ga_F:.4f}; refined from its {local_starts} best distinct designs")
        lines += [
            f"  best {_mesh_text(r.mesh)}",
            f"  design section: Phi_a = {self.report['phi_a_deg']:.3f} deg, w0 = {self.report['w0_mm']:.4f} mm,"
            f" F = {self.report['objective'].get('F_section', self.report['objective']['F']):.4f};"
            f" feasible{' over the face' if 'sections' in self.report else ''}:"
            f" {'yes' if self.report['feasible'] else 'no'}",
        ]  # fmt: skip
        face = face_line(self.report)
        return lines + ([face] if face else []) + self.binding_lines()


def _optimum(design: Design, result: OptimizationResult) -> Optimum:
    best = with_mesh(design, result)
    space = SearchProblem(best, result.objective, result.variables or None)
    return Optimum(best, result, analyze(best), binding(space, space.free(result.mesh.vector())[0], result.alpha,
                                                        result.beta))  # fmt: skip


def find_optimum(design: Design, **settings) -> Optimum:
    """optimize(design, **settings) with the analysis of its design and what holds it."""
    return _optimum(design, optimize(design, **settings))


#: The face designs compared by what the teeth's modification may do: the variables each adds to the six.
MODIFICATION_STEPS = (("straight", ()), ("tapered", ("taper",)), ("tapered and crowned", MODIFICATION))


@dataclass(frozen=True)
class Modifications:
    """What modifying the teeth along the face buys: the best face design with straight, tapered-only and tapered
    and crowned teeth side by side, and the planar optimum (the design section's objective) over the face."""

    rows: list  # (label, Optimum)

    def to_json(self) -> list[dict]:
        return [{"label": label, **optimum.to_json()} for label, optimum in self.rows]

    def lines(self) -> list[str]:
        lines = ["What the teeth's modification buys over the face (each the best design the face objective finds"
                 " with those variables; the planar optimum judged over the face):",
                 f"  {'design':<22} {'Phi_a,face':>10} {'smallest':>8} {'F_face':>8} {'w0 mm':>7} {'feasible':>8}"
                 "  Phi_a by section from the open end, deg | taper crowning"]  # fmt: skip
        for label, optimum in self.rows:
            r, m = optimum.report, optimum.result.mesh
            phis = " ".join(f"{s['phi_a_deg']:5.2f}" for s in r["sections"])
            lines.append(f"  {label:<22} {r['phi_a_face_deg']:10.3f} {r['phi_a_min_deg']:8.3f} {r['F_face']:8.4f}"
                         f" {r['w0_mm']:7.4f} {'yes' if r['feasible'] else 'no':>8}  {phis} | {m.taper:+.4f}"
                         f" {m.crowning:+.4f}")  # fmt: skip
            failing = [f"u = {s['u']:g}: {', '.join(s['failed'])} (min g {s['g_min_um']:.1f} um)"
                       for s in r["sections"] if not s["feasible"]]  # fmt: skip
            if failing:
                lines.append(f"  {'':<22} fails at " + "; ".join(failing))
        return lines


def modification_study(design: Design, face_optimum: Optimum, **settings) -> Modifications | None:
    """The straight and tapered-only face optima and the planar optimum beside the face optimum (its own run with
    every variable), each analysed over the face; None without coning. settings: as for optimize."""
    from .face import face_of

    if face_of(design).law == "none" or face_optimum.result.objective != "face":
        return None
    straight = design.with_mesh(replace(design.mesh, taper=0.0, crowning=0.0))
    rows = []
    for label, added in MODIFICATION_STEPS:
        if added == MODIFICATION:
            rows.append((label, face_optimum))
            continue
        result = optimize(straight, objective="face", variables=PLANAR + added, progress=False, **settings)
        rows.append((label, _optimum(straight, result)))
    planar = optimize(straight, objective="section", progress=False, **settings)
    planar_optimum = _optimum(straight, planar)
    judged = replace(planar_optimum.design, criteria=replace(planar_optimum.design.criteria, objective="face"))
    rows.append(("planar optimum", replace(planar_optimum, report=analyze(judged))))
    return Modifications(rows)


@dataclass(frozen=True)
class Case:
    """One weight case of :func:`weight_cases`."""

    label: str
    optimum: Optimum  # the optimizer's design (refined from the front's where that was better)
    ga: dict | None  # the analysis of the GA's own best (the default algorithm's first stage)
    front: dict | None  # the analysis of the front's best design for these weights, None for an empty front

    @property
    def alpha(self) -> float:
        return self.optimum.result.alpha

    @property
    def beta(self) -> float:
        return self.optimum.result.beta

    def figures(self, report: dict | None) -> dict | None:
        """Phi_a (the objective's: Phi_a,face over a face), w0, F and feasibility of one of the case's designs under
        the case's weights."""
        if report is None:
            return None
        phi = objective_phi_deg(report)
        return {"phi_a_deg": phi, "w0_mm": report["w0_mm"], "feasible": report["feasible"],
                "F": self.alpha * phi - self.beta * report["w0_mm"]}  # fmt: skip


@dataclass(frozen=True)
class Cases:
    """The weight cases with one Pareto front of the same budget."""

    design: Design
    cases: list
    front: np.ndarray  # rows (x1..c, Phi_a deg, w0 mm) sorted by w0
    largest_gap_deg: float  # largest difference in Phi_a between neighbouring front designs (0 for < 2)

    @property
    def constraint_set(self) -> str:
        return f"g1..g{len(CONSTRAINTS)}" if self.design.criteria.root_constraints else "g1..g5"

    @property
    def algorithm(self) -> str:
        return self.cases[0].optimum.result.algorithm

    def front_summary(self) -> dict:
        return {"size": int(len(self.front)), "largest_gap_deg": self.largest_gap_deg}

    def cases_json(self) -> list[dict]:
        figures = {c.label: c for c in seed.CASES}
        out = []
        for case in self.cases:
            published = figures.get(case.label)
            report = case.optimum.report
            out.append({
                "case": case.label, "alpha": case.alpha, "beta": case.beta, **case.optimum.to_json(),
                "stress_ring_mpa": report["stress_ring_mpa"], "front_seeded": case.optimum.result.front_seeded,
                "ga": case.figures(case.ga), "front": case.figures(case.front),
                "seed": {"phi_a_deg": published.phi_a_deg if published else None,
                         "w0_mm": published.w0_mm if published else None,
                         "fem_stress_mpa": published.fem_stress_mpa if published else None},
            })  # fmt: skip
        return out

    def results_json(self) -> dict:
        """What `--results` writes for `hdcad report --optimization`."""
        i = seed.INITIAL
        return {
            "design": self.design.name, "constraints": self.constraint_set, "algorithm": self.algorithm,
            "cases": self.cases_json(),
            "front": [{"phi_a_deg": float(row[FRONT_PHI]), "w0_mm": float(row[FRONT_W0])} for row in self.front],
            "front_summary": self.front_summary(),
            "seed_initial": {"phi_a_deg": i.phi_a_deg, "w0_mm": i.w0_mm, "fem_stress_mpa": i.fem_stress_mpa},
        }  # fmt: skip

    def lines(self) -> list[str]:
        what = ("the GA, then a local refinement of its best distinct designs" if self.algorithm == "default"
                else "the GA alone")  # fmt: skip
        lines = [
            f"Weight cases of the seed, this model under {self.constraint_set}; the seed's figures from its own model",
            f"opt: the {self.algorithm} algorithm ({what}); GA: the GA alone (the seed's algorithm, the same run);"
            " front: the best design of the two-objective front for the case",
            f"{'case':<5} {'alpha':>5} {'beta':>5} | {'opt Phi_a':>9} {'w0 mm':>7} {'F':>7} {'feas':>4} {'ring MPa':>8} | "
            f"{'GA Phi_a':>8} {'w0 mm':>7} {'F':>7} | {'fr Phi_a':>8} {'w0 mm':>7} {'F':>7} | {'seed Phi_a':>10} "
            f"{'seed w0':>7} {'seed FEM':>8} | opt x1 x2 h1 h2 w c",
        ]  # fmt: skip
        published = {c.label: c for c in seed.CASES}

        def trio(figures):
            if figures is None:
                return f"{'-':>8} {'-':>7} {'-':>7}"
            return f"{figures['phi_a_deg']:>8.3f} {figures['w0_mm']:>7.4f} {figures['F']:>7.3f}"

        for case in self.cases:
            opt, report = case.optimum, case.optimum.report
            p = published.get(case.label)
            paper = f"{p.phi_a_deg:>10.2f} {p.w0_mm:>7.3f} {p.fem_stress_mpa:>8.1f}" if p else f"{'-':>10} {'-':>7} {'-':>8}"
            mark = "*" if opt.result.front_seeded else " "
            m = opt.result.mesh
            lines.append(
                f"{case.label:<5} {case.alpha:>5.1f} {case.beta:>5.1f} | {report['phi_a_deg']:>9.3f} {report['w0_mm']:>7.4f} "
                f"{opt.F:>7.3f}{mark}{'yes' if report['feasible'] else 'no':>4} {report['stress_ring_mpa']:>8.2f} | "
                f"{trio(case.figures(case.ga))} | {trio(case.figures(case.front))} | {paper} | "
                f"{m.x1:.4f} {m.x2:.4f} {m.h1:.4f} {m.h2:.4f} {m.w:.4f} {m.c:.4f}"
            )  # fmt: skip
        initial = analyze(self.design)
        i = seed.INITIAL
        lines.append(
            f"{'init':<5} {'':>5} {'':>5} | {initial['phi_a_deg']:>9.3f} {initial['w0_mm']:>7.4f} {'':>7} "
            f"{'yes' if initial['feasible'] else 'no':>4} {initial['stress_ring_mpa']:>8.2f} | {'':>24} | {'':>24} | "
            f"{i.phi_a_deg:>10.2f} {i.w0_mm:>7.3f} {i.fem_stress_mpa:>8.1f} | (the design file's own mesh)"
        )  # fmt: skip
        if any(case.optimum.result.front_seeded for case in self.cases):
            lines.append("* refined from the front's design, which was better than the optimizer's own")
        if len(self.front):
            f = self.front
            lines.append(f"front: {len(f)} feasible non-dominated designs, Phi_a {f[:, FRONT_PHI].min():.3f} to"
                         f" {f[:, FRONT_PHI].max():.3f} deg, w0 {f[:, FRONT_W0].min():.4f} to {f[:, FRONT_W0].max():.4f}"
                         f" mm; largest gap in Phi_a between neighbours {self.largest_gap_deg:.3f} deg")  # fmt: skip
        else:
            lines.append("front: no feasible design")
        for case in self.cases:
            b = case.optimum.binding
            bounds = ", ".join(f"{name} ({side}{', binds' if name in b.binding_bounds else ''})"
                               for name, side in b.at_bounds.items()) or "none"  # fmt: skip
            lines.append(f"case {case.label}: active {', '.join(b.active) or 'no constraint'}; on bounds: {bounds}")
        return lines


def weight_cases(design: Design, weights=None, seed_number: int | None = None, population: int | None = None,
                 generations: int | None = None, algorithm: str | None = None,
                 local_starts: int | None = None, objective: str | None = None) -> Cases:  # fmt: skip
    """Optimize each weight case (label, alpha, beta), the seed's five by default, next to a Pareto front.

    One two-objective run serves every case: the best front design for a case's
    weights is a check on the case's optimizer. Where it is better, with the
    default algorithm, it seeds a last local refinement, so the optimizer's
    design is never behind the front's.
    """
    weights = [(c.label, c.alpha, c.beta) for c in seed.CASES] if weights is None else weights
    run = dict(seed=seed_number, population=population, generations=generations, objective=objective)
    front = pareto_front(design, **run)
    search = SearchProblem(design, objective)
    judged = replace(design, criteria=replace(design.criteria, objective=search.objective))
    cases = []
    for label, alpha, beta in weights:
        result = optimize(design, alpha=alpha, beta=beta, algorithm=algorithm, local_starts=local_starts,
                          progress=False, **run)  # fmt: skip
        row = best_on_front(front, alpha, beta)
        front_report = None
        if row is not None:
            vector = row[: len(VARIABLES)]
            front_report = analyze(judged.with_mesh(Mesh.from_vector(vector)))
            ev = search.evaluate(search.free(vector), ANALYSIS_STEP_DEG)
            front_F = float(ev.objective(alpha, beta)[0])
            if result.algorithm == "default" and ev.feasible[0] and (not result.feasible or front_F > result.F):
                x, F, feasible, spent = local_optimum(search, search.free(vector), alpha, beta)
                if (feasible, F) > (result.feasible, result.F):
                    result = replace(result, mesh=search.mesh(x), F=F, feasible=feasible,
                                     evaluations=result.evaluations + spent, front_seeded=True)  # fmt: skip
        ga = None if result.ga_mesh is None else analyze(with_mesh(design, replace(result, mesh=result.ga_mesh)))
        cases.append(Case(label, _optimum(design, result), ga, front_report))
    phi = np.sort(front[:, FRONT_PHI]) if len(front) else np.zeros(0)
    gap = float(np.max(np.diff(phi))) if phi.size > 1 else 0.0
    return Cases(design, cases, front, gap)
