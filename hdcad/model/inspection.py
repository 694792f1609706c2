"""Inspection data for the drawings: gear data, span over k teeth, dimension over balls, with allowances.

Tolerances are specified and checked through measurements. For the flexspline
(external teeth) this gives the span W_k over k teeth (a base-tangent length) and
the dimension over two balls M_d; for the circular spline (internal teeth) the
dimension between two balls. Each comes with the allowances that the
[tolerances] intervals of the tooth thickness (FS) or the space width (CS) imply.

Closed forms, with the half-angles of hdcad/MODEL.md 2 (K1 of the FS tooth and K2
of the CS space at the base circle):

- W_k = rb1 (2 pi (k - 1)/z1 + 2 K1): two involutes of one base circle are a base
  arc apart along every common normal; its flanks touch the caliper at radius
  sqrt(rb1^2 + (W_k/2)^2). A tooth thickness change ds moves W_k by ds cos(alpha).
- A ball of radius rho in a FS tooth space has its centre where
  inv(alpha_M) = K1 + rho/rb1 - pi/z1; M_d = 2 rb1/cos(alpha_M) + 2 rho (an even
  z; cos(pi/(2 z)) times the centre distance for an odd z). In a CS space:
  inv(alpha_M) = K2 - rho/rb2, M_d = 2 rb2/cos(alpha_M) - 2 rho between the balls.
  ds moves M_d by ds cos(alpha)/sin(alpha_M) (de likewise for the CS).
- The span's k and the ball are chosen so that the contacts lie mid-way up the
  flank that the outline actually has (between its foot and its effective tip).
"""

from __future__ import annotations

import math

from scipy.optimize import brentq

from .design import TOLERANCE_KEYS, Design
from .geometry import Geometry, derive_one, inverse_involute


def span(rb: float, K: float, z: int, k: int) -> float:
    """W_k (mm) of an external gear: base radius rb, tooth half-angle K at the base circle."""
    return rb * (2 * math.pi * (k - 1) / z + 2 * K)


def ball_centre_angle(rb: float, K: float, z: int, rho: float, internal: bool) -> float:
    """The pressure angle alpha_M at the centre of a ball of radius rho in a tooth space."""
    target = K - rho / rb if internal else K + rho / rb - math.pi / z
    return float(inverse_involute(target))


def over_balls(rb: float, K: float, z: int, rho: float, internal: bool) -> float:
    """M_d (mm): over two balls in opposite spaces (external), between them (internal)."""
    alpha_m = ball_centre_angle(rb, K, z, rho, internal)
    centres = 2 * rb / math.cos(alpha_m) * (1.0 if z % 2 == 0 else math.cos(math.pi / (2 * z)))
    return centres - 2 * rho if internal else centres + 2 * rho


def contact_radius(rb: float, K: float, z: int, rho: float, internal: bool) -> float:
    """Radius of the ball's contact with the flank: on the centre's tangent to the base circle, rho from the centre."""
    alpha_m = ball_centre_angle(rb, K, z, rho, internal)
    along = rb * math.tan(alpha_m) + (rho if internal else -rho)
    return math.hypot(rb, along)


def _flank_range(g: Geometry, internal: bool) -> tuple[float, float]:
    """Radii between which the outline has an involute flank (foot to effective tip)."""
    if internal:
        return max(g.ra2_eff, g.rb2), g.rf2_eff
    return max(g.rf1_eff, g.rb1), g.ra1_eff


def _ball(g: Geometry, z: int, internal: bool) -> float:
    """The ball radius (rounded to 1 um of diameter) whose contact lies mid-way up the flank."""
    rb, K = (g.rb2, g.K2) if internal else (g.rb1, g.K1)
    lo, hi = _flank_range(g, internal)
    middle = 0.5 * (lo + hi)
    rho = brentq(lambda r: contact_radius(rb, K, z, r, internal) - middle, 1e-4, 0.5 * math.pi * rb / z * 4,
                 xtol=1e-12)  # fmt: skip
    return round(2 * rho, 3) / 2


def _allowance(interval, factor: float) -> list[float]:
    """An interval in um scaled by factor, in increasing order."""
    a, b = interval[0] * factor, interval[1] * factor
    return [min(a, b), max(a, b)]


def inspection(design: Design, geometry: Geometry | None = None) -> dict:
    """The gear data blocks of the FS and the CS with their measurements and allowances (um)."""
    g = derive_one(design).at(0) if geometry is None else geometry
    gear = design.gear
    tol = design.tolerances.intervals
    cos_a = math.cos(gear.alpha)
    z1, z2 = gear.z1, gear.z2

    lo, hi = _flank_range(g, internal=False)
    best = None
    for k in range(2, z1 // 2):
        W = span(g.rb1, g.K1, z1, k)
        R = math.hypot(g.rb1, W / 2)
        if lo <= R <= hi and (best is None or abs(R - 0.5 * (lo + hi)) < abs(best[2] - 0.5 * (lo + hi))):
            best = (k, W, R)
    fs_rho, cs_rho = _ball(g, z1, False), _ball(g, z2, True)
    fs_alpha_m = ball_centre_angle(g.rb1, g.K1, z1, fs_rho, False)
    cs_alpha_m = ball_centre_angle(g.rb2, g.K2, z2, cs_rho, True)
    fs = {
        "module_mm": gear.module, "teeth": z1, "pressure_angle_deg": gear.alpha_deg, "profile_shift": design.mesh.x1,
        "tip_diameter_mm": 2 * g.ra1, "tip_diameter_allowance_um": list(tol["fs_tip_diameter_um"]),
        "root_diameter_mm": 2 * g.rf1, "root_diameter_allowance_um": list(tol["fs_root_diameter_um"]),
        "tooth_thickness_mm": g.s1, "tooth_thickness_allowance_um": list(tol["fs_tooth_thickness_um"]),
        "span_teeth": None, "span_mm": None, "span_allowance_um": None, "span_contact_radius_mm": None,
        "ball_diameter_mm": 2 * fs_rho, "over_balls_mm": over_balls(g.rb1, g.K1, z1, fs_rho, False),
        "over_balls_allowance_um": _allowance(tol["fs_tooth_thickness_um"], cos_a / math.sin(fs_alpha_m)),
        "ball_contact_radius_mm": contact_radius(g.rb1, g.K1, z1, fs_rho, False),
    }  # fmt: skip
    if best is not None:
        fs.update(span_teeth=best[0], span_mm=best[1], span_contact_radius_mm=best[2],
                  span_allowance_um=_allowance(tol["fs_tooth_thickness_um"], cos_a))  # fmt: skip
    cs = {
        "module_mm": gear.module, "teeth": z2, "pressure_angle_deg": gear.alpha_deg, "profile_shift": design.mesh.x2,
        "tip_diameter_mm": 2 * g.ra2, "tip_diameter_allowance_um": list(tol["cs_tip_diameter_um"]),
        "root_diameter_mm": 2 * g.rf2, "root_diameter_allowance_um": list(tol["cs_root_diameter_um"]),
        "space_width_mm": g.e2, "space_width_allowance_um": list(tol["cs_space_width_um"]),
        "ball_diameter_mm": 2 * cs_rho, "between_balls_mm": over_balls(g.rb2, g.K2, z2, cs_rho, True),
        "between_balls_allowance_um": _allowance(tol["cs_space_width_um"], cos_a / math.sin(cs_alpha_m)),
        "ball_contact_radius_mm": contact_radius(g.rb2, g.K2, z2, cs_rho, True),
    }  # fmt: skip
    return {"flexspline": fs, "circular_spline": cs, "tolerance_keys": list(TOLERANCE_KEYS)}


def inspection_lines(data: dict) -> list[str]:
    """The two gear data blocks for people."""
    fs, cs = data["flexspline"], data["circular_spline"]

    def allow(pair):
        return "" if pair is None or pair == [0.0, 0.0] else f" ({pair[0]:+.1f} / {pair[1]:+.1f} um)"

    lines = [
        "Inspection data (allowances from [tolerances])",
        f"  FS: m {fs['module_mm']} mm, z {fs['teeth']}, alpha {fs['pressure_angle_deg']} deg, x {fs['profile_shift']:.4f};"
        f" tip d {fs['tip_diameter_mm']:.4f}{allow(fs['tip_diameter_allowance_um'])}, root d {fs['root_diameter_mm']:.4f}"
        f"{allow(fs['root_diameter_allowance_um'])} mm; tooth thickness {fs['tooth_thickness_mm']:.4f} mm"
        f"{allow(fs['tooth_thickness_allowance_um'])}",
    ]  # fmt: skip
    if fs["span_teeth"] is not None:
        lines.append(f"      span over {fs['span_teeth']} teeth W = {fs['span_mm']:.4f} mm{allow(fs['span_allowance_um'])},"
                     f" contacts at radius {fs['span_contact_radius_mm']:.4f} mm")  # fmt: skip
    else:
        lines.append("      span: no k puts both contacts on the flank the outline has")
    lines += [
        f"      over two balls of {fs['ball_diameter_mm']:.3f} mm: M = {fs['over_balls_mm']:.4f} mm"
        f"{allow(fs['over_balls_allowance_um'])}, contacts at radius {fs['ball_contact_radius_mm']:.4f} mm",
        f"  CS: m {cs['module_mm']} mm, z {cs['teeth']}, alpha {cs['pressure_angle_deg']} deg, x {cs['profile_shift']:.4f};"
        f" tip (inner) d {cs['tip_diameter_mm']:.4f}{allow(cs['tip_diameter_allowance_um'])}, root d"
        f" {cs['root_diameter_mm']:.4f}{allow(cs['root_diameter_allowance_um'])} mm; space width {cs['space_width_mm']:.4f} mm"
        f"{allow(cs['space_width_allowance_um'])}",
        f"      between two balls of {cs['ball_diameter_mm']:.3f} mm: M = {cs['between_balls_mm']:.4f} mm"
        f"{allow(cs['between_balls_allowance_um'])}, contacts at radius {cs['ball_contact_radius_mm']:.4f} mm",
    ]  # fmt: skip
    return lines
