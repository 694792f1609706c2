"""Time of the whole drive's wind-up (hdcad stiffness) at the default mesh.

Run: .venv/bin/python tests/benchmarks/bench_stiffness.py [--levels N] [--mesh-size MM] [--whole] [--uniform]
    [--increments] [DESIGN.toml]
Prints the wall time of the full curve (the loop through +-peak in 8 levels a branch, the rigid bearing's
loading branch for the compliance split, the cup in torsion), the time of one run of `hdcad fem --torque`'s
model at one torque in the same process as its baseline, their ratio, and the curve's figures; with --whole
(the ring solved whole) or --uniform (the teeth out of the contact window as fine as the rest), also that
curve, this one's time over its, and their figures side by side; with --increments, the catalogue fit of the
loading branch alone with its increments as the curve takes them (windup.INCREMENT_SHARE of the peak) and in
half and a quarter of that, to show how far the fit is converged in the increment. The targets:
the full curve at the default mesh, and make run's (--mesh-size 0.4), each in at most 10 minutes on a 2-core
machine.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from designs import face_optimum  # noqa: E402


def main() -> None:
    from hdcad.drive import Drive
    from hdcad.fem.study import run_study
    from hdcad.fem.torque import TORQUE_MESH_SIZE_MM, TorqueStudy
    from hdcad.fem.windup import LEVELS, lines, windup
    from hdcad.model.design import load_design

    ap = argparse.ArgumentParser()
    ap.add_argument("design", nargs="?", type=Path)
    ap.add_argument("--levels", type=int, default=LEVELS)
    ap.add_argument("--mesh-size", type=float, default=TORQUE_MESH_SIZE_MM)
    ap.add_argument("--whole", action="store_true", help="also the curve on the whole ring, as a baseline")
    ap.add_argument("--uniform", action="store_true", help="also the curve with the teeth out of the contact window"
                    " meshed as finely as the rest, as a baseline")
    ap.add_argument("--increments", action="store_true", help="also the loading branch's fit in finer increments")
    args = ap.parse_args()
    if args.design is None:
        design = face_optimum()
    else:
        design = load_design(args.design)
    drive = Drive(design)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        run_study(TorqueStudy(drive, torque=design.load.rated_torque, mesh_size=args.mesh_size), Path(tmp) / "one")
        one = time.perf_counter() - start
        start = time.perf_counter()
        curve = windup(drive, Path(tmp) / "curve", levels=args.levels, mesh_size=args.mesh_size)
        full = time.perf_counter() - start
        print("\n".join(lines(curve, drive.name)), flush=True)
        if args.whole or args.uniform:
            start = time.perf_counter()
            other = windup(drive, Path(tmp) / "baseline", levels=args.levels, mesh_size=args.mesh_size,
                           half=not args.whole, graded=not args.uniform)  # fmt: skip
            baseline = time.perf_counter() - start
            print("\n".join(lines(other, drive.name)))
    print(f"mesh {args.mesh_size:g} mm: one torque level (fem --torque {design.load.rated_torque:g}, whole ring): {one:.0f} s;"
          f" the full curve ({args.levels} levels a branch, {len(curve.points)} load steps, "
          f"{'the half ring' if curve.half_ring else 'the whole ring'}): {full:.0f} s = {full / 60:.1f} min, {full / one:.1f} x"
          f" the one level; target: at most 10 min")  # fmt: skip
    if args.whole or args.uniform:
        name = " and ".join(n for n, on in (("the whole ring", args.whole), ("the uniform mesh", args.uniform)) if on)
        mine, theirs = (np.array([p.rotation_rad for p in c.points]) for c in (curve, other))
        figures = ", ".join(f"{key} {getattr(curve.fit, key):.4g} against {getattr(other.fit, key):.4g}"
                            for key in ("T1", "T2", "K1", "K2", "K3"))  # fmt: skip
        print(f"{name}'s full curve: {baseline:.0f} s = {baseline / 60:.1f} min; this / that = {full / baseline:.2f};"
              f" {figures}; lost motion {curve.lost_motion_arcmin:.3f} against {other.lost_motion_arcmin:.3f} arcmin;"
              f" largest rotation difference {np.abs(mine - theirs).max() / np.abs(theirs).max():.2%} of the peak's")  # fmt: skip
    if args.increments:
        with tempfile.TemporaryDirectory() as tmp:
            fits = [loading_fit(drive, Path(tmp) / f"split{n}", args.mesh_size, args.levels, n) for n in (1, 2, 4)]
        for n, (fit, seconds) in zip((1, 2, 4), fits):
            print(f"the loading branch alone, each step in {n} x the curve's increments: T1 {fit.T1:.2f}, T2 {fit.T2:.1f} N m,"
                  f" K1 {fit.K1:.4g}, K2 {fit.K2:.4g}, K3 {fit.K3:.4g} N m/rad ({seconds:.0f} s); against the finest:"
                  f" K1 {fit.K1 / fits[-1][0].K1 - 1:+.1%}, K2 {fit.K2 / fits[-1][0].K2 - 1:+.1%},"
                  f" K3 {fit.K3 / fits[-1][0].K3 - 1:+.1%}")  # fmt: skip


def loading_fit(drive, folder: Path, mesh_size: float, levels: int, split: int):
    """The catalogue fit of the wind-up's loading branch alone (the cup in series), each of its steps in split times
    the increments the full curve takes, and the run's time."""
    from hdcad.fem.bearing import drive_foundation
    from hdcad.fem.twist import cup_twist
    from hdcad.fem.windup import RingJob, _ring_runs, branches, fit_three_segments, increments, load_path

    design = drive.design
    peak, rated = design.load.peak_torque, min(design.load.rated_torque, design.load.peak_torque)
    full = load_path(peak, levels, rated)
    path = full[branches(full)["loading"]]
    folder.mkdir(parents=True)
    start = time.perf_counter()
    job = RingJob("loading", path, drive_foundation(drive)[0], parts=increments(path) * split)
    run = _ring_runs(drive, folder, [job], mesh_size, design.material.friction, mean_bore=True, graded=True)["loading"]
    seconds = time.perf_counter() - start
    total = run["rotation"] + run["torque"] / cup_twist(drive, folder / "cup").fe_nm_per_rad
    return fit_three_segments(run["torque"], total), seconds


if __name__ == "__main__":
    sys.exit(main())
