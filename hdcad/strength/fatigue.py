"""The flexspline's fatigue at its tooth roots over a wave-generator turn, and Goodman's safety
(hdcad/MODEL.md 12.2).

A root of the flexspline passes both lobes and both minor axes in a turn of the wave generator, so its
outer fibre's stress swings between the cam's bending at the major axis and at the minor axis (ring
theory, MODEL.md 7, signed):

    sigma_major = K E' (delta/2) (kappa_N(0) - 1/r),   sigma_minor = K E' (delta/2) (kappa_N(90 deg) - 1/r)

K the root fillet's concentration: the rim model's (hdcad fem) root stress range over ring theory's, or
1 where no rim model ran. Under torque, the tooth carries its share of a lobe's tangential force while it
passes the lobe, where the cam bends it most, so its root bending (Lewis, K times 6 F h_F / (b s_F^2))
adds to sigma_major; the torque's shear in the rim under the teeth, tau = T / (2 pi r^2 delta), is
steady. A lobe's force T / (2 R_c) is shared by the teeth within its meshing interval, Phi_a z1 / 360
of them (at least one). Then

    sigma_a = (sigma_max - sigma_min) / 2,   sigma_m = sqrt(((sigma_max + sigma_min) / 2)^2 + 3 tau^2)
    Goodman: 1 / n = sigma_a / S_e + sigma_m / S_u

S_e the root's fatigue limit and S_u the tensile strength ([material] fatigue_strength and
tensile_strength).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.geometry import involute

#: The highest torque (N m) the torque searches look at.
TORQUE_CEILING_NM = 1e6


def ring_root_stresses(geometry, gear, material) -> tuple[np.ndarray, np.ndarray]:
    """Ring theory's signed outer-fibre stress (MPa) of the rim at the major and at the minor axis."""
    a, b = np.asarray(geometry.a, dtype=float), np.asarray(geometry.b, dtype=float)
    E_prime = material.E_gpa * 1e3 / (1.0 - material.nu**2)
    out = []
    for kappa_e in (a / b**2, b / a**2):
        kappa_n = kappa_e / (1.0 + geometry.H * kappa_e)
        out.append(E_prime * gear.rim_thickness / 2.0 * (kappa_n - 1.0 / geometry.r))
    return out[0], out[1]


def root_chord(geometry, gear) -> np.ndarray:
    """s_F (mm): the flexspline tooth's chord on its root circle (at most a pitch: a fused root)."""
    rf1, rb1 = geometry.rf1, geometry.rb1
    inv = involute(math.acos(rb1 / rf1)) if rf1 > rb1 else 0.0
    half = np.minimum(np.asarray(geometry.K1, dtype=float) - inv, math.pi / gear.z1)
    return 2.0 * rf1 * np.sin(half)


@dataclass(frozen=True)
class RootLoad:
    """What the fatigue check needs of designs (arrays over designs, or floats)."""

    sigma_major: np.ndarray  # MPa, with K
    sigma_minor: np.ndarray
    lewis_per_nm: np.ndarray  # MPa per N m of output torque, with K
    shear_per_nm: float  # MPa per N m
    concentration: float

    def stresses(self, torque_nm) -> tuple[np.ndarray, np.ndarray]:
        """(sigma_a, sigma_m) in MPa at an output torque."""
        T = np.asarray(torque_nm, dtype=float)
        high = self.sigma_major + self.lewis_per_nm * T
        low = self.sigma_minor
        tau = self.shear_per_nm * T
        return 0.5 * (high - low), np.sqrt((0.5 * (high + low)) ** 2 + 3.0 * tau**2)

    def peak_stress(self, torque_nm) -> np.ndarray:
        """The root's largest von Mises stress (MPa) over a turn at an output torque (the static check)."""
        T = np.asarray(torque_nm, dtype=float)
        high = self.sigma_major + self.lewis_per_nm * T
        return np.sqrt(high**2 + 3.0 * (self.shear_per_nm * T) ** 2)


def root_load(geometry, gear, material, face_width: float, phi_a_deg, concentration: float = 1.0,
              contact_radius=None) -> RootLoad:  # fmt: skip
    """The root's stresses of designs: their geometry, the meshing interval that shares a lobe's force, and
    the root's concentration factor K. contact_radius: R_c (mm) where the flanks carry the force."""
    from .ratcheting import contact_radius as middle_of_depth

    major, minor = ring_root_stresses(geometry, gear, material)
    R_c = middle_of_depth(geometry, gear.module) if contact_radius is None else contact_radius
    teeth = np.maximum(1.0, np.asarray(phi_a_deg, dtype=float) * gear.z1 / 360.0)
    per_tooth = 1e3 / (2.0 * R_c) / teeth  # N of tangential force per N m
    s_F = root_chord(geometry, gear)
    lewis = concentration * 6.0 * per_tooth * (R_c - geometry.rf1) / (face_width * s_F**2)
    shear = 1e3 / (2.0 * math.pi * geometry.r**2 * gear.rim_thickness)
    return RootLoad(concentration * major, concentration * minor, lewis, shear, concentration)


def goodman_safety(sigma_a, sigma_m, fatigue_strength: float, tensile_strength: float) -> np.ndarray:
    """Goodman's safety factor n: 1/n = sigma_a / S_e + sigma_m / S_u (MPa; a compressive mean counts as none)."""
    sigma_a = np.abs(np.asarray(sigma_a, dtype=float))
    sigma_m = np.maximum(np.asarray(sigma_m, dtype=float), 0.0)
    with np.errstate(divide="ignore"):
        return 1.0 / (sigma_a / fatigue_strength + sigma_m / tensile_strength)


def fatigue_safety(load: RootLoad, torque_nm, material) -> np.ndarray:
    """Goodman's safety factor of the roots at an output torque."""
    return goodman_safety(*load.stresses(torque_nm), material.fatigue_strength, material.tensile_strength)


def torque_where(decreasing, target, shape=()) -> np.ndarray:
    """The torque (N m) where decreasing(T) falls to target (bisection in log T; 0 where it is below at no
    torque, TORQUE_CEILING_NM where it never falls that far)."""
    lo = np.full(shape, -3.0)
    hi = np.full(shape, math.log10(TORQUE_CEILING_NM))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        below = decreasing(10.0**mid) < target
        hi = np.where(below, mid, hi)
        lo = np.where(below, lo, mid)
    T = 10.0 ** (0.5 * (lo + hi))
    T = np.where(decreasing(0.0) < target, 0.0, T)
    return np.where(decreasing(TORQUE_CEILING_NM) >= target, TORQUE_CEILING_NM, T)


def infinite_life_torque(load: RootLoad, material, safety: float) -> np.ndarray:
    """The largest output torque (N m) at which the roots' Goodman safety is still the given one."""
    shape = np.broadcast(load.sigma_major, load.lewis_per_nm).shape
    return torque_where(lambda T: fatigue_safety(load, T, material), safety, shape)


def yield_torque(load: RootLoad, material) -> np.ndarray:
    """The output torque (N m) at which the roots' largest stress reaches the yield strength."""
    shape = np.broadcast(load.sigma_major, load.lewis_per_nm).shape
    return torque_where(lambda T: material.yield_strength / load.peak_stress(T), 1.0, shape)


def notch_sensitivity(tensile_strength: float, fillet_radius: float) -> float:
    """q of a steel root fillet (Neuber's form, Shigley, "Mechanical Engineering Design", 10th ed., eq. 6-34 and
    6-35a for bending): q = 1 / (1 + sqrt(a) / sqrt(r)), sqrt(a) in sqrt(in) a cubic in S_ut (kpsi), r in inches.
    Its fit holds for S_ut of 50 to 250 kpsi (345 to 1,720 MPa); outside, the nearer end."""
    s = min(max(tensile_strength / 6.894757, 50.0), 250.0)  # kpsi
    root_a = 0.246 - 3.08e-3 * s + 1.51e-5 * s**2 - 2.67e-8 * s**3
    return 1.0 / (1.0 + root_a / math.sqrt(fillet_radius / 25.4))


def fatigue_notch_factor(stress_concentration: float, tensile_strength: float, fillet_radius: float) -> float:
    """K_f = 1 + q (K_t - 1): how much of the root's elastic concentration K_t the fatigue limit feels."""
    return 1.0 + notch_sensitivity(tensile_strength, fillet_radius) * (stress_concentration - 1.0)
