"""The ratcheting torque by finite elements (hdcad/MODEL.md 12.1): the circular spline held in the mean only,
the bearing's outer race as a body, the balls' foundation at the ride-over load, the torque read from a turned
spring; and the FE route against the closed form on three designs of different working depth."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from hdcad.drive import Drive
from benchmarks.designs import DEPTHS, face_optimum
from hdcad.model.design import load_design

FEASIBLE = ROOT / "tests" / "benchmarks" / "xb60-feasible.toml"
_design = face_optimum  # the face optimum, its teeth changed by DEPTHS' change: three working depths


def _equations(lines: list[str]) -> list[list[tuple[int, int, float]]]:
    """The terms of each *EQUATION in deck lines."""
    out, i = [], lines.index("*EQUATION") + 1
    while i < len(lines) and not lines[i].startswith("*"):
        count, terms = int(lines[i]), []
        i += 1
        while len(terms) < count:
            values = [v.strip() for v in lines[i].split(",") if v.strip()]
            terms += [(int(values[k]), int(values[k + 1]), float(values[k + 2])) for k in range(0, len(values), 3)]
            i += 1
        out.append(terms)
    return out


def test_the_mean_hold_stops_rigid_motion_and_leaves_the_ring_free_to_ovalize():
    from hdcad.fem.torque import mean_hold_lines

    n = 240
    theta = 2 * math.pi * np.arange(n) / n + 0.01
    R = 40.0
    xy = R * np.column_stack([np.sin(theta), np.cos(theta)])
    ids = np.arange(n) + 1001
    equations = _equations(mean_hold_lines(xy, ids))
    assert len(equations) == 3
    dependents = [eq[0][:2] for eq in equations]
    for k, eq in enumerate(equations):  # each dependent degree of freedom appears in its own equation only
        others = {t[:2] for j, other in enumerate(equations) if j != k for t in other}
        assert dependents[k] not in others
        assert len({t[:2] for t in eq}) == len(eq)

    def residuals(u):  # u: (n, 2) displacements; each equation's sum over its terms
        return np.array([sum(c * u[node - 1001, dof - 1] for node, dof, c in eq) for eq in equations])

    # polar angle from y towards x: radial (sin, cos), tangential (cos, -sin)
    radial = np.column_stack([np.sin(theta), np.cos(theta)])
    tangential = np.column_stack([np.cos(theta), -np.sin(theta)])
    shift_x, shift_y = np.tile([1.0, 0.0], (n, 1)), np.tile([0.0, 1.0], (n, 1))
    turn = R * tangential  # a turn of 1 rad, small
    oval = np.cos(2 * theta)[:, None] * radial - 0.5 * np.sin(2 * theta)[:, None] * tangential
    scale = [n, n, n * R * R]
    blocked = [abs(residuals(u)) / scale for u in (shift_x, shift_y, turn)]
    assert blocked[0][0] > 0.99 and blocked[1][1] > 0.99 and blocked[2][2] > 0.99
    # ovalization leaves the means at rest (to the one or two nodes each equation leaves out)
    assert np.all(np.abs(residuals(oval)) / scale < 3.0 / n)


def test_the_mean_turn_follows_the_output_and_leaves_the_bore_free_to_deform():
    """The bore held in the mean (write_deck's mean_bore): turned rigidly by the output's rotation it satisfies its
    equation; a shift or an ovalization, with the output at rest, leaves it satisfied too (the bore deforms
    freely on its balls); a turn of the bore without the output's does not."""
    from hdcad.fem.torque import mean_turn_lines

    n, R, rot = 180, 25.5, 9999
    theta = 2 * math.pi * np.arange(n) / n + 0.003
    xy = R * np.column_stack([np.cos(theta), np.sin(theta)])
    ids = np.arange(n) + 1
    per_radian = -1.0  # the output's rotation turns the bore backwards, as the cam's kinematics do in the deck
    (equation,) = _equations(mean_turn_lines(xy, ids, np.ones(n), rot, per_radian))
    assert len(equation) == 2 * n + 1 and len({t[:2] for t in equation}) == len(equation)
    assert equation[0][:2] == (int(np.argmax(xy[:, 0])) + 1, 2)

    def residual(u, turn):  # u: (n, 2) the bore's displacements, turn: the output's rotation
        return sum(c * (turn if node == rot else u[node - 1, dof - 1]) for node, dof, c in equation)

    radial = np.column_stack([np.cos(theta), np.sin(theta)])
    tangential = np.column_stack([-np.sin(theta), np.cos(theta)])
    scale = n * R * R
    assert abs(residual(-1e-3 * R * tangential, 1e-3)) < 1e-12 * scale  # turned with the output
    assert abs(residual(R * tangential, 0.0)) == pytest.approx(scale, rel=1e-9)  # turned alone: blocked
    shift = np.tile([0.3, -0.2], (n, 1))
    oval = np.cos(2 * theta)[:, None] * radial - 0.5 * np.sin(2 * theta)[:, None] * tangential
    assert abs(residual(shift, 0.0)) < 1e-9 * scale and abs(residual(R * oval, 0.0)) < 1e-9 * scale


@pytest.fixture(scope="module")
def ring():
    from hdcad.fem.torque import _build, _window

    drive = Drive(_design(0.0))
    teeth, g, spaces = _window(drive, 0.03)
    return drive, _build(drive, 0.6, teeth, spaces), g


def test_the_peaks_shape_reads_the_rings_openings_the_lobes_forces_and_the_depth_left(ring):
    """A made-up peak: the circular spline opened by 0.1 mm everywhere, the flexspline 0.05 mm inside the cam's
    no-load shape, and two teeth's flank forces of known radial and tangential parts. The rings' openings are
    read back, the lobes' forces and their centre, and the depth left at the axis tooth: h0 m less both
    openings."""
    from hdcad.fem.cam import bore_displacement
    from hdcad.fem.ratchet import peak_shape
    from hdcad.fem.torque import FlankForces

    drive, model, _ = ring
    z1, r_bore = drive.gear.z1, drive.gear.bore_diameter / 2

    def outwards(xy):
        return xy / np.hypot(*xy.T)[:, None]

    fs_dir, cs_dir = outwards(model.fs_nodes), outwards(model.cs_nodes)
    disp = np.vstack([bore_displacement(drive, r_bore * fs_dir) - 0.05 * fs_dir, 0.1 * cs_dir])
    fs_moved = model.fs_nodes + disp[: len(model.fs_nodes)]
    tips = np.flatnonzero(np.hypot(*model.fs_nodes.T) > np.hypot(*model.fs_nodes.T).max() - 1e-4)
    right = tips[(model.fs_nodes[tips, 0] > 0) & (model.fs_nodes[tips, 1] > 0)]
    corner = right[np.argmin(model.fs_nodes[right, 0])]
    # tooth 0 pushes with its tip corner on +x, by the upper lobe's axis; tooth z1/2 + 6 acts 6 pitches past the
    # lower lobe's
    teeth = [0, z1 // 2 + 6]
    acting_at = np.full((z1, 2), np.nan)
    acting_at[teeth[0]] = fs_moved[corner]
    acting_at[teeth[1]] = 31.5 * np.array([math.sin(math.pi + 6 * 2 * math.pi / z1), math.cos(math.pi + 6 * 2 * math.pi / z1)])
    phi = np.arctan2(acting_at[teeth, 0], acting_at[teeth, 1])
    radial, tangential = np.array([900.0, 300.0]), np.array([2000.0, 1000.0])
    on_cs = np.zeros((z1, 2))
    on_cs[teeth] = (radial[:, None] * np.column_stack([np.sin(phi), np.cos(phi)])
                    + tangential[:, None] * np.column_stack([np.cos(phi), -np.sin(phi)]))  # fmt: skip
    per_tooth = np.zeros(z1)
    per_tooth[teeth] = np.hypot(radial, tangential)
    flanks = FlankForces(per_tooth, 0.0, on_cs, acting_at)
    shape = peak_shape(drive, model, disp, flanks, teeth, 0.0, 2000.0)
    assert shape.cs_opening_mm == pytest.approx(0.1, abs=1e-9)
    assert shape.ball_load_n == pytest.approx(2000.0 * 0.05, rel=1e-4)  # the bore gives 0.05 mm all round
    assert shape.bore_give_mm == pytest.approx(0.05, abs=1e-6)
    assert shape.separation_mm == pytest.approx(0.15, abs=1e-6)
    assert shape.radial_n == pytest.approx(radial.sum() / 2, rel=1e-9)
    assert shape.tangential_n == pytest.approx(tangential.sum() / 2, rel=1e-9)
    first, six = math.degrees(phi[0]), 6 * 360 / z1
    assert shape.centre_deg == pytest.approx((first * 2000 + six * 1000) / 3000, rel=1e-6)
    assert (shape.first_deg, shape.last_deg) == pytest.approx((first, six), abs=1e-6)
    depth = float(drive.geometry.h0) * drive.gear.module
    assert shape.tip_overlap_mm == pytest.approx(depth - 0.15, abs=1e-3)


def test_the_datasheet_prints_the_fe_peaks_shape_beside_its_torque():
    from hdcad import datasheet
    from hdcad.fem.ratchet import FeRatchet, PeakShape

    drive = Drive(_design(0.0))
    sheet = datasheet.build(drive, None)
    shape = PeakShape(0.270, 0.089, 9350.0, 19000.0, -9.5, -42.0, 10.0, 0.041, 0.012, 6540.0)
    run = FeRatchet(1520.9, 0.01317, True, sheet["ratcheting_torque_nm"], ((0.0, 0.0), (0.01317, 1520.9)), 46, 0.1,
                    1136.0, 1000, 0.6, 60.0, 1209.0, shape, foundation_ball_load_n=6050.0)  # fmt: skip
    sheet["details"]["ratcheting_fe"] = run.to_json()
    printed = [line for line in datasheet.lines(sheet) if "at the FE's peak" in line]
    assert len(printed) == 1
    assert not [line for line in datasheet.lines(sheet) if "times its torque" in line]  # no path beside it
    along = dataclasses.replace(run, estimate_rotation_rad=0.0153, estimate_along=(0.84, 1.11)).to_json()
    sheet["details"]["ratcheting_fe"] = along
    by_fe = [line for line in datasheet.lines(sheet) if line.startswith("  ratcheting by FE:")]
    assert "at 15.30 mrad" in by_fe[0] and "0.84 to 1.11 times its torque" in by_fe[0], by_fe
    sheet["details"]["ratcheting_fe"] = run.to_json()
    depth = round(float(drive.geometry.h0) * drive.gear.module * 1e3)
    for part in ("opens 270 um", "gives 89 um", f"working depth's {depth} um", "9,350 N out", "19,000 N round",
                 "from -42 to +10 deg", "centre -9.5 deg", "most loaded tooth 41 um", "at the least 12 um"):
        assert part in printed[0], (part, printed[0])
    assert run.to_json()["peak_shape"]["separation_mm"] == pytest.approx(0.359)
    balls = [line for line in datasheet.lines(sheet) if "most loaded ball carries" in line]
    assert len(balls) == 1 and "6,540 N" in balls[0] and "secant at 6,050 N" in balls[0], balls
    assert not [line for line in datasheet.lines(sheet) if "rings under" in line]  # a run without the rings' check
    sheet["details"]["ratcheting_fe"] = dataclasses.replace(run, rings_nm=1490.0, rings_at_deg=12.7,
                                                            rings_scale=0.98).to_json()  # fmt: skip
    rings = [line for line in datasheet.lines(sheet) if "rings under" in line]
    assert len(rings) == 1 and "0.98 times" in rings[0] and "1,490 N m" in rings[0] and "+12.7 deg" in rings[0], rings
    # a peak found before the turn's short increments is said so; one found within them is not
    early = [line for line in datasheet.lines(sheet) if "short increments" in line]
    for before, said in ((True, 1), (False, 0)):
        sheet["details"]["ratcheting_fe"] = dataclasses.replace(run, peak_before_fine=before).to_json()
        assert len([line for line in datasheet.lines(sheet) if "short increments" in line]) == said, before
    assert early == []


def test_the_outer_race_is_a_ring_of_sb_on_the_foundations_layer(ring):
    from hdcad.fem.torque import LAYER_MM, RACE_ELEMENTS, bearing_layer

    drive, model, _ = ring
    r_bore = drive.gear.bore_diameter / 2
    sb = drive.gear.bearing_thickness
    first = len(model.fs_nodes) + len(model.cs_nodes) + 1
    xy, above, rings, depth = bearing_layer(drive, model, first, race=True)
    assert depth == pytest.approx(sb + LAYER_MM) and len(rings) == RACE_ELEMENTS + 1
    held = xy[: len(above)]  # the foundation's inner surface, the nodes the cam moves
    assert np.hypot(*held.T) == pytest.approx(np.full(len(held), r_bore - depth), abs=1e-9)
    everything = np.vstack([model.fs_nodes, model.cs_nodes, xy])  # deck numbers are 1-based

    def areas(quads):  # the corners' polygon (shoelace), positive counter-clockwise
        c = everything[quads[:, :4] - 1]
        return 0.5 * np.sum(c[..., 0] * np.roll(c[..., 1], -1, axis=1) - np.roll(c[..., 0], -1, axis=1) * c[..., 1], axis=1)

    assert all(len(quads) == len(rings[0]) and np.all(areas(quads) > 0) for quads in rings)
    race = areas(np.concatenate(rings[:-1])).sum()
    assert race == pytest.approx(math.pi * (r_bore**2 - (r_bore - sb) ** 2), rel=1e-3)
    # without the race, the layer alone, as the wind-up's
    xy, above, rings, depth = bearing_layer(drive, model, first)
    assert depth == pytest.approx(LAYER_MM) and len(rings) == 1


def test_the_ride_over_foundation_gives_each_ball_its_secant_at_the_estimates_load():
    """The layer's pressure acts at its middle radius r: a ball's share of it (2 pi r b / Z) is the ball's secant
    Q / (c Q^(2/3)) at the estimate's most loaded ball. The wind-up's layer, on the bore with no race under it,
    gives each ball its tangent at Stribeck's 5 F/Z: Hertz's secant goes as Q^(1/3) and its tangent is 1.5 times
    it, so the two foundations' ratio follows."""
    from hdcad.fem.bearing import LAYER_MM, bearing_of, drive_foundation, layer_radius
    from hdcad.fem.ratchet import ride_over_foundation
    from hdcad.model.sizes import cad_sizes
    from hdcad.strength.lobe_contact import lobe_in_contact
    from hdcad.strength.ratcheting import support_of

    drive = Drive(_design(0.0))
    support = support_of(drive.design, cad_sizes(drive.design))
    ride, Q = ride_over_foundation(drive)
    assert Q == pytest.approx(float(lobe_in_contact(support, drive.gear, drive.geometry).ball_load_n[0]), rel=1e-12)
    bearing, b = support.bearing, drive.sizes.face_width
    r = drive.gear.bore_diameter / 2 - drive.gear.bearing_thickness - LAYER_MM / 2
    assert layer_radius(drive, race=True) == pytest.approx(r, rel=1e-12)
    assert ride * 2 * math.pi * r * b / bearing.balls == pytest.approx(Q / bearing.approach(Q), rel=1e-9)
    rated, force, _ = drive_foundation(drive)
    q_rated = 5.0 * force / bearing_of(drive).balls
    # the wind-up's layer lies on the bore, with no race under it
    assert rated * 2 * math.pi * (r + drive.gear.bearing_thickness) * b / bearing.balls == pytest.approx(
        bearing.ball_stiffness(q_rated), rel=1e-9)
    assert ride / rated == pytest.approx((Q / q_rated) ** (1 / 3) / 1.5 * (r + drive.gear.bearing_thickness) / r, rel=1e-6)
    assert Q > q_rated  # the balls are loaded harder at the ride-over than at the rated torque


@pytest.mark.slow
def test_the_turned_spring_reads_the_torque_the_load_controlled_run_applies(ring, tmp_path, ccx):
    """The ring on the rigid cam, frictionless: turned to a rotation, the spring's torque; loaded by that torque,
    the same rotation (the two controls of one equilibrium)."""
    from hdcad.fem.calculix import read_dat_node_values, run_ccx
    from hdcad.fem.ratchet import _torque_curve
    from hdcad.fem.torque import _touch_rotation, write_deck

    drive, model, g = ring
    touch = _touch_rotation(drive, g)
    turned = touch + 1.5e-4
    rot, _ = write_deck(tmp_path / "turn.inp", drive, model, [], touch, turn_to=turned, turn_increment=1.0)
    run_ccx(tmp_path, "turn")
    _, rotation, torque = _torque_curve(tmp_path, "turn", rot)
    assert rotation[-1] == pytest.approx(turned - torque[-1] * 1e3 / 1e9, rel=1e-5)  # the spring's stretch
    T = float(torque[-1])
    assert 10.0 < T < 200.0
    rot, _ = write_deck(tmp_path / "load.inp", drive, model, [T], touch)
    run_ccx(tmp_path, "load")
    loaded = read_dat_node_values(tmp_path / "load.dat", rot, "displacements")
    assert loaded[max(loaded)][0] == pytest.approx(rotation[-1], rel=2e-3)


def _face_lengths(model, teeth, lo, hi, z1):
    """Chord lengths of the flexspline's contact faces on the given teeth whose both ends lie between radii lo, hi."""
    from hdcad.fem.torque import _nearest

    tri, faces = model.fs_tri, model.fs_faces
    a = model.fs_nodes[tri[faces[:, 0], faces[:, 1]]]
    b = model.fs_nodes[tri[faces[:, 0], (faces[:, 1] + 1) % 3]]
    middle = model.fs_nodes[tri[faces[:, 0], 3 + faces[:, 1]]]
    r = np.hypot(*np.stack([a, b], axis=1).transpose(2, 0, 1))
    keep = np.isin(_nearest(middle, z1), teeth) & (r.min(axis=1) >= lo) & (r.max(axis=1) <= hi)
    return np.hypot(*(b - a)[keep].T)


def test_the_ratchets_mesh_refines_the_tops_of_the_teeth_near_the_lobes(tmp_path):
    """The deck's flexspline faces over the working depth of the teeth within TIP_SECTOR_DEG of the axis are of the
    tip size; the teeth beyond, and the deck without the tip size, keep the teeth's size; the flanks below stay."""
    from hdcad.fem.ratchet import RATCHET_MESH_SIZE_MM, TIP_SECTOR_DEG, ratchet_deck

    drive = Drive(_design(0.2))
    z1, g = drive.gear.z1, drive.geometry
    top = (g.ra1 - float(g.h0) * drive.gear.module, g.ra1 + 1e-6)
    deck = ratchet_deck(drive, tmp_path / "fine.inp", RATCHET_MESH_SIZE_MM, 0.1, 0.1)
    plain = ratchet_deck(drive, tmp_path / "plain.inp", RATCHET_MESH_SIZE_MM, 0.1, None)
    from_axis = np.degrees(np.abs((2 * np.pi * np.arange(z1) / z1 + np.pi / 2) % np.pi - np.pi / 2))
    near, far = [0, z1 // 2, 20, z1 - 20], [int(k) for k in np.flatnonzero(from_axis > TIP_SECTOR_DEG + 5)[:4]]
    assert set(near) <= set(deck.refined.tolist()) and not set(far) & set(deck.refined.tolist())
    fine = _face_lengths(deck.model, near, *top, z1)
    assert len(fine) >= 4 * 12 and fine.max() < 0.15, (len(fine), fine.max())  # flanks and tips, a dozen a tooth
    for model, teeth in ((deck.model, far), (plain.model, near)):
        coarse = _face_lengths(model, teeth, top[0] - 0.3, top[1], z1)
        assert len(coarse) < len(fine) / 2 and np.median(coarse) > 0.2, (len(coarse), np.median(coarse))
    assert np.allclose(deck.model.cs_nodes, plain.model.cs_nodes, rtol=0, atol=1e-8)  # the CS's mesh is its own
    # both parts' tips are rounded: no node at the sharp outline's tip corners, and nodes along every round
    from hdcad.fem.ratchet import RATCHET_TIP_ROUND
    from hdcad.model.outline import Arc, Involute, rotate

    rho = RATCHET_TIP_ROUND * drive.gear.module
    for nodes, sharp, rounded in zip((deck.model.fs_nodes, deck.model.cs_nodes),
                                     (drive.flexspline_outline, drive.circular_spline_outline),
                                     drive.tip_rounded_outlines(rho)):  # fmt: skip
        turns = 2 * np.pi * np.arange(sharp.teeth) / sharp.teeth
        flanks = [seg for seg in sharp.segments if isinstance(seg, Involute)]
        tip = g.ra1 if sharp is drive.flexspline_outline else g.ra2
        corners = np.concatenate([rotate(np.stack([seg.point(tip) for seg in flanks]), a) for a in turns])
        gap = np.hypot(*(nodes[:, None, :] - corners[None]).T).min(axis=1)
        assert gap.min() > 0.1 * rho, gap.min()
        round_ = next(seg for seg in rounded.segments if isinstance(seg, Arc) and abs(seg.radius - rho) < 1e-12)
        centres = np.stack([rotate(np.array([round_.cx, round_.cy]), a) for a in turns])
        on_round = np.abs(np.hypot(*(nodes[:, None, :] - centres[None]).T) - rho) < 1e-7
        assert on_round.sum(axis=1).min() >= 3, on_round.sum(axis=1).min()  # ends and a middle, at least


def _ends(seg):
    """A segment's two end points and its unit tangents there, in its direction of travel."""
    from hdcad.model.outline import Arc

    if isinstance(seg, Arc):
        b = np.array([seg.beta0, seg.beta1])
        points = np.column_stack([seg.cx + seg.radius * np.sin(b), seg.cy + seg.radius * np.cos(b)])
        tangents = np.sign(seg.beta1 - seg.beta0) * np.column_stack([np.cos(b), -np.sin(b)])
        return points, tangents
    h = 1e-7 * np.sign(seg.r1 - seg.r0)
    points = seg.point(np.array([seg.r0, seg.r1]))
    tangents = seg.point(np.array([seg.r0 + h, seg.r1])) - seg.point(np.array([seg.r0, seg.r1 - h]))
    return points, tangents / np.hypot(*tangents.T)[:, None]


@pytest.mark.parametrize("part", ["flexspline", "circular_spline"])
def test_the_tip_round_is_an_arc_tangent_to_the_flank_and_the_tip_circle(part):
    """The ratcheting run's outlines: each tip corner is an arc of the round's radius whose ends meet the flank and
    the tip circle with their tangents, its centre the radius away from the flank and inside the tip circle; the
    outline stays closed; the tooth loses a sliver at each corner; a round wider than the tip is refused."""
    from hdcad.fem.ratchet import RATCHET_TIP_ROUND
    from hdcad.model.design import DesignError
    from hdcad.model.outline import Arc, Involute, circular_spline_outline, flexspline_outline

    drive = Drive(_design(0.0))
    m, g = drive.gear.module, drive.geometry
    rho = RATCHET_TIP_ROUND * m
    index = 0 if part == "flexspline" else 1
    sharp = (drive.flexspline_outline, drive.circular_spline_outline)[index]
    rounded = drive.tip_rounded_outlines(rho)[index]
    tip, tooth_side = (g.ra1, -1.0) if index == 0 else (g.ra2, +1.0)  # the round's centre inside the tooth
    rounds = [k for k, seg in enumerate(rounded.segments) if isinstance(seg, Arc) and abs(seg.radius - rho) < 1e-12]
    assert len(rounds) == 2 and len(rounded.segments) == len(sharp.segments) + 2
    segments = rounded.segments
    for k in rounds:
        seg = segments[k]
        assert abs(math.hypot(seg.cx, seg.cy) - (tip + tooth_side * rho)) < 1e-9  # tangent to the tip circle
        flank = next(s for s in segments[k - 1 : k + 2] if isinstance(s, Involute))
        assert abs(float(flank.distance(np.array([seg.cx, seg.cy]))) - rho) < 1e-9  # and to the flank
        for before, after in ((segments[k - 1], seg), (seg, segments[k + 1])):
            (_, end), (start, _) = _ends(before)[0], _ends(after)[0]
            (_, t_end), (t_start, _) = _ends(before)[1], _ends(after)[1]
            assert np.hypot(*(end - start)) < 1e-9 and np.hypot(*(t_end - t_start)) < 1e-6, (before, after)
    removed = sharp.area_sector() - rounded.area_sector()
    # the sliver between a corner of about 115 deg (90 deg and the tip's pressure angle) and its inscribed arc
    corner = math.radians(90.0 + 25.0)
    sliver = rho**2 * (1.0 / math.tan(corner / 2) - (math.pi - corner) / 2)
    assert 1.5 * sliver < tooth_side * -removed < 2.5 * sliver, (removed, sliver)  # two corners; FS area falls
    outline = (flexspline_outline, circular_spline_outline)[index]
    with pytest.raises(DesignError, match=f"{('FS', 'CS')[index]} tip round"):
        outline(drive.design, None, g, 2.0 * m)


@pytest.mark.slow
def test_the_ratchets_tip_corners_are_held_early_in_the_turn(tmp_path, ccx):
    """The deep design turned by 3 mrad (to about 350 N m), where its end teeth meet corner to flank: at every
    increment the flanks' normal forces read off the meshes carry the spring's torque less friction's share, and
    no tooth carries more than a lobe's share could; at the teeth's size alone the reading runs to several times
    the spring's (hdcad/MODEL.md 12.1)."""
    from hdcad.fem.calculix import read_frd_steps, run_ccx
    from hdcad.fem.ratchet import RATCHET_MESH_SIZE_MM, RATCHET_TIP_SIZE_MM, _torque_curve, ratchet_deck
    from hdcad.fem.torque import DRIVE_SPRING, flanks_in_contact

    drive = Drive(_design(0.2))
    deck = ratchet_deck(drive, tmp_path / "short.inp", RATCHET_MESH_SIZE_MM, drive.design.material.friction,
                        RATCHET_TIP_SIZE_MM, turn=3e-3, turn_increment=0.1, fine=(0.6, 0.1))  # fmt: skip
    run_ccx(tmp_path, "short")
    times, rotation, torque = _torque_curve(tmp_path, "short", deck.rot)
    assert len(times) >= 8 and torque[-1] > 250.0, torque
    # the curve runs on past the amplitude's knee, where the increments are short
    turned = rotation + torque * 1e3 / DRIVE_SPRING
    assert turned.min() < deck.fine_from < turned.max() and np.all(np.diff(rotation) > 0), (turned, deck.fine_from)
    steps = read_frd_steps(tmp_path / "short.frd", deck.nodes, times)
    for t, spring in zip(times, torque):
        flanks, teeth = flanks_in_contact(drive, deck.model, steps[t]["DISP"])
        assert 0.75 * spring < flanks.torque_nm < 1.05 * spring, (t, spring, flanks.torque_nm)
        lever = drive.geometry.r * 1e-3 * math.cos(math.radians(drive.gear.alpha_deg))
        assert flanks.per_tooth.max() < spring / lever / 2, (t, spring, flanks.per_tooth.max())


def test_the_turn_shortens_its_increments_from_its_fine_share_on(tmp_path):
    """The deck turns the output in one step, slowed past FINE_FROM of the turn by an amplitude: the step's
    longest increment turns TURN_INCREMENT of the turn before the knee and FINE_INCREMENT after it, from the
    touch to the turn's end."""
    from hdcad.fem.ratchet import FINE_FROM, FINE_INCREMENT, RATCHET_MESH_SIZE_MM, TURN_INCREMENT, TURN_PITCHES, ratchet_deck

    drive = Drive(_design(0.0))
    deck = ratchet_deck(drive, tmp_path / "turn.inp", RATCHET_MESH_SIZE_MM, 0.1, None)
    lines = (tmp_path / "turn.inp").read_text().splitlines()
    turn = TURN_PITCHES * 2 * math.pi / drive.gear.z1
    starts = [i for i, line in enumerate(lines) if line == "*STEP, NLGEOM, INC=5000"]
    assert len(starts) == 1
    body = lines[starts[0]: lines.index("*END STEP", starts[0])]
    longest = float(body[body.index("*STATIC") + 1].split(",")[3])
    i = body.index("*BOUNDARY, AMPLITUDE=TURN")
    assert body[i + 1].startswith(f"{deck.rot + 2}, 1, 1,")
    turn_to = float(body[i + 1].split(",")[3])
    t, a = np.array([float(v) for v in lines[lines.index("*AMPLITUDE, NAME=TURN") + 1].split(",")]).reshape(-1, 2).T
    turned = a * turn_to
    touch = turn_to - turn
    assert t[0] == 0 and t[-1] == 1 and turned[0] == pytest.approx(touch) and turned[-1] == pytest.approx(turn_to)
    assert turned[1] == pytest.approx(touch + FINE_FROM * turn) and turned[1] == pytest.approx(deck.fine_from)
    rates = np.diff(turned) / np.diff(t)  # rad per unit of step time, before and after the knee
    assert rates[0] * longest == pytest.approx(TURN_INCREMENT * turn)
    assert rates[1] * longest == pytest.approx(FINE_INCREMENT * turn)
    assert FINE_INCREMENT < TURN_INCREMENT


def test_fe_ratcheting_without_fe_is_refused_in_one_line(tmp_path):
    run = subprocess.run([sys.executable, "-m", "hdcad.cli", "datasheet", FEASIBLE, "--no-fe", "--fe-ratcheting", "-o",
                          tmp_path / "sheet"], capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 2
    assert len(run.stderr.strip().splitlines()) == 1 and "--fe-ratcheting" in run.stderr and "--no-fe" in run.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    """The FE ratcheting run of each working depth (one to two hours each here)."""
    from hdcad.fem.ratchet import fe_ratcheting

    folder = tmp_path_factory.mktemp("ratchet")
    return {name: (_design(change), fe_ratcheting(Drive(_design(change)), folder / name)) for name, change in DEPTHS.items()}


@pytest.mark.slow
def test_a_deeper_tooth_ratchets_later_by_fe(three, ccx):
    runs = [three[name][1] for name in ("shallow", "optimum", "deep")]
    depths = [float(Drive(three[name][0]).geometry.h0) for name in ("shallow", "optimum", "deep")]
    assert depths == sorted(depths) and len(set(depths)) == 3
    assert all(r.passed_peak for r in runs)  # each found its peak: the teeth rode over
    assert not any(r.peak_before_fine for r in runs)  # within the turn's short increments
    torques = [r.torque_nm for r in runs]
    assert torques == sorted(torques) and torques[0] < 0.95 * torques[-1], torques


@pytest.mark.slow
def test_the_flanks_carry_the_ratcheting_torque_in_the_solved_shape(three, ccx):
    """At the peak, the flanks' normal forces read off the deformed meshes carry the spring's torque: contact that
    CalculiX kept on faces the flanks had slid past would carry torque the meshes do not show. Friction's share
    (at most mu tan(alpha) of it) leaves a band about 1. It fails where the peak is held on faces the flexspline's
    points slid past within the increment, as the contact reaches the tips (hdcad/MODEL.md 12.1)."""
    for name, (_, run) in three.items():
        assert 0.6 < run.flank_share < 1.4, (name, run.torque_nm, run.flank_torque_nm)
        assert run.teeth_in_contact > 2


@pytest.mark.slow
def test_the_estimate_ranks_the_three_as_the_fe_does(three, ccx):
    runs = [three[name][1] for name in ("shallow", "optimum", "deep")]
    assert [r.analytic_nm for r in runs] == sorted(r.analytic_nm for r in runs)


@pytest.mark.slow
def test_the_estimates_rings_under_the_fes_own_forces_ride_over_where_the_fe_does(three, ccx):
    """The estimate's rings and ride-over (strength.ratcheting.rings_ride_over), loaded with the FE's flank forces at
    its peak (friction in, fe_rings) and scaled until a tooth reaches its whole depth: the first is the FE's
    foremost tooth in contact, at a scale within a fifth of 1 (the FE's tooth stands a few micrometres short of
    its depth, on its rounds). What parts the estimate from the FE is then the load's sharing at the front."""
    for name, (_, run) in three.items():
        assert run.rings_at_deg == pytest.approx(run.shape.last_deg, abs=0.5), (name, run.rings_at_deg, run.shape)
        assert 0.8 < run.rings_scale < 1.2, (name, run.rings_scale, run.rings_nm, run.torque_nm)


@pytest.mark.slow
def test_the_estimates_path_follows_the_fes_curve(three, ccx):
    """The lobe wound up tooth by tooth (lobe_in_contact's path) against the FE's turn: at the FE's rotations, from
    a fifth of its peak torque up to its peak, the estimate's torque within a quarter of the FE's; the estimate's
    peak comes at a larger wind-up, its front past the FE's (hdcad/MODEL.md 12.1)."""
    for name, (_, run) in three.items():
        low, high = run.estimate_along
        assert 0.75 < low <= high < 1.25, (name, run.estimate_along)
        assert run.estimate_rotation_rad > run.rotation_rad, (name, run.estimate_rotation_rad, run.rotation_rad)
        assert run.estimate_front_deg < run.shape.last_deg, (name, run.estimate_front_deg, run.shape.last_deg)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the estimate's foremost tooth sheds its load where the tips' rounds meet; the"
                   " FE's holds on its flattened rounds, pushing the parts apart steeply, and its lobe goes first: the"
                   " estimate stands above the FE by more than 15 % (hdcad/MODEL.md 12.1)")
def test_the_estimate_meets_the_fe_within_15_percent(three, ccx):
    for name, (_, run) in three.items():
        assert abs(run.agreement) <= 0.15, (name, run.torque_nm, run.analytic_nm)


def test_the_run_ends_on_a_fall_that_holds_not_on_a_wiggle():
    """The turn is ended once the torque has stayed PEAK_DROP below its peak over PEAK_HELD_TURN of the turn: a dip
    of the contact's re-pairing that recovers sooner lets it go on, however many short increments it spans; the
    result still counts one fall as past the peak."""
    from hdcad.fem.ratchet import PEAK_DROP, PEAK_HELD_TURN, TURN_PITCHES, _past_peak

    held = PEAK_HELD_TURN * TURN_PITCHES * 2 * math.pi / 150
    dip = 1.0 - 1.5 * PEAK_DROP
    step = held / 6  # short increments: the dip below spans five of them, less than the hold
    rotation = step * np.arange(12)
    wiggle = [100.0, 150.0, 160.0] + [160.0 * dip] * 5 + [165.0, 170.0, 171.0, 172.0]
    assert not _past_peak(rotation, wiggle) and not _past_peak(rotation, wiggle, held)  # the dip came before the peak
    once = [100.0, 150.0, 160.0] + [160.0 * dip] * 5 + [160.0, 159.0, 158.0, 158.0]
    assert _past_peak(rotation, once) and not _past_peak(rotation, once, held)
    fall = [100.0, 150.0, 160.0] + [160.0 * dip] * 9
    assert not _past_peak(rotation[:9], fall[:9], held) and _past_peak(rotation, fall, held)
    assert not _past_peak([0.0], [160.0]) and not _past_peak([], [])
