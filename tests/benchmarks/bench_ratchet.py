"""The ratcheting torque by FE against the estimate, on three working depths.

Run: .venv/bin/python tests/benchmarks/bench_ratchet.py [shallow] [optimum] [deep] [--jobs N] [--keep DIR]
     [--tip-size MM]
The designs: the XB60's face optimum (bench_stiffness.py's) and its teeth 0.2 module shallower and deeper at both
tips, as tests/test_ratchet.py's `three` has them. Each runs `fe_ratcheting` (hdcad/MODEL.md 12.1: about a hundred
increments, most of them short; an hour or more each here); --jobs 2 runs two at once, each solver on one thread;
--tip-size the mesh over the flexspline's tops (RATCHET_TIP_SIZE_MM by default; halved, the run's convergence there).
Prints, per design, the FE's peak beside the estimate (ratcheting_torque) and their difference, the estimate's
torque at the FE's rotations over the FE's (its path against the FE's curve, up to the FE's peak), the flanks' share
of the FE's torque, how the parts stand at the peak, and the most loaded ball's load there beside the load the
FE's foundation is taken at; then whether the FE's torque rises with the working depth and the largest
difference against the 15 % the estimate is held to.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from designs import DEPTHS, face_optimum  # noqa: E402


def main() -> None:
    from hdcad.drive import Drive
    from hdcad.fem.ratchet import RATCHET_TIP_SIZE_MM, fe_ratcheting

    ap = argparse.ArgumentParser()
    ap.add_argument("names", nargs="*", metavar="NAME", help=f"of {', '.join(DEPTHS)} (all if none)")
    ap.add_argument("--jobs", type=int, default=1, choices=[1, 2])
    ap.add_argument("--keep", type=Path, help="run in this folder and keep the decks and results")
    ap.add_argument("--tip-size", type=float, default=RATCHET_TIP_SIZE_MM, help="mm, over the flexspline's tops")
    args = ap.parse_args()
    if not args.tip_size > 0:
        ap.error(f"--tip-size = {args.tip_size}: expected a size above 0 mm")
    names = args.names or list(DEPTHS)
    if set(names) - set(DEPTHS):
        ap.error(f"NAME = {sorted(set(names) - set(DEPTHS))[0]}: expected one of {', '.join(DEPTHS)}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        drives = {name: Drive(face_optimum(DEPTHS[name])) for name in names}
        threads = 2 if args.jobs == 1 else 1
        with ThreadPoolExecutor(args.jobs) as pool:
            runs = dict(zip(names, pool.map(lambda n: fe_ratcheting(drives[n], folder / n, tip_size=args.tip_size,
                                                                    threads=threads), names)))  # fmt: skip
    for name, run in runs.items():
        s, h0 = run.shape, float(drives[name].geometry.h0)
        print(f"{name} (h0 {h0:.3f}): FE {run.torque_nm:,.0f} N m at {run.rotation_rad * 1e3:.2f} mrad"
              f" ({'past its peak' if run.passed_peak else 'equilibrium lost'}"
              f"{', the peak before the short increments' if run.peak_before_fine else ''}), estimate"
              f" {run.analytic_nm:,.0f} N m ({run.agreement:+.1%}) at {run.estimate_rotation_rad * 1e3:.2f} mrad, at the"
              f" FE's rotations up to its peak {run.estimate_along[0]:.2f} to {run.estimate_along[1]:.2f} times the FE's"
              f" torque; the flanks carry {run.flank_share:.0%} of it,"
              f" {run.teeth_in_contact} teeth in contact ({run.beyond_refined} beyond the refined tops); on the axis the"
              f" circular spline opens {s.cs_opening_mm * 1e3:.0f} um and the bore gives {s.bore_give_mm * 1e3:.0f} um of"
              f" {h0 * drives[name].gear.module * 1e3:.0f} um; the most loaded ball {s.ball_load_n:,.0f} N, the"
              f" foundation's secant at {run.foundation_ball_load_n:,.0f} N; the estimate's rings under the FE's flank"
              f" forces ride over at {run.rings_scale:.2f} times them ({run.rings_nm:,.0f} N m), at the tooth at"
              f" {run.rings_at_deg:+.1f} deg, the FE's foremost in contact at {s.last_deg:+.1f} deg; {run.nodes} nodes,"
              f" {run.seconds / 60:.0f} min")  # fmt: skip
    torques = [runs[n].torque_nm for n in DEPTHS if n in runs]
    worst = max(abs(r.agreement) for r in runs.values())
    print(f"the FE's torque {'rises' if torques == sorted(torques) else 'does not rise'} with the working depth;"
          f" the largest difference of the estimate from it {worst:.1%} (held to 15 %)")


if __name__ == "__main__":
    sys.exit(main())
