"""The 3D cup on the rigid bearing: its mesh, its bearing surface against MODEL.md, the free cylinder
against ring theory, and the command."""

import json
import math
import subprocess
import sys
import time
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import ROOT, tool, package

package("gmsh")

from hdcad import Drive  # noqa: E402
from hdcad.fem import cup  # noqa: E402
from hdcad.model import Mesh, load_design  # noqa: E402
from hdcad.model.design import write_design  # noqa: E402

needs_ccx = pytest.mark.usefixtures("ccx")
#: The coarse element size of these tests (mm along the cup).
COARSE = 2.0
#: Calculix C3D20 edges: corner pairs of the midside nodes 8..19.
EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]


@pytest.fixture(scope="module")
def design():
    return load_design(ROOT / "templates" / "xb60-initial.toml")


def _hdcad(*args):
    return subprocess.run([sys.executable, "-m", "hdcad.cli", *map(str, args)], capture_output=True, text=True)


def test_cup_mesh_is_calculix_c3d20_with_positive_volume(design):
    """Every midside node sits on its own edge in CalculiX's order (on the arc, so within the edge's
    sagitta of the chord's midpoint and nearer it than any other edge's), and every element has a
    positive volume: a wrong node map gives a mesh CalculiX solves wrongly without a word."""
    p = cup._profile(Drive(design), False)
    nodes, hexes, in_sleeve = cup._mesh(p, COARSE, 8)
    corners = nodes[hexes[:, :8]]
    mids = np.stack([(corners[:, a] + corners[:, b]) / 2 for a, b in EDGES], axis=1)  # (n, 12, 3)
    actual = nodes[hexes[:, 8:]]
    own = np.linalg.norm(actual - mids, axis=2)
    sagitta = 31.0 * (1 - math.cos(math.radians(90 / 8) / 2)) + 1e-9
    assert own.max() < sagitta
    others = np.linalg.norm(actual[:, :, None, :] - mids[:, None, :, :], axis=3)
    others[:, np.arange(12), np.arange(12)] = np.inf
    assert (own < others.min(axis=2)).all()
    c = corners
    volume = np.einsum("ij,ij->i", np.cross(c[:, 1] - c[:, 0], c[:, 3] - c[:, 0]), c[:, 4] - c[:, 0])
    assert (volume > 0).all()
    # the sleeve is apart: it shares no node with the cup
    assert not set(hexes[in_sleeve].ravel()) & set(hexes[~in_sleeve].ravel())
    assert in_sleeve.any() and (~in_sleeve).any()


def test_bearing_surface_is_the_deformed_bore_of_model_md(design):
    """The rigid bearing's outer surface: Db/2 + w0 on the major axis, b + Sb on the minor one, and the
    bore's undeformed length pi Db all round (the neutral curve is inextensible, MODEL.md 3)."""
    drive = Drive(design)
    Db, Sb = design.gear.bore_diameter, design.gear.bearing_thickness
    ends = cup.bearing_radius(drive, np.array([0.0, math.pi / 2, math.pi, -math.pi / 2]))
    w0, b = drive.geometry.w0, drive.geometry.b
    assert ends == pytest.approx([Db / 2 + w0, b + Sb, Db / 2 + w0, b + Sb], abs=1e-6)
    beta = np.linspace(0.0, 2 * math.pi, 400_001)
    radius = cup.bearing_radius(drive, beta)
    length = np.hypot(np.diff(radius * np.sin(beta)), np.diff(radius * np.cos(beta))).sum()
    assert length == pytest.approx(math.pi * Db, abs=1e-5)


def test_bearing_edges_are_rounded_to_the_corner_radius():
    e = 0.5
    z = np.array([0.0, e / 2, e, 5.0, 10.0 - e, 10.0 - e / 2, 10.0])
    drop = cup.edge_drop(z, 10.0, e, True)
    assert drop[[2, 3, 4]] == pytest.approx(0.0, abs=1e-15)
    assert drop[[0, 6]] == pytest.approx(e)
    assert drop[[1, 5]] == pytest.approx(e - math.sqrt(e * e - e * e / 4))
    assert cup.edge_drop(np.array([0.0]), 10.0, e, False)[0] == 0.0  # a symmetry plane, not an edge


def _figures(c: dict) -> SimpleNamespace:
    """A cup summary's figures under CupResult's names."""
    halves = c["contact_beta_deg"]
    return SimpleNamespace(major_radial_mm=c["major_axis_radial_mm"], w0_mm=c["w0_mm"], mid_hoop_mpa=c["open_end_hoop_mpa"],
                           ring_theory_mpa=c["ring_theory_mpa"], max_von_mises_mpa=c["max_von_mises_mpa"],
                           contact_beta_deg=(halves["open_half"], halves["inner_half"]),
                           mesh_size_mm=c["mesh_size_mm"], elements=c["elements"])  # fmt: skip


def _designs(design, folder):
    """Design files of the seed's w0 and of 1.25 times it."""
    x = design.mesh.planar()
    x[4] *= 1.25
    write_design(design, folder / "w.toml")
    write_design(design.with_mesh(Mesh.from_vector(x)), folder / "w125.toml")
    return folder / "w.toml", folder / "w125.toml"


@pytest.fixture(scope="module")
def cylinder_study(design, tmp_path_factory):
    """`hdcad fem --cup --free-cylinder` at the coarse size on the seed's design; the summary and the files of the
    seed's w0 and of 1.25 times it."""
    return _cylinder_run(design, tmp_path_factory.mktemp("cylinder"))


def _cylinder_run(design, tmp, *options):
    tool("ccx")
    w, w125 = _designs(design, tmp)
    out = _hdcad("fem", w, "--cup", "--free-cylinder", "--mesh-size", COARSE, *options, "-o", tmp / "w")
    assert out.returncode == 0, out.stderr
    assert "free cylinder" in out.stdout and str(tmp / "w") in out.stdout
    summary = json.loads((tmp / "w" / "summary.json").read_text())
    assert summary["cup"]["free_cylinder"] is True and summary["cup"]["mesh_size_mm"] == COARSE
    return summary, w125


@pytest.fixture(scope="module")
def cylinders(cylinder_study, tmp_path_factory):
    """The free cylinder at the seed's w0 (by the command) and at 1.25 times it (by the study)."""
    summary, w125 = cylinder_study
    study = cup.CupStudy(load_design(w125), COARSE, free_cylinder=True)
    return [_figures(summary["cup"]), study.run_staged(tmp_path_factory.mktemp("w125") / "fem")]


@pytest.mark.slow
@needs_ccx
def test_the_free_cylinders_convergence_closes_on_ring_theory(design, tmp_path):
    """--convergence under --cup (make validate: the half size takes most of a minute): the cylinder at twice and
    half the size, coarse first, the middle one the run itself; the open end's hoop stress closes on ring theory
    as the elements shrink, to within 0.5 % at the run's size."""
    summary, _ = _cylinder_run(design, tmp_path, "--convergence")
    rows = [_figures(c) for c in summary["convergence"]]
    assert [r.mesh_size_mm for r in rows] == [2 * COARSE, COARSE, COARSE / 2]
    assert rows[1].max_von_mises_mpa == summary["cup"]["max_von_mises_mpa"]
    assert rows[0].elements < rows[1].elements < rows[2].elements
    errors = [abs(r.mid_hoop_mpa / r.ring_theory_mpa - 1) for r in rows]
    assert errors[0] > errors[1] >= errors[2] and errors[1] < 0.005, errors


@needs_ccx
def test_the_comparison_under_cup_is_the_same_model_on_the_other_design(design, tmp_path):
    """--compare under --cup (4 mm elements): the other design's cup through the same model, as the other design
    run alone gives it; its w0 is 1.25 times ours and so is ring theory's stress. The cup's largest stress, at the
    bearing's edge where the coning adds to the ring's bending, grows less than w0."""
    w, w125 = _designs(design, tmp_path)
    out = _hdcad("fem", w, "--cup", "--mesh-size", 4, "--compare", w125, "-o", tmp_path / "fem")
    alone = _hdcad("fem", w125, "--cup", "--mesh-size", 4, "-o", tmp_path / "alone")
    assert out.returncode == 0 and alone.returncode == 0, out.stderr + alone.stderr
    summary = json.loads((tmp_path / "fem" / "summary.json").read_text())
    ours, compare = summary["cup"], summary["compare"]
    theirs = json.loads((tmp_path / "alone" / "summary.json").read_text())["cup"]
    assert compare["design"] == "w125" and compare["free_cylinder"] is False and compare["mesh_size_mm"] == 4
    assert compare["max_von_mises_mpa"] == pytest.approx(theirs["max_von_mises_mpa"], rel=1e-9)
    assert compare["w0_mm"] == pytest.approx(1.25 * ours["w0_mm"])
    assert 1 / compare["ring_theory_ratio"] == pytest.approx(1.25, rel=0.05)
    assert compare["ratio"] == pytest.approx(ours["max_von_mises_mpa"] / theirs["max_von_mises_mpa"], rel=1e-9)
    assert compare["ring_theory_ratio"] < compare["ratio"] < 1.0


@needs_ccx
def test_free_cylinder_is_the_ring_of_ring_theory(cylinders):
    """Away from its ends a free cylinder on the cam bends as MODEL.md's ring: the bore follows the
    bearing to w0 on the major axis, and the outer fibre's hoop stress is the ring theory's within a
    few per cent (41.4 MPa for the seed's design; +0.3 % at the default 2 mm elements)."""
    for r in cylinders:
        assert r.major_radial_mm[0] == pytest.approx(r.w0_mm, abs=0.5e-3)
        assert r.mid_hoop_mpa == pytest.approx(r.ring_theory_mpa, rel=0.03)
        start, end = r.contact_beta_deg[0]  # the half at the middle: pressed on over an arc, off at the minor axis
        assert end - start > 15.0 and end < 85.0


@needs_ccx
def test_larger_w0_gives_a_larger_stress_in_proportion(cylinders):
    small, large = cylinders
    assert large.w0_mm == pytest.approx(1.25 * small.w0_mm)
    assert large.max_von_mises_mpa > small.max_von_mises_mpa
    assert large.mid_hoop_mpa / small.mid_hoop_mpa == pytest.approx(large.ring_theory_mpa / small.ring_theory_mpa, rel=0.02)


@pytest.fixture(scope="module")
def cup_run(design, tmp_path_factory):
    """hdcad fem --cup --json at the coarse size: the JSON line, the summary, the folder."""
    tool("ccx")
    tmp = tmp_path_factory.mktemp("cup")
    path = tmp / "initial.toml"
    write_design(design, path)
    began = time.perf_counter()
    out = _hdcad("fem", path, "--cup", "--mesh-size", COARSE, "--json", "-o", tmp / "fem")
    elapsed = time.perf_counter() - began
    assert out.returncode == 0, out.stderr
    line = json.loads(out.stdout)
    assert 0 < line["seconds"] < elapsed  # the solve's own time, within the command's
    return line, json.loads((tmp / "fem" / "summary.json").read_text()), tmp / "fem"


@needs_ccx
def test_cup_command_prints_the_issue_keys_and_writes_deck_and_results(cup_run):
    line, summary, folder = cup_run
    assert set(line) == {"max_von_mises_mpa", "location", "ring_theory_mpa", "torsional_stiffness_nm_per_rad",
                         "teeth_in_contact", "elements", "seconds"}  # fmt: skip
    assert line["torsional_stiffness_nm_per_rad"] is None and line["teeth_in_contact"] is None
    assert summary["cup"]["max_von_mises_mpa"] == line["max_von_mises_mpa"]
    assert "C3D20R" in summary["model"]
    deck = (folder / "cup.inp").read_text()
    assert "*CONTACT PAIR" in deck and "TYPE=C3D20R" in deck
    assert (folder / "cup.frd").stat().st_size > 0
    assert not [p for p in folder.parent.iterdir() if p.name.startswith(".fem.")]  # no stage left behind


@needs_ccx
def test_cup_cones_over_the_bearings_inner_edge(cup_run):
    """The cup's wall holds the rim back towards the diaphragm, so the rim bears on the bearing's inner
    edge and the open end flares past w0; the largest stress sits on the rim there, above ring theory."""
    c = cup_run[1]["cup"]
    end, edge = c["major_axis_radial_mm"]
    assert end > c["w0_mm"] > edge
    assert c["location"] == "rim"
    r, z = c["location_rz_mm"]
    sizes_face = 10.0  # the XB60's default face width, Db / 6
    assert sizes_face - 2 * c["bearing_edge_radius_mm"] <= z <= sizes_face
    assert abs(c["location_beta_deg"]) < 10.0
    assert c["max_von_mises_mpa"] > 2 * c["ring_theory_mpa"]


@needs_ccx
def test_cup_wall_deforms_as_an_inextensional_shell(cup_run):
    """Between the bearing and the diaphragm the wall ovalizes without stretching its mid-surface, which
    ties the axial warping of its end to the slope of its ovalization: u = -R A'/4 (within 10 %)."""
    c = cup_run[1]["cup"]
    assert c["diaphragm_warp_mm"] > 0.01  # tens of micrometres: the wall's end goes towards the open end on the major axis
    assert c["diaphragm_warp_mm"] == pytest.approx(c["inextensional_warp_mm"], rel=0.10)


@pytest.mark.parametrize("args, key", [
    (["--cup", "--torque", "10"], "--torque = 10"),
    (["--cup", "--smooth"], "--smooth"),
    (["--free-cylinder"], "--free-cylinder"),
    (["--mesh-size", "2"], "--mesh-size = 2"),
    (["--cup", "--mesh-size", "5"], "--mesh-size = 5"),
])  # fmt: skip
def test_cup_bad_input_is_one_line_exit_2_and_writes_nothing(args, key, design, tmp_path):
    path = tmp_path / "d.toml"
    write_design(design, path)
    out = _hdcad("fem", path, *args, "-o", tmp_path / "out")
    assert out.returncode == 2
    assert key in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


@needs_ccx
def test_report_shows_the_cup(cup_run, tmp_path):
    summary = cup_run[2] / "summary.json"
    page = tmp_path / "report.html"
    out = _hdcad("report", ROOT / "templates" / "xb60-initial.toml", "--fem", summary, "--no-solids", "--no-check",
                 "-o", page)  # fmt: skip
    assert out.returncode == 0, out.stderr
    html = page.read_text()
    assert "The 3D cup on the rigid bearing" in html
    assert f"{cup_run[0]['max_von_mises_mpa']:.1f} MPa" in html


@needs_ccx
def test_cup_gives_the_coning_at_every_section_beside_the_linear_law(cup_run):
    """The bore's radial displacement on the major axis at the face's sections (MODEL.md 10), its ratio to the
    linear law w0 l(u)/l_d, both read from the same profile the summary carries."""
    c = cup_run[1]["cup"]
    rows = c["sections"]
    assert [row["u"] for row in rows] == [0.0, 0.25, 0.5, 0.75, 1.0]
    z, radial = np.array(c["bore_profile_mm"]).T
    assert z[0] == 0.0 and z[-1] == pytest.approx(10.0) and np.all(np.diff(z) > 0)
    lo, ld = 42.0 - 1.2, 42.0 - 1.2 - 5.0
    for row in rows:
        assert row["z_mm"] == pytest.approx(10.0 * row["u"])
        assert row["fe_radial_mm"] == pytest.approx(np.interp(row["z_mm"], z, radial), abs=1e-12)
        assert row["linear_mm"] == pytest.approx(c["w0_mm"] * (lo - 10.0 * row["u"]) / ld, rel=1e-12)
        assert row["ratio"] == pytest.approx(row["fe_radial_mm"] / row["linear_mm"], rel=1e-12)
    assert rows[0]["fe_radial_mm"] == pytest.approx(c["major_axis_radial_mm"][0], abs=1e-12)
    assert rows[0]["fe_radial_mm"] > rows[-1]["fe_radial_mm"]  # it cones: more deformation at the open end


@pytest.fixture(scope="module")
def fe_law(design, cup_run, tmp_path_factory):
    """A design file of law "fe" and an empty cache folder."""
    tool("ccx")
    tmp = tmp_path_factory.mktemp("fe-law")
    path = tmp / "initial-fe.toml"
    path.write_text((ROOT / "templates" / "xb60-initial.toml").read_text().replace('law = "linear"', 'law = "fe"'))
    return path, tmp / "cache"


@pytest.mark.slow
@needs_ccx
def test_law_fe_solves_the_cup_once_caches_it_and_says_so(fe_law, cup_run):
    import os

    path, cache = fe_law
    env = dict(os.environ, HDCAD_CACHE=str(cache))
    runs = [subprocess.run([sys.executable, "-m", "hdcad.cli", "analyze", str(path), "--json"], capture_output=True,
                           text=True, env=env) for _ in range(2)]  # fmt: skip
    assert all(r.returncode == 0 for r in runs), runs[0].stderr
    assert "solved in" in runs[0].stderr and "cached in" in runs[0].stderr
    assert "from the cache" in runs[1].stderr and "solving" not in runs[1].stderr
    assert len(list((cache / "coning").glob("*.json"))) == 1
    first, second = (json.loads(r.stdout) for r in runs)
    assert first["sections"] == second["sections"]
    # s(u): the cup's own profile of `hdcad fem --cup` (the same cup, the same mesh), relative to the design section
    z, radial = np.array(cup_run[1]["cup"]["bore_profile_mm"]).T
    at = lambda u: np.interp(10.0 * u, z, radial)  # noqa: E731
    for row in first["sections"]:
        assert row["scale"] == pytest.approx(at(row["u"]) / at(0.5), rel=1e-9)
    assert first["coning"]["law"] == "fe"


def test_law_fe_without_calculix_exits_1_and_writes_nothing(tmp_path):
    import os
    import shutil

    path = tmp_path / "fe.toml"
    path.write_text((ROOT / "templates" / "xb60-initial.toml").read_text().replace('law = "linear"', 'law = "fe"'))
    bin_dir = tmp_path / "bin"  # this interpreter, and no ccx
    bin_dir.mkdir()
    env = dict(os.environ, HDCAD_CACHE=str(tmp_path / "cache"), PATH=str(bin_dir))
    out = tmp_path / "best.toml"
    run = subprocess.run([sys.executable, "-m", "hdcad.cli", "optimize", str(path), "-o", str(out)], capture_output=True,
                         text=True, env=env)  # fmt: skip
    assert run.returncode == 1, run.stderr
    lines = [line for line in run.stderr.strip().splitlines() if line.startswith("hdcad: error")]
    assert len(lines) == 1 and "ccx" in lines[0]
    assert not out.exists() and not (tmp_path / "cache").exists()
    assert shutil.which("ccx", path=str(bin_dir)) is None
