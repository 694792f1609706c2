"""The compiled model against the independent dense brute force of tests/bruteforce.py."""

import math

import numpy as np
import pytest
from bruteforce import Reference
from conftest import OUTLINE_CASES

from hdcad.model import curves, derive

#: MODEL.md 4: c and g accurate to 0.01 um.
TOLERANCE_MM = 1e-5
THETAS_DEG = (0.0, 1.7, 4.3, 8.9, 13.1, 21.4, 33.0, 47.5, 62.0, 76.3, 90.0)


@pytest.fixture(scope="module", params=list(OUTLINE_CASES), ids=list(OUTLINE_CASES))
def case(request):
    gear, x = OUTLINE_CASES[request.param]
    return request.param, gear, x, Reference(gear, x)


def test_outline_kinds_are_present():
    """The cases cover pointed, fused and below-base-circle outlines (else the test below proves less)."""
    kinds = set()
    for gear, x in OUTLINE_CASES.values():
        g = derive(gear, [x])
        assert g.invalid[0] is None
        kinds |= {name for name, flag in (
            ("fs_pointed", g.fs_pointed[0]), ("fs_fused", g.fs_fused[0]),
            ("cs_pointed", g.cs_pointed[0]), ("cs_fused", g.cs_fused[0]),
            ("below_base", g.rf1_eff[0] < g.rb1),
        ) if flag}  # fmt: skip
    assert kinds == {"fs_pointed", "fs_fused", "cs_pointed", "cs_fused", "below_base"}


def test_backlash_and_clearance_match_brute_force(case):
    name, gear, x, ref = case
    theta = np.radians(THETAS_DEG)
    c, g = curves(gear, x, theta)
    compared_g = 0
    for k, t in enumerate(theta):
        c_ref = ref.backlash(t)
        if math.isnan(c_ref):
            assert math.isnan(c[0, k]), f"{name} theta={THETAS_DEG[k]}: c defined, reference is not"
        else:
            assert c[0, k] == pytest.approx(c_ref, abs=TOLERANCE_MM), f"{name} c at {THETAS_DEG[k]} deg"
        g_ref = ref.clearance(t)
        if abs(g_ref) < 0.9 * ref.REACH:  # beyond the reference's reach it only bounds g
            compared_g += 1
            assert g[0, k] == pytest.approx(g_ref, abs=TOLERANCE_MM), f"{name} g at {THETAS_DEG[k]} deg"
        else:
            assert abs(g[0, k]) >= 0.9 * ref.REACH
    assert compared_g >= 5


def test_clearance_is_even_in_theta(case):
    _, gear, x, _ = case
    theta = np.radians(np.linspace(0.5, 89.5, 37))
    _, g_plus = curves(gear, x, theta)
    _, g_minus = curves(gear, x, -theta)
    np.testing.assert_allclose(g_plus, g_minus, atol=1e-10)
