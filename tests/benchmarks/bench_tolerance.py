"""Tolerance analysis speed, and the robust optimum against a long independent robust search.

Run: .venv/bin/python tests/benchmarks/bench_tolerance.py [--generations 20]

Prints, for the XB60 optimum of the default optimizer under the template's example
tolerances:

- the tolerance analysis's samples per second (10,000 samples, median of 3), next
  to the model's nominal evaluation rate for 10,000 designs in the same run;
- the robust optimum of `hdcad optimize --robust` (case III): its wall time, its
  figures on its own common sample and on the independent 10,000;
- the reference: scipy's differential evolution on the same common random numbers
  over the five variables other than x1 (its first member the nominal optimum), each candidate's x1 pushed to the yield's
  boundary (hdcad.model.robust.fit_push), then its design checked on the same
  independent sample; and the robust optimum's shortfall from it in the delivered
  Phi_a at 5 % (target: within 2 %).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution

from hdcad.model import evaluate, load_design
from hdcad.model.design import PLANAR
from hdcad.model.meshing import OPTIMIZER_STEP_DEG
from hdcad.model.problem import SearchProblem
from hdcad.model.robust import CHECK_SAMPLES, RobustProblem, fit_push, robust_optimum
from hdcad.model.tolerance import ANGULAR_SAMPLES, analyze_tolerances, evaluate_samples

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=20)
    parser.add_argument("--no-reference", action="store_true", help="the rates only")
    args = parser.parse_args()
    from hdcad.model.optimize import optimize

    template = load_design(ROOT / "templates" / "xb60-initial.toml")
    nominal = optimize(template, progress=False)
    design = template.with_mesh(nominal.mesh)

    analyze_tolerances(design, design.tolerances, 500)  # compile or load the kernels
    rates, model_rates, nominal_rates = [], [], []
    X = np.tile(design.mesh.vector(), (10_000, 1)) + np.random.default_rng(0).normal(0, 1e-3, (10_000, 6))
    for _ in range(3):
        a = analyze_tolerances(design, design.tolerances, 10_000)
        rates.append(a.n / a.seconds)
        model_rates.append(a.n / analyze_tolerances(design, design.tolerances, 10_000, angular=False).seconds)
        start = time.perf_counter()
        evaluate(design.gear, X, design.criteria, 0.25, keep_curves=False)
        nominal_rates.append(len(X) / (time.perf_counter() - start))
    print(f"tolerance analysis: {statistics.median(rates):,.0f} samples/s with the angular backlash of the first"
          f" {ANGULAR_SAMPLES:,}, {statistics.median(model_rates):,.0f} samples/s without (10,000 samples, median of 3;"
          f" target 5,000); the nominal model in the same run: {statistics.median(nominal_rates):,.0f} designs/s",
          flush=True)  # fmt: skip
    print(f"  yield of the nominal optimum {100 * a.yield_:.2f} %, delivered Phi_a at 5 %"
          f" {np.quantile(a.samples.delivered_deg, 0.05):.3f} deg", flush=True)  # fmt: skip

    if args.no_reference:
        return
    start = time.perf_counter()
    robust = robust_optimum(design, nominal=nominal.mesh)
    print(f"robust optimum in {time.perf_counter() - start:.0f} s (the nominal optimum given):", flush=True)
    print("\n".join(robust.lines()), flush=True)

    st = robust.settings
    space = SearchProblem(design, None, PLANAR)  # the robust search's: a section's six variables over the face
    problem = RobustProblem(space, design.tolerances.sample(st["search_samples"], st["seed"]), st["alpha"], st["beta"],
                            st["quantile"], st["yield_search"])  # fmt: skip
    low, high = space.low, space.high
    guess = robust.design.mesh.x1
    start = time.perf_counter()

    def reduced(Y):
        Y = np.asarray(Y).T
        _, R, _ = fit_push(problem, Y, np.full(len(Y), guess), low[0], high[0])
        return np.where(np.isfinite(R), -R, 1e3)

    # A population from Sobol points over the bounds alone falls onto designs whose Phi_a is 0 (they meet any
    # yield; R about -0.4) and never finds the narrow ridge: the population holds the nominal optimum's five
    # variables (not the robust search's result), the rest Sobol points.
    from scipy.stats import qmc

    count = 10 * 5
    init = low[1:] + qmc.Sobol(5, seed=5).random(count) * (high[1:] - low[1:])
    init[0] = nominal.mesh.vector()[1:]
    de = differential_evolution(reduced, list(zip(low[1:], high[1:])), popsize=10, maxiter=args.generations, tol=0.0,
                                seed=5, vectorized=True, updating="deferred", polish=False, init=init,
                                mutation=(0.5, 1.0), recombination=0.9)  # fmt: skip
    x1, R, _ = fit_push(problem, de.x[None], np.array([guess]), low[0], high[0])
    x = np.concatenate([x1, de.x])
    fresh = design.tolerances.sample(CHECK_SAMPLES, st["seed"] + 1_000_003)
    check = evaluate_samples(design, space.full(x[None]), fresh, OPTIMIZER_STEP_DEG, space.sections)
    q_ref = float(np.quantile(check.delivered_deg, st["quantile"]))
    print(f"reference: differential evolution ({problem.evaluations:,} evaluations, {time.perf_counter() - start:.0f} s)"
          f" R = {float(R[0]):.4f} on the common sample at x = {np.round(x, 4).tolist()}; independent check: yield"
          f" {100 * check.feasible.mean():.2f} %, delivered Phi_a at 5 % {q_ref:.3f} deg", flush=True)  # fmt: skip
    q = robust.check["quantile_deg"]
    print(f"robust optimum against the reference, delivered Phi_a at 5 % on the independent sample: {q:.3f} against"
          f" {q_ref:.3f} deg, shortfall {100 * (q_ref - q) / max(q_ref, 1e-12):+.2f} % (target: under 2 %)")  # fmt: skip


if __name__ == "__main__":
    main()
