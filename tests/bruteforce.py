"""Independent dense brute-force evaluation of MODEL.md, for the tests.

Nothing here calls hdcad's kernels: the cam arc length is integrated with
scipy.integrate.quad, b is found by brentq on that integral, the tooth outlines
are sampled as dense polylines straight from the half-angle formulas, inside
tests use matplotlib's polygon containment, and distances come from k-d trees
over the sampled points (refined by re-sampling densely around the best pairs).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import quad
from scipy.optimize import brentq
from scipy.spatial import cKDTree


class Reference:
    """MODEL.md for one design, written independently of hdcad.model."""

    def __init__(self, gear, x):
        x1, x2, h1, h2, w, c = (float(v) for v in x)
        self.z1, self.z2 = gear.z1, gear.z2
        m, al = gear.module, math.radians(gear.alpha_deg)
        self.w0 = w * m
        self.r = (gear.bore_diameter + gear.rim_thickness) / 2
        self.H = gear.bearing_thickness + gear.rim_thickness / 2
        rc = gear.bore_diameter / 2 - gear.bearing_thickness
        self.a = rc + self.w0
        self.b = brentq(lambda b: self.cam_arc_param(math.pi * 2, b) - 2 * math.pi * rc, 0.5 * rc, rc, xtol=1e-14)
        inv = math.tan(al) - al
        self.rb1 = m * self.z1 / 2 * math.cos(al)
        self.K1 = m * (math.pi / 2 + 2 * x1 * math.tan(al)) / (m * self.z1) + inv
        self.rf1 = gear.bore_diameter / 2 + gear.rim_thickness
        self.ra1 = self.rf1 + h1 * m
        self.rb2 = m * self.z2 / 2 * math.cos(al)
        self.K2 = m * (math.pi / 2 + 2 * x2 * math.tan(al)) / (m * self.z2) + inv
        self.ra2 = self.rf1 + self.w0 + c * m
        self.rf2 = self.ra2 + h2 * m

    @classmethod
    def section(cls, gear, x, taper, crowning, u, design_section, scale):
        """Section u of a face (MODEL.md 10) from its own definition, not from an equivalent design: the cam
        deforms the rim by w0 s (b solved again), the FS profile shift is x1(u), and the circular spline and
        every radius are the design section's."""
        x = [float(v) for v in x]
        x1 = x[0] + taper * (design_section - u) + crowning * (u - design_section) ** 2
        ref = cls(gear, [x1, *x[1:]])  # ra2 and rf2 from the design section's w0 and c
        rc = gear.bore_diameter / 2 - gear.bearing_thickness
        ref.w0 *= scale
        ref.a = rc + ref.w0
        ref.b = brentq(lambda b: ref.cam_arc_param(math.pi * 2, b) - 2 * math.pi * rc, 0.5 * rc, rc, xtol=1e-14)
        return ref

    # --- half-angles: FS tooth, CS space (MODEL.md 2), radial below the base circle
    def eta1(self, R):
        R = np.maximum(R, self.rb1)
        al = np.arccos(self.rb1 / R)
        return self.K1 - (np.tan(al) - al)

    def eta2(self, R):
        R = np.maximum(R, self.rb2)
        al = np.arccos(self.rb2 / R)
        return self.K2 - (np.tan(al) - al)

    def _radius(self, f, target, lo, hi):
        return brentq(lambda R: f(R) - target, lo, hi, xtol=1e-15)

    def fs_radii(self):
        """(root end, tip end) of the FS flank over its real outline."""
        tip = self.ra1 if self.eta1(self.ra1) >= 0 else self._radius(self.eta1, 0.0, self.rb1, self.ra1)
        if self.eta1(self.rf1) > math.pi / self.z1:
            root = self._radius(self.eta1, math.pi / self.z1, max(self.rb1, self.rf1), tip)
        else:
            root = self.rf1
        return root, tip

    def cs_radii(self):
        """(tip end, root end) of the CS space flank over its real outline."""
        tooth = lambda R: math.pi / self.z2 - self.eta2(R)
        tip = self.ra2 if tooth(self.ra2) >= 0 else self._radius(tooth, 0.0, self.ra2, self.rf2)
        root = self.rf2 if self.eta2(self.rf2) >= 0 else self._radius(self.eta2, 0.0, tip, self.rf2)
        return tip, root

    # --- kinematics (MODEL.md 3) with a quadrature arc length
    def cam_arc_param(self, t, b=None):
        b = self.b if b is None else b
        a = self.a
        return quad(lambda s: math.hypot(b * math.cos(s), a * math.sin(s)), 0.0, t, epsabs=1e-14, epsrel=1e-14, limit=200)[0]

    def placement(self, theta):
        a, b, H, r = self.a, self.b, self.H, self.r
        rho_e = a * b / math.sqrt((a * math.sin(theta)) ** 2 + (b * math.cos(theta)) ** 2)
        P = rho_e * np.array([math.sin(theta), math.cos(theta)])
        mu = math.atan2(P[0] / b**2, P[1] / a**2)
        N = P + H * np.array([math.sin(mu), math.cos(mu)])
        rho = math.hypot(*N)
        theta_d = mu - math.atan2(N[0], N[1])
        t = math.atan2(a * math.sin(theta), b * math.cos(theta))
        s = self.cam_arc_param(t) + H * mu
        psi = mu - self.z1 * s / (self.z2 * r)
        return psi, rho, theta_d, s

    def turned_placement(self, u, delta):
        """(psi, rho, theta_d, s) of the FS tooth of undeformed angle u (|u| <= pi/2) with the flexspline turned
        by delta at the output: at the cam angle of neutral arc r (u + delta), in the CS frame z1 u / z2."""
        target = self.r * (u + delta)
        theta = brentq(lambda t: self.placement(t)[3] - target, -math.pi / 2 - 0.2, math.pi / 2 + 0.2, xtol=1e-15)
        psi, rho, theta_d, s = self.placement(theta)
        mu = psi + self.z1 * s / (self.z2 * self.r)
        return mu - self.z1 * u / self.z2, rho, theta_d, s

    def to_cs(self, theta, pts):
        psi, rho, theta_d, _ = self.placement(theta) if not isinstance(theta, tuple) else theta
        x, y = pts[:, 0], pts[:, 1]
        X = x * math.cos(psi) + y * math.sin(psi) + rho * math.sin(psi - theta_d) - self.r * math.sin(psi)
        Y = -x * math.sin(psi) + y * math.cos(psi) + rho * math.cos(psi - theta_d) - self.r * math.cos(psi)
        return np.column_stack([X, Y])

    # --- outlines as dense polylines (lists of pieces, each an (n, 2) array)
    @staticmethod
    def _polar(R, ang):
        return np.column_stack([R * np.sin(ang), R * np.cos(ang)])

    def fs_pieces(self, spacing):
        root, tip = self.fs_radii()
        n = lambda length: max(int(length / spacing) + 2, 8)
        R = np.linspace(root, tip, n(tip - root + 0.5))
        right = self._polar(R, self.eta1(R))
        pieces = [right, right * [-1, 1]]
        if tip >= self.ra1 - 1e-15:
            half = self.eta1(self.ra1)
            ang = np.linspace(-half, half, n(2 * half * self.ra1))
            pieces.append(self._polar(np.full_like(ang, self.ra1), ang))
        if root <= self.rf1 + 1e-15:
            ang = np.linspace(self.eta1(self.rf1), math.pi / self.z1, n(self.rf1 * (math.pi / self.z1 - self.eta1(self.rf1))))
            arc = self._polar(np.full_like(ang, self.rf1), ang)
            pieces += [arc, arc * [-1, 1]]
        return pieces

    def cs_pieces(self, spacing, teeth=range(-2, 3)):
        tip, root = self.cs_radii()
        n = lambda length: max(int(length / spacing) + 2, 8)
        R = np.linspace(tip, root, n(root - tip + 0.5))
        eta = self.eta2(R)
        pieces = []
        for k in teeth:
            centre = (2 * k + 1) * math.pi / self.z2
            for side in (-1, 1):  # tooth flanks: spaces at centre -/+ pi/z2
                space = centre + side * math.pi / self.z2
                pieces.append(self._polar(R, space - side * eta))
            if tip <= self.ra2 + 1e-15:
                half = math.pi / self.z2 - self.eta2(self.ra2)
                ang = np.linspace(centre - half, centre + half, n(2 * half * self.ra2))
                pieces.append(self._polar(np.full_like(ang, self.ra2), ang))
            if root >= self.rf2 - 1e-15:
                e = self.eta2(self.rf2)
                for space in (centre - math.pi / self.z2, centre + math.pi / self.z2):
                    ang = np.linspace(space - e, space + e, n(2 * e * self.rf2))
                    pieces.append(self._polar(np.full_like(ang, self.rf2), ang))
        return pieces

    # --- solids as polar predicates (MODEL.md 2), for the sign of distances
    def fs_inside(self, local):
        R = np.hypot(local[:, 0], local[:, 1])
        beta = np.abs(np.arctan2(local[:, 0], local[:, 1]))
        return (beta <= math.pi / self.z1) & ((R <= self.rf1) | ((R <= self.ra1) & (beta <= self.eta1(R))))

    def cs_inside(self, pts):
        R = np.hypot(pts[:, 0], pts[:, 1])
        beta = np.arctan2(pts[:, 0], pts[:, 1])
        pitch = 2 * math.pi / self.z2
        off = np.abs(beta - pitch * np.round(beta / pitch))
        return (R >= self.ra2) & ((R >= self.rf2) | (off >= self.eta2(R)))

    def _local(self, theta, P):
        psi, rho, theta_d, _ = self.placement(theta) if not isinstance(theta, tuple) else theta
        X = P[:, 0] - (rho * math.sin(psi - theta_d) - self.r * math.sin(psi))
        Y = P[:, 1] - (rho * math.cos(psi - theta_d) - self.r * math.cos(psi))
        return np.column_stack([X * math.cos(psi) - Y * math.sin(psi), X * math.sin(psi) + Y * math.cos(psi)])

    #: Points farther than this (mm) from the other outline count as this far.
    REACH = 0.5

    @classmethod
    def _polyline_distance(cls, points, pieces, k=8):
        """Distance from each point to the union of polylines (exact per segment), capped at REACH."""
        verts = np.vstack(pieces)
        piece_id = np.concatenate([np.full(len(pc), i) for i, pc in enumerate(pieces)])
        tree = cKDTree(verts)
        dist, idx = tree.query(points, k=k, distance_upper_bound=cls.REACH)
        near = np.isfinite(dist[:, 0])
        points = points[near]
        idx = idx[near]
        capped = np.full(len(near), cls.REACH)
        best = np.full(len(points), np.inf)
        for nb in (-1, 1):
            j0 = np.minimum(idx, len(verts) - 1)  # missing neighbours (index n) repeat the nearest
            j0 = np.where(idx < len(verts), idx, j0[:, :1])
            j1 = np.clip(j0 + nb, 0, len(verts) - 1)
            same = piece_id[j0] == piece_id[j1]
            a = verts[j0]
            seg = verts[j1] - a
            rel = points[:, None, :] - a
            L2 = np.maximum(np.einsum("ijk,ijk->ij", seg, seg), 1e-300)
            t = np.clip(np.einsum("ijk,ijk->ij", rel, seg) / L2, 0.0, 1.0)
            d = np.linalg.norm(rel - t[..., None] * seg, axis=2)
            d = np.where(same, d, np.linalg.norm(rel, axis=2))
            best = np.minimum(best, d.min(axis=1))
        capped[near] = np.minimum(best, cls.REACH)
        return capped

    # --- the measures of MODEL.md 4
    def clearance(self, theta, spacing=1e-4):
        """g(theta) in mm: dense outlines, point-to-polyline distances, signs by the solids.

        theta: a cam angle, or a placement tuple (psi, rho, theta_d, s) such as turned_placement gives.
        """
        fs_local = self.fs_pieces(spacing)
        fs_cs = [self.to_cs(theta, pc) for pc in fs_local]
        cs = self.cs_pieces(spacing)
        A = np.vstack(fs_cs)
        Bp = np.vstack(cs)
        da = self._polyline_distance(A, cs)
        sa = np.where(self.cs_inside(A), -da, da)
        db = self._polyline_distance(Bp, fs_cs)
        sb = np.where(self.fs_inside(self._local(theta, Bp)), -db, db)
        return float(min(sa.min(), sb.min()))

    def backlash(self, theta, spacing=1e-6):
        """c(theta) in mm: the tip normal intersected with the dense CS right space flank."""
        root, tip = self.fs_radii()
        roll = math.sqrt(tip**2 - self.rb1**2) / self.rb1
        h = float(self.eta1(tip))
        P_local = self._polar(np.array([tip]), np.array([h]))
        # outward normal: the base-circle tangent through the flank point, away from the tooth
        T = self.rb1 * np.array([math.sin(h - math.atan(roll)), math.cos(h - math.atan(roll))])
        n_local = (P_local[0] - T) / np.linalg.norm(P_local[0] - T)
        P = self.to_cs(theta, P_local)[0]
        psi = self.placement(theta)[0]
        n = np.array([n_local[0] * math.cos(psi) + n_local[1] * math.sin(psi), -n_local[0] * math.sin(psi) + n_local[1] * math.cos(psi)])
        cs_tip, cs_root = self.cs_radii()
        R = np.linspace(cs_tip, cs_root, int((cs_root - cs_tip) / spacing) + 2)
        F = self._polar(R, self.eta2(R))
        side = (F[:, 0] - P[0]) * n[1] - (F[:, 1] - P[1]) * n[0]
        idx = np.flatnonzero(np.sign(side[:-1]) * np.sign(side[1:]) <= 0)
        if idx.size == 0:
            return math.nan
        ts = []
        for i in idx:
            f0, f1 = side[i], side[i + 1]
            lam = f0 / (f0 - f1) if f0 != f1 else 0.0
            Q = F[i] + lam * (F[i + 1] - F[i])
            ts.append(float(np.dot(Q - P, n)))
        return min(ts, key=abs)
