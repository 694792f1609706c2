"""Manufacturing tolerances (MODEL.md 9): the mapping, the sampling, the yield, the shares, inspection, the command."""

import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from conftest import ROOT, planar
from scipy.optimize import brentq
from scipy.spatial import cKDTree
from scipy.stats import truncnorm

from hdcad import Drive
from hdcad.model import Gear, Mesh, derive, evaluate, load_design
from hdcad.model.design import TOLERANCE_KEYS, Tolerances
from hdcad.model.geometry import ellipse_perimeter
from hdcad.model.inspection import ball_centre_angle, inspection, span
from hdcad.model.outline import rotate
from hdcad.model.tolerance import analyze_tolerances, perturb, shares

TEMPLATE = ROOT / "templates" / "xb60-initial.toml"
FEASIBLE = Mesh(2.59, 2.5178, 1.9, 1.5, 0.8924, 0.9)


@pytest.fixture(scope="module")
def design():
    """A design feasible in its design section, judged there (the planar model; tests/test_face.py has the face)."""
    return planar(load_design(TEMPLATE)).with_mesh(FEASIBLE)


#: Each deviation alone (um) and the radii (mm) it must move, by how much: MODEL.md 9.
ALONE = {
    "fs_tooth_thickness_um": {"s1": 1.0},
    "cs_space_width_um": {"e2": 1.0},
    "fs_root_diameter_um": {"rf1": 0.5},
    "fs_tip_diameter_um": {"ra1": 0.5},
    "cs_tip_diameter_um": {"ra2": 0.5},
    "cs_root_diameter_um": {"rf2": 0.5},
    "radial_deformation_um": {"w0": 1.0},
}


@pytest.mark.parametrize("key", TOLERANCE_KEYS)
def test_each_deviation_moves_exactly_its_own_sizes(design, key):
    base = derive(design.gear, design.mesh.planar()).at(0)
    d = np.zeros(7)
    d[TOLERANCE_KEYS.index(key)] = 4.0  # um
    X, delta = perturb(design, design.mesh.planar(), d[None])
    moved = derive(design.gear, X, delta).at(0)
    for size in ("s1", "e2", "rf1", "ra1", "ra2", "rf2", "w0"):
        expected = ALONE[key].get(size, 0.0) * 4e-3
        assert getattr(moved, size) - getattr(base, size) == pytest.approx(expected, abs=1e-12), size
    # the cam keeps its perimeter: b solved again for the new a (the neutral curve is inextensible)
    assert ellipse_perimeter(moved.a, moved.b) == pytest.approx(2 * math.pi * moved.rc, abs=1e-9)
    # the neutral radius (Db + delta)/2 follows half the rim's change
    assert moved.r == pytest.approx(base.r + 0.5 * ALONE[key].get("rf1", 0.0) * 4e-3, abs=1e-12)


def test_sampling_holds_intervals_truncation_and_moments():
    t = Tolerances({**dict.fromkeys(TOLERANCE_KEYS, (0.0, 0.0)), "fs_tooth_thickness_um": (-8.0, -2.0),
                    "cs_space_width_um": (-3.0, 3.0), "radial_deformation_um": (1.5, 1.5)}, samples=200_000)  # fmt: skip
    D = t.sample()
    a = D[:, 0]
    assert a.min() >= -8.0 and a.max() <= -2.0  # truncated to the interval
    assert a.mean() == pytest.approx(-5.0, abs=0.01)
    assert a.std() == pytest.approx(truncnorm.std(-3, 3, scale=1.0), rel=0.01)  # sigma a sixth of the width, truncated
    assert np.all(D[:, 6] == 1.5) and np.all(D[:, [2, 3, 4, 5]] == 0.0)
    u = replace(t, distribution="uniform").sample()[:, 1]
    assert u.min() >= -3 and u.max() <= 3 and u.std() == pytest.approx(6 / math.sqrt(12), rel=0.01)
    # a seed gives the same sample; a key's draws do not depend on another key's interval
    assert np.array_equal(t.sample(1000), t.sample(1000))
    wider = replace(t, intervals={**t.intervals, "fs_tooth_thickness_um": (-20.0, 5.0)})
    assert np.array_equal(t.sample(1000)[:, 1], wider.sample(1000)[:, 1])
    assert not np.array_equal(t.sample(1000, seed=2), t.sample(1000))


def test_yield_equals_a_plain_loop_over_perturbed_designs(design):
    """The population evaluation against one design at a time, each with its own gear (rim thickness)."""
    a = analyze_tolerances(design, design.tolerances, samples=120, seed=3)
    X, delta = perturb(design, design.mesh.planar(), a.samples.deviations)
    one_by_one = []
    for x, rim in zip(X, delta):
        gear = Gear(**{**design.gear.__dict__, "rim_thickness": float(rim)})
        one_by_one.append(bool(evaluate(gear, x, design.criteria, 0.25, keep_curves=False).feasible[0]))
    assert np.array_equal(a.samples.feasible, one_by_one)
    assert a.yield_ == pytest.approx(np.mean(one_by_one))
    assert 0.0 < a.yield_ < 1.0  # the example tolerances put this design on the edge of feasibility
    # the angular backlash of each sample: the largest at the same wave-generator angles, design by design
    from hdcad.model.angular import angular_backlash, pattern_pitch_deg
    from hdcad.model.tolerance import ANGULAR_WG_ANGLES

    angles = np.arange(ANGULAR_WG_ANGLES) * pattern_pitch_deg(design.gear.z2) / ANGULAR_WG_ANGLES
    assert len(a.angular_arcsec) == 120
    for i in range(0, 120, 10):
        gear = Gear(**{**design.gear.__dict__, "rim_thickness": float(delta[i])})
        one = replace(design, gear=gear).with_mesh(Mesh(*X[i]))
        direct = angular_backlash(one, angles, derive(gear, X[i][None]))
        assert a.angular_arcsec[i] == pytest.approx(direct.largest_arcsec, abs=1e-9) or (
            np.isnan(a.angular_arcsec[i]) and np.isnan(direct.largest_arcsec))


def test_variance_shares_of_a_linear_toy_case():
    rng = np.random.default_rng(4)
    D = np.zeros((20_000, 7))
    D[:, 0] = rng.uniform(-1, 1, 20_000)
    D[:, 3] = rng.uniform(-2, 2, 20_000)
    y = 3.0 * D[:, 0] + 1.0 * D[:, 3]  # variances 3 and 4/3 of the two terms
    got, r2 = shares(D, y, [TOLERANCE_KEYS[0], TOLERANCE_KEYS[3]])
    assert r2 == pytest.approx(1.0)
    assert got[TOLERANCE_KEYS[0]] == pytest.approx(3.0 / (3.0 + 4.0 / 3.0), abs=0.01)
    assert got[TOLERANCE_KEYS[3]] == pytest.approx((4.0 / 3.0) / (3.0 + 4.0 / 3.0), abs=0.01)
    assert got[TOLERANCE_KEYS[1]] == 0.0


def test_analysis_is_deterministic_per_seed(design):
    a = analyze_tolerances(design, design.tolerances, samples=300, seed=9).to_json()
    b = analyze_tolerances(design, design.tolerances, samples=300, seed=9).to_json()
    c = analyze_tolerances(design, design.tolerances, samples=300, seed=10).to_json()
    for run in (a, b, c):
        run.pop("seconds")
    assert a == b and a != c


def test_span_and_balls_on_the_exact_outlines(design):
    """The closed-form span and ball positions against the exact outlines, measured by brute force."""
    drive = Drive(design)
    g, data = drive.geometry, inspection(design)
    fs_out, cs_out = drive.flexspline_outline, drive.circular_spline_outline
    z1, z2 = design.gear.z1, design.gear.z2
    # a ball touching both flanks of a FS space (between teeth 0 and 1), centre on the space's axis
    rho = data["flexspline"]["ball_diameter_mm"] / 2
    tree = cKDTree(np.vstack([rotate(fs_out.sector_points(20_000), 2 * math.pi * j / z1) for j in (0, 1)]))
    axis = math.pi / z1
    centre = brentq(lambda R: tree.query([R * math.sin(axis), R * math.cos(axis)])[0] - rho, g.rf1, g.ra1 + 1, xtol=1e-12)
    assert centre == pytest.approx(g.rb1 / math.cos(ball_centre_angle(g.rb1, g.K1, z1, rho, False)), abs=1e-7)
    assert data["flexspline"]["over_balls_mm"] == pytest.approx(2 * centre + 2 * rho, abs=2e-7)  # z1 even
    # a ball in a CS space, centre on its axis (+y)
    rho = data["circular_spline"]["ball_diameter_mm"] / 2
    tree = cKDTree(np.vstack([rotate(cs_out.sector_points(20_000), 2 * math.pi * j / z2) for j in (-1, 0, 1)]))
    centre = brentq(lambda R: tree.query([0.0, R])[0] - rho, g.ra2, g.rf2, xtol=1e-12)
    assert centre == pytest.approx(g.rb2 / math.cos(ball_centre_angle(g.rb2, g.K2, z2, rho, True)), abs=1e-7)
    assert data["circular_spline"]["between_balls_mm"] == pytest.approx(2 * centre - 2 * rho, abs=2e-7)
    # the span: parallel caliper faces on the outer flanks of k teeth, their normal across the teeth's axis
    k = data["flexspline"]["span_teeth"]
    teeth = np.vstack([rotate(fs_out.sector_points(20_000), 2 * math.pi * j / z1) for j in range(k)])
    mid = math.pi * (k - 1) / z1
    across = teeth @ np.array([math.cos(mid), -math.sin(mid)])  # the coordinate across the group's axis
    near = np.abs(np.hypot(teeth[:, 0], teeth[:, 1]) - data["flexspline"]["span_contact_radius_mm"]) < 0.2
    assert across[near].max() - across[near].min() == pytest.approx(span(g.rb1, g.K1, z1, k), abs=1e-6)
    assert data["flexspline"]["span_mm"] == pytest.approx(span(g.rb1, g.K1, z1, k))
    # allowances follow the tooth thickness interval: W by cos(alpha)
    lo, hi = design.tolerances.intervals["fs_tooth_thickness_um"]
    assert data["flexspline"]["span_allowance_um"] == pytest.approx([lo * math.cos(design.gear.alpha),
                                                                      hi * math.cos(design.gear.alpha)])  # fmt: skip


def test_a_thicker_tooth_moves_the_measurements_by_their_allowances(design):
    """ds1 = +3 um (the interval's top) moves W and M by the allowances' upper ends."""
    base = inspection(design)["flexspline"]
    d = np.zeros((1, 7))
    d[0, 0] = 3.0
    X, _ = perturb(design, design.mesh.planar(), d)
    thicker = design.with_mesh(Mesh.from_vector(X[0]))
    moved = inspection(thicker, Drive(thicker).geometry)["flexspline"]
    assert (moved["span_mm"] - base["span_mm"]) * 1e3 == pytest.approx(base["span_allowance_um"][1], abs=1e-6)
    # the ball of the thicker design is another size; at the same ball the closed form's slope holds
    from hdcad.model.inspection import over_balls

    g0, g1 = Drive(design).geometry, Drive(thicker).geometry
    rho = base["ball_diameter_mm"] / 2
    dm = (over_balls(g1.rb1, g1.K1, 150, rho, False) - over_balls(g0.rb1, g0.K1, 150, rho, False)) * 1e3
    assert dm == pytest.approx(base["over_balls_allowance_um"][1], rel=2e-3)


def hdcad(*args):
    return subprocess.run([sys.executable, "-m", "hdcad.cli", *map(str, args)], capture_output=True, text=True)


def test_tolerance_command_json_and_plot(design, tmp_path):
    from hdcad.model.design import write_design

    path = tmp_path / "d.toml"
    write_design(design, path)
    out = hdcad("tolerance", path, "--samples", 2000, "--seed", 4, "--json", "--plot", tmp_path / "t.png")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) >= {"samples", "yield", "constraint_failure", "phi_a_deg", "delivered_phi_a_deg",
                         "min_clearance_um", "exit_clearance_um", "sensitivity", "r2", "worst", "seconds"}  # fmt: skip
    assert data["samples"] == 2000 and set(data["constraint_failure"]) == {f"g{i}" for i in range(1, 9)}
    for key in ("phi_a_deg", "delivered_phi_a_deg", "min_clearance_um", "exit_clearance_um"):
        assert set(data[key]) == {"p05", "p50", "p95", "mean", "std"}
    assert set(data["sensitivity"]) == set(TOLERANCE_KEYS)
    assert set(data["sensitivity"]["fs_tooth_thickness_um"]) == {"phi_a_share", "min_clearance_share"}
    assert data["delivered_phi_a_deg"]["p05"] <= data["phi_a_deg"]["p05"]
    assert set(data["worst"]["deviations_um"]) == set(TOLERANCE_KEYS)
    angular = data["angular_backlash_arcsec"]
    assert angular["samples"] == 1000 and angular["wg_angles"] == 4
    assert 0 < angular["p05"] < angular["p50"] < angular["p95"] and 0 <= angular["overlapping"] < 0.05
    assert (tmp_path / "t.png").read_bytes()[:4] == b"\x89PNG"
    # the command's figures are the library's on the same sample
    from hdcad.model.tolerance import analyze_tolerances

    same = analyze_tolerances(design, design.tolerances, samples=2000, seed=4, angular=False).to_json()
    assert data["yield"] == same["yield"] and data["constraint_failure"] == same["constraint_failure"]
    assert data["delivered_phi_a_deg"] == pytest.approx(same["delivered_phi_a_deg"], rel=1e-12)
    assert data["worst"]["deviations_um"] == pytest.approx(same["worst"]["deviations_um"], rel=1e-12)


@pytest.mark.slow
def test_robust_optimum_meets_its_yield_on_an_independent_sample(design):
    """A short robust search from this design: the check's yield reaches the target within its error,
    far above the nominal design's, and the delivered Phi_a at 5 % is no longer 0."""
    from hdcad.model.robust import robust_optimum

    nominal = analyze_tolerances(design, design.tolerances, samples=2000)
    r = robust_optimum(design, nominal=design.mesh, samples=400)
    assert r.check["samples"] >= 10_000
    assert r.check["yield"] >= r.settings["yield_target"] - 2 * r.check["yield_se"]
    assert r.check["yield"] > nominal.yield_ + 0.2
    assert r.check["quantile_deg"] > 1.0 and np.quantile(nominal.samples.delivered_deg, 0.05) == 0.0
    assert r.search["yield"] >= r.settings["yield_search"]


def test_the_tolerance_text_against_design_files_analysed_one_by_one(design, tmp_path):
    """`hdcad tolerance`'s printed yield, failures, delivered Phi_a and worst sample against a plain loop: each
    sample written as its own design file (MODEL.md 9's mapping, written out here), read back and analysed
    alone on the tolerance analysis's grid."""
    from hdcad.model.analysis import analyze
    from hdcad.model.design import write_design
    from hdcad.model.meshing import OPTIMIZER_STEP_DEG

    path = tmp_path / "d.toml"
    write_design(design, path)
    n, seed = 300, 6
    out = hdcad("tolerance", path, "--samples", n, "--seed", seed)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    m, tan_a = design.gear.module, math.tan(math.radians(design.gear.alpha_deg))
    feasible, delivered, clearance, failing = [], [], [], {}
    for i, dev in enumerate(design.tolerances.sample(n, seed) * 1e-3):
        ds1, de2, ddf1, dda1, dda2, ddf2, dw0 = dev
        x1, x2, h1, h2, w, c = design.mesh.planar()
        made = Mesh(x1 + ds1 / (2 * m * tan_a), x2 + de2 / (2 * m * tan_a), h1 + (dda1 - ddf1) / (2 * m),
                    h2 + (ddf2 - dda2) / (2 * m), w + dw0 / m, c + (dda2 / 2 - ddf1 / 2 - dw0) / m)  # fmt: skip
        gear = replace(design.gear, rim_thickness=design.gear.rim_thickness + ddf1 / 2)
        sample = tmp_path / f"sample{i}.toml"
        write_design(replace(design, gear=gear).with_mesh(made), sample)
        report = analyze(load_design(sample), OPTIMIZER_STEP_DEG)
        feasible.append(report["feasible"])
        delivered.append(report["phi_a_deg"] if report["feasible"] else 0.0)
        clearance.append(report["constraints"]["g3"] + design.criteria.J0_um)  # the refined smallest g
        for name, value in report["constraints"].items():
            failing[name] = failing.get(name, 0) + (not value >= 0)
    assert f"yield {100 * np.mean(feasible):.2f} % (every active constraint holds)" in text
    assert 0 < np.mean(feasible) < 1 and min(delivered) == 0.0  # failing samples deliver nothing
    shown = text.split("failing: ")[1].splitlines()[0]
    expected = ", ".join(f"{k} {100 * v / n:.1f} %" for k, v in failing.items() if v and k in shown.split())
    assert shown == expected and all(k not in shown.split() for k, v in failing.items() if not v)
    p05, p50, p95 = np.quantile(delivered, [0.05, 0.5, 0.95])
    row = next(line for line in text.splitlines() if "delivered Phi_a" in line).split()
    assert [float(row[i]) for i in (5, 8, 11)] == pytest.approx([p05, p50, p95], abs=1.5e-3)
    assert f"worst sample: min g {min(clearance):.3f} um" in text


def test_the_robust_starts_margins_are_the_active_constraints_falls_only(design):
    """The robust search's start is held inside each active constraint's fall over the sample, from its nominal
    value (hdcad/MODEL.md 9): the margin is that fall, computed by hand here; the constraints switched off (the
    strength constraints without their minimum) are not evaluated, get none, and raise no warning."""
    import warnings

    from hdcad.model.problem import PLANAR, SearchProblem
    from hdcad.model.robust import START_QUANTILE, RobustProblem
    from hdcad.model.tolerance import evaluate_samples

    space = SearchProblem(design, None, PLANAR)
    deviations = design.tolerances.sample(200, 3)
    problem = RobustProblem(space, deviations, 1.0, 1.5, 0.05, 0.99)
    z = space.free(design.mesh.vector())[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        drops = problem.drops(z)
    ev = evaluate_samples(design, space.full(z), np.vstack([np.zeros((1, 7)), deviations]), problem.step,
                          space.sections)  # fmt: skip
    assert not problem.mask.all() and np.all(drops[~problem.mask] == 0.0)
    assert np.all(np.isnan(ev.constraints[:, ~problem.mask]))  # what the warning came from
    for k in np.flatnonzero(problem.mask):
        column = np.where(np.isneginf(ev.constraints[:, k]), -1e3, ev.constraints[:, k])
        fall = column[0] - np.quantile(column[1:][~np.isnan(column[1:])], START_QUANTILE)
        assert drops[k] == pytest.approx(max(fall, 0.0), rel=1e-12, abs=1e-15)
    assert drops.max() > 0
