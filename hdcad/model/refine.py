"""Local refinement on the constraint boundary: sequential linear programming in a trust region.

The best designs of the meshing model sit where several constraints and bounds
meet: the clearance g touches J0 at two cam angles at once (in the mesh near the
major axis and where the FS tip passes the CS tip), the working depth is one
module, and a bound holds the bottom clearance. F is a steep function of the
tooth fit, so the feasible set around the optimum is a narrow wedge, and a
population search converges to its edge long before its apex.

Every constraint there is smooth once g3 is split into its pieces: the minimum
of g over each cam-angle window between two local minima of g (the kernel's
``window_min``) is a smooth function of the design while g3, their smallest, has
a kink where two of them meet. So the refinement linearizes F and the pieces
(forward differences, the whole stencil of every start in one population call),
steps to the best point of the linear model inside a box (an LP, scipy's HiGHS),
and keeps a step only if the real model says it is better: feasibility first, as
in the GA (a feasible design beats every infeasible one, infeasible designs
compare by their total violation), then F. A step that the curvature of g pushed
just outside the constraints is pulled back by a second-order correction, the
smallest step onto the constraints linearized at the trial point. The box grows
after full steps and shrinks after rejected ones; a start stops when its box is
below ``MIN_TRUST`` of the bounds' ranges.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import linprog

from . import constraints
from .meshing import ANALYSIS_STEP_DEG, OPTIMIZER_STEP_DEG
from .problem import SearchProblem

#: Forward-difference step of the linearization (design units). The run ends and
#: window minima it differentiates are converged far below its effect on them.
FD_STEP = 1e-5
#: Only local minima of g below J0 + this (um) become constraints of the linear model.
WINDOW_MARGIN_UM = 20.0
#: At most this many g windows per design and section (the lowest local minima).
MAX_WINDOWS = 8
#: Target margin of the linearized constraints (um): keeps the rounding of the
#: model's own feasibility test on the safe side at no visible cost in F.
TARGET_MARGIN_UM = 1e-5
#: Price of one micrometre of linearized violation in units of F: feasibility first.
VIOLATION_PRICE = 1e3
#: Trust region as a fraction of each variable's bound range: start, largest, smallest.
START_TRUST = 0.02
MAX_TRUST = 0.25
MIN_TRUST = 1e-6
#: A step rejected for a violation below this (um) gets a second-order correction.
CORRECTION_LIMIT_UM = 1.0
#: Largest slope the linear model takes (per design unit), so that the LP stays well scaled.
MAX_SLOPE = 1e9


class Refined(NamedTuple):
    """Result of refining k starting designs."""

    X: np.ndarray  # (k, n_var) refined designs, in the problem's free variables
    F: np.ndarray  # (k,) objective on the refinement's grid (-inf where no outline)
    violation: np.ndarray  # (k,) total constraint violation, um (0 = feasible)
    iterations: int
    evaluations: int


class _Linear(NamedTuple):
    """Values and forward-difference gradients at k designs."""

    F: np.ndarray  # (k,)
    dF: np.ndarray  # (k, n_var)
    G: np.ndarray  # (k, m) constraints in um at every section, g3 replaced by its window pieces
    dG: np.ndarray  # (k, m, n_var)
    violation: np.ndarray  # (k,) of the real model


class Refiner:
    """The linear models and the trial evaluations of one search problem.

    Args:
        problem: the free variables, their bounds and the sections (hdcad.model.problem).
        alpha, beta: weights of F = alpha Phi_a[deg] - beta w0[mm] (Phi_a,face over a face).
        theta_step_deg: cam-angle grid of every evaluation.
        margins: (len(CONSTRAINTS),) safety margins in the constraints' units: g >= margin instead of g >= 0, at every section.
    """

    def __init__(self, problem: SearchProblem, alpha: float, beta: float, theta_step_deg: float = OPTIMIZER_STEP_DEG,
                 margins=None, guide: float = 0.0):  # fmt: skip
        self.margins = np.zeros(len(constraints.CONSTRAINTS)) if margins is None else np.asarray(margins, dtype=float)
        self.problem = problem
        self.design = design = problem.design
        self.alpha = alpha
        self.beta = beta
        self.guide = guide
        self.step = theta_step_deg
        self.low, self.high = problem.low, problem.high
        self.n = problem.n_var
        self.span = np.where(self.high > self.low, self.high - self.low, 1.0)
        self.scale = constraints.scale_um(design.gear.module)
        # g3 enters through its window pieces
        mask = constraints.active_mask(design.criteria)
        self.smooth = [i for i, c in enumerate(constraints.CONSTRAINTS) if mask[i] and c.name != "g3"]
        self.evaluations = 0

    def _evaluate(self, Z, **kwargs):
        self.evaluations += len(Z)  # designs, each at every section
        return self.problem.evaluate(Z, self.step, **kwargs)

    def windows(self, Z) -> np.ndarray:
        """(k, N, MAX_WINDOWS, 2) cam-angle windows of the pieces of g3 at each design and section.

        The grid's local minima of g split [0, 90 deg] at the midpoints between
        them; the windows of the lowest minima below J0 + WINDOW_MARGIN_UM are
        kept, the rest are empty (lo > hi).
        """
        fe = self._evaluate(Z, keep_curves=True)
        ev = fe.evaluation
        theta = ev.theta
        out = np.tile(np.array([1.0, 0.0]), (len(ev.clearance), MAX_WINDOWS, 1))
        for i, g in enumerate(ev.clearance):
            g = np.nan_to_num(g * 1e3 - self.design.criteria.J0_um, nan=np.inf)
            padded = np.concatenate([[np.inf], g, [np.inf]])
            minima = np.flatnonzero((g <= padded[:-2]) & (g <= padded[2:]))
            if not minima.size:
                continue
            edges = np.concatenate([[theta[0]], 0.5 * (theta[minima[:-1]] + theta[minima[1:]]), [theta[-1]]])
            lowest = [j for j in np.argsort(g[minima], kind="stable")[:MAX_WINDOWS] if g[minima[j]] < WINDOW_MARGIN_UM]
            for slot, j in enumerate(lowest):
                out[i, slot] = edges[j], edges[j + 1]
        return out.reshape(len(Z), fe.sections.count, MAX_WINDOWS, 2)

    def linearize(self, Z, windows) -> _Linear:
        """F, the smooth constraints and the g windows of every section with their gradients, all k stencils in
        one call."""
        k, n = len(Z), self.n
        offsets = np.vstack([np.zeros(n), FD_STEP * np.eye(n)])
        stencil = (Z[:, None, :] + offsets[None]).reshape(-1, n)
        fe = self._evaluate(stencil, windows=np.repeat(windows, n + 1, axis=0))
        F = np.where(fe.valid, np.nan_to_num(fe.objective(self.alpha, self.beta, self.guide), nan=-np.inf), -np.inf)
        cons = (fe.constraints - self.margins) * self.scale  # (k (n + 1), N, constraints)
        g3_limit = self.design.criteria.J0_um + self.margins[constraints.NAMES.index("g3")]
        G = np.concatenate([cons[..., self.smooth], fe.window_min * 1e3 - g3_limit], axis=2).reshape(len(stencil), -1)
        # an empty window holds +inf and never binds; -inf (no exit point) and NaN (no outline) are far violated
        G = np.nan_to_num(G, nan=-1e6, neginf=-1e6, posinf=1e6).reshape(k, n + 1, -1)
        F = F.reshape(k, n + 1)
        violation = fe.violation(self.design.criteria, self.design.gear.module, self.margins).reshape(k, n + 1)[:, 0]
        # a stencil point without an outline (F = -inf, G = -1e6) gives a steep but finite slope
        with np.errstate(invalid="ignore"):
            dF = np.clip(np.nan_to_num((F[:, 1:] - F[:, :1]) / FD_STEP), -MAX_SLOPE, MAX_SLOPE)
        dG = np.clip(np.transpose((G[:, 1:] - G[:, :1]) / FD_STEP, (0, 2, 1)), -MAX_SLOPE, MAX_SLOPE)
        return _Linear(F[:, 0], dF, G[:, 0], dG, violation)

    def step_to(self, x, dF, G, dG, trust) -> np.ndarray:
        """The best step of the linear model in the box of half-width trust * span (elastic constraints)."""
        m, n = len(G), self.n
        cost = np.concatenate([-dF, np.full(m, VIOLATION_PRICE)])
        a_ub = np.hstack([-dG, -np.eye(m)])
        b_ub = G - TARGET_MARGIN_UM
        reach = trust * self.span
        bounds = [(max(self.low[i] - x[i], -reach[i]), min(self.high[i] - x[i], reach[i])) for i in range(n)]
        res = linprog(cost, A_ub=a_ub, b_ub=b_ub, bounds=bounds + [(0.0, None)] * m, method="highs")
        return res.x[:n] if res.status == 0 else np.zeros(n)

    def correction(self, z, G, dG) -> np.ndarray | None:
        """The smallest step (l1 in units of the spans) from z onto its own linearized constraints."""
        m, n = len(G), self.n
        inv = np.diag(1.0 / self.span)
        # variables: step d (n), its size t (n) with |d_i| / span_i <= t_i, slack s (m)
        cost = np.concatenate([np.zeros(n), np.ones(n), np.full(m, VIOLATION_PRICE)])
        a_ub = np.vstack([
            np.hstack([-dG, np.zeros((m, n)), -np.eye(m)]),
            np.hstack([inv, -np.eye(n), np.zeros((n, m))]),
            np.hstack([-inv, -np.eye(n), np.zeros((n, m))]),
        ])  # fmt: skip
        b_ub = np.concatenate([G - TARGET_MARGIN_UM, np.zeros(2 * n)])
        bounds = [(self.low[i] - z[i], self.high[i] - z[i]) for i in range(n)] + [(0.0, None)] * (n + m)
        res = linprog(cost, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")
        return z + res.x[:n] if res.status == 0 else None


def _better(violation_new, F_new, violation_old, F_old):
    """Feasibility first: less violation wins; among feasible designs, larger F."""
    return np.where(violation_old > 0, violation_new < violation_old, (violation_new == 0) & (F_new > F_old))


def refine(problem: SearchProblem, X0, alpha: float, beta: float, theta_step_deg: float = OPTIMIZER_STEP_DEG,
           max_iterations: int = 300, margins=None, guide: float = 0.0) -> Refined:  # fmt: skip
    """Refine every row of X0 (k, n_var) to a local optimum of F on the constraint boundary.

    The starts advance in lockstep, so each iteration is one population call of
    the model for all of them. A start never gets worse (see the module's account).

    Args:
        problem: the free variables, their bounds and the sections.
        X0: starting designs in the problem's free variables, inside or outside the feasible set.
        alpha, beta: weights of F (Phi_a in deg, w0 in mm).
        theta_step_deg: cam-angle grid of the model.
        max_iterations: iterations at most.
        margins: (len(CONSTRAINTS),) safety margins in the constraints' units (Refiner).
        guide: the plateau's slope of FaceEvaluation.objective (0: F itself).
    """
    ref = Refiner(problem, alpha, beta, theta_step_deg, margins, guide)
    X = np.clip(np.array(X0, dtype=float, ndmin=2), ref.low, ref.high)
    k = len(X)
    windows = ref.windows(X)
    lin = ref.linearize(X, windows)
    F, dF, G, dG, violation = (np.array(a) for a in lin)
    trust = np.full(k, START_TRUST)
    running = np.ones(k, dtype=bool)
    pending: dict[int, np.ndarray] = {}  # second-order corrections to try next
    iterations = 0
    for iterations in range(1, max_iterations + 1):
        rows = np.flatnonzero(running)
        if not rows.size:
            break
        corrected = np.array([i in pending for i in rows])
        Z = np.array([pending.pop(i) if i in pending else X[i] + ref.step_to(X[i], dF[i], G[i], dG[i], trust[i])
                      for i in rows])  # fmt: skip
        Z = np.clip(Z, ref.low, ref.high)
        trial = ref.linearize(Z, windows[rows])
        accept = _better(trial.violation, trial.F, violation[rows], F[rows])
        for j, i in enumerate(rows):
            length = float(np.max(np.abs(Z[j] - X[i]) / ref.span))
            if accept[j]:
                X[i], F[i], dF[i], G[i], dG[i], violation[i] = (Z[j], trial.F[j], trial.dF[j], trial.G[j],
                                                                 trial.dG[j], trial.violation[j])  # fmt: skip
                if length > 0.9 * trust[i]:
                    trust[i] = min(2.0 * trust[i], MAX_TRUST)
                continue
            if not corrected[j] and trial.F[j] > F[i] and 0 < trial.violation[j] < CORRECTION_LIMIT_UM:
                z = ref.correction(Z[j], trial.G[j], trial.dG[j])
                if z is not None:
                    pending[i] = z
                    continue
            trust[i] = (length if length > 0 else trust[i]) / 4.0
            if trust[i] < MIN_TRUST:
                running[i] = False
        moved = rows[accept]
        if moved.size:
            # the windows follow the minima of g; the linear model is rebuilt where they changed
            fresh = ref.windows(X[moved])
            changed = moved[np.any(np.abs(fresh - windows[moved]) > 0, axis=(1, 2, 3))]
            windows[moved] = fresh
            if changed.size:
                again = ref.linearize(X[changed], windows[changed])
                F[changed], dF[changed], G[changed], dG[changed], violation[changed] = again
    return Refined(X, F, violation, iterations, ref.evaluations)


#: A constraint is active when its margin is under this fraction of its limit.
ACTIVE_FRACTION = 0.01
#: A variable is on a bound within this fraction of its range.
ON_BOUND = 1e-6
#: A bound binds when widening it gains more than this in F per unit of its variable.
BINDING_GAIN = 1e-3


class Binding(NamedTuple):
    """What holds a design where it is."""

    active: list  # names of the constraints whose margin is under ACTIVE_FRACTION of their limit
    at_bounds: dict  # variable -> "lower" or "upper"
    bound_gain: dict  # variable on a bound -> F gained per unit of widening that bound (0: it does not bind)

    @property
    def binding_bounds(self) -> list:
        """The variables on a bound whose widening would raise F."""
        return [name for name, gain in self.bound_gain.items() if gain > BINDING_GAIN]


def binding(problem: SearchProblem, x, alpha: float, beta: float, theta_step_deg: float = ANALYSIS_STEP_DEG) -> Binding:
    """Active constraints, variables on a bound, and what widening each of those bounds would gain.

    The gains are the multipliers of the bounds in the linear model at x: the
    rate at which F would grow if the bound moved outwards while every active
    constraint still held. A variable on a bound with no gain sits there only
    because F does not depend on it near x.
    """
    design = problem.design
    x = np.asarray(x, dtype=float)
    ref = Refiner(problem, alpha, beta, theta_step_deg)
    fe = problem.evaluate(x, theta_step_deg)
    per_section = np.where(np.isneginf(fe.constraints[0]), -np.inf, fe.constraints[0])
    computed = ~np.all(np.isnan(per_section), axis=0)  # g9 and g10 are NaN where not asked for
    margins = np.full(per_section.shape[1], np.nan)
    margins[computed] = np.nanmin(per_section[:, computed], axis=0)  # worst section
    limits = constraints.limits(design.criteria, design.gear.module)
    floor = 1.0 / constraints.scale_um(design.gear.module)  # 1 um in each constraint's unit, for a zero limit
    mask = constraints.active_mask(design.criteria)
    active = [c.name for i, c in enumerate(constraints.CONSTRAINTS)
              if mask[i] and np.isfinite(margins[i]) and margins[i] < ACTIVE_FRACTION * max(limits[i], floor[i])]  # fmt: skip
    at_bounds = {}
    names = problem.names
    for i, name in enumerate(names):
        if x[i] <= ref.low[i] + ON_BOUND * ref.span[i]:
            at_bounds[name] = "lower"
        elif x[i] >= ref.high[i] - ON_BOUND * ref.span[i]:
            at_bounds[name] = "upper"
    gain = dict.fromkeys(at_bounds, 0.0)
    if at_bounds and fe.feasible[0]:
        lin = ref.linearize(x[None], ref.windows(x[None]))
        m = lin.G.shape[1]
        rows = [names.index(name) for name in at_bounds]
        sides = [1.0 if at_bounds[names[i]] == "upper" else -1.0 for i in rows]
        a_bound = np.zeros((len(rows), len(names)))
        a_bound[np.arange(len(rows)), rows] = sides
        reach = 1e-3 * ref.span
        res = linprog(-lin.dF[0], A_ub=np.vstack([-lin.dG[0], a_bound]),
                      b_ub=np.concatenate([np.maximum(lin.G[0], 0.0), np.zeros(len(rows))]),
                      bounds=list(zip(-reach, reach)), method="highs")  # fmt: skip
        if res.status == 0:
            for j, i in enumerate(rows):
                gain[names[i]] = max(-float(res.ineqlin.marginals[m + j]), 0.0)
    return Binding(active, at_bounds, gain)
