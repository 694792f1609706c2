"""Robust optimization under manufacturing tolerances (hdcad/MODEL.md 9).

The formulation (hdcad's choice; README, "Robust optimization"):

    maximize   R(x) = alpha Q_q(delivered Phi_a) - beta w0(x)
    subject to Y(x) >= y_search

over one fixed sample of deviations drawn from the design's tolerances (common
random numbers: the search sees a deterministic function). Q_q is the q-quantile
(5 % by default) of the delivered meshing interval (0 where a manufactured
drive fails an active constraint) and Y the yield. A yield met on the search's
own sample overfits that sample, so the search asks for more than the target:
y_search = target + RESERVE binomial standard errors of the target on the
search's sample. The result is checked on an independent sample of
CHECK_SAMPLES deviations.

The yield is a count, a step function of x; the search uses a continuous
equivalent, the (1 - y_search)-quantile of each sample's worst constraint
margin in micrometres, M(x): it is >= 0 exactly when at least y_search of the
sample meets every active constraint.

The search removes one variable exactly. A thicker FS tooth (x1) lowers every
clearance the tolerances threaten (g3, g5, g6: the FS solid only grows) and
raises Phi_a (less backlash), while g2, g4 and g7 do not depend on it; so for the
other five variables the best x1 is the largest one with M >= 0, found by
regula falsi on M (monotone where the FS tip thickness g1 does not bind). R of
that x1 is maximised over the five by a compass search (a poll of +-step along
each of them, the step halved when no poll point is better by MIN_GAIN). A plain
penalty search falls onto designs whose Phi_a is 0 (they meet any yield);
this one stays on the yield's boundary, where Phi_a lives.

It starts from the nominal optimum moved inwards by safety margins: each active
constraint's drop at its START_QUANTILE over the sample, as margins of the
nominal refinement (hdcad.model.refine), twice.

Over a face (MODEL.md 10) the search moves the six variables of a section, the
taper and crowning staying the nominal optimum's, and it evaluates the sample to
first order (FirstOrderSamples): every section of every sample at every step
would cost a thousand times more. The last push of x1, the figures on the
search's sample and the independent check use the whole model. Every robust evaluation of
several designs is one population call of the model (designs x samples), so a
distributed engine can take it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .constraints import active_mask, scale_um
from .design import PLANAR, VARIABLES, Design, Mesh
from .meshing import OPTIMIZER_STEP_DEG
from .optimize import GUIDE, local_optimum, optimize
from .problem import SearchProblem
from .face import evaluate_face
from .tolerance import Figures, SampleEvaluation, evaluate_samples

#: Binomial standard errors of the target added to the yield the search asks for on its own sample.
RESERVE = 2.0
#: Size of the independent sample of the check.
CHECK_SAMPLES = 10_000
#: Quantile of each constraint's drop over the sample that makes the safety margins of the start.
START_QUANTILE = 0.005
#: The compass search: first and smallest step (fractions of each range), and the gain in R a poll must beat.
START_STEP, MIN_STEP, MIN_GAIN = 0.01, 2e-4, 1e-3
#: The push of x1: half-width of its bracket about the last x1 (design units) and its regula-falsi steps.
PUSH_BRACKET, PUSH_STEPS = 0.03, 5


@dataclass(frozen=True)
class RobustFigures:
    """The robust figures of designs on one sample."""

    R: np.ndarray  # alpha Q_q(delivered) - beta w0
    quantile_deg: np.ndarray  # Q_q of the delivered Phi_a
    yield_: np.ndarray
    margin_um: np.ndarray  # the (1 - y_search)-quantile of each sample's worst margin, um (>= 0: yield met)


class FirstOrderSamples:
    """evaluate_samples to first order in the deviations: a face's search evaluates each design at every section
    with no deviation and with each varying one alone (a micrometre), and takes every sample's figures from that
    linear model, section by section: Phi_a, each smooth constraint, and g3 as the smallest of its window pieces
    (hdcad.model.refine), each piece linear. The deviations of MODEL.md 9 are a few micrometres, where the model
    is smooth in them except where a section's meshing run appears or vanishes; the robust result is checked on
    an independent sample with the whole model (robust_optimum)."""

    #: Deviation (um) of the one-at-a-time evaluations.
    STEP_UM = 1.0

    def __init__(self, search: SearchProblem):
        from .refine import Refiner

        self.search = search
        self.refiner = Refiner(search, 1.0, 0.0)

    @staticmethod
    def varying(deviations: np.ndarray) -> np.ndarray:
        """The deviations' columns that vary over the sample."""
        return np.flatnonzero(np.ptp(deviations, axis=0) > 0)

    @classmethod
    def rows(cls, deviations: np.ndarray) -> int:
        """A design's cost, in manufactured designs evaluated: with no deviation and with each varying one alone."""
        return 1 + len(cls.varying(deviations))

    def __call__(self, design, X, deviations, theta_step_deg, sections=None) -> SampleEvaluation:
        from .constraints import NAMES
        from .tolerance import perturb

        X = np.atleast_2d(np.asarray(X, dtype=float))
        D = np.asarray(deviations, dtype=float)
        k, n, m = len(X), len(D), D.shape[1]
        varying = self.varying(D)
        basis = np.zeros((1 + len(varying), m))
        basis[1 + np.arange(len(varying)), varying] = self.STEP_UM
        rows = np.repeat(X, len(basis), axis=0)
        Xp, rim = perturb(design, rows, np.tile(basis, (k, 1)))
        self.refiner.step = theta_step_deg
        windows = np.repeat(self.refiner.windows(self.search.free(X)), len(basis), axis=0)
        fe = evaluate_face(design, Xp, sections, theta_step_deg, windows=windows, rim_thickness=rim)
        N = fe.sections.count
        g3 = NAMES.index("g3")
        # per design, section and figure: the value with no deviation and its slope along each varying key
        cons = fe.constraints.reshape(k, len(basis), N, -1)
        pieces = np.nan_to_num(fe.window_min.reshape(k, len(basis), N, -1), posinf=1.0)  # an empty window never binds
        phi = np.degrees(fe.phi_a).reshape(k, len(basis), N)
        exit_g = fe.exit_clearance.reshape(k, len(basis), N)

        def sampled(values):  # (k, 1 + v, N, ...) -> (k, n, N, ...) along the sample's deviations of the varying keys
            slope = (values[:, 1:] - values[:, :1]) / self.STEP_UM
            return values[:, :1] + np.einsum("nv,kv...->kn...", D[:, varying] - basis[0, varying], slope)

        c = sampled(np.where(np.isfinite(cons), cons, -1e3))
        g_min = sampled(pieces).min(axis=-1)  # mm
        c[..., g3] = g_min * 1e3 - design.criteria.J0_um
        phi_n = np.maximum(sampled(phi), 0.0)
        mask = active_mask(design.criteria)
        feasible = np.all(c[..., mask] >= 0.0, axis=(-1, -2))
        phi_face = phi_n @ fe.sections.weights
        w0 = np.repeat(X[:, 4] * design.gear.module, n)
        return SampleEvaluation(np.tile(D, (k, 1)), phi_face.ravel(), np.where(feasible, phi_face, 0.0).ravel(),
                                feasible.ravel(), c.min(axis=2).reshape(k * n, -1), g_min.min(axis=2).ravel() * 1e3,
                                sampled(exit_g).min(axis=2).ravel() * 1e3, w0)  # fmt: skip


class RobustProblem:
    """The robust figures of a design on a fixed sample of deviations (common random numbers), over the search's
    sections (a sample fails where any section fails) and in its free variables."""

    def __init__(self, search: SearchProblem, deviations: np.ndarray, alpha: float, beta: float, quantile: float,
                 yield_search: float, theta_step_deg: float = OPTIMIZER_STEP_DEG, evaluator=None,
                 first_order: bool | None = None):  # fmt: skip
        # first_order (default: over a face): the sample model is FirstOrderSamples, where the whole sample at every
        # section costs too much for a search, else evaluate_samples; evaluator: None to call it here, or an engine
        # that spreads its calls (hdcad.sweep.cluster.ClusterEvaluator), so both search alike
        self.first_order = search.face if first_order is None else first_order
        model = FirstOrderSamples(search) if self.first_order else evaluate_samples
        self.evaluate = model if evaluator is None else evaluator.of(model)
        self.rows_per_design = FirstOrderSamples.rows(deviations) if self.first_order else len(deviations)
        self.search = search
        self.design, self.deviations = design, deviations = search.design, deviations
        self.alpha, self.beta, self.quantile, self.yield_search = alpha, beta, quantile, yield_search
        self.step = theta_step_deg
        self.mask = active_mask(design.criteria)
        self.scale = scale_um(design.gear.module)
        self.evaluations = 0

    def figures(self, Z) -> RobustFigures:
        """Every design of Z (k, n_var; the search's free variables) on the whole sample, in one call of the model."""
        X = self.search.full(Z)
        n = len(self.deviations)
        ev = self.evaluate(self.design, X, self.deviations, self.step, self.search.sections)
        self.evaluations += len(X) * self.rows_per_design
        delivered = ev.delivered_deg.reshape(len(X), n)
        g = np.where(np.isneginf(ev.constraints), -1e3, np.nan_to_num(ev.constraints, nan=-1e3)) * self.scale
        worst = g[:, self.mask].min(axis=1).reshape(len(X), n)
        q = np.quantile(delivered, self.quantile, axis=1)
        w0 = X[:, 4] * self.design.gear.module
        R = self.alpha * q - self.beta * w0
        if self.search.face:  # the plateau's guide of the nominal designs (hdcad.model.optimize)
            nominal = self.search.evaluate(Z)
            R = R + nominal.objective(1.0, 0.0, GUIDE) - nominal.objective(1.0, 0.0)
        return RobustFigures(R, q, ev.feasible.reshape(len(X), n).mean(axis=1),
                             np.quantile(worst, 1.0 - self.yield_search, axis=1))  # fmt: skip

    def drops(self, z) -> np.ndarray:
        """Each active constraint's fall at START_QUANTILE of the sample, from its nominal value (units of g)."""
        ev = evaluate_samples(self.design, self.search.full(z), np.vstack([np.zeros((1, 7)), self.deviations]),
                              self.step, self.search.sections)  # fmt: skip
        cons = np.where(np.isneginf(ev.constraints), -1e3, ev.constraints)[:, self.mask]
        drops = np.zeros(len(self.mask))  # the constraints switched off are not evaluated (NaN): no margin
        drops[self.mask] = np.maximum(cons[0] - np.nanquantile(cons[1:], START_QUANTILE, axis=0), 0.0)
        return drops


@dataclass(frozen=True)
class RobustResult:
    """A robust optimum with its nominal start and the independent check."""

    design: Design  # the robust design's file
    nominal_mesh: Mesh
    search: dict  # its figures on the search's own sample
    check: dict  # on the independent sample
    settings: dict
    evaluations: int
    seconds: float

    def to_json(self) -> dict:
        return {"best": {k: getattr(self.design.mesh, k) for k in VARIABLES},
                "nominal_best": {k: getattr(self.nominal_mesh, k) for k in VARIABLES},
                "search": self.search, "check": self.check, "settings": self.settings,
                "evaluations": self.evaluations, "seconds": self.seconds}  # fmt: skip

    def lines(self) -> list[str]:
        s, c, st = self.search, self.check, self.settings
        m = self.design.mesh
        ok = "meets" if c["yield_meets_target"] else "MISSES"
        return [
            f"hdcad optimize --robust {self.design.name}: maximise {st['alpha']} Q{100 * st['quantile']:g}(delivered Phi_a)"
            f" - {st['beta']} w0 at a yield of at least {100 * st['yield_target']:g} % ({st['search_samples']} common"
            f" samples, searched at {100 * st['yield_search']:.2f} %); {self.evaluations} evaluations in {self.seconds:.0f} s",
            f"  best {' '.join(f'{k}={getattr(m, k):.4f}' for k in VARIABLES)}",
            f"  on the search's sample: yield {100 * s['yield']:.2f} %, delivered Phi_a at {100 * st['quantile']:g} %"
            f" {s['quantile_deg']:.3f} deg, R = {s['R']:.4f}",
            f"  independent check, {c['samples']} samples: yield {100 * c['yield']:.2f} % (+-{100 * c['yield_se']:.2f} %)"
            f" {ok} the target; delivered Phi_a at {100 * st['quantile']:g} % {c['quantile_deg']:.3f} deg; Phi_a median"
            f" {c['phi_a_deg']['p50']:.3f} deg; nominal Phi_a {c['nominal_phi_a_deg']:.3f} deg, w0 {c['w0_mm']:.4f} mm",
        ]  # fmt: skip


def fit_push(problem: RobustProblem, Y: np.ndarray, guess: np.ndarray, low: float, high: float):
    """For each row of Y (k, n_var - 1: the free variables after x1) the largest x1 in [low, high] with M >= 0, and
    its figures.

    Regula falsi on M(x1) from a bracket about the guess, every step one model call for all rows; a row
    without M >= 0 anywhere in the bracket gets R = -inf.
    """

    def margin(x1):
        f = problem.figures(np.column_stack([x1, Y]))
        return f.margin_um, f

    a = np.maximum(guess - PUSH_BRACKET, low)
    b = np.minimum(guess + PUSH_BRACKET, high)
    fa, _ = margin(a)
    fb, _ = margin(b)
    for _ in range(PUSH_STEPS):
        t = np.where(fa > fb, a + fa * (b - a) / np.where(fa > fb, fa - fb, 1.0), 0.5 * (a + b))
        t = np.clip(t, a + 0.02 * (b - a), b - 0.02 * (b - a))
        ft, _ = margin(t)
        inside = ft >= 0
        a, fa = np.where(inside, t, a), np.where(inside, ft, fa)
        b, fb = np.where(inside, b, t), np.where(inside, fb, ft)
    x1 = np.where(fb >= 0, b, a)  # the whole bracket inside: its top
    m, f = margin(x1)
    return x1, np.where(m >= 0, f.R, -np.inf), f


def robust_search(problem: RobustProblem, x0, low, high, max_iterations: int = 200) -> np.ndarray:
    """The compass search over the free variables after x1, x1 pushed to the yield's boundary (module docstring).

    It ends when its step falls below MIN_STEP; max_iterations, a count and not a time so that the result
    does not depend on the machine's load, is a safeguard far above the dozen or so steps it takes on the XB60.
    """
    span = np.where(high > low, high - low, 1.0)
    x1, R, _ = fit_push(problem, x0[None, 1:], np.array([x0[0]]), low[0], high[0])
    best_R, best_y, best_x1 = float(R[0]), x0[1:].copy(), float(x1[0])
    step = START_STEP * span[1:]
    for _ in range(max_iterations):
        if step.max() <= MIN_STEP * span[1:].max():
            break
        Y = np.clip(best_y + np.vstack([np.diag(step), -np.diag(step)]), low[1:], high[1:])
        x1, R, _ = fit_push(problem, Y, np.full(len(Y), best_x1), low[0], high[0])
        i = int(np.argmax(R))
        if R[i] > best_R + MIN_GAIN:
            best_R, best_y, best_x1 = float(R[i]), Y[i], float(x1[i])
        else:
            step = step / 2
    return np.concatenate([[best_x1], best_y])


def robust_optimum(design: Design, alpha: float | None = None, beta: float | None = None,
                   quantile: float | None = None, yield_target: float | None = None, samples: int | None = None,
                   sample_seed: int | None = None, nominal: Mesh | None = None, evaluator=None,
                   **optimizer_settings) -> RobustResult:  # fmt: skip
    """The robust optimum of the module's formulation, with its independent check.

    Args:
        design: with its [tolerances]; every None from its [optimizer] (robust_quantile, robust_yield,
            robust_samples) and [tolerances] (seed).
        quantile: the delivered Phi_a's quantile maximised; yield_target: the yield required.
        samples: the size of the search's common sample; sample_seed: its seed.
        nominal: the nominal optimum to start from (found here by the default optimizer if None).
        evaluator: the engine of the search's population calls (designs x samples): None for this process, or
            hdcad.sweep.cluster.ClusterEvaluator, which spreads them over a Dask cluster, the same model either way.
        optimizer_settings: for that nominal run (seed, population, generations, ...).
    """
    from .design import DesignError

    start = time.perf_counter()
    opt = design.optimizer
    alpha = opt.alpha if alpha is None else alpha
    beta = opt.beta if beta is None else beta
    quantile = opt.robust_quantile if quantile is None else quantile
    yield_target = opt.robust_yield if yield_target is None else yield_target
    samples = opt.robust_samples if samples is None else samples
    tol = design.tolerances
    if not tol.varying:
        raise DesignError("[tolerances]: every interval is [0, 0]; a robust optimum needs the drawing's tolerances")
    seed = tol.seed if sample_seed is None else sample_seed
    evaluations = 0
    if nominal is None:
        result = optimize(design, alpha=alpha, beta=beta, progress=False, **optimizer_settings)
        nominal, evaluations = result.mesh, result.evaluations
    y_search = min(yield_target + RESERVE * math.sqrt(yield_target * (1 - yield_target) / samples), 1.0 - 1.0 / samples)
    # over a face the search moves the six variables of a section: the taper and crowning keep the nominal optimum's
    space = SearchProblem(design.with_mesh(nominal), optimizer_settings.get("objective"), PLANAR)
    problem = RobustProblem(space, tol.sample(samples, seed), alpha, beta, quantile, y_search, evaluator=evaluator)
    low, high = space.low, space.high
    x = space.free(nominal.vector())[0]
    for _ in range(2):  # the start: the nominal optimum inside safety margins
        x, *_, spent = local_optimum(space, x[None], alpha, beta, margins=problem.drops(x), fine=False)
        evaluations += spent
    x = robust_search(problem, x, low, high)
    if problem.first_order:  # the last push of x1 on the whole model, the same sample
        evaluations += problem.evaluations
        problem = RobustProblem(space, problem.deviations, alpha, beta, quantile, y_search, evaluator=evaluator,
                                first_order=False)  # fmt: skip
        x1, _, _ = fit_push(problem, x[None, 1:], x[:1], low[0], high[0])
        x = np.concatenate([x1, x[1:]])
    found = problem.figures(x)
    search = {"yield": float(found.yield_[0]), "quantile_deg": float(found.quantile_deg[0]), "R": float(found.R[0]),
              "yield_margin_um": float(found.margin_um[0])}  # fmt: skip
    fresh = tol.sample(CHECK_SAMPLES, seed + 1_000_003)  # independent of the search's sample
    best_vector = space.full(x)
    check_eval = evaluate_samples(design, best_vector, fresh, OPTIMIZER_STEP_DEG, space.sections)
    nominal_eval = evaluate_samples(design, best_vector, np.zeros((1, 7)), OPTIMIZER_STEP_DEG, space.sections)
    y = float(check_eval.feasible.mean())
    se = math.sqrt(max(yield_target * (1 - yield_target), 1e-12) / CHECK_SAMPLES)
    check = {
        "samples": CHECK_SAMPLES, "yield": y, "yield_se": se, "yield_meets_target": y >= yield_target - 2 * se,
        "quantile_deg": float(np.quantile(check_eval.delivered_deg, quantile)),
        "phi_a_deg": Figures.of(check_eval.phi_a_deg)._asdict(),
        "delivered_phi_a_deg": Figures.of(check_eval.delivered_deg)._asdict(),
        "nominal_phi_a_deg": float(nominal_eval.phi_a_deg[0]), "w0_mm": float(nominal_eval.w0_mm[0]),
        "nominal_feasible": bool(nominal_eval.feasible[0]),
    }  # fmt: skip
    settings = {"alpha": alpha, "beta": beta, "quantile": quantile, "yield_target": yield_target,
                "yield_search": y_search, "search_samples": samples, "seed": seed}  # fmt: skip
    from dataclasses import replace

    best = replace(design.with_mesh(Mesh.from_vector(best_vector[0])), optimizer=replace(opt, alpha=alpha, beta=beta))
    return RobustResult(best, nominal, search, check, settings, evaluations + problem.evaluations + CHECK_SAMPLES,
                        time.perf_counter() - start)  # fmt: skip


@dataclass(frozen=True)
class RobustCases:
    """The robust optimum of each weight case, from that case's nominal optimum."""

    cases: list  # (label, RobustResult)

    def to_json(self) -> list:
        return [{"case": label, **r.to_json()} for label, r in self.cases]

    def lines(self) -> list[str]:
        st = self.cases[0][1].settings
        q = f"{100 * st['quantile']:g} %"
        lines = [f"Robust optimum of each weight case: delivered Phi_a at {q} at a yield of at least"
                 f" {100 * st['yield_target']:g} %, checked on {CHECK_SAMPLES} independent samples",
                 f"{'case':<5} {'beta':>5} | {'R':>7} {'Phi_a ' + q:>13} {'yield':>7} | {'nominal Phi_a':>13} {'w0 mm':>7}"
                 " | x1 x2 h1 h2 w c"]  # fmt: skip
        for label, r in self.cases:
            c, m = r.check, r.design.mesh
            lines.append(f"{label:<5} {r.settings['beta']:>5.1f} | {r.search['R']:>7.3f} {c['quantile_deg']:>13.3f}"
                         f" {100 * c['yield']:>6.2f}% | {c['nominal_phi_a_deg']:>13.3f} {c['w0_mm']:>7.4f} |"
                         f" {m.x1:.4f} {m.x2:.4f} {m.h1:.4f} {m.h2:.4f} {m.w:.4f} {m.c:.4f}")  # fmt: skip
        return lines


def robust_cases(design: Design, cases, evaluator=None) -> RobustCases:
    """The robust optimum of every case of hdcad.model.optimum.weight_cases, each from its nominal optimum."""
    return RobustCases([(case.label, robust_optimum(design, case.alpha, case.beta, nominal=case.optimum.result.mesh,
                                                    evaluator=evaluator)) for case in cases.cases])  # fmt: skip
