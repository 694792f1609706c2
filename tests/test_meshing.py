"""Meshing interval, exit point, constraints, objective and stress (MODEL.md 5-7)."""

import math

import numpy as np
import pytest
from bruteforce import Reference
from conftest import OUTLINE_CASES, SEED_INITIAL, SEED_OPTIMUM, XB60

from hdcad.model import Criteria, Material, curves, derive, evaluate
from hdcad.model import _kernels as kern
from hdcad.model.meshing import pack
from hdcad.model.stress import ring_bending_stress, seed_stress

FEASIBLE = OUTLINE_CASES["open outlines, apart"][1]
JM = Criteria().Jm_um * 1e-3


def in_mesh(c):
    return (not math.isnan(c)) and c <= JM


@pytest.mark.parametrize("x", [SEED_INITIAL, SEED_OPTIMUM, FEASIBLE], ids=["initial", "seed-optimum", "feasible"])
def test_run_ends_are_where_the_reference_crosses_jm(x):
    ev = evaluate(XB60, x)
    ref = Reference(XB60, x)
    start, end = ev.run_start[0], ev.run_end[0]
    assert ev.phi_a[0] == pytest.approx(end - start)
    h = math.radians(0.001)  # MODEL.md: run ends to 0.001 deg
    for edge in (start, end):
        if edge in (0.0, math.pi / 2):
            assert in_mesh(ref.backlash(edge))
            continue
        inside = edge + h if edge == start else edge - h
        outside = edge - h if edge == start else edge + h
        assert in_mesh(ref.backlash(inside)) and not in_mesh(ref.backlash(outside))


def test_phi_a_definitions_on_a_dense_grid():
    """Phi_a, the total and the seed's count recomputed from c on a 0.01 deg grid."""
    x = SEED_OPTIMUM
    ev = evaluate(XB60, x)
    theta = np.radians(np.arange(0.0, 90.0 + 1e-9, 0.01))
    c, _ = curves(XB60, x, theta)
    ok = np.nan_to_num(c[0], nan=np.inf) <= JM
    edges = np.flatnonzero(np.diff(ok.astype(int)))
    runs, start = [], 0 if ok[0] else None
    for e in edges:
        if ok[e]:
            runs.append((theta[start], theta[e]))
            start = None
        else:
            start = e + 1
    if start is not None:
        runs.append((theta[start], theta[-1]))
    total = sum(b - a for a, b in runs)
    grid_error = 0.01 * 2 * len(runs) + 1e-3  # each grid run end lies within one step inside
    assert math.degrees(total) - 1e-9 <= math.degrees(ev.phi_a_total[0]) <= math.degrees(total) + grid_error
    first = next(r for r in runs if r[0] < ev.theta_peak[0])
    assert math.degrees(ev.phi_a[0]) == pytest.approx(math.degrees(first[1] - first[0]), abs=0.02)
    grid = np.arange(361) * 0.25
    count = np.sum((grid >= math.degrees(ev.run_start[0]) - 1e-9) & (grid <= math.degrees(ev.run_end[0]) + 1e-9))
    assert math.degrees(ev.phi_a_step[0]) == pytest.approx(0.25 * count)


def test_exit_point_is_where_the_tip_enters_the_cs_tip_circle():
    for x in (SEED_INITIAL, SEED_OPTIMUM, FEASIBLE):
        ev = evaluate(XB60, x)
        p = pack(XB60, derive(XB60, [x]))[0]
        tx = ev.theta_exit[0]
        target = p[kern.RA2E]
        assert kern.exit_radius(p, tx) == pytest.approx(target, abs=1e-9)
        assert kern.exit_radius(p, tx - math.radians(0.01)) > target
        # the exit clearance is g there, and g5 subtracts Jc
        assert ev.exit_clearance[0] == pytest.approx(curves(XB60, x, [tx])[1][0, 0], abs=1e-12)
        assert ev.constraints[0, 4] == pytest.approx(ev.exit_clearance[0] * 1e3 - Criteria().Jc_um)


def test_g3_is_the_minimum_of_g_on_a_dense_grid():
    for x in (SEED_OPTIMUM, FEASIBLE):
        ev = evaluate(XB60, x)
        theta = np.radians(np.arange(0.0, 90.0 + 1e-9, 0.002))
        _, g = curves(XB60, x, theta)
        assert ev.g_min[0] <= g.min() + 1e-9
        assert ev.g_min[0] == pytest.approx(g.min(), abs=2e-6)
        assert ev.constraints[0, 2] == pytest.approx(ev.g_min[0] * 1e3 - Criteria().J0_um)


@pytest.mark.parametrize("case", list(OUTLINE_CASES))
def test_radial_gap_is_a_lower_bound_of_g(case):
    x = OUTLINE_CASES[case][1]
    p = pack(XB60, derive(XB60, [x]))[0]
    theta = np.radians(np.arange(0.0, 90.0 + 1e-9, 0.1))
    _, g = curves(XB60, x, theta)
    gap = []
    for t in theta:
        _, cpsi, spsi, tx, ty = kern.placement_sc(p, math.sin(t), math.cos(t))
        gap.append(kern.radial_gap(p, cpsi, spsi, tx, ty))
    assert np.all(np.asarray(gap) <= g[0] + 1e-12)
    # and a useful one: far from the mesh the teeth are radially apart
    assert np.mean(np.asarray(gap) > 0.02) > 0.1


def test_optimizer_evaluation_skips_only_what_cannot_decide_g3():
    rng = np.random.default_rng(5)
    low = np.array([2.0, 2.0, 1.2, 1.2, 0.7, 0.1])
    high = np.array([5.0, 5.0, 2.2, 2.2, 1.3, 0.9])
    X = np.vstack([FEASIBLE + rng.normal(0.0, 0.05, (100, 6)), low + (high - low) * rng.random((300, 6))])
    full = evaluate(XB60, X, theta_step_deg=0.25)
    lean = evaluate(XB60, X, theta_step_deg=0.25, keep_curves=False)
    limit = Criteria().J0_um * 1e-3 + 0.05
    v = full.valid
    near = v & (full.g_min <= limit)
    assert near.sum() > 20 and (v & ~near).sum() > 5
    np.testing.assert_array_equal(lean.g_min[near], full.g_min[near])
    assert np.all(lean.g_min[v & ~near] > limit - 1e-12)
    np.testing.assert_array_equal(lean.feasible, full.feasible)
    np.testing.assert_array_equal(lean.phi_a[v], full.phi_a[v])
    np.testing.assert_array_equal(lean.violation(Criteria(), XB60.module), full.violation(Criteria(), XB60.module))


def test_constraints_follow_the_geometry():
    crit = Criteria()
    ev = evaluate(XB60, np.vstack([SEED_INITIAL, FEASIBLE]), crit)
    g = ev.geometry
    m = XB60.module
    np.testing.assert_allclose(ev.constraints[:, 0], g.tip_thickness_fs - 0.25 * m)
    np.testing.assert_allclose(ev.constraints[:, 1], g.tip_thickness_cs - 0.25 * m)
    np.testing.assert_allclose(ev.constraints[:, 3], g.h0 - 1.0)
    np.testing.assert_allclose(ev.constraints[:, 5], g.root_space_fs - 0.25 * m)
    np.testing.assert_allclose(ev.constraints[:, 6], g.root_space_cs - 0.25 * m)
    # the seed's initial design has a fused FS root: g6 < 0 under this model
    assert ev.constraints[0, 5] < 0 and not ev.feasible[0]
    assert ev.feasible[1] and np.all(ev.constraints[1, :8] >= 0)
    assert np.all(np.isnan(ev.constraints[:, 8:]))  # g9 and g10: not asked for, not computed
    seed_only = evaluate(XB60, SEED_INITIAL, Criteria(root_constraints=False))
    assert seed_only.constraints[0, 5] < 0  # still computed, but not active
    v_all = ev.violation(crit, m)
    assert v_all[1] == 0.0 and v_all[0] > 0.0


def test_objective_and_stress():
    ev = evaluate(XB60, np.vstack([SEED_INITIAL, SEED_OPTIMUM]))
    F = ev.objective(1.0, 1.5)
    np.testing.assert_allclose(F, np.degrees(ev.phi_a) - 1.5 * ev.geometry.w0)
    mat = Material()
    ring = ring_bending_stress(XB60, ev.geometry, mat)
    assert np.all((10.0 < ring) & (ring < 100.0))  # MODEL.md 7: tens of MPa
    assert ring[1] < ring[0]  # less deformation, less stress
    seed = seed_stress(XB60, ev.geometry, mat)
    np.testing.assert_allclose(seed, 1.5 * ev.geometry.w0 * 206e3 * 0.3 / ev.geometry.r**2)
    # ring theory for a smooth ring: the curvature change at the axes, by finite differences
    g = ev.geometry
    t = np.linspace(0.0, math.pi / 2, 20001)
    a, b = g.a[0], g.b[0]
    x, y = g.b[0] * np.sin(t), a * np.cos(t)
    nx, ny = x / b**2, y / a**2
    norm = np.hypot(nx, ny)
    X, Y = x + g.H * nx / norm, y + g.H * ny / norm
    dX, dY = np.gradient(X, t), np.gradient(Y, t)
    ddX, ddY = np.gradient(dX, t), np.gradient(dY, t)
    kappa = np.abs(dX * ddY - dY * ddX) / (dX**2 + dY**2) ** 1.5
    expected = 206e3 / (1 - 0.09) * 0.15 * np.max(np.abs(kappa[5:-5] - 1 / g.r))
    assert ring[0] == pytest.approx(expected, rel=1e-3)


def test_evaluate_marks_invalid_designs_without_failing():
    X = np.vstack([FEASIBLE, [0.5, 0.5, 0.1, 0.1, 0.7, 0.1], SEED_INITIAL])
    low = derive(XB60, X)
    ev = evaluate(XB60, X)
    assert list(ev.valid) == [r is None for r in low.invalid]
    assert np.all(np.isnan(ev.constraints[~ev.valid]))
    assert not np.any(ev.feasible[~ev.valid])


def test_narrow_dip_of_g_is_found_on_the_coarse_grid():
    """A design whose clearance minimum is a dip narrower than 0.25 deg (a tip corner passing a corner)."""
    x = np.array([2.8220, 2.7810, 2.1183, 1.9094, 0.9346, 0.9000])
    coarse = evaluate(XB60, x, Criteria(), 0.25)
    fine = evaluate(XB60, x, Criteria(), 0.01)
    assert coarse.g_min[0] == pytest.approx(fine.g_min[0], abs=2e-6)
    # the dip near the exit (below J0), not the broad minimum near the major axis (just above J0):
    # where a dense scan of g over both regions finds its minimum
    scan = np.radians(np.arange(0.0, 90.0, 0.0005))
    _, g = curves(XB60, x, scan)
    assert math.degrees(coarse.theta_g_min[0]) == pytest.approx(math.degrees(scan[np.argmin(g[0])]), abs=0.002)
    assert math.degrees(coarse.theta_g_min[0]) > 40.0 and g[0, scan < math.radians(40)].min() > g[0].min()
    assert coarse.constraints[0, 2] < 0.0
