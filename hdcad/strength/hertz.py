"""The wave generator's flexible ball bearing: Hertz contact of its balls and its radial stiffness
(hdcad/MODEL.md 11.2), and its dynamic load rating (ISO 281, hdcad/MODEL.md 12.3).

A ball between two grooved races touches each in a point contact. Hertz's theory of
two elastic bodies with principal curvatures gives the contact ellipse and the
approach delta of the two bodies under a load Q (Hamrock and Dowson, "Ball Bearing
Lubrication", Wiley 1981, ch. 3; Harris and Kotzalas, "Rolling Bearing Analysis",
5th ed., 2006, ch. 6):

    1/Rx = 1/rx_ball + 1/rx_race,   1/Ry = 1/ry_ball + 1/ry_race,   1/R = 1/Rx + 1/Ry
    k = a/b solves  R (1/Rx - 1/Ry) = ((k^2 + 1) E(m) - 2 K(m)) / ((k^2 - 1) E(m)),  m = 1 - 1/k^2
    delta = K(m) [ 9/(2 E(m) R) (Q / (pi k E'))^2 ]^(1/3),   E' = E / (1 - nu^2)

with K and E the complete elliptic integrals. ``hertz_exact`` solves the ellipticity (what
the bearing uses); ``hertz`` is the closed-form fits of Brewe and Hamrock (ASME J. Lubr.
Technol. 99, 1977: k = 1.0339 (Ry/Rx)^0.636, E = 1.0003 + 0.5968 Rx/Ry, K = 1.5277 +
0.6023 ln(Ry/Rx)), within 3 % of the exact k and approach up to Ry/Rx of about 40 (a ball
bearing's grooves give 20 to 30), 6 % at 100.

A ball's approach is the sum of its inner and outer contacts', delta = c Q^(2/3), and its
tangent stiffness dQ/d(delta) = 1.5 Q^(1/3) / c. Each lobe of the bearing carries the
flexspline's elastic ring force (the cam's) and the radial force of its teeth under the
output torque; by Stribeck (Harris and Kotzalas, eq. 7.34) the most loaded ball of a radially
loaded bearing takes Q = 5 F / Z. The foundation under the bore is the bearing's tangent
stiffness at the rated torque's load, spread over its pitch circle: linear, as the FE layer is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

#: Groove radius over ball diameter of both races (deep-groove ball bearings: 0.515 to 0.53).
GROOVE_CONFORMITY = 0.52
#: Stribeck's factor: the most loaded ball of a radially loaded bearing with no clearance takes 5 F / Z.
STRIBECK = 5.0


@dataclass(frozen=True)
class Contact:
    """A Hertz point contact: effective radii (mm), the ellipse's ratio, and the approach's constant."""

    Rx: float
    Ry: float
    k: float  # a / b
    K: float  # complete elliptic integral of the first kind at m = 1 - 1/k^2
    E: float  # of the second kind

    @property
    def R(self) -> float:
        return 1.0 / (1.0 / self.Rx + 1.0 / self.Ry)

    def approach(self, Q: float, E_prime: float) -> float:
        """Approach (mm) of the two bodies under load Q (N); E' in MPa."""
        return self.K * (9.0 / (2.0 * self.E * self.R) * (Q / (math.pi * self.k * E_prime)) ** 2) ** (1.0 / 3.0)


def _radii(ball_diameter: float, race_radius: float, outer: bool, conformity: float) -> tuple[float, float]:
    """Effective radii Rx (rolling direction) and Ry (across the groove) of a ball on a race.

    race_radius: the race's radius at the contact about the bearing's axis (mm)."""
    D = ball_diameter
    ball = 2.0 / D
    rolling = -1.0 / race_radius if outer else 1.0 / race_radius  # the outer race is concave along the rolling
    groove = -1.0 / (conformity * D)  # both grooves are concave across
    return 1.0 / (ball + rolling), 1.0 / (ball + groove)


def hertz(Rx: float, Ry: float) -> Contact:
    """The contact of Brewe and Hamrock's closed-form fits."""
    ratio = Ry / Rx
    if ratio < 1.0:
        raise ValueError(f"Ry/Rx = {ratio}: expected Ry >= Rx (x along the smaller radius)")
    k = 1.0339 * ratio**0.636
    return Contact(Rx, Ry, k, 1.5277 + 0.6023 * math.log(ratio), 1.0003 + 0.5968 / ratio)


def hertz_exact(Rx: float, Ry: float) -> Contact:
    """The contact with the ellipticity solved from Hertz's equation (complete elliptic integrals)."""
    R = 1.0 / (1.0 / Rx + 1.0 / Ry)
    target = R * (1.0 / Rx - 1.0 / Ry)
    if target < 1e-12:
        return Contact(Rx, Ry, 1.0, math.pi / 2, math.pi / 2)

    def residual(k):
        m = 1.0 - 1.0 / (k * k)
        return ((k * k + 1) * ellipe(m) - 2 * ellipk(m)) / ((k * k - 1) * ellipe(m)) - target

    k = brentq(residual, 1.0 + 1e-9, 1e4, xtol=1e-14)
    m = 1.0 - 1.0 / (k * k)
    return Contact(Rx, Ry, k, float(ellipk(m)), float(ellipe(m)))


@dataclass(frozen=True)
class Bearing:
    """The flexible ball bearing between the cam and the flexspline's bore.

    outer_diameter: the outer race's outside, the flexspline's bore Db; race_thickness: the outer race's
    wall under the groove's bottom (Sb); balls, ball_diameter: from [cad]. Elastic constants in MPa."""

    outer_diameter: float
    race_thickness: float
    balls: int
    ball_diameter: float
    E_mpa: float
    nu: float
    conformity: float = GROOVE_CONFORMITY
    exact: bool = True  # False: Brewe and Hamrock's fits

    @property
    def pitch_diameter(self) -> float:
        return self.outer_diameter - 2.0 * self.race_thickness - self.ball_diameter

    @property
    def E_prime(self) -> float:
        return self.E_mpa / (1.0 - self.nu**2)

    def contacts(self) -> tuple[Contact, Contact]:
        """The inner and the outer race's contact."""
        D, dm = self.ball_diameter, self.pitch_diameter
        solve = hertz_exact if self.exact else hertz
        inner = solve(*_radii(D, (dm - D) / 2.0, False, self.conformity))
        outer = solve(*_radii(D, (dm + D) / 2.0, True, self.conformity))
        return inner, outer

    def approach(self, Q: float) -> float:
        """A ball's radial approach (mm) between the races under load Q (N): both contacts in series."""
        inner, outer = self.contacts()
        return inner.approach(Q, self.E_prime) + outer.approach(Q, self.E_prime)

    def ball_stiffness(self, Q: float) -> float:
        """A ball's tangent radial stiffness dQ/d(delta) (N/mm) at load Q (N): delta = c Q^(2/3)."""
        if not Q > 0:
            raise ValueError(f"ball load {Q} N: expected a positive load")
        c = self.approach(Q) / Q ** (2.0 / 3.0)
        return 1.5 * Q ** (1.0 / 3.0) / c

    def radial_load(self, ring_force: float) -> float:
        """The most loaded ball's load (N) when the bearing carries a radial force (N) (Stribeck)."""
        return STRIBECK * ring_force / self.balls

    def foundation(self, ring_force: float, face_width: float, radius: float) -> float:
        """Stiffness of the elastic foundation under the bore, N/mm^3 (pressure per radial approach): the ball
        stiffness at the most loaded ball's load spread over the circle of that radius (mm), where the
        foundation's pressure acts, and the face width, so that each ball's share of it is the ball's own."""
        return self.spread(self.ball_stiffness(self.radial_load(ring_force)), radius, face_width)

    def spread(self, ball_stiffness: float, radius: float, face_width: float) -> float:
        """A ball's stiffness (N/mm) as a foundation's (N/mm^3): Z balls over the circle of that radius (mm) and
        the face width."""
        return ball_stiffness * self.balls / (2.0 * math.pi * radius * face_width)


def ring_force(E_mpa: float, width: float, thickness: float, radius: float, w0: float) -> float:
    """Force (N) of each of two opposite radial loads that make a thin ring's radial displacement w0 (mm)
    under them: w0 = (pi/8 - 1/pi) F r^3 / (E I) (Roark, "Formulas for Stress and Strain", 7th ed., table 9.2
    case 1), I = width thickness^3 / 12."""
    inertia = width * thickness**3 / 12.0
    return w0 * E_mpa * inertia / ((math.pi / 8.0 - 1.0 / math.pi) * radius**3)
