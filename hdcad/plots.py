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


def pareto_figure(front, cases, seed_points, title: str = ""):
    """Pareto front (Phi_a, w0) with our weight cases and the seed's points.

    Args:
        front: rows (..., Phi_a deg, w0 mm) of feasible non-dominated designs.
        cases: list of (label, Phi_a deg, w0 mm) of our single-objective runs.
        seed_points: list of (label, Phi_a deg, w0 mm) from the seed's table.
    """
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


def check_figure(report, criteria, theta_deg, mesh_um, title: str = ""):
    """Analytic c(theta) and g(theta) with the clearance measured on the meshes as points.

    Args:
        report: analysis report dict of the design (model.analysis.analyze).
        theta_deg, mesh_um: the mesh check's cam angles and clearances.
    """
    fig = backlash_figure([("analytic", report)], criteria, title or "Mesh check against the analytic clearance")
    ax = fig.axes[0]
    ax.plot(theta_deg, mesh_um, "o", ms=4, mfc="none", color="C1", label="g measured on the meshes (trimesh)")
    ax.legend(fontsize=8, loc="upper left")
    return fig
