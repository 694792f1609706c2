"""The loaded case: the whole flexspline ring turned against the circular spline under an output torque.

Model (2D plane strain over the face width, CalculiX CPE6, NLGEOM):

- the flexspline's toothed rim and the circular spline's toothed ring with its outer
  ring, both whole (torque breaks the mirror symmetry of the quarter model), meshed by
  gmsh from the exact outlines of hdcad.model.outline;
- the bore held by the rigid cam as in hdcad.fem.cam, plus an output rotation: every
  bore node's displacement is U + rot * V, with U the cam's displacement and V the
  bore's motion along the cam per radian of output rotation, tied by *EQUATION to one
  rotation node. Its generalized force is the output torque, so the torque is
  applied on that node and the rotation read from it;
- the circular spline clamped on its outer circle (bolted to the housing);
- frictionless surface-to-surface contact (linear penalty) between the flanks,
  tips and roots of the tooth pairs whose analytic no-load clearance g (MODEL.md 4)
  is under a window; teeth beyond it are far from contact, and the run is repeated
  with a wider window if contact reaches the window's last pair.

Steps: (1) the cam deforms the rim, contact off; (2) contact on and the flexspline
turned until the closest pairs touch; (3) the output torque T/2; (4) T.
Torsional stiffness = (T - T/2) / (rotation(T) - rotation(T/2)): the slope over
the upper half of the load, so that the lost motion of the backlash is not counted
as compliance (the catalogues' convention). It is that of the rim, teeth and
circular spline only: the cup's wall and diaphragm, which twist in series with
them, are not in a cross-section.

At the end of step 1 the meshes' clearance of every windowed tooth pair is compared
with the analytic g of MODEL.md 4 (tooth_clearances), which checks the kinematics,
the outlines and the mesh against the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..drive import Drive
from ..model.design import DesignError
from ..model.meshing import curves
from .calculix import (
    element_lines,
    node_lines,
    read_dat_node_values,
    read_frd_steps,
    run_ccx,
    set_lines,
    von_mises,
)
from .bearing import LAYER_MM
from .cam import bore_position, bore_turn_rate
from .mesh import boundary_edges, half_plane, mesh_surface, toothed_loop
from .study import Study, json_line, ring_theory_mpa, stress_location

#: Element size at the teeth (mm) of the loaded model (`make validate` runs its convergence).
TORQUE_MESH_SIZE_MM = 0.2
#: The loaded model, in one line.
TORQUE_MODEL = ("whole ring, 2D plane strain over the face width, flexspline and circular spline teeth in "
                "frictionless contact, bore held by the rigid cam and turned along it, circular spline clamped "
                "outside, NLGEOM")  # fmt: skip
#: Analytic no-load clearance (mm) under which a tooth pair gets contact surfaces.
CONTACT_WINDOW_MM = 0.03
#: Penalty slope of the contact pressure, in units of E per mm: 1000 MPa of pressure
#: leaves about 0.24 um of overclosure on steel.
PENALTY_E_PER_MM = 20.0
#: A tooth pair is in contact when its largest contact pressure exceeds this share of
#: the largest of all (a penalty method puts a trace of pressure on grazing pairs).
CONTACT_SHARE = 0.01
#: Output rotation that closes the backlash before the torque is applied, in units of
#: the smallest analytic clearance over the pitch radius.
TOUCH_FACTOR = 2.0


@dataclass(frozen=True)
class TorqueResult:
    torque_nm: float
    rotation_rad: float  # output rotation at the torque, lost motion included
    half_rotation_rad: float  # at half the torque
    torsional_stiffness_nm_per_rad: float
    teeth_in_contact: int
    teeth_in_contact_half: int
    contact_teeth: tuple  # flexspline tooth numbers (tooth 0 on the major axis) in contact at the torque
    max_contact_pressure_mpa: float
    max_von_mises_mpa: float  # flexspline, under the torque
    location: str
    location_xy: tuple
    ring_theory_mpa: float
    reaction_torque_nm: float  # on the circular spline's outer circle, about the axis
    max_tooth_force_n: float  # the largest flank normal force on one tooth (flank_forces)
    flank_torque_nm: float  # the flanks' normal forces' moment: the torque the teeth carry, read off the meshes
    clearance_teeth: tuple = field(repr=False)  # the windowed teeth
    clearance_fe_um: tuple = field(repr=False)  # meshes' no-load clearance of each
    clearance_model_um: tuple = field(repr=False)  # MODEL.md 4's g of each
    window_mm: float = CONTACT_WINDOW_MM
    nodes: int = 0
    elements: int = 0
    mesh_size_mm: float = TORQUE_MESH_SIZE_MM
    seconds: float = 0.0
    directory: Path = Path(".")

    @property
    def clearance_error_um(self) -> float:
        """Largest |meshes' no-load clearance - analytic g| over the windowed teeth."""
        return float(np.max(np.abs(np.subtract(self.clearance_fe_um, self.clearance_model_um))))

    def to_json(self) -> dict:
        return json_line(self)

    def summary(self) -> dict:
        return {
            **self.to_json(),
            "torque_nm": self.torque_nm,
            "rotation_rad": self.rotation_rad,
            "half_rotation_rad": self.half_rotation_rad,
            "teeth_in_contact_half": self.teeth_in_contact_half,
            "contact_teeth": list(self.contact_teeth),
            "max_contact_pressure_mpa": self.max_contact_pressure_mpa,
            "reaction_torque_nm": self.reaction_torque_nm,
            "max_tooth_force_n": self.max_tooth_force_n,
            "flank_torque_nm": self.flank_torque_nm,
            "no_load_clearance_error_um": self.clearance_error_um,
            "no_load_clearance": [
                {"tooth": k, "meshes_um": fe, "model_um": model}
                for k, fe, model in zip(self.clearance_teeth, self.clearance_fe_um, self.clearance_model_um)
            ],
            "contact_window_mm": self.window_mm,
            "mesh_size_mm": self.mesh_size_mm,
            "nodes": self.nodes,
        }


# --------------------------------------------------------------------------- model


def _polar(xy) -> np.ndarray:
    return np.arctan2(xy[..., 0], xy[..., 1])


def _nearest(xy, z: int) -> np.ndarray:
    """Number of the tooth (or space) of a z-tooth ring nearest to each point's polar angle (k at 2 pi k/z)."""
    return np.round(_polar(xy) * z / (2 * math.pi)).astype(int) % z


@dataclass
class _Model:
    fs_nodes: np.ndarray
    fs_tri: np.ndarray
    cs_nodes: np.ndarray
    cs_tri: np.ndarray
    bore: np.ndarray  # flexspline node indices
    outer: np.ndarray  # circular-spline node indices
    fs_faces: np.ndarray  # (element, edge) rows of the contact surfaces
    cs_faces: np.ndarray
    teeth: np.ndarray  # windowed flexspline teeth
    spaces: np.ndarray  # the circular-spline spaces facing them, and their neighbours
    cuts: tuple | None = None  # a half ring (half_ring_cuts): the flexspline's and the circular spline's cut

    def on_cut(self, part: str, xy: np.ndarray) -> np.ndarray:
        """Which points (k, 2) of a half ring's part ("fs" or "cs") lie on its cut (none on a whole ring)."""
        if self.cuts is None:
            return np.zeros(len(xy), dtype=bool)
        d = self.cuts[0 if part == "fs" else 1]
        return np.abs(xy @ np.array([-d[1], d[0]])) < 1e-9 * max(1.0, float(np.abs(xy).max(initial=0.0)))


def contact_penalty(drive: Drive) -> float:
    """The flanks' penalty slope (MPa/mm): the deck's contact law, and flank_forces' reading of it."""
    return PENALTY_E_PER_MM * drive.material.E_gpa * 1e3


def _window(drive: Drive, window: float):
    """Flexspline teeth whose analytic no-load clearance g is under the window, their g (mm), and the
    circular-spline spaces they face at wave-generator angle 0 with one neighbour on each side."""
    z2 = drive.gear.z2
    cam = drive.kinematics.tooth_cam_angles(0.0)
    folded = np.abs((cam + math.pi / 2) % math.pi - math.pi / 2)  # both lobes, both flanks: g is even
    _, g = curves(drive.gear, drive.mesh.planar(), folded)
    teeth = np.flatnonzero(g[0] < window)
    placed = drive.kinematics.tooth_placements(0.0, cam)[teeth, :2]
    facing = _nearest(placed, z2)
    spaces = np.unique(np.concatenate([(facing + d) % z2 for d in (-1, 0, 1)]))
    return teeth, g[0][teeth], spaces


def _lobe_angle(phi) -> np.ndarray:
    """Polar angles (rad) from the nearer lobe's axis (0 or pi), in (-pi/2, pi/2]."""
    return (np.asarray(phi) + math.pi / 2) % math.pi - math.pi / 2


#: Element size, in units of h, of the teeth outside the contact window's sectors (and two pitches beyond) in a
#: graded mesh (_build's graded): they never touch, and only ride on the rim, whose wall keeps its own size.
OUT_OF_MESH_SIZE = 2.0


def _aside(drive: Drive, teeth: np.ndarray) -> str:
    """A gmsh expression of x and y, 0 inside the sectors about both lobes that the given flexspline teeth span
    and two pitches beyond, and outside them about the arc (mm, on the tip circle) past their edge times the sine
    of their half angle (a size grown by it grows more slowly than 1:1)."""
    z1 = drive.gear.z1
    axis = np.abs(_lobe_angle(2 * math.pi * teeth / z1))
    reach = float(axis.max()) + 2 * (2 * math.pi / z1) if len(teeth) else 0.0
    return f"Max(0, {math.cos(reach)} - Abs(y) / Sqrt(x * x + y * y)) * {drive.geometry.ra1}"


def _tip_band_field(drive: Drive, teeth: np.ndarray, fine: float, size: float) -> str:
    """A gmsh size expression: fine over the top of the flexspline's teeth in the sectors about both lobes that
    the given teeth span (and two pitches beyond), down from their tip by the working depth (where the circular
    spline's tips and flanks meet them), growing at 1:1 away from it to size. Face-to-face contact is enforced at
    the flexspline's integration points only, so a corner that meets a flank is held as closely as the
    flexspline's faces there are short."""
    ra, depth = drive.geometry.ra1, float(drive.geometry.h0) * drive.gear.module
    below = f"Max(0, {ra - depth - fine} - Sqrt(x * x + y * y))"
    return f"Min({size}, {fine} + {below} + {_aside(drive, teeth)})"


def half_ring_cuts(drive: Drive) -> tuple[np.ndarray, np.ndarray] | None:
    """Where a half ring cuts each part (unit vectors of lines through the axis), or None where the drive has no
    half-turn symmetry (an odd tooth count).

    Turned by half a turn, a drive with an even number of teeth on both parts and a cam of two lobes is itself,
    and so is its load: the output torque and the circular spline's clamp. Its displacements then obey
    u(-x) = -u(x), and half the ring, each cut node tied to its image, solves the whole. Each part is cut
    through the middle of a root space nearest the minor axis (the x axis), where the teeth are furthest out of
    mesh, so that a cut crosses the rim only; the halves kept hold the lobe on +y."""
    z1, z2 = drive.gear.z1, drive.gear.z2
    if z1 % 2 or z2 % 2:
        return None
    # flexspline tooth k at polar angle 2 pi k / z1 from +y, its spaces between; circular-spline spaces at 2 pi k / z2,
    # the one nearest the flexspline's cut (so that no tooth pair lies outside both halves)
    fs = 2 * math.pi * (math.floor(z1 / 4) + 0.5) / z1
    cs = 2 * math.pi * round(fs * z2 / (2 * math.pi)) / z2
    return tuple(np.array([math.sin(a), math.cos(a)]) for a in (fs, cs))


def _build(drive: Drive, size: float, teeth: np.ndarray, spaces: np.ndarray,
           tips: tuple[float, np.ndarray] | None = None, half: bool = False, graded: bool = False,
           tip_round: float = 0.0) -> _Model:  # fmt: skip
    """The two parts' meshes and contact faces; tips = (size, teeth), if given, refines those flexspline teeth's
    tops (_tip_band_field); half: the half ring of half_ring_cuts, where the drive has one; graded: the teeth
    outside the windowed teeth's sectors grow to OUT_OF_MESH_SIZE times size; tip_round: the radius (mm) of both
    parts' tips' corners (0: sharp, the model's outlines)."""
    g = drive.geometry
    r_bore = drive.gear.bore_diameter / 2.0
    rf1, rf2 = g.rf1, g.rf2
    r_out = drive.sizes.cs_outer_diameter / 2.0

    cuts = half_ring_cuts(drive) if half else None
    fs_outline, cs_outline = (drive.tip_rounded_outlines(tip_round) if tip_round > 0 else
                              (drive.flexspline_outline, drive.circular_spline_outline))  # fmt: skip

    def halved(occ, ring, part: int) -> int:
        if cuts is None:
            return ring[0][1]
        kept, _ = occ.intersect(ring, [(2, half_plane(occ, cuts[part], 2 * r_out))])
        return kept[0][1]

    def flexspline(occ):
        rim = occ.addPlaneSurface([toothed_loop(occ, fs_outline)])
        ring, _ = occ.cut([(2, rim)], [(2, occ.addDisk(0, 0, 0, r_bore, r_bore))])
        return halved(occ, ring, 0)

    def circular_spline(occ):
        hole = occ.addPlaneSurface([toothed_loop(occ, cs_outline)])
        ring, _ = occ.cut([(2, occ.addDisk(0, 0, 0, r_out, r_out))], [(2, hole)])
        return halved(occ, ring, 1)

    # size h over the teeth of both parts (graded: growing to OUT_OF_MESH_SIZE h outside the window's sectors);
    # in the flexspline's wall no more than half the rim, so that it keeps its bending at any h; growing outside
    # the circular spline's roots (its outer ring only holds the teeth)
    radius = "Sqrt(x * x + y * y)"
    wall = min(size, drive.gear.rim_thickness / 2)
    largest = OUT_OF_MESH_SIZE * size if graded else size
    teeth_size = f"Min({largest}, {size} + {_aside(drive, teeth)})" if graded else f"{size}"
    fs_field = f"{teeth_size} - ({teeth_size} - {wall}) * Max(0, Min(1, ({rf1} - {radius}) * 100))"
    cs_field = f"{teeth_size} + Max(0, {radius} - {rf2})"
    if tips is not None:
        fs_field = f"Min({fs_field}, {_tip_band_field(drive, tips[1], tips[0], size)})"
    fs_nodes, fs_tri = mesh_surface(flexspline, fs_field, largest, min(wall, size if tips is None else tips[0]) / 4,
                                    None if cuts is None else cuts[0])  # fmt: skip
    cs_nodes, cs_tri = mesh_surface(circular_spline, cs_field, max(largest, (r_out - rf2) / 3), size / 4,
                                    None if cuts is None else cuts[1])  # fmt: skip
    fs_r, cs_r = np.hypot(*fs_nodes.T), np.hypot(*cs_nodes.T)
    tol = 1e-7 * r_out
    z1 = drive.gear.z1

    model = _Model(fs_nodes, fs_tri, cs_nodes, cs_tri, bore=np.flatnonzero(np.abs(fs_r - r_bore) < tol),
                   outer=np.flatnonzero(np.abs(cs_r - r_out) < tol), fs_faces=np.zeros((0, 2), int),
                   cs_faces=np.zeros((0, 2), int), teeth=teeth, spaces=spaces, cuts=cuts)  # fmt: skip

    def faces(part, nodes, tri, radii, keep_radius, numbers, z):
        edges = boundary_edges(tri)
        ends = np.stack([tri[edges[:, 0], edges[:, 1]], tri[edges[:, 0], (edges[:, 1] + 1) % 3]], axis=1)
        middle = nodes[tri[edges[:, 0], 3 + edges[:, 1]]]
        keep = keep_radius(radii[ends]) & np.isin(_nearest(middle, z), numbers) & ~model.on_cut(part, middle)
        return edges[keep]

    model.fs_faces = faces("fs", fs_nodes, fs_tri, fs_r, lambda r: r.min(axis=1) > r_bore + 1e-3, teeth, z1)
    model.cs_faces = faces("cs", cs_nodes, cs_tri, cs_r, lambda r: r.max(axis=1) < r_out - 1e-3, spaces, drive.gear.z2)
    return model


def _touch_rotation(drive: Drive, g: np.ndarray) -> float:
    """Output rotation (rad) that closes the smallest analytic clearance g (mm) TOUCH_FACTOR times over."""
    return TOUCH_FACTOR * float(g.min()) / (drive.geometry.r * math.cos(math.radians(drive.gear.alpha_deg)))


#: Shear modulus of the bearing layer in the radial-tangential plane, in units of the steel's: the outer race
#: pressed into the bore ties it tangentially, so the layer's shear must not add the compliance of a steel
#: layer LAYER_MM thick to the path of the torque.
TIE_SHEAR = 100.0
#: Bore nodes through which a bore held in the mean (write_deck's mean_bore) takes the torque: about one every
#: 2 deg; the rim, and the race where it is a body, spread each point's force before it reaches the balls.
MEAN_TURN_POINTS = 180
#: Stick slope of the flanks' friction, in units of the normal penalty slope.
STICK_SLOPE = 0.1
#: Rotational spring (N mm/rad) on the output that holds the ring where the backlash leaves it free near zero
#: torque (about 1 % of the ring's stiffness: stiff enough to carry the ring across its backlash in a few Newton
#: iterations); the torque the teeth carry is the applied one less the spring's.
HOLD_SPRING = 1e7
#: Rotational spring (N mm/rad) through which a turn-controlled run turns the output: about five times the ring's
#: stiffness, so that the run passes the torque's peak at ride-over without a jump; the torque is its stretch
#: times its stiffness.
DRIVE_SPRING = 1e9
#: Friction coefficient of the touch and the first load step (ccx changes a coefficient, not its presence).
SLIPPERY = 1e-4


#: Elements through the outer race's thickness where it is a body (quadratic, reduced integration: they bend).
RACE_ELEMENTS = 2


def edge_weights(nodes: np.ndarray, a: np.ndarray, b: np.ndarray, m: np.ndarray) -> np.ndarray:
    """The length (mm) of boundary each node stands for on quadratic edges (corners a, b, midside m): Simpson's
    weights, a sixth of each edge at its corners and two thirds at its midside node."""
    length = np.hypot(*(nodes[m] - nodes[a]).T) + np.hypot(*(nodes[b] - nodes[m]).T)
    weight = np.zeros(len(nodes))
    np.add.at(weight, a, length / 6)
    np.add.at(weight, b, length / 6)
    np.add.at(weight, m, 4 * length / 6)
    return weight


def bore_edges(drive: Drive, model: _Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The flexspline mesh's quadratic edges on the bore: their corner, corner and midside nodes (indices)."""
    r_bore = drive.gear.bore_diameter / 2.0
    tri, nodes = model.fs_tri, model.fs_nodes
    edges = boundary_edges(tri)
    a, b, m = tri[edges[:, 0], edges[:, 1]], tri[edges[:, 0], (edges[:, 1] + 1) % 3], tri[edges[:, 0], 3 + edges[:, 1]]
    on_bore = (np.abs(np.hypot(*nodes[a].T) - r_bore) < 1e-7 * r_bore) & (np.abs(np.hypot(*nodes[b].T) - r_bore) < 1e-7 * r_bore)
    return a[on_bore], b[on_bore], m[on_bore]


@dataclass(frozen=True)
class BearingContact:
    """The elastic bearing's layer node by node (no race): each bore node above its held node, the bore length
    each stands for (Simpson's weights on the quadratic edges, mm) and the cam's normal there."""

    bore_ids: np.ndarray  # deck ids of the bore's nodes
    held_ids: np.ndarray  # deck ids of the layer's inner nodes under them
    bore_xy: np.ndarray  # (k, 2) undeformed
    held_xy: np.ndarray  # (k, 2) undeformed
    weight: np.ndarray  # (k,) mm of bore
    normal: np.ndarray  # (k, 2) the cam's outward normal under each bore node
    half_ring: bool = False  # the layer of a half ring: one lobe's load zone, the other its image

    def lobe_loads(self, u_bore: np.ndarray, u_held: np.ndarray, foundation: float, face_width: float) -> np.ndarray:
        """The radial load (N) each lobe puts on the bearing: the foundation's pressure (foundation times the
        layer's compression, its material has no Poisson coupling into the radial stress) over the bore, summed
        as a vector over each half of the ring (the lobe's load zone, either side of the minor axis), and its
        size. A bilateral foundation: where the bore would lift off it pulls, near the minor axis, where that
        adds little to the lobe's resultant."""
        gap = (self.bore_xy + u_bore[:, :2] - self.held_xy - u_held[:, :2]) * self.normal
        pressure = foundation * (LAYER_MM - gap.sum(axis=1))
        # the pressure acts at the layer's middle (bearing.layer_radius), the weights are the bore's lengths
        middle = 0.5 * (1.0 + np.hypot(*self.held_xy.T) / np.hypot(*self.bore_xy.T))
        force = -(pressure * self.weight * middle * face_width)[:, None] * self.normal  # on the bearing, inward
        if self.half_ring:  # the half ring's cut runs near the minor axis: its half is one lobe's zone
            return np.full(2, np.hypot(*force.sum(axis=0)))
        upper = self.bore_xy[:, 1] > 0  # the major axis is the y axis (hdcad.fem.cam)
        return np.array([np.hypot(*force[upper].sum(axis=0)), np.hypot(*force[~upper].sum(axis=0))])


def bearing_contact(drive: Drive, model: _Model) -> BearingContact:
    """The layer of bearing_layer (without race) as BearingContact, in write_deck's numbering."""
    a, b, m = bore_edges(drive, model)
    nodes = model.fs_nodes
    bore = np.unique(np.concatenate([a, b, m]))
    weight = edge_weights(nodes, a, b, m)
    first = len(model.fs_nodes) + len(model.cs_nodes) + 1
    held_xy = nodes[bore] * (1.0 - LAYER_MM / (drive.gear.bore_diameter / 2.0))
    outward = bore_position(drive, nodes[bore]) - bore_position(drive, nodes[bore], depth=LAYER_MM)
    normal = outward / np.hypot(*outward.T)[:, None]
    return BearingContact(bore + 1, np.arange(first, first + len(bore)), nodes[bore], held_xy, weight[bore], normal,
                          model.cuts is not None)  # fmt: skip


def bearing_layer(drive: Drive, model: _Model, first_node: int, race: bool = False):
    """The rings of 8-node quadrilaterals under the bore's edges that carry the elastic bearing: with race, first
    the bearing's outer race (Sb thick, steel, its outside the bore's own nodes: pressed in), then the layer
    of the balls' foundation (LAYER_MM) under it.

    Returns their nodes (n, 2) numbered from first_node, first the foundation's inner surface's (the nodes the
    cam moves), then the others (free); the bore point above each inner node (the cam moves the inner node as
    it would move that bore point); each ring's elements in deck numbers (m, 8, 1-based), the race's first;
    and the inner surface's depth under the bore (mm)."""
    r_bore = drive.gear.bore_diameter / 2.0
    nodes = model.fs_nodes
    a, b, m = bore_edges(drive, model)
    bore = np.unique(np.concatenate([a, b, m]))
    corners = np.unique(np.concatenate([a, b]))
    sb = drive.gear.bearing_thickness
    depths = ([sb * k / RACE_ELEMENTS for k in range(RACE_ELEMENTS + 1)] if race else [0.0]) + [(sb if race else 0.0) + LAYER_MM]
    # numbering: the innermost surface first (the held nodes), then the race's surfaces, then the rows' midside nodes
    levels = [len(depths) - 1] + list(range(1, len(depths) - 1))
    xy, number = [], {}
    for k in levels:
        for n in bore:
            number[(k, int(n))] = first_node + len(xy)
            xy.append(nodes[n] * (1.0 - depths[k] / r_bore))
    for row in range(1, len(depths)):
        middle = 0.5 * (depths[row - 1] + depths[row])
        for n in corners:
            number[(row - 0.5, int(n))] = first_node + len(xy)
            xy.append(nodes[n] * (1.0 - middle / r_bore))

    def at(k, n):
        return int(n) + 1 if k == 0 else number[(k, int(n))]

    rings = []
    for row in range(1, len(depths)):
        # the ring lies on the left of p -> q, so the rows, inside it, lie on the right: q, p, p', q' runs
        # counter-clockwise around each element
        out, inn, mid = row - 1, row, row - 0.5
        rings.append(np.array([[at(out, q), at(out, p), at(inn, p), at(inn, q), at(out, c), number[(mid, int(p))],
                                at(inn, c), number[(mid, int(q))]] for p, q, c in zip(a, b, m)]))  # fmt: skip
    return np.array(xy), nodes[bore], rings, depths[-1]


def half_turn_pairs(xy: np.ndarray, on_cut: np.ndarray, cut: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A half ring's cut nodes in pairs (indices into xy): each node on the +cut side and its image half a turn
    away (at -x), which the meshes place node for node (mesh.mesh_surface's half_turn)."""
    from scipy.spatial import cKDTree

    ends = np.flatnonzero(on_cut)
    ahead = ends[xy[ends] @ np.asarray(cut) > 0]
    behind = ends[xy[ends] @ np.asarray(cut) < 0]
    distance, nearest = cKDTree(xy[behind]).query(-xy[ahead])
    if len(ahead) != len(behind) or not np.all(distance < 1e-6):
        raise RuntimeError(f"the half ring's cut: {len(ahead)} nodes on one side, {len(behind)} on the other, "
                           f"paired within {float(distance.max(initial=0.0)):.2g} mm")  # fmt: skip
    return ahead, behind[nearest]


def half_turn_lines(ids: np.ndarray, images: np.ndarray) -> list[str]:
    """*EQUATION lines that tie each node's image (deck ids) to it by the half-turn symmetry: u(image) = -u(node),
    the image's degrees of freedom dependent."""
    lines = ["*EQUATION"]
    for a, b in zip(ids, images):
        lines += ["2", f"{b}, 1, 1.0, {a}, 1, 1.0", "2", f"{b}, 2, 1.0, {a}, 2, 1.0"]
    return lines


def _equation_lines(terms) -> list[str]:
    """One *EQUATION's lines (without the keyword): its term count, then its (node, dof, coefficient) terms."""
    entries = [f"{n}, {dof}, {coefficient:.12g}" for n, dof, coefficient in terms]
    return [str(len(terms))] + [", ".join(entries[i : i + 4]) for i in range(0, len(entries), 4)]


def mean_hold_lines(xy: np.ndarray, ids: np.ndarray) -> list[str]:
    """*EQUATION lines that hold a ring's outer nodes (deck ids, coordinates xy) in the mean only: no mean x or y
    displacement and no mean turn about the axis, so that the ring ovalizes freely and its torque's reaction
    spreads evenly around it. Each equation's dependent term is a degree of freedom no other one uses."""
    ids = np.asarray(ids)
    a, b, c = int(np.argmin(xy[:, 1])), int(np.argmax(xy[:, 0])), int(np.argmax(xy[:, 1]))
    equation = _equation_lines
    everyone = range(len(ids))
    ux = [(ids[a], 1, 1.0)] + [(ids[i], 1, 1.0) for i in everyone if i not in (a, c)]
    uy = [(ids[b], 2, 1.0)] + [(ids[i], 2, 1.0) for i in everyone if i != b]
    turn = [(ids[c], 1, -xy[c, 1])]
    turn += [t for i in everyone if i not in (a, b, c) for t in ((ids[i], 1, -xy[i, 1]), (ids[i], 2, xy[i, 0]))]
    turn.append((ids[c], 2, xy[c, 0]))
    return ["*EQUATION"] + equation(ux) + equation(uy) + equation(turn)


def foundation_layer_lines(foundation: float, E: float, nu: float, face_width: float, tied: bool = True,
                           elset: str = "BEARING") -> list[str]:  # fmt: skip
    """The material of the balls' layer (elset, about the z axis): radially the foundation (N/mm^3) over the
    layer's thickness LAYER_MM; in the radial-tangential plane tied (TIE_SHEAR), or with tied False as free as
    the hoop; hoop and axial nearly free, so that the layer adds no ring stiffness."""
    radial, soft = foundation * LAYER_MM, 1e-4 * E
    shear = TIE_SHEAR * E / (2 * (1 + nu)) if tied else soft
    return ["*ORIENTATION, NAME=RADIAL, SYSTEM=CYLINDRICAL", "0, 0, 0, 0, 0, 1",
            "*MATERIAL, NAME=BALLS", "*ELASTIC, TYPE=ORTHO",
            f"{radial:.6g}, 0, {soft:.6g}, 0, 0, {soft:.6g}, {shear:.6g}, {soft:.6g},", f"{soft:.6g}",
            f"*SOLID SECTION, ELSET={elset}, MATERIAL=BALLS, ORIENTATION=RADIAL", f"{face_width:.6g}"]  # fmt: skip


def mean_turn_lines(xy: np.ndarray, ids: np.ndarray, weight: np.ndarray, rot: int,
                    per_radian: float = 1.0) -> list[str]:  # fmt: skip
    """One *EQUATION that turns a ring's nodes (deck ids, coordinates xy, the length each stands for) with the
    rotation node rot in the mean only: sum w (x u_y - y u_x) = per_radian (sum w r^2) rot, so that the torque
    passes as a uniform shear on them and the ring deforms freely (a distributed coupling); per_radian: their
    mean turn per radian of rot. Its dependent term is the node furthest along x's u_y."""
    ids = np.asarray(ids)
    lead = int(np.argmax(xy[:, 0]))
    terms = [(ids[lead], 2, weight[lead] * xy[lead, 0])]
    terms += [t for i in range(len(ids)) if i != lead
              for t in ((ids[i], 1, -weight[i] * xy[i, 1]), (ids[i], 2, weight[i] * xy[i, 0]))]  # fmt: skip
    terms += [(ids[lead], 1, -weight[lead] * xy[lead, 1]), (rot, 1, -per_radian * float(np.sum(weight * (xy**2).sum(axis=1))))]
    return ["*EQUATION"] + _equation_lines(terms)


def mean_turn_points(drive: Drive, model: _Model) -> tuple[np.ndarray, np.ndarray, float]:
    """Where a bore held in the mean takes the torque: MEAN_TURN_POINTS of the bore's corners evenly spaced (an
    equation couples all its terms, so not every bore node), the arc each stands for (rad), and their mean turn
    per radian of the output by the cam's kinematics, as the held surface follows it (bore_turn_rate)."""
    a, b, _ = bore_edges(drive, model)
    corners = np.unique(np.concatenate([a, b]))
    count = MEAN_TURN_POINTS
    if model.cuts is not None:  # a half ring: its half of the points, none on the cut (its nodes are tied there)
        corners = corners[~model.on_cut("fs", model.fs_nodes[corners])]
        count //= 2
    d = np.array([1.0, 0.0]) if model.cuts is None else model.cuts[0]
    xy = model.fs_nodes[corners]
    angle = np.arctan2(xy @ [-d[1], d[0]], xy @ d) % (2 * np.pi)  # from the cut, in (0, pi) on a half ring
    order = np.argsort(angle)
    picked = order[np.unique(np.round(np.linspace(0, len(order), count, endpoint=False)).astype(int))]
    points, at = corners[picked], angle[picked]
    xy = model.fs_nodes[points]
    if model.cuts is None:
        weight = ((np.roll(at, -1) - np.roll(at, 1)) % (2 * np.pi)) / 2
    else:  # the arc between the midpoints to the neighbours, the first and last reaching the cut (at 0 and pi)
        gaps = np.diff(np.concatenate([[-at[0]], at, [2 * np.pi - at[-1]]]))
        weight = (gaps[:-1] + gaps[1:]) / 2
    rate = bore_turn_rate(drive, xy)
    turned = np.sum(weight * (xy[:, 0] * rate[:, 1] - xy[:, 1] * rate[:, 0]))
    return points, weight, float(turned / np.sum(weight * (xy**2).sum(axis=1)))


#: Steps at the same load after a level that brings the torque back to zero. With friction, CalculiX's
#: face-to-face pair keeps contact elements on flanks the unloading has opened, at the overclosure and stick of
#: their last contact, and they hold the ring off its free position though no flank touches (the XB60's optimum
#: on the balls, back from 80 N m at friction 0.1: 0.58 N m held at the circular spline after the level's last
#: increment, 0.03 N m after one more step, nothing after a second). Without friction they hold nothing.
#: At the lost motion's level on the way down (3.2 N m, teeth still in contact) more steps at the same load
#: move the ring back towards the loading branch without settling (0.211, 0.178, 0.156 mrad against 0.123), so
#: there they are not applied; the step down to it is taken in finer increments instead
#: (windup.EASING_INCREMENTS, hdcad/MODEL.md 11.4).
SETTLE_STEPS = 2


def _settles(levels, i: int) -> bool:
    """Whether torque level i (N m) of a load path brings the torque back to zero (SETTLE_STEPS follow it)."""
    return i > 0 and levels[i] == 0 and levels[i - 1] != 0


#: Steps of write_deck's deck before its first load level: the cam's deformation, contact off, and the touch.
TOUCH_STEPS = 2


def level_times(levels) -> list[float]:
    """The output time of each torque level's result in write_deck's deck (step n ends at time n): the
    TOUCH_STEPS, then a step a level, and SETTLE_STEPS more after a level that brings the torque back to zero."""
    levels, times, t = list(levels), [], float(TOUCH_STEPS)
    for i in range(len(levels)):
        t += 1.0 + _settles(levels, i) * SETTLE_STEPS
        times.append(float(t))
    return times


def write_deck(path: Path, drive: Drive, model: _Model, levels, touch: float, friction: float = 0.0,
               foundation: float | None = None, final_outputs: bool = True, hold: bool = False,
               free_ring: bool = False, turn_to: float | None = None, race: bool = False,
               turn_increment: float = 0.05, increments=None, mean_bore: bool = False,
               fine: tuple[float, float] | None = None) -> tuple[int, int]:  # fmt: skip
    """The CalculiX deck of the loaded model; returns the rotation node and the node count.

    levels: the output torques (N m) of the load steps after the touch, one step each and SETTLE_STEPS more
    after a level that brings the torque back to zero (level_times; increments: the equal increments of each
    level's step, one where None); friction: the flanks'
    Coulomb coefficient; foundation: the elastic bearing's stiffness (N/mm^3, pressure per radial approach)
    under the bore, or None for the rigid cam's hold; hold: the output's spring HOLD_SPRING (for a load path
    through zero torque); free_ring: the circular spline's ring free to ovalize, its outer circle held only
    in the mean (no mean displacement, no mean turn) instead of clamped; turn_to: instead of the torque
    levels, one step that turns the output from the touch to this rotation (rad) in automatic increments,
    printing the rotation node's and the turned node's (rotation + 2) rotations at each, no increment larger
    than turn_increment of the turn (so that the torque's peak is found to about that share); fine: (share,
    increment), the turn past that share of it slowed (an *AMPLITUDE) so that its increments turn at most that
    increment of the whole turn (where the teeth near their tips slide fastest); race: the bearing's
    outer race a steel ring in the bore, on the foundation (else its bending is left out); mean_bore: on the
    foundation, the bore turned with the output in the mean only (mean_turn_lines) and the layer free in shear,
    so that the ring gives way on its balls as a ring does, instead of tied to the cam's motion point by point.

    On a half ring (the model's cuts) each cut node is tied to its image (half_turn_lines) and the output's
    torque and springs are halved, so that the rotation is the whole ring's and each force read off the half is
    half the whole's."""
    m = model
    share = 1.0 if m.cuts is None else 0.5
    if m.cuts is not None and (free_ring or race):
        raise ValueError("a half ring's deck: its cut ties the parts node by node, with neither free_ring nor race")
    n_fs, n_cs = len(m.fs_nodes), len(m.cs_nodes)
    face_width = drive.sizes.face_width
    mat = drive.material
    E = mat.E_gpa * 1e3
    layer_xy, layer_at, rings, depth = None, None, None, 0.0
    if foundation is not None:
        layer_xy, layer_at, rings, depth = bearing_layer(drive, m, n_fs + n_cs + 1, race)
    extra = 0 if layer_xy is None else len(layer_xy)
    rot, one = n_fs + n_cs + extra + 1, n_fs + n_cs + extra + 2  # the output rotation, and a node held at 1 for U
    lines = ["** hdcad: flexspline ring against the circular spline under an output torque, plane strain",
             "*NODE, NSET=NALL"]  # fmt: skip
    lines += node_lines(m.fs_nodes) + node_lines(m.cs_nodes, n_fs + 1)
    if layer_xy is not None:
        lines += node_lines(layer_xy, n_fs + n_cs + 1)
    lines += [f"{rot}, 0, 0", f"{one}, 0, 0"]
    drive_node = one + 1  # turn_to: the node turned; a stiff spring turns the output with it
    if turn_to is not None:
        lines += [f"{drive_node}, 0, 0"]
    lines += ["*ELEMENT, TYPE=CPE6, ELSET=FS"] + element_lines(m.fs_tri)
    e_cs = len(m.fs_tri) + 1
    lines += ["*ELEMENT, TYPE=CPE6, ELSET=CS"] + element_lines(m.cs_tri, e_cs, n_fs + 1)
    e_next = e_cs + len(m.cs_tri)
    if rings is not None:
        for quads, (kind, name) in zip(rings, [("CPE8R", "RACE")] * (len(rings) - 1) + [("CPE8", "BEARING")]):
            lines += [f"*ELEMENT, TYPE={kind}, ELSET={name}"]
            lines += [", ".join(str(v) for v in [e_next + i, *q]) for i, q in enumerate(quads)]
            e_next += len(quads)
        held_ids = np.arange(n_fs + n_cs + 1, n_fs + n_cs + len(layer_at) + 1)  # the inner surface's nodes
        held_xy, held_at = layer_at, layer_xy[: len(layer_at)]
    else:
        held_ids, held_xy, depth = m.bore + 1, m.fs_nodes[m.bore], 0.0
        held_at = held_xy
    if m.cuts is not None:  # the cut's nodes tied to their images, but for those the cam holds or the clamp fixes
        fs_xy = m.fs_nodes if layer_xy is None else np.concatenate([m.fs_nodes, layer_xy])
        fs_ids = np.concatenate([np.arange(1, n_fs + 1), np.arange(n_fs + n_cs + 1, n_fs + n_cs + extra + 1)])
        ahead, behind = half_turn_pairs(fs_xy, m.on_cut("fs", fs_xy), m.cuts[0])
        free = ~np.isin(fs_ids[ahead], held_ids)
        tied = [(fs_ids[ahead[free]], fs_ids[behind[free]])]
        ahead, behind = half_turn_pairs(m.cs_nodes, m.on_cut("cs", m.cs_nodes), m.cuts[1])
        free = ~np.isin(ahead, m.outer)
        tied.append((ahead[free] + n_fs + 1, behind[free] + n_fs + 1))
        for ids, images in tied:
            lines += half_turn_lines(ids, images) if len(ids) else []
    if hold:
        lines += ["*ELEMENT, TYPE=SPRING1, ELSET=HOLD", f"{e_next}, {rot}"]
    if turn_to is not None:
        lines += ["*ELEMENT, TYPE=SPRING2, ELSET=DRIVE", f"{e_next + 1}, {drive_node}, {rot}"]
        lines += ["*NSET, NSET=DRIVE", f"{drive_node}"]
    lines += set_lines("*NSET, NSET=BORE", held_ids) + set_lines("*NSET, NSET=OUTER", m.outer + n_fs + 1)
    lines += ["*NSET, NSET=ROT", f"{rot}"]
    printed = ["*NODE PRINT, NSET=ROT", "U"]
    if foundation is not None and not race:  # the bearing's compression, node by node (BearingContact)
        contact = bearing_contact(drive, m)
        lines += set_lines("*NSET, NSET=LAYER", np.concatenate([contact.bore_ids, contact.held_ids]))
        printed += ["*NODE PRINT, NSET=LAYER", "U"]
    # edge k of a CPE6 (corners k, k + 1) is face S{k + 1}
    lines += ["*SURFACE, NAME=FS_TEETH, TYPE=ELEMENT"] + [f"{e + 1}, S{k + 1}" for e, k in m.fs_faces]
    lines += ["*SURFACE, NAME=CS_TEETH, TYPE=ELEMENT"] + [f"{e + e_cs}, S{k + 1}" for e, k in m.cs_faces]
    # the layer's inner surface keeps the layer's thickness along the cam's normal: placed along the
    # undeformed radius instead, it would shear the layer by the normal's tilt before any torque
    u = bore_position(drive, held_xy, depth=depth) - held_at
    v = bore_turn_rate(drive, held_xy, depth)
    lines.append("*EQUATION")  # held node = U * (node ONE, held at 1) + V * (rotation)
    for n, (ux, uy), (vx, vy) in zip(held_ids, u, v):
        lines += ["3", f"{n}, 1, 1.0, {one}, 1, {-ux:.12g}, {rot}, 1, {-vx:.12g}"]
        lines += ["3", f"{n}, 2, 1.0, {one}, 1, {-uy:.12g}, {rot}, 1, {-vy:.12g}"]
    lines += [
        "*MATERIAL, NAME=STEEL", "*ELASTIC", f"{E:.6g}, {mat.nu:.6g}",
        "*SOLID SECTION, ELSET=FS, MATERIAL=STEEL", f"{face_width:.6g}",
        "*SOLID SECTION, ELSET=CS, MATERIAL=STEEL", f"{face_width:.6g}",
    ]  # fmt: skip
    if race:
        lines += ["*SOLID SECTION, ELSET=RACE, MATERIAL=STEEL", f"{face_width:.6g}"]
    if hold:  # ccx reads a spring constant only with its decimal point
        lines += ["*SPRING, ELSET=HOLD", "1", f"{share * HOLD_SPRING:.6e}"]
    if turn_to is not None:
        lines += ["*SPRING, ELSET=DRIVE", "1, 1", f"{share * DRIVE_SPRING:.6e}"]
    if foundation is not None:
        lines += foundation_layer_lines(foundation, E, mat.nu, face_width, tied=not mean_bore)
        if mean_bore:
            points, weight, per_radian = mean_turn_points(drive, m)
            lines += mean_turn_lines(m.fs_nodes[points], points + 1, weight, rot, per_radian)
    penalty = contact_penalty(drive)
    lines += ["*SURFACE INTERACTION, NAME=FLANKS", "*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR", f"{penalty:.6g}"]
    slip = ["*CHANGE FRICTION, INTERACTION=FLANKS", "*FRICTION", f"{SLIPPERY:.6g}, {STICK_SLOPE * penalty:.6g}"]
    grip = ["*CHANGE FRICTION, INTERACTION=FLANKS", "*FRICTION", f"{friction:.6g}, {STICK_SLOPE * penalty:.6g}"]
    if friction > 0:
        lines += grip[1:]
    else:
        slip = grip = []
    # face to face: a tip's corner that has slid past its mate's is barely held there (MODEL.md 12.1); node to
    # face would hold it, but CalculiX's increments then collapse within the first few hundred N m
    lines += ["*CONTACT PAIR, INTERACTION=FLANKS, TYPE=SURFACE TO SURFACE", "FS_TEETH, CS_TEETH"]
    # the rotation node's second dof is unused; its third exists because the spring element is 3D inside ccx
    held = [f"{one}, 1, 1, 1.0", f"{one}, 2, 2, 0.0", f"{rot}, 2, 3, 0.0"]
    if free_ring:
        lines += mean_hold_lines(m.cs_nodes[m.outer], m.outer + n_fs + 1)
    else:
        held = ["OUTER, 1, 2, 0.0"] + held
    # the touch closes the backlash by turning the ring past the first contact; without friction, the first
    # load step lets it settle back to its equilibrium under that load (the touch leaves no preload behind),
    # and the friction grips from the second on
    if turn_to is not None:
        held = held + [f"{drive_node}, 2, 3, 0.0"]
    follow = (lambda value: [f"{drive_node}, 1, 1, {value:.9g}"]) if turn_to is not None else (lambda value: [])
    steps = [  # the TOUCH_STEPS
        (["*MODEL CHANGE, TYPE=CONTACT PAIR, REMOVE", "FS_TEETH, CS_TEETH"], ["*BOUNDARY"] + held + [f"{rot}, 1, 1, 0.0"] + follow(0.0), ["*NODE FILE", "U"]),
        (["*MODEL CHANGE, TYPE=CONTACT PAIR, ADD", "FS_TEETH, CS_TEETH"] + slip, ["*BOUNDARY"] + held + [f"{rot}, 1, 1, {touch:.9g}"] + follow(touch), []),
    ]  # fmt: skip

    def static(n: int) -> str:  # n equal increments, fixed
        return f"{1 / n!r}, 1.0, 1e-4, {1 / n!r}"

    steady = "*STEP, NLGEOM, INC=200"
    parts = [1] * len(levels) if increments is None else [int(n) for n in increments]
    lines_of = [(change, loads, printed + outputs, steady, static(1)) for change, loads, outputs in steps]
    levels = [] if turn_to is not None else list(levels)
    for i, torque in enumerate(levels):
        loads = (["*BOUNDARY, OP=NEW"] + held if i == 0 else []) + ["*CLOAD", f"{rot}, 1, {share * torque * 1e3:.9g}"]
        level = [(grip if i == 1 else [], loads, static(parts[i]))]
        level += [([], [], static(1))] * (_settles(levels, i) * SETTLE_STEPS)  # the same load: CLOADs carry over
        for k, (change, loads, increment) in enumerate(level):
            last = final_outputs and i == len(levels) - 1 and k == len(level) - 1
            outputs = ["*NODE FILE", "U, RF", "*EL FILE", "S", "*CONTACT FILE", "CSTR"] if last else ["*CONTACT FILE", "CSTR"]
            lines_of.append((change, loads, printed + outputs, steady, increment))
    if turn_to is not None:
        # small increments: the turn passes the torque's peak, where the teeth start to ride over
        outputs = ["*NODE PRINT, NSET=ROT", "U", "*NODE PRINT, NSET=DRIVE", "U", "*NODE FILE", "U"]
        past, short = (1.0, turn_increment) if fine is None else (float(fine[0]), float(fine[1]))
        if not 0.0 < past <= 1.0 or not 0.0 < short <= turn_increment:
            raise ValueError(f"fine = {fine}: expected a share in (0, 1] and an increment in (0, {turn_increment:g}]")
        # one step, whose automatic increments run on across the knee: past that share of it the turn slows by the
        # increments' ratio, so that the step's longest increment turns turn_increment of it before and short after
        knee = past / (past + (1.0 - past) * turn_increment / short)
        longest = turn_increment * knee / past
        turn = ["*BOUNDARY, OP=NEW"] + held
        if past < 1.0:
            at = [touch / turn_to, (touch + past * (turn_to - touch)) / turn_to, 1.0]
            lines += ["*AMPLITUDE, NAME=TURN", f"0.0, {at[0]:.12g}, {knee:.12g}, {at[1]:.12g}, 1.0, {at[2]:.12g}"]
            turn += ["*BOUNDARY, AMPLITUDE=TURN"]
        turn += [f"{drive_node}, 1, 1, {turn_to:.9g}"]
        lines_of.append((grip, turn, outputs, "*STEP, NLGEOM, INC=5000", f"{longest / 2.5:g}, 1.0, 1e-7, {longest:g}"))
    for change, loads, outputs, step, static in lines_of:
        lines += [step] + change + ["*STATIC", static] + loads + outputs + ["*END STEP"]
    path.write_text("\n".join(lines + [""]))
    return rot, n_fs + n_cs


# --------------------------------------------------------------------------- results


def _signed_distances(points, nodes, tri, edges) -> np.ndarray:
    """Signed distance of points (n, 2) to the boundary edges of a mesh, negative inside it.

    Each quadratic edge is taken as its two chords (through the midside node); an
    edge's element lies on its left (corners counter-clockwise)."""
    a = nodes[tri[edges[:, 0], edges[:, 1]]]
    m = nodes[tri[edges[:, 0], 3 + edges[:, 1]]]
    b = nodes[tri[edges[:, 0], (edges[:, 1] + 1) % 3]]
    starts, ends = np.concatenate([a, m]), np.concatenate([m, b])
    d = ends - starts
    rel = points[:, None, :] - starts[None, :, :]
    t = np.clip(np.einsum("nki,ki->nk", rel, d) / np.einsum("ki,ki->k", d, d), 0.0, 1.0)
    gap = rel - t[..., None] * d[None]
    dist = np.hypot(gap[..., 0], gap[..., 1])
    nearest = np.argmin(dist, axis=1)
    rows = np.arange(len(points))
    cross = d[nearest, 0] * rel[rows, nearest, 1] - d[nearest, 1] * rel[rows, nearest, 0]
    return np.where(cross > 0, -1.0, 1.0) * dist[rows, nearest]


def _face_nodes(tri: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The nodes (both corners and the midside node) of (element, edge) faces."""
    e, k = faces[:, 0], faces[:, 1]
    return np.unique(np.concatenate([tri[e, k], tri[e, (k + 1) % 3], tri[e, 3 + k]]))


def tooth_clearances(model: _Model, fs_moved: np.ndarray, cs_moved: np.ndarray, z1: int, z2: int) -> np.ndarray:
    """Clearance (mm) of each windowed flexspline tooth to the circular spline on the deformed meshes:
    the smaller of the signed distances of either part's contact-surface nodes to the other's boundary."""
    fs_edges, cs_edges = boundary_edges(model.fs_tri), boundary_edges(model.cs_tri)
    fs_pts, cs_pts = _face_nodes(model.fs_tri, model.fs_faces), _face_nodes(model.cs_tri, model.cs_faces)
    fs_tooth = _nearest(model.fs_nodes[fs_pts], z1)
    cs_space = _nearest(model.cs_nodes[cs_pts], z2)
    cs_edge_space = _nearest(model.cs_nodes[model.cs_tri[cs_edges[:, 0], 3 + cs_edges[:, 1]]], z2)
    fs_edge_tooth = _nearest(model.fs_nodes[model.fs_tri[fs_edges[:, 0], 3 + fs_edges[:, 1]]], z1)
    out = np.empty(len(model.teeth))
    for i, k in enumerate(model.teeth):
        mine = fs_pts[fs_tooth == k]
        near = _nearest(fs_moved[mine].mean(axis=0), z2)
        spaces = [(near + d) % z2 for d in (-1, 0, 1)]
        cs_e = cs_edges[np.isin(cs_edge_space, spaces)]
        theirs = cs_pts[np.isin(cs_space, spaces)]
        fs_e = fs_edges[fs_edge_tooth == k]
        out[i] = min(
            _signed_distances(fs_moved[mine], cs_moved, model.cs_tri, cs_e).min(),
            _signed_distances(cs_moved[theirs], fs_moved, model.fs_tri, fs_e).min(),
        )
    return out


def _moment(xy, force) -> float:
    """Moment about the axis in the beta sense (from +y towards +x, the positive output rotation)."""
    return float(np.sum(xy[:, 1] * force[:, 0] - xy[:, 0] * force[:, 1]))


#: Gauss points on each flexspline contact face where flank_forces applies the penalty law, and the chords each
#: circular-spline face is divided into for the distances (a chord of a 0.3 mm face with a 1 mm radius of
#: curvature sags under 1e-4 um).
FLANK_GAUSS_POINTS = 12
FLANK_CHORDS = 40


@dataclass(frozen=True)
class FlankForces:
    """The flanks' normal contact forces on the deformed meshes."""

    per_tooth: np.ndarray  # (z1,) N: the normal force on each flexspline tooth, summed over its flanks
    torque_nm: float  # their moment on the circular spline about the axis, in the beta sense (N m)
    on_cs: np.ndarray  # (z1, 2) N: the resultant each flexspline tooth's flanks put on the circular spline
    acting_at: np.ndarray  # (z1, 2) mm: where it acts, its points weighted by their forces (NaN: no contact)


def _quadratic_edges(xy: np.ndarray, tri: np.ndarray, faces: np.ndarray, s: np.ndarray):
    """Points (faces, len(s), 2) of quadratic edges at parameters s in [0, 1], and their derivatives along s."""
    e, k = faces[:, 0], faces[:, 1]
    a, b, m = (xy[tri[e, k]][:, None], xy[tri[e, (k + 1) % 3]][:, None], xy[tri[e, 3 + k]][:, None])
    t = s[None, :, None]
    points = (1 - t) * (1 - 2 * t) * a + 4 * t * (1 - t) * m + t * (2 * t - 1) * b
    tangent = (4 * t - 3) * a + (4 - 8 * t) * m + (4 * t - 1) * b
    return points, tangent


def flank_forces(model: _Model, fs_moved: np.ndarray, cs_moved: np.ndarray, penalty: float, face_width: float,
                 z1: int) -> FlankForces:  # fmt: skip
    """The normal contact force on each flexspline tooth from the deformed meshes, by the deck's own contact law:
    pressure = penalty x overclosure (MPa, penalty in MPa/mm) at Gauss points along the flexspline's contact
    faces, against the circular spline's faces, times the face width.

    CalculiX writes the contact stress of a face-to-face pair once a face (its nodes share one value), which
    overstates the force where contact covers part of a face, and keeps contact elements of an earlier increment
    where contact opens; the force on the flanks is therefore taken from the displacements. Friction's
    tangential force is left out: it is at most the friction coefficient times the normal force."""
    from scipy.spatial import cKDTree

    gauss, weights = np.polynomial.legendre.leggauss(FLANK_GAUSS_POINTS)
    fs_points, fs_tangent = _quadratic_edges(fs_moved, model.fs_tri, model.fs_faces, (gauss + 1) / 2)
    ds = np.hypot(fs_tangent[..., 0], fs_tangent[..., 1]) * (weights / 2)[None]
    tooth = np.repeat(_nearest(model.fs_nodes[model.fs_tri[model.fs_faces[:, 0], 3 + model.fs_faces[:, 1]]], z1),
                      FLANK_GAUSS_POINTS)  # fmt: skip
    points, ds = fs_points.reshape(-1, 2), ds.reshape(-1)
    cs_points, _ = _quadratic_edges(cs_moved, model.cs_tri, model.cs_faces, np.linspace(0.0, 1.0, FLANK_CHORDS + 1))
    starts, ends = cs_points[:, :-1].reshape(-1, 2), cs_points[:, 1:].reshape(-1, 2)
    chord = ends - starts
    outward = np.column_stack([chord[:, 1], -chord[:, 0]])  # the face's element lies on its left
    outward /= np.hypot(*outward.T)[:, None]
    _, near = cKDTree(0.5 * (starts + ends)).query(points, k=8)
    rel = points[:, None, :] - starts[near]
    d = chord[near]
    t = np.clip(np.einsum("nki,nki->nk", rel, d) / np.einsum("nki,nki->nk", d, d), 0.0, 1.0)
    gap = rel - t[..., None] * d
    dist = np.hypot(gap[..., 0], gap[..., 1])
    best = np.argmin(dist, axis=1)
    rows = np.arange(len(points))
    normal = outward[near[rows, best]]
    # the side a point is on: where its nearest point is a corner the chords share, by their mean normal (the
    # pseudo-normal; one chord's own can point either way there, which outside a convex corner would read a
    # point of open space as pressed in by its distance to the corner)
    nearest = dist[rows, best]
    tied = dist <= nearest[:, None] + 1e-9 * np.maximum(nearest[:, None], 1.0)
    pseudo = np.einsum("nk,nki->ni", tied.astype(float), outward[near])
    signed = np.where(np.einsum("ni,ni->n", gap[rows, best], pseudo) < 0, -1.0, 1.0) * nearest
    force = (penalty * np.maximum(-signed, 0.0) * ds * face_width)[:, None] * normal  # on the flexspline, N
    magnitude = np.hypot(*force.T)
    per_tooth, on_cs, weighted = np.zeros(z1), np.zeros((z1, 2)), np.zeros((z1, 2))
    np.add.at(per_tooth, tooth, magnitude)
    np.add.at(on_cs, tooth, -force)
    np.add.at(weighted, tooth, points * magnitude[:, None])
    torque = _moment(points, -force) / 1e3
    if model.cuts is not None:  # a half ring: each tooth's image half a turn on carries its force turned with it
        half = z1 // 2
        per_tooth = per_tooth + np.roll(per_tooth, half)
        on_cs, weighted = on_cs - np.roll(on_cs, half, axis=0), weighted - np.roll(weighted, half, axis=0)
        torque *= 2
    with np.errstate(invalid="ignore", divide="ignore"):
        acting_at = np.where(per_tooth[:, None] > 0, weighted / per_tooth[:, None], np.nan)
    return FlankForces(per_tooth, torque, on_cs, acting_at)


def flanks_in_contact(drive: Drive, model: _Model, disp: np.ndarray) -> tuple[FlankForces, list[int]]:
    """The flank forces (flank_forces) of a solved displacement field (deck numbering: the flexspline's nodes,
    then the circular spline's), and the flexspline teeth in contact: those carrying more than CONTACT_SHARE
    of the most loaded tooth's force."""
    n_fs = len(model.fs_nodes)
    flanks = flank_forces(model, model.fs_nodes + disp[:n_fs, :2], model.cs_nodes + disp[n_fs:, :2],
                          contact_penalty(drive), drive.sizes.face_width, drive.gear.z1)  # fmt: skip
    largest = flanks.per_tooth.max()
    teeth = np.flatnonzero(flanks.per_tooth > CONTACT_SHARE * largest).tolist() if largest > 0 else []
    return flanks, teeth


@dataclass(frozen=True)
class _Solved:
    model: _Model
    g_model: np.ndarray
    window: float
    steps: dict
    rotations: dict
    in_contact: list


class TorqueStudy(Study):
    """The whole ring under an output torque (option torque, N m)."""

    summary_key = "torque"
    folder = "fem-torque"
    job = "torque"
    default_size = TORQUE_MESH_SIZE_MM
    max_size = 1.0
    size_meaning = "element size at the teeth"

    @property
    def torque_nm(self) -> float:
        return self.options["torque"]

    def describe(self) -> str:
        return TORQUE_MODEL

    def validate(self) -> None:
        if not self.torque_nm > 0:
            raise DesignError(f"--torque = {self.torque_nm}: expected a positive torque (N m)")
        self.drive.flexspline_outline  # fused roots: no outline to mesh

    def mesh(self):
        return None  # meshed inside solve: the contact window decides which faces are in contact

    def deck(self, mesh, folder: Path) -> None:
        pass  # written inside solve, once per contact window

    def solve(self, mesh, folder: Path) -> _Solved:
        """Mesh, deck and CalculiX; the contact window doubles while contact reaches its last pair."""
        drive = self.drive
        z1 = drive.gear.z1
        window = CONTACT_WINDOW_MM
        while True:
            teeth, g_model, spaces = _window(drive, window)
            model = _build(drive, self.mesh_size, teeth, spaces)
            touch = _touch_rotation(drive, g_model)
            rot, n_nodes = write_deck(folder / f"{self.job}.inp", drive, model, [self.torque_nm / 2, self.torque_nm], touch)
            steps = read_frd_steps(run_ccx(folder, self.job), n_nodes)  # by time: step n ends at n
            rotations = read_dat_node_values(folder / f"{self.job}.dat", rot)
            if not ({1.0, 3.0, 4.0} <= set(steps) and {3.0, 4.0} <= set(rotations)
                    and "DISP" in steps[1.0] and "CONTACT" in steps[3.0] and {"DISP", "FORC", "STRESS", "CONTACT"} <= set(steps[4.0])):
                raise RuntimeError(f"CalculiX left out results in {folder / self.job}.frd")  # fmt: skip
            contact = [steps[t]["CONTACT"][: len(model.fs_nodes), 3] for t in (3.0, 4.0)]
            in_contact = [_teeth_in_contact(model, p, z1) for p in contact]
            runs = _runs(model.teeth, z1)
            if not any(k in (run[0], run[-1]) for run in runs for k in in_contact[-1]) or len(model.teeth) == z1:
                return _Solved(model, g_model, window, steps, rotations, in_contact)
            window *= 2  # contact reached the last windowed pair: widen and solve again

    def result(self, mesh, solved: _Solved, folder: Path, seconds: float) -> TorqueResult:
        drive, model, steps = self.drive, solved.model, solved.steps
        z1, z2 = drive.gear.z1, drive.gear.z2
        last = steps[4.0]
        n_fs = len(model.fs_nodes)
        u, rf, stress = last["DISP"][:, :2], last["FORC"][:, :2], last["STRESS"]
        no_load = steps[1.0]["DISP"][:, :2]
        clear = tooth_clearances(model, model.fs_nodes + no_load[:n_fs], model.cs_nodes + no_load[n_fs:], z1, z2)
        vm = von_mises(stress[:n_fs])
        worst = int(np.nanargmax(vm))
        cs_outer = model.outer + n_fs
        reaction = _moment(model.cs_nodes[model.outer] + u[cs_outer], rf[cs_outer]) / 1e3
        r_half, r_full = float(solved.rotations[3.0][0]), float(solved.rotations[4.0][0])
        contact_full = steps[4.0]["CONTACT"][:n_fs, 3]
        flanks, _ = flanks_in_contact(drive, model, u)
        return TorqueResult(
            torque_nm=self.torque_nm,
            rotation_rad=r_full,
            half_rotation_rad=r_half,
            torsional_stiffness_nm_per_rad=(self.torque_nm / 2) / (r_full - r_half),
            teeth_in_contact=len(solved.in_contact[1]),
            teeth_in_contact_half=len(solved.in_contact[0]),
            contact_teeth=tuple(int(k) for k in solved.in_contact[1]),
            max_contact_pressure_mpa=float(np.nanmax(contact_full)),
            max_von_mises_mpa=float(vm[worst]),
            location=stress_location(drive, model.fs_nodes[worst]),
            location_xy=(float(model.fs_nodes[worst, 0]), float(model.fs_nodes[worst, 1])),
            ring_theory_mpa=ring_theory_mpa(drive),
            reaction_torque_nm=reaction,
            max_tooth_force_n=float(flanks.per_tooth.max()),
            flank_torque_nm=flanks.torque_nm,
            clearance_teeth=tuple(int(k) for k in model.teeth),
            clearance_fe_um=tuple(float(c) * 1e3 for c in clear),
            clearance_model_um=tuple(float(c) * 1e3 for c in solved.g_model),
            window_mm=solved.window,
            nodes=n_fs + len(model.cs_nodes),
            elements=len(model.fs_tri) + len(model.cs_tri),
            mesh_size_mm=self.mesh_size,
            seconds=seconds,
            directory=folder,
        )

    def lines(self, r: TorqueResult) -> list[str]:
        from .rim import from_major_axis

        gear = self.drive.gear
        ratio = gear.z1 / (gear.z2 - gear.z1)
        x, y = r.location_xy
        teeth = ", ".join(str(k) for k in r.contact_teeth)
        return [
            f"  h = {r.mesh_size_mm:g} mm, {r.elements} elements, {r.seconds:.0f} s",
            f"  output rotation {r.rotation_rad * 1e3:.4f} mrad at {r.torque_nm:g} N m, {r.half_rotation_rad * 1e3:.4f} mrad at"
            f" {r.torque_nm / 2:g} N m: torsional stiffness {r.torsional_stiffness_nm_per_rad:.4g} Nm/rad (slope over the"
            " upper half of the load; rim, teeth and circular spline, without the cup's twist)",
            f"  tooth pairs in contact: {r.teeth_in_contact} of {gear.z1} ({100 * r.teeth_in_contact / gear.z1:.1f} %;"
            f" {r.teeth_in_contact_half} at half the torque): teeth {teeth} (0 on the major axis)",
            f"  largest flank force on one tooth {r.max_tooth_force_n:.0f} N; the flanks' normal forces carry"
            f" {r.flank_torque_nm:.2f} N m of the {r.torque_nm:g} (penalty x overclosure on the deformed meshes)",
            f"  max contact pressure {r.max_contact_pressure_mpa:.0f} MPa; max von Mises in the flexspline"
            f" {r.max_von_mises_mpa:.1f} MPa ({r.location} at ({x:.3f}, {y:.3f}) mm, {from_major_axis(x, y):.2f} deg"
            f" from the major axis); ring theory {r.ring_theory_mpa:.1f} MPa",
            f"  reaction on the circular spline {abs(r.reaction_torque_nm):.3f} N m = {abs(r.reaction_torque_nm) / r.torque_nm:.4f} x the"
            f" output torque (a frictionless drive: 1 + 1/{ratio:g} = {1 + 1 / ratio:.4f}, the cam taking T/{ratio:g})",
            f"  no-load clearance on the meshes against the model's g, {len(r.clearance_teeth)} tooth pairs under"
            f" {r.window_mm * 1e3:g} um: largest difference {r.clearance_error_um:.3f} um",
        ]  # fmt: skip

    def convergence_line(self, r: TorqueResult) -> str:
        return (f"  h = {r.mesh_size_mm:g} mm, {r.elements} elements: stiffness {r.torsional_stiffness_nm_per_rad:.4g} Nm/rad,"
                f" {r.teeth_in_contact} teeth in contact, max von Mises {r.max_von_mises_mpa:.1f} MPa ({r.location}),"
                f" contact pressure {r.max_contact_pressure_mpa:.0f} MPa; {r.seconds:.0f} s")  # fmt: skip

    def compare_with(self, other: Drive):
        try:
            other.flexspline_outline
        except DesignError as err:
            return None, self, f"{other.name} has no toothed outline ({err}): no loaded model to compare"
        return self.with_drive(other), self, ""

    def ratios(self, mine: TorqueResult, theirs: TorqueResult) -> dict:
        from ..model import seed

        return {"stiffness_ratio": mine.torsional_stiffness_nm_per_rad / theirs.torsional_stiffness_nm_per_rad,
                "seed_ratio": seed.stiffness_ratio()}  # fmt: skip

    def ratio_line(self, names, figures) -> str:
        from ..model import seed

        initial, optimized = seed.STIFFNESS_NM_PER_RAD
        return (f"stiffness ratio {names[0]} / {names[1]}: {figures['stiffness_ratio']:.3f}; the seed's FEM: "
                f"{optimized:.3g} / {initial:.3g} Nm/rad = {figures['seed_ratio']:.3f}")  # fmt: skip


def _teeth_in_contact(model: _Model, pressure: np.ndarray, z1: int) -> list[int]:
    p = np.nan_to_num(pressure)
    if not p.max() > 0:
        return []
    loaded = np.flatnonzero(p > CONTACT_SHARE * p.max())
    return sorted(set(_nearest(model.fs_nodes[loaded], z1).tolist()))


def _runs(teeth: np.ndarray, z: int) -> list[list[int]]:
    """Consecutive runs of tooth numbers around a ring of z teeth."""
    teeth = sorted(int(k) for k in teeth)
    runs: list[list[int]] = []
    for k in teeth:
        if runs and k == runs[-1][-1] + 1:
            runs[-1].append(k)
        else:
            runs.append([k])
    if len(runs) > 1 and runs[0][0] == 0 and runs[-1][-1] == z - 1:
        runs[0] = runs.pop() + runs[0]
    return runs
