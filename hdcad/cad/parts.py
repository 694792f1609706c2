"""build123d parts of a harmonic drive: flexspline cup, circular spline, wave-generator cam.

Every toothed ring is built as one 2D outline (rotated copies of one pitch
sector's edges, in one wire) extruded once; the flanks are B-splines
interpolating the analytic involute at roll angles chosen until the measured
deviation is below FLANK_TOLERANCE. Radii, tooth thickness and cam semi-axes come
from hdcad.model (MODEL.md 2); nothing here recomputes geometry by another formula.

Flexspline teeth modified along the face (taper, crowning; MODEL.md 10) are one
loft instead of one extrusion: OCCT's smooth ThruSections through the ring's
outline at each of the drive's solid sections (Drive.solid_sections), each the
exact outline of its section. Along the face a section changes only by the
profile shift x1(u), which turns each flank about the axis by an angle quadratic
in u, so the loft's surfaces between the sections are the exact ones to far
below a micrometre (hdcad build measures it on the solid).
"""

from __future__ import annotations

import math
from contextlib import contextmanager

import numpy as np
from build123d import (
    Axis,
    BasePartObject,
    Color,
    Compound,
    Edge,
    Face,
    Location,
    Mode,
    Plane,
    Solid,
    Vector,
    Wire,
)

from ..drive import Drive
from ..model.design import Design, DesignError
from ..model.outline import Arc, Involute, RingOutline
from ..model.sizes import CadSizes

#: Largest allowed deviation of a flank edge from the analytic involute, mm (0.05 um: half the flanks'
#: 0.1 um accuracy, a margin for the kernel's own tolerances in the STEP files).
FLANK_TOLERANCE = 0.5e-4


# --------------------------------------------------------------------------- outlines to edges


def _point(x, y):
    return Vector(float(x), float(y), 0.0)


def involute_edge(seg: Involute, tolerance: float = FLANK_TOLERANCE) -> tuple[list[Edge], float]:
    """Edges of a flank: a B-spline through the involute (and a line below the base circle).

    The spline interpolates points equally spaced in roll angle with the exact end
    tangents; the count doubles until the largest deviation from the analytic
    involute, measured on the edge, is within the tolerance. Returns the edges and
    that deviation (mm).
    """
    edges = []
    r_lo, r_hi = sorted((seg.r0, seg.r1))
    if r_lo < seg.rb:  # radial continuation below the base circle
        p_lo, p_base = seg.point(r_lo), seg.point(seg.rb)
        line = Edge.make_line(_point(*p_lo), _point(*p_base))
        edges.append(line)
        r_lo = seg.rb
    u0 = math.sqrt(max(r_lo**2 - seg.rb**2, 0.0)) / seg.rb
    u1 = math.sqrt(r_hi**2 - seg.rb**2) / seg.rb
    count = 6
    while True:
        u = np.linspace(u0, u1, count)
        R = seg.rb * np.sqrt(1.0 + u * u)
        pts = seg.point(R)
        tangent = _involute_tangent(seg, R[[0, -1]])
        spline = Edge.make_spline([_point(*p) for p in pts], tangents=[_point(*t) for t in tangent],
                                  parameters=list(u))  # fmt: skip
        check = np.array([tuple(spline @ t)[:2] for t in np.linspace(0.0, 1.0, 8 * count + 1)])
        deviation = float(seg.distance(check).max())
        if deviation <= tolerance or count > 400:
            break
        count *= 2
    if deviation > tolerance:
        raise DesignError(f"flank spline deviates {deviation * 1e3:.3f} um from the involute (rb = {seg.rb:.4f} mm)")
    if seg.r0 > seg.r1:  # traverse from r0 to r1
        spline = spline.reversed()
        edges = [e.reversed() for e in reversed(edges)]
        return [spline] + edges, deviation
    return edges + [spline], deviation


def _involute_tangent(seg: Involute, R):
    """Unit tangents d(point)/dR of the flank at radii R above the base circle."""
    eps = 1e-7
    a = seg.point(R - eps)
    b = seg.point(R + eps)
    t = b - a
    t /= np.linalg.norm(t, axis=1)[:, None]
    return t


def arc_edge(seg: Arc) -> Edge:
    mid = 0.5 * (seg.beta0 + seg.beta1)
    p = [seg.cx + seg.radius * np.sin([seg.beta0, mid, seg.beta1]), seg.cy + seg.radius * np.cos([seg.beta0, mid, seg.beta1])]
    return Edge.make_three_point_arc(_point(p[0][0], p[1][0]), _point(p[0][1], p[1][1]), _point(p[0][2], p[1][2]))


def sector_edges(outline: RingOutline) -> tuple[list[Edge], float]:
    """Edges of one pitch sector and the largest flank deviation (mm)."""
    edges, worst = [], 0.0
    for seg in outline.segments:
        if isinstance(seg, Involute):
            flank, dev = involute_edge(seg)
            worst = max(worst, dev)
            edges += flank
        else:
            edges.append(arc_edge(seg))
    return edges, worst


def ring_wire(outline: RingOutline) -> tuple[Wire, float]:
    """The closed wire of the whole toothed ring: rotated copies of one sector's edges."""
    base, worst = sector_edges(outline)
    edges = []
    for k in range(outline.teeth):
        angle = -360.0 * k / outline.teeth  # beta grows clockwise
        loc = Location((0, 0, 0), (0, 0, 1), angle)
        edges += [e.moved(loc) for e in base]
    return Wire(edges), worst


# --------------------------------------------------------------------------- parts


def _circle_wire(radius, x=0.0, y=0.0):
    return Wire([Edge.make_circle(radius, Plane(origin=(x, y, 0), z_dir=(0, 0, 1)))])


def _bolt_circles(count, circle_diameter, hole_diameter, phase_deg=0.0):
    wires = []
    for k in range(count):
        a = math.radians(phase_deg + 360.0 * k / count)
        wires.append(_circle_wire(hole_diameter / 2, circle_diameter / 2 * math.sin(a), circle_diameter / 2 * math.cos(a)))
    return wires


def _extrude(face: Face, height: float, z0: float = 0.0) -> Solid:
    solid = Solid.extrude(face, Vector(0, 0, height))
    return solid.moved(Location((0, 0, z0))) if z0 else solid


@contextmanager
def _kernel_errors(what: str):
    """OCCT failures (StdFail_NotDone and the like) as a one-line RuntimeError naming the part: the design was
    valid (its outlines are checked before any CAD call), so the kernel failed, not the input."""
    try:
        yield
    except DesignError:
        raise
    except Exception as err:
        raise RuntimeError(f"{what}: the CAD kernel could not build it ({type(err).__name__}: {err})") from err


def _loft(wires: list) -> Solid:
    """The smooth solid through closed wires at increasing heights (OCCT ThruSections; the wires' edges
    correspond one to one, so no wire is re-parametrised)."""
    from OCP.BRepOffsetAPI import BRepOffsetAPI_ThruSections

    loft = BRepOffsetAPI_ThruSections(True, False, LOFT_PRECISION)
    loft.CheckCompatibility(False)
    for wire in wires:
        loft.AddWire(wire.wrapped)
    loft.Build()
    if not loft.IsDone():
        raise DesignError("flexspline: the loft through the sections of the modified teeth failed")
    return Solid(loft.Shape())


#: Precision (mm) of the loft's approximation of its surfaces through the section curves.
LOFT_PRECISION = 1e-7


def modified_ring(drive: Drive) -> tuple[Solid, float]:
    """The flexspline's tooth ring with teeth modified along the face, bore included, and the largest flank
    deviation of its section outlines (mm): a loft through every solid section's exact outline."""
    F = drive.sizes.face_width
    wires, worst = [], 0.0
    for u in drive.solid_sections:
        wire, deviation = ring_wire(drive.flexspline_section_outline(float(u)))
        wires.append(wire.moved(Location((0, 0, float(u) * F))))
        worst = max(worst, deviation)
    r_in = drive.gear.bore_diameter / 2
    bore = Solid.make_cylinder(r_in, F + 2.0, Plane(origin=(0, 0, -1.0), z_dir=(0, 0, 1)))
    return _loft(wires).cut(bore), worst


def section_deviation(shape, drive: Drive, us, samples: int = 16) -> dict:
    """The largest distance (mm) of a flexspline's lofted tooth faces, at each section u of the face, from the
    exact outline of that section (MODEL.md 10: MODEL.md 2 with x1(u)).

    Each lofted face is a B-spline surface whose iso-parametric curves across the face lie in planes of constant z
    (its poles of one row share their height); the curve at z = u face_width is found on every face and sampled.
    Works on any solid holding the faces, a STEP file read back included.
    """
    from OCP.BRep import BRep_Tool
    from OCP.GeomAbs import GeomAbs_BSplineSurface
    from OCP.BRepAdaptor import BRepAdaptor_Surface

    F = drive.sizes.face_width
    targets = {float(u): [] for u in us}
    for face in shape.faces():
        if BRepAdaptor_Surface(face.wrapped).GetType() != GeomAbs_BSplineSurface:
            continue
        surface = BRep_Tool.Surface_s(face.wrapped)
        s0, s1, v0, v1 = surface.Bounds()
        middle = 0.5 * (s0 + s1)
        v_table = np.linspace(v0, v1, 33)
        z_table = np.array([surface.Value(middle, v).Z() for v in v_table])
        if z_table[0] > z_table[-1]:
            v_table, z_table = v_table[::-1], z_table[::-1]
        for u in targets:
            z = u * F
            v = float(np.interp(z, z_table, v_table))
            for _ in range(3):  # Newton on z(v), from the table's estimate
                d1 = surface.DN(middle, v, 0, 1).Z()
                if abs(d1) < 1e-14:
                    break
                v = min(max(v - (surface.Value(middle, v).Z() - z) / d1, min(v0, v1)), max(v0, v1))
            targets[u] += [(p.X(), p.Y()) for p in (surface.Value(s, v) for s in np.linspace(s0, s1, samples))]
    return {u: float(drive.flexspline_section_outline(u).distance(np.array(points)).max()) if points else math.nan
            for u, points in targets.items()}  # fmt: skip


class Flexspline(BasePartObject):
    """Flexspline cup as manufactured (undeformed), axis along Z, teeth at the open end (z = 0).

    Args:
        drive: the drive (a Design is resolved to one); sizes from its [cad] section, mm.
        rotation, align, mode: as for any build123d part.

    Attributes: drive, ra1, rf1, rb1, r1 (mm), teeth, sizes, outline (the design section's), flank_deviation (mm).
    With teeth modified along the face (MODEL.md 10) the rim is a loft through the exact outline of every one of
    drive.solid_sections (z = u face_width).
    """

    def __init__(self, drive: Drive | Design, rotation=(0, 0, 0), align=None, mode: Mode = Mode.ADD):
        self.drive = drive = Drive.of(drive)
        geo = drive.geometry
        self.sizes = sizes = drive.sizes
        self.outline = drive.flexspline_outline
        self.teeth = drive.gear.z1
        self.r1, self.rb1, self.rf1, self.ra1 = geo.r1, geo.rb1, geo.rf1, geo.ra1
        Db = drive.gear.bore_diameter
        with _kernel_errors("flexspline"):
            if drive.mesh.modified:
                rim, self.flank_deviation = modified_ring(drive)
            else:
                wire, self.flank_deviation = ring_wire(self.outline)
                rim = _extrude(Face(wire, [_circle_wire(Db / 2)]), sizes.face_width)
            body = _cup_body(Db, sizes)
            solid = _glued_fuse(rim, body)
        super().__init__(part=solid, rotation=rotation, align=align, mode=mode)
        self.label = "flexspline"
        self.color = Color(0.75, 0.75, 0.78)


def _glued_fuse(a: Solid, b: Solid) -> Solid:
    """The one fuse of the flexspline: shapes that only touch, glued, on all cores.

    OCCT's gluing option skips the intersection of faces that merely touch, and its
    parallel mode splits the face-pair work over the threads.
    """
    from OCP.BOPAlgo import BOPAlgo_GlueEnum
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Fuse
    from OCP.TopAbs import TopAbs_SOLID
    from OCP.TopTools import TopTools_ListOfShape

    op = BRepAlgoAPI_Fuse()
    arguments, tools = TopTools_ListOfShape(), TopTools_ListOfShape()
    arguments.Append(a.wrapped)
    tools.Append(b.wrapped)
    op.SetArguments(arguments)
    op.SetTools(tools)
    op.SetGlue(BOPAlgo_GlueEnum.BOPAlgo_GlueShift)
    op.SetRunParallel(True)
    op.SetUseOBB(True)
    op.Build()
    if not op.IsDone():
        raise DesignError("flexspline: joining the toothed rim to the cup failed")
    shape = op.Shape()
    solids = Compound(shape).solids() if shape.ShapeType() != TopAbs_SOLID else [Solid(shape)]
    if len(solids) != 1:
        raise DesignError(f"flexspline: joining the rim to the cup gave {len(solids)} solids")
    return solids[0]


def _cup_body(Db, s: CadSizes):
    """Wall, diaphragm and hub as one revolved profile, bolt holes cut once.

    The wall starts on the rim's end face (z = face_width), inside its root
    circle, so the one fuse with the rim only glues along that face.
    """
    r_in = Db / 2
    r_out = r_in + s.wall_thickness
    L = s.cup_length
    t = s.diaphragm_thickness
    # profile in the XZ half-plane (x = radius), counter-clockwise
    pts = [
        (r_in, s.face_width),
        (r_out, s.face_width),
        (r_out, L),
        (s.hub_bore / 2, L),
        (s.hub_bore / 2, L - s.hub_thickness),
        (s.hub_diameter / 2, L - s.hub_thickness),
        (s.hub_diameter / 2, L - t),
        (r_in, L - t),
    ]
    profile = Face(Wire.make_polygon([Vector(x, 0, z) for x, z in pts], close=True))
    body = Solid.revolve(profile, 360, Axis.Z)
    holes = [
        Solid.make_cylinder(s.hub_bolt_diameter / 2, s.hub_thickness * 2, Plane(
            origin=(s.hub_bolt_circle / 2 * math.sin(a), s.hub_bolt_circle / 2 * math.cos(a), L - 1.5 * s.hub_thickness),
            z_dir=(0, 0, 1)))
        for a in (2 * math.pi * k / s.hub_bolt_count for k in range(s.hub_bolt_count))
    ]  # fmt: skip
    return body.cut(*holes)


class CircularSpline(BasePartObject):
    """Circular spline: ring with z2 internal involute teeth, bolt holes, axis along Z from z = 0.

    Args: as Flexspline. Attributes: drive, ra2, rf2, rb2, r2 (mm), teeth, sizes, outline, flank_deviation (mm).
    """

    def __init__(self, drive: Drive | Design, rotation=(0, 0, 0), align=None, mode: Mode = Mode.ADD):
        self.drive = drive = Drive.of(drive)
        geo = drive.geometry
        self.sizes = sizes = drive.sizes
        self.outline = drive.circular_spline_outline
        self.teeth = drive.gear.z2
        self.r2, self.rb2, self.ra2, self.rf2 = geo.r2, geo.rb2, geo.ra2, geo.rf2
        with _kernel_errors("circular spline"):
            wire, self.flank_deviation = ring_wire(self.outline)
            holes = [wire] + _bolt_circles(sizes.cs_bolt_count, sizes.cs_bolt_circle, sizes.cs_bolt_diameter,
                                           180.0 / sizes.cs_bolt_count)  # fmt: skip
            solid = _extrude(Face(_circle_wire(sizes.cs_outer_diameter / 2), holes), sizes.face_width)
        super().__init__(part=solid, rotation=rotation, align=align, mode=mode)
        self.label = "circular_spline"
        self.color = Color(0.55, 0.6, 0.7)


class WaveGenerator(BasePartObject):
    """Elliptical cam plug with semi-axes a (along Y, the major axis) and b, a bore and a keyway.

    With ``[cad] bearing = true`` the flexible bearing is added, simplified to a
    pair of rings between the cam and the flexspline bore: an inner ring from the
    cam to 0.4 Sb and an outer ring from 0.6 Sb to Sb, both bounded by offset
    curves of the cam (the outer ring's outside is the deformed flexspline bore).

    Args: as Flexspline. Attributes: drive, a, b (mm), sizes.
    """

    def __init__(self, drive: Drive | Design, rotation=(0, 0, 0), align=None, mode: Mode = Mode.ADD):
        self.drive = drive = Drive.of(drive)
        self.sizes = s = drive.sizes
        self.a, self.b = drive.geometry.a, drive.geometry.b
        with _kernel_errors("wave generator"):
            # x radius b, y radius a: the major axis along +Y as in MODEL.md 3
            ellipse = Wire([Edge.make_ellipse(self.b, self.a, Plane.XY)])
            cam = Face(ellipse, [_keyed_bore(s)])
            solid = _extrude(cam, s.cam_width)
            if s.bearing:
                Sb = drive.gear.bearing_thickness
                rings = []
                for inner, outer in ((0.0, 0.4 * Sb), (0.6 * Sb, Sb)):
                    inside = ellipse if inner == 0.0 else ellipse.offset_2d(inner)
                    rings.append(_extrude(Face(ellipse.offset_2d(outer), [inside]), s.cam_width))
                solid = Compound([solid, *rings])
        super().__init__(part=solid, rotation=rotation, align=align, mode=mode)
        self.label = "wave_generator"
        self.color = Color(0.8, 0.55, 0.3)


def _keyed_bore(s: CadSizes) -> Wire:
    """Bore circle with a rectangular keyway towards +Y, as one wire."""
    r = s.cam_bore / 2
    w = s.keyway_width / 2
    top = math.sqrt(r * r - w * w)
    depth = r + s.keyway_depth
    a0 = math.atan2(w, top)
    mid = math.pi  # opposite the keyway
    arc = Edge.make_three_point_arc(_point(w, top), _point(r * math.sin(mid), r * math.cos(mid)), _point(-w, top))
    return Wire([
        arc,
        Edge.make_line(_point(-w, top), _point(-w, depth)),
        Edge.make_line(_point(-w, depth), _point(w, depth)),
        Edge.make_line(_point(w, depth), _point(w, top)),
    ]) if a0 > 0 else _circle_wire(r)  # fmt: skip


def tooth_solid(drive: Drive | Design) -> Solid:
    """One FS tooth with its pitch sector of rim, down to the bore, undeformed (local frame); with teeth
    modified along the face, a loft through the solid sections as the ring's."""
    drive = Drive.of(drive)
    half = math.pi / drive.gear.z1
    r_in = drive.gear.bore_diameter / 2
    rf = drive.geometry.rf1
    right_root = _point(rf * math.sin(half), rf * math.cos(half))
    left_root = _point(-rf * math.sin(half), rf * math.cos(half))
    right_in = _point(r_in * math.sin(half), r_in * math.cos(half))
    left_in = _point(-r_in * math.sin(half), r_in * math.cos(half))

    def sector_wire(outline: RingOutline) -> Wire:
        closing = [
            Edge.make_line(right_root, right_in),
            Edge.make_three_point_arc(right_in, _point(0.0, r_in), left_in),
            Edge.make_line(left_in, left_root),
        ]
        return Wire(sector_edges(outline)[0] + closing)

    F = drive.sizes.face_width
    if not drive.mesh.modified:
        return _extrude(Face(sector_wire(drive.flexspline_outline)), F)
    return _loft([sector_wire(drive.flexspline_section_outline(float(u))).moved(Location((0, 0, float(u) * F)))
                  for u in drive.solid_sections])  # fmt: skip


def deformed_rim(drive: Drive | Design, wg_angle: float = 0.0) -> Compound:
    """The FS tooth ring as it sits on the cam at a wave-generator angle (degrees).

    Every tooth is the undeformed tooth solid placed rigidly by the kinematics of
    hdcad/MODEL.md 3 (Drive.kinematics.tooth_placements); the result is a compound
    of z1 tooth solids, labelled tooth_0 ... in the fixed frame of the circular spline.
    """
    drive = Drive.of(drive)
    tooth = tooth_solid(drive)
    r = drive.geometry.r
    children = []
    for k, (x, y, axis) in enumerate(drive.kinematics.tooth_placements(math.radians(wg_angle))):
        loc = Location((x, y, 0)) * Location((0, 0, 0), (0, 0, 1), -math.degrees(axis)) * Location((0, -r, 0))
        placed = tooth.moved(loc)
        placed.label = f"tooth_{k}"
        children.append(placed)
    rim = Compound(children=children)
    rim.label = "flexspline_deformed"
    rim.color = Color(0.75, 0.75, 0.78)
    return rim
