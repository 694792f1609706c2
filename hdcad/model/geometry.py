"""Derived geometry of MODEL.md section 2, vectorised over designs.

Every function takes the gear data and an (n, 6) array of design vectors
X = [x1, x2, h1, h2, w, c] and returns numpy arrays of length n. Lengths in mm,
angles in radians.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.special import ellipe, ellipk

from .design import Design, DesignError, Gear

#: Tolerance to which the minor semi-axis b is solved (MODEL.md: 1e-12 mm).
B_TOLERANCE_MM = 1e-12


def involute(t):
    """inv(t) = tan t - t."""
    return np.tan(t) - t


def inverse_involute(y):
    """The angle t in [0, pi/2) with inv(t) = y, for y >= 0 (Newton, to machine precision)."""
    y = np.asarray(y, dtype=float)
    t = np.cbrt(3.0 * np.maximum(y, 0.0))  # inv(t) ~ t^3/3 for small t
    t = np.minimum(t, 1.4)
    for _ in range(60):
        tan_t = np.tan(t)
        step = (tan_t - t - y) / np.maximum(tan_t * tan_t, 1e-300)
        t = np.clip(t - step, 0.0, 1.5707963)
        if np.all(np.abs(step) < 1e-15):
            break
    return t


def pressure_angle(rb, R):
    """alpha_R = arccos(rb/R), 0 below the base circle."""
    return np.arccos(np.clip(rb / R, -1.0, 1.0)) * (R > rb)


def half_angle(K, rb, R):
    """Half-angle K - inv(alpha_R) of a tooth (FS) or a space (CS) at radius R.

    Below the base circle the flank is a radial line at its base-circle angle K.
    """
    R = np.asarray(R, dtype=float)
    ratio = np.sqrt(np.maximum(R * R - rb * rb, 0.0)) / rb  # tan(alpha_R)
    return K - (ratio - np.arctan(ratio))


def ellipse_perimeter(a, b):
    """4 a E(1 - b^2/a^2), scipy's parameter convention."""
    return 4.0 * a * ellipe(1.0 - (b / a) ** 2)


def solve_minor_axis(a, rc):
    """Minor semi-axis b with perimeter(a, b) = 2 pi rc (inextensible neutral curve).

    Newton on b with the exact derivative d/db [4 a E(m)] = -4 b (E - K)/(a m),
    m = 1 - b^2/a^2, from the near-circle estimate b = 2 rc - a. Converges to
    1e-12 mm in a handful of steps; not a series.
    """
    a = np.asarray(a, dtype=float)
    rc = np.broadcast_to(np.asarray(rc, dtype=float), a.shape)
    b = 2.0 * rc - a
    for _ in range(50):
        m = 1.0 - (b / a) ** 2
        residual = 4.0 * a * ellipe(m) - 2.0 * np.pi * rc
        safe_m = np.where(np.abs(m) < 1e-300, 1e-300, m)
        slope = np.where(
            np.abs(m) < 1e-12,
            np.pi,  # limit of -4 b (E - K)/(a m) as m -> 0 (b -> a): 4 b pi/(4 a) -> pi
            -4.0 * b * (ellipe(safe_m) - ellipk(safe_m)) / (a * safe_m),
        )
        step = residual / slope
        b = b - step
        if np.all(np.abs(step) < 0.01 * B_TOLERANCE_MM):
            break
    return b


class Geometry(NamedTuple):
    """Derived geometry of n designs (arrays of length n unless noted)."""

    w0: np.ndarray  # radial deformation, mm
    r: float  # neutral radius
    H: float  # neutral-curve offset from the cam
    rc: float  # undeformed cam radius
    a: np.ndarray  # cam semi-axes
    b: np.ndarray
    r1: float
    rb1: float
    rf1: float
    ra1: np.ndarray
    s1: np.ndarray  # FS tooth thickness on r1
    K1: np.ndarray  # FS tooth half-angle at the base circle, s1/(2 r1) + inv(alpha)
    r2: float
    rb2: float
    ra2: np.ndarray
    rf2: np.ndarray
    e2: np.ndarray  # CS space width on r2
    K2: np.ndarray  # CS space half-angle at the base circle
    h0: np.ndarray
    tip_thickness_fs: np.ndarray
    tip_thickness_cs: np.ndarray
    root_space_fs: np.ndarray
    root_space_cs: np.ndarray
    ra1_eff: np.ndarray  # effective FS tip radius (pointed tooth: where the flanks meet)
    rf1_eff: np.ndarray  # FS flank foot (fused root: where neighbouring flanks cross)
    ra2_eff: np.ndarray  # effective CS tip radius
    rf2_eff: np.ndarray  # CS flank foot at the root
    fs_pointed: np.ndarray
    fs_fused: np.ndarray
    cs_pointed: np.ndarray
    cs_fused: np.ndarray
    invalid: np.ndarray  # (n,) object array: None, or the reason the outline cannot exist

    def at(self, i: int = 0) -> "Geometry":
        """Design i alone, every field a Python float (bool for the outline flags, str or None for invalid)."""
        def pick(value):
            if not isinstance(value, np.ndarray):
                return float(value)
            item = value[i]
            return item if value.dtype == object else item.item()

        return Geometry(*(pick(v) for v in self))

    def as_population(self) -> "Geometry":
        """These designs with every field an array over them: Geometry.at's one design as arrays of one."""
        if isinstance(self.a, np.ndarray):
            return self

        def lift(value):
            if isinstance(value, (str, type(None))):
                reasons = np.empty(1, dtype=object)
                reasons[0] = value
                return reasons
            return np.atleast_1d(value)

        return Geometry(*(lift(v) for v in self))


def derive(gear: Gear, X, rim_thickness=None) -> Geometry:
    """Derived geometry of MODEL.md section 2 for the designs in X (n, 6).

    rim_thickness: (n,) per design, mm, in place of the gear's (a manufactured
    flexspline's root diameter, MODEL.md 9); then r, H and rf1 are arrays too.
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if X.shape[1] != 6:
        raise ValueError(f"planar designs have 6 columns (x1, x2, h1, h2, w, c), not {X.shape[1]}: a section's design")
    x1, x2, h1, h2, w, c = X.T
    m, alpha, z1, z2 = gear.module, gear.alpha, gear.z1, gear.z2
    delta = gear.rim_thickness if rim_thickness is None else np.asarray(rim_thickness, dtype=float)
    w0 = w * m
    r = (gear.bore_diameter + delta) / 2.0
    H = gear.bearing_thickness + delta / 2.0
    rc = gear.bore_diameter / 2.0 - gear.bearing_thickness
    a = rc + w0
    b = solve_minor_axis(a, rc)
    inv_alpha = float(involute(alpha))

    r1 = m * z1 / 2.0
    rb1 = r1 * np.cos(alpha)
    rf1 = gear.bore_diameter / 2.0 + delta
    ra1 = rf1 + h1 * m
    s1 = m * (np.pi / 2.0 + 2.0 * x1 * np.tan(alpha))
    K1 = s1 / (2.0 * r1) + inv_alpha

    r2 = m * z2 / 2.0
    rb2 = r2 * np.cos(alpha)
    ra2 = rf1 + w0 + c * m
    rf2 = ra2 + h2 * m
    e2 = m * (np.pi / 2.0 + 2.0 * x2 * np.tan(alpha))
    K2 = e2 / (2.0 * r2) + inv_alpha

    h0 = (ra1 + w0 - ra2) / m
    eta1_tip = half_angle(K1, rb1, ra1)
    eta1_root = half_angle(K1, rb1, rf1)
    eta2_tip = half_angle(K2, rb2, ra2)
    eta2_root = half_angle(K2, rb2, rf2)
    tip_fs = 2.0 * ra1 * eta1_tip
    tip_cs = 2.0 * ra2 * (np.pi / z2 - eta2_tip)
    root_fs = 2.0 * rf1 * (np.pi / z1 - eta1_root)
    root_cs = 2.0 * rf2 * eta2_root

    def radius_where(K_minus_target, rb):
        """Radius at which the half-angle K - inv(alpha_R) equals a target."""
        return rb / np.cos(inverse_involute(np.maximum(K_minus_target, 0.0)))

    fs_pointed = eta1_tip < 0
    ra1_eff = np.where(fs_pointed, radius_where(K1, rb1), ra1)
    fs_fused = eta1_root > np.pi / z1
    rf1_eff = np.where(fs_fused, radius_where(K1 - np.pi / z1, rb1), rf1)
    cs_pointed = eta2_tip > np.pi / z2
    ra2_eff = np.where(cs_pointed, radius_where(K2 - np.pi / z2, rb2), ra2)
    cs_fused = eta2_root < 0
    rf2_eff = np.where(cs_fused, radius_where(K2, rb2), rf2)

    invalid = np.full(X.shape[0], None, dtype=object)

    def flag(mask, message):
        for i in np.flatnonzero(mask):
            if invalid[i] is None:
                invalid[i] = message(i)

    flag(rb1 >= ra1, lambda i: f"FS base circle rb1 = {rb1:.4f} mm is not below the tip circle ra1 = {ra1[i]:.4f} mm")
    flag(rb2 >= ra2, lambda i: f"CS base circle rb2 = {rb2:.4f} mm is not below the CS tip circle ra2 = {ra2[i]:.4f} mm")
    flag(K1 <= 0, lambda i: f"FS tooth has no thickness at its base circle (half-angle {K1[i]:.6f} rad, x1 = {x1[i]})")
    flag(K2 <= 0, lambda i: f"CS tooth space has no width at its base circle (half-angle {K2[i]:.6f} rad, x2 = {x2[i]})")
    flag(
        rf1_eff >= ra1_eff,
        lambda i: f"FS tooth has no flank: root closes at {rf1_eff[i]:.4f} mm above the tip at {ra1_eff[i]:.4f} mm",
    )
    flag(
        ra2_eff >= rf2_eff,
        lambda i: f"CS tooth has no flank: tip at {ra2_eff[i]:.4f} mm is not below the root at {rf2_eff[i]:.4f} mm",
    )
    flag(b <= 0, lambda i: f"cam minor semi-axis b = {b[i]:.4f} mm is not positive (w = {w[i]})")

    return Geometry(
        w0=w0, r=r, H=H, rc=rc, a=a, b=b,
        r1=r1, rb1=rb1, rf1=rf1, ra1=ra1, s1=s1, K1=K1,
        r2=r2, rb2=rb2, ra2=ra2, rf2=rf2, e2=e2, K2=K2,
        h0=h0,
        tip_thickness_fs=tip_fs, tip_thickness_cs=tip_cs,
        root_space_fs=root_fs, root_space_cs=root_cs,
        ra1_eff=ra1_eff, rf1_eff=rf1_eff, ra2_eff=ra2_eff, rf2_eff=rf2_eff,
        fs_pointed=fs_pointed, fs_fused=fs_fused, cs_pointed=cs_pointed, cs_fused=cs_fused,
        invalid=invalid,
    )  # fmt: skip


def derive_one(design: Design) -> Geometry:
    """Derived geometry of one design; raises DesignError if its outline cannot exist."""
    geometry = derive(design.gear, design.mesh.planar()[None, :])
    reason = geometry.invalid[0]
    if reason is not None:
        raise DesignError(f"[mesh] {_mesh_text(design)}: {reason}")
    return geometry


def _mesh_text(design: Design) -> str:
    m = design.mesh
    return f"x1={m.x1} x2={m.x2} h1={m.h1} h2={m.h2} w={m.w} c={m.c}"
