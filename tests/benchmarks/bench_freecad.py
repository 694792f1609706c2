"""Recompute time of the XB60 drive in FreeCAD against `hdcad build` from the command line.

Run: .venv/bin/python tests/benchmarks/bench_freecad.py [DESIGN.toml]
Installs the workbench into a temporary user's Mod folder, then in one freecadcmd
process: makes the drive (the first recompute, which starts hdcad's service),
and recomputes it five times, each after a change of x1 that rebuilds every part,
and once after a change of a criterion, which leaves the solids as they are.
In the same run, `hdcad build DESIGN --format step` is timed as the baseline
(median of 3). The target is a recompute of at most 10 s.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SESSION = """
import json, time, FreeCAD as App, hdcad_freecad
doc = App.newDocument("bench")
start = time.perf_counter()
drive = hdcad_freecad.make_drive(doc, {design!r})
first = time.perf_counter() - start
rebuilds = []
for k in range(5):
    drive.x1 = drive.x1 + (1e-4 if k % 2 == 0 else -1e-4)
    start = time.perf_counter()
    doc.recompute()
    rebuilds.append(time.perf_counter() - start)
    assert drive.State == ["Up-to-date"], drive.getStatusString()
drive.J0_um = drive.J0_um + 0.5
start = time.perf_counter()
doc.recompute()
same = time.perf_counter() - start
json.dump({{"first": first, "rebuilds": rebuilds, "same_solids": same}}, open({out!r}, "w"))
"""


def main() -> None:
    design = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "exports" / "xb60" / "optimum.toml"
    if not design.exists():
        design = ROOT / "tests" / "benchmarks" / "xb60-feasible.toml"
    hdcad = [sys.executable, "-m", "hdcad.cli"]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        env = {**os.environ, "HOME": str(tmp)}
        subprocess.run(hdcad + ["freecad", "install"], env=env, check=True, capture_output=True)
        script = tmp / "session.py"
        out = tmp / "seen.json"
        script.write_text(SESSION.format(design=str(design.resolve()), out=str(out)))
        run = subprocess.run(["freecadcmd", str(script)], env=env, capture_output=True, text=True)
        if not out.exists():
            sys.exit(f"freecadcmd failed: {run.stderr[-2000:]}")
        seen = json.loads(out.read_text())
        builds = []
        for k in range(3):
            start = time.perf_counter()
            subprocess.run(hdcad + ["build", str(design), "--format", "step", "-o", str(tmp / f"build{k}")],
                           check=True, capture_output=True)  # fmt: skip
            builds.append(time.perf_counter() - start)
    rebuild = statistics.median(seen["rebuilds"])
    build = statistics.median(builds)
    print(f"design: {design}")
    print(f"first recompute (make_drive, hdcad's service starting): {seen['first']:.2f} s")
    print(f"recompute after a change of x1: median {rebuild:.2f} s of {len(seen['rebuilds'])}"
          f" (largest {max(seen['rebuilds']):.2f} s); target 10 s")  # fmt: skip
    print(f"recompute after a change that leaves the solids: {seen['same_solids']:.2f} s")
    print(f"hdcad build --format step from the command line: median {build:.2f} s of 3")
    print(f"recompute / command-line build: {rebuild / build:.2f}")


if __name__ == "__main__":
    main()
