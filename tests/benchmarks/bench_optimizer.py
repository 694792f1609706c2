"""The default optimizer against a long independent global search, on three drive sizes.

Run: .venv/bin/python tests/benchmarks/bench_optimizer.py [--seeds 5] [--reference-evaluations 120000]

For XB60 case III (alpha 1, beta 1.5) and a ratio-50 and a ratio-160 drive
(tests/benchmarks/ratio50.toml, ratio160.toml; the template's bounds), it prints:

- the default algorithm (`hdcad optimize`'s, the design file's settings) for each
  seed: F on the analysis grid, its wall time, and the seed's GA alone (the
  default's first stage, the same run);
- the spread of F over the seeds and the median wall time;
- the reference: scipy's differential evolution on the same model and bounds
  (the GA's grid, death penalty, at least 100,000 evaluations), then a bounded
  Nelder-Mead polish on the analysis grid with feasible designs only; its F and
  the default's shortfall from it (positive: the default is behind);
- the seed's plain GA (population 400, 100 generations) timed through the command
  line, start-up included, and the default's time as a ratio of it.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution, minimize

from hdcad.model import evaluate, load_design
from hdcad.model.meshing import ANALYSIS_STEP_DEG, OPTIMIZER_STEP_DEG
from hdcad.model.optimize import optimize

ROOT = Path(__file__).resolve().parents[2]
DRIVES = {
    "XB60 (ratio 75)": ROOT / "templates" / "xb60-initial.toml",
    "ratio 50": ROOT / "tests" / "benchmarks" / "ratio50.toml",
    "ratio 160": ROOT / "tests" / "benchmarks" / "ratio160.toml",
}
ALPHA, BETA = 1.0, 1.5


def reference(design, evaluations: int, seed: int = 12345) -> tuple[float, np.ndarray, int]:
    """Differential evolution on the GA's grid, then a feasible-only Nelder-Mead polish on the analysis grid."""
    low, high = design.optimizer.bounds_arrays()
    spent = 0

    def penalized(X, step):
        nonlocal spent
        X = np.atleast_2d(X)
        ev = evaluate(design.gear, X, design.criteria, step, keep_curves=False)
        spent += len(X)
        F = np.nan_to_num(ev.objective(ALPHA, BETA), nan=0.0)
        return np.where(ev.feasible, -F, 1e3 + ev.violation(design.criteria, design.gear.module))

    popsize = 40
    generations = int(np.ceil(evaluations / (popsize * 6))) - 1
    de = differential_evolution(lambda X: penalized(X.T, OPTIMIZER_STEP_DEG), list(zip(low, high)), popsize=popsize,
                                maxiter=generations, tol=0.0, seed=seed, vectorized=True, updating="deferred",
                                polish=False, init="sobol", mutation=(0.5, 1.0), recombination=0.9)  # fmt: skip
    # polish from the best of the final population that is feasible on the analysis grid
    fine = penalized(de.population, ANALYSIS_STEP_DEG)  # scipy returns the population in the variables' units
    start = de.population[np.argmin(fine)]
    polished = minimize(lambda x: penalized(x, ANALYSIS_STEP_DEG)[0], start, method="Nelder-Mead",
                        bounds=list(zip(low, high)),
                        options={"xatol": 1e-9, "fatol": 1e-9, "maxfev": 4000})  # fmt: skip
    best = polished.x if polished.fun <= fine.min() else start
    F = -penalized(best, ANALYSIS_STEP_DEG)[0]
    return float(F), best, spent


def seed_run_seconds(path: Path) -> float:
    """Wall time of `hdcad optimize --algorithm seed` (400 x 100), start-up included."""
    start = time.perf_counter()
    subprocess.run([str(Path(sys.executable).with_name("hdcad")), "optimize", str(path), "--algorithm", "seed",
                    "--json"], capture_output=True, text=True, check=True)  # fmt: skip
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--reference-evaluations", type=int, default=120_000)
    args = parser.parse_args()
    optimize(load_design(DRIVES["XB60 (ratio 75)"]), population=8, generations=1, local_starts=1, progress=False)

    summary = {}
    for label, path in DRIVES.items():
        design = load_design(path)
        runs = []
        for seed in range(1, args.seeds + 1):
            start = time.perf_counter()
            result = optimize(design, alpha=ALPHA, beta=BETA, seed=seed, progress=False)
            wall = time.perf_counter() - start
            runs.append((seed, result, wall))
            print(f"{label}, seed {seed}: default F = {result.F:.4f} (feasible: {result.feasible}) in {wall:.1f} s;"
                  f" the GA alone F = {result.ga_F:.4f}", flush=True)  # fmt: skip
        start = time.perf_counter()
        ref_F, ref_x, spent = reference(design, args.reference_evaluations)
        ref_wall = time.perf_counter() - start
        F = [r.F for _, r, _ in runs]
        walls = [w for *_, w in runs]
        summary[label] = {"F": F, "spread": max(F) - min(F), "median_seconds": statistics.median(walls),
                          "max_seconds": max(walls), "reference_F": ref_F, "shortfall": ref_F - min(F),
                          "ga_F": [r.ga_F for _, r, _ in runs]}  # fmt: skip
        print(f"{label}: default F {min(F):.4f} .. {max(F):.4f} over {len(F)} seeds (spread {max(F) - min(F):.5f}),"
              f" wall {statistics.median(walls):.1f} s median, {max(walls):.1f} s at most", flush=True)  # fmt: skip
        print(f"{label}: reference (differential evolution, {spent} evaluations, Nelder-Mead polish on the analysis"
              f" grid) F = {ref_F:.4f} in {ref_wall:.0f} s at x = {np.round(ref_x, 4).tolist()};"
              f" shortfall of the default's worst seed: {ref_F - min(F):+.5f} (target: under 0.01)", flush=True)  # fmt: skip

    seed_seconds = [seed_run_seconds(DRIVES["XB60 (ratio 75)"]) for _ in range(3)]
    default_median = summary["XB60 (ratio 75)"]["median_seconds"]
    print(f"seed's GA, 400 x 100 through the command line: {statistics.median(seed_seconds):.1f} s median of 3"
          f" (start-up included); the default's median run on XB60 takes {default_median / statistics.median(seed_seconds):.2f}"
          " times as long (in-process)")  # fmt: skip
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
