"""Nominal flexspline stresses of MODEL.md section 7."""

from __future__ import annotations

import numpy as np

from .design import Gear, Material
from .geometry import Geometry


def ring_bending_stress(gear: Gear, geometry: Geometry, material: Material) -> np.ndarray:
    """Ring-theory bending stress of the FS wall, MPa.

    sigma_b = E' (delta/2) max |kappa_N - 1/r| with kappa_N = kappa_e/(1 + H kappa_e)
    the curvature of the neutral curve (parallel to the cam at distance H) and
    E' = E/(1 - nu^2). The cam curvature kappa_e = a b/(a^2 sin^2 t + b^2 cos^2 t)^1.5
    is monotone between the axes, so the extreme change of curvature is at the
    major (t = 0, kappa = a/b^2) or the minor axis (t = pi/2, kappa = b/a^2).
    """
    a, b = geometry.a, geometry.b
    E_prime = material.E_gpa * 1e3 / (1.0 - material.nu**2)
    H, r = geometry.H, geometry.r
    change = np.zeros_like(a)
    for kappa_e in (a / b**2, b / a**2):
        kappa_n = kappa_e / (1.0 + H * kappa_e)
        change = np.maximum(change, np.abs(kappa_n - 1.0 / r))
    return E_prime * (gear.rim_thickness / 2.0) * change


def seed_stress(
    gear: Gear,
    geometry: Geometry,
    material: Material,
    K_sigma: float = 1.0,
    K_M: float = 1.0,
    K_d: float = 1.0,
    C_sigma: float = 1.5,
    wall_thickness: float | None = None,
) -> np.ndarray:
    """The seed's thin-shell formula K_sigma K_M K_d C_sigma w0 E delta_f0 / r^2, MPa.

    C_sigma = 1.5 is the thin-ring value for a w0 cos(2 phi) deformation; the cup
    wall thickness delta_f0 defaults to the rim thickness delta.
    """
    delta_f0 = gear.rim_thickness if wall_thickness is None else wall_thickness
    E = material.E_gpa * 1e3
    return K_sigma * K_M * K_d * C_sigma * geometry.w0 * E * delta_f0 / geometry.r**2
