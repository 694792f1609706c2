"""Interference checks on the tessellated solids, cross-validating the analytic g(theta).

The flexspline tooth solid and a sector of the circular-spline solid (six teeth
around one tooth space, cut from the CircularSpline part by a boolean) are
tessellated once with OCCT at a linear deflection of 0.1 um (OCCT's relative
mode, scaled by each edge's size: on the teeth, whose edges are short, every chord
stays within it of the exact outline, as the tests measure); every check places
the tooth mesh rigidly by the kinematics of MODEL.md 3 in the frame of the sector
and measures, on the meshes:

- where they are apart: the minimum distance between the two triangle meshes,
  from python-fcl through trimesh's CollisionManager (exact triangle-triangle
  distances over bounding-volume trees);
- where fcl reports a collision: minus the largest one-sided penetration depth,
  MODEL.md 4's definition applied to the meshes: the signed distances
  (trimesh.proximity.signed_distance) of the boundary vertices of each mesh,
  lifted to mid face width, into the other mesh.

- the tip-normal backlash c: a ray from the FS tooth's tip point along its flank
  normal (MODEL.md 4), cast both ways with trimesh against the CS sector, the hit
  on the right space flank nearest the tip point;
- the angular backlash (MODEL.md 4): the FS ring, every tooth placed by the
  kinematics with the flexspline turned at the output, turned each way until fcl
  reports first contact with the CS, by bisection to 0.1 arcsec, on a finer
  tessellation (0.02 um).

Straight teeth are prisms, so at mid face width these are the distances of
the 2D outlines; the mesh value differs from the analytic g only by the flank
B-splines' deviation (under 0.05 um) and the tessellation's chords (under the
deflection). Where the face has several sections (MODEL.md 10), the solids are
cut at each section's axial position (OCCT's exact plane section, its edges
divided into chords within the same deflection) and measured in the plane, the FS
cut placed by that section's kinematics (hdcad.cad.sections); teeth modified along
the face are measured so at the design section too, angular backlash included,
and their solids are never tessellated.
"""

from __future__ import annotations

import math
import time
from dataclasses import InitVar, dataclass, field, replace
from functools import cached_property

import numpy as np
import trimesh
from build123d import Location, Polyline, Solid, extrude, make_face

from ..drive import Drive
from ..model import curves
from ..model.angular import ARCSEC, AngularBacklash, angular_backlash, lipschitz
from ..model.design import Design
from ..model.face import evaluation_sections
from .parts import CircularSpline, tooth_solid
from .sections import SectionPair

#: Linear deflection of the tessellation (mm) and its angular deflection (rad).
MESH_DEFLECTION_MM = 1e-4
ANGULAR_DEFLECTION = 0.02
#: The comparison passes when mesh and analytic clearance differ by at most this
#: wherever the clearance is below COMPARE_BELOW_UM.
AGREEMENT_UM = 0.5
COMPARE_BELOW_UM = 50.0
#: The angular backlash on the solids agrees with the model's within the larger of these.
ANGULAR_AGREEMENT_REL = 0.02
ANGULAR_AGREEMENT_ARCSEC = 1.0
#: Tessellation of the angular backlash's solids, and the margin (mm) of its pruning.
BACKLASH_DEFLECTION_MM = 2e-5
PRUNE_MARGIN_MM = 1e-3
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
    """One FS tooth (local frame) and a CS sector around the space on +Y: the solids, and their meshes made on
    first use (a section of the face cuts the solids instead, hdcad.cad.sections)."""

    drive: Drive
    deflection_mm: float = MESH_DEFLECTION_MM
    solids: InitVar[tuple | None] = None  # (tooth, sector) already built
    tooth_solid: Solid = field(init=False, repr=False)
    sector_solid: Solid = field(init=False, repr=False)

    def __post_init__(self, solids):
        self.drive = Drive.of(self.drive)
        if solids is not None:
            self.tooth_solid, self.sector_solid = solids
            return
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
        self.tooth_solid, self.sector_solid = tooth_solid(self.drive), sector

    def finer(self, deflection_mm: float) -> "ToothPair":
        """The same solids, measured at another deflection."""
        return replace(self, deflection_mm=deflection_mm, solids=(self.tooth_solid, self.sector_solid))

    @cached_property
    def tooth(self) -> trimesh.Trimesh:
        return _to_trimesh(self.tooth_solid, self.deflection_mm)

    @cached_property
    def sector(self) -> trimesh.Trimesh:
        return _to_trimesh(self.sector_solid, self.deflection_mm)

    @cached_property
    def _tooth_points(self) -> np.ndarray:
        return _outline_points(self.tooth, 0.5 * self.drive.sizes.face_width)

    @cached_property
    def _sector_points(self) -> np.ndarray:
        return _outline_points(self.sector, 0.5 * self.drive.sizes.face_width)

    @cached_property
    def _tooth_radius(self) -> float:
        return float(np.max(np.linalg.norm(self._tooth_points[:, :2], axis=1)))

    @cached_property
    def _manager(self) -> trimesh.collision.CollisionManager:
        manager = trimesh.collision.CollisionManager()
        manager.add_object("circular_spline", self.sector)
        return manager

    @cached_property
    def _tooth_manager(self) -> trimesh.collision.CollisionManager:
        manager = trimesh.collision.CollisionManager()
        manager.add_object("tooth", self.tooth)
        return manager

    @cached_property
    def _rays(self):
        return trimesh.ray.ray_triangle.RayMeshIntersector(self.sector)

    @property
    def triangles(self) -> int:
        return len(self.tooth.faces) + len(self.sector.faces)

    @property
    def discretisation(self) -> str:
        """How the solids are measured, for the check's report."""
        return (f"tessellation: linear deflection {self.deflection_mm * 1e3:.2f} um, angular {ANGULAR_DEFLECTION} rad,"
                f" {self.triangles} triangles (tooth + CS sector)")

    def section(self, u: float) -> SectionPair:
        """These solids cut at section u of the face, the FS placed by that section's kinematics (MODEL.md 10)."""
        return SectionPair(self.drive, u, self.tooth_solid, self.sector_solid, self.deflection_mm, ANGULAR_DEFLECTION)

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

    def touches(self, M: np.ndarray) -> bool:
        """Whether the tooth placed by M touches or overlaps the sector (fcl, the tooth's BVH built once)."""
        self._tooth_manager.set_transform("tooth", M)
        return bool(self._manager.in_collision_other(self._tooth_manager))

    def tip_backlash(self, M: np.ndarray) -> float:
        """c (mm) on the meshes: a ray from the FS tooth's tip point along its flank normal, placed by M, cast
        both ways at mid face width against the CS sector; the hit on the right space flank of smallest |t|
        (NaN: none)."""
        tip, normal = self.drive.kinematics.tip_ray
        origin = trimesh.transform_points(np.array([[tip[0], tip[1], 0.5 * self.drive.sizes.face_width]]), M)[0]
        direction = np.array([*(M[:2, :2] @ normal), 0.0])
        hits, _, faces = self._rays.intersects_location(np.array([origin, origin]), np.array([direction, -direction]),
                                                        multiple_hits=True)  # fmt: skip
        # the CS right space flank over its real outline (MODEL.md 4): side walls of the central space at x > 0
        # between the flank's end radii; no slack at the lower end, where the chords of the tip arc lie just
        # inside its radius
        g = self.drive.geometry
        radius, angle = np.hypot(hits[:, 0], hits[:, 1]), np.arctan2(hits[:, 0], hits[:, 1])
        flank = ((np.abs(self.sector.face_normals[faces, 2]) < 0.5) & (angle > 0) & (angle < math.pi / self.drive.gear.z2)
                 & (radius >= max(g.ra2_eff, g.rb2)) & (radius <= g.rf2_eff + 2 * self.deflection_mm))  # fmt: skip
        if not flank.any():
            return math.nan
        t = (hits[flank] - origin) @ direction
        return float(t[np.argmin(np.abs(t))])

    def placement(self, theta: float) -> np.ndarray:
        """The transform of the FS tooth of cam angle theta (rad) into its CS space's frame (MODEL.md 3)."""
        k = self.drive.kinematics.at(theta)
        return _rotation(float(k.psi), float(k.tx), float(k.ty))

    def at_theta(self, theta: float) -> tuple[float, bool]:
        """The FS tooth of cam angle theta (rad) against its CS space, as in hdcad/MODEL.md 4."""
        return self.clearance(self.placement(theta))


@dataclass(frozen=True)
class RingCheck:
    """Whole-ring check at one wave-generator angle."""

    wg_angle_deg: float
    cam_angle_deg: np.ndarray  # cam angle of every FS tooth
    clearance_um: np.ndarray  # mesh clearance of every FS tooth against its CS neighbours
    overlapping: tuple  # (FS tooth, CS tooth space) pairs whose solids overlap
    transforms: np.ndarray = field(repr=False, default=None)  # (z1, 4, 4): each tooth in the sector's frame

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
    discretisation: str  # how the solids were measured: tessellated, or cut at the design section
    seconds: float
    backlash_analytic_um: np.ndarray = None  # c at theta_deg, analytic and by the ray cast on the meshes
    backlash_mesh_um: np.ndarray = None
    backlash_max_abs_diff_um: float = math.nan  # where either is below COMPARE_BELOW_UM (inf: one undefined)
    angular: SolidBacklash | None = None  # the angular backlash on the solids beside the model's
    sections: tuple = ()  # SectionCheck at every section of the face, where it has several

    @property
    def sections_passed(self) -> bool:
        return all(s.passed for s in self.sections)

    @property
    def backlash_passed(self) -> bool:
        return bool(self.backlash_max_abs_diff_um <= AGREEMENT_UM)

    @property
    def overlapping(self) -> bool:
        """Solids overlap somewhere: in the design section's whole-ring check or at any section of the face."""
        return any(ring.overlapping for ring in self.rings) or any(s.overlapping for s in self.sections)

    def to_json(self) -> dict:
        return {
            "sections": [s.to_json() for s in self.sections],
            "points": [
                {"theta_deg": float(t), "analytic_um": float(a), "mesh_um": float(m)}
                for t, a, m in zip(self.theta_deg, self.analytic_um, self.mesh_um)
            ],
            "max_abs_diff_um": self.max_abs_diff_um,
            "passed": self.passed,
            "teeth_in_contact": self.teeth_in_contact,
            "contact_ratio": self.contact_ratio,
            "deflection_um": self.deflection_mm * 1e3,
            "discretisation": self.discretisation,
            "backlash_points": [
                {"theta_deg": float(t), "analytic_um": _finite(a), "mesh_um": _finite(m)}
                for t, a, m in zip(self.theta_deg, self.backlash_analytic_um, self.backlash_mesh_um)
            ],
            "backlash_max_abs_diff_um": _finite(self.backlash_max_abs_diff_um),
            "backlash_passed": self.backlash_passed,
            "angular_backlash": self.angular.to_json() if self.angular is not None else None,
        }


def _finite(value) -> float | None:
    return float(value) if np.isfinite(value) else None


def _in_sector(row, r: float, z2: int, space: int | None = None) -> tuple[np.ndarray, int]:
    """The transform of a tooth placed at row (x, y, axis) in the fixed frame into the sector's frame (its CS
    space on +Y), and that space (the nearest one unless given)."""
    x, y, axis = row
    if space is None:
        space = round(math.atan2(x, y) * z2 / (2 * math.pi))
    M = _rotation(axis)
    M[:2, 3] = np.array([x, y]) - M[:2, :2] @ np.array([0.0, r])
    return _rotation(-2 * math.pi * space / z2) @ M, space


def ring_check(pair: ToothPair, wg_angle_deg: float) -> RingCheck:
    """Every FS tooth on the cam at a wave-generator angle, against the CS space it sits in."""
    drive = pair.drive
    z2 = drive.gear.z2
    wg = math.radians(wg_angle_deg)
    cam_angles = drive.kinematics.tooth_cam_angles(wg)
    rows = drive.kinematics.tooth_placements(wg, cam_angles)
    clear = np.empty(len(rows))
    transforms = np.empty((len(rows), 4, 4))
    overlapping = []
    for k, row in enumerate(rows):
        transforms[k], space = _in_sector(row, drive.geometry.r, z2)
        value, overlap = pair.clearance(transforms[k])
        clear[k] = value * 1e3
        if overlap:
            overlapping.append((k, space % z2))
    return RingCheck(wg_angle_deg, np.degrees(cam_angles), clear, tuple(overlapping), transforms)


@dataclass(frozen=True)
class SolidBacklash:
    """The angular backlash measured on the solids beside the model's, at each wave-generator angle."""

    model: AngularBacklash
    plus_arcsec: np.ndarray
    minus_arcsec: np.ndarray
    deflection_mm: float
    seconds: float

    @property
    def total_arcsec(self) -> np.ndarray:
        return self.plus_arcsec + self.minus_arcsec

    @property
    def largest_arcsec(self) -> float:
        return float(np.max(self.total_arcsec))

    @property
    def max_abs_diff_arcsec(self) -> float:
        return float(np.max(np.abs(self.total_arcsec - self.model.total_arcsec)))

    @property
    def passed(self) -> bool:
        """Model and solids agree within ANGULAR_AGREEMENT at every angle, in each direction and in total."""
        ok = True
        for solid, model in ((self.plus_arcsec, self.model.plus_arcsec), (self.minus_arcsec, self.model.minus_arcsec),
                             (self.total_arcsec, self.model.total_arcsec)):  # fmt: skip
            limit = np.maximum(ANGULAR_AGREEMENT_REL * np.abs(model), ANGULAR_AGREEMENT_ARCSEC)
            ok = ok and bool(np.all(np.abs(solid - model) <= limit))
        return ok

    def to_json(self) -> dict:
        return {
            "points": [
                {"wg_angle_deg": float(a), "model_arcsec": _finite(m), "solid_arcsec": _finite(s),
                 "model_plus_arcsec": _finite(mp), "solid_plus_arcsec": _finite(sp),
                 "model_minus_arcsec": _finite(mm), "solid_minus_arcsec": _finite(sm)}
                for a, m, s, mp, sp, mm, sm in zip(self.model.wg_angle_deg, self.model.total_arcsec,
                                                   self.total_arcsec, self.model.plus_arcsec, self.plus_arcsec,
                                                   self.model.minus_arcsec, self.minus_arcsec)
            ],  # fmt: skip
            "model_largest_arcsec": _finite(self.model.largest_arcsec),
            "solid_largest_arcsec": _finite(self.largest_arcsec),
            "max_abs_diff_arcsec": _finite(self.max_abs_diff_arcsec),
            "passed": self.passed,
        }


def _ring_touches(pair: ToothPair, wg: float, turn: float, spaces: np.ndarray, rest_mm: np.ndarray,
                  order: np.ndarray, bound: float) -> bool:  # fmt: skip
    """Whether any tooth of the FS ring turned by turn (rad) at wave-generator angle wg (rad) touches the CS (fcl).

    Teeth are tried nearest first (order: argsort of rest_mm); a tooth whose clearance at rest (rest_mm) exceeds bound |turn| plus
    PRUNE_MARGIN_MM cannot have closed (bound: the model's Lipschitz bound of the clearance in the turn).
    """
    kin = pair.drive.kinematics
    rows = kin.tooth_placements(wg, kin.turned_cam_angles(wg, turn))
    r, z2 = pair.drive.geometry.r, pair.drive.gear.z2
    order = order[rest_mm[order] <= bound * abs(turn) + PRUNE_MARGIN_MM]
    return any(pair.touches(_in_sector(rows[k], r, z2, int(spaces[k]))[0]) for k in order)


def solid_angular_backlash(drive: Drive | Design, wg_angles_deg=None, deflection_mm: float = BACKLASH_DEFLECTION_MM,
                           resolution_arcsec: float = 0.1, section: bool | None = None,
                           solids: ToothPair | None = None) -> SolidBacklash:  # fmt: skip
    """The turns of the placed FS ring (meshes) that first touch the CS, in each direction, by bisection.

    section: measure on the cut at the design section (None: where the teeth are modified along
    the face, no prisms). solids: a ToothPair of this drive whose solids are measured (else they are
    built). At each wave-generator angle (default: the model's, over one pitch of the tooth
    pattern) the ring at rest must be apart; each direction is bracketed from the
    model's turn and bisected on fcl's collision test until the bracket is under
    resolution_arcsec. The tessellation is finer than the clearance check's: a chord
    error of 0.1 um is about 1 arcsec of turn.
    """
    start = time.perf_counter()
    drive = Drive.of(drive)
    pair = ToothPair(drive, deflection_mm) if solids is None else solids.finer(deflection_mm)
    if drive.mesh.modified if section is None else section:  # modified teeth are no prisms: their cut, in the plane
        pair = pair.section(drive.face.design_section)
    model = angular_backlash(drive.design, wg_angles_deg, drive._geometry)
    plus, minus = np.full(len(model.wg_angle_deg), math.nan), np.full(len(model.wg_angle_deg), math.nan)
    limit = math.pi / drive.gear.z1
    bound = float(lipschitz(drive._geometry, drive.gear.z1)[0])
    kin = drive.kinematics
    for i, angle in enumerate(model.wg_angle_deg):
        wg = math.radians(angle)
        cams = kin.tooth_cam_angles(wg)
        spaces = np.array([_in_sector(row, drive.geometry.r, drive.gear.z2)[1] for row in kin.tooth_placements(wg, cams)])
        rest = curves(drive.gear, drive.mesh.planar(), cams)[1][0]
        order = np.argsort(rest)

        def touches(turn):
            return _ring_touches(pair, wg, turn, spaces, rest, order, bound)

        if touches(0.0):
            continue  # overlapping at rest: no backlash
        for sign, guess, out in ((1.0, model.plus_arcsec[i], plus), (-1.0, model.minus_arcsec[i], minus)):
            lo = 0.0
            hi = min((1.1 * guess + 1.0) / ARCSEC, limit) if np.isfinite(guess) else limit
            while not touches(sign * hi):
                if hi >= limit:
                    break
                lo, hi = hi, min(2.0 * hi, limit)
            while (hi - lo) * ARCSEC > resolution_arcsec:
                mid = 0.5 * (lo + hi)
                if touches(sign * mid):
                    hi = mid
                else:
                    lo = mid
            out[i] = 0.5 * (lo + hi) * ARCSEC
    return SolidBacklash(model, plus, minus, deflection_mm, time.perf_counter() - start)


@dataclass(frozen=True)
class SectionCheck:
    """The mesh check at one section of the face (hdcad.cad.sections): the lobe's teeth and the whole ring."""

    u: float
    z_mm: float
    theta_deg: np.ndarray
    analytic_um: np.ndarray  # g of the section's equivalent design (MODEL.md 10)
    mesh_um: np.ndarray
    max_abs_diff_um: float
    backlash_analytic_um: np.ndarray
    backlash_mesh_um: np.ndarray
    backlash_max_abs_diff_um: float
    rings: tuple

    @property
    def passed(self) -> bool:
        return self.max_abs_diff_um <= AGREEMENT_UM and self.backlash_max_abs_diff_um <= AGREEMENT_UM

    @property
    def overlapping(self) -> bool:
        return any(ring.overlapping for ring in self.rings)

    def to_json(self) -> dict:
        return {"u": self.u, "z_mm": self.z_mm, "max_abs_diff_um": self.max_abs_diff_um,
                "backlash_max_abs_diff_um": _finite(self.backlash_max_abs_diff_um), "passed": self.passed,
                "overlapping": self.overlapping,
                "smallest_clearance_um": float(min(ring.clearance_um.min() for ring in self.rings)),
                "points": [{"theta_deg": float(t), "analytic_um": float(a), "mesh_um": float(m),
                            "backlash_analytic_um": _finite(ca), "backlash_mesh_um": _finite(cm)}
                           for t, a, m, ca, cm in zip(self.theta_deg, self.analytic_um, self.mesh_um,
                                                      self.backlash_analytic_um, self.backlash_mesh_um)]}  # fmt: skip


def _measure(pair, thetas_deg, ring_angles_deg) -> dict:
    """The lobe's teeth (or the given cam angles) and the whole ring at the angles, on one pair's meshes or cuts."""
    drive = pair.drive
    rings = [ring_check(pair, a) for a in ring_angles_deg]
    main = rings[0]
    if thetas_deg is None:
        lobe = np.flatnonzero((main.cam_angle_deg >= -1e-9) & (main.cam_angle_deg <= 90.0 + 1e-9))
        lobe = lobe[np.argsort(main.cam_angle_deg[lobe])]
        theta = main.cam_angle_deg[lobe]
        mesh_um = main.clearance_um[lobe]
        transforms = main.transforms[lobe]
    else:
        theta = np.asarray(thetas_deg, dtype=float)
        transforms = [pair.placement(math.radians(t)) for t in theta]
        mesh_um = np.array([pair.clearance(M)[0] * 1e3 for M in transforms])
    c, g = curves(drive.gear, drive.mesh.planar(), np.radians(theta))
    analytic_um, c_analytic = g[0] * 1e3, c[0] * 1e3
    c_mesh = np.array([pair.tip_backlash(M) * 1e3 for M in transforms])
    compared = (analytic_um < COMPARE_BELOW_UM) | (mesh_um < COMPARE_BELOW_UM)
    diff = np.abs(mesh_um - analytic_um)[compared]
    return dict(theta_deg=theta, analytic_um=analytic_um, mesh_um=mesh_um, compared=int(diff.size),
                max_abs_diff_um=float(diff.max()) if diff.size else 0.0, backlash_analytic_um=c_analytic,
                backlash_mesh_um=c_mesh, backlash_max_abs_diff_um=_largest_difference(c_analytic, c_mesh),
                rings=tuple(rings))  # fmt: skip


def check(
    drive: Drive | Design,
    thetas_deg=None,
    wg_angle_deg: float = 0.0,
    deflection_mm: float = MESH_DEFLECTION_MM,
    ring_angles_deg=None,
    angular: bool = True,
    angular_wg_deg=None,
    sections: bool = True,
) -> CheckResult:
    """Mesh clearance and tip-normal backlash against the analytic g and c at the sampled cam angles, the
    whole-ring check, and (angular) the angular backlash on the solids against the model's; with sections, the
    same at every section of the face where it has several (MODEL.md 10; hdcad.cad.sections).

    thetas_deg None: every FS tooth of one lobe (cam angle 0 to 90 deg) at the
    wave-generator angle, measured in the whole-ring placement. ring_angles_deg
    None: the requested angle plus a quarter, half and three quarters of the FS
    tooth pitch. The design section is measured on the 3D meshes where the teeth
    are straight prisms, else on their cut at the design section.
    """
    start = time.perf_counter()
    drive = Drive.of(drive)
    pair = ToothPair(drive, deflection_mm)
    gear = drive.gear
    if ring_angles_deg is None:
        pitch = 360.0 / gear.z1
        ring_angles_deg = [wg_angle_deg + f * pitch for f in RING_PITCH_FRACTIONS]
    face = evaluation_sections(drive.design, "face")
    main_pair = pair.section(face.design_section) if drive.mesh.modified else pair
    main = _measure(main_pair, thetas_deg, ring_angles_deg)
    in_contact = main["rings"][0].in_contact(drive.criteria.Jm_um)
    checked = []
    if sections and face.count > 1:
        for u in face.u:
            if main_pair is not pair and thetas_deg is None and float(u) == face.design_section:
                cut, at = main_pair, dict(main)  # the design section's cut, measured above
            else:
                cut = pair.section(float(u))
                at = _measure(cut, None, ring_angles_deg)
            at.pop("compared")
            checked.append(SectionCheck(float(u), cut.z, **at))
    return CheckResult(
        theta_deg=main["theta_deg"],
        analytic_um=main["analytic_um"],
        mesh_um=main["mesh_um"],
        max_abs_diff_um=main["max_abs_diff_um"],
        passed=bool(main["compared"]) and main["max_abs_diff_um"] <= AGREEMENT_UM,
        teeth_in_contact=in_contact,
        contact_ratio=in_contact / gear.z1,
        rings=main["rings"],
        deflection_mm=deflection_mm,
        discretisation=main_pair.discretisation,
        seconds=time.perf_counter() - start,
        backlash_analytic_um=main["backlash_analytic_um"],
        backlash_mesh_um=main["backlash_mesh_um"],
        backlash_max_abs_diff_um=main["backlash_max_abs_diff_um"],
        angular=solid_angular_backlash(drive, wg_angles_deg=angular_wg_deg, solids=pair) if angular else None,
        sections=tuple(checked),
    )


def _largest_difference(analytic_um: np.ndarray, mesh_um: np.ndarray) -> float:
    """Largest |mesh - analytic| where either is below COMPARE_BELOW_UM; inf where one of them is undefined
    there (the ray missed the flank the model hits, or the other way round); 0 where nothing is compared."""
    a = np.where(np.isfinite(analytic_um), analytic_um, np.inf)
    m = np.where(np.isfinite(mesh_um), mesh_um, np.inf)
    compared = (a < COMPARE_BELOW_UM) | (m < COMPARE_BELOW_UM)
    return float(np.abs(m[compared] - a[compared]).max()) if compared.any() else 0.0


def summary_text(result: CheckResult, drive: Drive | Design) -> str:
    """Human-readable check report."""
    lines = [
        result.discretisation,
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
    if result.backlash_analytic_um is not None:
        lines.append(f"tip-normal backlash c by ray casting on the meshes (um): largest difference where either is"
                     f" below {COMPARE_BELOW_UM:g} um {result.backlash_max_abs_diff_um:.3f} um (limit {AGREEMENT_UM} um)"
                     f" -> {'PASS' if result.backlash_passed else 'FAIL'}")  # fmt: skip
    if result.angular is not None:
        lines += angular_lines(result.angular)
    if result.sections:
        lines.append(f"the face's sections (hdcad/MODEL.md 10): the solids cut at each, the FS placed by the section's"
                     f" kinematics, against the section's model (limit {AGREEMENT_UM} um):")  # fmt: skip
        for sec in result.sections:
            smallest = min(ring.clearance_um.min() for ring in sec.rings)
            pairs = sorted({pair for ring in sec.rings for pair in ring.overlapping})
            lines.append(f"  u = {sec.u:5.3f} (z = {sec.z_mm:6.3f} mm): g differs by at most {sec.max_abs_diff_um:.3f} um,"
                         f" c by {sec.backlash_max_abs_diff_um:.3f} um -> {'PASS' if sec.passed else 'FAIL'};"
                         f" whole ring at {len(sec.rings)} wave-generator angles: smallest clearance {smallest:.3f} um, "
                         + (f"OVERLAP in {len(pairs)} tooth pairs" if pairs else "no overlap"))  # fmt: skip
    lines.append("geometry: REJECTED (solids overlap)" if result.overlapping else "geometry: accepted (no overlap)")
    lines.append(f"{result.seconds:.1f} s")
    return "\n".join(lines)


def angular_lines(result: SolidBacklash) -> list[str]:
    """The angular backlash, model against solids, as text lines."""
    model = result.model
    lines = [
        f"angular backlash at the output (arcsec), model against the solids turned until they touch"
        f" (deflection {result.deflection_mm * 1e3:.2f} um, bisection to 0.1 arcsec):",
        f"{'wg deg':>8} {'model +':>8} {'solid +':>8} {'model -':>8} {'solid -':>8} {'model':>8} {'solid':>8}",
    ]
    for row in zip(model.wg_angle_deg, model.plus_arcsec, result.plus_arcsec, model.minus_arcsec, result.minus_arcsec,
                   model.total_arcsec, result.total_arcsec):  # fmt: skip
        lines.append(" ".join(f"{v:8.3f}" for v in row))
    lines.append(
        f"largest: model {model.largest_arcsec:.2f}, solids {result.largest_arcsec:.2f} arcsec; largest difference"
        f" {result.max_abs_diff_arcsec:.2f} arcsec (limit {100 * ANGULAR_AGREEMENT_REL:g} % or"
        f" {ANGULAR_AGREEMENT_ARCSEC:g} arcsec) -> {'PASS' if result.passed else 'FAIL'}; {result.seconds:.1f} s"
    )
    return lines
