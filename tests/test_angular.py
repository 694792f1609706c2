"""The no-load angular backlash (hdcad/MODEL.md 4): model against the brute force, against a known change,
and against the solids; the tip-normal backlash c by ray casting on the meshes."""

import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from bruteforce import Reference
from conftest import ROOT, package

from hdcad.model import Mesh, load_design
from hdcad.model.angular import ARCSEC, angular_backlash, pattern_pitch_deg

#: A feasible optimum of the ratio-50 benchmark drive (z1 100, module 0.5), a design of another size.
RATIO50 = Mesh(2.6654, 2.5770, 1.9, 1.2, 0.8768, 0.9)


@pytest.fixture(scope="module")
def optimum(template_optimum):
    return load_design(ROOT / "templates" / "xb60-initial.toml").with_mesh(load_design(template_optimum).mesh)


@pytest.fixture(scope="module")
def ratio50():
    return load_design(ROOT / "tests" / "benchmarks" / "ratio50.toml").with_mesh(RATIO50)


def _tooth_u(design, tooth, wg_deg):
    z1 = design.gear.z1
    u = 2 * math.pi * tooth / z1 - (1 + 2 / z1) * math.radians(wg_deg)
    return u - math.pi * math.floor(u / math.pi + 0.5)


def test_turns_equal_a_brute_force_on_the_dense_outlines(optimum):
    """At the model's turn the closing tooth touches (brute-force g within 0.01 um of 0), the brute force's own
    root lies within 0.05 arcsec of it, and the teeth nearest to contact at rest are still apart just before."""
    wg_deg = 0.3
    a = angular_backlash(optimum, [wg_deg])
    ref = Reference(optimum.gear, optimum.mesh.planar())
    rest = np.array([ref.clearance(ref.turned_placement(_tooth_u(optimum, k, wg_deg), 0.0)) if
                     abs(_tooth_u(optimum, k, wg_deg)) < math.radians(25) else np.inf
                     for k in range(optimum.gear.z1 // 2)])  # fmt: skip
    for sign, turn, tooth in ((1, a.plus_arcsec[0], a.plus_tooth[0]), (-1, a.minus_arcsec[0], a.minus_tooth[0])):
        assert 5.0 < turn < 60.0 and tooth >= 0
        u = _tooth_u(optimum, tooth, wg_deg)
        g = lambda t, u=u: ref.clearance(ref.turned_placement(u, sign * t / ARCSEC))  # noqa: E731
        assert abs(g(turn)) < 1e-5
        assert g(turn - 0.05) > 0 > g(turn + 0.05)  # the brute force's root is within 0.05 arcsec
        # the four teeth nearest to contact at rest (the closing one among them) are apart just before the turn
        nearest = np.argsort(rest)[:4]
        assert tooth in nearest
        for k in nearest:
            assert ref.clearance(ref.turned_placement(_tooth_u(optimum, k, wg_deg), sign * 0.998 * turn / ARCSEC)) > 0, k


def test_a_thicker_tooth_closes_the_backlash_by_what_it_predicts(optimum):
    """A tooth thicker by ds on the reference circle turns each flank by ds / (2 r1) about the FS centre:
    the backlash falls by ds / r1 in total (first order: moving along the neutral curve is not quite a
    rotation about the centre, well within a per cent)."""
    ds = 2e-3  # mm
    gear = optimum.gear
    thicker = optimum.with_mesh(replace(optimum.mesh, x1=optimum.mesh.x1 + ds / (2 * gear.module * math.tan(gear.alpha))))
    wg = np.arange(4) * pattern_pitch_deg(gear.z2) / 4
    base, tight = angular_backlash(optimum, wg), angular_backlash(thicker, wg)
    r1 = gear.module * gear.z1 / 2
    predicted = ds / r1 * ARCSEC
    change = base.total_arcsec - tight.total_arcsec
    np.testing.assert_allclose(change, predicted, rtol=0.01)
    assert predicted > 10.0  # a change far above the agreement


def test_angular_backlash_is_symmetric_over_the_pitch_and_periodic(optimum):
    pitch = pattern_pitch_deg(optimum.gear.z2)
    a = angular_backlash(optimum, [0.2 * pitch, 0.8 * pitch, 1.2 * pitch])
    # a wave-generator angle and its mirror in the pitch swap the two directions
    assert a.plus_arcsec[0] == pytest.approx(a.minus_arcsec[1], abs=1e-6)
    assert a.minus_arcsec[0] == pytest.approx(a.plus_arcsec[1], abs=1e-6)
    # one pitch later every tooth stands where its neighbour stood
    assert a.total_arcsec[2] == pytest.approx(a.total_arcsec[0], abs=1e-6)


def test_overlap_at_rest_has_no_backlash(optimum):
    tight = optimum.with_mesh(replace(optimum.mesh, x1=optimum.mesh.x1 + 0.05))  # a thicker FS tooth
    a = angular_backlash(tight, [0.0])
    assert a.rest_clearance_um[0] < 0 and np.isnan(a.total_arcsec[0]) and math.isnan(a.largest_arcsec)
    assert a.to_json()["largest_arcsec"] is None


# --------------------------------------------------------------------------- on the solids


@pytest.fixture(scope="module")
def cad():
    package("build123d")
    from hdcad.cad import check

    return check


@pytest.mark.parametrize("which", ["optimum", "ratio50"])
def test_model_and_solids_agree(cad, which, request):
    """The FS ring turned on the meshes until fcl reports contact: within 2 % or 1 arcsec of the model."""
    design = request.getfixturevalue(which)
    result = cad.solid_angular_backlash(design)
    assert len(result.total_arcsec) == 8 and np.all(np.isfinite(result.total_arcsec))
    assert result.passed, result.to_json()
    limit = np.maximum(0.02 * result.model.total_arcsec, 1.0)
    assert np.all(np.abs(result.total_arcsec - result.model.total_arcsec) <= limit)
    assert result.largest_arcsec == pytest.approx(result.model.largest_arcsec, abs=1.0)


def test_ray_cast_measures_a_known_gap(cad, optimum):
    """The tooth pair at a cam angle, then the tooth moved back along its tip normal by a known 5 um: the ray
    cast gives the analytic c, then exactly 5 um more."""
    from hdcad import Drive
    from hdcad.model import curves

    drive = Drive(optimum)
    pair = cad.ToothPair(drive)
    theta = math.radians(20.0)
    M = pair.placement(theta)
    c = pair.tip_backlash(M) * 1e3
    assert c == pytest.approx(curves(drive.gear, drive.mesh.planar(), [theta])[0][0, 0] * 1e3, abs=0.5)
    n = M[:2, :2] @ drive.kinematics.tip_ray[1]
    moved = M.copy()
    moved[:2, 3] -= 5e-3 * n
    assert pair.tip_backlash(moved) * 1e3 == pytest.approx(c + 5.0, abs=1e-3)
    # a ray that meets no CS flank is undefined, not a hit elsewhere
    assert math.isnan(pair.tip_backlash(pair.placement(math.radians(70.0))))


@pytest.mark.slow
def test_check_json_carries_both_backlashes(cad, optimum, tmp_path):
    from hdcad.model.design import write_design

    path = tmp_path / "optimum.toml"
    write_design(optimum, path)
    run = subprocess.run([sys.executable, "-m", "hdcad.cli", "check", path, "--json"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    data = json.loads(run.stdout)
    points = data["backlash_points"]
    assert len(points) == len(data["points"]) and set(points[0]) == {"theta_deg", "analytic_um", "mesh_um"}
    compared = [p for p in points if p["analytic_um"] is not None and p["analytic_um"] < 50]
    assert len(compared) > 15
    assert all(abs(p["mesh_um"] - p["analytic_um"]) <= 0.5 for p in compared)
    assert data["backlash_max_abs_diff_um"] <= 0.5 and data["backlash_passed"]
    angular = data["angular_backlash"]
    assert angular["passed"] and len(angular["points"]) == 8
    model = angular_backlash(optimum)
    assert angular["model_largest_arcsec"] == pytest.approx(model.largest_arcsec, abs=1e-9)
    analyzed = json.loads(subprocess.run([sys.executable, "-m", "hdcad.cli", "analyze", path, "--json"],
                                         capture_output=True, text=True).stdout)["angular_backlash"]  # fmt: skip
    assert analyzed["largest_arcsec"] == pytest.approx(model.largest_arcsec, abs=1e-9)
    assert [p["total_arcsec"] for p in analyzed["points"]] == pytest.approx(list(model.total_arcsec), abs=1e-9)
