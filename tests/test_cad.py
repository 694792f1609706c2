"""Solids against the analytic geometry: validity, volumes, radii, counts, exports and FreeCAD."""

import math
import subprocess

import numpy as np
import pytest
from conftest import ROOT, package

package("build123d")

from build123d import GeomType, Plane, import_step  # noqa: E402

from hdcad.cad.build import build_set, export_set  # noqa: E402
from hdcad.cad.parts import CircularSpline, Flexspline, WaveGenerator  # noqa: E402
from hdcad.model.sizes import cad_sizes  # noqa: E402
from hdcad.model import Design, DesignError, Gear, Mesh, derive, evaluate, load_design  # noqa: E402
from hdcad.model.outline import Involute, circular_spline_outline, flexspline_outline  # noqa: E402

#: A feasible XB60 design (all seven constraints hold; checked below).
XB60_DESIGN = Mesh(2.4272, 2.44, 2.2, 1.6597, 0.9858, 0.799)


@pytest.fixture(scope="module")
def design():
    base = load_design(ROOT / "templates" / "xb60-initial.toml")
    return base.with_mesh(XB60_DESIGN)


@pytest.fixture(scope="module")
def drive(design):
    return build_set(design)


@pytest.fixture(scope="module")
def exported(drive, tmp_path_factory):
    out = tmp_path_factory.mktemp("xb60")
    export_set(drive, out, ("step", "stl", "dxf"))
    return out


def test_design_is_feasible(design):
    ev = evaluate(design.gear, design.mesh.planar(), design.criteria)
    assert ev.feasible[0]


def test_parts_are_valid(drive):
    for part in (drive.flexspline, drive.circular_spline, drive.wave_generator):
        assert part.is_valid
        assert len(part.solids()) == 1


def _polygon_revolve_volume(points):
    """Volume of a polygon (r, z) revolved about z (Pappus), exact."""
    total = 0.0
    for (r0, z0), (r1, z1) in zip(points, points[1:] + points[:1]):
        total += (r0 * r0 + r0 * r1 + r1 * r1) * (z1 - z0)
    return abs(math.pi * total / 3.0)


def prism_volume(shape) -> float:
    """Volume of a solid whose faces are horizontal planes or vertical surfaces (divergence theorem).

    V = sum over horizontal planar faces of z n_z area; vertical faces contribute
    nothing. Areas use OCCT's adaptive integration (eps 1e-12), which is far more
    accurate than the default volume integration on B-spline faces.
    """
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    total = 0.0
    for face in shape.faces():
        normal = face.normal_at(face.center())
        if face.geom_type == GeomType.PLANE and abs(abs(normal.Z) - 1.0) < 1e-12:
            props = GProp_GProps()
            BRepGProp.SurfaceProperties_s(face.wrapped, props, 1e-12)
            total += face.center().Z * normal.Z * props.Mass()
        else:
            for u, v in ((0.2, 0.3), (0.5, 0.5), (0.8, 0.7)):
                assert abs(face.normal_at(u, v).Z) < 1e-9, "a face that is neither horizontal nor vertical"
    return total


def test_volumes_equal_the_analytic_ones(design, drive):
    s = cad_sizes(design)
    Db = design.gear.bore_diameter
    fs_outline = flexspline_outline(design, s.root_fillet)
    cs_outline = circular_spline_outline(design, s.root_fillet)
    rim = (fs_outline.area_sector() * fs_outline.teeth - math.pi * (Db / 2) ** 2) * s.face_width
    r_in, r_out, L, t = Db / 2, Db / 2 + s.wall_thickness, s.cup_length, s.diaphragm_thickness
    body = _polygon_revolve_volume([
        (r_in, s.face_width), (r_out, s.face_width), (r_out, L), (s.hub_bore / 2, L),
        (s.hub_bore / 2, L - s.hub_thickness), (s.hub_diameter / 2, L - s.hub_thickness),
        (s.hub_diameter / 2, L - t), (r_in, L - t),
    ])  # fmt: skip
    holes = s.hub_bolt_count * math.pi * (s.hub_bolt_diameter / 2) ** 2 * s.hub_thickness
    assert prism_volume(drive.flexspline) == pytest.approx(rim + body - holes, rel=1e-6)

    cs = (math.pi * (s.cs_outer_diameter / 2) ** 2 - cs_outline.area_sector() * cs_outline.teeth
          - s.cs_bolt_count * math.pi * (s.cs_bolt_diameter / 2) ** 2) * s.face_width  # fmt: skip
    assert prism_volume(drive.circular_spline) == pytest.approx(cs, rel=1e-6)

    geo = derive(design.gear, [design.mesh.planar()])
    a, b = geo.a[0], geo.b[0]
    r, w = s.cam_bore / 2, s.keyway_width / 2
    top = math.sqrt(r * r - w * w)
    cap = r * r * math.acos(top / r) - top * w  # circular segment above the keyway chord
    bore = math.pi * r * r - cap + 2 * w * (r + s.keyway_depth - top)
    assert prism_volume(drive.wave_generator) == pytest.approx((math.pi * a * b - bore) * s.cam_width, rel=1e-6)


def _section_edges(shape, z):
    return shape.intersect(Plane.XY.offset(z)).edges()


def test_radii_tooth_counts_and_cam_axes(design, drive):
    geo = derive(design.gear, [design.mesh.planar()])
    s = cad_sizes(design)
    fs_edges = _section_edges(drive.flexspline, s.face_width / 2)
    radii = np.array([math.hypot(*tuple(e @ t)[:2]) for e in fs_edges for t in np.linspace(0, 1, 9)])
    assert radii.max() == pytest.approx(geo.ra1[0], abs=1e-7)
    outer = radii[radii > design.gear.bore_diameter / 2 + 1e-3]
    assert outer.min() == pytest.approx(geo.rf1, abs=1e-7)
    tips = [e for e in fs_edges if e.geom_type == GeomType.CIRCLE and abs(e.radius - geo.ra1[0]) < 1e-7]
    assert len(tips) == design.gear.z1

    cs_edges = _section_edges(drive.circular_spline, s.face_width / 2)
    cs_tips = [e for e in cs_edges if e.geom_type == GeomType.CIRCLE and abs(e.radius - geo.ra2[0]) < 1e-7]
    tip_arc = geo.tip_thickness_cs[0]  # arc length of one CS tip on ra2
    assert sum(e.length for e in cs_tips) == pytest.approx(design.gear.z2 * tip_arc, rel=1e-9)
    assert len(cs_tips) in (design.gear.z2, 2 * design.gear.z2)  # half-arcs may be merged
    cs_roots = [e for e in cs_edges if e.geom_type == GeomType.CIRCLE and abs(e.radius - geo.rf2[0]) < 1e-7]
    assert len(cs_roots) == design.gear.z2
    bolts = [e for e in cs_edges if e.geom_type == GeomType.CIRCLE and abs(e.radius - s.cs_bolt_diameter / 2) < 1e-7]
    assert len(bolts) == s.cs_bolt_count
    for e in bolts:
        assert math.hypot(e.arc_center.X, e.arc_center.Y) == pytest.approx(s.cs_bolt_circle / 2, abs=1e-7)

    hub_section = _section_edges(drive.flexspline, s.cup_length - s.hub_thickness / 2)
    hub_bolts = [e for e in hub_section if e.geom_type == GeomType.CIRCLE and abs(e.radius - s.hub_bolt_diameter / 2) < 1e-7]
    assert len(hub_bolts) == s.hub_bolt_count
    for e in hub_bolts:
        assert math.hypot(e.arc_center.X, e.arc_center.Y) == pytest.approx(s.hub_bolt_circle / 2, abs=1e-7)

    box = drive.wave_generator.bounding_box()
    assert box.max.Y == pytest.approx(geo.a[0], abs=1e-6) and box.min.Y == pytest.approx(-geo.a[0], abs=1e-6)
    assert box.max.X == pytest.approx(geo.b[0], abs=1e-6) and box.min.X == pytest.approx(-geo.b[0], abs=1e-6)


def _flank_deviation(edges, outline, rb, K, r_lo, r_hi):
    """Largest distance (mm) of section points in the flank band to the analytic involutes."""
    z = outline.teeth
    pitch = 2 * math.pi / z
    right = Involute(rb, K, 1.0, r_lo, r_hi)
    worst = 0.0
    for e in edges:
        if e.geom_type != GeomType.BSPLINE:
            continue
        pts = np.array([tuple(e @ t)[:2] for t in np.linspace(0, 1, 41)])
        R = np.hypot(pts[:, 0], pts[:, 1])
        band = (R > r_lo + 1e-4) & (R < r_hi - 1e-4)
        pts = pts[band]
        beta = np.arctan2(pts[:, 0], pts[:, 1])
        k = np.round(beta / pitch)
        local = beta - k * pitch
        R = R[band]
        folded = np.column_stack([R * np.sin(np.abs(local)), R * np.cos(local)])
        if len(folded):
            worst = max(worst, float(right.distance(folded).max()))
    return worst


def test_flank_deviation_on_the_exported_step_is_below_0_05_um(design, exported):
    """The README's promise: every flank of the exported STEP within 0.05 um of its involute."""
    geo = derive(design.gear, [design.mesh.planar()])
    s = cad_sizes(design)
    fs = import_step(exported / "flexspline.step")
    fs_outline = flexspline_outline(design, s.root_fillet)
    flank = next(seg for seg in fs_outline.segments if isinstance(seg, Involute))
    dev_fs = _flank_deviation(_section_edges(fs, s.face_width / 2), fs_outline, geo.rb1, geo.K1[0],
                              min(flank.r0, flank.r1), max(flank.r0, flank.r1))  # fmt: skip
    cs = import_step(exported / "circular_spline.step")
    cs_outline = circular_spline_outline(design, s.root_fillet)
    flank = next(seg for seg in cs_outline.segments if isinstance(seg, Involute))
    dev_cs = _flank_deviation(_section_edges(cs, s.face_width / 2), cs_outline, geo.rb2, geo.K2[0],
                              min(flank.r0, flank.r1), max(flank.r0, flank.r1))  # fmt: skip
    assert 0.0 < dev_fs <= 0.5e-4 and 0.0 < dev_cs <= 0.5e-4


def test_step_and_stl_round_trip(drive, exported):
    import trimesh

    for name in ("flexspline", "circular_spline", "wave_generator"):
        part = getattr(drive, name)
        back = import_step(exported / f"{name}.step")
        assert back.is_valid
        assert back.volume == pytest.approx(part.volume, rel=1e-6)
        mesh = trimesh.load(exported / f"{name}.stl")
        assert mesh.is_watertight
        assert mesh.volume == pytest.approx(part.volume, rel=1e-2)
    assembly = import_step(exported / "assembly.step")
    assert len(assembly.solids()) == 2 + 150  # circular spline, cam, 150 placed teeth
    for name in ("flexspline_profile.dxf", "circular_spline_profile.dxf"):
        text = (exported / name).read_text(errors="replace")
        assert "SPLINE" in text and "ARC" in text


def test_deformed_rim_places_teeth_on_the_cam(design, drive):
    geo = derive(design.gear, [design.mesh.planar()])
    rim = drive.deformed
    assert len(rim.solids()) == design.gear.z1
    # the tooth on the major axis: its tip reaches ra1 + w0 straight up
    top = max(rim.solids(), key=lambda s: s.bounding_box().max.Y)
    assert top.bounding_box().max.Y == pytest.approx(geo.ra1[0] + geo.w0[0], abs=1e-6)


def test_unbuildable_designs_fail_before_cad(design):
    seed_optimum = design.with_mesh(Mesh(3.785, 3.705, 1.725, 1.725, 0.89, 0.6725))
    with pytest.raises(DesignError, match="pointed|fused"):
        Flexspline(seed_optimum)
    bad = Design("bad", design.gear, design.mesh, extra={"cad": {"face_width": -1}})
    with pytest.raises(DesignError, match=r"cad\.face_width = -1"):
        CircularSpline(bad)


FREECAD_SCRIPT = """
import json, sys, Part
out = {}
for path in sys.argv[-1].split(","):
    shape = Part.Shape()
    shape.read(path)
    out[path] = {"valid": shape.isValid(), "volume": shape.Volume, "solids": len(shape.Solids)}
print("RESULT" + json.dumps(out))
"""


def test_freecad_opens_every_step_as_valid_solids(drive, exported, tmp_path, freecadcmd):
    script = tmp_path / "check.py"
    names = ["flexspline", "circular_spline", "wave_generator", "assembly"]
    paths = ",".join(str(exported / f"{n}.step") for n in names)
    script.write_text(FREECAD_SCRIPT.replace("sys.argv[-1]", repr(paths)))
    out = subprocess.run([freecadcmd, str(script)], capture_output=True, text=True, timeout=600)
    line = next(l for l in out.stdout.splitlines() if l.startswith("RESULT"))
    import json

    result = json.loads(line[len("RESULT"):])
    volumes = {"flexspline": drive.flexspline.volume, "circular_spline": drive.circular_spline.volume,
               "wave_generator": drive.wave_generator.volume, "assembly": drive.assembly.volume}  # fmt: skip
    for name in names:
        info = result[str(exported / f"{name}.step")]
        assert info["valid"], name
        assert info["volume"] == pytest.approx(volumes[name], rel=1e-6), name
    assert result[str(exported / "flexspline.step")]["solids"] == 1


@pytest.mark.slow
def test_random_designs_build_valid_solids_or_fail_clearly():
    """Eight drives drawn over z1 = 60..300 and m = 0.2..1, each with a feasible design: a valid solid or a
    one-line DesignError for every part."""
    rng = np.random.default_rng(11)
    low = np.array([2.0, 2.0, 1.2, 1.2, 0.7, 0.1])
    high = np.array([3.0, 3.0, 2.2, 2.2, 1.3, 0.9])
    built = valid = 0
    for _ in range(40):  # a fixed sequence of draws; drives without a feasible design in 300 are passed over
        z1 = int(rng.integers(60, 301))
        m = float(rng.choice([0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0]))
        Db = round(m * z1, 3)
        gear = Gear(z1, z1 + 2, m, 20.0, Db, round(0.005 * Db + 0.05, 3), round(0.025 * Db, 3))
        X = low + (high - low) * rng.random((300, 6))
        ev = evaluate(gear, X, theta_step_deg=0.25, keep_curves=False)
        pick = np.flatnonzero(ev.feasible)
        if not pick.size:
            continue
        design = Design(f"z{z1}m{m}", gear, Mesh.from_vector(X[pick[0]]))
        for cls in (Flexspline, CircularSpline, WaveGenerator):
            try:
                part = cls(design)
            except DesignError as err:
                assert str(err) and "\n" not in str(err)
                continue
            assert part.is_valid, (design, cls.__name__)
            valid += 1
        built += 1
        if built == 8:
            break
    assert built == 8 and valid >= 12


@pytest.mark.parametrize("entry, part", [("flexspline", "flexspline"), ("circular_spline", "circular_spline"),
                                         ("wave_generator", "wave_generator"), ("deformed_rim", "deformed")])  # fmt: skip
def test_every_cadquery_entry_gives_the_same_solid(design, drive, entry, part):
    import cadquery as cq

    from hdcad.cad import cq as hd_cq

    wp = getattr(hd_cq, entry)(design)
    assert isinstance(wp, cq.Workplane)
    shape = wp.val()
    assert shape.isValid()
    assert shape.Volume() == pytest.approx(getattr(drive, part).volume, rel=1e-5)  # a compound sums less exactly
    if entry in ("circular_spline", "wave_generator"):  # prisms of the face width (the cam's is the same)
        assert wp.faces(">Z").val().Center().z == pytest.approx(cad_sizes(design).face_width)


def _outline_distance(outline, points):
    """Distance (mm) of points (n, 2) to the analytic tooth ring: each point folded into the sector of its tooth."""
    from hdcad.model.outline import Arc, rotate

    pitch = 2 * math.pi / outline.teeth
    beta = np.arctan2(points[:, 0], points[:, 1])
    folded = np.array([rotate(p, -k * pitch) for p, k in zip(points, np.round(beta / pitch))])
    best = np.full(len(points), np.inf)
    for seg in outline.segments:
        if isinstance(seg, Arc):
            rel = folded - (seg.cx, seg.cy)
            ang = np.arctan2(rel[:, 0], rel[:, 1])
            lo, hi = sorted((seg.beta0, seg.beta1))
            on = (ang >= lo - 1e-9) & (ang <= hi + 1e-9)
            d = np.where(on, np.abs(np.hypot(rel[:, 0], rel[:, 1]) - seg.radius), np.inf)
        else:
            r = np.hypot(folded[:, 0], folded[:, 1])
            lo, hi = sorted((seg.r0, seg.r1))
            side = np.sign(folded[:, 0]) == seg.side
            d = np.where(side & (r >= lo - 1e-7) & (r <= hi + 1e-7), seg.distance(folded), np.inf)
        best = np.minimum(best, d)
    return best


def test_dxf_profiles_read_back_on_the_analytic_outlines(design, drive, exported):
    """ezdxf reads both profiles; every point of every entity lies on the exact outline within 0.1 um."""
    import ezdxf

    for name, outline in (("flexspline", drive.flexspline.outline), ("circular_spline", drive.circular_spline.outline)):
        doc = ezdxf.readfile(exported / f"{name}_profile.dxf")
        assert doc.units == ezdxf.units.MM
        entities = list(doc.modelspace())
        splines = [e for e in entities if e.dxftype() == "SPLINE"]
        arcs = [e for e in entities if e.dxftype() == "ARC"]
        flanks = sum(1 for seg in outline.segments if not hasattr(seg, "radius"))
        assert len(splines) == flanks * outline.teeth
        assert len(arcs) + len([e for e in entities if e.dxftype() == "LINE"]) >= (len(outline.segments) - flanks) * outline.teeth
        points = []
        for e in splines[:: max(1, len(splines) // 40)]:
            points += [tuple(v)[:2] for v in e.construction_tool().points(np.linspace(0.0, e.construction_tool().max_t, 25))]
        for e in arcs[:: max(1, len(arcs) // 40)]:  # counter-clockwise from the start angle to the end angle
            sweep = (e.dxf.end_angle - e.dxf.start_angle) % 360.0
            angles = e.dxf.start_angle + np.linspace(0.0, sweep, 9)
            points += [tuple(v)[:2] for v in e.construction_tool().vertices(angles)]
        distance = _outline_distance(outline, np.array(points))
        assert np.isfinite(distance).all() and distance.max() < 1e-4, name


def test_an_export_whose_writer_fails_leaves_no_files(drive, tmp_path, monkeypatch):
    from hdcad.cad import build as build_module
    from hdcad.model import DesignError as Error

    def broken(part, path):
        path.write_text("half a file")
        raise Error(f"{path.name}: the DXF writer failed")

    monkeypatch.setattr(build_module, "_write_dxf", broken)
    out = tmp_path / "cad"
    with pytest.raises(Error, match="DXF writer failed"):
        export_set(drive, out, ("step", "stl", "dxf"))
    assert not out.exists() and list(tmp_path.iterdir()) == []  # nothing, not even the staging folder


def test_parts_work_in_builder_and_algebra_mode(design):
    from build123d import BuildPart, Pos

    cam = WaveGenerator(design)
    with BuildPart() as bp:
        WaveGenerator(design)
    assert bp.part.volume == pytest.approx(cam.volume, rel=1e-9)
    pair = cam + Pos(100, 0, 0) * WaveGenerator(design)  # algebra mode
    assert pair.volume == pytest.approx(2 * cam.volume, rel=1e-9)
    assert cam.a > cam.b and cam.label == "wave_generator"


def test_wave_generator_with_bearing_rings(design):
    geo = derive(design.gear, [design.mesh.planar()])
    with_bearing = Design(design.name, design.gear, design.mesh, extra={"cad": {"bearing": True}})
    wg = WaveGenerator(with_bearing)
    solids = wg.solids()
    assert len(solids) == 3 and all(s.is_valid for s in solids)
    box = wg.bounding_box()
    Sb = design.gear.bearing_thickness
    # the outer ring carries the flexspline bore: a + Sb on the major axis, b + Sb on the minor
    assert box.max.Y == pytest.approx(geo.a[0] + Sb, abs=1e-6)
    assert box.max.X == pytest.approx(geo.b[0] + Sb, abs=1e-6)
    cam_only = WaveGenerator(design)
    assert solids[0].volume == pytest.approx(cam_only.volume, rel=1e-9) or any(
        s.volume == pytest.approx(cam_only.volume, rel=1e-9) for s in solids
    )
