"""The optimizers: the seed's GA, the local refinement, the default algorithm, the weight cases."""

import math

import numpy as np
import pytest
from conftest import TESTS, planar

from hdcad.model import curves, evaluate, load_design
from hdcad.model import optimum as opt
from hdcad.model.optimize import FRONT_PHI, MeshingProblem, distinct_best, optimize
from hdcad.model.optimum import weight_cases
from hdcad.model.problem import SearchProblem
from hdcad.model.refine import Refiner, binding, refine

TEMPLATE = TESTS.parent / "templates" / "xb60-initial.toml"
#: A feasible design near the case III optimum (F 1.6 below it: the FS tooth 0.005 thinner, rounded).
NEAR_OPTIMUM = np.array([2.59, 2.5178, 1.9, 1.5, 0.8924, 0.9])


@pytest.fixture(scope="module")
def design():
    """The template judged in its design section: the planar model and the seed's objective."""
    return planar(load_design(TEMPLATE))


@pytest.fixture(scope="module")
def search(design):
    return SearchProblem(design)


@pytest.fixture(scope="module")
def default_run(design):
    """The default algorithm with the file's settings (population 400, 100 generations), case III, seed 1."""
    return optimize(design, seed=1, progress=False)


def test_problem_ranks_infeasible_designs_by_violation(search):
    problem = MeshingProblem(search, 1.0, 1.5)
    X = np.array([[3.225, 3.275, 1.8, 1.8, 1.0625, 0.2875], [2.4272, 2.44, 2.2, 1.6597, 0.9858, 0.799]])
    out = {}
    problem._evaluate(X, out)
    assert out["G"][0, 0] > 0 and out["G"][1, 0] == 0.0
    assert out["F"].shape == (2, 1)


def test_seed_algorithm_is_deterministic_and_spends_its_budget(design):
    a = optimize(design, seed=7, population=40, generations=6, progress=False, algorithm="seed")
    b = optimize(design, seed=7, population=40, generations=6, progress=False, algorithm="seed")
    c = optimize(design, seed=8, population=40, generations=6, progress=False, algorithm="seed")
    assert a.mesh == b.mesh and a.F == b.F
    assert a.mesh != c.mesh
    assert a.evaluations == b.evaluations == 40 * 6
    assert a.ga_F is None and a.algorithm == "seed"


def test_window_minima_are_the_local_minima_of_g(design, search):
    """Each window's minimum is the minimum of g over a dense scan of its angles; their smallest is g3."""
    ref = Refiner(search, 1.0, 1.5, 0.25)
    windows = ref.windows(NEAR_OPTIMUM[None])[0, 0]
    used = windows[windows[:, 0] <= windows[:, 1]]
    assert len(used) >= 2  # the mesh near the major axis and the exit, both near J0
    ev = evaluate(design.gear, NEAR_OPTIMUM, design.criteria, 0.25, keep_curves=False, windows=used)
    for (lo, hi), value in zip(used, ev.window_min[0]):
        theta = np.linspace(lo, hi, int(math.degrees(hi - lo) / 0.001) + 2)
        _, g = curves(design.gear, NEAR_OPTIMUM, theta)
        dense = g[0].min()
        # the refined minimum lies at or below every scanned value, and within a scan step's dip of the lowest
        assert value <= dense + 1e-12
        assert dense - value < 5e-6  # mm
    assert ev.window_min[0].min() == pytest.approx(ev.g_min[0], abs=2e-6)


def test_refinement_never_loses_and_ends_at_a_local_optimum(design, search):
    """From a feasible start the refinement only gains, and no feasible design close by is better."""
    start = evaluate(design.gear, NEAR_OPTIMUM, design.criteria, 0.25, keep_curves=False)
    assert start.feasible[0]
    result = refine(search, NEAR_OPTIMUM, 1.0, 1.5, 0.25)
    assert result.violation[0] == 0.0
    assert result.F[0] >= start.objective(1.0, 1.5)[0]
    x = result.X[0]
    low, high = search.low, search.high
    rng = np.random.default_rng(5)
    for radius in (1e-2, 1e-3, 1e-4):  # fractions of each variable's range
        X = np.clip(x + radius * (high - low) * rng.uniform(-1.0, 1.0, (3000, 6)), low, high)
        ev = evaluate(design.gear, X, design.criteria, 0.25, keep_curves=False)
        F = ev.objective(1.0, 1.5)[ev.feasible]
        assert not np.any(F > result.F[0] + 1e-4), f"a better feasible design within {radius} of the range"


def test_refinement_reaches_feasibility_from_an_infeasible_start(design, search):
    start = NEAR_OPTIMUM + np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0])  # a thicker FS tooth: g3 < 0
    ev = evaluate(design.gear, start, design.criteria, 0.25, keep_curves=False)
    assert not ev.feasible[0] and ev.constraints[0, 2] < 0
    result = refine(search, start, 1.0, 1.5, 0.25)
    assert result.violation[0] == 0.0
    assert result.F[0] > 16.0  # and on to the optimum's neighbourhood, not to any feasible design


def test_default_result_is_confirmed_on_the_analysis_grid(design, default_run):
    ev = evaluate(design.gear, default_run.mesh.planar(), design.criteria, 0.05, keep_curves=False)
    assert ev.feasible[0] and default_run.feasible
    assert ev.objective(1.0, 1.5)[0] == pytest.approx(default_run.F, abs=1e-9)
    assert default_run.algorithm == "default"


#: F of case III's optimum in the design section, from tests/benchmarks/bench_optimizer.py's independent long
#: search (scipy's differential evolution over 129,000 designs, then a Nelder-Mead polish on the analysis grid).
LONG_SEARCH_F = 16.2656


def test_the_xb60_optimum_is_the_long_searchs(default_run):
    """The default algorithm lands on the figure an independent long search finds (to its printed digits)."""
    assert default_run.F == pytest.approx(LONG_SEARCH_F, abs=1e-3)
    assert default_run.mesh.c == pytest.approx(0.9) and default_run.mesh.h1 == pytest.approx(1.9, abs=1e-6)


def test_default_is_the_seed_ga_followed_by_the_refinement(design, default_run):
    """The default's first stage is the seed's GA with the same seed; the refinement only improves on it."""
    seed = optimize(design, seed=1, progress=False, algorithm="seed")
    assert default_run.ga_mesh == seed.mesh and default_run.ga_F == seed.F
    assert default_run.F >= seed.F
    assert default_run.evaluations > seed.evaluations


def test_default_does_not_depend_on_its_seed(design, default_run):
    """Other seeds give other GA runs, and the same optimum within 0.01 (the seed's GA alone misses it by over 0.5)."""
    other = optimize(design, seed=3, progress=False)
    assert other.ga_mesh != default_run.ga_mesh
    assert abs(other.F - default_run.F) < 0.01
    assert other.F - other.ga_F > 0.5  # seed 3's GA alone ends far below


def test_same_seed_same_result(design):
    a = optimize(design, seed=4, population=60, generations=10, local_starts=3, progress=False)
    b = optimize(design, seed=4, population=60, generations=10, local_starts=3, progress=False)
    assert a.mesh == b.mesh and a.F == b.F and a.evaluations == b.evaluations


def test_binding_at_the_optimum_and_the_gain_of_a_wider_bound(design, search, default_run):
    """At the optimum g3 and g4 hold and c sits on its upper bound; widening it gains what its multiplier says."""
    x = default_run.mesh.planar()
    held = binding(search, x, 1.0, 1.5)
    assert {"g3", "g4"} <= set(held.active)
    assert held.at_bounds.get("c") == "upper" and held.bound_gain["c"] > 0.05
    for name, side in held.at_bounds.items():
        i = ("x1", "x2", "h1", "h2", "w", "c").index(name)
        bound = design.optimizer.bounds[name][0 if side == "lower" else 1]
        assert x[i] == pytest.approx(bound, abs=1e-9)
    from dataclasses import replace

    widen = 0.02
    bounds = dict(design.optimizer.bounds, c=(0.1, 0.9 + widen))
    wider = replace(design, optimizer=replace(design.optimizer, bounds=bounds))
    gained = refine(SearchProblem(wider), x, 1.0, 1.5, 0.05).F[0] - default_run.F
    assert gained == pytest.approx(held.bound_gain["c"] * widen, rel=0.3)


def test_distinct_best_picks_pairwise_distinct_designs_best_first(search):
    from pymoo.core.population import Population

    X = np.array([NEAR_OPTIMUM, NEAR_OPTIMUM + 1e-4, NEAR_OPTIMUM - 0.05, NEAR_OPTIMUM + 0.2])
    pop = Population.new(X=X)
    pop.set("F", np.array([[-3.0], [-2.9], [-1.0], [-5.0]]), "CV", np.array([[0.0], [0.0], [0.0], [1.0]]))
    chosen = distinct_best(search, pop, 3)
    np.testing.assert_array_equal(chosen, X[[0, 2, 3]])  # the near twin of the best is left out
    assert len(distinct_best(search, pop, 1)) == 1


def test_weight_cases_refine_from_a_better_front_design(design, monkeypatch):
    """A case whose optimizer ends behind the front's best design is refined from that design."""
    poor = optimize(design, seed=2, population=40, generations=3, algorithm="seed", progress=False)
    assert poor.F < 10.0

    def behind(design, **kwargs):  # an optimizer that stops early, marked as the default
        return opt.replace(poor, alpha=kwargs["alpha"], beta=kwargs["beta"], algorithm="default")

    monkeypatch.setattr(opt, "optimize", behind)
    outcome = weight_cases(design, weights=[("III", 1.0, 1.5)], population=100, generations=20)
    case = outcome.cases[0]
    front_F = case.figures(case.front)["F"]
    assert case.front["feasible"] and front_F > poor.F
    assert case.optimum.result.front_seeded
    assert case.optimum.F >= front_F - 1e-9
    assert len(outcome.front) >= 2
    phi = np.sort(outcome.front[:, FRONT_PHI])
    assert outcome.largest_gap_deg == pytest.approx(np.max(np.diff(phi)))
