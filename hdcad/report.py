"""Design review report: one self-contained HTML page per design.

Everything on the page comes from the model (hdcad.model.analysis), the exact
outlines (hdcad.model.outline), the solids (hdcad.cad) and the mesh check
(hdcad.cad.check); the page is rendered from templates/report.html.j2 with every
image inline (PNG as data URIs, SVG as markup), so it opens without network or
side files. Parts that cannot be made for a design (an outline with fused roots
has no solid) are replaced by a line saying why.
"""

from __future__ import annotations

import base64
import datetime
import io
import json
import math
from pathlib import Path

import numpy as np

from .model.analysis import CONSTRAINT_MEANING, analyze, details
from .model.design import Design, DesignError
from .model.meshing import CONSTRAINT_UNITS

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"
TEMPLATE = "report.html.j2"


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
    crit = design.criteria
    m = design.gear.module
    min_tip = crit.min_tip * m
    g_min = None if report["constraints"].get("g3") is None else report["constraints"]["g3"] + crit.J0_um
    quantity = {
        "g1": ("FS tip thickness", report["tip_thickness_fs_mm"], min_tip, "mm"),
        "g2": ("CS tip thickness", report["tip_thickness_cs_mm"], min_tip, "mm"),
        "g3": ("smallest clearance g over 0..90 deg", g_min, crit.J0_um, "um"),
        "g4": ("working depth h0", report["h0"], 1.0, "modules"),
        "g5": ("clearance at the exit point", report["exit_clearance_um"], crit.Jc_um, "um"),
        "g6": ("FS root space", report["root_space_fs_mm"], min_tip, "mm"),
        "g7": ("CS root space", report["root_space_cs_mm"], min_tip, "mm"),
    }
    rows = []
    for name, margin in report["constraints"].items():
        what, value, limit, unit = quantity[name]
        passed = margin is not None and margin >= 0.0
        rows.append({
            "name": name, "what": what, "meaning": CONSTRAINT_MEANING[name], "value": value, "limit": limit,
            "unit": unit, "margin": margin, "margin_unit": CONSTRAINT_UNITS[name], "passed": passed,
        })  # fmt: skip
    return sorted(rows, key=lambda row: row["passed"])  # stable: failed first, in order


def _summary(design: Design, report: dict, extra: dict) -> dict:
    return {
        "name": design.name,
        "phi_a_deg": report["phi_a_deg"],
        "phi_a_step_deg": report["phi_a_step_deg"],
        "w0_mm": report["w0_mm"],
        "stress_ring_mpa": report["stress_ring_mpa"],
        "stress_seed_mpa": extra["stress_seed_mpa"],
        "F": report["objective"]["F"],
        "feasible": report["feasible"],
        "failed": [name for name, v in report["constraints"].items() if v is None or v < 0],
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


def build_report(
    design: Design,
    compare: Design | None = None,
    optimization: dict | None = None,
    check: bool = True,
    solids: bool = True,
    fem: list[dict] | dict | None = None,
) -> str:
    """The HTML text of the report of one design."""
    import jinja2

    from .plots import backlash_figure, check_figure, closeup_figure, pareto_figure, ring_figure

    report = analyze(design)
    extra = details(design, report)
    notes: list[str] = []
    curves = [(design.name, report)]
    other = None
    if compare is not None:
        other_report = analyze(compare)
        curves.append((compare.name, other_report))
        other = _summary(compare, other_report, details(compare, other_report))
    title = f"{design.name}" + (f" against {compare.name}" if compare is not None else "")
    figures = dict.fromkeys(("backlash", "pareto", "closeup", "ring", "check"))
    figures["backlash"] = _png(backlash_figure(curves, design.criteria, f"c(theta) and g(theta): {title}"))

    cases = None
    if optimization is not None:
        from .model.optimize import SEED_CASES, SEED_INITIAL

        cases = optimization["cases"]
        front = np.array([[p["phi_a_deg"], p["w0_mm"]] for p in optimization["front"]]).reshape(-1, 2)
        ours = [(c["case"], c["phi_a_deg"], c["w0_mm"]) for c in cases]
        seed_points = [(label, phi, w0) for label, _, _, phi, w0, _ in SEED_CASES]
        seed_points.append((SEED_INITIAL[0], SEED_INITIAL[3], SEED_INITIAL[4]))
        figures["pareto"] = _png(pareto_figure(front, ours, seed_points, f"Pareto front ({optimization['constraints']})"))

    figures["closeup"] = _attempt("close view of the tooth pairs", lambda: _png(closeup_figure(design)), notes)
    figures["ring"] = _attempt("whole-ring view", lambda: _png(ring_figure(design)), notes)

    check_result = None
    if check:
        from .cad.check import check as mesh_check

        check_result = _attempt("mesh interference check", lambda: mesh_check(design), notes)
        if check_result is not None:
            figures["check"] = _png(
                check_figure(report, design.criteria, check_result.theta_deg, check_result.mesh_um,
                             f"{design.name}: clearance on the meshes (points) and analytic (lines)")
            )  # fmt: skip
    views = []
    if solids:
        views = _attempt("views of the solids", lambda: _solid_views(design), notes) or []

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES), autoescape=jinja2.select_autoescape(["html", "j2"]),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
    )  # fmt: skip
    env.filters["num"] = _num
    return env.get_template(TEMPLATE).render(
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
        fems=[fem] if isinstance(fem, dict) else list(fem or []),
        notes=notes,
        created=datetime.datetime.now().strftime("%Y-%m-%d %H:%M"),
    )


def _solid_views(design: Design) -> list[dict]:
    from markupsafe import Markup

    from .cad.parts import CircularSpline, Flexspline, WaveGenerator
    from .cad.views import svg_view

    views = []
    for label, part_type in (("Flexspline cup", Flexspline), ("Circular spline", CircularSpline),
                             ("Wave-generator cam", WaveGenerator)):  # fmt: skip
        part = part_type(design)
        views.append({"label": label, "svg": Markup(svg_view(part)), "volume_mm3": part.volume})
    return views


def _num(value, digits=3):
    """A number for the page: fixed digits, a dash for None or infinities."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return f"{value:.{digits}f}"


def load_fem(path: Path) -> dict:
    """The summary.json that `hdcad fem` writes into its folder."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise DesignError(f"--fem = {path}: cannot be read as JSON ({err})") from None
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
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise DesignError(f"--optimization = {path}: cannot be read as JSON ({err})") from None
    for key in ("cases", "front", "constraints", "algorithm", "front_summary"):
        if key not in data:
            raise DesignError(f"--optimization = {path}: no {key!r} (write it with hdcad optimize --cases --results)")
    return data
