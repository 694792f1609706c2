"""Ratcheting: the output torque at which the flexspline's teeth ride over the circular spline's
(hdcad/MODEL.md 12.1). What holds a lobe's teeth in mesh, and how the parts give under the teeth's forces.

Under torque each tooth's flank force pushes the two parts apart by its radial component, F_t tan(alpha_c - rho)
with rho = atan(mu), alpha_c the involute's pressure angle at R_c (the middle of the working depth on the
flexspline tooth). The flexspline's rim and the bearing's outer race give way inwards on the balls, the circular
spline's ring opens outwards:

- the circular spline: a free ring from its root circle to [cad] cs_outer_diameter over the face width;
- the flexspline: the rim and the outer race bending together (E b (delta^3 + Sb^3) / 12) on the balls' secant
  foundation k_w = Q^(1/3) / (c s), Q the most loaded ball and c Q^(2/3) the Hertz approach of its two contacts
  (hdcad.strength.hertz), s the balls' spacing along the bore.

Both deform by the thin ring's Fourier series (ring_opening). The estimate (ratcheting_torque) winds the lobe
up tooth by tooth on these rings (hdcad.strength.lobe_contact). ride_over asks where given tooth forces, scaled,
bring a tooth to its depth: the check of the rings on the FE's own forces (rings_ride_over). axis_load_torque is
the lobe with all its load at one point of the axis: the closed forms of Roark's ring under two opposite loads
(table 9.2 case 1) with its hoop's stretch, and Hetenyi's beam on an elastic foundation for the rim on the
balls, the series' check.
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


#: Cam angles over the half turn about the major axis at which rings_ride_over reads the teeth's depths at no
#: load, 0.47 deg apart, under a fifth of the teeth's pitch.
DEPTH_POINTS = 385
#: The rings' even Fourier modes n = 2, 4, ... 2 RING_MODES: a mode's share falls as n^-4, and doubling them
#: moves the torque by under 0.1 % (tests/test_strength.py).
RING_MODES = 48
#: The fixed point on the most loaded ball's load, whose secant sets the balls' foundation: its relative change
#: on the last pass. The rim's give goes as the foundation to the -3/4 (Hetenyi) and the foundation as Q^(1/3),
#: so the next pass's load goes as Q^(1/12): each pass cuts the error about twelvefold.
BALL_LOAD_TOLERANCE = 1e-6


def ring_opening(at, load_at, radial, tangential, R, EI, k, EA, offset=0.0) -> np.ndarray:
    """Radial displacement (mm, away from the other part) at polar angles `at` (n, m) of n thin rings of radius R
    (mm), bending stiffness EI (N mm^2) and stretching stiffness EA (N) on a Winkler foundation k (N/mm^2; 0: a
    free ring), under loads at polar angles `load_at` (n, j): `radial` N pressing the ring away from the other part
    and `tangential` N in the sense of growing angle, and the same again on the opposite lobe. The thin
    inextensional ring's Fourier series over the even modes: mode n of a radial load opens it by
    R^3 / (pi (E I (n^2 - 1)^2 + k R^4)) of the load's cosine, a tangential load's by 1/n of that, turned a quarter
    period; plus the hoop's uniform stretch under the two lobes' mean radial load. It gives Roark's ring under two
    opposite loads and, on a stiff foundation, Hetenyi's beam (tests/test_strength.py). The tangential loads act
    `offset` mm outside the ring's middle radius (the teeth's contact): that moves mode n's share of them by
    1 - (n^2 - 1) offset / R, the moment they bring."""
    return RingLoads(at, load_at, radial, tangential).opening(R, EI, k, EA, offset)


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
        self.radial_modes, self.tangential_modes = (A, B), (At, Bt)
        if same:
            self.cos_at, self.sin_at = cos_load, sin_load
        else:
            self.cos_at, self.sin_at = np.cos(at[..., None] * n), np.sin(at[..., None] * n)
        self.mean = radial.sum(axis=1, keepdims=True)

    def opening(self, R, EI, k, EA, offset=0.0) -> np.ndarray:
        """The rings' radial displacements (mm, away from the other part) at the angles, (n, m), the tangential
        loads `offset` mm outside the middle radius R (ring_opening)."""
        R, EI, k, EA, offset = (np.asarray(v, dtype=float)[..., None]
                                for v in np.broadcast_arrays(R, EI, k, EA, offset))  # fmt: skip
        n = self.modes
        C = 2.0 * R**3 / (math.pi * (EI * (n**2 - 1.0) ** 2 + k * R**4))  # both lobes: even modes double
        lever = (1.0 - (n**2 - 1.0) * offset / R) / n
        (A, B), (At, Bt) = self.radial_modes, self.tangential_modes
        cosine, sine = A - lever * Bt, B + lever * At  # of each mode's opening, per unit compliance
        w = np.einsum("in,imn->im", C * cosine, self.cos_at) + np.einsum("in,imn->im", C * sine, self.sin_at)
        return w + self.mean / (math.pi * R * (EA / R**2 + k))


def ride_over(support: Support, at, radial, tangential, depth, rf2, contact=None):
    """(P, Q, CS opening, FS give) of lobes whose radial load P (N) is spread in the shares `radial` (n, m; summing
    to 1) over the polar angles `at` (n, m), with tangential loads `tangential` (n, m) times P in the sense of
    growing angle, at the P where the first point's separation reaches its depth `depth` (n, m; mm, 0 where a
    point stands clear at no load): the CS ring from its root circle rf2 (n,) out, the rim and race on the
    balls' secant foundation at the most loaded ball's load Q; the tangential loads act at the radius `contact`
    (n,; None: each ring's middle)."""
    n = at.shape[0]
    E, b = support.E_mpa, support.face_width
    cs_outer = np.broadcast_to(np.asarray(support.cs_outer_radius, dtype=float), (n,))
    t = np.maximum(cs_outer - rf2, 1e-6)
    loads = RingLoads(at, at, radial, tangential)
    R_cs = 0.5 * (cs_outer + rf2)
    R = 0.5 * support.bore_diameter
    cs_offset, fs_offset = (0.0, 0.0) if contact is None else (contact - R_cs, contact - R)
    cs = loads.opening(R_cs, E * b * t**3 / 12.0, 0.0, E * b * t, cs_offset)
    rim = support.rim_thickness + support.bearing.race_thickness
    c, s, EI = support.approach_constant, support.ball_spacing, support.bending_stiffness
    engaged = depth > 0
    loaded = engaged.any(axis=1)
    Q = np.full(n, 1e3)
    for _ in range(40):  # the balls' secant foundation and the most loaded ball's load, to their fixed point
        k_w = Q ** (1.0 / 3.0) / (c * s)
        fs = loads.opening(R, EI, k_w, E * b * rim, fs_offset)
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


def rings_ride_over(support: Support, gear, geometry, at, radial_n, tangential_n,
                    tip_round: float | None = None) -> RingsRideOver:  # fmt: skip
    """Where the estimate's rings (ride_over) let a lobe's given tooth forces ride over: forces on the circular
    spline at polar angles `at` (rad, from the lobe's axis), `radial_n` outwards and `tangential_n` in the sense of
    growing angle (N; each tooth's force, friction in, acting at R_c), scaled until the first tooth's separation
    reaches its depth at no load (its tip over the circular spline's effective tip circle, on either side of the
    axis) less the reach of the tips' rounds (tip_round modules, the estimate's by default), as the estimate's
    teeth ride out; the torque is the scaled tangential forces' at R_c on both lobes, as the estimate's. The check
    of the rings on a loaded model's own forces: the FE's at its peak (hdcad.fem.ratchet)."""
    from ..model.meshing import tip_overlaps
    from .lobe_contact import TIP_ROUND, round_reach

    tip_round = TIP_ROUND if tip_round is None else tip_round

    at, radial, tangential = (np.asarray(v, dtype=float) for v in (at, radial_n, tangential_n))
    theta = np.linspace(-0.5 * math.pi, 0.5 * math.pi, DEPTH_POINTS)
    angle, depth = tip_overlaps(gear, geometry, theta)
    order = np.argsort(angle[0])
    reach = float(round_reach(tip_round, gear.module, contact_angle(geometry, gear.module)))
    depth_at = np.maximum(np.interp(at, angle[0][order], depth[0][order]) - reach, 0.0)
    P0 = float(radial.sum())
    Rc = np.atleast_1d(contact_radius(geometry, gear.module)).astype(float)
    P, _, cs, fs = ride_over(support, at[None], radial[None] / P0, tangential[None] / P0, depth_at[None],
                             np.atleast_1d(np.asarray(geometry.rf2, dtype=float)), Rc)  # fmt: skip
    scale = float(P[0]) / P0
    left = np.where(depth_at > 0, depth_at - (cs + fs)[0], np.inf)  # the depth each tooth has left at that load
    first = int(np.argmin(left))
    torque = 2.0 * scale * float(tangential.sum()) * float(contact_radius(geometry, gear.module)) / 1e3
    return RingsRideOver(scale, float(at[first]), torque)


def ratcheting_torque(support: Support, gear, geometry) -> np.ndarray:
    """The ratcheting torque (N m) of designs (Geometry arrays, (n,); Geometry.at floats, a float array of shape
    ()), each lobe wound up tooth by tooth until its teeth ride over (hdcad.strength.lobe_contact); inf where the
    flanks' friction angle reaches their pressure angle (the teeth cannot be wedged apart)."""
    from .lobe_contact import lobe_in_contact

    torque = lobe_in_contact(support, gear, geometry).torque_nm
    return torque if isinstance(geometry.a, np.ndarray) else torque[0]
