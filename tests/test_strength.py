"""What the drive carries (hdcad/MODEL.md 12): each closed form against a hand-computed case or a published
figure, the buckling FE against its closed form, the datasheet's command, and the optimizers' g9 and g10."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from conftest import ROOT
from hdcad.drive import Drive
from hdcad.model.angular import ARCSEC
from hdcad.model.design import design_from_dict, design_to_dict, load_design
from hdcad.model.optimize import optimize
from hdcad.strength.buckling import buckling_stress, buckling_torque
from hdcad.strength.fatigue import (RootLoad, fatigue_safety, goodman_safety, infinite_life_torque,
                                    notch_sensitivity, ring_root_stresses, yield_torque)  # fmt: skip
from hdcad.strength.life import dynamic_rating, l10_hours, load_for_life
from hdcad.strength.ratcheting import (axis_load_torque, ball_load, contact_angle, ratcheting_torque, ride_over_load,
                                       separation, support_of)  # fmt: skip

FEASIBLE = ROOT / "tests" / "benchmarks" / "xb60-feasible.toml"


def hdcad(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hdcad.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd or ROOT)  # fmt: skip


# --------------------------------------------------------------------------- fatigue


def test_goodman_on_a_hand_computed_case():
    """sigma_a 150, sigma_m 200 MPa against S_e 356, S_u 980: 1/n = 0.421348 + 0.204082 = 0.625430, n = 1.59890."""
    assert goodman_safety(150.0, 200.0, 356.0, 980.0) == pytest.approx(1.59890, abs=5e-5)
    assert goodman_safety(150.0, -200.0, 356.0, 980.0) == pytest.approx(356.0 / 150.0)  # a compressive mean: none


def test_the_root_load_of_a_hand_made_case_and_its_torques():
    """Bending +60/-50 MPa, a tooth's 0.5 MPa and the rim's shear 0.2 MPa per N m. At 100 N m: max 110, min -50,
    sigma_a 80, mean 30 with tau 20: sigma_m = sqrt(900 + 1200) = 45.826; 1/n = 0.224719 + 0.046761, n = 3.6835."""
    load = RootLoad(np.float64(60.0), np.float64(-50.0), np.float64(0.5), 0.2, 1.0)
    sa, sm = load.stresses(100.0)
    assert (float(sa), float(sm)) == pytest.approx((80.0, math.sqrt(2100.0)), rel=1e-12)
    material = load_design(FEASIBLE).material
    assert float(fatigue_safety(load, 100.0, material)) == pytest.approx(3.6835, abs=5e-4)
    T = float(infinite_life_torque(load, material, 1.5))
    assert float(fatigue_safety(load, T, material)) == pytest.approx(1.5, rel=1e-6)
    assert float(fatigue_safety(load, 1.01 * T, material)) < 1.5 < float(fatigue_safety(load, 0.99 * T, material))
    Ty = float(yield_torque(load, material))  # sqrt((60 + 0.5 T)^2 + 3 (0.2 T)^2) = 835
    assert math.hypot(60 + 0.5 * Ty, math.sqrt(3) * 0.2 * Ty) == pytest.approx(material.yield_strength, rel=1e-6)


def test_ring_theorys_root_stresses_bend_out_at_the_major_axis_and_in_at_the_minor():
    drive = Drive.from_file(FEASIBLE)
    major, minor = ring_root_stresses(drive.geometry, drive.gear, drive.material)
    assert major > 0 > minor
    # MODEL.md 7's ring-theory stress is the larger of the two magnitudes
    from hdcad.model.stress import ring_bending_stress

    assert max(abs(major), abs(minor)) == pytest.approx(float(ring_bending_stress(drive.gear, drive._geometry,
                                                                                  drive.material)[0]), rel=1e-12)  # fmt: skip


def test_notch_sensitivity_is_shigleys_for_a_steel_of_980_mpa():
    """S_ut 142.1 kpsi: sqrt(a) = 0.246 - 0.43776 + 0.30500 - 0.07666 = 0.03658 sqrt(in); r = 0.1 mm = 0.003937 in,
    sqrt(r) = 0.062746: q = 1/(1 + 0.5830) = 0.6317."""
    assert notch_sensitivity(980.0, 0.1) == pytest.approx(0.6317, abs=5e-4)
    assert notch_sensitivity(980.0, 1.0) > notch_sensitivity(980.0, 0.1)  # a larger fillet feels more of K_t


# --------------------------------------------------------------------------- the bearing's life


def test_iso_281_rates_a_6205_as_its_makers_do():
    """SKF 6205-2RS JEM: 9 balls of 0.3126 in on a pitch diameter of 1.537 in (the Case Western Reserve University
    bearing data centre's drive-end bearing). NSK, NTN and Schaeffler list its C_r as 14.0 kN (ISO 281); SKF's own
    14.8 kN uses its higher rating factor."""
    C = dynamic_rating(9, 0.3126 * 25.4, 1.537 * 25.4)
    assert C == pytest.approx(14000.0, rel=0.01)


def test_l10_of_a_hand_computed_case_and_its_inverse():
    """C/P = 10 is 1000 million revolutions a zone; two zones 1000 2^(-0.9) = 535.887; at 1000 rpm and z1 = 100 the
    rings turn 1000 x 1.02 rpm against each other: 535.887e6 / (60 x 1020) = 8756.3 h."""
    assert float(l10_hours(14000.0, 1400.0, 1000.0, 100)) == pytest.approx(8756.3, abs=0.5)
    assert load_for_life(14000.0, 8756.3, 1000.0, 100) == pytest.approx(1400.0, rel=1e-4)


# --------------------------------------------------------------------------- ratcheting


def test_the_ride_over_load_separates_the_parts_by_the_working_depth():
    drive = Drive.from_file(FEASIBLE)
    support = support_of(drive.design, drive.sizes)
    depth = drive.geometry.h0 * drive.gear.module
    P = float(ride_over_load(support, depth, drive.geometry.rf2))
    assert float(separation(support, P, drive.geometry.rf2)) == pytest.approx(depth, rel=1e-9)


def test_a_stiffer_circular_spline_leaves_the_balls_hertz_law():
    """As the CS ring grows stiff, with the load on one ball, delta -> c P^(2/3): P -> (depth / c)^(3/2) from below,
    the ring's share of the separation falling to a few per cent (its hoop's stretch, P R / (pi E b t), keeps
    some: R / t stays about a half as the outside grows)."""
    drive = Drive.from_file(FEASIBLE)
    base = support_of(drive.design, drive.sizes)
    c = base.bearing.approach(1.0)
    loads = []
    for outer in (40.0, 100.0, 1000.0):
        support = replace(base, cs_outer_radius=outer)
        P = float(ride_over_load(support, 0.4, drive.geometry.rf2))
        assert float(ball_load(support, P)) == P  # the load lands on one ball
        loads.append(P)
    assert loads[0] < loads[1] < loads[2] < (0.4 / c) ** 1.5
    ring_share = [1.0 - c * P ** (2 / 3) / 0.4 for P in loads]
    assert ring_share[0] > ring_share[1] > ring_share[2] and ring_share[2] < 0.03


def test_a_load_spread_over_balls_solves_hetenyis_beam():
    """Where a stiff race spreads the load, the ball under it takes P beta s / 2 with beta of the balls' secant
    foundation at that very load."""
    drive = Drive.from_file(FEASIBLE)
    support = replace(support_of(drive.design, drive.sizes), rim_thickness=6.0)  # a thick ring: beta s / 2 < 1
    c, s, EI = support.bearing.approach(1.0), support.ball_spacing, support.bending_stiffness
    P = 2000.0
    Q = float(ball_load(support, P))
    beta = (Q ** (1 / 3) / (c * s) / (4 * EI)) ** 0.25
    assert Q < P and Q == pytest.approx(P * beta * s / 2, rel=1e-9)


def _free_ring(folder, R: float, t: float, b: float, loads, n: int = 360, row: int = 1, turns: bool = False):
    """A free thin ring (two rows of CPS8 plane-stress quadrilaterals through t about radius R, face width b) held in
    the mean only (torque.mean_hold_lines on its middle circle), under point loads on one circle of its nodes (row
    0 its inside, 1 its middle, 2 its outside): loads is [(angle from x, radial N outwards, tangential N
    anticlockwise)]. Returns that circle's angles and radial displacements (and, with turns, its tangential ones,
    anticlockwise)."""
    from hdcad.fem.calculix import node_lines, read_dat_nodes, run_ccx, set_lines
    from hdcad.fem.torque import mean_hold_lines

    theta = np.arange(2 * n) * np.pi / n
    radii = [R - t / 2, R, R + t / 2]
    corner = {(k, i): k * 2 * n + i + 1 for k in range(3) for i in range(2 * n)}
    first_mid = 3 * 2 * n + 1
    middle = {(k, i): first_mid + k * n + i // 2 for k in range(2) for i in range(0, 2 * n, 2)}
    xy = [(r * np.cos(a), r * np.sin(a)) for r in radii for a in theta]
    xy += [(r * np.cos(a), r * np.sin(a)) for r in (R - t / 4, R + t / 4) for a in theta[::2]]
    rows = [f"{k * n + e + 1}, {corner[k, 2 * e]}, {corner[k + 1, 2 * e]}, {corner[k + 1, (2 * e + 2) % (2 * n)]}, "
            f"{corner[k, (2 * e + 2) % (2 * n)]}, {middle[k, 2 * e]}, {corner[k + 1, 2 * e + 1]}, "
            f"{middle[k, (2 * e + 2) % (2 * n)]}, {corner[k, 2 * e + 1]}" for k in range(2) for e in range(n)]  # fmt: skip
    mid = np.array([corner[1, i] for i in range(2 * n)])
    on = np.array([corner[row, i] for i in range(2 * n)])
    lines = ["*NODE, NSET=NALL"] + node_lines(np.array(xy)) + ["*ELEMENT, TYPE=CPS8, ELSET=RING"] + rows
    lines += set_lines("*NSET, NSET=MIDDLE", mid) + set_lines("*NSET, NSET=LOADED", on)
    lines += mean_hold_lines(np.array(xy)[mid - 1], mid)
    lines += ["*MATERIAL, NAME=STEEL", "*ELASTIC", "206000, 0.3", "*SOLID SECTION, ELSET=RING, MATERIAL=STEEL", f"{b:g}"]
    lines += ["*STEP", "*STATIC", "*CLOAD"]
    for angle, radial, tangential in loads:
        node = on[int(np.argmin(np.abs((theta - angle + np.pi) % (2 * np.pi) - np.pi)))]
        fx = radial * np.cos(angle) - tangential * np.sin(angle)
        fy = radial * np.sin(angle) + tangential * np.cos(angle)
        lines += [f"{node}, 1, {fx:.9g}", f"{node}, 2, {fy:.9g}"]
    lines += ["*NODE PRINT, NSET=LOADED", "U", "*END STEP", ""]
    (folder / "ring.inp").write_text("\n".join(lines))
    run_ccx(folder, "ring")
    u = next(iter(read_dat_nodes(folder / "ring.dat", on, "displacements").values()))[:, :2]
    radial = u[:, 0] * np.cos(theta) + u[:, 1] * np.sin(theta)
    return (theta, radial, u[:, 1] * np.cos(theta) - u[:, 0] * np.sin(theta)) if turns else (theta, radial)


@pytest.mark.parametrize("load", ["radial", "tangential"])
def test_the_circular_splines_ring_meets_roark_and_the_thin_rings_series_by_fe(tmp_path, ccx, load):
    """The ratcheting estimate's circular spline against CalculiX's free ring: under two opposite radial loads it
    opens at them by 1 / k_cs (Roark's ring and its hoop's stretch), and all round as ring_opening's series, within
    1 % of its largest opening. Under two opposite tangential loads, as the flanks put on it, it opens ahead of them
    and closes behind, by the series' tangential part (MODEL.md 12.1). The ring is narrow (b = t / 10) so that its plane-stress elements are in plane
    stress: a ring as wide as the circular spline's bends as a plate does, by E / (1 - nu^2)."""
    from hdcad.strength.ratcheting import Support, cs_ring_stiffness, ring_opening

    R, t, b, E = 36.0, 1.5, 0.15, 206000.0
    F_r, F_t = (0.1, 0.0) if load == "radial" else (0.0, 0.1)
    at = np.pi / 2
    theta, radial = _free_ring(tmp_path, R, t, b, [(at, F_r, F_t), (at + np.pi, F_r, F_t)])
    series = ring_opening((theta - at)[None, :], [[0.0]], [[F_r]], [[F_t]], R, E * b * t**3 / 12.0, 0.0, E * b * t)[0]
    assert np.max(np.abs(radial - series)) < 0.01 * np.max(np.abs(series))
    if load == "radial":
        ring = Support(None, b, 0.0, 0.0, R + t / 2, E, 0.0)
        under = radial[np.argmin(np.abs(theta - at))]
        assert under == pytest.approx(F_r / float(cs_ring_stiffness(ring, R - t / 2)), rel=0.01)
    else:
        ahead, behind = np.argmin(np.abs(theta - at - 0.3)), np.argmin(np.abs(theta - at + 0.3))
        assert radial[ahead] > 0 > radial[behind]


def test_the_lobe_ratchets_where_roarks_ring_and_the_balls_take_the_working_depth():
    """The lobe's load at one point of the axis: its radial part P = F_t tan(alpha_c - rho) separates the
    parts by the ball's approach, Roark's two opposite loads on the circular spline's ring and the ring's hoop
    stretch, P R / (pi E b t); the teeth ride over where that is the working depth."""
    from scipy.optimize import brentq

    from hdcad.strength.ratcheting import RING_COMPLIANCE, contact_radius

    drive = Drive.from_file(FEASIBLE)
    support, geo, m = support_of(drive.design, drive.sizes), drive.geometry, drive.gear.module
    t = support.cs_outer_radius - geo.rf2
    R = 0.5 * (support.cs_outer_radius + geo.rf2)
    E, b = support.E_mpa, support.face_width
    ring = RING_COMPLIANCE * R**3 / (E * b * t**3 / 12) + R / (math.pi * E * b * t)

    def separation_at(P):
        return support.approach_constant * float(ball_load(support, P)) ** (2 / 3) + P * ring

    P = brentq(lambda P: separation_at(P) - geo.h0 * m, 1.0, 1e6, xtol=1e-9)
    wedge = math.tan(float(contact_angle(geo, m)) - math.atan(support.friction))
    expected = 2 * P / wedge * float(contact_radius(geo, m)) / 1e3
    assert float(axis_load_torque(support, geo, m)) == pytest.approx(expected, rel=1e-7)


def test_the_rings_series_meets_roark_and_hetenyi():
    """ring_opening against closed forms: a free ring under two opposite radial loads opens at them by
    (pi/8 - 1/pi) P R^3 / (E I) plus its hoop's stretch P R / (pi E A), and closes at right angles to them by
    (1/pi - 1/4) P R^3 / (E I) less that stretch (Roark, table 9.2 case 1); a ring on a foundation stiff enough
    that the bending dies out within a small arc gives under a load Hetenyi's infinite beam, P beta / (2 k) with
    beta = (k / (4 E I))^(1/4) (the series is the trapezoid rule of the beam's Fourier integral); a tangential
    load's opening is odd about it."""
    from hdcad.strength.ratcheting import ring_opening

    R, EI, EA, P = 30.0, 2.0e6, 4.0e6, 1000.0
    free = ring_opening([[0.0, np.pi / 2]], [[0.0]], [[P]], [[0.0]], R, EI, 0.0, EA)[0]
    hoop = P * R / (np.pi * EA)
    assert free[0] == pytest.approx((np.pi / 8 - 1 / np.pi) * P * R**3 / EI + hoop, rel=1e-4)
    assert free[1] == pytest.approx(-(1 / np.pi - 0.25) * P * R**3 / EI + hoop, rel=1e-4)
    k = 4 * EI * (20.0 / R) ** 4  # beta R = 20: the rim bends over a fifth of a radian
    beta = (k / (4 * EI)) ** 0.25
    # the beam has no hoop: with the ring's free to stretch, its uniform mode is the foundation's alone
    founded = ring_opening([[0.0]], [[0.0]], [[P]], [[0.0]], R, EI, k, 0.0)[0, 0]
    assert founded == pytest.approx(P * beta / (2 * k), rel=0.01)
    twist = ring_opening([[-0.2, 0.0, 0.2]], [[0.0]], [[0.0]], [[P]], R, EI, 0.0, EA)[0]
    assert twist[1] == pytest.approx(0.0, abs=1e-12) and twist[2] == pytest.approx(-twist[0]) and twist[2] > 0


def test_a_lobe_held_on_the_axis_alone_is_the_closed_forms():
    """ride_over with the whole load on the axis and no tangential part is the closed forms' lobe (Roark's ring and
    Hetenyi's rim on the balls, ride_over_load): the lobe's load within 1.5 %, the most loaded ball's within 5 %,
    what the rim's curvature and its hoop's stretch, which the straight beam has not, make of it."""
    from hdcad.strength.ratcheting import ride_over

    drive = Drive.from_file(FEASIBLE)
    geo, m = drive.geometry, drive.gear.module
    # a rim that spreads the load over the balls (beta s / 2 < 1), as Hetenyi's beam of the closed form has it
    support = replace(support_of(drive.design, drive.sizes), rim_thickness=2.0)
    at = -np.linspace(0.0, np.pi / 2, 96)[None, :]
    share = np.zeros_like(at)
    share[0, 0] = 1.0
    depth = float(geo.h0) * m
    depths = np.where(share > 0, depth, 0.0)  # the axis alone engaged
    P, Q, cs, fs = ride_over(support, at, share, 0.0 * share, depths, np.array([geo.rf2]))
    assert cs[0, 0] + fs[0, 0] == pytest.approx(depth, rel=1e-9)
    closed = float(ride_over_load(support, depth, geo.rf2))
    assert float(ball_load(support, closed)) < closed
    assert float(P[0]) == pytest.approx(closed, rel=0.015)
    assert float(Q[0]) == pytest.approx(float(ball_load(support, P[0])), rel=0.05)


def test_the_tips_stand_where_the_drives_kinematics_puts_its_teeth():
    """tip_overlaps (the compiled kernel) against CamKinematics.tooth_placements (the drive's teeth in the fixed
    frame): each tooth's tip at its effective radius at the same polar angle and radius."""
    from hdcad.model.meshing import tip_overlaps

    drive = Drive.from_file(FEASIBLE)
    geo, kin = drive.geometry, drive.kinematics
    cam = kin.tooth_cam_angles(0.0)
    cam = cam[(cam <= 0) & (cam > -np.pi / 2)]
    x, y, axis = kin.tooth_placements(0.0, cam).T
    lift = geo.ra1_eff - geo.r
    tip_x, tip_y = x + lift * np.sin(axis), y + lift * np.cos(axis)
    angle, overlap = tip_overlaps(drive.gear, geo, cam)
    assert angle[0] == pytest.approx(np.arctan2(tip_x, tip_y), abs=1e-9)
    assert overlap[0] == pytest.approx(np.hypot(tip_x, tip_y) - min(geo.ra2, geo.ra2_eff), abs=1e-9)
    assert overlap[0, np.argmax(cam)] > 0 > overlap[0, np.argmin(cam)]


@pytest.mark.parametrize("row", [0, 2], ids=["inside", "outside"])
def test_a_ring_loaded_off_its_middle_meets_calculix(tmp_path, ccx, row):
    """The lobe's rings (lobe_contact._add_ring) read and load at the teeth's contact, off the ring's middle radius
    by z: against CalculiX's free ring (R / t = 9) loaded and read on its inside or its outside, by two opposite
    radial loads and by two opposite tangential ones, the radial and the tangential displacements all round
    within 3 % and 6 % of their largest. Read at the middle instead (z = 0), the tangential displacement under the
    tangential loads misses by more than a fifth: the loads' and the points' offsets each bring 1 - (n^2 - 1) z/R
    to mode n."""
    from hdcad.strength.lobe_contact import _add_ring, _mode_tables

    R, t, E = 36.0, 4.0, 206000.0
    b, z, at = t / 10, (row - 1) * t / 2, np.pi / 2
    for radial_load in (True, False):
        F_r, F_t = (0.1, 0.0) if radial_load else (0.0, 0.1)
        theta, radial, turn = _free_ring(tmp_path, R, t, b, [(at, F_r, F_t), (at + np.pi, F_r, F_t)], row=row,
                                         turns=True)  # fmt: skip
        points = np.concatenate([[at], theta])
        cos_t, sin_t = _mode_tables(points, points.size, 48)

        def series(offset):  # the displacements all round under the unit load at the first point, both lobes
            out = []
            for wedge in (0.0, 1.0):
                S, T = np.zeros((points.size,) * 2), np.zeros((points.size,) * 2)
                _add_ring(cos_t, sin_t, points.size, R, E * b * t**3 / 12, 0.0, E * b * t, offset, wedge, S, T)
                out.append((S[1:, 0], -T[1:, 0]))  # T is the other ring's less this one's
            (w0, v0), (w1, v1) = out
            return (F_r * (w1 - w0), F_r * (v1 - v0)) if radial_load else (F_t * w0, F_t * v0)

        w, v = series(z)
        assert np.max(np.abs(radial - w)) < 0.03 * np.max(np.abs(w)), radial_load
        assert np.max(np.abs(turn - v)) < 0.06 * np.max(np.abs(v)), radial_load
        if not radial_load:
            assert np.max(np.abs(turn - series(0.0)[1])) > 0.2 * np.max(np.abs(v))


def test_the_lobes_teeth_stand_where_the_kinematics_puts_them_and_close_at_their_gaps():
    """The lobe's teeth (angular.lobe_teeth, compiled) against the drive's own placements: each tip where
    tip_overlaps puts the teeth of CamKinematics.tooth_cam_angles, and each tooth's working flank closed by its turn
    (its profile clearance turned by it is 0, just short of it still open); the smallest turn is the no-load
    angular backlash's turn towards growing cam angle (MODEL.md 4)."""
    from hdcad.model import _kernels as kern
    from hdcad.model.angular import angular_backlash, lobe_teeth
    from hdcad.model.meshing import pack, tip_overlaps

    drive = Drive.from_file(FEASIBLE)
    gear, geo = drive.gear, drive.geometry
    teeth = lobe_teeth(gear, drive._geometry)
    count = int(teeth.count[0])
    at, depth, turn = teeth.at_rad[0, :count], teeth.depth_mm[0, :count], teeth.turn_rad[0, :count]
    assert np.all(np.isnan(teeth.at_rad[0, count:]))
    cam = drive.kinematics.tooth_cam_angles(0.0)
    cam = cam[(cam >= -np.pi / 2) & (cam < np.pi / 2)]
    assert count == cam.size
    angle, overlap = tip_overlaps(gear, geo, np.sort(cam))
    order = np.argsort(at)
    assert at[order] == pytest.approx(angle[0], abs=1e-9) and depth[order] == pytest.approx(overlap[0], abs=1e-9)
    closing = np.isfinite(turn)
    assert 10 < closing.sum() < count
    p = np.ascontiguousarray(pack(gear, drive._geometry)[0])
    turns = [u for u in 2 * np.pi * np.arange(-gear.z1, gear.z1) / gear.z1 if -np.pi / 2 <= u < np.pi / 2]
    assert np.all(turn[closing] > 0)  # no tooth touches at rest on this design
    for k in np.flatnonzero(closing):
        u, space = turns[k], gear.z1 * turns[k] / gear.z2
        assert abs(kern.turned_clearance(p, u, space, turn[k])) < 1e-6
        assert kern.turned_clearance(p, u, space, 0.99 * turn[k]) > 0
    backlash = angular_backlash(drive.design, [0.0], drive._geometry)
    assert float(turn.min()) * ARCSEC == pytest.approx(float(backlash.plus_arcsec[0]), rel=1e-9)
    # a reach leaves the turns of the teeth within it unsought: half of those that close
    reach = float(np.median(depth[closing]))
    within = lobe_teeth(gear, drive._geometry, [reach])
    shallow = depth <= reach
    assert (shallow & closing).sum() > 3 and (~shallow & closing).sum() > 3
    assert np.all(np.isinf(within.turn_rad[0, :count][shallow]))
    assert within.turn_rad[0, :count][~shallow] == pytest.approx(turn[~shallow], rel=1e-12)


def _stepped_lobe(M, S, gap, limit, Rc, steps):
    """The lobe's path by brute force: at each wind-up of a fine grid, the teeth in contact found by trying (a
    tooth with a negative force leaves, one whose closure is positive joins, a tooth past its limit rides out for
    good) until none changes; the force sum at each wind-up, and the smallest force of a tooth in contact."""
    m = len(gap)
    out = np.zeros(m, bool)
    active = np.zeros(m, bool)
    totals, least = [], np.inf
    can = np.isfinite(gap) & (limit > 0)
    for phi in steps:
        rhs = Rc * (phi - np.where(can, gap, np.inf))
        for _ in range(8 * m):
            F = np.zeros(m)
            idx = np.flatnonzero(active)
            if idx.size:
                F[idx] = np.linalg.solve(M[np.ix_(idx, idx)], rhs[idx])
            gone = active & (S @ F > limit + 1e-12)
            if gone.any():
                out |= gone
                active &= ~gone
                continue
            closure = np.where(can & ~out & ~active, rhs - M @ F, -np.inf)
            new = (active & (F > 0)) | (closure > 1e-12)
            if np.array_equal(new, active):
                break
            active = new
        totals.append(F.sum())
        least = min(least, F[active].min(initial=np.inf))
    return np.array(totals), least


def test_the_lobes_path_is_the_brute_forces():
    """lobe_contact._path finds the lobe's path event by event (a tooth closes, opens, rides out); a brute-force
    solve on a grid of wind-ups 0.0025 mrad apart, on the same teeth and rings, finds the same torque all along it
    (within 0.2 % of the peak, the path's largest torque within 0.2 % at the same wind-up) with no tooth in
    contact pulling. The path's peak is lobe_in_contact's torque."""
    from hdcad.strength.lobe_contact import _lobe_system, _path, lobe_in_contact

    drive = Drive.from_file(FEASIBLE)
    support = support_of(drive.design, drive.sizes)
    lobe = lobe_in_contact(support, drive.gear, drive.geometry, with_curve=True)
    M, S, gap, limit, Rc = _lobe_system(support, drive.gear, drive.geometry, float(lobe.ball_load_n[0]))
    force = np.zeros(len(gap))
    curve = np.full((40 * len(gap), 2), np.nan)
    total, phi = _path(M, S, gap, limit, Rc, len(gap), force, curve)
    assert 2 * total * Rc / 1e3 == pytest.approx(float(lobe.torque_nm[0]), rel=1e-6)
    assert force.min() >= 0 and force.max() > 0
    curve = curve[np.isfinite(curve[:, 0])]
    steps = np.arange(0.0, 1.1 * phi, 2.5e-6)
    brute, least = _stepped_lobe(M, S, gap, limit, Rc, steps)
    assert least > -1e-6
    assert brute.max() == pytest.approx(total, rel=2e-3) and steps[np.argmax(brute)] == pytest.approx(phi, abs=1e-5)
    # between events the path is linear: its torque at the grid's wind-ups, off the events' own wind-ups
    events = np.unique(curve[:, 0])
    clear = np.min(np.abs(steps[:, None] - events[None, :]), axis=1) > 2.5e-6
    along = np.interp(steps[clear], curve[:, 0], curve[:, 1])
    assert np.max(np.abs(along - brute[clear])) < 2e-3 * total


def _lobe_on_rigid_rounds(support, gear, geometry, ball_load):
    """The lobe's largest torque (N m) with its teeth held on rigid tip rounds: every tooth that overlaps at rest
    is kept, and one past the point where the two rounds meet keeps contact along them (circles of TIP_ROUND
    modules: its tangential closure rises by tan theta per unit of separation, theta the normal's angle through
    both centres, and it pushes the parts apart by tan(theta - rho)); each tooth keeps its own tangential
    stiffness k_m (stiff along its axis, compliant in bending) and rides out once no overlap is left. Stepped in
    the wind-up, the separations to their fixed point at each step, the balls' foundation at ball_load."""
    from hdcad.strength import lobe_contact as lc

    teeth, ring = lc._ring_rows(support, gear, geometry, 0.0)  # every tooth whose tip overlaps at rest
    row = ring[0]
    at, gap, depth = lc._kept_teeth(teeth.at_rad[0], teeth.depth_mm[0], teeth.turn_rad[0], teeth.count[0], 0.0)
    m = at.size
    cos_t, sin_t = lc._mode_tables(at, m, 48)
    # the wedge is each tooth's own here: the rings' opening per radial load WR, per tangential load WT (Maxwell:
    # minus the turn per radial load) and turn per tangential load VT, from _add_ring at wedges 0 and 1
    WR = WT = VT = 0.0
    for R, EI, k, EA in lc._ring_constants(row, ball_load):
        pair = []
        for wedge in (0.0, 1.0):
            S, T = np.zeros((m, m)), np.zeros((m, m))
            lc._add_ring(cos_t, sin_t, m, R, EI, k, EA, row[lc.ROW_RC] - R, wedge, S, T)
            pair.append((S, T))
        (S0, T0), (S1, _) = pair
        WR, WT, VT = WR + S1 - S0, WT + S0, VT - T0
    Rc, alpha, rho = row[lc.ROW_RC], row[lc.ROW_ALPHA], row[lc.ROW_FRICTION]
    km = row[lc.ROW_KM]
    r2 = 2 * lc.TIP_ROUND * gear.module  # the two rounds' radii
    reach = r2 * (1 - math.sin(alpha))
    meet = depth - reach
    across = lambda u: np.sqrt(np.maximum(r2**2 - (r2 - u) ** 2, 0.0))  # noqa: E731  the centres' tangential offset
    out, F, s, best = np.zeros(m, bool), np.zeros(m), np.zeros(m), 0.0
    for phi in np.arange(2e-5, 0.03, 2e-5):
        for _ in range(400):
            u = np.clip(depth - s, 0.0, None)
            on = s > meet
            X = np.where(on, meet * math.tan(alpha) + across(reach) - across(np.minimum(u, reach)), s * math.tan(alpha))
            theta = np.minimum(np.where(on, np.arcsin(np.clip(1 - u / r2, -1, 1)), alpha), math.radians(89.5))
            wedge, slope = np.tan(np.maximum(theta - rho, 0.0)), np.tan(theta)
            S = WR * wedge[None, :] + WT
            A = slope[:, None] * S - (-VT + WT * wedge[None, :]) + np.eye(m) / km
            rhs = Rc * (phi - gap) - X + slope * s
            active = ((F > 0) | (rhs > 0)) & ~out
            for _ in range(100):
                F = np.zeros(m)
                idx = np.flatnonzero(active)
                if idx.size:
                    F[idx] = np.linalg.solve(A[np.ix_(idx, idx)], rhs[idx])
                new = ~out & ((active & (F > 0)) | (~active & (rhs - A @ F > 0)))
                if np.array_equal(new, active):
                    break
                active = new
            s_new = S @ F
            change = np.abs(s_new - s).max()
            s = s + 0.5 * (s_new - s) if change > 1e-4 else s_new
            if change < 1e-8:
                break
        total = 2 * F.sum() * Rc / 1e3
        best = max(best, total)
        out |= ~out & (s >= depth)
        if total < 0.3 * best:
            return best
    return best


@pytest.mark.parametrize("change", [-0.2, 0.0, 0.2], ids=["shallow", "optimum", "deep"])
def test_the_ride_out_rule_is_the_rigid_rounds_limit(change):
    """The estimate's rule that a tooth sheds its load where the two tips' rounds meet against a tooth held on
    them (_lobe_on_rigid_rounds: every tooth that overlaps at rest, contact along rigid rounds of TIP_ROUND, the
    steep normal's push): the peak torques agree within 1.5 % on the three working depths. Past the rounds' meeting
    point the steepening normal unloads a held tooth within a few micrometres more of separation, so holding it on
    rigid rounds moves the peak little (MODEL.md 12.1)."""
    from test_ratchet import _design
    from hdcad.strength.lobe_contact import lobe_in_contact

    drive = Drive(_design(change))
    support = support_of(drive.design, drive.sizes)
    lobe = lobe_in_contact(support, drive.gear, drive.geometry)
    held = _lobe_on_rigid_rounds(support, drive.gear, drive.geometry, float(lobe.ball_load_n[0]))
    assert held == pytest.approx(float(lobe.torque_nm[0]), rel=0.015)


@pytest.mark.parametrize("change", [-0.2, 0.0, 0.2], ids=["shallow", "optimum", "deep"])
def test_the_rings_under_the_estimates_own_forces_ride_over_at_its_torque(change):
    """rings_ride_over (the rings' numpy series, ride_over's own fixed point on the balls) given the lobe's tooth
    forces at its ratcheting torque (the compiled path's) finds them at scale 1 (to the balls' fixed point), at
    the foremost tooth in contact,
    at the estimate's torque: the tooth whose ride-out ends the peak. Taking the rings' tangential loads at their
    middle radius instead moves the scale by more than 5 %."""
    from test_ratchet import _design
    from hdcad.strength import ratcheting
    from hdcad.strength.lobe_contact import lobe_in_contact
    from hdcad.strength.ratcheting import rings_ride_over

    drive = Drive(_design(change))
    support, g, m = support_of(drive.design, drive.sizes), drive.geometry, drive.gear.module
    lobe = lobe_in_contact(support, drive.gear, g)
    force, at = lobe.force_n[0], lobe.at_rad[0]
    on = np.isfinite(force) & (force > 0)
    wedge = math.tan(float(contact_angle(g, m)) - math.atan(support.friction))
    found = rings_ride_over(support, drive.gear, g, at[on], wedge * force[on], force[on])
    # to the balls' fixed points: the two are solved to 1 % in the most loaded ball, within 0.05 % in the torque
    assert found.scale == pytest.approx(1.0, abs=5e-4) and found.at_rad == pytest.approx(float(lobe.front_rad[0]))
    assert found.torque_nm == pytest.approx(float(lobe.torque_nm[0]), rel=5e-4)
    ride_over = ratcheting.ride_over
    middle = lambda *args: ride_over(*args[:6])  # noqa: E731
    try:
        ratcheting.ride_over = middle
        unmoved = rings_ride_over(support, drive.gear, g, at[on], wedge * force[on], force[on])
    finally:
        ratcheting.ride_over = ride_over
    assert abs(unmoved.scale - 1.0) > 0.05, unmoved


def test_the_lobe_is_converged_in_its_modes_and_its_mesh_stiffness_matters_little(monkeypatch):
    """Doubling the rings' modes moves the torque by under 0.1 %; halving the teeth's mesh stiffness by under 3 %,
    as MESH_STIFFNESS's comment has it; sharp tips (no rounds) carry more."""
    import hdcad.strength.lobe_contact as lobe_contact
    import hdcad.strength.ratcheting as ratcheting

    drive = Drive.from_file(FEASIBLE)
    support = support_of(drive.design, drive.sizes)
    base = float(ratcheting_torque(support, drive.gear, drive.geometry))
    sharp = float(lobe_contact.lobe_in_contact(support, drive.gear, drive.geometry, tip_round=0.0).torque_nm[0])
    assert sharp > base
    with monkeypatch.context() as patch:
        patch.setattr(ratcheting, "RING_MODES", 2 * ratcheting.RING_MODES)
        assert float(ratcheting_torque(support, drive.gear, drive.geometry)) == pytest.approx(base, rel=1e-3)
    monkeypatch.setattr(lobe_contact, "MESH_STIFFNESS", 0.5 * lobe_contact.MESH_STIFFNESS)
    assert float(ratcheting_torque(support, drive.gear, drive.geometry)) == pytest.approx(base, rel=0.03)


def test_a_deeper_tooth_ratchets_later_and_friction_holds_the_teeth_in():
    design = load_design(FEASIBLE)
    drive = Drive(design)
    support = support_of(design, drive.sizes)
    m = design.gear.module
    # deeper teeth: the same FS, the bottom clearance c smaller, so the working depth h0 = h1 - c larger
    torques = []
    for c in (0.8, 0.6, 0.4):
        geo = Drive(design.with_mesh(replace(design.mesh, c=c))).geometry
        torques.append(float(ratcheting_torque(support, design.gear, geo)))
    assert torques[0] < torques[1] < torques[2]
    geo = drive.geometry
    dry = float(ratcheting_torque(replace(support, friction=0.0), design.gear, geo))
    assert dry < float(ratcheting_torque(support, design.gear, geo))
    locked = replace(support, friction=math.tan(float(contact_angle(geo, m))) * 1.01)
    assert math.isinf(float(ratcheting_torque(locked, design.gear, geo)))


# --------------------------------------------------------------------------- buckling


def test_buckling_of_a_moderate_tube_follows_batdorfs_law_and_its_limits():
    """Moderate length: the clamped k_s = 0.93 Z^(3/4) makes tau go as L^(-1/2); very long: Donnell's long tube;
    very short: the flat plate's k_s = 8.98."""
    E, nu, R, t = 206e3, 0.3, 30.0, 0.3
    ratio = buckling_stress(R, t, 80.0, E, nu) / buckling_stress(R, t, 20.0, E, nu)
    assert ratio == pytest.approx(0.5, rel=1e-9)  # sqrt(20 / 80)
    long_tube = 0.272 * E * (t / R) ** 1.5 / (1 - nu**2) ** 0.75
    assert buckling_stress(R, t, 1e6, E, nu) == pytest.approx(long_tube, rel=1e-12)
    D = E * t**3 / (12 * (1 - nu**2))
    assert buckling_stress(R, t, 0.5, E, nu) == pytest.approx(8.98 * math.pi**2 * D / (t * 0.25), rel=1e-12)


def test_the_buckling_fe_of_the_cup_wall_meets_its_closed_form(tmp_path, ccx):
    """CalculiX *BUCKLE on the XB60's wall (coarse: 2 mm elements, one through the wall) within 5 % (the issue asks
    20 %); the factor on the reference torque is the lowest positive one."""
    from hdcad.fem.buckling import buckling_fe, read_buckling_factors

    R, t, L = 30.15, 0.3, 31.4
    fe, factors, elements = buckling_fe(R, t, L, 206e3, 0.3, tmp_path, size=2.0)
    closed = buckling_torque(R, t, L, 206e3, 0.3)
    assert abs(fe / closed - 1) < 0.05
    assert read_buckling_factors(tmp_path / "buckling.dat") == list(factors) and len(factors) == 4
    assert fe == pytest.approx(100.0 * min(f for f in factors if f > 0))
    # twice the wall, about 2^(5/4) = 2.38 times the stress and twice the area: 4.76 times the torque
    fe2, _, _ = buckling_fe(R, 2 * t, L, 206e3, 0.3, tmp_path / "thick", size=2.0)
    assert fe2 / fe == pytest.approx(2 ** 2.25, rel=0.1)


def _with_sizes(drive, **changes):
    """The drive with [cad] sizes changed (the FE models read only these attributes)."""
    from types import SimpleNamespace

    return SimpleNamespace(sizes=replace(drive.sizes, **changes), gear=drive.gear, geometry=drive.geometry,
                           material=drive.material, design=drive.design)  # fmt: skip


def test_the_whole_cups_mesh_is_the_turned_profile():
    """The whole cup's volume against the profile's (rim, wall and diaphragm) turned around the axis, with the
    polygon's chord loss; the traction on the rim's outside carries exactly its torque; hub and bore sets."""
    from hdcad.fem.buckling import cup_mesh

    drive = Drive(load_design(FEASIBLE))
    s = drive.sizes
    mesh = cup_mesh(drive, 3.0)
    nodes, hexes = mesh.nodes, mesh.hexes
    c = nodes[hexes[:, :8]]  # a hexahedron's volume: the six tetrahedra of its corners
    tets = [(0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6), (0, 5, 1, 6)]
    volume = sum(np.einsum("ij,ij->i", np.cross(c[:, b] - c[:, a], c[:, cc] - c[:, a]), c[:, d] - c[:, a]) / 6.0
                 for a, b, cc, d in tets)  # fmt: skip
    assert np.all(volume > 0)  # none inverted
    ri, rr, rh = drive.gear.bore_diameter / 2, float(drive.geometry.rf1), s.hub_diameter / 2
    rw = ri + s.wall_thickness
    fw, L, td = s.face_width, s.cup_length, s.diaphragm_thickness
    ring = lambda a, b, h: math.pi * (b**2 - a**2) * h  # noqa: E731
    exact = ring(ri, rr, fw) + ring(ri, rw, L - fw - td) + ring(rh, rw, td)
    n_t = len(np.unique(np.round(np.arctan2(nodes[:, 1], nodes[:, 0]), 9))) // 2
    chord = math.sin(2 * math.pi / n_t) / (2 * math.pi / n_t)  # a polygon of n_t sides in place of the circle
    assert volume.sum() == pytest.approx(exact * chord, rel=2e-3)
    r = np.hypot(nodes[:, 0], nodes[:, 1])
    loaded = np.flatnonzero(mesh.unit_forces)
    assert np.allclose(r[loaded], rr) and nodes[loaded, 2].max() == pytest.approx(fw)
    assert float(np.sum(mesh.unit_forces * r)) == pytest.approx(1.0)
    assert np.allclose(r[mesh.hub], rh) and np.allclose(r[mesh.bore], ri)
    assert nodes[mesh.bore, 2].max() == pytest.approx(min(s.cam_width, fw))


def test_the_whole_cups_torsion_meets_the_closed_form(tmp_path, ccx):
    """A static solve on the buckling model's mesh and supports: the rim's mean turn under the torque against
    11.3's wall and diaphragm in series with the rim's own twist under a load spread evenly over the face,
    fw / (3 G J_rim) (the torque in the rim grows from nothing at its open end)."""
    from hdcad.fem.buckling import cup_twist_on_mesh
    from hdcad.fem.twist import closed_form

    drive = Drive(load_design(FEASIBLE))
    s, mat = drive.sizes, drive.material
    wall, diaphragm, _ = closed_form(drive)
    G = mat.E_gpa * 1e3 / (2 * (1 + mat.nu))
    ri, rr = drive.gear.bore_diameter / 2, float(drive.geometry.rf1)
    rim = G * math.pi / 2 * (rr**4 - ri**4) / (s.face_width / 3) / 1e3  # N m/rad
    expected = 1.0 / (1.0 / wall + 1.0 / diaphragm + 1.0 / rim)
    assert cup_twist_on_mesh(drive, tmp_path, 3.0) == pytest.approx(expected, rel=0.02)


def test_the_buckling_fe_of_the_whole_cup_meets_the_closed_form_and_sees_its_diaphragm(tmp_path, ccx):
    """The whole cup (3 mm elements) buckles within 5 % of the wall's clamped closed form (the issue asks 20 %):
    the XB60's diaphragm, four times the wall, holds the wall's end nearly clamped. A diaphragm as thin as the
    wall buckles itself, at well under the wall's torque: the closed form and the tube cannot see it."""
    from hdcad.fem.buckling import cup_buckling, cup_buckling_fe

    drive = Drive(load_design(FEASIBLE))
    result = cup_buckling(drive, tmp_path / "cup", 3.0)
    assert abs(result.agreement) < 0.05, (result.fe_nm, result.closed_form_nm)
    assert result.fe_nm == pytest.approx(100.0 * min(f for f in result.factors if f > 0))
    thin = _with_sizes(drive, diaphragm_thickness=drive.sizes.wall_thickness)
    fe_thin, _, _ = cup_buckling_fe(thin, tmp_path / "thin", 3.0)
    assert fe_thin < 0.6 * result.fe_nm


# --------------------------------------------------------------------------- the datasheet


KEYS = ("rated_torque_nm", "repeated_peak_nm", "momentary_peak_nm", "ratcheting_torque_nm", "buckling_torque_nm",
        "fatigue_safety", "bearing_l10_h", "limits")  # fmt: skip


def test_the_datasheet_of_the_closed_forms(tmp_path):
    out = tmp_path / "sheet"
    run = hdcad("datasheet", FEASIBLE, "--no-fe", "--json", "-o", out)
    assert run.returncode == 0, run.stderr
    sheet = json.loads(run.stdout)
    assert set(KEYS) <= set(sheet) and set(sheet["limits"]) >= set(KEYS) - {"fatigue_safety", "limits"}
    assert json.loads((out / "datasheet.json").read_text()) == sheet
    assert "| rated torque |" in (out / "datasheet.md").read_text()
    drive = Drive.from_file(FEASIBLE)
    support = support_of(drive.design, drive.sizes)
    assert sheet["ratcheting_torque_nm"] == pytest.approx(float(ratcheting_torque(support, drive.gear, drive.geometry)))
    assert sheet["sources"]["buckling_torque_nm"] == "analytic" and sheet["sources"]["ratcheting_torque_nm"] == "analytic"
    # the ratings' order and their definitions
    assert sheet["rated_torque_nm"] <= sheet["repeated_peak_nm"] <= sheet["momentary_peak_nm"]
    assert sheet["momentary_peak_nm"] <= sheet["ratcheting_torque_nm"] / 2 + 1e-9
    fatigue = sheet["details"]["fatigue_torque_nm"]
    assert sheet["rated_torque_nm"] == pytest.approx(min(fatigue, sheet["details"]["bearing_torque_nm"]))
    if sheet["rated_torque_nm"] == sheet["details"]["bearing_torque_nm"]:  # bearing-limited: L10 is the life asked
        assert sheet["bearing_l10_h"] == pytest.approx(drive.design.load.life_hours, rel=1e-6)
    curve = sheet["fatigue_safety"]["curve"]
    assert all(a[1] > b[1] for a, b in zip(curve, curve[1:]))  # more torque, less safety
    assert sheet["anchor"]["ratcheting_torque_nm"] == [880.0, 680.0]
    # the estimate's lobe at its ratcheting torque: the rings' openings on the axis, under the working depth there
    # (the foremost tooth, not the axis, rides out), the teeth in contact and where their load lies
    from hdcad.datasheet import lines

    e, d = sheet["details"]["ratcheting_estimate"], sheet["details"]
    assert 0.5 * d["working_depth_mm"] < e["cs_opening_mm"] + e["bore_give_mm"] < d["working_depth_mm"]
    assert e["cs_opening_mm"] > e["bore_give_mm"] > 0 and e["first_deg"] < e["centre_deg"] < e["last_deg"]
    assert e["teeth_in_contact"] > 5 and e["wind_up_rad"] > 0
    text = "\n".join(lines(sheet))
    opens = f"the circular spline opens {e['cs_opening_mm'] * 1e3:.0f} um, the bore gives {e['bore_give_mm'] * 1e3:.0f} um"
    assert opens in text


def test_the_datasheet_takes_the_bearings_lobe_loads_from_the_wind_up(tmp_path):
    """With a wind-up whose loaded ring carries the lobe loads on the balls, L10 and the bearing's limit on the
    rated torque come from them and the race's ring force (the FE ring has no race); without them, from the
    closed form."""
    from hdcad import datasheet
    from hdcad.strength.hertz import ring_force

    drive = Drive.from_file(FEASIBLE)
    applied = [0.0, 400.0, 800.0, 3000.0, 800.0, 400.0, 0.0]
    through_ring = [60.0, 2000.0, 3900.0, 14000.0, 4000.0, 2100.0, 70.0]  # N; the unloading branch must not be read
    fit = {"T1_nm": 10.0, "T2_nm": 50.0, "K1": 1e4, "K2": 2e4, "K3": 3e4, "lost_motion_arcmin": 1.0,
           "hysteresis_arcmin": 1.0, "secant_stiffness_rated": 2e4}  # fmt: skip
    curve = [{"applied_nm": t, "bearing_lobe_load_n": f} for t, f in zip(applied, through_ring)]
    sheet = datasheet.build(drive, None, stiffness={"stiffness": {**fit, "curve": curve}})
    closed = datasheet.build(drive, None)
    gear, load, d = drive.gear, drive.design.load, sheet["details"]
    race = ring_force(drive.material.E_gpa * 1e3, drive.sizes.face_width, gear.bearing_thickness,
                      (gear.bore_diameter - gear.bearing_thickness) / 2.0, drive.geometry.w0)  # fmt: skip
    assert 50.0 < race < 500.0  # Roark's ring of the race (Sb 1.5 mm) to w0

    def P(T):
        return np.interp(T, applied[:4], through_ring[:4]) + race

    rated = sheet["rated_torque_nm"]
    assert 0 < rated < d["bearing_torque_nm"] < 3000.0 or 0 < d["bearing_torque_nm"] == rated < 3000.0
    assert d["lobe_load_at_rated_n"] == pytest.approx(P(rated), rel=1e-9)
    assert sheet["bearing_l10_h"] == pytest.approx(float(l10_hours(d["bearing_rating_n"], P(rated), load.speed_rpm, gear.z1)))
    at_limit = float(l10_hours(d["bearing_rating_n"], P(d["bearing_torque_nm"]), load.speed_rpm, gear.z1))
    assert at_limit == pytest.approx(load.life_hours, rel=1e-6)  # the bearing's limit gives the life asked
    assert sheet["sources"]["bearing_l10_h"] == "FE + analytic" and closed["sources"]["bearing_l10_h"] == "analytic"
    closed_form = 0.5 * rated * 1e3 / d["contact_radius_mm"] * math.tan(math.radians(d["contact_angle_deg"])) + d["cam_force_n"]
    assert d["closed_form_lobe_load_at_rated_n"] == pytest.approx(closed_form, rel=1e-9)
    assert d["cam_force_n"] > race  # the closed form's cam force: the rim's and the race's
    # a curve that ends below the rated torque: past its peak, the closed form's slope
    low = [{"applied_nm": t, "bearing_lobe_load_n": f} for t, f in ((0.0, 60.0), (100.0, 500.0), (0.0, 70.0))]
    short = datasheet.build(drive, None, stiffness={"stiffness": {**fit, "curve": low}})
    slope = 0.5e3 / d["contact_radius_mm"] * math.tan(math.radians(d["contact_angle_deg"]))
    beyond = short["rated_torque_nm"]
    assert beyond > 100.0
    assert short["details"]["lobe_load_at_rated_n"] == pytest.approx(500.0 + (beyond - 100.0) * slope + race, rel=1e-9)
    old = datasheet.build(drive, None, stiffness={"stiffness": {**fit, "curve": [{"applied_nm": t} for t in applied]}})
    assert old["bearing_l10_h"] == pytest.approx(closed["bearing_l10_h"]) and old["sources"]["bearing_l10_h"] == "analytic"


def test_the_datasheet_with_its_fe_models(tmp_path, ccx):
    """The rim model's roots and the buckling FE feed the page; the FE sources are named."""
    out = tmp_path / "sheet"
    run = hdcad("datasheet", FEASIBLE, "--json", "--mesh-size", "0.06", "-o", out)
    assert run.returncode == 0, run.stderr
    sheet = json.loads(run.stdout)
    d = sheet["details"]
    assert d["root_stress_concentration"] > 1.5  # the teeth concentrate the rim's bending at their roots
    assert 1.0 < d["fatigue_notch_factor"] < d["root_stress_concentration"]
    assert sheet["sources"]["buckling_torque_nm"] == "FE" and abs(d["buckling_fe"]["agreement"]) < 0.2
    assert sheet["sources"]["repeated_peak_nm"] == "FE + analytic"
    closed = json.loads(hdcad("datasheet", FEASIBLE, "--no-fe", "--json", "-o", tmp_path / "closed").stdout)
    assert sheet["fatigue_safety"]["rated"] < closed["fatigue_safety"]["rated"]  # the concentration costs safety
    summary = json.loads((out / "rim" / "summary.json").read_text())["result"]
    assert summary["root_hoop_max_mpa"] > 0 > summary["root_hoop_min_mpa"]


@pytest.mark.parametrize("section, key, value", [
    ("material", "fatigue_strength", -300.0),
    ("material", "tensile_strength", 0.0),
    ("material", "friction", -0.1),
    ("load", "rated_torque", -5.0),
    ("load", "life_hours", 0.0),
    ("material", "fatigue_limit", 300.0),
    ("criteria", "min_ratcheting_torque", -1.0),
])  # fmt: skip
def test_bad_strength_input_is_one_line_and_writes_nothing(tmp_path, section, key, value):
    data = design_to_dict(load_design(FEASIBLE))
    data.setdefault(section, {})[key] = value
    import tomli_w

    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data))
    out = tmp_path / "sheet"
    run = hdcad("datasheet", path, "--no-fe", "-o", out)
    assert run.returncode == 2, run.stdout + run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{section}.{key}" in lines[0] and str(value).rstrip("0").rstrip(".") in lines[0]
    assert not out.exists() and list(tmp_path.iterdir()) == [path]


# --------------------------------------------------------------------------- the optimizers keep them


def test_g9_and_g10_sit_in_the_constraint_table_and_switch_on_with_their_limits():
    from hdcad.model.constraints import BY_NAME, active

    design = load_design(FEASIBLE)
    names = [c.name for c in active(design.criteria)]
    assert "g9" not in names and "g10" not in names
    strict = replace(design.criteria, min_ratcheting_torque=100.0, min_fatigue_safety=1.2)
    assert {"g9", "g10"} <= {c.name for c in active(strict)}
    assert BY_NAME["g9"].to_um(0.4) == 1.0 and BY_NAME["g10"].to_um(0.4) == 100.0


def test_g10_needs_the_roots_of_a_rim_model():
    from hdcad.model.analysis import analyze
    from hdcad.model.design import DesignError

    design = load_design(FEASIBLE)
    with pytest.raises(DesignError, match="criteria.min_fatigue_safety"):
        analyze(replace(design, criteria=replace(design.criteria, min_fatigue_safety=1.2)))
    given = replace(design, criteria=replace(design.criteria, min_fatigue_safety=1.2),
                    material=replace(design.material, root_fatigue_factor=2.0))  # fmt: skip
    report = analyze(given)
    assert "g10" in report["constraints"]


@pytest.mark.parametrize("sized", [False, True], ids=["own-ring", "file-ring"])
def test_a_population_carries_each_designs_own_ratcheting_torque(sized):
    """g9 in one population call is each design's ratcheting torque less the limit, section by section, with the
    circular spline's ring as each design's own solids have it: its default outer diameter follows the design's
    root circle, a file's own stays for all."""
    from hdcad.model.face import evaluate_face

    design = load_design(FEASIBLE)
    design = replace(design, criteria=replace(design.criteria, min_ratcheting_torque=1000.0))
    if sized:
        design = replace(design, extra={**design.extra, "cad": {**design.extra.get("cad", {}), "cs_outer_diameter": 82.0}})
    changes = ((0.8, 0.0), (0.6, 0.1), (0.4, 0.2))  # c: the working depth grows; h2: the root circle moves out
    X = np.repeat(design.mesh.vector()[None, :], 3, axis=0)
    X[:, 5] = [c for c, _ in changes]
    X[:, 3] += [dh for _, dh in changes]
    fe = evaluate_face(design, X)
    g9 = fe.constraints[:, :, 8]
    k = fe.sections.design_index
    file_ring = support_of(design, Drive(design).sizes)
    outer = set()
    for i, (c, dh) in enumerate(changes):
        one = Drive(design.with_mesh(replace(design.mesh, c=c, h2=design.mesh.h2 + dh)))
        outer.add(one.sizes.cs_outer_diameter)
        own = support_of(one.design, one.sizes)
        assert g9[i, k] == pytest.approx(float(ratcheting_torque(own, one.gear, one.geometry)) - 1000.0, rel=1e-9)
        if not sized and i:
            assert g9[i, k] != pytest.approx(float(ratcheting_torque(file_ring, one.gear, one.geometry)) - 1000.0, rel=1e-4)
    assert len(outer) == (1 if sized else 3)
    assert np.all(np.diff(g9[:, k]) > 0)


def test_a_design_without_an_outline_has_no_ratcheting_torque_and_leaves_the_others():
    """In one population call, a design whose flexspline tooth has no flank (its root circle above its tip) gets a
    NaN torque, and the design beside it the torque it has alone."""
    from hdcad.model.geometry import derive
    from hdcad.strength.lobe_contact import lobe_in_contact

    design = load_design(FEASIBLE)
    support = support_of(design, Drive(design).sizes)
    x = design.mesh.planar()
    X = np.array([x, x])
    X[1, 0] *= 3.0  # x1 three times the file's: the FS root closes above its tip
    geometry = derive(design.gear, X)
    assert geometry.invalid[0] is None and "no flank" in geometry.invalid[1]
    torque = lobe_in_contact(support, design.gear, geometry).torque_nm
    alone = float(ratcheting_torque(support, design.gear, Drive(design).geometry))
    assert math.isnan(torque[1]) and torque[0] == pytest.approx(alone, rel=1e-12)


def test_the_optimizer_keeps_a_ratcheting_torque_it_is_asked_for(tmp_path):
    """Asked for more ratcheting torque than the unconstrained optimum has, the optimum keeps it: deeper teeth. The
    torques are the closed form's with each design's own bearing and circular spline, as its datasheet has them."""
    import tomli_w

    data = design_to_dict(load_design(ROOT / "templates" / "xb60-initial.toml"))
    data["criteria"]["objective"] = "section"
    data["coning"] = {"law": "none"}
    data["optimizer"].update(population=40, generations=15, local_starts=2)
    path = tmp_path / "d.toml"
    path.write_text(tomli_w.dumps(data))
    free = hdcad("optimize", path, "--json", "-o", tmp_path / "free.toml")
    assert free.returncode == 0, free.stderr
    drive = Drive.from_file(tmp_path / "free.toml")
    before = float(ratcheting_torque(support_of(drive.design, drive.sizes), drive.gear, drive.geometry))
    asked = 1.2 * before
    kept = hdcad("optimize", path, "--json", "--min-ratcheting-torque", asked, "-o", tmp_path / "kept.toml")
    assert kept.returncode == 0, kept.stderr
    after_design = load_design(tmp_path / "kept.toml")
    assert after_design.criteria.min_ratcheting_torque == pytest.approx(asked)
    after = Drive(after_design)
    assert float(ratcheting_torque(support_of(after_design, after.sizes), after.gear, after.geometry)) >= asked - 1e-6
    assert json.loads(kept.stdout)["report"]["feasible"] if "report" in json.loads(kept.stdout) else True
    assert after.geometry.h0 > drive.geometry.h0


def test_under_the_strength_constraints_the_search_also_climbs_from_the_meshing_optimum():
    """g9 asked for just under the meshing optimum's own ratcheting torque: that optimum is feasible under it, so the
    constrained search (which also starts from it) ends at least as high, though its GA, steered by g9, goes
    elsewhere."""
    design = load_design(ROOT / "templates" / "xb60-initial.toml")
    design = replace(design, criteria=replace(design.criteria, objective="section"),
                     optimizer=replace(design.optimizer, population=30, generations=6, local_starts=2))  # fmt: skip
    plain = optimize(design, progress=False)
    drive = Drive(design.with_mesh(plain.mesh))
    torque = float(ratcheting_torque(support_of(drive.design, drive.sizes), drive.gear, drive.geometry))
    strict = replace(design, criteria=replace(design.criteria, min_ratcheting_torque=0.999 * torque))
    kept = optimize(strict, progress=False)
    assert plain.feasible and kept.feasible
    assert kept.F >= plain.F - 1e-9
    assert kept.evaluations > plain.evaluations  # the meshing problem's search is part of the run


def test_the_report_and_summary_show_the_datasheets_side_by_side(tmp_path):
    """Two pages from `hdcad datasheet` in the report and its summary: each design's figures, limits and sources
    beside the anchor's line."""
    pages = []
    for path in (FEASIBLE, ROOT / "templates" / "xb60-seed-optimum.toml"):
        out = tmp_path / path.stem
        assert hdcad("datasheet", path, "--no-fe", "-o", out).returncode == 0
        pages.append(json.loads((out / "datasheet.json").read_text()))
    args = ["report", FEASIBLE, "--no-check", "--no-solids", "-o", tmp_path / "r.html", "--summary", tmp_path / "r.md"]
    for page in pages:
        args += ["--datasheet", tmp_path / page["name"] / "datasheet.json"]
    run = hdcad(*args)
    assert run.returncode == 0, run.stderr
    summary = (tmp_path / "r.md").read_text()
    html = (tmp_path / "r.html").read_text()
    row = next(line for line in summary.splitlines() if line.startswith("| ratcheting torque"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == f"{pages[0]['ratcheting_torque_nm']:,.0f}" and cells[3] == f"{pages[1]['ratcheting_torque_nm']:,.0f}"
    assert cells[-1] == "880 / 680" and "(analytic)" in cells[2]
    assert 'id="datasheet"' in html and "xb60-seed-optimum" in html
    bad = hdcad("report", FEASIBLE, "--no-check", "--no-solids", "--datasheet", tmp_path / "missing.json",
                "-o", tmp_path / "bad.html")  # fmt: skip
    assert bad.returncode == 2 and "--datasheet" in bad.stderr and not (tmp_path / "bad.html").exists()


def test_the_root_factor_is_solved_once_and_then_read_from_the_cache(tmp_path, monkeypatch, ccx):
    """g10's K_f: the design file's rim model (coarse here), cached by what it depends on; a design file whose rim
    cannot be meshed takes its optimum's."""
    from hdcad.fem.roots import root_concentration, with_root_factor

    monkeypatch.setenv("HDCAD_CACHE", str(tmp_path / "cache"))
    design = load_design(FEASIBLE)
    design = replace(design, criteria=replace(design.criteria, min_fatigue_safety=1.1))
    said = []
    first = with_root_factor(design, mesh_size=0.08, log=said.append)
    assert "solving the rim model" in said[0] and len(list((tmp_path / "cache" / "roots").iterdir())) == 1
    again = with_root_factor(design, mesh_size=0.08, log=said.append)
    assert "from the cache" in said[-1]
    assert again.material.root_fatigue_factor == first.material.root_fatigue_factor
    direct = root_concentration(Drive(design), tmp_path / "rim", 0.08)
    assert first.material.root_fatigue_factor == pytest.approx(direct.fatigue_factor, rel=1e-9)
    assert 1.0 < direct.fatigue_factor < direct.stress_concentration
    # g10 of the design is its Goodman safety at the rated torque with that factor, less the limit
    from hdcad.model.analysis import analyze

    report = analyze(first)
    drive = Drive(first)
    from hdcad.model.face import evaluate_face

    fe = evaluate_face(first, first.mesh.vector()[None, :])
    k = fe.sections.design_index
    roots_phi = float(np.degrees(fe.phi_a[0, k]))
    from hdcad.strength.fatigue import root_load

    roots = root_load(drive.geometry, drive.gear, drive.material, drive.sizes.face_width, roots_phi,
                      first.material.root_fatigue_factor)  # fmt: skip
    expected = float(fatigue_safety(roots, first.load.rated_torque, first.material)) - 1.1
    assert report["constraints"]["g10"] == pytest.approx(expected, rel=1e-9)
