"""The sweep's HTML page: the table of points, each linking to its design file, and two plots."""

from __future__ import annotations

import datetime
from pathlib import Path

import numpy as np

from ..model.design import write_text_atomic

TEMPLATE = "sweep.html.j2"


def sweep_figures(rows: list) -> tuple:
    """Phi_a against w0 per size, and F per ratio (each point a marker; infeasible ones hollow)."""
    from ..plots import _figure

    fig1, ax = _figure(figsize=(7, 4.4))
    for n, size in enumerate(dict.fromkeys(r["size"] for r in rows)):
        pts = [r for r in rows if r["size"] == size]
        for feasible in (True, False):
            sel = [r for r in pts if bool(r["feasible"]) is feasible]
            if sel:
                ax.plot([r["w0_mm"] for r in sel], [_phi(r) for r in sel], "o", color=f"C{n % 10}",
                        mfc=None if feasible else "none", label=size if feasible else None)  # fmt: skip
    ax.set_xlabel("radial deformation w0 (mm)")
    ax.set_ylabel("meshing interval Phi_a (deg)")
    ax.set_title("Phi_a (over the face where it has sections) against w0, per size (hollow: infeasible)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig1.tight_layout()
    fig2, ax = _figure(figsize=(7, 4.0))
    ratios = np.array([r["ratio"] for r in rows], dtype=float)
    ax.plot(ratios, [r["F"] for r in rows], "o", mfc="none")
    ax.set_xlabel("ratio z1 / (z2 - z1)")
    ax.set_ylabel("objective F")
    ax.set_title("F per ratio")
    ax.grid(alpha=0.3)
    fig2.tight_layout()
    return fig1, fig2


def write_page(folder: Path, sweep, rows: list) -> None:
    """index.html in the sweep's folder, written atomically."""
    import jinja2

    from ..report import _num, _png

    env = jinja2.Environment(loader=jinja2.PackageLoader("hdcad", "."), autoescape=jinja2.select_autoescape(["html", "html.j2"]),
                             trim_blocks=True, lstrip_blocks=True)  # fmt: skip
    env.filters["num"] = _num
    figures = [_png(f) for f in sweep_figures(rows)] if rows else []
    html = env.get_template(TEMPLATE).render(sweep=sweep, rows=rows, figures=figures,
                                             created=datetime.datetime.now().strftime("%Y-%m-%d %H:%M"))  # fmt: skip
    write_text_atomic(Path(folder) / "index.html", html)


def _phi(row: dict) -> float:
    """The Phi_a a point's objective counts: Phi_a,face over a face, else the design section's."""
    face = row.get("phi_a_face_deg")
    return row["phi_a_deg"] if face is None or face != face else face
