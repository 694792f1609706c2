"""Optimizers of the six meshing parameters (MODEL.md 6).

Problem and algorithm are kept apart in pymoo's way: :class:`MeshingProblem`
evaluates a whole population in one vectorised call; the GA is pymoo's
real-coded GA (binary tournament, simulated binary crossover SBX with the
crossover probability per mating, polynomial mutation PM with the mutation
probability per variable), NSGA-II gives the Pareto front, both seeded with an
explicit generator. The death penalty of the seed is pymoo's feasibility-first
rule: a feasible design beats every infeasible one, infeasible designs are ranked
by their total constraint violation, so the search can reach the feasible region
while the whole population is still infeasible.

Two algorithms (design file `[optimizer] algorithm`, `hdcad optimize --algorithm`):

- ``seed``: the seed's GA alone; its best design is the best of the last
  population confirmed on the analysis grid.
- ``default``: the same GA finds the basins, then :func:`hdcad.model.refine.refine`
  climbs each of the ``local_starts`` best distinct designs of the last population
  to the apex of its feasible wedge (on the GA's grid, then on the analysis grid).
  The GA alone converges to the wedge's edge, at a distance from the apex that
  depends on its seed; the refinement removes that dependence.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, replace

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.core.callback import Callback
from pymoo.core.duplicate import HashDuplicateElimination
from pymoo.core.problem import Problem
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.operators.sampling.rnd import FloatRandomSampling
from pymoo.optimize import minimize

from .design import ALGORITHMS, Design, DesignError, Mesh
from .meshing import ANALYSIS_STEP_DEG, OPTIMIZER_STEP_DEG, evaluate
from .refine import refine

class MeshingProblem(Problem):
    """Maximise F = alpha Phi_a - beta w0 (single objective) or (Phi_a, -w0) (two objectives)."""

    def __init__(self, design: Design, alpha: float, beta: float, multi: bool = False,
                 theta_step_deg: float = OPTIMIZER_STEP_DEG):  # fmt: skip
        low, high = design.optimizer.bounds_arrays()
        super().__init__(n_var=6, n_obj=2 if multi else 1, n_ieq_constr=1, xl=low, xu=high, vectorized=True)
        self.design = design
        self.alpha = alpha
        self.beta = beta
        self.multi = multi
        self.theta_step_deg = theta_step_deg

    def _evaluate(self, X, out, *args, **kwargs):
        ev = evaluate(self.design.gear, X, self.design.criteria, self.theta_step_deg, keep_curves=False)
        phi_deg = np.nan_to_num(np.degrees(ev.phi_a), nan=0.0)
        w0 = ev.geometry.w0
        if self.multi:
            out["F"] = np.column_stack([-phi_deg, w0])
        else:
            out["F"] = -(self.alpha * phi_deg - self.beta * w0)[:, None]
        out["G"] = ev.violation(self.design.criteria, self.design.gear.module)[:, None]


class _Progress(Callback):
    """A tqdm bar over generations, shown only on a terminal."""

    def __init__(self, generations: int):
        super().__init__()
        from tqdm import tqdm

        self.bar = tqdm(total=generations, unit="gen", leave=False, file=sys.stderr)

    def notify(self, algorithm):
        self.bar.update(1)
        f = algorithm.opt.get("F")
        cv = algorithm.opt.get("CV")
        if f is not None and len(f):
            self.bar.set_postfix_str(f"F={-f[0, 0]:.3f} cv={cv[0, 0]:.3g}")

    def close(self):
        self.bar.close()


class _Report(Callback):
    """Each finished generation told to a function (generation, generations): a GUI's progress."""

    def __init__(self, generations: int, report):
        super().__init__()
        self.generations, self.report = generations, report

    def notify(self, algorithm):
        self.report(int(algorithm.n_gen), self.generations)

    def close(self):
        pass


@dataclass(frozen=True)
class OptimizationResult:
    """Best design of a single-objective run; F on the analysis grid."""

    mesh: Mesh
    F: float
    feasible: bool
    evaluations: int
    seconds: float
    alpha: float
    beta: float
    algorithm: str = "default"
    ga_mesh: Mesh | None = None  # the GA's own best, the seed algorithm's result (default algorithm)
    ga_F: float | None = None
    ga_feasible: bool | None = None
    front_seeded: bool = False  # the design came from a refinement of a Pareto-front design


def _algorithm(design: Design, population: int, multi: bool):
    opt = design.optimizer
    kwargs = dict(
        pop_size=population,
        sampling=FloatRandomSampling(),
        crossover=SBX(prob=opt.crossover, eta=15),
        # the seed's mutation probability is per variable (classical GA usage):
        # every offspring is offered to mutation, each variable mutates with it
        mutation=PM(prob=1.0, prob_var=opt.mutation, eta=20),
        # exact duplicates only (the model is deterministic); pymoo's default
        # distance-based check costs as much per generation as the rest of the GA
        eliminate_duplicates=HashDuplicateElimination(),
    )
    return NSGA2(**kwargs) if multi else GA(**kwargs)


def optimize(
    design: Design,
    alpha: float | None = None,
    beta: float | None = None,
    seed: int | None = None,
    population: int | None = None,
    generations: int | None = None,
    progress=None,
    algorithm: str | None = None,
    local_starts: int | None = None,
) -> OptimizationResult:
    """Run an optimizer (module docstring); None takes the value from the design's [optimizer] section.

    progress: True for a bar on stderr, None for one only on a terminal, or a function
    called with (generation, generations) after each generation.
    """
    opt = design.optimizer
    alpha = opt.alpha if alpha is None else alpha
    beta = opt.beta if beta is None else beta
    seed = opt.seed if seed is None else seed
    population = opt.population if population is None else population
    generations = opt.generations if generations is None else generations
    algorithm = opt.algorithm if algorithm is None else algorithm
    local_starts = opt.local_starts if local_starts is None else local_starts
    if algorithm not in ALGORITHMS:
        raise DesignError(f"algorithm = {algorithm!r}: expected one of {', '.join(ALGORITHMS)}")
    if local_starts < 1:
        raise DesignError(f"local_starts = {local_starts}: expected at least 1")
    if progress is None:
        progress = sys.stderr.isatty()
    problem = MeshingProblem(design, alpha, beta)
    if callable(progress):
        callback = _Report(generations, progress)
    else:
        callback = _Progress(generations) if progress else None
    start = time.perf_counter()
    extra = {"callback": callback} if callback is not None else {}
    try:
        res = minimize(
            problem,
            _algorithm(design, population, multi=False),
            ("n_gen", generations),
            seed=seed,
            verbose=False,
            **extra,
        )
    finally:
        if callback is not None:
            callback.close()
    evaluations = int(res.algorithm.evaluator.n_eval)
    x, F, feasible = _confirmed_best(design, res.algorithm.pop, alpha, beta)
    ga = {}
    if algorithm == "default":
        ga = dict(ga_mesh=Mesh.from_vector(x), ga_F=F, ga_feasible=feasible)
        starts = distinct_best(design, res.algorithm.pop, local_starts)
        x_local, F_local, feasible_local, spent = local_optimum(design, starts, alpha, beta)
        evaluations += spent
        if (feasible_local, F_local) > (feasible, F):
            x, F, feasible = x_local, F_local, feasible_local
    return OptimizationResult(
        mesh=Mesh.from_vector(x),
        F=F,
        feasible=feasible,
        evaluations=evaluations,
        seconds=time.perf_counter() - start,
        alpha=alpha,
        beta=beta,
        algorithm=algorithm,
        **ga,
    )


#: Two designs of the last population are distinct when some variable differs by
#: more than this fraction of its range.
DISTINCT = 0.02


def distinct_best(design: Design, pop, count: int) -> np.ndarray:
    """The best designs of a pymoo population (feasibility first, then F), at most count, pairwise distinct."""
    X = pop.get("X")
    order = np.lexsort([pop.get("F")[:, 0], pop.get("CV")[:, 0]])
    low, high = design.optimizer.bounds_arrays()
    unit = (X - low) / np.where(high > low, high - low, 1.0)
    chosen: list[int] = []
    for i in order:
        if all(np.max(np.abs(unit[i] - unit[j])) > DISTINCT for j in chosen):
            chosen.append(int(i))
            if len(chosen) == count:
                break
    return X[chosen]


def local_optimum(design: Design, starts, alpha: float, beta: float, margins=None,
                  fine: bool = True) -> tuple[np.ndarray, float, bool, int]:  # fmt: skip
    """The best local optimum reached from the starts: refined on the GA's grid, then on the analysis grid
    (fine=False: the GA's grid only).

    Returns the design vector, its F, whether it is feasible (g >= margins), and the model evaluations spent.
    """
    coarse = refine(design, starts, alpha, beta, OPTIMIZER_STEP_DEG, margins=margins)
    best = min(range(len(coarse.F)), key=lambda i: (coarse.violation[i], -coarse.F[i]))
    if not fine:
        return coarse.X[best], float(coarse.F[best]), bool(coarse.violation[best] == 0), coarse.evaluations
    polished = refine(design, coarse.X[best], alpha, beta, ANALYSIS_STEP_DEG, margins=margins)
    return (polished.X[0], float(polished.F[0]), bool(polished.violation[0] == 0),
            coarse.evaluations + polished.evaluations)  # fmt: skip


def _confirmed_best(design: Design, pop, alpha: float, beta: float, candidates: int = 20):
    """Best of the final population, confirmed on the analysis grid.

    The GA runs on the 0.25 deg grid; the leading designs are re-evaluated on
    the 0.05 deg grid of `analyze` and the best one feasible there is returned,
    so the result never rests on a feature the coarse grid missed.
    """
    X = pop.get("X")
    order = np.lexsort([pop.get("F")[:, 0], pop.get("CV")[:, 0]])[:candidates]
    ev = evaluate(design.gear, X[order], design.criteria, ANALYSIS_STEP_DEG, keep_curves=False)
    F = ev.objective(alpha, beta)
    if ev.feasible.any():
        i = int(np.flatnonzero(ev.feasible)[np.argmax(F[ev.feasible])])
        return np.asarray(X[order[i]], dtype=float), float(F[i]), True
    violation = ev.violation(design.criteria, design.gear.module)
    i = int(np.argmin(violation))
    return np.asarray(X[order[i]], dtype=float), float(F[i]), False


def pareto_front(design: Design, seed: int | None = None, population: int | None = None,
                 generations: int | None = None) -> np.ndarray:  # fmt: skip
    """Feasible non-dominated designs of (Phi_a up, w0 down): rows (x1..c, Phi_a deg, w0 mm)."""
    opt = design.optimizer
    problem = MeshingProblem(design, opt.alpha, opt.beta, multi=True)
    res = minimize(
        problem,
        _algorithm(design, opt.population if population is None else population, multi=True),
        ("n_gen", opt.generations if generations is None else generations),
        seed=opt.seed if seed is None else seed,
        verbose=False,
    )
    pop = res.algorithm.opt
    X = pop.get("X")
    F = pop.get("F")
    cv = pop.get("CV")[:, 0]
    keep = cv <= 0.0
    rows = np.column_stack([X[keep], -F[keep, 0], F[keep, 1]])
    return rows[np.argsort(rows[:, 7])]


def best_on_front(front: np.ndarray, alpha: float, beta: float) -> np.ndarray | None:
    """The row of a Pareto front (see pareto_front) that maximises alpha Phi_a - beta w0."""
    if not len(front):
        return None
    return front[np.argmax(alpha * front[:, 6] - beta * front[:, 7])]


def with_mesh(design: Design, result: OptimizationResult) -> Design:
    """The design file of an optimization result (weights recorded in [optimizer])."""
    return replace(design.with_mesh(result.mesh), optimizer=replace(design.optimizer, alpha=result.alpha, beta=result.beta))
