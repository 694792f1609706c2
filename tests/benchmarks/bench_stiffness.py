"""Time of the whole drive's wind-up (hdcad stiffness) at the default mesh.

Run: .venv/bin/python tests/benchmarks/bench_stiffness.py [--levels N] [DESIGN.toml]
Prints the wall time of the full curve (the loop through +-peak in 8 levels a branch, the rigid cam's
loading branch for the compliance split, the cup in torsion), the time of one run of `hdcad fem --torque`'s
model at one torque in the same process as its baseline, their ratio, and the curve's figures. The target
is the full curve in at most 10 minutes on a 2-core machine.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OPTIMUM = dict(x1=2.0136, x2=2.0736, h1=2.0445, h2=1.54, w=1.035, c=0.9, taper=-0.3133, crowning=-0.0762)


def main() -> None:
    from hdcad.drive import Drive
    from hdcad.fem.study import run_study
    from hdcad.fem.torque import TorqueStudy
    from hdcad.fem.windup import LEVELS, lines, windup
    from hdcad.model.design import Mesh, load_design

    ap = argparse.ArgumentParser()
    ap.add_argument("design", nargs="?", type=Path)
    ap.add_argument("--levels", type=int, default=LEVELS)
    args = ap.parse_args()
    if args.design is None:
        design = load_design(ROOT / "templates" / "xb60-initial.toml").with_mesh(Mesh(**OPTIMUM))
    else:
        design = load_design(args.design)
    drive = Drive(design)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        run_study(TorqueStudy(drive, torque=design.load.rated_torque), Path(tmp) / "one")
        one = time.perf_counter() - start
        start = time.perf_counter()
        curve = windup(drive, Path(tmp) / "curve", levels=args.levels)
        full = time.perf_counter() - start
    print("\n".join(lines(curve, drive.name)))
    print(f"one torque level (fem --torque {design.load.rated_torque:g}): {one:.0f} s; the full curve ({args.levels}"
          f" levels a branch, {len(curve.points)} load steps): {full:.0f} s = {full / 60:.1f} min, {full / one:.1f} x the"
          f" one level; target: at most 10 min")


if __name__ == "__main__":
    sys.exit(main())
