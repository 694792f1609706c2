"""Interference checks on the tessellated solids, cross-validating the analytic g(theta).

The flexspline tooth solid and a sector of the circular-spline solid (six teeth
around one tooth space, cut from the CircularSpline part by a boolean) are
tessellated once with OCCT at a linear deflection of 0.1 um; every check places
the tooth mesh rigidly by the kinematics of MODEL.md 3 in the frame of the sector
and measures, on the meshes:

- where they are apart: the minimum distance between the two triangle meshes,
  from python-fcl through trimesh's CollisionManager (exact triangle-triangle
  distances over bounding-volume trees);
- where fcl reports a collision: minus the largest one-sided penetration depth,
  MODEL.md 4's definition applied to the meshes: the signed distances
  (trimesh.proximity.signed_distance) of the boundary vertices of each mesh,
  lifted to mid face width, into the other mesh.

The solids are straight prisms, so at mid face width these are the distances of
the 2D outlines; the mesh value differs from the analytic g only by the flank
B-splines' deviation (under 0.05 um) and the tessellation's chords (under the
deflection).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import trimesh
from build123d import Location, Polyline, Solid, extrude, make_face

from ..drive import Drive
from ..model import curves
from ..model.design import Design
from .parts import CircularSpline, tooth_solid

#: Linear deflection of the tessellation (mm) and its angular deflection (rad).
MESH_DEFLECTION_MM = 1e-4
ANGULAR_DEFLECTION = 0.02
#: The comparison passes when mesh and analytic clearance differ by at most this
#: wherever the clearance is below COMPARE_BELOW_UM.
AGREEMENT_UM = 0.5
COMPARE_BELOW_UM = 50.0
#: Circular-spline pitches on each side of the tooth space kept in the sector.
SECTOR_PITCHES = 3
#: Wave-generator angles of the whole-ring check, as fractions of the FS tooth
#: pitch added to the requested angle: every tooth passes four relative positions.
RING_PITCH_FRACTIONS = (0.0, 0.25, 0.5, 0.75)


def _rotation(angle: float, tx: float = 0.0, ty: float = 0.0) -> np.ndarray:
    """4x4 transform of a rotation by the polar angle ``angle`` (beta convention:
    (0, 1) goes to (sin angle, cos angle)) followed by a translation."""
    c, s = math.cos(angle), math.sin(angle)
    M = np.eye(4)
    M[:2, :2] = [[c, s], [-s, c]]
    M[0, 3], M[1, 3] = tx, ty
    return M


def _to_trimesh(shape, deflection: float) -> trimesh.Trimesh:
    vertices, triangles = shape.tessellate(deflection, ANGULAR_DEFLECTION)
    mesh = trimesh.Trimesh(np.array([tuple(v) for v in vertices]), np.array(triangles))
    if not mesh.is_watertight:
        raise RuntimeError("tessellation is not watertight")
    return mesh


def _outline_points(mesh: trimesh.Trimesh, z: float) -> np.ndarray:
    """Vertices of the side walls on the top face, moved to height z."""
    wall = np.abs(mesh.face_normals[:, 2]) < 0.5
    top = mesh.vertices[:, 2].max()
    idx = np.unique(mesh.faces[wall])
    pts = mesh.vertices[idx]
    pts = pts[np.isclose(pts[:, 2], top)].copy()
    pts[:, 2] = z
    return pts


@dataclass
class ToothPair:
    """Meshes of one FS tooth (local frame) and a CS sector around the space on +Y."""

    drive: Drive
    deflection_mm: float = MESH_DEFLECTION_MM
    tooth: trimesh.Trimesh = field(init=False)
    sector: trimesh.Trimesh = field(init=False)

    def __post_init__(self):
        self.drive = Drive.of(self.drive)
        sizes = self.drive.sizes
        z2 = self.drive.gear.z2
        half = SECTOR_PITCHES * 2 * math.pi / z2
        R = sizes.cs_outer_diameter
        wedge_outline = Polyline(
            (0, 0), (R * math.sin(-half), R * math.cos(-half)), (0, R), (R * math.sin(half), R * math.cos(half)),
            close=True,
        )  # fmt: skip
        wedge = extrude(make_face(wedge_outline), amount=3 * sizes.face_width).moved(
            Location((0, 0, -sizes.face_width))
        )
        sector = CircularSpline(self.drive).intersect(wedge)
        sector = sector[0] if isinstance(sector, list) else sector
        if not isinstance(sector, Solid):
            sector = sector.solids()[0]
        self.tooth = _to_trimesh(tooth_solid(self.drive), self.deflection_mm)
        self.sector = _to_trimesh(sector, self.deflection_mm)
        mid = 0.5 * sizes.face_width
        self._tooth_points = _outline_points(self.tooth, mid)
        self._sector_points = _outline_points(self.sector, mid)
        self._manager = trimesh.collision.CollisionManager()
        self._manager.add_object("circular_spline", self.sector)
        self._tooth_radius = float(np.max(np.linalg.norm(self._tooth_points[:, :2], axis=1)))

    @property
    def triangles(self) -> int:
        return len(self.tooth.faces) + len(self.sector.faces)

    def clearance(self, M: np.ndarray) -> tuple[float, bool]:
        """Signed clearance (mm) of the tooth placed by M against the sector, and whether they overlap."""
        if not self._manager.in_collision_single(self.tooth, transform=M):
            return float(self._manager.min_distance_single(self.tooth, transform=M)), False
        placed = self.tooth.copy()
        placed.apply_transform(M)
        fs_pts = trimesh.transform_points(self._tooth_points, M)
        # CS boundary points within reach of the tooth
        centre = M[:2, :2] @ np.array([0.0, self._tooth_radius * 0.97]) + M[:2, 3]
        near = self._sector_points[np.linalg.norm(self._sector_points[:, :2] - centre, axis=1) < 4.0 * self.drive.gear.module]
        depth = trimesh.proximity.signed_distance(self.sector, fs_pts).max()  # positive inside
        if len(near):
            depth = max(depth, trimesh.proximity.signed_distance(placed, near).max())
        return -float(depth), True

    def at_theta(self, theta: float) -> tuple[float, bool]:
        """The FS tooth of cam angle theta (rad) against its CS space, as in hdcad/MODEL.md 4."""
        k = self.drive.kinematics.at(theta)
        return self.clearance(_rotation(float(k.psi), float(k.tx), float(k.ty)))


@dataclass(frozen=True)
class RingCheck:
    """Whole-ring check at one wave-generator angle."""

    wg_angle_deg: float
    cam_angle_deg: np.ndarray  # cam angle of every FS tooth
    clearance_um: np.ndarray  # mesh clearance of every FS tooth against its CS neighbours
    overlapping: tuple  # (FS tooth, CS tooth space) pairs whose solids overlap

    def in_contact(self, jm_um: float) -> int:
        return int(np.sum(self.clearance_um <= jm_um))


@dataclass(frozen=True)
class CheckResult:
    theta_deg: np.ndarray
    analytic_um: np.ndarray
    mesh_um: np.ndarray
    max_abs_diff_um: float  # over the points with clearance below COMPARE_BELOW_UM
    passed: bool
    teeth_in_contact: int
    contact_ratio: float
    rings: tuple  # RingCheck at each wave-generator angle, the requested one first
    deflection_mm: float
    triangles: int
    seconds: float

    @property
    def overlapping(self) -> bool:
        return any(ring.overlapping for ring in self.rings)

    def to_json(self) -> dict:
        return {
            "points": [
                {"theta_deg": float(t), "analytic_um": float(a), "mesh_um": float(m)}
                for t, a, m in zip(self.theta_deg, self.analytic_um, self.mesh_um)
            ],
            "max_abs_diff_um": self.max_abs_diff_um,
            "passed": self.passed,
            "teeth_in_contact": self.teeth_in_contact,
            "contact_ratio": self.contact_ratio,
        }


def ring_check(pair: ToothPair, wg_angle_deg: float) -> RingCheck:
    """Every FS tooth on the cam at a wave-generator angle, against the CS space it sits in."""
    drive = pair.drive
    z2 = drive.gear.z2
    wg = math.radians(wg_angle_deg)
    cam_angles = drive.kinematics.tooth_cam_angles(wg)
    rows = drive.kinematics.tooth_placements(wg, cam_angles)
    r = drive.geometry.r
    clear = np.empty(len(rows))
    overlapping = []
    for k, (x, y, axis) in enumerate(rows):
        space = round(math.atan2(x, y) * z2 / (2 * math.pi))
        beta = 2 * math.pi * space / z2
        # tooth in the fixed frame (its local (0, r) at (x, y)), then turned back so
        # that its CS space is on +Y
        M = _rotation(axis)
        M[:2, 3] = np.array([x, y]) - M[:2, :2] @ np.array([0.0, r])
        value, overlap = pair.clearance(_rotation(-beta) @ M)
        clear[k] = value * 1e3
        if overlap:
            overlapping.append((k, space % z2))
    return RingCheck(wg_angle_deg, np.degrees(cam_angles), clear, tuple(overlapping))


def check(
    drive: Drive | Design,
    thetas_deg=None,
    wg_angle_deg: float = 0.0,
    deflection_mm: float = MESH_DEFLECTION_MM,
    ring_angles_deg=None,
) -> CheckResult:
    """Mesh clearance against the analytic g at the sampled cam angles, and the whole-ring check.

    thetas_deg None: every FS tooth of one lobe (cam angle 0 to 90 deg) at the
    wave-generator angle, measured in the whole-ring placement. ring_angles_deg
    None: the requested angle plus a quarter, half and three quarters of the FS
    tooth pitch.
    """
    start = time.perf_counter()
    drive = Drive.of(drive)
    pair = ToothPair(drive, deflection_mm)
    gear = drive.gear
    if ring_angles_deg is None:
        pitch = 360.0 / gear.z1
        ring_angles_deg = [wg_angle_deg + f * pitch for f in RING_PITCH_FRACTIONS]
    rings = [ring_check(pair, a) for a in ring_angles_deg]
    main = rings[0]
    if thetas_deg is None:
        lobe = np.flatnonzero((main.cam_angle_deg >= -1e-9) & (main.cam_angle_deg <= 90.0 + 1e-9))
        lobe = lobe[np.argsort(main.cam_angle_deg[lobe])]
        theta = main.cam_angle_deg[lobe]
        mesh_um = main.clearance_um[lobe]
    else:
        theta = np.asarray(thetas_deg, dtype=float)
        mesh_um = np.array([pair.at_theta(math.radians(t))[0] * 1e3 for t in theta])
    _, g = curves(gear, drive.mesh.vector(), np.radians(theta))
    analytic_um = g[0] * 1e3
    compared = (analytic_um < COMPARE_BELOW_UM) | (mesh_um < COMPARE_BELOW_UM)
    diff = np.abs(mesh_um - analytic_um)[compared]
    max_diff = float(diff.max()) if diff.size else 0.0
    in_contact = main.in_contact(drive.criteria.Jm_um)
    return CheckResult(
        theta_deg=theta,
        analytic_um=analytic_um,
        mesh_um=mesh_um,
        max_abs_diff_um=max_diff,
        passed=bool(diff.size) and max_diff <= AGREEMENT_UM,
        teeth_in_contact=in_contact,
        contact_ratio=in_contact / gear.z1,
        rings=tuple(rings),
        deflection_mm=deflection_mm,
        triangles=pair.triangles,
        seconds=time.perf_counter() - start,
    )


def summary_text(result: CheckResult, drive: Drive | Design) -> str:
    """Human-readable check report."""
    lines = [
        f"tessellation: linear deflection {result.deflection_mm * 1e3:.2f} um, angular {ANGULAR_DEFLECTION} rad,"
        f" {result.triangles} triangles (tooth + CS sector)",
        f"{'theta deg':>10} {'analytic um':>12} {'mesh um':>10} {'diff um':>9}",
    ]
    for t, a, m in zip(result.theta_deg, result.analytic_um, result.mesh_um):
        flag = "" if min(a, m) < COMPARE_BELOW_UM else "  (not compared)"
        lines.append(f"{t:10.3f} {a:12.3f} {m:10.3f} {m - a:9.3f}{flag}")
    verdict = "PASS" if result.passed else "FAIL"
    lines.append(
        f"largest difference where the clearance is below {COMPARE_BELOW_UM:g} um: {result.max_abs_diff_um:.3f} um"
        f" (limit {AGREEMENT_UM} um) -> {verdict}"
    )
    lines.append(
        f"teeth in contact (clearance <= Jm = {drive.criteria.Jm_um:g} um) at wave-generator angle"
        f" {result.rings[0].wg_angle_deg:g} deg: {result.teeth_in_contact} of {drive.gear.z1}"
        f" ({100 * result.contact_ratio:.1f} %, no load)"
    )
    for ring in result.rings:
        worst = int(np.argmin(ring.clearance_um))
        text = (
            f"whole ring at wave-generator angle {ring.wg_angle_deg:.3f} deg: smallest clearance"
            f" {ring.clearance_um[worst]:.3f} um (FS tooth {worst}),"
        )
        if ring.overlapping:
            pairs = ", ".join(f"FS {fs}/CS {cs}" for fs, cs in ring.overlapping)
            text += f" OVERLAP in {len(ring.overlapping)} tooth pairs: {pairs}"
        else:
            text += " no overlap"
        lines.append(text)
    lines.append("geometry: REJECTED (solids overlap)" if result.overlapping else "geometry: accepted (no overlap)")
    lines.append(f"{result.seconds:.1f} s")
    return "\n".join(lines)
