"""Design review report: one self-contained HTML page per design.

Everything on the page comes from the drive (hdcad.Drive: the model's analysis,
the exact outlines), the solids (hdcad.cad) and the mesh check
(hdcad.cad.check); the page is rendered from the package's report.html.j2 with
every image inline (PNG as data URIs, SVG as markup), so it opens without network
or side files. Parts that cannot be made for a design (an outline with fused
roots has no solid) are replaced by a line saying why.
"""

from __future__ import annotations

import base64
import datetime
import io
import json
import math
from pathlib import Path

from dataclasses import replace

import numpy as np

from .drive import Drive
from .model import seed
from .model.analysis import details
from .model.constraints import BY_NAME
from .model.design import Design, DesignError

#: The page's and the summary's Jinja2 templates, shipped inside the package.
TEMPLATE = "report.html.j2"
SUMMARY = "summary.md.j2"


def _png(fig) -> str:
    """A matplotlib figure as a PNG data URI (the figure is closed)."""
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format="png", dpi=110)
    finally:
        plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")


def constraint_rows(design: Design, report: dict) -> list[dict]:
    """Each active constraint with the quantity it limits, the limit, its margin and pass/fail; failed first."""
    rows = []
    for name, margin in report["constraints"].items():
        row = BY_NAME[name]
        limit = row.limit(design.criteria, design.gear.module)
        unit = "modules" if row.unit == "module" else row.unit
        rows.append({
            "name": name, "what": row.quantity, "meaning": row.expression, "limit": limit, "unit": unit,
            "value": None if margin is None else margin + limit, "margin": margin, "margin_unit": row.unit,
            "passed": margin is not None and margin >= 0.0,
        })  # fmt: skip
    return sorted(rows, key=lambda row: row["passed"])  # stable: failed first, in order


def _summary(design: Design, report: dict, extra: dict) -> dict:
    """The figures the page and the summary give of a design; the verdict is over the whole face."""
    failed = [name for name, v in report["constraints"].items() if v is None or v < 0]
    for row in report.get("sections", []):
        if not row["design_section"]:
            failed += [f"{name} at u = {row['u']:g}" for name in row["failed"]]
    face = "sections" in report
    return {
        "name": design.name,
        "phi_a_deg": report["phi_a_deg"],
        "phi_a_step_deg": report["phi_a_step_deg"],
        "w0_mm": report["w0_mm"],
        "stress_ring_mpa": report["stress_ring_mpa"],
        "stress_seed_mpa": extra["stress_seed_mpa"],
        "F": report["objective"]["F"],
        "objective": report["objective"]["kind"],
        "feasible": report["feasible"],
        "failed": failed,
        "angular_backlash_arcsec": report["angular_backlash"]["largest_arcsec"],
        "face": face,
        "sections": len(report["sections"]) if face else 1,
        "phi_a_face_deg": report.get("phi_a_face_deg"),
        "phi_a_min_deg": report.get("phi_a_min_deg"),
        "F_face": report.get("F_face"),
        "taper": design.mesh.taper,
        "crowning": design.mesh.crowning,
    }


def _attempt(what: str, make, notes: list):
    """Run one part of the report; a design that cannot have it gets a note instead."""
    try:
        return make()
    except DesignError as err:
        notes.append(f"{what}: not available for this design ({err})")
        return None
    except RuntimeError as err:  # a kernel or solver failure: said on the page, not hidden
        notes.append(f"{what}: failed ({err})")
        return None
    except ImportError as err:  # installed without the CAD libraries
        notes.append(f"{what}: needs the CAD libraries, pip install 'hdcad[cad]' ({err})")
        return None


def build_report(drive: Drive | Design, *args, **kwargs) -> str:
    """The HTML text of the report of one drive (arguments as build_pages)."""
    return build_pages(drive, *args, **kwargs)[0]


def build_pages(
    drive: Drive | Design,
    compare: Drive | Design | None = None,
    optimization: dict | None = None,
    check: bool = True,
    solids: bool = True,
    fem: list[dict] | dict | None = None,
    robust: Drive | Design | None = None,
    planar: Drive | Design | None = None,
    stiffness: dict | None = None,
    datasheets: list[dict] | None = None,
    check_result=None,
    parts: dict | None = None,
) -> tuple[str, str]:
    """The HTML design review of one drive and the Markdown summary of the same numbers.

    With [tolerances] in the drive's design the page has a tolerance section, and with robust (a robust
    optimum's design) the two side by side. Where the drive's face has sections (MODEL.md 10) the page shows
    them, and with planar (the design section's optimum) that design judged over the same face beside it. With
    stiffness (the summary.json of hdcad stiffness) the drive's wind-up, its fit and the anchor catalogue's line.
    With datasheets (hdcad datasheet's JSON, one or more designs) their catalogue pages side by side.
    check_result: the mesh check (hdcad.cad.check) already made on this drive, shown instead of a new one.
    parts: this drive's parts already built (hdcad.cad.parts, by name: flexspline, circular_spline,
    wave_generator), viewed instead of new ones.
    """
    import jinja2

    from .plots import (backlash_figure, check_figure, closeup_figure, modified_teeth_figure, pareto_figure,
                        ring_figure, sections_figure)  # fmt: skip

    drive = Drive.of(drive)
    design = drive.design
    report = drive.analysis
    extra = details(design, report)
    notes: list[str] = []
    curves = [(drive.name, report)]
    other = None
    if compare is not None:
        compare = Drive.of(compare)
        curves.append((compare.name, compare.analysis))
        other = _summary(compare.design, compare.analysis, details(compare.design, compare.analysis))
    title = f"{drive.name}" + (f" against {compare.name}" if compare is not None else "")
    figures = dict.fromkeys(("backlash", "pareto", "closeup", "ring", "check", "sections", "teeth"))
    figures["backlash"] = _png(backlash_figure(curves, design.criteria, f"c(theta) and g(theta): {title}"))
    face = None
    if "sections" in report:
        figures["sections"] = _png(sections_figure(report, design.criteria, f"{drive.name}: c and g of every section"
                                                   " of the face (u = 0 at the open end)"))  # fmt: skip
        if design.mesh.modified:
            figures["teeth"] = _attempt("picture of the modified teeth", lambda: _png(modified_teeth_figure(drive)), notes)
        face = {"rows": report["sections"], "coning": report["coning"], "planar": None}
        if planar is not None:
            planar = Drive.of(planar)
            judged = Drive(replace(planar.design, coning=design.coning, extra={**planar.design.extra,
                                                                              "cad": design.extra.get("cad", {})}))
            analysis = judged.analysis
            face["planar"] = {"name": planar.name, "report": analysis, "mesh": planar.mesh,
                              "summary": _summary(planar.design, analysis, details(planar.design, analysis))}

    cases = None
    if optimization is not None:
        cases = optimization["cases"]
        front = np.array([[p["phi_a_deg"], p["w0_mm"]] for p in optimization["front"]]).reshape(-1, 2)
        ours = [(c["case"], c["phi_a_deg"], c["w0_mm"]) for c in cases]
        figures["pareto"] = _png(pareto_figure(front, ours, title=f"Pareto front ({optimization['constraints']})"))

    figures["closeup"] = _attempt("close view of the tooth pairs", lambda: _png(closeup_figure(drive)), notes)
    figures["ring"] = _attempt("whole-ring view", lambda: _png(ring_figure(drive)), notes)

    check_limits = None
    if check:
        from .cad.check import AGREEMENT_UM, COMPARE_BELOW_UM
        from .cad.check import check as mesh_check

        check_limits = {"agreement_um": AGREEMENT_UM, "below_um": COMPARE_BELOW_UM}
        if check_result is None:
            check_result = _attempt("mesh interference check", lambda: mesh_check(drive), notes)
        if check_result is not None:
            figures["check"] = _png(
                check_figure(report, design.criteria, check_result,
                             f"{drive.name}: c and g on the solids (points) and analytic (lines)")
            )  # fmt: skip
    else:
        check_result = None
        notes.append("mesh interference check: left out (--no-check)")
    tolerance = None
    if design.tolerances.varying:
        from .model.tolerance import analyze_tolerances
        from .plots import tolerance_figure

        tolerance = []
        for label, d in [("this design", drive)] + ([("robust optimum", Drive.of(robust))] if robust is not None else []):
            result = analyze_tolerances(d.design, design.tolerances)
            tolerance.append({"label": label, "name": d.name, "figures": result.to_json(), "report": d.analysis,
                              "png": _png(tolerance_figure(result, d.analysis, f"{d.name}: manufacturing tolerances"))})  # fmt: skip
    windup = None
    if stiffness is not None:
        from .model import catalogue
        from .plots import windup_figure

        curves = [(drive.name, stiffness["stiffness"])]
        if stiffness.get("compare"):
            curves.append((stiffness["compare"]["name"], stiffness["compare"]))
        windup = {**stiffness, "png": _png(windup_figure(curves)), "anchor": catalogue}
    sheets = datasheet_rows(datasheets) if datasheets else None
    views = []
    if solids:
        views = _attempt("views of the solids", lambda: _solid_views(drive, parts), notes) or []
    else:
        notes.append("views of the solids: left out (--no-solids)")

    env = jinja2.Environment(
        loader=jinja2.PackageLoader("hdcad", "."), autoescape=jinja2.select_autoescape(["html", "html.j2"]),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
    )  # fmt: skip
    env.filters["num"] = _num
    context = dict(
        design=design,
        report=report,
        extra=extra,
        summary=_summary(design, report, extra),
        other=other,
        constraints=constraint_rows(design, report),
        figures=figures,
        views=views,
        cases=cases,
        optimization=optimization,
        check=check_result,
        check_limits=check_limits,
        fems=[fem] if isinstance(fem, dict) else list(fem or []),
        tolerance=tolerance,
        face=face,
        windup=windup,
        sheets=sheets,
        inspection=report["inspection"],
        seed=seed,
        notes=notes,
        created=datetime.datetime.now().strftime("%Y-%m-%d %H:%M"),
    )
    return env.get_template(TEMPLATE).render(**context), env.get_template(SUMMARY).render(**context)


def _solid_views(drive: Drive, parts: dict | None = None) -> list[dict]:
    from markupsafe import Markup

    from .cad.parts import CircularSpline, Flexspline, WaveGenerator
    from .cad.views import svg_view

    views = []
    for label, name, part_type in (("Flexspline cup", "flexspline", Flexspline),
                                   ("Circular spline", "circular_spline", CircularSpline),
                                   ("Wave-generator cam", "wave_generator", WaveGenerator)):  # fmt: skip
        part = parts[name] if parts else part_type(drive)
        views.append({"label": label, "svg": Markup(svg_view(part)), "volume_mm3": part.volume})
    return views


def _num(value, digits=3):
    """A number for the page: fixed digits, a dash for None or infinities."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return f"{value:.{digits}f}"


def datasheet_rows(sheets: list[dict]) -> dict:
    """The datasheets' lines side by side: per figure its value, limit and source in each, and the anchor's."""
    from .datasheet import RATINGS, STIFFNESS_KEYS, _figure, anchor_text
    from .model import catalogue

    rows = []
    for key, label, unit in RATINGS:
        rows.append({"label": label, "unit": unit, "anchor": anchor_text(key, unit),
                     "cells": [{"value": _figure(s[key], unit), "limit": s["limits"][key], "source": s["sources"][key]}
                               for s in sheets]})  # fmt: skip
    rows.append({"label": "fatigue safety at the [load] rated / peak torque", "unit": "", "anchor": "-",
                 "cells": [{"value": f"{s['fatigue_safety']['rated']:.2f} / {s['fatigue_safety']['peak']:.2f}",
                            "limit": "Goodman at the tooth roots", "source": s["sources"]["repeated_peak_nm"]}
                           for s in sheets]})  # fmt: skip
    for key, label, unit in STIFFNESS_KEYS:
        if any(s["stiffness"] is not None for s in sheets):
            rows.append({"label": label, "unit": unit, "anchor": anchor_text(key, unit),
                         "cells": [{"value": _figure(s["stiffness"][key], unit) if s["stiffness"] else "-",
                                    "limit": "the loaded drive's wind-up", "source": "FE" if s["stiffness"] else "-"}
                                   for s in sheets]})  # fmt: skip
    return {"names": [s["name"] for s in sheets], "rows": rows, "series": " / ".join(catalogue.SERIES),
            "source": catalogue.SOURCE}


def _read_json(path: Path, option: str) -> dict:
    """A results file named by a report option; a one-line DesignError where it cannot be read."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise DesignError(f"{option} = {path}: cannot be read as JSON ({err})") from None


def load_datasheet(path: Path) -> dict:
    """The datasheet.json that `hdcad datasheet` writes."""
    data = _read_json(path, "--datasheet")
    missing = [k for k in ("name", "rated_torque_nm", "limits", "sources", "fatigue_safety") if k not in data]
    if missing:
        raise DesignError(f"--datasheet = {path}: no {missing[0]!r} (write it with hdcad datasheet)")
    return data


def load_stiffness(path: Path) -> dict:
    """The summary.json that `hdcad stiffness` writes into its folder."""
    data = _read_json(path, "--stiffness")
    if not isinstance(data.get("stiffness"), dict) or "curve" not in data["stiffness"]:
        raise DesignError(f"--stiffness = {path}: no 'stiffness' curve (write it with hdcad stiffness)")
    data.setdefault("compare", None)
    return data


def load_fem(path: Path) -> dict:
    """The summary.json that `hdcad fem` writes into its folder."""
    data = _read_json(path, "--fem")
    body = data.get("torque", data.get("cup", data.get("result")))
    if not isinstance(body, dict) or "max_von_mises_mpa" not in body:
        raise DesignError(f"--fem = {path}: no 'result', 'torque' or 'cup' (write it with hdcad fem)")
    data.setdefault("torque", None)
    data.setdefault("cup", None)
    data.setdefault("convergence", None)
    data.setdefault("compare", None)
    return data


def load_optimization(path: Path) -> dict:
    """The JSON written by `hdcad optimize --cases --results`, checked for the keys the report uses."""
    data = _read_json(path, "--optimization")
    for key in ("cases", "front", "constraints", "algorithm", "front_summary"):
        if key not in data:
            raise DesignError(f"--optimization = {path}: no {key!r} (write it with hdcad optimize --cases --results)")
    return data
