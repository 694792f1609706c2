"""Analysis of one design: the numbers `hdcad analyze` reports, in interface units."""

from __future__ import annotations

import math

import numpy as np

from .constraints import BY_NAME, CONSTRAINTS, active
from .design import Design
from .face import FaceEvaluation, evaluate_face, evaluation_sections, face_of
from .geometry import derive_one
from .angular import angular_backlash, angular_lines
from .inspection import inspection, inspection_lines
from .meshing import ANALYSIS_STEP_DEG, Evaluation, evaluate
from .stress import ring_bending_stress, seed_stress
from ..strength.constraints import strength_columns


def _finite_or_none(value, scale=1.0):
    value = float(value)
    return value * scale if math.isfinite(value) else None


def analyze(design: Design, theta_step_deg: float = ANALYSIS_STEP_DEG) -> dict:
    """Every number of MODEL.md for one design, as the JSON of `hdcad analyze --json`.

    Lengths in mm, backlash and clearance in um, angles in deg. The top-level figures are the design section's
    (MODEL.md 2-9). Where the sections of the face differ (coning, or teeth modified along the face) the report
    adds them (MODEL.md 10: `sections`, `phi_a_face_deg`, `phi_a_min_deg`, `F_face`, `feasible_face`), and
    `feasible` is the verdict over the whole face: every section and the design section.
    """
    derive_one(design)  # raises DesignError if the outline cannot exist
    ev = evaluate(design.gear, design.mesh.planar(), design.criteria, theta_step_deg,
                  strength=strength_columns(design))
    report = _report(design, ev)
    sections = evaluation_sections(design, "face")
    if sections.count > 1:
        fe = evaluate_face(design, design.mesh.vector(), sections, theta_step_deg, keep_curves=True)
        report.update(_face_report(design, fe))
        report["feasible_section"] = report["feasible"]
        report["feasible"] = report["feasible"] and report["feasible_face"]
        objective = report["objective"]
        objective["F_section"] = objective["F"]
        if design.criteria.objective == "face":
            objective["F"] = report["F_face"]
    report["objective"]["kind"] = design.criteria.objective if sections.count > 1 else "section"
    return report


def _face_report(design: Design, fe: FaceEvaluation) -> dict:
    """The sections of the face and the face's figures (MODEL.md 10), for one design."""
    names = {c.name for c in active(design.criteria)}
    s = fe.sections
    ev = fe.evaluation
    w0_um = fe.w0[0] * 1e3
    rows = []
    for k in range(s.count):
        i = fe.row(0, k)
        cons = {c.name: _finite_or_none(fe.constraints[0, k, j]) for j, c in enumerate(CONSTRAINTS) if c.name in names}
        rows.append({
            "u": float(s.u[k]), "distance_mm": float(s.distance_mm[k]), "scale": float(s.scale[k]),
            "weight": float(s.weights[k]), "design_section": k == s.design_index,
            "w0_um": float(w0_um * s.scale[k]), "x1": float(fe.designs[0, k, 0]),
            "phi_a_deg": float(np.degrees(fe.phi_a[0, k])), "g_min_um": _finite_or_none(fe.g_min[0, k], 1e3),
            "exit_clearance_um": _finite_or_none(fe.exit_clearance[0, k], 1e3), "constraints": cons,
            "failed": [name for name, v in cons.items() if v is None or v < 0],
            "feasible": bool(fe.feasible_sections[0, k]),
            "backlash_um": [_finite_or_none(c, 1e3) for c in ev.backlash[i]],
            "clearance_um": [_finite_or_none(c, 1e3) for c in ev.clearance[i]],
        })  # fmt: skip
    opt = design.optimizer
    F_face = float(fe.objective(opt.alpha, opt.beta)[0])
    face = face_of(design)
    return {
        "coning": {"law": face.law, "design_section": face.design_section, "sections": face.count,
                   "face_width_mm": face.face_width, "open_end_mm": face.open_end,
                   "fe_profile": [list(p) for p in face.profile] if face.profile is not None else None},
        "sections": rows,
        "phi_a_face_deg": float(np.degrees(fe.phi_a_face[0])),
        "phi_a_min_deg": float(np.degrees(fe.phi_a_min[0])),
        "F_face": F_face,
        "feasible_face": bool(fe.feasible[0]),
    }  # fmt: skip


def _report(design: Design, ev: Evaluation) -> dict:
    g = ev.geometry
    crit = design.criteria
    cons = ev.constraints[0]
    names = {c.name for c in active(crit)}
    opt = design.optimizer
    F = float(ev.objective(opt.alpha, opt.beta)[0])
    return {
        "w0_mm": float(g.w0[0]),
        "a_mm": float(g.a[0]),
        "b_mm": float(g.b[0]),
        "ra1_mm": float(g.ra1[0]),
        "rf1_mm": float(g.rf1),
        "ra2_mm": float(g.ra2[0]),
        "rf2_mm": float(g.rf2[0]),
        "h0": float(g.h0[0]),
        "tip_thickness_fs_mm": float(g.tip_thickness_fs[0]),
        "tip_thickness_cs_mm": float(g.tip_thickness_cs[0]),
        "root_space_fs_mm": float(g.root_space_fs[0]),
        "root_space_cs_mm": float(g.root_space_cs[0]),
        "theta_deg": [float(t) for t in np.degrees(ev.theta)],
        "backlash_um": [_finite_or_none(c, 1e3) for c in ev.backlash[0]],
        "clearance_um": [_finite_or_none(c, 1e3) for c in ev.clearance[0]],
        "phi_a_deg": float(np.degrees(ev.phi_a[0])),
        "phi_a_total_deg": float(np.degrees(ev.phi_a_total[0])),
        "phi_a_step_deg": float(np.degrees(ev.phi_a_step[0])),
        "theta_exit_deg": _finite_or_none(np.degrees(ev.theta_exit[0])),
        "exit_clearance_um": _finite_or_none(ev.exit_clearance[0], 1e3),
        "constraints": {c.name: _finite_or_none(cons[i]) for i, c in enumerate(CONSTRAINTS) if c.name in names},
        "feasible": bool(ev.feasible[0]),
        "stress_ring_mpa": float(ring_bending_stress(design.gear, g, design.material)[0]),
        "objective": {"alpha": opt.alpha, "beta": opt.beta, "F": F},
        "inspection": inspection(design, g.at(0)),
        "angular_backlash": angular_backlash(design, geometry=g).to_json(),
    }


def details(design: Design, report: dict) -> dict:
    """Extra figures for the human summary (not part of the JSON contract)."""
    g = derive_one(design)
    return {
        "r_mm": g.r,
        "H_mm": g.H,
        "rc_mm": g.rc,
        "rb1_mm": g.rb1,
        "rb2_mm": g.rb2,
        "r1_mm": g.r1,
        "r2_mm": g.r2,
        "ra1_eff_mm": float(g.ra1_eff[0]),
        "rf1_eff_mm": float(g.rf1_eff[0]),
        "ra2_eff_mm": float(g.ra2_eff[0]),
        "rf2_eff_mm": float(g.rf2_eff[0]),
        "fs_pointed": bool(g.fs_pointed[0]),
        "fs_fused": bool(g.fs_fused[0]),
        "cs_pointed": bool(g.cs_pointed[0]),
        "cs_fused": bool(g.cs_fused[0]),
        "stress_seed_mpa": float(seed_stress(design.gear, g, design.material)[0]),
    }


def summary_text(design: Design, report: dict) -> str:
    """Human-readable summary of an analysis."""
    extra = details(design, report)
    gear, mesh, crit = design.gear, design.mesh, design.criteria
    lines = [
        f"hdcad analysis of {design.name}",
        f"  gear: z1={gear.z1} z2={gear.z2} m={gear.module} mm alpha={gear.alpha_deg} deg "
        f"Db={gear.bore_diameter} delta={gear.rim_thickness} Sb={gear.bearing_thickness} mm",
        f"  mesh: x1={mesh.x1} x2={mesh.x2} h1={mesh.h1} h2={mesh.h2} w={mesh.w} c={mesh.c}",
        "",
        "Derived geometry (mm)",
        f"  w0 = {report['w0_mm']:.4f}   cam a = {report['a_mm']:.6f}   b = {report['b_mm']:.6f}"
        f"   neutral r = {extra['r_mm']:.4f}   H = {extra['H_mm']:.4f}",
        f"  FS: r1 = {extra['r1_mm']:.4f}  rb1 = {extra['rb1_mm']:.4f}  rf1 = {report['rf1_mm']:.4f}"
        f"  ra1 = {report['ra1_mm']:.4f}",
        f"  CS: r2 = {extra['r2_mm']:.4f}  rb2 = {extra['rb2_mm']:.4f}  ra2 = {report['ra2_mm']:.4f}"
        f"  rf2 = {report['rf2_mm']:.4f}",
        f"  h0 = {report['h0']:.4f}   tip thickness FS {report['tip_thickness_fs_mm']:.4f}"
        f"  CS {report['tip_thickness_cs_mm']:.4f}   root space FS {report['root_space_fs_mm']:.4f}"
        f"  CS {report['root_space_cs_mm']:.4f}",
    ]
    outline = []
    if extra["fs_pointed"]:
        outline.append(f"FS tooth pointed at {extra['ra1_eff_mm']:.4f} mm")
    if extra["fs_fused"]:
        outline.append(f"FS root fused at {extra['rf1_eff_mm']:.4f} mm")
    if extra["cs_pointed"]:
        outline.append(f"CS tooth pointed at {extra['ra2_eff_mm']:.4f} mm")
    if extra["cs_fused"]:
        outline.append(f"CS root fused at {extra['rf2_eff_mm']:.4f} mm")
    if outline:
        lines.append("  real outline: " + "; ".join(outline))
    exit_text = (
        f"{report['theta_exit_deg']:.3f} deg, clearance {report['exit_clearance_um']:.3f} um"
        if report["theta_exit_deg"] is not None
        else "none (the FS tip never clears the CS tip)"
    )
    lines += [
        "",
        f"Meshing (Jm = {crit.Jm_um} um)",
        f"  Phi_a = {report['phi_a_deg']:.3f} deg   (all runs {report['phi_a_total_deg']:.3f} deg,"
        f" seed-style 0.25-deg count {report['phi_a_step_deg']:.2f} deg)",
        f"  exit point {exit_text}",
        "",
        "Constraints (feasible when >= 0)",
    ]
    for name, value in report["constraints"].items():
        row = BY_NAME[name]
        status = "pass" if value is not None and value >= 0 else "FAIL"
        shown = "-inf" if value is None else f"{value:+.4f}"
        lines.append(f"  {name} = {shown:>10} {row.unit:<6} {status}   {row.expression}")
    if not crit.root_constraints:
        lines.append("  (g6 to g8 switched off: criteria.root_constraints = false)")
    obj = report["objective"]
    face = "sections" in report
    lines += [
        f"  feasible{' at the design section' if face else ''}:"
        f" {'yes' if report.get('feasible_section', report['feasible']) else 'no'}",
        *(face_lines(report) if face else []),
        "",
        f"Stress (E = {design.material.E_gpa} GPa, nu = {design.material.nu})",
        f"  ring-theory bending stress {report['stress_ring_mpa']:.2f} MPa;"
        f" seed formula (C_sigma = 1.5) {extra['stress_seed_mpa']:.2f} MPa",
        "",
        f"Objective F = {obj['alpha']} Phi_a - {obj['beta']} w0 = {obj.get('F_section', obj['F']):.4f}"
        + (f" at the design section; F_face = {obj['alpha']} Phi_a,face - {obj['beta']} w0 = {report['F_face']:.4f}"
           f" (the {obj['kind']} objective's)" if face else ""),
        "",
        *angular_lines(report["angular_backlash"]),
        "",
        *inspection_lines(report["inspection"]),
        "",
        f"Every figure is defined in hdcad/MODEL.md (sections 2 to {10 if face else 9}).",
    ]
    return "\n".join(lines)


def face_lines(report: dict) -> list[str]:
    """The face table of an analysis (MODEL.md 10), as text lines."""
    k = report["coning"]
    laws = {"none": "no coning", "linear": "linear coning",
            "fe": "coning from the 3D cup's finite elements (hdcad fem --cup, cached)"}  # fmt: skip
    rows = report["sections"]
    lines = [
        "",
        f"Face width (MODEL.md 10): {laws[k['law']]}; face {k['face_width_mm']:g} mm, from {k['open_end_mm']:g} mm"
        f" (open end, u = 0) to {k['open_end_mm'] - k['face_width_mm']:g} mm (u = 1) from the diaphragm;"
        f" design section u = {k['design_section']:g}",
        f"  {'u':>5} {'l mm':>7} {'scale':>7} {'w0 um':>7} {'x1':>7} {'Phi_a deg':>9} {'min g um':>9} {'g exit um':>9}"
        "  fails",
    ]  # fmt: skip
    for r in rows:
        mark = " (design section)" if r["design_section"] else (" (checked, not averaged)" if r["weight"] == 0 else "")
        g_exit = "-inf" if r["exit_clearance_um"] is None else f"{r['exit_clearance_um']:.3f}"
        g_min = "-" if r["g_min_um"] is None else f"{r['g_min_um']:.3f}"
        lines.append(f"  {r['u']:5.3f} {r['distance_mm']:7.2f} {r['scale']:7.4f} {r['w0_um']:7.1f} {r['x1']:7.4f}"
                     f" {r['phi_a_deg']:9.3f} {g_min:>9} {g_exit:>9}  {', '.join(r['failed']) or '-'}{mark}")  # fmt: skip
    failing = [f"{r['u']:g}" for r in rows if not r["feasible"]]
    lines += [
        f"  Phi_a,face = {report['phi_a_face_deg']:.3f} deg (the trapezoidal mean over the sections), smallest section"
        f" {report['phi_a_min_deg']:.3f} deg, F_face = {report['F_face']:.4f}",
        "  over the face: " + ("feasible, every section" if not failing else f"infeasible (fails at u = {', '.join(failing)})"),
    ]  # fmt: skip
    return lines
