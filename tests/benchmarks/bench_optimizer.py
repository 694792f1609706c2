"""The default optimizer against a long independent global search, on three drive sizes, over the design section
(the seed's objective) and over the whole face (MODEL.md 10: linear coning, taper and crowning).

Run: .venv/bin/python tests/benchmarks/bench_optimizer.py [--seeds 5] [--reference-evaluations 120000]
     [--objective section|face|both|strength] [--reference-seeds 3] [--multistart 64]

For XB60 case III (alpha 1, beta 1.5) and a ratio-50 and a ratio-160 drive
(tests/benchmarks/ratio50.toml, ratio160.toml; the template's bounds, taper in
[-1, 1] and crowning in [-3, 3]), for each objective, it prints:

- the default algorithm (`hdcad optimize`'s, the design file's settings) for each
  seed: F on the analysis grid, its wall time, and the seed's GA alone (the
  default's first stage, the same run);
- the spread of F over the seeds and the median wall time;
- the reference: scipy's differential evolution on the same model and bounds
  (the GA's grid, death penalty, at least 100,000 designs, each evaluated at every
  section over a face), then a bounded Nelder-Mead polish on the analysis grid with
  feasible designs only, the best of --reference-seeds such runs over a face (one
  run can stall on the plateau of designs that do not mesh at every section); its
  F and the default's shortfall from it (positive: the default is behind);
- the seed's plain GA (population 400, 100 generations) timed through the command
  line, start-up included, and the default's time as a ratio of it.

With --objective strength it runs the XB60 alone over the face, under the strength
constraints as `make run` sets them (g9: a ratcheting torque of at least 1,375 N m
at every section) and g10 (Goodman's safety of at least STRENGTH_SAFETY at the rated
torque, with the roots' notch factor STRENGTH_NOTCH_FACTOR given instead of the rim
model's, so that the benchmark needs no FE), against the same reference (none with
--reference-seeds 0) and a second one, which the differential evolution falls far
short of on this problem: a multistart (--multistart Sobol starts over the bounds,
each refined as the default's refinement refines, the best polished). Neither
reference has the default's GA or its start at the meshing problem's optimum.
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
from scipy.stats import qmc

from dataclasses import replace

from hdcad.model import load_design
from hdcad.model.design import Coning
from hdcad.model.meshing import ANALYSIS_STEP_DEG, OPTIMIZER_STEP_DEG
from hdcad.model.optimize import GUIDE, GUIDED_ITERATIONS, optimize
from hdcad.model.problem import SearchProblem
from hdcad.model.refine import refine

ROOT = Path(__file__).resolve().parents[2]
DRIVES = {
    "XB60 (ratio 75)": ROOT / "templates" / "xb60-initial.toml",
    "ratio 50": ROOT / "tests" / "benchmarks" / "ratio50.toml",
    "ratio 160": ROOT / "tests" / "benchmarks" / "ratio160.toml",
}
ALPHA, BETA = 1.0, 1.5
#: --objective strength: make run's g9 limit (N m), a g10 limit and the roots' fatigue notch factor it is taken at.
STRENGTH_RATCHETING_NM = 1375.0
STRENGTH_SAFETY = 1.2
STRENGTH_NOTCH_FACTOR = 1.3


def reference(design, evaluations: int, seed: int = 12345) -> tuple[float, np.ndarray, int]:
    """Differential evolution on the GA's grid, then a feasible-only Nelder-Mead polish on the analysis grid, on
    the design's own search problem (the section's six variables, or the face's eight at every section)."""
    search = SearchProblem(design)
    low, high = search.low, search.high
    spent = 0

    def penalized(X, step):
        nonlocal spent
        X = np.atleast_2d(X)
        ev = search.evaluate(X, step)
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


def multistart(design, starts: int, keep: int = 8, seed: int = 7) -> tuple[float, np.ndarray, int]:
    """A search of another kind, on the design's own search problem: `starts` Sobol designs over the bounds, each
    refined (over a face first on the guided objective, GUIDED_ITERATIONS at most, as the default's refinement), the
    `keep` best of them refined on F, the best polished on the analysis grid. Neither the GA nor the meshing
    optimum's start of the default is in it."""
    search = SearchProblem(design)
    X0 = qmc.scale(qmc.Sobol(search.n_var, seed=seed).random(starts), search.low, search.high)
    guided = refine(search, X0, ALPHA, BETA, OPTIMIZER_STEP_DEG, GUIDED_ITERATIONS, None, GUIDE if search.face else 0.0)
    order = sorted(range(starts), key=lambda i: (guided.violation[i], -guided.F[i]))[:keep]
    coarse = refine(search, guided.X[order], ALPHA, BETA, OPTIMIZER_STEP_DEG)
    best = min(range(len(order)), key=lambda i: (coarse.violation[i], -coarse.F[i]))
    polished = refine(search, coarse.X[best], ALPHA, BETA, ANALYSIS_STEP_DEG)
    F = float(polished.F[0]) if polished.violation[0] == 0 else -np.inf
    return F, polished.X[0], guided.evaluations + coarse.evaluations + polished.evaluations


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
    parser.add_argument("--reference-seeds", type=int, default=3, help="differential evolutions over a face")
    parser.add_argument("--objective", choices=("section", "face", "both", "strength"), default="both")
    parser.add_argument("--multistart", type=int, default=64,
                        help="with --objective strength: the multistart reference's Sobol starts (0: none)")
    args = parser.parse_args()
    optimize(load_design(DRIVES["XB60 (ratio 75)"]), population=8, generations=1, local_starts=1, progress=False)
    objectives = ("section", "face") if args.objective == "both" else (args.objective,)
    drives = {"XB60 (ratio 75)": DRIVES["XB60 (ratio 75)"]} if args.objective == "strength" else DRIVES

    summary = {}
    for objective, (name, path) in ((o, d) for o in objectives for d in drives.items()):
        label = f"{name}, {objective}"
        design = load_design(path)
        # over a face: the linear coning of MODEL.md 10; over the design section alone: the planar model
        over = "section" if objective == "section" else "face"
        coning = Coning("linear") if over == "face" else Coning()
        criteria = replace(design.criteria, objective=over)
        if objective == "strength":
            criteria = replace(criteria, min_ratcheting_torque=STRENGTH_RATCHETING_NM, min_fatigue_safety=STRENGTH_SAFETY)
            design = replace(design, material=replace(design.material, root_fatigue_factor=STRENGTH_NOTCH_FACTOR))
        design = replace(design, coning=coning, criteria=criteria)
        runs = []
        for seed in range(1, args.seeds + 1):
            start = time.perf_counter()
            result = optimize(design, alpha=ALPHA, beta=BETA, seed=seed, progress=False)
            wall = time.perf_counter() - start
            runs.append((seed, result, wall))
            print(f"{label}, seed {seed}: default F = {result.F:.4f} (feasible: {result.feasible}) in {wall:.1f} s;"
                  f" the GA alone F = {result.ga_F:.4f}", flush=True)  # fmt: skip
        start = time.perf_counter()
        tries = [reference(design, args.reference_evaluations, 12345 + k)
                 for k in range(args.reference_seeds if over == "face" else 1)]  # fmt: skip
        ref_wall = time.perf_counter() - start
        de_F, de_x, _ = max(tries, key=lambda t: t[0], default=(-np.inf, None, 0))
        spent = sum(t[2] for t in tries)
        ref_F, ref_x = de_F, de_x
        if tries:
            print(f"{label}: reference (differential evolution, {len(tries)} run(s), {spent} designs, Nelder-Mead"
                  f" polish on the analysis grid) F = {de_F:.4f} in {ref_wall:.0f} s (each run:"
                  f" {', '.join(f'{t[0]:.4f}' for t in tries)}) at x = {np.round(de_x, 4).tolist()}", flush=True)  # fmt: skip
        if objective == "strength" and args.multistart > 0:
            start = time.perf_counter()
            ms_F, ms_x, ms_spent = multistart(design, args.multistart)
            print(f"{label}: reference (multistart: {args.multistart} Sobol starts refined, {ms_spent} designs)"
                  f" F = {ms_F:.4f} in {time.perf_counter() - start:.0f} s at x = {np.round(ms_x, 4).tolist()}",
                  flush=True)  # fmt: skip
            if ms_F > ref_F:
                ref_F, ref_x = ms_F, ms_x
        F = [r.F for _, r, _ in runs]
        walls = [w for *_, w in runs]
        summary[label] = {"F": F, "spread": max(F) - min(F), "median_seconds": statistics.median(walls),
                          "max_seconds": max(walls), "reference_F": ref_F, "shortfall": ref_F - min(F),
                          "ga_F": [r.ga_F for _, r, _ in runs]}  # fmt: skip
        print(f"{label}: default F {min(F):.4f} .. {max(F):.4f} over {len(F)} seeds (spread {max(F) - min(F):.5f}),"
              f" wall {statistics.median(walls):.1f} s median, {max(walls):.1f} s at most", flush=True)  # fmt: skip
        print(f"{label}: the best reference F = {ref_F:.4f}; shortfall of the default's worst seed: {ref_F - min(F):+.5f}"
              " (target: under 0.01)", flush=True)  # fmt: skip
        if objective == "strength":  # how near g9 and g10 the two optima sit: the smallest over the face
            from hdcad.model.analysis import analyze

            worst = min(runs, key=lambda r: r[1].F)[1].mesh
            pairs = [("default's worst seed", worst)]
            if ref_x is not None:
                pairs.append(("reference", SearchProblem(design).mesh(ref_x)))
            for who, mesh in pairs:
                report = analyze(design.with_mesh(mesh))
                rows = [report["constraints"]] + [row["constraints"] for row in report.get("sections", [])]
                least = {g: min(row[g] for row in rows if g in row) for g in ("g3", "g4", "g9", "g10")}
                print(f"{label}: {who}: smallest over the face " + ", ".join(f"{g} {v:.4g}" for g, v in least.items()),
                      flush=True)  # fmt: skip

    if args.objective == "strength":
        print(json.dumps(summary))
        return
    seed_seconds = [seed_run_seconds(DRIVES["XB60 (ratio 75)"]) for _ in range(3)]
    default_median = summary[f"XB60 (ratio 75), {objectives[0]}"]["median_seconds"]
    print(f"seed's GA, 400 x 100 through the command line: {statistics.median(seed_seconds):.1f} s median of 3"
          f" (start-up included); the default's median run on XB60 takes {default_median / statistics.median(seed_seconds):.2f}"
          " times as long (in-process)")  # fmt: skip
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
