"""Teeth modified along the face in the solids and the mesh check at every section (MODEL.md 10)."""

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import ROOT, planar

from hdcad import Drive
from hdcad.cli import main
from hdcad.model import Mesh, load_design
from hdcad.model.analysis import analyze
from hdcad.model.design import write_design

TEMPLATE = ROOT / "templates" / "xb60-initial.toml"
#: The face optimum of the template (linear coning), its FS teeth 0.002 thinner so that it clears with a margin.
FACE = Mesh(2.0116, 2.0736, 2.0446, 1.56, 1.035, 0.9, -0.3133, -0.0762)
#: The section objective's optimum: straight teeth, feasible at the design section, interfering at the ends.
PLANAR_OPTIMUM = Mesh(2.5952, 2.5178, 1.9, 1.5030, 0.8924, 0.9)


@pytest.fixture(scope="module")
def drive():
    return Drive(load_design(TEMPLATE).with_mesh(FACE))


@pytest.fixture(scope="module")
def built(drive, tmp_path_factory):
    from hdcad.cad.build import build

    out = tmp_path_factory.mktemp("face") / "cad"
    return build(drive, out, ("step", "dxf")), out


def test_the_face_design_is_feasible_at_every_section(drive):
    report = drive.analysis
    assert report["feasible"] and all(row["feasible"] for row in report["sections"])
    assert min(row["g_min_um"] for row in report["sections"]) > 2.0


def test_modified_flanks_on_the_step_lie_on_every_sections_exact_outline(drive, built):
    """The flexspline's STEP read back, cut at the five sections and midway between them: every point of its lofted
    tooth faces within 0.1 um of that section's outline (MODEL.md 2 with x1(u)); a straight tooth would not be."""
    from build123d import import_step

    from hdcad.cad.build import measured_sections
    from hdcad.cad.parts import section_deviation

    made, out = built
    assert made.parts["flexspline"]["valid"]
    fs = import_step(out / "flexspline.step")
    sections = measured_sections(drive)
    assert sections == pytest.approx([0, 1 / 8, 1 / 4, 3 / 8, 1 / 2, 5 / 8, 3 / 4, 7 / 8, 1])
    deviation = section_deviation(fs, drive, sections)
    assert all(0.0 < d <= 1e-4 for d in deviation.values()), deviation
    assert made.section_deviation_um == pytest.approx({u: d * 1e3 for u, d in deviation.items()}, abs=1e-6)
    # the ends differ from the design section by far more than the tolerance: the measure can fail
    straight = drive.flexspline_section_outline(0.5)
    ends = section_deviation(fs, drive, [0.0])
    assert ends[0.0] <= 1e-4
    points = _dxf_points(out / "flexspline_profile.dxf", "OPEN_END")
    assert straight.distance(points).max() > 5e-3


def test_straight_teeth_give_the_extruded_solids(tmp_path):
    """tau = kappa = 0: the flexspline is today's extrusion, coning or not (its volume, its surfaces)."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_BSplineSurface

    from hdcad.cad.parts import Flexspline

    design = load_design(TEMPLATE).with_mesh(PLANAR_OPTIMUM)
    coned, flat = Flexspline(design), Flexspline(planar(design))
    assert coned.volume == pytest.approx(flat.volume, rel=1e-12)
    assert not any(BRepAdaptor_Surface(f.wrapped).GetType() == GeomAbs_BSplineSurface for f in coned.faces())


def _dxf_points(path, layer):
    import ezdxf

    doc = ezdxf.readfile(str(path))
    points = []
    for entity in doc.modelspace().query(f'*[layer=="{layer}"]'):
        if entity.dxftype() == "SPLINE":
            spline = entity.construction_tool()
            points += [tuple(p)[:2] for p in spline.points(np.linspace(0.0, spline.max_t, 40))]
        elif entity.dxftype() == "ARC":
            # DXF arcs run counter-clockwise from start to end angle, so an arc across 0 deg has end < start
            start, end = entity.dxf.start_angle, entity.dxf.end_angle
            end += 360.0 if end < start else 0.0
            points += [tuple(p)[:2] for p in entity.vertices(np.linspace(start, end, 9))]
    return np.array(points)


def test_the_dxf_carries_both_end_sections(drive, built):
    _, out = built
    path = out / "flexspline_profile.dxf"
    open_end, inner_end = _dxf_points(path, "OPEN_END"), _dxf_points(path, "INNER_END")
    assert len(open_end) > 1000 and len(inner_end) > 1000
    at_0, at_1 = drive.flexspline_section_outline(0.0), drive.flexspline_section_outline(1.0)
    assert at_0.distance(open_end).max() < 1e-4 and at_1.distance(inner_end).max() < 1e-4
    assert at_1.distance(open_end).max() > 5e-3  # the two layers are different outlines


def test_freecad_opens_the_modified_flexspline_as_a_valid_solid(built, freecadcmd, tmp_path):
    import subprocess

    _, out = built
    script = tmp_path / "check.py"
    script.write_text(
        "import Part\n"
        f"shape = Part.read({str(out / 'flexspline.step')!r})\n"
        "print('SOLIDS', len(shape.Solids), 'VALID', shape.isValid(), 'VOLUME', shape.Volume)\n"
    )
    run = subprocess.run([freecadcmd, str(script)], capture_output=True, text=True, timeout=600)
    line = next(line for line in run.stdout.splitlines() if line.startswith("SOLIDS"))
    _, solids, _, valid, _, volume = line.split()
    assert solids == "1" and valid == "True"
    assert float(volume) == pytest.approx(built[0].parts["flexspline"]["volume_mm3"], rel=1e-6)


@pytest.mark.parametrize("deflection_mm", [1e-4, 2e-5])
def test_the_checks_cuts_lie_within_the_deflection_of_each_sections_exact_outline(drive, deflection_mm):
    """The check's plane sections of the lofted tooth (the clearance's 0.1 um, the angular backlash's 0.02 um), at
    a model section and between two: each chord's vertices on the section's exact outline (MODEL.md 2 with x1(u))
    within 0.05 um, and no point of a chord further from it than the deflection; at the other end of the face the
    same cut is microns off, so the measure can fail."""
    from hdcad.cad.check import ToothPair

    pair = ToothPair(drive, deflection_mm)
    rf1 = drive.geometry.rf1
    along = np.linspace(0.0, 1.0, 11)[:, None]
    for u in (0.25, 0.6):
        cut = pair.section(u).tooth_outline
        on_teeth = (np.hypot(*cut.a.T) > rf1 - 1e-4) & (np.hypot(*cut.b.T) > rf1 - 1e-4)
        a, b = cut.a[on_teeth], cut.b[on_teeth]
        assert len(a) > 100
        exact = drive.flexspline_section_outline(u)
        assert exact.distance(np.vstack([a, b])).max() < 5e-5
        chords = (a[:, None] * (1 - along) + b[:, None] * along).reshape(-1, 2)
        assert exact.distance(chords).max() < deflection_mm
        assert drive.flexspline_section_outline(1.0 - u).distance(np.vstack([a, b])).max() > 1e-3


def test_the_mesh_check_agrees_with_every_sections_model(drive):
    """At each section the cut solids, the FS placed by that section's kinematics, give the section's g and c
    within 0.5 um; the whole ring clears at four wave-generator angles at every section."""
    from hdcad.cad.check import AGREEMENT_UM, check

    result = check(drive, angular=False)
    report = drive.analysis
    assert [s.u for s in result.sections] == [row["u"] for row in report["sections"]]
    for sec, row in zip(result.sections, report["sections"]):
        assert sec.max_abs_diff_um <= AGREEMENT_UM and sec.backlash_max_abs_diff_um <= AGREEMENT_UM, sec.u
        assert np.sum(sec.analytic_um < 50) >= 5  # teeth near contact were compared
        # the lobe's teeth sit at cam angles of the grid's neighbourhood: never below the section's minimum of g
        assert sec.mesh_um.min() >= row["g_min_um"] - AGREEMENT_UM
        assert not sec.overlapping and len(sec.rings) == 4
    assert not result.overlapping and result.passed


@pytest.mark.slow
def test_a_design_that_interferes_at_the_ends_is_rejected_there(tmp_path, capsys):
    """The section objective's optimum, straight and coned: `hdcad check` exits 1, the solids overlapping at both
    ends of the face and not at the design section, each where the model's g is negative."""
    path = tmp_path / "planar-optimum.toml"
    design = load_design(TEMPLATE).with_mesh(replace(PLANAR_OPTIMUM, x1=2.59))  # clear at the design section
    write_design(design, path)
    assert main(["check", str(path), "--no-angular", "--json"]) == 1
    import json

    data = json.loads(capsys.readouterr().out)
    by_u = {s["u"]: s for s in data["sections"]}
    report = analyze(design)
    for row in report["sections"]:
        assert by_u[row["u"]]["overlapping"] == (row["g_min_um"] < 0), row["u"]
    assert by_u[0.0]["overlapping"] and by_u[1.0]["overlapping"] and not by_u[0.5]["overlapping"]
    assert all(s["passed"] for s in data["sections"] if not s["overlapping"])
    assert math.isfinite(by_u[0.0]["smallest_clearance_um"]) and by_u[0.0]["smallest_clearance_um"] < -2.0
