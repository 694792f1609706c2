"""The genetic algorithm: determinism, feasibility and the violation ranking."""

import numpy as np
import pytest
from conftest import TESTS

from hdcad.model import evaluate, load_design
from hdcad.model.optimize import MeshingProblem, optimize

TEMPLATE = TESTS.parent / "templates" / "xb60-initial.toml"


@pytest.fixture(scope="module")
def design():
    return load_design(TEMPLATE)


def test_same_seed_same_result_other_seed_other_result(design):
    a = optimize(design, seed=7, population=40, generations=6, progress=False)
    b = optimize(design, seed=7, population=40, generations=6, progress=False)
    c = optimize(design, seed=8, population=40, generations=6, progress=False)
    assert a.mesh == b.mesh and a.F == b.F
    assert a.mesh != c.mesh
    assert a.evaluations == b.evaluations == 40 * 6


def test_optimum_is_feasible_and_beats_random_designs(design):
    result = optimize(design, seed=1, population=100, generations=60, progress=False)
    assert result.feasible
    ev = evaluate(design.gear, result.mesh.vector(), design.criteria, 0.05)
    assert ev.feasible[0]
    F = ev.objective(1.0, 1.5)[0]
    assert F == pytest.approx(result.F, abs=1e-9)
    low, high = design.optimizer.bounds_arrays()
    assert np.all(result.mesh.vector() >= low) and np.all(result.mesh.vector() <= high)
    rng = np.random.default_rng(0)
    X = low + (high - low) * rng.random((2000, 6))
    sample = evaluate(design.gear, X, design.criteria, 0.25, keep_curves=False)
    best_random = sample.objective(1.0, 1.5)[sample.feasible].max()
    assert F > best_random


def test_problem_ranks_infeasible_designs_by_violation(design):
    problem = MeshingProblem(design, 1.0, 1.5)
    X = np.array([[3.225, 3.275, 1.8, 1.8, 1.0625, 0.2875], [2.4272, 2.44, 2.2, 1.6597, 0.9858, 0.799]])
    out = {}
    problem._evaluate(X, out)
    assert out["G"][0, 0] > 0 and out["G"][1, 0] == 0.0
    assert out["F"].shape == (2, 1)
