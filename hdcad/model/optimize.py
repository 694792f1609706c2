"""Optimizers of the meshing parameters (MODEL.md 6), over one section or over the whole face (MODEL.md 10).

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
  depends on its seed; the refinement removes that dependence. Under the
  strength constraints (g9, g10) the refinement also climbs from the optimum of
  the same problem without them (the meshing optimum's basin).

Over a face (hdcad.model.problem: coning, taper and crowning), a plateau of
feasible designs surrounds the optimum where some section has no meshing run at
all (its Phi_a is 0 whatever a small step does), with local optima on it. The GA
and the first refinement therefore rank designs by F_face less GUIDE for every
micrometre that a section's backlash stays above Jm where it has no run
(FaceEvaluation.objective): the same F wherever every section meshes, a slope
towards meshing where one does not, so the search starts where Phi_a lives.
The guided refinement runs at most GUIDED_ITERATIONS steps; its best design is
then refined on F_face itself. The GA is smaller over a face (FACE_GA_SIZE): a
design costs one evaluation per section, and the refinement climbs the rest.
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

from .design import ALGORITHMS, VARIABLES, Design, DesignError
from .meshing import ANALYSIS_STEP_DEG, OPTIMIZER_STEP_DEG
from .problem import SearchProblem
from .refine import refine

#: The plateau's slope of the search over a face: deg of Phi_a per um of backlash above Jm at a section
#: without a meshing run (FaceEvaluation.objective), and the guided refinement's steps at most.
GUIDE = 1.0
GUIDED_ITERATIONS = 40


class MeshingProblem(Problem):
    """Maximise F = alpha Phi_a - beta w0 (single objective) or (Phi_a, -w0) (two objectives), Phi_a,face on a
    face (hdcad.model.problem.SearchProblem gives the variables, the sections and the constraints)."""

    def __init__(self, search: SearchProblem, alpha: float, beta: float, multi: bool = False,
                 theta_step_deg: float = OPTIMIZER_STEP_DEG):  # fmt: skip
        super().__init__(n_var=search.n_var, n_obj=2 if multi else 1, n_ieq_constr=1, xl=search.low, xu=search.high,
                         vectorized=True)  # fmt: skip
        self.search = search
        self.alpha = alpha
        self.beta = beta
        self.multi = multi
        self.theta_step_deg = theta_step_deg
        self.guide = GUIDE if search.face else 0.0

    def _evaluate(self, X, out, *args, **kwargs):
        fe = self.search.evaluate(X, self.theta_step_deg)
        if self.multi:  # Phi_a (guided over a face) up, w0 down
            out["F"] = np.column_stack([-fe.objective(1.0, 0.0, self.guide), fe.w0])
        else:
            out["F"] = -fe.objective(self.alpha, self.beta, self.guide)[:, None]
        design = self.search.design
        out["G"] = fe.violation(design.criteria, design.gear.module)[:, None]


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
    objective: str = "section"  # "face" (F_face over the sections) or "section" (the design section's F)
    variables: tuple = ()  # the free variables of the search (the rest as the design file has them)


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
    objective: str | None = None,
    variables: tuple | None = None,
) -> OptimizationResult:
    """Run an optimizer (module docstring); None takes the value from the design's [optimizer] section
    (objective: from [criteria], "face" or "section"; variables: the free ones, the objective's if None;
    hdcad.model.problem).

    progress: True for a bar on stderr, None for one only on a terminal, or a function
    called with (generation, generations) after each generation.
    """
    opt = design.optimizer
    alpha = opt.alpha if alpha is None else alpha
    beta = opt.beta if beta is None else beta
    seed = opt.seed if seed is None else seed
    algorithm = opt.algorithm if algorithm is None else algorithm
    local_starts = opt.local_starts if local_starts is None else local_starts
    if algorithm not in ALGORITHMS:
        raise DesignError(f"algorithm = {algorithm!r}: expected one of {', '.join(ALGORITHMS)}")
    if local_starts < 1:
        raise DesignError(f"local_starts = {local_starts}: expected at least 1")
    if progress is None:
        progress = sys.stderr.isatty()
    search = SearchProblem(design, objective, variables)
    sizes = opt.ga_size(search.face, algorithm)
    population = sizes[0] if population is None else population
    generations = sizes[1] if generations is None else generations
    problem = MeshingProblem(search, alpha, beta)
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
    x, F, feasible = _confirmed_best(search, res.algorithm.pop, alpha, beta)
    ga = {}
    if algorithm == "default":
        ga = dict(ga_mesh=search.mesh(x), ga_F=F, ga_feasible=feasible)
        starts = distinct_best(search, res.algorithm.pop, local_starts)
        if design.criteria.strength:
            # g9 and g10 cut the meshing problem's feasible set into basins far apart (in h1 and c), and a GA of
            # FACE_GA_SIZE reaches the best of them on some seeds only; where they cut the meshing optimum's own
            # basin mildly, the constrained optimum lies in it. So the refinement also climbs from the optimum of
            # the same problem without them (a few per cent of the run: g9 is most of a design's cost).
            plain = optimize(replace(design, criteria=design.criteria.without_strength()), alpha, beta, seed,
                             population, generations, False, algorithm, local_starts, objective, variables)  # fmt: skip
            starts = np.vstack([starts, search.free(plain.mesh.vector())])
            evaluations += plain.evaluations
        x_local, F_local, feasible_local, spent = local_optimum(search, starts, alpha, beta)
        evaluations += spent
        if (feasible_local, F_local) > (feasible, F):
            x, F, feasible = x_local, F_local, feasible_local
    return OptimizationResult(
        mesh=search.mesh(x),
        F=F,
        feasible=feasible,
        evaluations=evaluations,
        seconds=time.perf_counter() - start,
        alpha=alpha,
        beta=beta,
        algorithm=algorithm,
        objective=search.objective,
        variables=search.names,
        **ga,
    )


#: Two designs of the last population are distinct when some variable differs by
#: more than this fraction of its range.
DISTINCT = 0.02


def distinct_best(search: SearchProblem, pop, count: int) -> np.ndarray:
    """The best designs of a pymoo population (feasibility first, then F), at most count, pairwise distinct."""
    X = pop.get("X")
    order = np.lexsort([pop.get("F")[:, 0], pop.get("CV")[:, 0]])
    low, high = search.low, search.high
    unit = (X - low) / np.where(high > low, high - low, 1.0)
    chosen: list[int] = []
    for i in order:
        if all(np.max(np.abs(unit[i] - unit[j])) > DISTINCT for j in chosen):
            chosen.append(int(i))
            if len(chosen) == count:
                break
    return X[chosen]


def local_optimum(search: SearchProblem, starts, alpha: float, beta: float, margins=None,
                  fine: bool = True) -> tuple[np.ndarray, float, bool, int]:  # fmt: skip
    """The best local optimum reached from the starts (free variables of the search): over a face first by the
    guided refinement (GUIDED_ITERATIONS at most, the module docstring), then refined on the GA's grid, then on the
    analysis grid (fine=False: the GA's grid only).

    Returns the free-variable vector, its F, whether it is feasible (g >= margins), and the designs evaluated.
    """
    spent = 0
    if search.face:
        guided = refine(search, starts, alpha, beta, OPTIMIZER_STEP_DEG, GUIDED_ITERATIONS, margins, GUIDE)
        starts = guided.X[[_best(guided)]]
        spent = guided.evaluations
    coarse = refine(search, starts, alpha, beta, OPTIMIZER_STEP_DEG, margins=margins)
    best = _best(coarse)
    spent += coarse.evaluations
    if not fine:
        return coarse.X[best], float(coarse.F[best]), bool(coarse.violation[best] == 0), spent
    polished = refine(search, coarse.X[best], alpha, beta, ANALYSIS_STEP_DEG, margins=margins)
    spent += polished.evaluations
    found = (bool(polished.violation[0] == 0), float(polished.F[0]))
    # the coarse grid's best can lose feasibility on the fine grid and the polish fall far from it: never end
    # behind the best start the fine grid itself accepts
    starts = np.atleast_2d(starts)
    ev = search.evaluate(starts, ANALYSIS_STEP_DEG)
    spent += len(starts)
    F0 = ev.objective(alpha, beta)
    if margins is None and ev.feasible.any():  # (with margins, the robust search's start, feasible means more)
        i = int(np.flatnonzero(ev.feasible)[np.argmax(F0[ev.feasible])])
        if (True, float(F0[i])) > found:
            again = refine(search, starts[i], alpha, beta, ANALYSIS_STEP_DEG, margins=margins)
            spent += again.evaluations
            if (bool(again.violation[0] == 0), float(again.F[0])) > found:
                polished = again
    return polished.X[0], float(polished.F[0]), bool(polished.violation[0] == 0), spent


def _best(refined) -> int:
    """The best of refined starts: feasibility first, then F."""
    return min(range(len(refined.F)), key=lambda i: (refined.violation[i], -refined.F[i]))


def _confirmed_best(search: SearchProblem, pop, alpha: float, beta: float, candidates: int = 20):
    """Best of the final population, confirmed on the analysis grid.

    The GA runs on the 0.25 deg grid; the leading designs are re-evaluated on
    the 0.05 deg grid of `analyze` and the best one feasible there is returned,
    so the result never rests on a feature the coarse grid missed.
    """
    X = pop.get("X")
    order = np.lexsort([pop.get("F")[:, 0], pop.get("CV")[:, 0]])[:candidates]
    ev = search.evaluate(X[order], ANALYSIS_STEP_DEG)
    F = ev.objective(alpha, beta)
    if ev.feasible.any():
        i = int(np.flatnonzero(ev.feasible)[np.argmax(F[ev.feasible])])
        return np.asarray(X[order[i]], dtype=float), float(F[i]), True
    design = search.design
    violation = ev.violation(design.criteria, design.gear.module)
    i = int(np.argmin(violation))
    return np.asarray(X[order[i]], dtype=float), float(F[i]), False


def pareto_front(design: Design, seed: int | None = None, population: int | None = None,
                 generations: int | None = None, objective: str | None = None) -> np.ndarray:  # fmt: skip
    """Feasible non-dominated designs of (Phi_a up, w0 down), Phi_a,face on a face: rows (the design vector in the
    order of VARIABLES, Phi_a deg, w0 mm)."""
    opt = design.optimizer
    search = SearchProblem(design, objective)
    problem = MeshingProblem(search, opt.alpha, opt.beta, multi=True)
    sizes = opt.ga_size(search.face)
    res = minimize(
        problem,
        _algorithm(design, sizes[0] if population is None else population, multi=True),
        ("n_gen", sizes[1] if generations is None else generations),
        seed=opt.seed if seed is None else seed,
        verbose=False,
    )
    pop = res.algorithm.opt
    X = pop.get("X")
    F = pop.get("F")
    cv = pop.get("CV")[:, 0]
    keep = cv <= 0.0
    if not keep.any():
        return np.zeros((0, len(VARIABLES) + 2))
    phi = np.degrees(search.evaluate(X[keep]).phi_a_face) if problem.guide else -F[keep, 0]  # unguided Phi_a
    rows = np.column_stack([search.full(X[keep]), phi, F[keep, 1]])
    return rows[np.argsort(rows[:, FRONT_W0])]


#: Columns of a Pareto front's rows after the design vector: Phi_a (deg) and w0 (mm).
FRONT_PHI, FRONT_W0 = len(VARIABLES), len(VARIABLES) + 1


def best_on_front(front: np.ndarray, alpha: float, beta: float) -> np.ndarray | None:
    """The row of a Pareto front (see pareto_front) that maximises alpha Phi_a - beta w0."""
    if not len(front):
        return None
    return front[np.argmax(alpha * front[:, FRONT_PHI] - beta * front[:, FRONT_W0])]


def with_mesh(design: Design, result: OptimizationResult) -> Design:
    """The design file of an optimization result (weights recorded in [optimizer], the objective in [criteria])."""
    return replace(design.with_mesh(result.mesh), optimizer=replace(design.optimizer, alpha=result.alpha, beta=result.beta),
                   criteria=replace(design.criteria, objective=result.objective))  # fmt: skip
