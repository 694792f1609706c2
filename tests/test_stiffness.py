"""The loaded drive's wind-up (hdcad/MODEL.md 11): each series part against its closed form, the curve's
readings against known curves, the FE loop's physics, and the command's bad input."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from hdcad.strength.hertz import Bearing, hertz, hertz_exact, ring_force
from hdcad.fem.windup import (
    ARCMIN,
    EASING_INCREMENTS,
    ThreeSegments,
    branches,
    fit_three_segments,
    increments,
    hysteresis,
    load_path,
    lost_motion,
    mid_curve_lost_motion,
)
from hdcad.model import catalogue

# --------------------------------------------------------------------------- the bearing


def test_hertz_of_a_ball_on_a_flat_is_the_classical_sphere():
    """Rx = Ry: a circle, K = E = pi/2, and the approach of Johnson's "Contact Mechanics" eq. 4.23,
    delta = (9 Q^2 / (16 R* E*^2))^(1/3), R* the ball's radius, 1/E* = 2 (1 - nu^2)/E."""
    E, nu, r, Q = 206e3, 0.3, 3.0, 250.0
    c = hertz_exact(r, r)
    assert c.k == 1.0 and c.K == pytest.approx(math.pi / 2) and c.E == pytest.approx(math.pi / 2)
    e_star = E / (2 * (1 - nu**2))
    assert c.approach(Q, E / (1 - nu**2)) == pytest.approx((9 * Q**2 / (16 * r * e_star**2)) ** (1 / 3), rel=1e-12)


@pytest.mark.parametrize("ratio", [1.5, 5.0, 20.0, 30.0])
def test_the_closed_form_fits_stay_within_three_percent_of_the_exact_contact(ratio):
    """Brewe and Hamrock's fits of k, K and E against Hertz's equation solved with the elliptic integrals, over a
    ball bearing's range of Ry/Rx."""
    exact, fit = hertz_exact(2.0, 2.0 * ratio), hertz(2.0, 2.0 * ratio)
    assert fit.k == pytest.approx(exact.k, rel=0.03)
    assert fit.approach(100.0, 2.26e5) == pytest.approx(exact.approach(100.0, 2.26e5), rel=0.03)
    # the exact ellipticity satisfies Hertz's relation of the curvatures: Ry/Rx = (k^2 E - K) / (K - E)
    assert (exact.k**2 * exact.E - exact.K) / (exact.K - exact.E) == pytest.approx(ratio, rel=1e-9)


def test_a_balls_stiffness_is_the_slope_of_its_approach():
    b = Bearing(60.0, 1.5, 20, 6.0, 206e3, 0.3)
    Q, h = 120.0, 1e-3
    slope = 2 * h * Q / (b.approach(Q * (1 + h)) - b.approach(Q * (1 - h)))
    assert b.ball_stiffness(Q) == pytest.approx(slope, rel=1e-6)
    assert b.approach(8 * Q) == pytest.approx(4 * b.approach(Q), rel=1e-12)  # delta ~ Q^(2/3)
    assert b.pitch_diameter == pytest.approx(60 - 3 - 6)


def test_the_ring_force_is_roarks_thin_ring_under_two_opposite_loads():
    """Roark table 9.2 case 1: the diameter under the loads grows by (pi/4 - 2/pi) F R^3 / (E I)."""
    E, width, t, R, w0 = 206e3, 10.0, 0.3, 30.15, 0.36
    F = ring_force(E, width, t, R, w0)
    assert 2 * w0 == pytest.approx((math.pi / 4 - 2 / math.pi) * F * R**3 / (E * width * t**3 / 12), rel=1e-12)


# --------------------------------------------------------------------------- what is read from the curve


def test_the_fit_reproduces_a_known_three_segment_curve():
    known = ThreeSegments(14.0, 48.0, 3.1e4, 5.0e4, 5.7e4)
    t = np.linspace(0, 178, 23)
    found = fit_three_segments(t, known.rotation(t))
    assert found.T1 == pytest.approx(14.0, rel=1e-3) and found.T2 == pytest.approx(48.0, rel=1e-3)
    for a, b in ((found.K1, known.K1), (found.K2, known.K2), (found.K3, known.K3)):
        assert a == pytest.approx(b, rel=1e-3)
    assert catalogue.rotation(30.0) == pytest.approx(known.rotation(30.0), rel=1e-12)


def test_the_load_path_runs_up_down_through_zero_and_back():
    path = load_path(160.0, 8, 80.0)
    assert path[0] == 0 and path[-1] == 0 and path.max() == 160 and path.min() == -160
    b = branches(path)
    assert np.all(np.diff(path[b["loading"]]) > 0) and np.all(np.diff(path[b["unloading"]]) < 0)
    assert np.all(np.diff(path[b["reloading"]]) > 0)
    up = path[b["loading"]]
    assert {3.2, 80.0} <= set(np.round(up, 9)) and len(up) >= 9  # 8 levels, the lost motion's and the rated's


@pytest.mark.parametrize("levels", [2, 3, 8])
def test_no_increment_changes_the_torque_by_more_than_an_eighth_of_the_peak(levels):
    """However few the levels, the path is followed in the same small increments: friction makes it matter; the
    steps that ease the torque down to the lost motion's level in EASING_INCREMENTS."""
    path = load_path(160.0, levels, 80.0)
    parts = increments(path, 0.04 * 80.0)
    assert np.all(increments(path)[parts == EASING_INCREMENTS] < EASING_INCREMENTS)  # only where asked
    step = np.abs(np.diff(np.concatenate([[0.0], path])))
    assert np.all(step / parts <= 20.0 + 1e-9) and np.all(parts >= 1)
    easing = [i for i in range(1, len(path)) if abs(path[i]) == 0.04 * 80.0 and abs(path[i - 1]) > abs(path[i])]
    assert len(easing) == 2 and all(parts[i] == EASING_INCREMENTS for i in easing)  # down to +-3.2 N m
    split = (parts > 1) & ~np.isin(np.arange(len(path)), easing)
    assert np.all(step[split] / (parts[split] - 1) > 20.0 - 1e-9)  # and no more increments than that takes


def test_lost_motion_and_hysteresis_of_a_known_loop():
    """A loop of stiffness K offset by +-h/2 on its two branches and a backlash b: at a level inside the linear
    part the loop's mid-curve crosses the backlash and the stiffness; the loading branches, each h/2 inside the
    mid-curve, h less; the hysteresis is h."""
    K, b, h = 5e4, 2e-4, 3e-5
    path = load_path(100.0, 8, 80.0)
    br = branches(path)
    rotation = path / K + np.sign(path) * b / 2
    rotation[br["loading"]] -= h / 2
    rotation[br["unloading"]] += h / 2  # the peaks, shared by two branches, end up on the mid-curve
    rotation[br["reloading"]] -= h / 2
    level = 0.04 * 80.0
    assert mid_curve_lost_motion(path, path, rotation, level) == pytest.approx(2 * level / K + b, rel=1e-9)
    assert lost_motion(path, path, rotation, level) == pytest.approx(2 * level / K + b - h, rel=1e-9)
    assert hysteresis(path, path, rotation) == pytest.approx(h, rel=1e-9)
    assert ARCMIN == pytest.approx(3437.7467707849396)


# --------------------------------------------------------------------------- the cup in torsion


def test_the_lobe_loads_of_a_pressure_of_known_shape():
    """BearingContact's resultant of each half against the integrals of a pressure over a ring of width b at the
    layer's middle radius r (the bore LAYER_MM / 2 outside it): a uniform pressure p on one half gives 2 p r b,
    and p0 cos 2phi on both halves (phi from the major axis) (2/3) p0 r b each."""
    from hdcad.fem.torque import LAYER_MM, BearingContact

    r, b, k, n = 30.0, 10.0, 400.0, 3600
    phi = (np.arange(n) + 0.5) * 2 * np.pi / n  # from the y axis, the major axis
    normal = np.column_stack([np.sin(phi), np.cos(phi)])
    bore = r + LAYER_MM / 2
    ring = BearingContact(np.arange(n) + 1, np.arange(n) + n + 1, bore * normal, (bore - LAYER_MM) * normal,
                          np.full(n, 2 * np.pi * bore / n), normal)  # fmt: skip
    held = np.zeros((n, 3))

    def pressed(pressure):  # the bore moved in by the compression that gives this pressure
        return np.column_stack([-(pressure / k)[:, None] * normal, np.zeros(n)])

    uniform = np.where(normal[:, 1] > 0, 0.2, 0.0)
    assert ring.lobe_loads(pressed(uniform), held, k, b) == pytest.approx([2 * 0.2 * r * b, 0.0], rel=1e-5, abs=1e-9)
    oval = 0.15 * np.cos(2 * phi)
    assert ring.lobe_loads(pressed(oval), held, k, b) == pytest.approx([0.1 * r * b] * 2, rel=1e-5)
    upper = normal[:, 1] > 0  # a half ring's layer (the upper half): its resultant is each lobe's
    half = BearingContact(*(np.asarray(v)[upper] for v in (ring.bore_ids, ring.held_ids, ring.bore_xy, ring.held_xy,
                                                          ring.weight, ring.normal)), half_ring=True)  # fmt: skip
    assert half.lobe_loads(pressed(oval)[upper], held[upper], k, b) == pytest.approx([0.1 * r * b] * 2, rel=1e-5)


def _layer_run(folder, loads, foundation: float, tied: bool = True, ring: float = 0.0, r: float = 25.0,
               b: float = 10.0, n: int = 360):
    """The balls' layer of the loaded decks (foundation_layer_lines) on its own: a ring of n CPE8 elements
    LAYER_MM thick under radius r, its inner circle held; with ring > 0, a steel ring that thick on it (four rows
    of CPE8R, as the race is built). loads(outer, theta): the load lines on the outermost nodes (ids, angles from
    the x axis; corners at even indices) and on the outer face's elements, given their first id. Returns the
    angles and the radial and tangential displacements of the layer's outer surface."""
    from hdcad.fem.calculix import node_lines, read_dat_nodes, run_ccx, set_lines
    from hdcad.fem.torque import LAYER_MM, foundation_layer_lines

    theta = np.arange(2 * n) * np.pi / n
    radii = [r - LAYER_MM, r] + ([r + ring * k / 4 for k in range(1, 5)] if ring > 0 else [])
    corner = {(k, i): k * 2 * n + i + 1 for k in range(len(radii)) for i in range(2 * n)}
    first_mid = len(radii) * 2 * n + 1
    middle = {(k, i): first_mid + k * n + i // 2 for k in range(len(radii) - 1) for i in range(0, 2 * n, 2)}
    xy = [(R * np.cos(t), R * np.sin(t)) for R in radii for t in theta]
    xy += [(R * np.cos(t), R * np.sin(t)) for R in (0.5 * (u + v) for u, v in zip(radii, radii[1:])) for t in theta[::2]]
    rows = []
    for k in range(len(radii) - 1):  # corners inner i, outer i, outer i+1, inner i+1 (counter-clockwise): S2 outside
        rows.append([f"{k * n + e + 1}, {corner[k, 2 * e]}, {corner[k + 1, 2 * e]}, {corner[k + 1, (2 * e + 2) % (2 * n)]}, "
                     f"{corner[k, (2 * e + 2) % (2 * n)]}, {middle[k, 2 * e]}, {corner[k + 1, 2 * e + 1]}, "
                     f"{middle[k, (2 * e + 2) % (2 * n)]}, {corner[k, 2 * e + 1]}" for e in range(n)])  # fmt: skip
    outer = np.array([corner[len(radii) - 1, i] for i in range(2 * n)])
    surface = np.array([corner[1, i] for i in range(2 * n)])
    lines = ["*NODE, NSET=NALL"] + node_lines(np.array(xy)) + ["*ELEMENT, TYPE=CPE8, ELSET=BEARING"] + rows[0]
    lines += set_lines("*NSET, NSET=INNER", [corner[0, i] for i in range(2 * n)]) + set_lines("*NSET, NSET=SURFACE", surface)
    lines += foundation_layer_lines(foundation, 206e3, 0.3, b, tied=tied)
    if ring > 0:
        lines += ["*ELEMENT, TYPE=CPE8R, ELSET=RING"] + [e for row in rows[1:] for e in row]
        lines += ["*MATERIAL, NAME=STEEL", "*ELASTIC", "206000, 0.3", "*SOLID SECTION, ELSET=RING, MATERIAL=STEEL", f"{b:g}"]
    lines += ["*BOUNDARY", "INNER, 1, 2, 0.0", "*STEP", "*STATIC"] + loads(outer, theta, (len(radii) - 2) * n + 1)
    lines += ["*NODE PRINT, NSET=SURFACE", "U", "*END STEP", ""]
    (folder / "layer.inp").write_text("\n".join(lines))
    run_ccx(folder, "layer")
    u = next(iter(read_dat_nodes(folder / "layer.dat", surface, "displacements").values()))[:, :2]
    return theta, u[:, 0] * np.cos(theta) + u[:, 1] * np.sin(theta), -u[:, 0] * np.sin(theta) + u[:, 1] * np.cos(theta)


def _pressed(p: float, degrees: float, n: int = 360):
    """Load lines: a pressure p on the outer face's elements within +-degrees of the top."""
    return lambda outer, theta, first: ["*DLOAD"] + [
        f"{first + e}, P2, {p:.9g}" for e in range(n) if abs((e + 0.5) * 360.0 / n - 90.0) < degrees]


def test_the_balls_layer_is_a_winkler_foundation_tied_tangentially(tmp_path, ccx):
    """The layer that carries the elastic bearing in the loaded decks. Under a pressure p on an arc of +-30 deg it
    gives way by p / k inside the arc and not at all 30 deg outside it (Winkler's foundation: the balls act one
    by one); tied, under a uniform tangential traction tau it slides by tau LAYER_MM / (TIE_SHEAR G), a hundredth
    of what tau would press it radially or less: the tie carries the torque without adding compliance."""
    from hdcad.fem.torque import LAYER_MM, TIE_SHEAR

    k, p, r, b, n = 1100.0, 10.0, 25.0, 10.0, 360
    (tmp_path / "press").mkdir()
    theta, radial, _ = _layer_run(tmp_path / "press", _pressed(p, 30.0, n), k, r=r, b=b, n=n)
    top, outside = np.argmin(np.abs(theta - np.pi / 2)), np.argmin(np.abs(theta - np.pi / 6))
    assert radial[top] == pytest.approx(-p / k, rel=0.02)
    assert abs(radial[outside]) < 0.01 * p / k

    tau, length = 5.0, 2 * np.pi * r / n  # MPa; on the outer nodes by Simpson's weights of the quadratic edges
    weight = np.where(np.arange(2 * n) % 2 == 0, length / 3, 2 * length / 3) * tau * b

    def sheared(outer, theta, first):
        return ["*CLOAD"] + [f"{i}, {d}, {f:.9g}" for i, t, w in zip(outer, theta, weight)
                             for d, f in ((1, -w * np.sin(t)), (2, w * np.cos(t)))]  # fmt: skip

    (tmp_path / "slide").mkdir()
    _, _, tangential = _layer_run(tmp_path / "slide", sheared, k, r=r, b=b, n=n)
    assert np.median(tangential) == pytest.approx(tau * LAYER_MM / (206e3 / 2.6 * TIE_SHEAR), rel=0.05)
    assert np.median(tangential) < 0.01 * tau / k


def test_a_ring_on_the_free_layer_gives_way_as_hetenyis_beam_and_the_tie_stiffens_it(tmp_path, ccx):
    """The race and rim (1.8 mm of steel) on the balls' layer under a lobe's load P on +-1 deg at the top: with
    the layer free in shear (the bore held in the mean, write_deck's mean_bore) the ring's inside gives way by
    Hetenyi's P beta / (2 k), beta = (k / (4 E' I))^(1/4), E' = E / (1 - nu^2) in plane strain, within 10 % (the
    ring's curvature and the race's thickness); tied point by point to the cam it can only stretch to give way
    (hoop, E A / R^2 on every harmonic), which makes it at least 1.5 times stiffer: why the ratcheting run, where
    the bearing's give is part of the separation, holds the bore in the mean."""
    k, P, t, r, b, n = 1100.0, 12000.0, 1.8, 25.0, 10.0, 720
    arc = 2 * np.pi * (r + t) * 4 / n  # the four elements within 1 deg of the top
    given = {}
    for tied in (False, True):
        folder = tmp_path / f"tied-{tied}"
        folder.mkdir()
        theta, radial, _ = _layer_run(folder, _pressed(P / (arc * b), 1.0, n), k, tied=tied, ring=t, r=r, b=b, n=n)
        given[tied] = -radial[np.argmin(np.abs(theta - np.pi / 2))]
    EI = 206e3 / (1 - 0.3**2) * b * t**3 / 12
    beta = (k * b / (4 * EI)) ** 0.25
    assert given[False] == pytest.approx(P * beta / (2 * k * b), rel=0.10)
    assert given[True] < given[False] / 1.5


# --------------------------------------------------------------------------- the loop on the FE model

def _optimum_drive():
    from benchmarks.designs import face_optimum
    from hdcad.drive import Drive

    return Drive(face_optimum())


@pytest.fixture(scope="module")
def held(tmp_path_factory, ccx):
    """The rigid cam's hold, frictionless, up to the peak and back: one CalculiX run the next two tests share."""
    from hdcad.fem.windup import _ring_run

    path = np.array([0.0, 80.0, 120.0, 80.0, 0.0])
    return path, _ring_run(_optimum_drive(), tmp_path_factory.mktemp("held"), "held", path, 0.4, 0.0, None)


def test_a_return_to_zero_torque_is_settled_by_more_steps_at_the_same_load(tmp_path):
    """The deck's steps: the touch's two, one a level, and SETTLE_STEPS more at the same load (no new load, one
    increment) after each level that brings the torque back to zero; level_times names each level's last."""
    from hdcad.fem.torque import SETTLE_STEPS, TOUCH_STEPS, _build, _touch_rotation, _window, level_times, write_deck

    drive = _optimum_drive()
    teeth, g, spaces = _window(drive, 0.03)
    model = _build(drive, 1.0, teeth, spaces)
    levels = [0.0, 40.0, 0.0, -40.0, 0.0]
    write_deck(tmp_path / "w.inp", drive, model, levels, _touch_rotation(drive, g), 0.1, hold=True)
    steps = (tmp_path / "w.inp").read_text().split("*STEP")[1:]
    assert TOUCH_STEPS == 2 and len(steps) == TOUCH_STEPS + len(levels) + 2 * SETTLE_STEPS
    times = level_times(levels)
    assert times == [3.0, 4.0, 5.0 + SETTLE_STEPS, 6.0 + SETTLE_STEPS, 7.0 + 2 * SETTLE_STEPS]
    for t in (times[2], times[4]):  # a return to zero's settling steps, each ending at its time
        settling = steps[int(t) - SETTLE_STEPS : int(t)]
        assert all("*CLOAD" not in step and "*STATIC\n1.0, 1.0" in step for step in settling)
        assert "*CLOAD" in steps[int(t) - SETTLE_STEPS - 1]
    assert sum("*CLOAD" in step for step in steps) == len(levels)


@pytest.fixture(scope="module")
def halves():
    """The optimum's ring meshed whole and as the half ring (coarse), with its windowed teeth."""
    from hdcad.fem.torque import _build, _window

    drive = _optimum_drive()
    teeth, g, spaces = _window(drive, 0.03)
    return drive, g, _build(drive, 1.0, teeth, spaces), _build(drive, 1.0, teeth, spaces, half=True)


@pytest.mark.parametrize("z1", [100, 150, 160, 151])
def test_the_half_ring_is_cut_through_a_root_space_of_each_part_by_the_minor_axis(z1):
    """Each part's cut runs through the middle of a root space (the flexspline's spaces between its teeth at
    2 pi k / z1 from the major axis, the circular spline's at 2 pi k / z2) within a pitch of the minor axis, the
    two cuts within half a circular-spline pitch of each other, and the half kept holds the lobe on +y; an odd
    tooth count has no half-turn symmetry."""
    from types import SimpleNamespace

    from hdcad.fem.torque import half_ring_cuts

    z2 = z1 + 2
    cuts = half_ring_cuts(SimpleNamespace(gear=SimpleNamespace(z1=z1, z2=z2)))
    if z1 % 2:
        assert cuts is None
        return
    (fs, cs) = (math.atan2(d[0], d[1]) for d in cuts)  # polar angles from +y
    k1, k2 = fs * z1 / (2 * math.pi), cs * z2 / (2 * math.pi)
    assert k1 % 1 == pytest.approx(0.5) and abs(k2 - round(k2)) < 1e-9
    assert abs(fs - math.pi / 2) < 2 * math.pi / z1 and abs(fs - cs) <= math.pi / z2 + 1e-12
    for d in cuts:
        assert np.array([-d[1], d[0]]) @ [0.0, 1.0] > 0.99  # +y on its left


def test_the_half_rings_cut_meets_its_image_half_a_turn_on_node_for_node(halves):
    """Each part of the half ring ends on a cut through the axis whose two sides the meshes place node for node
    under the half turn; it holds half the whole ring's elements and contact faces, none of them on the cut."""
    from hdcad.fem.torque import half_turn_pairs

    drive, _, whole, half = halves
    for part, xy, tri, faces, cut in (("fs", half.fs_nodes, half.fs_tri, half.fs_faces, half.cuts[0]),
                                      ("cs", half.cs_nodes, half.cs_tri, half.cs_faces, half.cuts[1])):  # fmt: skip
        on = half.on_cut(part, xy)
        ahead, behind = half_turn_pairs(xy, on, cut)
        assert len(ahead) >= 3 and 2 * len(ahead) == on.sum()
        assert np.abs(xy[ahead] + xy[behind]).max() < 1e-9
        assert not half.on_cut(part, xy[tri[faces[:, 0], 3 + faces[:, 1]]]).any()
        assert np.all(xy @ np.array([-cut[1], cut[0]]) > -1e-9)  # all on the side of the upper lobe
    assert len(half.fs_tri) + len(half.cs_tri) == pytest.approx((len(whole.fs_tri) + len(whole.cs_tri)) / 2, rel=0.03)
    assert len(half.fs_faces) == pytest.approx(len(whole.fs_faces) / 2, rel=0.05)


def test_a_graded_mesh_coarsens_the_teeth_out_of_mesh_and_keeps_the_contact_faces():
    """The graded mesh (h 0.2): the teeth outside the contact window's sectors (and two pitches beyond) towards
    OUT_OF_MESH_SIZE times h, the windowed teeth's contact faces exactly the uniform mesh's, a fifth fewer
    elements or more."""
    from hdcad.fem.torque import OUT_OF_MESH_SIZE, _build, _lobe_angle, _polar, _window

    drive = _optimum_drive()
    teeth, _, spaces = _window(drive, 0.03)
    uniform, graded = (_build(drive, 0.2, teeth, spaces, half=True, graded=g) for g in (False, True))
    for part in ("fs", "cs"):
        faces = [getattr(m, f"{part}_nodes")[getattr(m, f"{part}_tri")[getattr(m, f"{part}_faces")[:, 0],
                                                                      3 + getattr(m, f"{part}_faces")[:, 1]]]
                 for m in (uniform, graded)]  # fmt: skip
        assert len(faces[0]) == len(faces[1]) > 0
        pairs = [m[np.lexsort(np.round(m, 6).T[::-1])] for m in faces]  # (x, y) pairs in the same order
        np.testing.assert_allclose(pairs[0], pairs[1], atol=1e-9)
    assert len(graded.fs_tri) + len(graded.cs_tri) < 0.8 * (len(uniform.fs_tri) + len(uniform.cs_tri))
    reach = np.abs(_lobe_angle(2 * np.pi * teeth / drive.gear.z1)).max()
    a, b, c = (graded.fs_nodes[graded.fs_tri[:, k]] for k in range(3))
    middle = (a + b + c) / 3
    side = np.sqrt(np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]))  # an element's size
    on_teeth = np.hypot(*middle.T) > drive.geometry.rf1 + 0.05
    away = np.abs(_lobe_angle(_polar(middle))) > reach + 10 * 2 * np.pi / drive.gear.z1
    # coarser by most of OUT_OF_MESH_SIZE: a tooth's own width (0.6 mm at its root) bounds its elements
    assert np.median(side[on_teeth & away]) > 0.7 * OUT_OF_MESH_SIZE * np.median(side[on_teeth & ~away])


def test_the_half_rings_deck_ties_the_cut_and_halves_the_torque(halves, tmp_path):
    """The half ring's deck: each free cut node's image tied to it (u(-x) = -u(x)) in both directions, none the
    cam holds or the clamp fixes; the torque and the hold spring halved (the rotation is the whole's); the bore
    held in the mean through points off the cut whose arcs make up the half turn."""
    from hdcad.fem.bearing import drive_foundation
    from hdcad.fem.torque import HOLD_SPRING, _touch_rotation, mean_turn_points, write_deck

    drive, g, whole, half = halves
    decks = {}
    for name, model in (("whole", whole), ("half", half)):
        write_deck(tmp_path / f"{name}.inp", drive, model, [0.0, 40.0], _touch_rotation(drive, g), 0.1,
                   drive_foundation(drive)[0], hold=True, mean_bore=True)  # fmt: skip
        decks[name] = (tmp_path / f"{name}.inp").read_text()
    text = decks["half"]
    ties = [tuple(int(v) for v in m.groups()) for m in re.finditer(r"^(\d+), ([12]), 1\.0, (\d+), \2, 1\.0$", text, re.M)]
    nodes = text.split("*NODE, NSET=NALL\n")[1].split("*")[0].splitlines()
    xy = {int(n): np.array([float(x), float(y)]) for n, x, y in (line.split(", ") for line in nodes)}
    assert ties and all(np.abs(xy[a] + xy[b]).max() < 1e-9 for a, _, b in ties)
    on_fs = half.on_cut("fs", half.fs_nodes).sum()
    on_cs = half.on_cut("cs", half.cs_nodes).sum() - np.isin(np.flatnonzero(half.on_cut("cs", half.cs_nodes)), half.outer).sum()
    layer = 2  # the layer's middle row under the bore's two cut corners (the inner row is held by the cam)
    assert len(ties) == 2 * (on_fs // 2 + on_cs // 2 + layer // 2)  # two directions each
    def loads(deck):
        lines = deck.splitlines()
        return [float(lines[i + 1].split(", ")[2]) for i, line in enumerate(lines) if line == "*CLOAD"]

    assert loads(text) == [0.0, 0.5 * 40e3] and loads(decks["whole"]) == [0.0, 40e3]
    assert f"{0.5 * HOLD_SPRING:.6e}" in text and f"{HOLD_SPRING:.6e}" in decks["whole"]
    points, weight, per_radian = mean_turn_points(drive, half)
    assert not half.on_cut("fs", half.fs_nodes[points]).any() and weight.sum() == pytest.approx(math.pi)
    at = np.sort(np.arctan2(*half.fs_nodes[points][:, ::-1].T) % (2 * np.pi))  # the cut runs along x: 0 to pi
    assert weight == pytest.approx(np.diff(np.concatenate([[0.0], (at[1:] + at[:-1]) / 2, [np.pi]])))
    assert per_radian == pytest.approx(mean_turn_points(drive, whole)[2], rel=1e-3)
    # on the rigid cam the bore's nodes are the held ones: their cut nodes are not tied again
    write_deck(tmp_path / "rigid.inp", drive, half, [0.0, 40.0], _touch_rotation(drive, g))
    rigid = [int(m.group(3)) for m in re.finditer(r"^(\d+), ([12]), 1\.0, (\d+), \2, 1\.0$",
                                                  (tmp_path / "rigid.inp").read_text(), re.M)]  # fmt: skip
    assert rigid and not np.isin(np.array(rigid) - 1, half.bore).any()


def test_the_half_rings_flank_forces_are_those_of_the_ring_it_stands_for(halves):
    """flank_forces on the half ring, under a field with the half-turn symmetry (the flexspline swollen into the
    circular spline's flanks and turned), equal those of the whole ring made of the half and its image: each
    tooth's force, the torque, each tooth's resultant on the circular spline and where it acts."""
    from hdcad.fem.torque import _Model, contact_penalty, flank_forces

    drive, _, _, half = halves
    z1 = drive.gear.z1
    turn = np.array([[math.cos(2e-4), -math.sin(2e-4)], [math.sin(2e-4), math.cos(2e-4)]])
    fs_moved, cs_moved = 1.002 * half.fs_nodes @ turn.T, half.cs_nodes

    def doubled(nodes, tri, faces):
        return np.concatenate([nodes, -nodes]), np.concatenate([tri, tri + len(nodes)]), \
            np.concatenate([faces, faces + [len(tri), 0]])  # fmt: skip

    fs, fs_tri, fs_faces = doubled(half.fs_nodes, half.fs_tri, half.fs_faces)
    cs, cs_tri, cs_faces = doubled(half.cs_nodes, half.cs_tri, half.cs_faces)
    whole = _Model(fs, fs_tri, cs, cs_tri, half.bore, half.outer, fs_faces, cs_faces, half.teeth, half.spaces)
    args = contact_penalty(drive), drive.sizes.face_width, z1
    on_half = flank_forces(half, fs_moved, cs_moved, *args)
    on_whole = flank_forces(whole, np.concatenate([fs_moved, -fs_moved]), np.concatenate([cs_moved, -cs_moved]), *args)
    assert on_whole.per_tooth.max() > 0 and abs(on_whole.torque_nm) > 1.0
    assert on_half.per_tooth == pytest.approx(on_whole.per_tooth, rel=1e-9, abs=1e-9)
    assert on_half.torque_nm == pytest.approx(on_whole.torque_nm, rel=1e-9)
    assert on_half.on_cs == pytest.approx(on_whole.on_cs, rel=1e-9, abs=1e-9)
    loaded = on_whole.per_tooth > 0
    np.testing.assert_allclose(on_half.acting_at[loaded], on_whole.acting_at[loaded], atol=1e-9)


@pytest.fixture(scope="module")
def on_balls(tmp_path_factory, ccx):
    """The ring on the balls, the bore held in the mean as the wind-up holds it, up and back to zero, without
    friction and with the default's 0.1: two CalculiX runs the next test shares."""
    from hdcad.fem.bearing import drive_foundation
    from hdcad.fem.windup import _ring_run

    drive = _optimum_drive()
    path = np.array([0.0, 40.0, 80.0, 40.0, 0.0])
    runs = {mu: _ring_run(drive, tmp_path_factory.mktemp(f"balls{mu}"), "balls", path, 0.4, mu, drive_foundation(drive)[0],
                          mean_bore=True) for mu in (0.0, 0.1)}  # fmt: skip
    return path, runs


@pytest.mark.slow
def test_on_the_balls_friction_opens_the_loop_and_the_ring_comes_back_where_no_flank_touches(on_balls):
    """On the elastic bearing, without friction, unloading retraces loading; with friction, the way down turns
    further at 40 N m, and at zero torque, where no flank touches, the ring is back at its free position (the
    settling steps after a return to zero: without them CalculiX's kept contact elements hold it off)."""
    path, runs = on_balls
    free, rough = runs[0.0]["rotation"], runs[0.1]["rotation"]
    assert free[2] > free[1] > 0
    assert abs(free[3] - free[1]) < 1e-3 * free[1] and abs(free[4]) < 1e-3 * free[1]
    assert rough[3] - rough[1] > 0.02 * rough[1]  # friction's loop
    assert runs[0.1]["in_contact"][4] == [] and abs(rough[4]) < 1e-3 * rough[1]


@pytest.mark.slow
def test_the_half_rings_wind_up_is_the_whole_rings(on_balls, tmp_path):
    """The same run on the whole ring, friction and the balls as the wind-up has them: the half ring turns as far
    at every level, through as many teeth, with the same flank forces and lobe loads, to the two meshes'
    difference."""
    from hdcad.fem.bearing import drive_foundation
    from hdcad.fem.windup import _ring_run

    drive = _optimum_drive()
    path, runs = on_balls
    half = runs[0.1]
    whole = _ring_run(drive, tmp_path, "whole", path, 0.4, 0.1, drive_foundation(drive)[0], mean_bore=True, half=False)
    assert half["half_ring"] and not whole["half_ring"]
    assert half["nodes"] < 0.55 * whole["nodes"]
    loaded = path != 0
    assert half["rotation"][loaded] == pytest.approx(whole["rotation"][loaded], rel=0.02)
    assert np.abs(half["rotation"][~loaded]).max() < 1e-3 * half["rotation"].max()
    for i in np.flatnonzero(loaded):
        assert abs(len(half["in_contact"][i]) - len(whole["in_contact"][i])) <= 2
        assert half["flanks"][i].torque_nm == pytest.approx(whole["flanks"][i].torque_nm, rel=0.02)
        assert half["flanks"][i].per_tooth.max() == pytest.approx(whole["flanks"][i].per_tooth.max(), rel=0.05)
        assert whole["lobe_loads"][i] == pytest.approx(half["lobe_loads"][i], rel=0.02)  # each lobe the half's


@pytest.mark.slow
def test_frictionless_loading_and_unloading_retrace_each_other_on_the_rigid_cam(held):
    """Without friction, on the rigid cam, the ring's rotation is a function of the torque: unloading meets
    loading at every level and the loop closes (no hysteresis) to the solver's tolerance."""
    _, run = held
    rot = run["rotation"]
    assert rot[2] > rot[1] > rot[0]
    assert abs(rot[3] - rot[1]) < 1e-3 * rot[1]
    assert abs(rot[4] - rot[0]) < 1e-3 * rot[1]
    assert run["in_contact"][1] == run["in_contact"][3]  # the same teeth carry the same torque both ways


@pytest.mark.slow
def test_a_rigid_bearing_reproduces_the_rigid_cam(held, tmp_path):
    """The bearing layer with a foundation far stiffer than the balls turns the ring as the rigid cam's hold does,
    through the same teeth (both tied to the cam point by point, without friction)."""
    from hdcad.fem.bearing import drive_foundation
    from hdcad.fem.windup import _ring_run

    drive = _optimum_drive()
    path, rigid = held
    stiff = _ring_run(drive, tmp_path, "stiff", path[:2], 0.4, 0.0, 1e3 * drive_foundation(drive)[0])
    assert stiff["rotation"][1] == pytest.approx(rigid["rotation"][1], rel=0.01)
    assert stiff["in_contact"][1] == rigid["in_contact"][1]


@pytest.mark.slow
def test_the_lobe_loads_on_the_balls_rise_with_the_torque_as_the_closed_form(tmp_path, ccx):
    """The bore's pressure on the elastic bearing, the bore held in the mean as the wind-up holds it, summed over
    a lobe's half of the ring (the half ring's): its rise from zero to the rated torque is
    MODEL.md 12.3's T/(2 R_c) tan(alpha_c) within 10 % (the FE spreads it over the teeth in contact, each at its
    own flank angle); at zero torque the toothed ring presses harder than the bare rim's ring force."""
    from hdcad.fem.bearing import drive_foundation
    from hdcad.fem.windup import _ring_run, lobe_load_check

    drive = _optimum_drive()
    path = np.array([0.0, 40.0, 80.0])
    run = _ring_run(drive, tmp_path, "lobes", path, 0.4, 0.0, drive_foundation(drive)[0], mean_bore=True)
    lobes = np.array(run["lobe_loads"])
    assert np.all(np.diff(lobes[:, 0]) > 0)
    check = lobe_load_check(drive, path, run["lobe_loads"], 80.0)
    assert abs(check["rise_agreement"]) < 0.1, check
    assert check["fe_at_zero_n"] > check["bare_rim_ring_force_n"]


# --------------------------------------------------------------------------- the command


@pytest.mark.parametrize("args, key", [
    (["--peak", "0"], "--peak"), (["--peak", "-5"], "--peak"), (["--levels", "1"], "--levels"),
    (["--friction", "-0.1"], "--friction"),
])  # fmt: skip
def test_bad_options_get_one_line_and_exit_2(tmp_path, args, key):
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "hdcad.cli", "stiffness", "templates/xb60-initial.toml", "-o", str(out),
                          *args], capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 2 and key in run.stderr and len(run.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_an_unknown_load_key_gets_one_line_and_exit_2(tmp_path):
    text = open("templates/xb60-initial.toml").read().replace("[load]", "[load]\nrated = 80", 1)
    (tmp_path / "bad.toml").write_text(text)
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "hdcad.cli", "stiffness", str(tmp_path / "bad.toml"), "-o", str(out)],
                         capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 2 and "load.rated" in run.stderr and len(run.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_the_load_section_reads_and_writes_back(tmp_path):
    from hdcad.model.design import DesignError, Load, design_to_dict, load_design

    design = load_design("templates/xb60-initial.toml")
    assert design.load == Load(**design_to_dict(design)["load"])
    with pytest.raises(DesignError, match="load.peak_torque"):
        text = open("templates/xb60-initial.toml").read()
        (tmp_path / "low.toml").write_text(text.replace("peak_torque = ", "peak_torque = 1 # "))
        load_design(tmp_path / "low.toml")
    assert json.loads(json.dumps(design_to_dict(design)["load"]))["rated_torque"] > 0


@pytest.fixture(scope="module")
def command(tmp_path_factory, ccx):
    """hdcad stiffness end to end on a coarse curve with the default flank friction (one run the tests below
    read): its folder, plot, stdout's JSON, and the staging folder's parent."""
    from benchmarks.designs import face_optimum
    from hdcad.model.design import write_design

    tmp = tmp_path_factory.mktemp("command")
    path = tmp / "optimum.toml"
    write_design(face_optimum(), path)
    out, plot = tmp / "stiffness", tmp / "windup.png"
    run = subprocess.run([sys.executable, "-m", "hdcad.cli", "stiffness", str(path), "--levels", "2", "--mesh-size", "0.4",
                          "--peak", "120", "-o", str(out), "--plot", str(plot), "--json"],
                         capture_output=True, text=True, timeout=1800)  # fmt: skip
    assert run.returncode == 0, run.stderr
    return tmp, out, plot, json.loads(run.stdout)


@pytest.mark.slow
def test_the_cup_in_torsion_agrees_with_the_tube_and_the_annular_plate(command):
    from hdcad.drive import Drive
    from hdcad.fem.twist import TWIST_AGREEMENT, closed_form
    from hdcad.model.design import load_design

    cup = command[3]["cup"]
    wall, diaphragm, both = closed_form(Drive(load_design(command[0] / "optimum.toml")))
    assert 1.1e5 < wall < 1.5e5  # the XB60's wall: t 0.3 mm, about 31 mm free
    assert cup["wall_nm_per_rad"] == pytest.approx(wall) and cup["closed_form_nm_per_rad"] == pytest.approx(both)
    assert abs(cup["agreement"]) <= TWIST_AGREEMENT and cup["passed"]
    assert cup["fe_nm_per_rad"] < wall  # the diaphragm twists in series


@pytest.mark.slow
def test_the_command_writes_the_curve_and_friction_opens_the_loop(command):
    """The JSON keys of the catalogue page, the summary and decks in the folder, the plot; friction opens a loop
    (on the way down the ring turns further); the teeth in contact never decrease with torque; the parts share the wind-up,
    and the balls' give takes a share of it beside the rigid bearing's."""
    tmp, out, plot, data = command
    for key in ("curve", "T1_nm", "T2_nm", "K1", "K2", "K3", "secant_stiffness_rated", "lost_motion_arcmin",
                "hysteresis_arcmin", "checks"):
        assert key in data, key
    for point in data["curve"]:
        assert {"torque_nm", "rotation_rad", "teeth_in_contact", "contact_share", "max_tooth_force_n",
                "compliance_share"} <= point.keys()
        assert point["bearing_lobe_load_n"] > 0  # the balls carry the ring at every level
    assert abs(data["checks"]["bearing_lobe_load"]["rise_agreement"]) < 0.2
    applied = [p["applied_nm"] for p in data["curve"]]
    rated = data["rated_torque_nm"]
    up_rated, down_rated = (i for i, t in enumerate(applied) if t == rated)
    loop = (data["curve"][down_rated]["rotation_rad"] - data["curve"][up_rated]["rotation_rad"]) * ARCMIN
    assert data["friction"] == 0.1 and loop > 0.01  # friction opens the loop: on the way down it turns further
    zeros = [p for p in data["curve"] if p["applied_nm"] == 0]
    assert all(p["teeth_in_contact"] == 0 for p in zeros)  # the optimum's backlash is open at every tooth
    # where no tooth touches, the ring is back at its free position (the settling steps), and the loop closes there
    assert all(abs(p["rotation_rad"] - zeros[0]["rotation_rad"]) < 1e-3 * data["curve"][up_rated]["rotation_rad"] for p in zeros)
    assert abs(data["hysteresis_arcmin"]) < 1e-3 * data["lost_motion_arcmin"]
    # the ways down turn further than the loading branches: the loop's mid-curve spans more than they do
    assert data["lost_motion_mid_curve_arcmin"] >= data["lost_motion_arcmin"] > 0
    assert data["checks"]["free_ring_torque_nm"] < 1e-4 * data["peak_torque_nm"]
    assert data["checks"]["cup_twist_passed"]
    path = np.array([p["applied_nm"] for p in data["curve"]])
    up = branches(path)["loading"]
    counts = [data["curve"][i]["teeth_in_contact"] for i in up]
    assert counts == sorted(counts) and counts[-1] > counts[1] > 0  # the teeth in contact never decrease
    from hdcad.drive import Drive
    from hdcad.model.design import load_design

    rb1 = Drive(load_design(tmp / "optimum.toml")).geometry.rb1
    for i in up:  # the flanks' normal forces carry the torque, friction's tangential forces a share of it
        point = data["curve"][i]
        if point["torque_nm"] >= data["rated_torque_nm"] / 2:
            assert 0.8 < point["flank_torque_nm"] / point["torque_nm"] < 1.03, point
            mean = point["torque_nm"] * 1e3 / (point["teeth_in_contact"] * rb1)  # N, along the line of action
            assert mean < point["max_tooth_force_n"] < 3 * mean, point
    easing = [i for i in range(1, len(path)) if abs(path[i]) < abs(path[i - 1])]
    for i in easing:  # the torque falls, friction resists the teeth's return: the flanks carry a little more
        point = data["curve"][i]
        if abs(point["torque_nm"]) >= data["rated_torque_nm"] / 2:
            assert 0.97 < point["flank_torque_nm"] / point["torque_nm"] < 1.15, point
    for point in data["curve"]:  # no contact, no torque: nothing holds the ring but the flanks
        if point["teeth_in_contact"] == 0:
            assert abs(point["torque_nm"]) < 2e-3 * data["peak_torque_nm"], point
    assert data["secant_stiffness_rated"] < data["cup"]["fe_nm_per_rad"]  # the cup twists in series
    for i in up[1:]:
        share = data["curve"][i]["compliance_share"]
        assert sum(share.values()) == pytest.approx(1.0, abs=1e-9) and all(v > 0 for v in share.values())
        assert share["bearing"] > 0.02  # the balls give way: the ring turns further than on the rigid bearing
    assert json.loads((out / "summary.json").read_text())["stiffness"]["K3"] == data["K3"]
    assert (out / "drive" / "windup.inp").exists() and plot.stat().st_size > 10_000
    assert not [p for p in tmp.iterdir() if p.name.startswith(".")]  # the staging folder is gone
