"""Sweep engine: per-task overhead, throughput with one and two workers, and a scaling projection.

Run: .venv/bin/python tests/benchmarks/bench_sweep.py [--points 8]

Measured here, on embedded LocalClusters (worker processes, one thread each):

- the per-task overhead: 400 empty tasks carrying one point's design tables, on
  one worker, the time per task;
- the throughput: a sweep of --points points (the XB60 at several seeds, a short
  GA, no tolerances) with one worker and with two, points per minute and the
  speed-up of two workers over one in the same run.

Then a projection, labelled as such: the product line of
templates/product-line.toml at the default optimizer, on W workers, from the
measured cost of a default point and the measured overhead (each worker busy with
whole points; the overhead added per point).
"""

from __future__ import annotations

import argparse
import math
import shutil
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _echo(payload):
    return len(payload)


def sweep_text(points: int, population: int, generations: int, local_starts: int) -> str:
    seeds = ", ".join(str(s) for s in range(1, points + 1))
    return (f'[sweep]\nname = "bench"\nbase = "{ROOT / "templates" / "xb60-initial.toml"}"\nseeds = [{seeds}]\n'
            f"population = {population}\ngenerations = {generations}\nlocal_starts = {local_starts}\n"
            "[sweep.tolerances.none]\n")  # fmt: skip


def timed_sweep(path: Path, workers: int) -> float:
    from hdcad.sweep import load_sweep, run_sweep

    folder = Path(tempfile.mkdtemp(prefix="hdcad-bench-sweep-"))
    try:
        start = time.perf_counter()
        run_sweep(load_sweep(path), folder, workers=workers, progress=False)
        return time.perf_counter() - start
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=8)
    args = parser.parse_args()
    from hdcad.sweep import load_sweep, run_point
    from hdcad.sweep.run import client_for

    line = load_sweep(ROOT / "templates" / "product-line.toml")
    payload = line.points[0].design
    with client_for(workers=1) as client:
        client.gather([client.submit(_echo, payload, pure=False) for _ in range(20)])  # warm the worker
        start = time.perf_counter()
        client.gather([client.submit(_echo, payload, pure=False) for _ in range(400)])
        overhead = (time.perf_counter() - start) / 400
    print(f"measured: per-task overhead {1e3 * overhead:.2f} ms (400 tasks with one point's design tables, one worker)")

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.toml"
        path.write_text(sweep_text(args.points, 60, 10, 2))
        one = timed_sweep(path, 1)
        two = timed_sweep(path, 2)
    print(f"measured: {args.points} points (short GA): one worker {one:.1f} s ({60 * args.points / one:.1f} points/min),"
          f" two workers {two:.1f} s ({60 * args.points / two:.1f} points/min), speed-up {one / two:.2f}"
          " (start-up of the cluster included)")  # fmt: skip

    # the cost of one point of the product line at the default optimizer, measured on one point here
    point = line.points[len(line.points) // 2]
    start = time.perf_counter()
    run_point(*point.task())
    cost = time.perf_counter() - start
    print(f"measured: one product-line point at the default optimizer ({point.name}) {cost:.1f} s")
    n = len(line.points)
    print(f"projection (not measured): the product line's {n} points, the overhead added per point:")
    for workers in (1, 2, 8, 32, 128):
        rounds = math.ceil(n / workers)
        print(f"  {workers:4d} workers: {rounds * (cost + overhead) / 60:7.1f} min"
              f" ({100 * cost / (cost + overhead):.2f} % of each worker's time on points)")  # fmt: skip


if __name__ == "__main__":
    main()
