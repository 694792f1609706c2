"""Speed of the meshing model: compiled population evaluation against the brute-force reference.

Run: .venv/bin/python tests/benchmarks/bench_model.py
Prints design evaluations per second on the 0.25 deg grid (0..90 deg, 361 angles,
c and g at every angle plus the refinements of Phi_a, theta_x and g3), the same
figure for the dense brute force of tests/bruteforce.py, their ratio, the cost of g9's ratcheting estimate
over the same population against the model alone, and the wall
time of the seed's run (population 400, 100 generations) through the command line,
start-up included.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))

from bruteforce import Reference  # noqa: E402

from hdcad.model import evaluate, load_design  # noqa: E402
from hdcad.model.design import PLANAR  # noqa: E402


def main() -> None:
    design = load_design(ROOT / "templates" / "xb60-initial.toml")
    n = len(PLANAR)  # the section's variables, not taper and crowning
    low, high = (bound[:n] for bound in design.optimizer.bounds_arrays())
    rng = np.random.default_rng(2024)
    X = low + (high - low) * rng.random((400, n))
    evaluate(design.gear, X[:4], design.criteria, 0.25)  # compile or load the kernel cache

    # a population around a feasible optimum, like a late generation: every outline valid
    X_near = np.array([2.4265, 2.3596, 1.9288, 1.8323, 0.9053, 0.8899]) + rng.normal(0.0, 0.01, (400, n))
    rates, valid_rates = [], []
    for _ in range(5):
        start = time.perf_counter()
        ev = evaluate(design.gear, X, design.criteria, 0.25, keep_curves=False)
        rates.append(len(X) / (time.perf_counter() - start))
        start = time.perf_counter()
        evaluate(design.gear, X_near, design.criteria, 0.25, keep_curves=False)
        valid_rates.append(len(X_near) / (time.perf_counter() - start))
    rate = float(np.median(rates))
    print(f"model: {rate:,.0f} design evaluations/s (400 random designs in the bounds, {int(ev.valid.sum())} with valid"
          f" outlines, 0.25 deg grid, median of 5)")  # fmt: skip
    print(f"model: {float(np.median(valid_rates)):,.0f} design evaluations/s (400 designs around a feasible optimum,"
          f" all valid)")  # fmt: skip

    # g9 on: the ratcheting estimate's ring series over the same population, timed in turn with the model alone
    from dataclasses import replace

    from hdcad.strength.constraints import strength_columns

    asked = replace(design, criteria=replace(design.criteria, min_ratcheting_torque=1000.0))
    strength = strength_columns(asked)
    evaluate(design.gear, X_near[:4], asked.criteria, 0.25, strength=strength)
    ratios = []
    for _ in range(5):
        start = time.perf_counter()
        evaluate(design.gear, X_near, design.criteria, 0.25, keep_curves=False)
        alone = time.perf_counter() - start
        start = time.perf_counter()
        evaluate(design.gear, X_near, asked.criteria, 0.25, keep_curves=False, strength=strength)
        ratios.append((time.perf_counter() - start) / alone)
    print(f"model with g9 (the ratcheting estimate): {float(np.median(ratios)):.2f} times the model's time alone"
          f" (the same 400 designs, median of 5)")  # fmt: skip

    warnings.simplefilter("ignore")
    ref = Reference(design.gear, design.mesh.planar())
    thetas = np.radians(np.linspace(0.0, 90.0, 7))
    start = time.perf_counter()
    for t in thetas:
        ref.backlash(t)
        ref.clearance(t)
    per_angle = (time.perf_counter() - start) / len(thetas)
    ref_rate = 1.0 / (per_angle * 361)
    print(f"brute force: {per_angle:.2f} s per angle, {ref_rate:.5f} design evaluations/s")
    print(f"ratio: {rate / ref_rate:,.0f}x")

    start = time.perf_counter()
    out = subprocess.run(
        [str(Path(sys.executable).with_name("hdcad")), "optimize", str(ROOT / "templates" / "xb60-initial.toml"),
         "--algorithm", "seed", "--generations", "100", "--json"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    wall = time.perf_counter() - start
    data = json.loads(out.stdout)
    print(
        f"seed's run, 100 generations x 400: {wall:.1f} s wall including start-up "
        f"({data['evaluations']} evaluations, {data['seconds']:.1f} s in the GA; "
        f"best Phi_a {data['phi_a_deg']:.3f} deg, w0 {data['w0_mm']:.4f} mm, feasible {data['feasible']})"
    )
    import numba

    print(f"numba threads: {numba.get_num_threads()}")


if __name__ == "__main__":
    main()
