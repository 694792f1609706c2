"""Geometry and kinematics of MODEL.md 2-3: exact b, exact arc length, invariants."""

import math

import numpy as np
import pytest
from bruteforce import Reference
from conftest import SEED_INITIAL, SEED_OPTIMUM, XB60
from scipy.integrate import quad
from scipy.special import ellipe

from hdcad.model import Gear, derive
from hdcad.model import _kernels as kern
from hdcad.model.geometry import inverse_involute, involute, solve_minor_axis
from hdcad.model.meshing import pack

DESIGNS = [SEED_INITIAL, SEED_OPTIMUM, np.array([2.5, 2.6, 1.5, 1.5, 0.7, 0.3]), np.array([4.5, 4.4, 2.0, 2.0, 1.3, 0.8])]


def params(gear, x):
    return pack(gear, derive(gear, [x]))[0]


@pytest.mark.parametrize("w", [1e-6, 0.3, 0.7, 1.0625, 1.3, 3.0])
def test_minor_axis_keeps_the_neutral_curve_length(w):
    rc = XB60.bore_diameter / 2 - XB60.bearing_thickness
    a = rc + w * XB60.module
    b = solve_minor_axis(np.array([a]), rc)[0]
    assert 4 * a * ellipe(1 - (b / a) ** 2) == pytest.approx(2 * math.pi * rc, abs=1e-12)
    assert b < rc < a


def test_minor_axis_matches_independent_quadrature():
    for x in DESIGNS:
        assert derive(XB60, [x]).b[0] == pytest.approx(Reference(XB60, x).b, abs=1e-11)


@pytest.mark.parametrize("x", DESIGNS)
def test_cam_arc_length_is_exact(x):
    p = params(XB60, x)
    a, b = p[kern.A], p[kern.B]
    for theta in np.radians([0.0, 3.0, 17.0, 45.0, 71.0, 90.0]):
        cam_arc = kern.kinematics(p, theta)[4]
        t = math.atan2(a * math.sin(theta), b * math.cos(theta))
        direct = quad(lambda s: math.hypot(b * math.cos(s), a * math.sin(s)), 0.0, t, epsabs=1e-13, epsrel=1e-14)[0]
        assert cam_arc == pytest.approx(direct, abs=1e-11)


@pytest.mark.parametrize("step_deg", [0.05, 0.25, 2.0])
@pytest.mark.parametrize("x", DESIGNS)
def test_grid_arc_length_equals_the_elliptic_integral(x, step_deg):
    # the optimizer's grid sums Gauss-Legendre increments instead of one
    # elliptic integral per angle; both must give the same arc to 1e-12 mm
    p = params(XB60, x)
    thetas = np.radians(np.arange(0.0, 90.0 + step_deg / 2, step_deg))
    arc = np.empty(thetas.size)
    kern.grid_cam_arc(p, math.sin(thetas[0]), math.cos(thetas[0]), kern.grid_arc_nodes(thetas), arc)
    exact = [kern.kinematics(p, t)[4] for t in thetas]
    np.testing.assert_allclose(arc, exact, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("x", DESIGNS)
def test_kinematic_invariants(x):
    p = params(XB60, x)
    r = p[kern.R_NEUTRAL]
    psi0 = kern.kinematics(p, 0.0)[7]
    assert psi0 == pytest.approx(0.0, abs=1e-15)
    *_, s90, _, psi90 = kern.kinematics(p, math.pi / 2)
    assert s90 == pytest.approx(math.pi * r / 2, abs=1e-11)
    # z2 - z1 = 2: at the minor axis an FS tooth faces a CS tooth tip to tip
    assert psi90 == pytest.approx(math.pi / XB60.z2, abs=1e-13)


def test_placement_matches_the_reference_kinematics():
    x = SEED_OPTIMUM
    p = params(XB60, x)
    ref = Reference(XB60, x)
    local = np.array([[0.3, 31.0], [-0.2, 30.4]])
    for theta in np.radians([0.0, 11.0, 44.0, 80.0]):
        psi, tx, ty = kern.placement(p, theta)
        ours = np.column_stack([
            local[:, 0] * math.cos(psi) + local[:, 1] * math.sin(psi) + tx,
            -local[:, 0] * math.sin(psi) + local[:, 1] * math.cos(psi) + ty,
        ])  # fmt: skip
        np.testing.assert_allclose(ours, ref.to_cs(theta, local), atol=1e-11)


def test_inverse_involute():
    t = np.linspace(0.0, 1.2, 50)
    np.testing.assert_allclose(inverse_involute(involute(t)), t, atol=1e-12)


def test_derived_radii_follow_model_section_2():
    g = derive(XB60, [SEED_INITIAL])
    m = XB60.module
    assert g.w0[0] == pytest.approx(1.0625 * m)
    assert g.rf1 == pytest.approx(30.3)
    assert g.ra1[0] == pytest.approx(30.3 + 1.8 * m)
    assert g.ra2[0] == pytest.approx(30.3 + g.w0[0] + 0.2875 * m)
    assert g.rf2[0] == pytest.approx(g.ra2[0] + 1.8 * m)
    assert g.h0[0] == pytest.approx(1.8 - 0.2875)
    assert g.rb1 == pytest.approx(30.0 * math.cos(math.radians(20)))
    # tooth thickness on the reference circle from the half-angle there
    eta_r1 = g.K1[0] - involute(math.radians(20))
    assert 2 * 30.0 * eta_r1 == pytest.approx(m * (math.pi / 2 + 2 * 3.225 * math.tan(math.radians(20))))


def test_pointed_and_fused_radii_close_the_outline():
    from hdcad.model.geometry import half_angle

    for gear, x in [(XB60, SEED_INITIAL), (XB60, SEED_OPTIMUM), (XB60, np.array([1.0, 1.6, 2.2, 1.8, 1.0, 0.4]))]:
        g = derive(gear, [x])
        if g.fs_pointed[0]:
            assert half_angle(g.K1, g.rb1, g.ra1_eff)[0] == pytest.approx(0.0, abs=1e-13)
        if g.fs_fused[0]:
            assert half_angle(g.K1, g.rb1, g.rf1_eff)[0] == pytest.approx(math.pi / gear.z1, abs=1e-13)
        if g.cs_pointed[0]:
            assert half_angle(g.K2, g.rb2, g.ra2_eff)[0] == pytest.approx(math.pi / gear.z2, abs=1e-13)


def test_invalid_outline_is_reported():
    tiny = Gear(z1=150, z2=152, module=0.4, alpha_deg=20.0, bore_diameter=50.0, rim_thickness=0.3, bearing_thickness=1.5)
    g = derive(tiny, [SEED_INITIAL])
    assert "base circle" in g.invalid[0]
