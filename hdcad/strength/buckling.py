"""Torsional buckling of the flexspline cup's wall (hdcad/MODEL.md 12.4).

A thin cylinder of radius R (the wall's mid-radius), thickness t and free length L under torque buckles
in a helical pattern at the shear stress (Batdorf, NACA TN 1345, 1947; Timoshenko and Gere, "Theory of
Elastic Stability", 2nd ed., 11.12)

    tau_cr = k_s pi^2 D / (t L^2),   D = E t^3 / (12 (1 - nu^2)),   Z = L^2 / (R t) sqrt(1 - nu^2)

with k_s = 0.93 Z^(3/4) for clamped ends (the diaphragm and the toothed rim on its bearing), at least the
flat plate's 8.98; a long tube never drops below Donnell's tau = 0.272 E (t/R)^(3/2) / (1 - nu^2)^(3/4).
The torque is T_cr = 2 pi R^2 t tau_cr.
"""

from __future__ import annotations

import math

#: Batdorf's moderate-length coefficient and the flat plate's limit, clamped ends.
CLAMPED_MODERATE = 0.93
CLAMPED_PLATE = 8.98


def buckling_stress(radius: float, thickness: float, length: float, E_mpa: float, nu: float) -> float:
    """tau_cr (MPa) of a thin cylinder with clamped ends in torsion."""
    D = E_mpa * thickness**3 / (12.0 * (1.0 - nu**2))
    Z = length**2 / (radius * thickness) * math.sqrt(1.0 - nu**2)
    k_s = max(CLAMPED_MODERATE * Z**0.75, CLAMPED_PLATE)
    moderate = k_s * math.pi**2 * D / (thickness * length**2)
    long_tube = 0.272 * E_mpa * (thickness / radius) ** 1.5 / (1.0 - nu**2) ** 0.75
    return max(moderate, long_tube)


def buckling_torque(radius: float, thickness: float, length: float, E_mpa: float, nu: float) -> float:
    """T_cr (N m) of the thin cylinder."""
    return 2.0 * math.pi * radius**2 * thickness * buckling_stress(radius, thickness, length, E_mpa, nu) / 1e3


def cup_buckling_torque(design, sizes) -> float:
    """T_cr (N m) of a design's cup wall: from the face's inner end to the diaphragm's mid-plane, as the cup
    twists (hdcad/MODEL.md 11.3)."""
    gear, mat = design.gear, design.material
    R = gear.bore_diameter / 2.0 + sizes.wall_thickness / 2.0
    length = sizes.cup_length - sizes.diaphragm_thickness / 2.0 - sizes.face_width
    return buckling_torque(R, sizes.wall_thickness, length, mat.E_gpa * 1e3, mat.nu)
