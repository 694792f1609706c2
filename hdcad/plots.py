"""Matplotlib figures of the model's curves (no CAD). Files are written whole or not at all."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np


def _figure(*args, **kwargs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(*args, **kwargs)


def save_atomic(fig, path: str | Path) -> None:
    """Save a figure under a temporary name in the target folder, then rename."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=120)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)


def backlash_figure(curves, criteria, title: str = ""):
    """c(theta) and g(theta) of one or more designs with the J0, Jm and Jc lines.

    Args:
        curves: list of (label, analysis report dict) pairs.
        criteria: the Criteria whose lines are drawn (um).
    """
    fig, ax = _figure(figsize=(8, 4.8))
    styles = ["C0", "C3", "C2", "C1"]
    for (label, rep), colour in zip(curves, styles):
        theta = np.asarray(rep["theta_deg"])
        c = np.array([np.nan if v is None else v for v in rep["backlash_um"]])
        g = np.array([np.nan if v is None else v for v in rep["clearance_um"]])
        ax.plot(theta, c, color=colour, lw=1.6, label=f"{label}: c(theta), Phi_a = {rep['phi_a_deg']:.2f} deg")
        ax.plot(theta, g, color=colour, lw=1.0, ls="--", label=f"{label}: g(theta)")
    for value, name, style in (
        (criteria.Jm_um, "Jm", "-."),
        (criteria.Jc_um, "Jc", ":"),
        (criteria.J0_um, "J0", ":"),
    ):
        ax.axhline(value, color="0.4", lw=0.9, ls=style)
        ax.annotate(f"{name} = {value:g} um", (89.5, value), ha="right", va="bottom", fontsize=8, color="0.3")
    ax.axhline(0.0, color="k", lw=0.6)
    finite = []
    for _, rep in curves:
        finite += [v for v in rep["backlash_um"] if v is not None]
    top = max(30.0, min(80.0, np.nanpercentile(finite, 60) if finite else 30.0))
    ax.set_ylim(-10.0, top)
    ax.set_xlim(0, 90)
    ax.set_xlabel("cam angle theta (deg)")
    ax.set_ylabel("backlash c, clearance g (um)")
    ax.set_title(title or "Tip-normal backlash c and profile clearance g")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return fig


def pareto_figure(front, cases, seed_points=None, title: str = ""):
    """Pareto front (Phi_a, w0) with our weight cases and the seed's points.

    Args:
        front: rows (..., Phi_a deg, w0 mm) of feasible non-dominated designs.
        cases: list of (label, Phi_a deg, w0 mm) of our single-objective runs.
        seed_points: list of (label, Phi_a deg, w0 mm); None: the seed paper's cases and initial design.
    """
    if seed_points is None:
        from .model import seed

        seed_points = [(c.label, c.phi_a_deg, c.w0_mm) for c in (*seed.CASES, seed.INITIAL)]
    fig, ax = _figure(figsize=(7, 4.8))
    if len(front):
        ax.plot(front[:, -2], front[:, -1], "o-", color="C0", ms=3, lw=1, label="Pareto front (this model)")
    for label, phi, w0 in cases:
        ax.plot(phi, w0, "s", color="C2", ms=6)
        ax.annotate(label, (phi, w0), textcoords="offset points", xytext=(4, 4), fontsize=8, color="C2")
    for label, phi, w0 in seed_points:
        ax.plot(phi, w0, "^", color="C3", ms=6)
        ax.annotate(label, (phi, w0), textcoords="offset points", xytext=(4, -10), fontsize=8, color="C3")
    ax.plot([], [], "s", color="C2", label="our weight cases")
    ax.plot([], [], "^", color="C3", label="seed's table (its own model)")
    ax.set_xlabel("meshing interval Phi_a (deg)")
    ax.set_ylabel("radial deformation w0 (mm)")
    ax.set_title(title or "Meshing interval against radial deformation")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def sections_figure(report: dict, criteria, title: str = ""):
    """c(theta) (top) and g(theta) (below) of every section of the face on one plot (MODEL.md 10).

    Args:
        report: an analysis with its sections (hdcad.model.analysis.analyze).
        criteria: the Criteria whose lines are drawn (um).
    """
    import matplotlib

    fig, (top, bottom) = _figure(2, 1, figsize=(8, 6.4), sharex=True)
    theta = np.asarray(report["theta_deg"])
    colours = matplotlib.colormaps["viridis"]
    rows = report["sections"]
    for k, row in enumerate(rows):
        colour = colours(k / max(len(rows) - 1, 1))
        c = np.array([np.nan if v is None else v for v in row["backlash_um"]])
        g = np.array([np.nan if v is None else v for v in row["clearance_um"]])
        label = (f"u = {row['u']:g}{' (design)' if row['design_section'] else ''}: w0 {row['w0_um']:.1f} um,"
                 f" Phi_a {row['phi_a_deg']:.2f} deg")  # fmt: skip
        top.plot(theta, c, color=colour, lw=1.4, label=label)
        bottom.plot(theta, g, color=colour, lw=1.2, label=f"u = {row['u']:g}: min g {row['g_min_um']:.2f} um")
    top.axhline(criteria.Jm_um, color="0.4", lw=0.9, ls="-.")
    top.annotate(f"Jm = {criteria.Jm_um:g} um", (89.5, criteria.Jm_um), ha="right", va="bottom", fontsize=8)
    for value, name in ((criteria.J0_um, "J0"), (0.0, "")):
        bottom.axhline(value, color="0.4" if name else "k", lw=0.9 if name else 0.6, ls=":" if name else "-")
    bottom.annotate(f"J0 = {criteria.J0_um:g} um", (89.5, criteria.J0_um), ha="right", va="bottom", fontsize=8)
    top.set_ylim(-10.0, 40.0)
    g_all = [v for row in rows for v in row["clearance_um"] if v is not None]
    bottom.set_ylim(max(-40.0, min(g_all, default=-10.0) - 2.0), 40.0)
    bottom.set_xlim(0, 90)
    bottom.set_xlabel("cam angle theta (deg)")
    top.set_ylabel("backlash c (um)")
    bottom.set_ylabel("clearance g (um)")
    top.set_title(title or "c and g of every section of the face (u = 0 at the open end)")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return fig


def modified_teeth_figure(drive, exaggeration: float = 20.0, title: str = ""):
    """The FS tooth modified along the face: its outline at the open end, the design section and the inner end
    (the change about the design section's outline magnified), and the profile shift, the tooth thickness and the
    coning's w0 along the face (MODEL.md 10)."""
    from dataclasses import replace

    from .model.face import face_of, profile_shift
    from .model.outline import flexspline_outline

    design = drive.design
    face = face_of(design)
    mesh, u_d = design.mesh, face.design_section
    fig, (left, right) = _figure(1, 2, figsize=(11, 4.6), gridspec_kw={"width_ratios": [1.0, 1.2]})
    base = drive.flexspline_outline.sector_points(80)
    for u, colour, name in ((0.0, "C3", "open end, u = 0"), (u_d, "k", f"design section, u = {u_d:g}"),
                            (1.0, "C0", "inner end, u = 1")):  # fmt: skip
        x1 = float(profile_shift(mesh.x1, mesh.taper, mesh.crowning, u, u_d))
        section = replace(design.with_mesh(replace(mesh, x1=x1)))
        pts = flexspline_outline(section, drive.sizes.root_fillet).sector_points(80)
        shown = base + exaggeration * (pts - base)
        left.plot(shown[:, 0], shown[:, 1], color=colour, lw=1.2, label=name)
    g = drive.geometry
    left.set_ylim(g.rf1 - 0.3 * drive.gear.module, g.ra1 + 0.3 * drive.gear.module)
    left.set_aspect("equal")
    left.set_xlabel("x (mm)")
    left.set_ylabel("y (mm)")
    left.set_title(f"FS tooth, changes along the face x{exaggeration:g}", fontsize=10)
    left.legend(fontsize=8, loc="lower center")
    u = np.linspace(0.0, 1.0, 101)
    x1u = profile_shift(mesh.x1, mesh.taper, mesh.crowning, u, u_d)
    ds_um = 2 * drive.gear.module * np.tan(drive.gear.alpha) * (x1u - mesh.x1) * 1e3  # s1 = m (pi/2 + 2 x1 tan alpha)
    right.plot(u, ds_um, color="C2", lw=1.6, label="FS tooth thickness on the reference circle, change (um)")
    w0 = drive.geometry.w0
    right.plot(u, (face.scale(u) - 1.0) * w0 * 1e3, color="C1", lw=1.2, ls="--",
               label=f"coning: w0(u) - w0 (um), {face.law} law")  # fmt: skip
    for k in face.sections().u:
        right.axvline(k, color="0.8", lw=0.6)
    right.axhline(0.0, color="k", lw=0.6)
    right.set_xlabel("u, fraction of the face width from the open end")
    right.set_ylabel("um")
    right.set_title(f"taper {mesh.taper:+.4f}, crowning {mesh.crowning:+.4f}: x1 from {x1u[0]:.4f} (open end) to"
                    f" {x1u[-1]:.4f}", fontsize=10)  # fmt: skip
    right.grid(alpha=0.3)
    right.legend(fontsize=8)
    fig.suptitle(title or f"{drive.name}: the flexspline's teeth along the face", fontsize=11)
    fig.tight_layout()
    return fig


def check_figure(report, criteria, result, title: str = ""):
    """Analytic c(theta) and g(theta) with c and g measured on the solids as points, and (where the check
    measured it) the angular backlash of the model and of the solids over the wave-generator angle.

    Args:
        report: analysis report dict of the design (model.analysis.analyze).
        result: the mesh check (hdcad.cad.check.CheckResult).
    """
    fig = backlash_figure([("analytic", report)], criteria, title or "Mesh check against the analytic clearance")
    ax = fig.axes[0]
    ax.plot(result.theta_deg, result.mesh_um, "o", ms=4, mfc="none", color="C1", label="g measured on the solids")
    if result.backlash_mesh_um is not None:
        ax.plot(result.theta_deg, result.backlash_mesh_um, "s", ms=4, mfc="none", color="C0",
                label="c by ray casting on the solids")  # fmt: skip
    ax.legend(fontsize=8, loc="upper left")
    if result.angular is not None:
        a = result.angular
        fig.set_size_inches(fig.get_size_inches()[0], fig.get_size_inches()[1] * 1.45)
        ax.set_position([0.1, 0.42, 0.85, 0.5])
        ax2 = fig.add_axes([0.1, 0.07, 0.85, 0.25])
        ax2.plot(a.model.wg_angle_deg, a.model.total_arcsec, "-", color="C2", label="model")
        ax2.plot(a.model.wg_angle_deg, a.total_arcsec, "o", ms=4, mfc="none", color="C3", label="solids (fcl)")
        ax2.set_xlabel("wave-generator angle (deg), one pitch of the tooth pattern")
        ax2.set_ylabel("angular backlash (arcsec)")
        ax2.grid(alpha=0.3)
        ax2.legend(fontsize=8)
    return fig


# --------------------------------------------------------------------------- geometry pictures


def closeup_figure(drive, teeth=(0, 1, 2, 3), title: str = ""):
    """Tooth pairs around the major axis at wave-generator angle 0, from the exact outlines.

    Top: FS teeth -2..4 in the CS at true scale. Below, one panel per FS tooth in
    ``teeth``: a window around the closest point of the FS and CS outlines in
    micrometres, with the clearance measured on these outlines and the analytic
    g(theta) of the model at the tooth's cam angle.
    """
    from scipy.spatial import cKDTree

    from .model import curves
    from .model.outline import place, rotate

    fs = drive.flexspline_outline
    cs = drive.circular_spline_outline
    z1, z2 = drive.gear.z1, drive.gear.z2
    r = drive.geometry.r
    cams = drive.kinematics.tooth_cam_angles(0.0)
    rows = drive.kinematics.tooth_placements(0.0, cams)
    m = drive.gear.module
    pitch = 2 * np.pi * r / z1
    ra2 = drive.geometry.ra2
    xlim, ylim = (-2.5 * pitch, 4.5 * pitch), (ra2 - 1.8 * m, ra2 + 2.0 * m)
    # the top row as tall as its true scale needs (no blank band above or below it), the windows square
    top = 9.0 * (ylim[1] - ylim[0]) / (xlim[1] - xlim[0])
    window = 9.0 / len(teeth) - 0.5
    fig = _figure(figsize=(10, top + window + 1.8))[0]
    fig.clf()
    grid = fig.add_gridspec(2, len(teeth), height_ratios=[top, window])
    ax = fig.add_subplot(grid[0, :])
    fs_coarse = fs.sector_points(60)
    # CS material: the teeth's outline closed by an arc outside the roots
    cs_band = np.vstack([rotate(cs.sector_points(60), 2 * np.pi * j / z2) for j in range(-3, 5)])
    rad = np.hypot(cs_band[:, 0], cs_band[:, 1]).max() + 2 * m
    cs_fill = np.vstack([cs_band, (cs_band / np.hypot(cs_band[:, :1], cs_band[:, 1:2]) * rad)[::-1]])
    ax.fill(cs_fill[:, 0], cs_fill[:, 1], color="0.85", lw=0)
    ax.plot(cs_band[:, 0], cs_band[:, 1], color="0.35", lw=0.8)
    for k in range(-2, 5):
        pts = place(fs_coarse, rows[k % z1], r)
        inner = pts - 2 * m * pts / np.hypot(pts[:, :1], pts[:, 1:2])
        ax.fill(np.r_[pts[:, 0], inner[::-1, 0]], np.r_[pts[:, 1], inner[::-1, 1]], color="C0", alpha=0.25, lw=0)
        ax.plot(pts[:, 0], pts[:, 1], color="C0", lw=1.0)
        ax.annotate(f"{k}", (rows[k % z1][0], rows[k % z1][1] - 0.9 * m), ha="center", fontsize=7, color="C0")
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title or f"{drive.name}: FS teeth (blue) in the CS (grey) around the major axis, true scale")
    _, g = curves(drive.gear, drive.mesh.planar(), cams[list(teeth)])
    fs_dense = fs.sector_points(3000)
    cs_dense = np.vstack([rotate(cs.sector_points(3000), 2 * np.pi * j / z2) for j in range(-3, 5)])
    cs_tree = cKDTree(cs_dense)
    for i, k in enumerate(teeth):
        axz = fig.add_subplot(grid[1, i])
        pts = place(fs_dense, rows[k % z1], r)
        dist, idx = cs_tree.query(pts)
        best = int(np.argmin(dist))
        p, q = pts[best], cs_dense[idx[best]]
        centre = 0.5 * (p + q)
        half = max(4.0, 2.5 * dist[best] * 1e3)  # um
        for arr, colour in ((pts, "C0"), (cs_dense, "0.35")):
            near = np.all(np.abs(arr - centre) * 1e3 < 1.5 * half, axis=1)
            local = (arr[near] - centre) * 1e3
            axz.plot(local[:, 0], local[:, 1], ".", ms=1.2, color=colour)
        axz.annotate("", xy=((q - centre) * 1e3), xytext=((p - centre) * 1e3),
                     arrowprops=dict(arrowstyle="<->", color="C3", lw=0.8))  # fmt: skip
        axz.set_xlim(-half, half)
        axz.set_ylim(-half, half)
        axz.set_aspect("equal")
        axz.tick_params(labelsize=7)
        axz.set_xlabel("um", fontsize=7)
        axz.set_title(f"tooth {k}, theta {np.degrees(cams[k]):.2f} deg\noutlines {dist[best] * 1e3:.2f} um,"
                      f" model g {g[0, i] * 1e3:.2f} um", fontsize=8)  # fmt: skip
    fig.tight_layout()
    return fig


def ring_figure(drive, wg_angle_deg: float = 0.0, exaggeration: float = 6.0, title: str = ""):
    """The deformed FS tooth ring inside the CS at a wave-generator angle.

    Radii are drawn as r_ref + exaggeration (r - r_ref) about the CS tip radius for
    both rings alike, so the radial deformation (a fraction of a millimetre on a
    radius of tens) shows; angles are true.
    """
    from .model.outline import place

    g = drive.geometry
    ref = g.ra2
    fs = drive.flexspline_outline.sector_points(10)
    cs_ring = drive.circular_spline_outline.ring_points(8)
    rows = drive.kinematics.tooth_placements(np.radians(wg_angle_deg))

    def squash(pts):
        rad = np.hypot(pts[:, 0], pts[:, 1])
        scale = (ref + exaggeration * (rad - ref)) / rad
        return pts * scale[:, None]

    fig, ax = _figure(figsize=(7, 7))
    cs_pts = squash(np.vstack([cs_ring, cs_ring[:1]]))
    ax.plot(cs_pts[:, 0], cs_pts[:, 1], color="0.35", lw=0.5, label="circular spline")
    fs_ring = np.vstack([place(fs, row, g.r) for row in rows])
    fs_pts = squash(np.vstack([fs_ring, fs_ring[:1]]))
    ax.plot(fs_pts[:, 0], fs_pts[:, 1], color="C0", lw=0.5, label="flexspline on the cam")
    ax.plot([0, 0], [-ref * 1.05, ref * 1.05], color="C3", lw=0.6, ls="--", label="cam major axis")
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(title or f"{drive.name}: deformed flexspline in the circular spline,"
                 f" radial scale x{exaggeration:g} about ra2", fontsize=10)  # fmt: skip
    fig.tight_layout()
    return fig


def tolerance_figure(analysis, nominal: dict, title: str = ""):
    """Histograms of Phi_a and of the min clearance g over a tolerance sample, with the nominal values and
    the limits, and the first-order variance shares of each tolerance.

    Args:
        analysis: a hdcad.model.tolerance.ToleranceAnalysis.
        nominal: the design's own analysis (hdcad analyze's dict).
    """
    data = analysis.to_json()
    s = analysis.samples
    crit = analysis.design.criteria
    fig, axes = _figure(1, 3, figsize=(13, 4.2))
    ax = axes[0]
    face = "sections" in nominal
    phi_nominal = nominal["phi_a_face_deg"] if face else nominal["phi_a_deg"]
    ax.hist(s.phi_a_deg, bins=60, color="C0", alpha=0.75)
    ax.axvline(phi_nominal, color="k", lw=1.2, label=f"nominal {phi_nominal:.2f} deg")
    ax.axvline(data["phi_a_deg"]["p05"], color="C3", ls="--", lw=1.0, label=f"5 % {data['phi_a_deg']['p05']:.2f} deg")
    ax.set_xlabel("Phi_a,face over the face (deg)" if face else "Phi_a (deg)")
    ax.set_ylabel("samples")
    ax.legend(fontsize=8)
    ax = axes[1]
    g = np.nan_to_num(s.min_clearance_um, nan=-1e3)
    ax.hist(np.clip(g, -10, None), bins=60, color="C2", alpha=0.75)
    g_nominal = (min((row["g_min_um"] for row in nominal["sections"] if row["g_min_um"] is not None), default=np.nan)
                 if face else nominal["constraints"]["g3"] + crit.J0_um)  # fmt: skip
    ax.axvline(g_nominal, color="k", lw=1.2, label=f"nominal {g_nominal:.2f} um")
    ax.axvline(crit.J0_um, color="C3", lw=1.2, label=f"J0 = {crit.J0_um:g} um")
    ax.set_xlabel("min clearance g over the face (um)" if face else "min clearance g (um)")
    ax.legend(fontsize=8)
    ax.set_title(f"yield {100 * data['yield']:.1f} % of {data['samples']} samples", fontsize=10)
    ax = axes[2]
    keys = analysis.tolerances.varying
    y = np.arange(len(keys))
    ax.barh(y - 0.2, [data["sensitivity"][k]["phi_a_share"] for k in keys], 0.4, color="C0", label="Phi_a")
    ax.barh(y + 0.2, [data["sensitivity"][k]["min_clearance_share"] for k in keys], 0.4, color="C2", label="min g")
    ax.set_yticks(y)
    ax.set_yticklabels([k.replace("_um", "").replace("_", " ") for k in keys], fontsize=8)
    ax.set_xlabel("share of the variance (first order)")
    ax.legend(fontsize=8)
    fig.suptitle(title or f"{analysis.design.name}: manufacturing tolerances", fontsize=11)
    fig.tight_layout()
    return fig


def windup_figure(curves, title: str = ""):
    """The wind-up of each (name, summary) at the output, summary the JSON of hdcad stiffness: its loop with its
    three-segment fit and the anchor catalogue's line, the teeth in contact against torque, and the compliance split."""
    from .fem.windup import ThreeSegments, branches
    from .model import catalogue

    arcmin = 60 * 180 / np.pi
    fig, (ax, teeth, split) = _figure(1, 3, figsize=(15, 4.8))
    top = max(w["peak_torque_nm"] for _, w in curves)
    grid = np.linspace(-top, top, 201)
    for k, (name, w) in enumerate(curves):
        points = w["curve"]
        t = np.array([p["torque_nm"] for p in points])
        r = np.array([p["rotation_rad"] for p in points]) * arcmin
        line, = ax.plot(r, t, marker="o", ms=3, label=f"{name} (loop)")
        fit = ThreeSegments(w["T1_nm"], w["T2_nm"], w["K1"], w["K2"], w["K3"])
        ax.plot(fit.rotation(grid) * arcmin, grid, ls="--", color=line.get_color(), lw=1,
                label=f"{name}: fit K1 {fit.K1:.3g}, K2 {fit.K2:.3g}, K3 {fit.K3:.3g} N m/rad")  # fmt: skip
        up = branches(np.array([p["applied_nm"] for p in points]))["loading"]
        teeth.plot(t[up], [points[i]["teeth_in_contact"] for i in up], marker="o", label=name)
        shares = [(points[i]["torque_nm"], points[i]["compliance_share"]) for i in up if points[i]["compliance_share"]]
        if shares:
            x = np.array([s[0] for s in shares]) + 0.02 * top * k
            bottom = np.zeros(len(x))
            for part in ("ring", "bearing", "cup"):
                values = np.array([s[1][part] for s in shares])
                split.bar(x, values, width=0.02 * top, bottom=bottom, label=f"{name}: {part}")
                bottom += values
    ax.plot([catalogue.rotation(v) * arcmin for v in grid], grid, color="k", lw=1.2,
            label=f"{catalogue.SOURCE}: K1 {catalogue.K1:.3g}, K2 {catalogue.K2:.3g}, K3 {catalogue.K3:.3g}")
    ax.set(xlabel="output rotation, arcmin", ylabel="output torque, N m", title=title or "wind-up, wave generator locked")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    teeth.set(xlabel="output torque, N m", ylabel="flexspline teeth in contact", title="teeth in contact (loading)")
    teeth.grid(alpha=0.3)
    teeth.legend(fontsize=8)
    split.set(xlabel="output torque, N m", ylabel="share of the wind-up", title="compliance split (loading)", ylim=(0, 1))
    split.legend(fontsize=7)
    fig.tight_layout()
    return fig
