"""Ratcheting: the output torque at which the flexspline's teeth ride over the circular spline's
(hdcad/MODEL.md 12.1).

Under torque each lobe's teeth push the two parts apart with the radial component of their flank
forces, P = F_t tan(alpha_c - rho) with rho = atan(mu), T = 2 F_t R_c (R_c the middle of the working
depth on the flexspline tooth, alpha_c the involute's pressure angle there). The flexspline's rim and
the bearing's outer race give way inwards on the balls, the circular spline's ring opens outwards;
the lobe is lost when the separation on the major axis, where the teeth overlap deepest, reaches the
working depth h0 m.

The lobe's load is spread over its engaged arc, the teeth on its loaded side whose tips stand over
the circular spline's tip circle at no load, each tooth's share in proportion to that overlap. Its
radial parts and the tangential parts F_t = P / tan(alpha_c - rho), which open the circular spline's
ring ahead of themselves, deform the two rings by their Fourier series (spread_separation):

- the circular spline: a free ring from its root circle to [cad] cs_outer_diameter over the face width;
- the flexspline: the rim and the outer race bending together (E b (delta^3 + Sb^3) / 12) on the
  balls' secant foundation k_w = Q^(1/3) / (c s), Q the most loaded ball and c Q^(2/3) the Hertz
  approach of its two contacts (hdcad.strength.hertz), s the balls' spacing along the bore.

axis_load_torque is the same lobe with all its load at one point of the axis: the closed forms of
Roark's ring under two opposite loads (table 9.2 case 1) with its hoop's stretch, and Hetenyi's beam
on an elastic foundation for the rim on the balls. It checks the series.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .hertz import Bearing

#: Radial displacement of a thin ring under two opposite loads F, in units of F R^3 / (E I) (Roark).
RING_COMPLIANCE = math.pi / 8.0 - 1.0 / math.pi


@dataclass(frozen=True)
class Support:
    """What holds one lobe's teeth in mesh: the bearing, the rim and race that bend on it, the circular
    spline's ring, and the flanks' friction. Lengths mm, E MPa."""

    bearing: Bearing
    face_width: float
    rim_thickness: float
    bore_diameter: float
    cs_outer_radius: float
    E_mpa: float
    friction: float

    @cached_property
    def approach_constant(self) -> float:
        """c of the ball's approach between its races, delta = c Q^(2/3) (solved once: the searches call it often)."""
        return self.bearing.approach(1.0)

    @property
    def ball_spacing(self) -> float:
        """The balls' spacing along the bore (mm)."""
        return math.pi * self.bore_diameter / self.bearing.balls

    @property
    def bending_stiffness(self) -> float:
        """E I (N mm^2) of the rim and the outer race bending together (unbonded: the sum of the two)."""
        t, s = self.rim_thickness, self.bearing.race_thickness
        return self.E_mpa * self.face_width * (t**3 + s**3) / 12.0


def support_of(design, sizes) -> Support:
    """The support of a design's lobes: its bearing ([cad] balls, ball_diameter), rim, CS ring and friction."""
    gear, mat = design.gear, design.material
    bearing = Bearing(gear.bore_diameter, gear.bearing_thickness, sizes.balls, sizes.ball_diameter,
                      mat.E_gpa * 1e3, mat.nu)  # fmt: skip
    return Support(bearing, sizes.face_width, gear.rim_thickness, gear.bore_diameter, sizes.cs_outer_diameter / 2.0,
                   mat.E_gpa * 1e3, mat.friction)  # fmt: skip


def contact_radius(geometry, module: float) -> np.ndarray:
    """R_c: the middle of the working depth on the flexspline's tooth (mm)."""
    return np.asarray(geometry.ra1, dtype=float) - 0.5 * np.asarray(geometry.h0, dtype=float) * module


def contact_angle(geometry, module: float) -> np.ndarray:
    """alpha_c: the flexspline involute's pressure angle at R_c (rad)."""
    return np.arccos(np.clip(geometry.rb1 / contact_radius(geometry, module), -1.0, 1.0))


def cs_ring_stiffness(support: Support, rf2) -> np.ndarray:
    """k_cs (N/mm): the circular spline's ring from its root circle rf2 to its outside, under two opposite loads:
    its bending (Roark) and its hoop's stretch under their mean, P / (pi R) a unit length all round, in series."""
    rf2 = np.asarray(rf2, dtype=float)
    t = np.maximum(support.cs_outer_radius - rf2, 1e-6)
    R = 0.5 * (support.cs_outer_radius + rf2)
    E, b = support.E_mpa, support.face_width
    return 1.0 / (RING_COMPLIANCE * R**3 / (E * b * t**3 / 12.0) + R / (math.pi * E * b * t))


def ball_load(support: Support, P) -> np.ndarray:
    """Q (N): the most loaded ball under a lobe's radial load P (N) through the rim and race on the balls."""
    P = np.asarray(P, dtype=float)
    c = support.approach_constant
    s = support.ball_spacing
    Q = (0.5 * P * s * (4.0 * c * s * support.bending_stiffness) ** -0.25) ** (12.0 / 11.0)
    return np.minimum(Q, P)


def separation(support: Support, P, rf2) -> np.ndarray:
    """delta (mm): how far a lobe's radial load P (N) pushes the two parts apart."""
    c = support.approach_constant
    return c * ball_load(support, P) ** (2.0 / 3.0) + np.asarray(P, dtype=float) / cs_ring_stiffness(support, rf2)


def ride_over_load(support: Support, depth, rf2) -> np.ndarray:
    """P (N) per lobe whose separation is the working depth (mm): bisection in log P (separation is monotone)."""
    depth = np.asarray(depth, dtype=float)
    lo = np.full(np.broadcast(depth, rf2).shape, -3.0)
    hi = np.full_like(lo, 8.0)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        over = separation(support, 10.0**mid, rf2) > depth
        hi = np.where(over, mid, hi)
        lo = np.where(over, lo, mid)
    return np.where(depth > 0, 10.0 ** (0.5 * (lo + hi)), 0.0)


def axis_load_torque(support: Support, geometry, module: float) -> np.ndarray:
    """The ratcheting torque (N m) of designs (Geometry arrays or Geometry.at floats) with each lobe's load at one
    point of the axis, the closed forms; inf where the flanks' friction angle reaches their pressure angle (the
    teeth cannot be wedged apart)."""
    alpha_c = contact_angle(geometry, module)
    wedge = alpha_c - math.atan(support.friction)
    P = ride_over_load(support, np.asarray(geometry.h0, dtype=float) * module, geometry.rf2)
    with np.errstate(divide="ignore"):
        F_t = np.where(wedge > 0, P / np.tan(np.maximum(wedge, 1e-12)), np.inf)
    return 2.0 * F_t * contact_radius(geometry, module) / 1e3


#: Cam angles over the quarter turn from the major axis on which each lobe's load is spread (its engaged arc,
#: where the teeth overlap at no load, is part of it), 0.95 deg apart, under half the teeth's pitch.
ARC_POINTS = 96
#: The rings' even Fourier modes n = 2, 4, ... 2 RING_MODES: a mode's share falls as n^-4, and doubling them
#: moves the torque by under 0.1 % (tests/test_strength.py).
RING_MODES = 48
#: The fixed point on the most loaded ball's load, whose secant sets the balls' foundation: its relative change
#: on the last pass. The rim's give goes as the foundation to the -3/4 (Hetenyi) and the foundation as Q^(1/3),
#: so the next pass's load goes as Q^(1/12): each pass cuts the error about twelvefold.
BALL_LOAD_TOLERANCE = 1e-6


def ring_opening(at, load_at, radial, tangential, R, EI, k, EA) -> np.ndarray:
    """Radial displacement (mm, away from the other part) at polar angles `at` (n, m) of n thin rings of radius R
    (mm), bending stiffness EI (N mm^2) and stretching stiffness EA (N) on a Winkler foundation k (N/mm^2; 0: a
    free ring), under loads at polar angles `load_at` (n, j): `radial` N pressing the ring away from the other part
    and `tangential` N in the sense of growing angle, and the same again on the opposite lobe. The thin
    inextensional ring's Fourier series over the even modes: mode n of a radial load opens it by
    R^3 / (pi (E I (n^2 - 1)^2 + k R^4)) of the load's cosine, a tangential load's by 1/n of that, turned a quarter
    period; plus the hoop's uniform stretch under the two lobes' mean radial load. It gives Roark's ring under two
    opposite loads and, on a stiff foundation, Hetenyi's beam (tests/test_strength.py)."""
    return RingLoads(at, load_at, radial, tangential).opening(R, EI, k, EA)


class RingLoads:
    """Loads on n rings and the angles their openings are wanted at, resolved into the rings' even modes once: the
    openings of rings of any stiffness and foundation under them are then sums over the modes (ring_opening)."""

    def __init__(self, at, load_at, radial, tangential):
        same = load_at is at  # the loads' own points: their modes' sines and cosines serve both
        at, load_at, radial, tangential = (np.asarray(v, dtype=float) for v in (at, load_at, radial, tangential))
        self.modes = n = 2.0 * np.arange(1, RING_MODES + 1)
        cos_load, sin_load = np.cos(load_at[..., None] * n), np.sin(load_at[..., None] * n)
        A, B = np.einsum("ij,ijn->in", radial, cos_load), np.einsum("ij,ijn->in", radial, sin_load)
        At, Bt = np.einsum("ij,ijn->in", tangential, cos_load), np.einsum("ij,ijn->in", tangential, sin_load)
        self.cosine, self.sine = A - Bt / n, B + At / n  # of each mode's opening, per unit compliance
        if same:
            self.cos_at, self.sin_at = cos_load, sin_load
        else:
            self.cos_at, self.sin_at = np.cos(at[..., None] * n), np.sin(at[..., None] * n)
        self.mean = radial.sum(axis=1, keepdims=True)

    def opening(self, R, EI, k, EA) -> np.ndarray:
        """The rings' radial displacements (mm, away from the other part) at the angles, (n, m)."""
        R, EI, k, EA = (np.asarray(v, dtype=float)[..., None] for v in np.broadcast_arrays(R, EI, k, EA))
        n = self.modes
        C = 2.0 * R**3 / (math.pi * (EI * (n**2 - 1.0) ** 2 + k * R**4))  # both lobes: even modes double
        w = np.einsum("in,imn->im", C * self.cosine, self.cos_at) + np.einsum("in,imn->im", C * self.sine, self.sin_at)
        return w + self.mean / (math.pi * R * (EA / R**2 + k))


def engaged_arc(gear, geometry) -> tuple[np.ndarray, np.ndarray]:
    """The polar angles (rad) of ARC_POINTS teeth tips from the major axis over the lobe's loaded side and the depth
    (mm) each stands over the circular spline's effective tip circle at no load, 0 where it stands clear; (n, m)
    for designs of Geometry arrays, (1, m) for Geometry.at floats."""
    from ..model.meshing import tip_overlaps

    angle, depth = tip_overlaps(gear, geometry, -np.linspace(0.0, 0.5 * math.pi, ARC_POINTS))
    return angle, np.maximum(depth, 0.0)


@dataclass(frozen=True)
class SpreadLobe:
    """One lobe at its ride-over, spread over its engaged arc (arrays over designs, (n,) or (n, m))."""

    torque_nm: np.ndarray
    lobe_load_n: np.ndarray  # the lobe's radial load, P
    ball_load_n: np.ndarray  # the most loaded ball, Q
    at: np.ndarray  # the tips' polar angles, rad
    share: np.ndarray  # each point's share of P
    cs_opening_mm: np.ndarray  # the circular spline's ring, outwards, at each point
    fs_give_mm: np.ndarray  # the rim and race on the balls, inwards, at each point


def spread_lobe(support: Support, gear, geometry) -> SpreadLobe:
    """The lobes of designs (Geometry arrays or Geometry.at floats) at their ride-over, the load spread over each
    engaged arc (hdcad/MODEL.md 12.1)."""
    module = gear.module
    at, depth = engaged_arc(gear, geometry)
    total = depth.sum(axis=1, keepdims=True)
    share = np.divide(depth, total, out=np.zeros_like(depth), where=total > 0)
    wedge = np.atleast_1d(contact_angle(geometry, module)) - math.atan(support.friction)
    cot = 1.0 / np.tan(np.maximum(wedge, 1e-12))
    rf2 = np.broadcast_to(np.asarray(geometry.rf2, dtype=float), (at.shape[0],))
    # the axis's depth alone: a point near the arc's end whose separation passes its few micrometres has ridden out
    # with its small share, which leaves the lobe in mesh (the check that none nearer the axis has: the tests)
    on_axis = np.zeros_like(depth)
    on_axis[:, 0] = depth[:, 0]
    P, Q, cs, fs = ride_over(support, at, share, share * cot[:, None], on_axis, rf2)
    with np.errstate(invalid="ignore"):
        torque = np.where(wedge > 0, 2.0 * P * cot * np.atleast_1d(contact_radius(geometry, module)) / 1e3, np.inf)
    return SpreadLobe(torque, P, Q, at, share, cs, fs)


def ride_over(support: Support, at, radial, tangential, depth, rf2):
    """(P, Q, CS opening, FS give) of lobes whose radial load P (N) is spread in the shares `radial` (n, m; summing
    to 1) over the polar angles `at` (n, m), with tangential loads `tangential` (n, m) times P in the sense of
    growing angle, at the P where the first point's separation reaches its depth `depth` (n, m; mm, 0 where a
    point stands clear at no load): the CS ring from its root circle rf2 (n,) out, the rim and race on the
    balls' secant foundation at the most loaded ball's load Q."""
    n = at.shape[0]
    E, b = support.E_mpa, support.face_width
    cs_outer = np.broadcast_to(np.asarray(support.cs_outer_radius, dtype=float), (n,))
    t = np.maximum(cs_outer - rf2, 1e-6)
    loads = RingLoads(at, at, radial, tangential)
    cs = loads.opening(0.5 * (cs_outer + rf2), E * b * t**3 / 12.0, 0.0, E * b * t)
    rim = support.rim_thickness + support.bearing.race_thickness
    c, s, EI = support.approach_constant, support.ball_spacing, support.bending_stiffness
    R = 0.5 * support.bore_diameter
    engaged = depth > 0
    loaded = engaged.any(axis=1)
    Q = np.full(n, 1e3)
    for _ in range(40):  # the balls' secant foundation and the most loaded ball's load, to their fixed point
        k_w = Q ** (1.0 / 3.0) / (c * s)
        fs = loads.opening(R, EI, k_w, E * b * rim)
        separation = cs + fs
        opening = engaged & (separation > 0)
        ratio = np.divide(depth, separation, out=np.full(depth.shape, np.inf), where=opening)
        P = np.where(loaded, ratio.min(axis=1, initial=np.inf), 0.0)
        P = np.where(np.isfinite(P), P, 0.0)
        # at most the lobe's load: where the balls' foundation is stiffer than the rim spreads (beta s / 2 > 1) the
        # ball under the load takes it alone, as ball_load has it
        Q_new = np.where(loaded, np.clip(k_w * s * fs.max(axis=1) * P, 1e-9, np.maximum(P, 1e-9)), Q)
        done = np.all(np.abs(Q_new / Q - 1.0) < BALL_LOAD_TOLERANCE)
        Q = Q_new
        if done:
            break
    return P, np.where(loaded, Q, 0.0), cs * P[:, None], fs * P[:, None]


@dataclass(frozen=True)
class RingsRideOver:
    """The estimate's rings under given tooth forces (rings_ride_over): the scale of the forces at which the first
    tooth's separation reaches its depth, that tooth, and the torque of the scaled tangential forces."""

    scale: float
    at_rad: float
    torque_nm: float


def rings_ride_over(support: Support, gear, geometry, at, radial_n, tangential_n) -> RingsRideOver:
    """Where the estimate's rings (ride_over) let a lobe's given tooth forces ride over: forces on the circular
    spline at polar angles `at` (rad, from the lobe's axis), `radial_n` outwards and `tangential_n` in the sense of
    growing angle (N; each tooth's force, friction in), scaled until the first tooth's separation reaches its
    depth at no load (its tip over the circular spline's effective tip circle, on either side of the axis); the
    torque is the scaled tangential forces' at R_c on both lobes, as the estimate's. The check of the rings on a
    loaded model's own forces: the FE's at its peak (hdcad.fem.ratchet)."""
    from ..model.meshing import tip_overlaps

    at, radial, tangential = (np.asarray(v, dtype=float) for v in (at, radial_n, tangential_n))
    theta = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 4 * ARC_POINTS + 1)
    angle, depth = tip_overlaps(gear, geometry, theta)
    order = np.argsort(angle[0])
    depth_at = np.maximum(np.interp(at, angle[0][order], depth[0][order]), 0.0)
    P0 = float(radial.sum())
    P, _, cs, fs = ride_over(support, at[None], radial[None] / P0, tangential[None] / P0, depth_at[None],
                             np.atleast_1d(np.asarray(geometry.rf2, dtype=float)))  # fmt: skip
    scale = float(P[0]) / P0
    left = np.where(depth_at > 0, depth_at - (cs + fs)[0], np.inf)  # the depth each tooth has left at that load
    first = int(np.argmin(left))
    torque = 2.0 * scale * float(tangential.sum()) * float(contact_radius(geometry, gear.module)) / 1e3
    return RingsRideOver(scale, float(at[first]), torque)


def ratcheting_torque(support: Support, gear, geometry) -> np.ndarray:
    """The ratcheting torque (N m) of designs (Geometry arrays, (n,); Geometry.at floats, a float array of shape
    ()), the lobes' loads spread over their engaged arcs; inf where the flanks' friction angle reaches their
    pressure angle (the teeth cannot be wedged apart)."""
    torque = spread_lobe(support, gear, geometry).torque_nm
    return torque if isinstance(geometry.a, np.ndarray) else torque[0]
