"""Exact tooth outlines as plain segment lists, for the CAD layer, DXF and pictures.

One pitch sector of a toothed ring is a list of segments in order of increasing
polar angle beta (measured from +y towards +x, MODEL.md 3): involute flanks
(with their radial continuation below the base circle), circular arcs (tip,
root, root fillets) and nothing else. The CAD layer turns each segment into an
edge; nothing here imports a CAD kernel.

The flanks are those of MODEL.md 2. The root is shaped as on a real tooth: a
fillet arc tangent to the flank and to the root circle replaces the sharp corner
of the model's outline (it lies below the working flank, in the space).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq

from .design import Design, DesignError
from .geometry import Geometry, derive_one, half_angle

#: Default root fillet radius in modules (limited to what the root space allows).
ROOT_FILLET = 0.25


class Involute(NamedTuple):
    """Flank at polar angle side*(K - inv(alpha_R)), radii r0 -> r1 in traversal order."""

    rb: float
    K: float
    side: float  # +1: at positive beta, -1: mirrored
    r0: float
    r1: float

    def point(self, R):
        R = np.asarray(R, dtype=float)
        beta = self.side * half_angle(self.K, self.rb, R)
        return np.stack([R * np.sin(beta), R * np.cos(beta)], axis=-1)

    def points(self, n: int):
        return self.point(np.linspace(self.r0, self.r1, n))

    def distance(self, q):
        """Distance of points q (..., 2) to the infinite involute branch (closed form), mm."""
        q = np.asarray(q, dtype=float)
        x = q[..., 0] * self.side
        y = q[..., 1]
        d2 = x * x + y * y
        L = np.sqrt(np.maximum(d2 - self.rb**2, 0.0))
        beta = np.arctan2(x, y)
        u = self.K - beta + np.arctan(L / self.rb)
        return np.abs(L - self.rb * u)


class Arc(NamedTuple):
    """Circular arc about (cx, cy) of the given radius, polar angle beta0 -> beta1 about its centre."""

    cx: float
    cy: float
    radius: float
    beta0: float
    beta1: float

    def points(self, n: int):
        beta = np.linspace(self.beta0, self.beta1, n)
        return np.stack([self.cx + self.radius * np.sin(beta), self.cy + self.radius * np.cos(beta)], axis=-1)


class RingOutline(NamedTuple):
    """One pitch sector of a toothed ring; the ring is ``teeth`` copies rotated by 2 pi/teeth."""

    teeth: int
    segments: tuple  # of Involute | Arc
    fillet_radius: float

    def sector_points(self, n_per_segment: int = 40) -> np.ndarray:
        parts = [seg.points(n_per_segment)[:-1] for seg in self.segments]
        return np.vstack(parts)

    def ring_points(self, n_per_segment: int = 12) -> np.ndarray:
        """Closed polyline of the whole ring (for pictures, not geometry)."""
        sector = self.sector_points(n_per_segment)
        return np.vstack([rotate(sector, 2 * math.pi * k / self.teeth) for k in range(self.teeth)])

    def area_sector(self) -> float:
        """Area swept from the origin by one sector, 1/2 integral (x dy - y dx), mm^2 (exact)."""
        return sum(_sector_area(seg) for seg in self.segments)


def _sector_area(seg) -> float:
    """1/2 integral of (x dy - y dx) along a segment, in the beta convention (clockwise positive)."""
    if isinstance(seg, Involute):
        # std-angle form: 1/2 R^2 dphi = 1/2 rb^2 u^2 du on the involute, radial part adds 0
        def roll(R):
            return math.sqrt(max(R * R - seg.rb**2, 0.0)) / seg.rb

        u0, u1 = roll(seg.r0), roll(seg.r1)
        # d(beta) = -side * d(inv) and inv' du = u^2/(1+u^2): 1/2 R^2 dbeta = -side/2 rb^2 u^2 du
        return -seg.side * 0.5 * seg.rb**2 * (u1**3 - u0**3) / 3.0
    if isinstance(seg, Arc):
        # point = C + rho (sin b, cos b); x dy - y dx = -(rho^2 + rho (cx sin b + cy cos b)) db
        b0, b1, rho = seg.beta0, seg.beta1, seg.radius
        integral = rho * rho * (b1 - b0) + rho * (seg.cx * (math.cos(b0) - math.cos(b1)) + seg.cy * (math.sin(b1) - math.sin(b0)))
        return 0.5 * integral
    raise TypeError(seg)


def _fillet(rb, K, root, rho, sign, inside_sign):
    """Fillet circle of radius rho tangent to the root circle and to the right flank.

    sign: +1 for an external gear (centre at root + rho), -1 for an internal one
    (centre at root - rho). inside_sign: the sign of the signed flank distance on the
    fillet's side (+1 out of an FS tooth, -1 inside a CS space).
    Returns (centre beta, flank tangent radius, flank tangent point, root tangent beta).
    """
    Rc = root + sign * rho

    def signed(beta_c):
        if Rc <= rb:
            return inside_sign * Rc * math.sin(inside_sign * (beta_c - K))  # radial flank
        L = math.sqrt(Rc * Rc - rb * rb)
        u = K - beta_c + math.atan(L / rb)
        return L - rb * u

    h = half_angle(K, rb, Rc)
    lo, hi = (h, h + 2 * rho / Rc + 1e-9) if inside_sign > 0 else (h - 2 * rho / Rc - 1e-9, h)
    beta_c = brentq(lambda b: signed(b) - inside_sign * rho, lo, hi, xtol=1e-15)
    x, y = Rc * math.sin(beta_c), Rc * math.cos(beta_c)
    if Rc > rb:
        L = math.sqrt(Rc * Rc - rb * rb)
        u = K - beta_c + math.atan(L / rb)
        lam = math.pi / 2 - K + u
        fx = rb * (math.cos(lam) + u * math.sin(lam))
        fy = rb * (math.sin(lam) - u * math.cos(lam))
    else:
        t = x * math.sin(K) + y * math.cos(K)
        fx, fy = t * math.sin(K), t * math.cos(K)
    return beta_c, math.hypot(fx, fy), (fx, fy), (x, y)


def _check_buildable(design: Design, g: Geometry) -> None:
    where = f"[mesh] x1={design.mesh.x1} x2={design.mesh.x2} h1={design.mesh.h1} h2={design.mesh.h2}"
    if g.fs_pointed[0]:
        raise DesignError(f"{where}: FS tooth is pointed (tip thickness {g.tip_thickness_fs[0]:.4f} mm), cannot build")
    if g.cs_pointed[0]:
        raise DesignError(f"{where}: CS tooth is pointed (tip thickness {g.tip_thickness_cs[0]:.4f} mm), cannot build")
    if g.fs_fused[0]:
        raise DesignError(f"{where}: FS root is fused (root space {g.root_space_fs[0]:.4f} mm), cannot build")
    if g.cs_fused[0]:
        raise DesignError(f"{where}: CS root is fused (root space {g.root_space_cs[0]:.4f} mm), cannot build")


def _fillet_radius(root_space, requested):
    # the fillet must fit in half the root space with room to spare
    return max(min(requested, 0.45 * root_space), 0.0)


def flexspline_outline(design: Design, fillet: float | None = None) -> RingOutline:
    """External FS tooth ring (undeformed), one sector from beta = -pi/z1 to +pi/z1."""
    g = derive_one(design)
    _check_buildable(design, g)
    z = design.gear.z1
    m = design.gear.module
    rb, K, rf, ra = g.rb1, float(g.K1[0]), g.rf1, float(g.ra1[0])
    rho = _fillet_radius(float(g.root_space_fs[0]), (ROOT_FILLET if fillet is None else fillet) * m)
    tip_half = half_angle(K, rb, ra)
    half_pitch = math.pi / z
    segs = []
    if rho > 0:
        beta_c, r_tan, (fx, fy), (cx, cy) = _fillet(rb, K, rf, rho, +1.0, +1.0)
        if beta_c >= half_pitch:
            raise DesignError(f"FS root fillet {rho:.4f} mm does not fit the root space")
        # right fillet arc: from the flank tangent point to the root tangent point
        a_flank = math.atan2(fx - cx, fy - cy)
        a_root = math.atan2(-math.sin(beta_c), -math.cos(beta_c))  # towards the centre
        right_flank_lo = r_tan
        right_fillet = Arc(cx, cy, rho, a_flank, _unwrap(a_flank, a_root))
        root_beta = beta_c
    else:
        right_flank_lo = rf
        right_fillet = None
        root_beta = half_angle(K, rb, rf)
    # left half (mirror), traversed with increasing beta
    segs.append(Arc(0.0, 0.0, rf, -half_pitch, -root_beta))
    if right_fillet is not None:
        segs.append(_mirror_arc(right_fillet))
    segs.append(Involute(rb, K, -1.0, right_flank_lo, ra))
    segs.append(Arc(0.0, 0.0, ra, -tip_half, tip_half))
    segs.append(Involute(rb, K, +1.0, ra, right_flank_lo))
    if right_fillet is not None:
        segs.append(right_fillet)
    segs.append(Arc(0.0, 0.0, rf, root_beta, half_pitch))
    return RingOutline(z, tuple(segs), rho)


def circular_spline_outline(design: Design, fillet: float | None = None) -> RingOutline:
    """Internal CS tooth ring, one sector from beta = -pi/z2 (tooth centre) to +pi/z2."""
    g = derive_one(design)
    _check_buildable(design, g)
    z = design.gear.z2
    m = design.gear.module
    rb, K, ra, rf = g.rb2, float(g.K2[0]), float(g.ra2[0]), float(g.rf2[0])
    rho = _fillet_radius(float(g.root_space_cs[0]), (ROOT_FILLET if fillet is None else fillet) * m)
    tip_half = half_angle(K, rb, ra)  # space half-angle at the tip
    half_pitch = math.pi / z
    if rho > 0:
        beta_c, r_tan, (fx, fy), (cx, cy) = _fillet(rb, K, rf, rho, -1.0, -1.0)
        if beta_c <= 0:
            raise DesignError(f"CS root fillet {rho:.4f} mm does not fit the root space")
        a_flank = math.atan2(fx - cx, fy - cy)
        a_root = math.atan2(math.sin(beta_c), math.cos(beta_c))  # away from the centre
        right_fillet = Arc(cx, cy, rho, a_root, _unwrap(a_root, a_flank))
        flank_hi = r_tan
        root_beta = beta_c
    else:
        right_fillet = None
        flank_hi = rf
        root_beta = half_angle(K, rb, rf)
    segs = [Arc(0.0, 0.0, ra, -half_pitch, -tip_half), Involute(rb, K, -1.0, ra, flank_hi)]
    if right_fillet is not None:
        left = _mirror_arc(right_fillet)
        segs.append(left)
    segs.append(Arc(0.0, 0.0, rf, -root_beta, root_beta))
    if right_fillet is not None:
        segs.append(right_fillet)
    segs += [Involute(rb, K, +1.0, flank_hi, ra), Arc(0.0, 0.0, ra, tip_half, half_pitch)]
    return RingOutline(z, tuple(segs), rho)


def _unwrap(a0, a1):
    """a1 shifted by 2 pi so that |a1 - a0| < pi."""
    while a1 - a0 > math.pi:
        a1 -= 2 * math.pi
    while a1 - a0 < -math.pi:
        a1 += 2 * math.pi
    return a1


def _mirror_arc(arc: Arc) -> Arc:
    """Mirror x -> -x, keeping the traversal in increasing beta (so the ends swap)."""
    return Arc(-arc.cx, arc.cy, arc.radius, -arc.beta1, -arc.beta0)


def tooth_cam_angles(design: Design, wg_angle: float = 0.0) -> np.ndarray:
    """Cam angle theta (rad, in (-pi, pi]) of every FS tooth at a wave-generator angle (rad).

    Tooth k, whose undeformed angle relative to the cam is 2 pi k/z1 - (1 + 2/z1)
    wg_angle (the flexspline turns by -2/z1 of the cam with the circular spline
    fixed), sits at the cam angle theta with s(theta)/r equal to it (MODEL.md 3).
    """
    from . import _kernels as kern
    from .meshing import pack

    g = derive_one(design)
    p = pack(design.gear, g)[0]
    z1 = design.gear.z1
    r = g.r
    thetas = np.empty(z1)
    for k in range(z1):
        rel = 2 * math.pi * k / z1 - (1.0 + 2.0 / z1) * wg_angle
        rel = (rel + math.pi) % (2 * math.pi) - math.pi  # (-pi, pi]
        target = rel * r

        def arc(theta):
            return kern.kinematics(p, theta)[5] - target

        if abs(abs(rel) - math.pi) < 1e-12:
            thetas[k] = math.pi  # the tooth opposite tooth 0, on the other end of the major axis
        elif rel == 0.0:
            thetas[k] = 0.0
        else:  # s(theta) is odd and increasing on [-pi, pi]
            thetas[k] = brentq(arc, -math.pi, math.pi, xtol=1e-14)
    return thetas


def rotate(points, angle: float) -> np.ndarray:
    """Points (..., 2) turned by a polar angle in the beta convention ((0, 1) goes to (sin a, cos a))."""
    points = np.asarray(points, dtype=float)
    c, s = math.cos(angle), math.sin(angle)
    return np.stack([points[..., 0] * c + points[..., 1] * s, -points[..., 0] * s + points[..., 1] * c], axis=-1)


def place(points, row, r: float) -> np.ndarray:
    """Local FS tooth points (n, 2) placed by a tooth_placements row (x, y, axis)."""
    x, y, axis = row
    local = np.asarray(points, dtype=float) - (0.0, r)
    return rotate(local, axis) + (x, y)


def tooth_placements(design: Design, wg_angle: float = 0.0, cam_angles=None) -> np.ndarray:
    """Global placement of every FS tooth on the cam at a wave-generator angle (rad).

    Rigid teeth on the neutral curve (MODEL.md 3), at the cam angles of
    tooth_cam_angles. Returns rows (x, y, axis angle) in the fixed frame: the
    tooth's local point (0, r) goes to (x, y) and its axis to the polar angle
    (beta convention) given, so a local point (x', y') lands at
    (x, y) + rot(axis) (x', y' - r) (see place). The circular spline's space k stays
    at 2 pi k/z2. cam_angles: tooth_cam_angles at this wave-generator angle, if known.
    """
    from . import _kernels as kern
    from .meshing import pack

    p = pack(design.gear, derive_one(design))[0]
    thetas = tooth_cam_angles(design, wg_angle) if cam_angles is None else cam_angles
    rows = np.empty((thetas.size, 3))
    for k, theta in enumerate(thetas):
        rho_e, mu, rho, theta_d, *_ = kern.kinematics(p, theta)
        theta_n = mu - theta_d
        rows[k] = (rho * math.sin(theta_n + wg_angle), rho * math.cos(theta_n + wg_angle), mu + wg_angle)
    return rows
