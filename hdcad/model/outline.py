"""Exact tooth outlines as plain segment lists, for the CAD layer, DXF and pictures.

One pitch sector of a toothed ring is a list of segments in order of increasing
polar angle beta (measured from +y towards +x, MODEL.md 3): involute flanks
(with their radial continuation below the base circle), circular arcs (tip,
root, root fillets) and nothing else. The CAD layer turns each segment into an
edge; nothing here imports a CAD kernel.

The flanks are those of MODEL.md 2. The root is shaped as on a real tooth: a
fillet arc tangent to the flank and to the root circle replaces the sharp corner
of the model's outline (it lies below the working flank, in the space). A tip round,
where asked for, does the same at the tip's corners, inside the tooth.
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

    def distance(self, points) -> np.ndarray:
        """Distance (mm) of points (n, 2) to the whole ring's outline, from each segment's closed form: the
        involute's generating line, its radial continuation, an arc's radius (an end point beyond a segment)."""
        q = np.asarray(points, dtype=float).reshape(-1, 2)
        pitch = 2 * math.pi / self.teeth
        turn = -pitch * np.round(np.arctan2(q[:, 0], q[:, 1]) / pitch)  # each point into the sector about beta = 0
        c, s = np.cos(turn), np.sin(turn)
        q = np.column_stack([q[:, 0] * c + q[:, 1] * s, -q[:, 0] * s + q[:, 1] * c])
        return np.min([_segment_distance(seg, q) for seg in self.segments], axis=0)


def _segment_distance(seg, q: np.ndarray) -> np.ndarray:
    """Distance of points q (n, 2) to one segment of an outline."""
    ends = np.array([seg.point(seg.r0), seg.point(seg.r1)] if isinstance(seg, Involute) else
                    [seg.points(2)[0], seg.points(2)[-1]])  # fmt: skip
    to_ends = np.min(np.linalg.norm(q[:, None, :] - ends[None], axis=2), axis=1)
    R = np.hypot(q[:, 0], q[:, 1])
    if isinstance(seg, Involute):
        lo, hi = sorted((seg.r0, seg.r1))
        on = (R >= lo) & (R <= hi)
        beta = np.arctan2(q[:, 0], q[:, 1])
        radial = np.abs(R * np.sin(beta - seg.side * seg.K))  # the continuation below the base circle
        return np.where(on, np.where(R >= seg.rb, seg.distance(q), radial), to_ends)
    d = q - (seg.cx, seg.cy)
    angle = np.arctan2(d[:, 0], d[:, 1])
    lo, hi = sorted((seg.beta0, seg.beta1))
    angle = lo + np.mod(angle - lo, 2 * math.pi)  # into [lo, lo + 2 pi)
    return np.where(angle <= hi, np.abs(np.hypot(d[:, 0], d[:, 1]) - seg.radius), to_ends)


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
    """Fillet circle of radius rho tangent to a circle (root: the root circle, or a tip
    circle for a tip round) and to the right flank.

    sign: +1 where the centre lies outside that circle (root + rho: an external
    gear's root, an internal one's tip), -1 inside it (root - rho). inside_sign: the
    sign of the signed flank distance on the fillet's side (+1 out of an FS tooth or
    inside a CS tooth, -1 inside an FS tooth or a CS space).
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


def _geometry(design: Design, geometry: Geometry | None) -> Geometry:
    """The design's geometry with float fields (derived here unless given)."""
    return derive_one(design).at(0) if geometry is None else geometry


def _check_buildable(design: Design, g: Geometry) -> None:
    where = f"[mesh] x1={design.mesh.x1} x2={design.mesh.x2} h1={design.mesh.h1} h2={design.mesh.h2}"
    if g.fs_pointed:
        raise DesignError(f"{where}: FS tooth is pointed (tip thickness {g.tip_thickness_fs:.4f} mm), cannot build")
    if g.cs_pointed:
        raise DesignError(f"{where}: CS tooth is pointed (tip thickness {g.tip_thickness_cs:.4f} mm), cannot build")
    if g.fs_fused:
        raise DesignError(f"{where}: FS root is fused (root space {g.root_space_fs:.4f} mm), cannot build")
    if g.cs_fused:
        raise DesignError(f"{where}: CS root is fused (root space {g.root_space_cs:.4f} mm), cannot build")


def fillet_radius(root_space: float, requested: float) -> float:
    """The root fillet radius (mm) a root space allows: the requested one, at most 0.45 of the space."""
    # the fillet must fit in half the root space with room to spare
    return max(min(requested, 0.45 * root_space), 0.0)


def flexspline_outline(design: Design, fillet: float | None = None, geometry: Geometry | None = None,
                       tip_round: float = 0.0) -> RingOutline:  # fmt: skip
    """External FS tooth ring (undeformed), one sector from beta = -pi/z1 to +pi/z1.

    fillet: root fillet radius in modules (ROOT_FILLET if None); geometry: the
    design's (Geometry.at form), derived here if None; tip_round: the radius (mm)
    of an arc tangent to each flank and to the tip circle in place of the tip's
    corner (0: sharp corners, the model's outline).
    """
    g = _geometry(design, geometry)
    _check_buildable(design, g)
    z = design.gear.z1
    m = design.gear.module
    rb, K, rf, ra = g.rb1, g.K1, g.rf1, g.ra1
    rho = fillet_radius(g.root_space_fs, (ROOT_FILLET if fillet is None else fillet) * m)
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
    flank_hi, tip_beta, right_round = ra, tip_half, None
    if tip_round > 0:
        tip_beta, flank_hi, (fx, fy), (cx, cy) = _fillet(rb, K, ra, tip_round, -1.0, -1.0)
        if tip_beta <= 0 or flank_hi <= right_flank_lo:
            raise DesignError(f"FS tip round {tip_round:.4f} mm does not fit the tooth's tip")
        right_round = Arc(cx, cy, tip_round, tip_beta, _unwrap(tip_beta, math.atan2(fx - cx, fy - cy)))
    segs.append(Involute(rb, K, -1.0, right_flank_lo, flank_hi))
    if right_round is not None:
        segs.append(_mirror_arc(right_round))
    segs.append(Arc(0.0, 0.0, ra, -tip_beta, tip_beta))
    if right_round is not None:
        segs.append(right_round)
    segs.append(Involute(rb, K, +1.0, flank_hi, right_flank_lo))
    if right_fillet is not None:
        segs.append(right_fillet)
    segs.append(Arc(0.0, 0.0, rf, root_beta, half_pitch))
    return RingOutline(z, tuple(segs), rho)


def circular_spline_outline(design: Design, fillet: float | None = None, geometry: Geometry | None = None,
                            tip_round: float = 0.0) -> RingOutline:  # fmt: skip
    """Internal CS tooth ring, one sector from beta = -pi/z2 (tooth centre) to +pi/z2 (arguments as flexspline_outline)."""
    g = _geometry(design, geometry)
    _check_buildable(design, g)
    z = design.gear.z2
    m = design.gear.module
    rb, K, ra, rf = g.rb2, g.K2, g.ra2, g.rf2
    rho = fillet_radius(g.root_space_cs, (ROOT_FILLET if fillet is None else fillet) * m)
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
    flank_lo, tip_beta, right_round = ra, tip_half, None
    if tip_round > 0:
        tip_beta, flank_lo, (fx, fy), (cx, cy) = _fillet(rb, K, ra, tip_round, +1.0, +1.0)
        if tip_beta >= half_pitch or flank_lo >= flank_hi:
            raise DesignError(f"CS tip round {tip_round:.4f} mm does not fit the tooth's tip")
        right_round = Arc(cx, cy, tip_round, (a := math.atan2(fx - cx, fy - cy)), _unwrap(a, tip_beta + math.pi))
    segs = [Arc(0.0, 0.0, ra, -half_pitch, -tip_beta)]
    if right_round is not None:
        segs.append(_mirror_arc(right_round))
    segs.append(Involute(rb, K, -1.0, flank_lo, flank_hi))
    if right_fillet is not None:
        left = _mirror_arc(right_fillet)
        segs.append(left)
    segs.append(Arc(0.0, 0.0, rf, -root_beta, root_beta))
    if right_fillet is not None:
        segs.append(right_fillet)
    segs.append(Involute(rb, K, +1.0, flank_hi, flank_lo))
    if right_round is not None:
        segs.append(right_round)
    segs.append(Arc(0.0, 0.0, ra, tip_beta, half_pitch))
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


def rotate(points, angle: float) -> np.ndarray:
    """Points (..., 2) turned by a polar angle in the beta convention ((0, 1) goes to (sin a, cos a))."""
    points = np.asarray(points, dtype=float)
    c, s = math.cos(angle), math.sin(angle)
    return np.stack([points[..., 0] * c + points[..., 1] * s, -points[..., 0] * s + points[..., 1] * c], axis=-1)


def place(points, row, r: float) -> np.ndarray:
    """Local FS tooth points (n, 2) placed by a row (x, y, axis) of CamKinematics.tooth_placements."""
    x, y, axis = row
    local = np.asarray(points, dtype=float) - (0.0, r)
    return rotate(local, axis) + (x, y)
