"""The seed paper's figures as transcribed in hdcad.model.seed, against the paper's own derived statements."""

import pytest

from hdcad.model import seed


def test_the_fem_comparison_matches_the_papers_percentages():
    """The paper states a 31.5 % lower peak stress, a 6.7 % lower torsional stiffness and 18 % -> 32 % of the
    tooth pairs in contact (+14 points, +77.8 %); the transcribed pairs must give those."""
    initial, optimized = seed.FEM_STRESS_MPA
    assert 1 - optimized / initial == pytest.approx(0.315, abs=5e-4)
    assert 1 - seed.stiffness_ratio() == pytest.approx(0.067, abs=5e-4)
    before, after = seed.CONTACT_SHARE
    assert after - before == pytest.approx(0.14) and (after - before) / before == pytest.approx(0.778, abs=5e-4)
    assert seed.stress_ratio() == pytest.approx(optimized / initial)


def test_the_compared_design_is_a_row_of_the_table():
    """The FEM comparison's optimized design is case IV (313.5 MPa), whose meshing interval is the paper's
    "75 % larger" than the initial design's 9.25 deg."""
    by_stress = {c.fem_stress_mpa: c for c in seed.CASES}
    compared = by_stress[seed.FEM_STRESS_MPA[1]]
    assert compared.label == "IV"
    assert compared.phi_a_deg / seed.INITIAL.phi_a_deg - 1 == pytest.approx(0.75, abs=0.01)
    assert seed.INITIAL.fem_stress_mpa == seed.FEM_STRESS_MPA[0]
    assert [c.beta for c in seed.CASES] == [2.5, 2.0, 1.5, 1.0, 0.5] and {c.alpha for c in seed.CASES} == {1.0}
