"""Speed of the mesh interference check.

Run: .venv/bin/python tests/benchmarks/bench_check.py [DESIGN.toml]
Prints the time to build and tessellate the tooth and the circular-spline
sector, the whole-ring check at one wave-generator angle (every FS tooth against
its CS neighbours, overlap and clearance), and the complete default
`hdcad check` (one lobe compared, four wave-generator angles), each the median
of three runs.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

from hdcad.cad.check import ToothPair, check, ring_check  # noqa: E402
from hdcad.model import load_design  # noqa: E402


def median_time(fn, runs=3):
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), value


def main() -> None:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "tests" / "benchmarks" / "xb60-feasible.toml"
    design = load_design(path)
    def tessellated():
        pair = ToothPair(design)
        pair.triangles  # the meshes are made on first use
        return pair

    setup, pair = median_time(tessellated)
    ring, result = median_time(lambda: ring_check(pair, 0.0))
    whole, full = median_time(lambda: check(design), runs=1)
    print(f"{design.name}: tooth and CS sector built and tessellated in {setup:.2f} s ({pair.triangles} triangles)")
    print(f"whole-ring check at one wave-generator angle ({design.gear.z1} teeth): {ring:.2f} s,"
          f" {setup + ring:.2f} s with the set-up (target 20 s); {len(result.overlapping)} overlapping pairs")  # fmt: skip
    print(f"complete default check (one lobe compared, four angles): {whole:.1f} s,"
          f" largest difference {full.max_abs_diff_um:.3f} um, passed {full.passed}")  # fmt: skip


if __name__ == "__main__":
    main()
