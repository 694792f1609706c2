"""Backlash, meshing interval, constraints and objective of whole populations.

``evaluate(gear, X, criteria)`` is the model's one entry point for many designs:
it derives the geometry (MODEL.md 2), runs the compiled kernels over designs x
cam angles (MODEL.md 3-6) and returns plain arrays. Internally lengths are mm
and angles radians; the Evaluation fields say their units.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from scipy.special import ellipe

from . import _kernels as kern
from .constraints import active_mask, limits, scale_um
from .design import Criteria, Gear
from .geometry import Geometry, derive, half_angle

#: Cam-angle grid of the analysis (MODEL.md: Phi_a and g3 found on at most 0.05 deg).
ANALYSIS_STEP_DEG = 0.05
#: Grid of the optimizer (the seed's 0.25 deg); run ends and the g minimum are
#: still refined by root finding and bracketing, so only features narrower than
#: the step can be missed. The chosen design is re-analysed on the 0.05 deg grid.
OPTIMIZER_STEP_DEG = 0.25
#: Without curves, g is computed exactly only where its radial gap bound is
#: below J0 + this margin (mm), so g_min is exact wherever it can decide g3.
G_SKIP_MARGIN_MM = 0.05

def theta_grid(step_deg: float) -> np.ndarray:
    """Cam angles 0..90 deg inclusive with at most the given step, in radians."""
    if not step_deg > 0:
        raise ValueError(f"theta step = {step_deg}: must be positive")
    n = int(math.ceil(90.0 / step_deg - 1e-9)) + 1
    return np.radians(np.linspace(0.0, 90.0, n))


def pack(gear: Gear, geometry: Geometry) -> np.ndarray:
    """Kernel parameter rows (n, NPARAM) from the derived geometry."""
    n = geometry.a.shape[0]
    p = np.empty((n, kern.NPARAM))
    m_ell = 1.0 - (geometry.b / geometry.a) ** 2
    p[:, kern.Z1] = gear.z1
    p[:, kern.Z2] = gear.z2
    p[:, kern.A] = geometry.a
    p[:, kern.B] = geometry.b
    p[:, kern.M_ELL] = m_ell
    p[:, kern.E_ELL] = ellipe(m_ell)
    p[:, kern.H] = geometry.H
    p[:, kern.R_NEUTRAL] = geometry.r
    p[:, kern.RB1] = geometry.rb1
    p[:, kern.K1] = geometry.K1
    p[:, kern.RF1] = geometry.rf1
    p[:, kern.RA1] = geometry.ra1
    p[:, kern.RA1E] = geometry.ra1_eff
    p[:, kern.RF1E] = geometry.rf1_eff
    p[:, kern.RB2] = geometry.rb2
    p[:, kern.K2] = geometry.K2
    p[:, kern.RA2] = geometry.ra2
    p[:, kern.RA2E] = geometry.ra2_eff
    p[:, kern.RF2] = geometry.rf2
    p[:, kern.RF2E] = geometry.rf2_eff

    g = geometry
    fs_half = lambda R: half_angle(g.K1, g.rb1, R)
    cs_half = lambda R: half_angle(g.K2, g.rb2, R)
    p[:, kern.H_RA1] = fs_half(g.ra1)
    p[:, kern.H_RF1] = fs_half(g.rf1)
    p[:, kern.H_RA1E] = fs_half(g.ra1_eff)
    p[:, kern.H_RF1E] = fs_half(g.rf1_eff)
    p[:, kern.H_RA2] = cs_half(g.ra2)
    p[:, kern.H_RF2] = cs_half(g.rf2)
    p[:, kern.H_RA2E] = cs_half(g.ra2_eff)
    p[:, kern.H_RF2E] = cs_half(g.rf2_eff)

    def polar(R, ang, x_col, y_col):
        p[:, x_col] = R * np.sin(ang)
        p[:, y_col] = R * np.cos(ang)

    fs_lo = np.maximum(g.rf1_eff, g.rb1)
    polar(fs_lo, fs_half(fs_lo), kern.FS_LO_X, kern.FS_LO_Y)
    polar(g.ra1_eff, p[:, kern.H_RA1E], kern.FS_HI_X, kern.FS_HI_Y)
    polar(g.rf1, np.pi / gear.z1, kern.FS_ROOT_END_X, kern.FS_ROOT_END_Y)
    polar(g.rf1_eff, g.K1, kern.FS_RADIAL_X, kern.FS_RADIAL_Y)
    cs_lo = np.maximum(g.ra2_eff, g.rb2)
    polar(cs_lo, cs_half(cs_lo), kern.CS_LO_X, kern.CS_LO_Y)
    polar(g.rf2_eff, p[:, kern.H_RF2E], kern.CS_HI_X, kern.CS_HI_Y)
    polar(g.ra2, np.pi / gear.z2, kern.CS_TIP_END_X, kern.CS_TIP_END_Y)
    # the involute's generating line at the tip, pointing out of the tooth
    roll = np.sqrt(np.maximum(g.ra1_eff**2 - g.rb1**2, 0.0)) / g.rb1
    p[:, kern.TIP_NORMAL_X] = np.cos(g.K1 - roll)
    p[:, kern.TIP_NORMAL_Y] = -np.sin(g.K1 - roll)
    p[:, kern.CS_ROLL_LO] = np.sqrt(np.maximum(cs_lo**2 / g.rb2**2 - 1.0, 0.0))
    p[:, kern.CS_ROLL_HI] = np.sqrt(np.maximum(g.rf2_eff**2 / g.rb2**2 - 1.0, 0.0))
    p[:, kern.COS_PITCH] = np.cos(2 * np.pi / gear.z2)
    p[:, kern.SIN_PITCH] = np.sin(2 * np.pi / gear.z2)
    return p


class Evaluation(NamedTuple):
    """Results for n designs (arrays of length n; curves (n, len(theta)))."""

    geometry: Geometry
    theta: np.ndarray  # rad
    backlash: np.ndarray | None  # c(theta), mm, NaN where undefined
    clearance: np.ndarray | None  # g(theta), mm
    phi_a: np.ndarray  # rad, exact
    phi_a_total: np.ndarray  # rad
    phi_a_step: np.ndarray  # rad, the seed's count on the 0.25 deg grid
    run_start: np.ndarray  # rad, first run (NaN if none)
    run_end: np.ndarray
    theta_peak: np.ndarray  # rad
    theta_exit: np.ndarray  # rad, NaN if the FS tip never clears the CS tip
    exit_clearance: np.ndarray  # g(theta_x), mm (-inf if no exit point)
    g_min: np.ndarray  # min of g over [0, 90 deg], mm; without curves a lower bound where above J0 + G_SKIP_MARGIN_MM
    c_low: np.ndarray  # smallest c on the grid up to theta_peak, mm (inf where c is undefined there): a search's guide
    theta_g_min: np.ndarray  # rad
    constraints: np.ndarray  # (n, len(CONSTRAINTS)) of constraints.CONSTRAINTS in their units (NaN for invalid designs)
    valid: np.ndarray  # bool: the tooth outlines exist
    feasible: np.ndarray  # bool: valid and every active constraint >= 0
    window_min: np.ndarray  # (n, len(windows)) min of g over each cam-angle window, mm

    def objective(self, alpha: float, beta: float) -> np.ndarray:
        """F = alpha Phi_a[deg] - beta w0[mm] (MODEL.md 5)."""
        return alpha * np.degrees(self.phi_a) - beta * self.geometry.w0

    def violation(self, criteria: Criteria, module: float, margins=None) -> np.ndarray:
        """Total constraint violation in micrometres (sum over the violated active constraints).

        Each constraint is turned into micrometres by its row of the constraints
        table (mm x 1000, modules x 1000 m); a missing exit point (g5 = -inf)
        counts 1000 um and a design whose outline cannot exist counts more than
        any valid design. margins (len(CONSTRAINTS),), in the constraints' units, asks g >= margin
        instead of g >= 0 (a robust design's safety margins).
        """
        shifted = self.constraints if margins is None else self.constraints - np.asarray(margins, dtype=float)
        g = shifted * scale_um(module)
        v = np.where(np.isneginf(g), 1e3, np.maximum(-np.nan_to_num(g, nan=0.0, neginf=0.0), 0.0))
        return np.where(self.valid, v[:, active_mask(criteria)].sum(axis=1), 1e9)


def evaluate(
    gear: Gear,
    X,
    criteria: Criteria = Criteria(),
    theta_step_deg: float = ANALYSIS_STEP_DEG,
    keep_curves: bool = True,
    windows: np.ndarray | None = None,
    rim_thickness: np.ndarray | None = None,
    strength=None,
) -> Evaluation:
    """Evaluate the designs X (n, 6) on a cam-angle grid of the given step.

    windows, cam-angle intervals (lo, hi) in rad, (k, 2) for every design or
    (n, k, 2) per design (lo > hi: no window), asks for the minimum of g over
    each of them (Evaluation.window_min): the separate local minima of g whose
    smallest one is g3, each a smooth function of the design. rim_thickness
    (n,) gives each design its own rim (geometry.derive). strength: the columns of g9 and g10 as a function of
    (geometry, Phi_a in rad), hdcad.strength.constraints.strength_columns of the design; None leaves them NaN,
    which only a design whose criteria set neither may do.
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    geometry = derive(gear, X, rim_thickness)
    n = X.shape[0]
    valid = np.array([reason is None for reason in geometry.invalid], dtype=bool)
    thetas = theta_grid(theta_step_deg)
    params = pack(gear, geometry)
    jm = criteria.Jm_um * 1e-3
    # Without curves only the minimum of g matters, and only where it can decide
    # g3: angles whose radial gap bound already exceeds J0 by G_SKIP_MARGIN_MM
    # skip the exact clearance (about 40 % of the grid).
    g_skip = np.inf if keep_curves else criteria.J0_um * 1e-3 + G_SKIP_MARGIN_MM

    windows = np.zeros((0, 2)) if windows is None else np.asarray(windows, dtype=float)
    windows = np.broadcast_to(windows, (n, *windows.shape[-2:]))
    win_lo = windows[..., 0]
    win_hi = windows[..., 1]

    out = np.full((n, kern.NOUT), np.nan)
    c_curves = np.full((n, thetas.size), np.nan)
    g_curves = np.full((n, thetas.size), np.nan)
    window_min = np.full(win_lo.shape, np.nan)
    rows = np.flatnonzero(valid)
    if rows.size:
        sub_out = np.empty((rows.size, kern.NOUT))
        sub_c = np.empty((rows.size, thetas.size))
        sub_g = np.empty((rows.size, thetas.size))
        sub_win = np.empty((rows.size, win_lo.shape[1]))
        with numba.parallel_chunksize(kern.PARALLEL_CHUNK):
            kern.evaluate_population(
                np.ascontiguousarray(params[rows]), thetas, kern.grid_arc_nodes(thetas), jm, g_skip,
                np.ascontiguousarray(win_lo[rows]), np.ascontiguousarray(win_hi[rows]), sub_c, sub_g, sub_out, sub_win,
            )
        out[rows] = sub_out
        c_curves[rows] = sub_c
        g_curves[rows] = sub_g
        window_min[rows] = sub_win

    # the limited quantities in the table's order and units, less their limits
    # g8: each tip's radial clearance at the other part's root circle on the major axis, where the tip goes
    # deepest: the root fillets of the solids lie there, which the outlines of MODEL.md 2 leave out
    root_clearance = np.minimum(geometry.rf2 - geometry.ra1_eff - geometry.w0,
                                geometry.ra2_eff - geometry.rf1 - geometry.w0) / gear.module  # fmt: skip
    if strength is None:
        if criteria.strength:
            raise ValueError("criteria set g9 or g10: evaluate needs their strength columns")
        ratchet = safety = np.full(n, np.nan)
    else:
        ratchet, safety = strength(geometry, np.nan_to_num(out[:, kern.OUT_PHI_A], nan=0.0))
    quantities = np.column_stack([
        geometry.tip_thickness_fs, geometry.tip_thickness_cs, out[:, kern.OUT_G_MIN] * 1e3, geometry.h0,
        out[:, kern.OUT_EXIT_G] * 1e3, geometry.root_space_fs, geometry.root_space_cs, root_clearance,
        ratchet, safety,
    ])  # fmt: skip
    cons = quantities - limits(criteria, gear.module)
    cons[~valid] = np.nan
    feasible = valid & np.all(cons[:, active_mask(criteria)] >= 0.0, axis=1)

    return Evaluation(
        geometry=geometry,
        theta=thetas,
        backlash=c_curves if keep_curves else None,
        clearance=g_curves if keep_curves else None,
        phi_a=out[:, kern.OUT_PHI_A],
        phi_a_total=out[:, kern.OUT_PHI_TOTAL],
        phi_a_step=out[:, kern.OUT_PHI_STEP],
        run_start=out[:, kern.OUT_RUN_START],
        run_end=out[:, kern.OUT_RUN_END],
        theta_peak=out[:, kern.OUT_PEAK],
        theta_exit=out[:, kern.OUT_THETA_X],
        exit_clearance=out[:, kern.OUT_EXIT_G],
        g_min=out[:, kern.OUT_G_MIN],
        c_low=out[:, kern.OUT_C_LOW],
        theta_g_min=out[:, kern.OUT_THETA_G_MIN],
        constraints=cons,
        valid=valid,
        feasible=feasible,
        window_min=window_min,
    )


def curves(gear: Gear, X, theta_rad) -> tuple[np.ndarray, np.ndarray]:
    """c(theta) and g(theta) in mm of designs X at arbitrary cam angles (rad)."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    geometry = derive(gear, X)
    params = pack(gear, geometry)
    theta_rad = np.ascontiguousarray(np.atleast_1d(np.asarray(theta_rad, dtype=float)))
    c_out = np.empty((X.shape[0], theta_rad.size))
    g_out = np.empty_like(c_out)
    with numba.parallel_chunksize(kern.PARALLEL_CHUNK):
        kern.curves_at(params, theta_rad, c_out, g_out)
    return c_out, g_out


def tip_overlaps(gear: Gear, geometry: Geometry, theta_rad) -> tuple[np.ndarray, np.ndarray]:
    """The FS teeth of cam angles theta_rad (m,) at no load: their tips' polar angles (rad) in the wave generator's
    frame (MODEL.md 3: the CS space's phi and the tip's angle within it) and how far (mm) each tip, at its effective
    radius, stands over the CS's effective tip circle (negative: clear of it); (n, m) for geometry's n designs
    (Geometry arrays, or Geometry.at floats: n = 1)."""
    geometry = geometry.as_population()
    params = pack(gear, geometry)
    theta_rad = np.asarray(theta_rad, dtype=float)
    thetas = np.ascontiguousarray(np.broadcast_to(theta_rad, (params.shape[0], theta_rad.size)))
    angle, radius = kern.tip_points(params, thetas)
    return angle, radius - np.minimum(params[:, kern.RA2], params[:, kern.RA2E])[:, None]
