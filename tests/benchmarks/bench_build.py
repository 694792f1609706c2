"""Build time of the XB60 set (three parts and the assembly, STEP written) against bd_warehouse.

Run: .venv/bin/pip install -e '.[bench]' && .venv/bin/python tests/benchmarks/bench_build.py
Times hdcad's flexspline, circular spline, wave generator and assembly with every
STEP file written (median of 3), then bd_warehouse's SpurGear(module=0.4,
tooth_count=150, pressure_angle=20, thickness=10) in the same process, and says
which solids are valid.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    from hdcad.cad.build import build_set, export_set
    from hdcad.model import load_design

    design_file = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "exports" / "xb60" / "optimum.toml"
    if not design_file.exists():
        design_file = ROOT / "tests" / "benchmarks" / "xb60-feasible.toml"
    design = load_design(design_file)
    build_set(design)  # warm-up: imports, caches

    times, step_times, drive = [], [], None
    for _ in range(3):
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            drive = build_set(design)
            built = time.perf_counter()
            export_set(drive, Path(tmp) / "out", ("step",))
            times.append(time.perf_counter() - start)
            step_times.append(time.perf_counter() - built)
    ours = statistics.median(times)
    print(f"hdcad XB60 set ({design_file.name}): {ours:.2f} s (build {ours - statistics.median(step_times):.2f} s,"
          f" STEP {statistics.median(step_times):.2f} s), median of 3")  # fmt: skip
    for name in ("flexspline", "circular_spline", "wave_generator"):
        part = getattr(drive, name)
        print(f"  {name}: valid {part.is_valid}, {drive.seconds[name]:.2f} s")

    try:
        from bd_warehouse.gear import SpurGear
    except ImportError:
        print("bd_warehouse not installed: pip install -e '.[bench]'")
        return
    start = time.perf_counter()
    gear = SpurGear(module=0.4, tooth_count=150, pressure_angle=20, thickness=10)
    theirs = time.perf_counter() - start
    print(f"bd_warehouse SpurGear(module=0.4, tooth_count=150): {theirs:.2f} s, valid {gear.is_valid}")
    print(f"ratio (bd_warehouse's one gear / hdcad's whole set): {theirs / ours:.2f}")


if __name__ == "__main__":
    main()
