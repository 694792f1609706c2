"""Ratcheting: the output torque at which the flexspline's teeth ride over the circular spline's
(hdcad/MODEL.md 12.1).

Under torque each lobe's teeth push the two parts apart with the radial component of their flank
forces. The flexspline's rim and the bearing's outer race give way inwards on the balls, the
circular spline's ring opens outwards; the teeth ride over when the separation reaches the
working depth h0 m (the loaded tooth's tip at the other part's tip circle). Per lobe:

    P = F_t tan(alpha_c - rho),   rho = atan(mu),   T = 2 F_t R_c

with R_c the middle of the working depth on the flexspline tooth, alpha_c the involute's pressure
angle there, and the separation under P

    delta(P) = c Q^(2/3) + P / k_cs = h0 m

- the bearing: the rim and the outer race bend together (E b (delta^3 + Sb^3) / 12) as a beam on
  the balls' foundation (Hetenyi's beam on an elastic foundation under a point load); the ball
  under the load takes Q = P beta s / 2, s the balls' spacing along the bore, beta =
  (k_w / (4 E I))^(1/4) with k_w = Q^(1/3) / (c s) the balls' secant foundation, which solves to
  Q = [(P s / 2) (4 c s E I)^(-1/4)]^(12/11) (at most P); c Q^(2/3) is the Hertz approach of its
  two contacts (hdcad.strength.hertz);
- the circular spline: a free ring under two opposite loads, bending by (pi/8 - 1/pi) P R^3 / (E I)
  (Roark, table 9.2 case 1) and stretching its hoop by P R / (pi E A) under their mean, its section
  from the root circle to [cad] cs_outer_diameter over the face width.

The lobe's load acts at one point of the axis, as it does when the lobe gives way: the teeth of the
meshing interval past the axis stand where the cam has lowered them and where the tangential forces
open the circular spline's ring (ahead of themselves) more than on the axis, so they ride over first
and shed their load onto the others; the lobe holds until the teeth on the axis carry it all.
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


def ratcheting_torque(support: Support, geometry, module: float) -> np.ndarray:
    """The ratcheting torque (N m) of designs (Geometry arrays or Geometry.at floats); inf where the flanks'
    friction angle reaches their pressure angle (the teeth cannot be wedged apart)."""
    alpha_c = contact_angle(geometry, module)
    wedge = alpha_c - math.atan(support.friction)
    P = ride_over_load(support, np.asarray(geometry.h0, dtype=float) * module, geometry.rf2)
    with np.errstate(divide="ignore"):
        F_t = np.where(wedge > 0, P / np.tan(np.maximum(wedge, 1e-12)), np.inf)
    return 2.0 * F_t * contact_radius(geometry, module) / 1e3

