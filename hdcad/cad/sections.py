"""The mesh check at a section of the face (hdcad/MODEL.md 10): the solids cut at its axial position.

The flexspline tooth solid (lofted where its teeth are modified along the face) and the circular-spline sector
are cut by the plane z = u face_width: OCCT's exact section of their B-rep faces, each edge of the cut divided
into chords that sag from it by less than the check's deflection (as a tessellation's chords do, without
tessellating the solids). The FS cut is placed by that section's own kinematics (its equivalent design: the cam
deforming the rim by w0 s(u)) and measured against the CS cut in 2D, as MODEL.md 4 defines g: the smallest
distance between the outlines where apart, minus the largest one-sided penetration depth where they overlap; c
is the tip-normal ray against the CS right space flank.

A SectionPair answers the same questions as check.ToothPair (clearance, touches, tip_backlash, placement), so
the lobe's teeth, the whole ring and the angular backlash are measured by the same code at any section.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..drive import Drive
from ..model.face import equivalent_design

#: Neighbouring vertices of the other outline whose segments are searched for each point.
NEIGHBOURS = 6
#: Clearances beyond this (mm) are reported as this: only the closest teeth are compared with the model (check
#: compares under 50 um), and an overlap's crossing lies within a segment's length of some vertex.
REACH_MM = 0.2


#: GCPnts_TangentialDeflection estimates a chord's sag on the curve's parameter, which can exceed the asked
#: deflection by a fraction of a percent: asked for this share of it, every chord sags by less.
SAG_SHARE = 0.95


def cut(solid, z: float, deflection_mm: float, angular_rad: float) -> np.ndarray:
    """The segments (n, 2, 2) where the plane at height z cuts a solid: its B-rep faces cut exactly
    (BRepAlgoAPI_Section), each edge of the cut divided into chords within deflection_mm of it."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Section
    from OCP.GCPnts import GCPnts_TangentialDeflection
    from OCP.gp import gp_Dir, gp_Pln, gp_Pnt
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    section = BRepAlgoAPI_Section(solid.wrapped, gp_Pln(gp_Pnt(0.0, 0.0, z), gp_Dir(0.0, 0.0, 1.0)), False)
    section.Approximation(True)
    section.Build()
    if not section.IsDone():
        raise RuntimeError(f"the plane z = {z:.6f} mm could not be cut through the solid")
    segments = []
    edges = TopExp_Explorer(section.Shape(), TopAbs_EDGE)
    while edges.More():
        chords = GCPnts_TangentialDeflection(BRepAdaptor_Curve(TopoDS.Edge_s(edges.Current())), angular_rad,
                                             SAG_SHARE * deflection_mm, 2)  # fmt: skip
        points = np.array([[chords.Value(i).X(), chords.Value(i).Y()] for i in range(1, chords.NbPoints() + 1)])
        segments.append(np.stack([points[:-1], points[1:]], axis=1))
        edges.Next()
    if not segments:
        raise RuntimeError(f"the plane z = {z:.6f} mm does not cut the solid")
    return np.concatenate(segments)


class Outline2D:
    """A closed outline as a soup of segments: distances to it and inside tests (even-odd crossings)."""

    def __init__(self, segments: np.ndarray):
        self.a = segments[:, 0].copy()
        self.b = segments[:, 1].copy()
        self.points = np.vstack([self.a, self.b])
        self.tree = cKDTree(self.points)

    def distance(self, q: np.ndarray) -> np.ndarray:
        """Distance of points q (n, 2) to the outline: exact to the segments of the nearest vertices; REACH_MM
        where no vertex lies within twice that (the chords near the teeth are far shorter)."""
        k = min(NEIGHBOURS, len(self.points))
        dist, idx = self.tree.query(q, k=k, distance_upper_bound=2 * REACH_MM)
        idx = np.asarray(idx).reshape(len(q), -1)
        far = idx[:, 0] >= len(self.points)
        idx = np.where(idx >= len(self.points), idx[:, :1], idx)  # missing neighbours repeat the nearest
        out = np.full(len(q), REACH_MM)
        if far.all():
            return out
        q, idx = q[~far], idx[~far]
        seg = idx % len(self.a)
        a, d = self.a[seg], self.b[seg] - self.a[seg]
        rel = q[:, None, :] - a
        t = np.clip(np.einsum("nki,nki->nk", rel, d) / np.maximum(np.einsum("nki,nki->nk", d, d), 1e-300), 0.0, 1.0)
        out[~far] = np.minimum(np.min(np.linalg.norm(rel - t[..., None] * d, axis=2), axis=1), REACH_MM)
        return out

    def inside(self, q: np.ndarray) -> np.ndarray:
        """Whether points q (n, 2) lie inside the closed outline (a ray towards +x crosses it an odd number of times)."""
        ay, by = self.a[None, :, 1], self.b[None, :, 1]
        qy = q[:, None, 1]
        spans = (ay > qy) != (by > qy)
        with np.errstate(divide="ignore", invalid="ignore"):
            x = self.a[None, :, 0] + (qy - ay) * (self.b[None, :, 0] - self.a[None, :, 0]) / (by - ay)
        return (np.sum(spans & (x > q[:, None, 0]), axis=1) % 2) == 1

    def moved(self, M: np.ndarray) -> "Outline2D":
        """The outline transformed by a 4x4 placement (its rotation about z and translation in x, y)."""
        R, t = M[:2, :2], M[:2, 3]
        return Outline2D(np.stack([self.a @ R.T + t, self.b @ R.T + t], axis=1))

    def ray(self, origin: np.ndarray, direction: np.ndarray):
        """Where the line origin + t direction meets the segments: (t, points) of every crossing."""
        d = self.b - self.a
        denom = direction[0] * d[:, 1] - direction[1] * d[:, 0]
        rel = self.a - origin
        ok = np.abs(denom) > 1e-300
        t = np.where(ok, (rel[:, 0] * d[:, 1] - rel[:, 1] * d[:, 0]) / np.where(ok, denom, 1.0), np.nan)
        s = np.where(ok, (rel[:, 0] * direction[1] - rel[:, 1] * direction[0]) / np.where(ok, denom, 1.0), np.nan)
        hit = ok & (s >= 0.0) & (s <= 1.0)
        return t[hit], origin + t[hit, None] * direction


def signed_clearance(fs: Outline2D, cs: Outline2D) -> tuple[float, bool]:
    """g of MODEL.md 4 between two placed outlines (mm, at most REACH_MM), and whether they overlap.

    Only vertices within REACH_MM of the other outline can lie inside it (two outlines that overlap cross,
    and a crossing lies within a segment's length of a vertex), so only they are tested.
    """
    d_fs = cs.distance(fs.points)
    d_cs = fs.distance(cs.points)
    apart = float(min(d_fs.min(), d_cs.min()))
    near_fs, near_cs = d_fs < REACH_MM, d_cs < REACH_MM
    in_cs = np.zeros(len(d_fs), bool)
    in_fs = np.zeros(len(d_cs), bool)
    in_cs[near_fs] = cs.inside(fs.points[near_fs])
    in_fs[near_cs] = fs.inside(cs.points[near_cs])
    if not (in_cs.any() or in_fs.any()):
        return apart, False
    depth = max(d_fs[in_cs].max(initial=0.0), d_cs[in_fs].max(initial=0.0))
    return -float(depth), True


@dataclass
class SectionPair:
    """The FS tooth and the CS sector cut at section u, the FS placed by the section's kinematics.

    Args:
        solid_drive: the drive whose solids are cut.
        u: the section (0 at the open end).
        tooth, sector: the solids (check.ToothPair's).
        deflection_mm, angular_rad: the chords' largest sag from the cut (mm) and turn (rad).
    """

    solid_drive: Drive
    u: float
    tooth: object = field(repr=False)
    sector: object = field(repr=False)
    deflection_mm: float
    angular_rad: float

    def __post_init__(self):
        F = self.solid_drive.sizes.face_width
        self.z = min(max(self.u * F, 1e-6 * F), F * (1 - 1e-6))  # a cap face is not a section
        # the section's planar model: its kinematics, radii and tip ray (MODEL.md 10)
        self.drive = Drive(equivalent_design(self.solid_drive.design, self.u))
        self.tooth_outline = Outline2D(cut(self.tooth, self.z, self.deflection_mm, self.angular_rad))
        self.sector_outline = Outline2D(cut(self.sector, self.z, self.deflection_mm, self.angular_rad))

    @property
    def discretisation(self) -> str:
        """How the solids are measured, for the check's report."""
        count = len(self.tooth_outline.a) + len(self.sector_outline.a)
        return (f"the solids cut at z = {self.z:.3f} mm (u = {self.u:.3f}), chords within"
                f" {self.deflection_mm * 1e3:.2f} um of the cut: {count} segments (tooth + CS sector)")

    def clearance(self, M: np.ndarray) -> tuple[float, bool]:
        """Signed clearance (mm) of the tooth's cut placed by M against the sector's cut, and whether they overlap."""
        return signed_clearance(self.tooth_outline.moved(M), self.sector_outline)

    def touches(self, M: np.ndarray) -> bool:
        value, overlap = self.clearance(M)
        return overlap or value <= 0.0

    def tip_backlash(self, M: np.ndarray) -> float:
        """c (mm) on the cuts: the section's tip-normal ray, placed by M, against the CS right space flank between
        its end radii (check.ToothPair.tip_backlash in the plane); NaN where it misses."""
        tip, normal = self.drive.kinematics.tip_ray
        origin = M[:2, :2] @ tip + M[:2, 3]
        direction = M[:2, :2] @ normal
        t, hits = self.sector_outline.ray(origin, direction)
        g = self.drive.geometry
        radius, angle = np.hypot(hits[:, 0], hits[:, 1]), np.arctan2(hits[:, 0], hits[:, 1])
        flank = ((angle > 0) & (angle < math.pi / self.drive.gear.z2) & (radius >= max(g.ra2_eff, g.rb2))
                 & (radius <= g.rf2_eff + 2 * self.deflection_mm))  # fmt: skip
        if not flank.any():
            return math.nan
        t = t[flank]
        return float(t[np.argmin(np.abs(t))])

    def placement(self, theta: float) -> np.ndarray:
        """The transform of the section's FS tooth of cam angle theta (rad) into its CS space's frame."""
        from .check import _rotation

        k = self.drive.kinematics.at(theta)
        return _rotation(float(k.psi), float(k.tx), float(k.ty))
