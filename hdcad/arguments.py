"""The command line's arguments: every command's options, their types, and the one-line error of a bad one.

hdcad.cli parses with :func:`parser` and runs the commands; a value argparse
refuses raises :class:`UsageError` with one line naming the option and the value.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path


class UsageError(Exception):
    """A command-line argument that cannot be used."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        raise UsageError(message)


def _positive(name, kind=float, upper=None):
    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected a {kind.__name__}") from None
        if not (value > 0 and math.isfinite(value)) or (upper is not None and value > upper):
            limit = f" and at most {upper}" if upper is not None else ""
            raise argparse.ArgumentTypeError(f"{name} = {text}: must be positive{limit}")
        return value

    return parse


def _number(name):
    def parse(text):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected a number") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{name} = {text}: expected a finite number")
        return value

    return parse


def _algorithm(text):
    from .model.design import ALGORITHMS

    if text not in ALGORITHMS:
        raise argparse.ArgumentTypeError(f"--algorithm = {text!r}: expected one of {', '.join(ALGORITHMS)}")
    return text


def _objective(text):
    from .model.design import OBJECTIVES

    if text not in OBJECTIVES:
        raise argparse.ArgumentTypeError(f"--objective = {text!r}: expected one of {', '.join(OBJECTIVES)}")
    return text


def _angle_list(text):
    values = []
    for item in text.split(","):
        try:
            value = float(item)
        except ValueError:
            raise argparse.ArgumentTypeError(f"--thetas = {text!r}: {item!r} is not a number") from None
        if not 0.0 <= value <= 90.0:
            raise argparse.ArgumentTypeError(f"--thetas = {text!r}: {item} is outside 0..90 deg")
        values.append(value)
    return values


def _levels(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--levels = {text!r}: expected a whole number") from None
    if value < 2:
        raise argparse.ArgumentTypeError(f"--levels = {text}: expected at least 2")
    return value


def _friction(text):
    value = _number("--friction")(text)
    if not 0 <= value < 1:
        raise argparse.ArgumentTypeError(f"--friction = {text}: expected 0 <= friction < 1")
    return value


def _command(sub, name: str, what: str, json_output: bool = True):
    """A subcommand that reads one design file (and prints JSON on request)."""
    p = sub.add_parser(name, help=what)
    p.add_argument("file", type=Path)
    if json_output:
        p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def parser() -> argparse.ArgumentParser:
    """The parser of every hdcad command."""
    parser = _Parser(prog="hdcad", description="Harmonic-drive meshing optimization and CAD.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    out = dict(type=Path, metavar="PATH")

    p = _command(sub, "analyze", "meshing analysis of one design")
    p.add_argument("--theta-step", type=_positive("--theta-step", upper=1.0), default=0.05, metavar="DEG")
    p.add_argument("--plot", **out, help="plot c(theta) and g(theta) into a PNG")

    p = _command(sub, "optimize", "optimization of the meshing parameters")
    p.add_argument("--algorithm", type=_algorithm, metavar="NAME", help="default (GA, then refinement) or seed (GA)")
    p.add_argument("--objective", type=_objective, metavar="NAME",
                   help="face (F over the whole face width) or section (the design section's F); default: [criteria]")
    p.add_argument("--min-ratcheting-torque", type=_positive("--min-ratcheting-torque"), metavar="NM",
                   help="g9: the smallest ratcheting torque ([criteria] min_ratcheting_torque)")
    p.add_argument("--min-fatigue-safety", type=_positive("--min-fatigue-safety"), metavar="N",
                   help="g10: the smallest Goodman safety of the roots at the rated torque ([criteria] min_fatigue_safety)")
    p.add_argument("--alpha", type=_number("--alpha"))
    p.add_argument("--beta", type=_number("--beta"))
    p.add_argument("--seed", type=int)
    p.add_argument("--population", type=_positive("--population", int))
    p.add_argument("--generations", type=_positive("--generations", int))
    p.add_argument("--local-starts", type=_positive("--local-starts", int), metavar="N", help="designs refined")
    p.add_argument("-o", "--output", **out, help="write the best design as a design file")
    p.add_argument("--cases", action="store_true", help="run the seed's five weight cases")
    p.add_argument("--robust", action="store_true", help="the robust optimum under the file's [tolerances]")
    p.add_argument("--scheduler", metavar="ADDRESS", help="with --robust: spread its sample evaluation over a cluster")
    p.add_argument("--pareto", **out, help="add a two-objective run and plot its front into a PNG")
    p.add_argument("--no-root-constraints", action="store_true", help="drop g6 to g8 (the seed's constraints only)")
    p.add_argument("--results", **out, help="with --cases: write the cases and the front as JSON (for hdcad report)")

    p = _command(sub, "tolerance", "manufacturing tolerances: Monte Carlo yield, quantiles, sensitivities")
    p.add_argument("--samples", type=_positive("--samples", int))
    p.add_argument("--seed", type=int)
    p.add_argument("--plot", **out, help="histograms and variance shares, a PNG")

    p = _command(sub, "build", "solids of the design: STEP, STL and DXF")
    p.add_argument("-o", "--output", **out, help="output folder (default exports/<design name>/)")
    p.add_argument("--format", default="step,stl", help="comma-separated: step, stl, dxf (default step,stl)")
    p.add_argument("--stl-tolerance", type=_positive("--stl-tolerance"), default=1e-3, metavar="MM")

    p = _command(sub, "check", "interference check on the tessellated solids against the analytic clearance")
    p.add_argument("--thetas", type=_angle_list, metavar="DEG,...", help="cam angles (default: one lobe's teeth)")
    p.add_argument("--wg-angle", type=_number("--wg-angle"), default=0.0, metavar="DEG", help="wave-generator angle")
    p.add_argument("--deflection", type=_positive("--deflection", upper=100.0), default=0.1, metavar="UM")
    p.add_argument("--plot", **out, help="analytic curves with the mesh points, a PNG")
    p.add_argument("--no-angular", action="store_true", help="leave out the angular backlash on the solids")

    p = _command(sub, "report", "self-contained HTML design review of one design", json_output=False)
    p.add_argument("-o", "--output", **out, help="output file (default exports/<design name>/report.html)")
    p.add_argument("--compare", type=Path, metavar="OTHER.toml", help="a second design drawn against this one")
    p.add_argument("--optimization", type=Path, metavar="CASES.json", help="from hdcad optimize --cases --results")
    p.add_argument("--fem", type=Path, action="append", metavar="SUMMARY.json", help="hdcad fem's, once per model")
    p.add_argument("--stiffness", type=Path, metavar="SUMMARY.json", help="hdcad stiffness's: the drive's wind-up")
    p.add_argument("--datasheet", type=Path, action="append", metavar="DATASHEET.json",
                   help="hdcad datasheet's, once per design: their catalogue pages side by side")
    p.add_argument("--no-check", action="store_true", help="leave out the mesh interference check")
    p.add_argument("--no-solids", action="store_true", help="leave out the views of the solids")
    p.add_argument("--summary", **out, help="also write the same numbers as a Markdown summary")
    p.add_argument("--robust", type=Path, metavar="ROBUST.toml", help="a robust optimum beside this design")
    p.add_argument("--planar", type=Path, metavar="PLANAR.toml",
                   help="the design section's optimum (optimize --objective section) beside this design over its face")

    p = _command(sub, "sweep", "a product-line sweep: one optimization per point, on Dask distributed")
    p.add_argument("-o", "--output", **out, help="output folder (default exports/<sweep name>/)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing cluster, e.g. tcp://HOST:8786")
    p.add_argument("--workers", type=_positive("--workers", int), metavar="N", help="embedded cluster's workers")

    p = sub.add_parser("freecad", help="install or remove the FreeCAD workbench")
    p.add_argument("action", choices=("install", "uninstall"))
    p.add_argument("--mod-dir", type=Path, metavar="DIR", help="a FreeCAD Mod folder (default: the user's)")

    p = _command(sub, "stiffness", "the whole drive's wind-up as a catalogue measures it (gmsh and CalculiX)")
    p.add_argument("--peak", type=_positive("--peak"), metavar="NM", help="peak output torque (default [load] peak_torque)")
    p.add_argument("--levels", type=_levels, default=None, metavar="N",
                   help="load levels from 0 to the peak, at least 2 (default 8)")
    p.add_argument("--friction", type=_friction, metavar="MU", help="flank friction (default [material] friction)")
    p.add_argument("--compare", type=Path, metavar="OTHER.toml", help="a second design, side by side")
    p.add_argument("--mesh-size", type=_positive("--mesh-size", upper=1.0), default=None, metavar="MM",
                   help="element size at the teeth (default 0.2)")
    p.add_argument("--no-split", action="store_true", help="skip the rigid-cam run that splits ring from bearing")
    p.add_argument("-o", "--output", **out, help="folder of the decks and summary.json (default exports/<design name>/stiffness/)")
    p.add_argument("--plot", type=Path, metavar="PNG", help="the wind-up, the teeth in contact, the loop and the split")

    p = _command(sub, "datasheet", "a catalogue page: rated and peak torques, ratcheting, buckling, fatigue, bearing life")
    p.add_argument("--no-fe", action="store_true", help="the closed forms alone (no rim model, no buckling FE)")
    p.add_argument("--fe-ratcheting", action="store_true",
                   help="the ratcheting torque by FE: the loaded ring turned until its teeth ride over (minutes)")
    p.add_argument("--mesh-size", type=_positive("--mesh-size", upper=1.0), default=None, metavar="MM",
                   help="the rim model's element size at the tooth roots (default 0.025)")
    p.add_argument("--stiffness", type=Path, metavar="SUMMARY.json", help="hdcad stiffness's: T1, T2, K1 to K3, lost motion")
    p.add_argument("-o", "--output", **out, help="folder of datasheet.json, datasheet.md and the FE models"
                                                 " (default exports/<design name>/datasheet/)")

    p = _command(sub, "fem", "finite-element stress of the flexspline (gmsh and CalculiX)")
    p.add_argument("--mesh-size", type=_positive("--mesh-size", upper=4.0), default=None, metavar="MM",
                   help="element size: at the tooth roots (default 0.025), with --torque at the teeth (default 0.2),"
                        " with --cup along the cup (default 2)")  # fmt: skip
    p.add_argument("--torque", type=_positive("--torque"), metavar="NM", help="the whole ring under this torque")
    p.add_argument("--cup", action="store_true", help="the 3D cup pressed onto the rigid bearing in contact")
    p.add_argument("--free-cylinder", action="store_true", help="with --cup: the rim alone (the ring-theory check)")
    p.add_argument("--smooth", action="store_true", help="the rim without teeth (the ring-theory case)")
    p.add_argument("-o", "--output", **out, help="folder of the deck and results (default exports/<design name>/fem*/)")
    p.add_argument("--convergence", action="store_true", help="also at twice and half the mesh size")
    p.add_argument("--compare", type=Path, metavar="OTHER.toml", help="the same model of a second design")
    return parser
