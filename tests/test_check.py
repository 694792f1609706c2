"""The mesh interference check against the analytic clearance g(theta) (MODEL.md 4)."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, planar, package

package("build123d")

from hdcad.cad.check import AGREEMENT_UM, ToothPair, check, ring_check  # noqa: E402
from hdcad import Drive  # noqa: E402
from hdcad.model import Mesh, evaluate, load_design  # noqa: E402

FEASIBLE = Mesh(2.4272, 2.44, 2.2, 1.6597, 0.9858, 0.799)
#: The feasible design with 0.05 less radial deformation: its tips collide near the exit.
INTERFERING = Mesh(2.4272, 2.44, 2.2, 1.6597, 0.9358, 0.799)


@pytest.fixture(scope="module")
def base():
    """The template judged in its design section (the face's sections: tests/test_face_solids.py)."""
    return planar(load_design(ROOT / "templates" / "xb60-initial.toml"))


@pytest.fixture(scope="module")
def feasible(base):
    return base.with_mesh(FEASIBLE)


@pytest.fixture(scope="module")
def interfering(base):
    return base.with_mesh(INTERFERING)


@pytest.fixture(scope="module")
def feasible_result(feasible):
    return check(feasible, ring_angles_deg=[0.0, 1.2])


def test_mesh_clearance_agrees_with_the_analytic_one_on_a_lobe(feasible, feasible_result):
    r = feasible_result
    z1 = feasible.gear.z1
    # every FS tooth of one lobe (cam angle 0..90 deg) at wave-generator angle 0
    assert len(r.theta_deg) == len([t for t in np.degrees(Drive(feasible).kinematics.tooth_cam_angles()) if 0 <= t <= 90])
    assert r.theta_deg[0] == 0.0 and r.theta_deg[-1] > 85.0
    assert r.passed and r.max_abs_diff_um <= AGREEMENT_UM
    close = r.analytic_um < 50
    assert close.sum() > 15
    np.testing.assert_allclose(r.mesh_um[close], r.analytic_um[close], atol=AGREEMENT_UM)
    assert not r.overlapping
    # contact count over the whole ring at wave-generator angle 0
    ring = r.rings[0]
    assert len(ring.clearance_um) == z1
    assert r.teeth_in_contact == int(np.sum(ring.clearance_um <= feasible.criteria.Jm_um)) > 0
    assert r.contact_ratio == pytest.approx(r.teeth_in_contact / z1)
    # the design's own minimum clearance (about 2.5 um) is seen on the solids
    ev = evaluate(feasible.gear, FEASIBLE.planar(), feasible.criteria)
    assert min(ring.clearance_um.min(), r.rings[1].clearance_um.min()) >= ev.g_min[0] * 1e3 - AGREEMENT_UM


def _outline_chords(mesh) -> tuple[np.ndarray, np.ndarray]:
    """The side walls' edges on a prism mesh's top face: their end points (n, 2, 2) and mid-points (n, 2)."""
    top = mesh.vertices[:, 2].max()
    walls = mesh.faces[np.abs(mesh.face_normals[:, 2]) < 0.5]
    edges = np.unique(np.sort(np.concatenate([walls[:, [0, 1]], walls[:, [1, 2]], walls[:, [2, 0]]]), axis=1), axis=0)
    v = mesh.vertices
    edges = edges[np.isclose(v[edges[:, 0], 2], top) & np.isclose(v[edges[:, 1], 2], top)]
    ends = v[edges][:, :, :2]
    return ends, ends.mean(axis=1)


@pytest.mark.parametrize("deflection_mm", [1e-4, 2e-5])
def test_the_tessellated_teeth_lie_within_the_deflection_of_the_exact_outlines(feasible, deflection_mm):
    """The check's meshes (the clearance's 0.1 um, the angular backlash's 0.02 um) against the exact outlines of
    MODEL.md 2: every chord of the teeth, from root to tip, sags from the exact curve by less than the deflection
    (OCCT's deflection is relative to each edge's size; the teeth's edges are short enough), and the vertices lie
    on the solids' flank splines, within 0.05 um of the exact curve."""
    drive = Drive(feasible)
    pair = ToothPair(feasible, deflection_mm)
    g = drive.geometry
    for mesh, outline, teeth in ((pair.tooth, drive.flexspline_outline, lambda r: r > g.rf1 - 1e-4),
                                 (pair.sector, drive.circular_spline_outline, lambda r: r < g.rf2 + 1e-4)):  # fmt: skip
        ends, mids = _outline_chords(mesh)
        on_teeth = teeth(np.hypot(*mids.T))
        assert on_teeth.sum() > 100
        assert outline.distance(mids[on_teeth]).max() < deflection_mm
        assert outline.distance(ends[on_teeth].reshape(-1, 2)).max() < 5e-5


def test_ring_placement_equals_the_kinematic_placement(feasible):
    # a tooth of the whole ring (its place from the deformed rim) and the same
    # cam angle placed by the kinematics of MODEL.md 3 give the same clearance
    pair = ToothPair(feasible)
    ring = ring_check(pair, 0.6)
    for k in (1, 5, 9, 140):
        value, _ = pair.at_theta(math.radians(ring.cam_angle_deg[k]))
        assert value * 1e3 == pytest.approx(ring.clearance_um[k], abs=1e-6)


def test_deliberate_interference_is_reported_as_overlap(interfering):
    ev = evaluate(interfering.gear, INTERFERING.planar(), interfering.criteria)
    worst = math.degrees(ev.theta_g_min[0])
    assert ev.g_min[0] < -5e-3  # about -10 um
    thetas = [10.0, worst - 1.0, worst, worst + 0.5]
    r = check(interfering, thetas, ring_angles_deg=[0.0])
    assert r.passed, (r.analytic_um, r.mesh_um)
    negative = r.analytic_um < 0
    assert negative.sum() >= 2
    assert np.all(r.mesh_um[negative] < 0)  # overlap where the analytic clearance is negative
    assert r.mesh_um[2] == pytest.approx(ev.g_min[0] * 1e3, abs=AGREEMENT_UM)
    # the whole ring lists the overlapping pairs (both lobes, symmetric teeth)
    assert r.overlapping
    pairs = r.rings[0].overlapping
    assert len(pairs) >= 2
    for fs, _ in pairs:
        assert r.rings[0].clearance_um[fs] < 0


def test_coarse_tessellation_fails_the_comparison(feasible):
    r = check(feasible, [0.0, 5.0, 10.0, 15.0, 20.0], deflection_mm=5e-3, ring_angles_deg=[0.0])
    assert not r.passed
    assert r.max_abs_diff_um > AGREEMENT_UM


def hdcad(*args):
    return subprocess.run([sys.executable, "-m", "hdcad.cli", *map(str, args)], capture_output=True, text=True)


def test_check_command_json_plot_and_exit_status(base, tmp_path):
    design_file = tmp_path / "bad.toml"
    from hdcad.model.design import write_design

    write_design(base.with_mesh(INTERFERING), design_file)
    png = tmp_path / "check.png"
    out = hdcad("check", design_file, "--thetas", "10,57.5", "--json", "--plot", png)
    assert out.returncode == 1, out.stderr  # the whole-ring check finds overlapping solids
    data = json.loads(out.stdout)
    assert set(data) == {"points", "max_abs_diff_um", "passed", "teeth_in_contact", "contact_ratio", "deflection_um",
                         "discretisation", "backlash_points", "backlash_max_abs_diff_um", "backlash_passed",
                         "angular_backlash", "sections"}  # fmt: skip
    assert data["sections"] == []  # the design section alone
    # the teeth overlap at rest: no angular backlash, on the model or the solids
    assert data["angular_backlash"]["model_largest_arcsec"] is None and not data["angular_backlash"]["passed"]
    assert [p["theta_deg"] for p in data["points"]] == [10.0, 57.5]
    assert set(data["points"][0]) == {"theta_deg", "analytic_um", "mesh_um"}
    assert data["points"][1]["mesh_um"] < 0 and data["passed"] is True
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize(
    "args, key",
    [
        (["--thetas", "10,abc"], "--thetas"),
        (["--thetas", "95"], "--thetas"),
        (["--wg-angle", "nan"], "--wg-angle"),
        (["--deflection", "0"], "--deflection"),
    ],
)
def test_check_bad_input(args, key, tmp_path):
    png = tmp_path / "x.png"
    out = hdcad("check", ROOT / "templates" / "xb60-initial.toml", *args, "--plot", png)
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1 and key in out.stderr
    assert not png.exists()


def test_check_of_an_unbuildable_design_is_one_line(tmp_path):
    png = tmp_path / "x.png"
    out = hdcad("check", ROOT / "templates" / "xb60-initial.toml", "--plot", png)
    assert out.returncode == 2
    assert "fused" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not png.exists()


def test_the_check_at_another_wave_generator_angle_without_the_angular_check(feasible, tmp_path):
    """--wg-angle moves the teeth to their cam angles there (the kinematics), where mesh and model still agree;
    --no-angular leaves the angular backlash out; --deflection sets the tessellation."""
    from hdcad.model.design import write_design
    from hdcad.model.meshing import curves

    path = tmp_path / "feasible.toml"
    write_design(feasible, path)
    out = hdcad("check", path, "--wg-angle", 1.2, "--no-angular", "--deflection", 0.12, "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["angular_backlash"] is None and data["passed"] and data["backlash_passed"]
    drive = Drive(feasible)
    cam = np.degrees(drive.kinematics.tooth_cam_angles(math.radians(1.2)))
    thetas = np.array([p["theta_deg"] for p in data["points"]])
    # each checked tooth sits at its own cam angle at the wave generator's 1.2 deg, none at the default's
    assert np.min(np.abs(thetas[:, None] - cam[None, :]), axis=1).max() < 1e-9
    at_zero = np.degrees(drive.kinematics.tooth_cam_angles(0.0))
    assert np.min(np.abs(thetas[:, None] - at_zero[None, :]), axis=1).min() > 0.1
    _, g = curves(drive.gear, feasible.mesh.planar(), np.radians(thetas))
    assert [p["analytic_um"] for p in data["points"]] == pytest.approx(g[0] * 1e3, abs=1e-6)
    assert data["deflection_um"] == pytest.approx(0.12) and "linear deflection 0.12 um" in data["discretisation"]
