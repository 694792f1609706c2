"""Manufacturing tolerances (hdcad/MODEL.md 9): sampling, perturbed designs, yield and sensitivities.

A tolerance is an interval [lower, upper] in micrometres of one measurable size
of one part. A sample of deviations becomes a sample of perturbed designs (the
mapping of MODEL.md 9, with each sample's own rim thickness), evaluated as one
population by the model: no loop per sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .constraints import NAMES, active_mask
from .design import DISTRIBUTIONS, TOLERANCE_KEYS as KEYS, Design, Tolerances  # noqa: F401  (re-exported)
from .face import Sections, evaluate_face, evaluation_sections
from .meshing import OPTIMIZER_STEP_DEG

#: Quantiles reported of every figure.
QUANTILES = (0.05, 0.50, 0.95)
#: The angular backlash (hdcad/MODEL.md 4) is evaluated on the first ANGULAR_SAMPLES samples, each at
#: ANGULAR_WG_ANGLES wave-generator angles over one pitch of the tooth pattern (its largest is the sample's
#: figure): per sample it costs more than the rest of the model (bench_tolerance.py times the analysis with
#: and without it).
ANGULAR_SAMPLES = 1000
ANGULAR_WG_ANGLES = 4


def perturb(design: Design, X, deviations) -> tuple[np.ndarray, np.ndarray]:
    """The manufactured designs of MODEL.md 9: design vectors (n, k) and rim thicknesses (n,) mm.

    X: one design vector (k,) or one per sample (n, k), the six planar variables first (k = 6, or the whole
    design vector: the taper and crowning are not toleranced); deviations (n, 7) in um.
    """
    gear = design.gear
    m, tan_a = gear.module, np.tan(gear.alpha)
    d = np.atleast_2d(np.asarray(deviations, dtype=float)) * 1e-3  # mm
    ds1, de2, ddf1, dda1, dda2, ddf2, dw0 = d.T
    X = np.asarray(X, dtype=float)
    X = np.broadcast_to(X, (len(d), X.shape[-1])).copy()
    X[:, 0] += ds1 / (2 * m * tan_a)
    X[:, 1] += de2 / (2 * m * tan_a)
    X[:, 2] += (dda1 - ddf1) / (2 * m)  # h1: the tip follows its own drawing, not the root's
    X[:, 3] += (ddf2 - dda2) / (2 * m)  # h2
    X[:, 4] += dw0 / m  # w
    X[:, 5] += (dda2 / 2 - ddf1 / 2 - dw0) / m  # c: the CS tip stays where its drawing puts it
    return X, gear.rim_thickness + ddf1 / 2


class Figures(NamedTuple):
    """Quantiles, mean and standard deviation of one figure over the sample."""

    p05: float
    p50: float
    p95: float
    mean: float
    std: float

    @classmethod
    def of(cls, values) -> "Figures":
        v = np.asarray(values, dtype=float)
        q = np.quantile(v, QUANTILES)
        return cls(float(q[0]), float(q[1]), float(q[2]), float(v.mean()), float(v.std()))


class SampleEvaluation(NamedTuple):
    """Every sample of one design: its Phi_a (deg), feasibility, constraints and clearances, over the sections
    the design is judged at (a face: Phi_a,face, and each constraint and clearance at its worst section)."""

    deviations: np.ndarray  # (n, 7) um
    phi_a_deg: np.ndarray
    delivered_deg: np.ndarray  # Phi_a where every active constraint holds at every section, else 0
    feasible: np.ndarray
    constraints: np.ndarray  # (n, len(CONSTRAINTS)), the worst section's
    min_clearance_um: np.ndarray
    exit_clearance_um: np.ndarray
    w0_mm: np.ndarray


def evaluate_samples(design: Design, X, deviations, theta_step_deg: float = OPTIMIZER_STEP_DEG,
                     sections: Sections | None = None) -> SampleEvaluation:  # fmt: skip
    """The model on the manufactured designs of one or several design vectors (one call for all).

    X (len(VARIABLES),) with deviations (n, 7), or X (k, len(VARIABLES)) with the same deviations for each: then
    every field has k * n rows, design by design. sections: where each sample is judged (MODEL.md 10; the whole
    face of the design if None): a sample fails when any section fails.
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    D = np.asarray(deviations, dtype=float)
    rows = np.repeat(X, len(D), axis=0)
    devs = np.tile(D, (len(X), 1))
    Xp, delta = perturb(design, rows, devs)
    sections = evaluation_sections(design, "face") if sections is None else sections
    fe = evaluate_face(design, Xp, sections, theta_step_deg, rim_thickness=delta)
    phi = np.degrees(fe.phi_a_face)
    feasible = fe.feasible
    return SampleEvaluation(devs, phi, np.where(feasible, phi, 0.0), feasible, fe.constraints.min(axis=1),
                            fe.g_min.min(axis=1) * 1e3, fe.exit_clearance.min(axis=1) * 1e3, fe.w0)  # fmt: skip


def shares(deviations: np.ndarray, values: np.ndarray, keys) -> tuple[dict, float]:
    """First-order variance shares: the squared standardized regression coefficients of a linear fit of
    values on the varying deviations, and the fit's R^2 (MODEL.md 9)."""
    index = [KEYS.index(k) for k in keys]
    y = np.asarray(values, dtype=float)
    ok = np.isfinite(y)
    if not index or ok.sum() < len(index) + 2 or y[ok].std() == 0:
        return dict.fromkeys(KEYS, 0.0), 0.0
    A = deviations[ok][:, index]
    A = (A - A.mean(axis=0)) / A.std(axis=0)
    yy = (y[ok] - y[ok].mean()) / y[ok].std()
    coef, *_ = np.linalg.lstsq(A, yy, rcond=None)
    fit = A @ coef
    r2 = 1.0 - float(np.sum((yy - fit) ** 2) / np.sum(yy**2))
    out = dict.fromkeys(KEYS, 0.0)
    for k, b in zip(keys, coef):
        out[k] = float(b * b)
    return out, r2


@dataclass(frozen=True)
class ToleranceAnalysis:
    """MODEL.md 9's figures of a design under its tolerances."""

    design: Design
    tolerances: Tolerances
    samples: SampleEvaluation
    seed: int
    seconds: float
    angular_arcsec: np.ndarray | None = None  # largest angular backlash of each of the first samples (NaN: overlap)

    @property
    def n(self) -> int:
        return len(self.samples.phi_a_deg)

    @property
    def yield_(self) -> float:
        return float(self.samples.feasible.mean())

    def constraint_failure(self) -> dict:
        """The fraction of samples that fail each active constraint (a sample can fail several)."""
        mask = active_mask(self.design.criteria)
        cons = self.samples.constraints
        return {name: float(np.mean(~(cons[:, i] >= 0))) for i, name in enumerate(NAMES) if mask[i]}

    def worst(self) -> dict:
        """The deviations of the sample with the smallest min clearance, and that clearance."""
        g = np.nan_to_num(self.samples.min_clearance_um, nan=-np.inf)
        i = int(np.argmin(g))
        return {"deviations_um": dict(zip(KEYS, map(float, self.samples.deviations[i]))),
                "min_clearance_um": float(g[i]), "phi_a_deg": float(self.samples.phi_a_deg[i]),
                "feasible": bool(self.samples.feasible[i])}  # fmt: skip

    def to_json(self) -> dict:
        s = self.samples
        keys = self.tolerances.varying
        phi_share, r2_phi = shares(s.deviations, s.phi_a_deg, keys)
        g_share, r2_g = shares(s.deviations, s.min_clearance_um, keys)
        finite_exit = np.where(np.isfinite(s.exit_clearance_um), s.exit_clearance_um, np.nan)
        return {
            "samples": self.n,
            "seed": self.seed,
            "distribution": self.tolerances.distribution,
            "yield": self.yield_,
            "constraint_failure": self.constraint_failure(),
            "phi_a_deg": Figures.of(s.phi_a_deg)._asdict(),
            "delivered_phi_a_deg": Figures.of(s.delivered_deg)._asdict(),
            "min_clearance_um": Figures.of(np.nan_to_num(s.min_clearance_um, nan=-1e3))._asdict(),
            "exit_clearance_um": Figures.of(np.nan_to_num(finite_exit, nan=-1e3))._asdict(),
            "sensitivity": {k: {"phi_a_share": phi_share[k], "min_clearance_share": g_share[k]} for k in KEYS},
            "r2": {"phi_a": r2_phi, "min_clearance": r2_g},
            "worst": self.worst(),
            "angular_backlash_arcsec": self._angular_json(),
            "seconds": self.seconds,
        }

    def _angular_json(self) -> dict | None:
        if self.angular_arcsec is None:
            return None
        a = self.angular_arcsec
        defined = a[np.isfinite(a)]
        figures = Figures.of(defined)._asdict() if defined.size else dict.fromkeys(Figures._fields)
        return {**figures, "samples": int(a.size), "wg_angles": ANGULAR_WG_ANGLES,
                "overlapping": float(np.mean(~np.isfinite(a)))}  # fmt: skip

    def lines(self) -> list[str]:
        j = self.to_json()
        low, high = self.tolerances.bounds()
        lines = [f"hdcad tolerance {self.design.name}: {self.n} samples ({self.tolerances.distribution}, seed {self.seed})"
                 f" in {self.seconds:.1f} s"]  # fmt: skip
        given = ", ".join(f"{k} [{lo:g}, {hi:g}]" for k, lo, hi in zip(KEYS, low, high) if lo or hi)
        lines.append(f"  tolerances (um): {given}" if given else "  no tolerances: every [tolerances] interval is [0, 0]")
        fails = ", ".join(f"{k} {100 * v:.1f} %" for k, v in j["constraint_failure"].items() if v > 0) or "none"
        lines += [f"  yield {100 * j['yield']:.2f} % (every active constraint holds); failing: {fails}"]
        for key, label in (("phi_a_deg", "Phi_a, deg"), ("delivered_phi_a_deg", "delivered Phi_a, deg"),
                           ("min_clearance_um", "min clearance g, um"), ("exit_clearance_um", "g at the exit, um")):  # fmt: skip
            f = j[key]
            lines.append(f"  {label:<22} 5 % {f['p05']:8.3f}   50 % {f['p50']:8.3f}   95 % {f['p95']:8.3f}"
                         f"   mean {f['mean']:8.3f}   std {f['std']:7.3f}")  # fmt: skip
        lines.append(f"  variance shares (first order; R^2 {j['r2']['phi_a']:.3f} for Phi_a, {j['r2']['min_clearance']:.3f}"
                     " for min g):")  # fmt: skip
        for k in self.tolerances.varying:
            v = j["sensitivity"][k]
            lines.append(f"    {k:<24} Phi_a {100 * v['phi_a_share']:5.1f} %   min g {100 * v['min_clearance_share']:5.1f} %")
        a = j["angular_backlash_arcsec"]
        if a is not None and a["p05"] is not None:
            lines.append(f"  {'ang. backlash, arcsec':<22} 5 % {a['p05']:8.3f}   50 % {a['p50']:8.3f}   95 % {a['p95']:8.3f}"
                         f"   mean {a['mean']:8.3f}   std {a['std']:7.3f}   (largest over {a['wg_angles']} wave-generator"
                         f" angles, first {a['samples']} samples; {100 * a['overlapping']:.1f} % overlap at rest)")  # fmt: skip
        w = j["worst"]
        devs = ", ".join(f"{k} {v:+.2f}" for k, v in w["deviations_um"].items() if v)
        lines.append(f"  worst sample: min g {w['min_clearance_um']:.3f} um at {devs or 'no deviation'}")
        return lines


def angular_samples(design: Design, deviations) -> np.ndarray:
    """The largest angular backlash (arcsec, over ANGULAR_WG_ANGLES wave-generator angles) of each manufactured
    design; NaN where its teeth overlap at rest or its outline cannot exist."""
    from .angular import ARCSEC, angular_backlash_population, lipschitz, pattern_pitch_deg
    from .geometry import derive
    from .meshing import pack

    Xp, delta = perturb(design, design.mesh.planar(), deviations)  # the design section's
    geometry = derive(design.gear, Xp, delta)
    valid = np.array([reason is None for reason in geometry.invalid], dtype=bool)
    out = np.full(len(Xp), np.nan)
    if valid.any():
        angles = np.arange(ANGULAR_WG_ANGLES) * pattern_pitch_deg(design.gear.z2) / ANGULAR_WG_ANGLES
        bounds = np.broadcast_to(lipschitz(geometry, design.gear.z1), valid.shape)
        turns = angular_backlash_population(pack(design.gear, geometry)[valid], bounds[valid], angles)
        out[valid] = (turns[:, :, 0] + turns[:, :, 1]).max(axis=1) * ARCSEC
    return out


def analyze_tolerances(design: Design, tolerances: Tolerances, samples: int | None = None, seed: int | None = None,
                       theta_step_deg: float = OPTIMIZER_STEP_DEG, angular: bool = True) -> ToleranceAnalysis:  # fmt: skip
    """MODEL.md 9's tolerance analysis of a design: yield, quantiles, sensitivities, the worst sample, and
    (angular) the angular backlash's quantiles over the first ANGULAR_SAMPLES samples."""
    import time

    start = time.perf_counter()
    seed = tolerances.seed if seed is None else seed
    deviations = tolerances.sample(samples, seed)
    evaluated = evaluate_samples(design, design.mesh.vector(), deviations, theta_step_deg)
    turns = angular_samples(design, deviations[:ANGULAR_SAMPLES]) if angular else None
    return ToleranceAnalysis(design, tolerances, evaluated, seed, time.perf_counter() - start, turns)
