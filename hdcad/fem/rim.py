"""Finite-element check of the flexspline stress: gmsh meshes, CalculiX solves.

The model is a 2D plane-strain cross-section of the flexspline's toothed rim,
the first step the issue allows before the 3D cup; plane strain because the
ring theory of MODEL.md 7 uses E' = E/(1 - nu^2), the rim being restrained
across its face width. The outline is the exact one of hdcad.model.outline
(involute flanks as splines through points of the analytic involute, root
fillets and tip and root arcs as circular arcs), meshed by gmsh with curved
6-node triangles (CalculiX CPE6).

Load: the wave generator is rigid and imposes the neutral-curve displacement of
MODEL.md 3 on the bore (hdcad.fem.cam). Linear elastic steel from [material]. The FE result is the nodal von Mises stress CalculiX writes to its
.frd file (extrapolated from the integration points, averaged at nodes).

This quarter model carries no torque; the loaded case, teeth in contact with the
circular spline, is hdcad.fem.torque. Not modelled: the 3D cup (diaphragm and hub).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..model.design import Design, DesignError
from ..model.geometry import derive_one
from ..model.outline import flexspline_outline
from ..model.stress import ring_bending_stress
from .calculix import ccx_command, element_lines, node_lines, read_frd, run_ccx, set_lines, von_mises
from .cam import bore_displacement
from .mesh import mesh_surface, toothed_loop

#: Default element size at the tooth roots (mm; converged within about 1 % on the XB60, see README).
MESH_SIZE_MM = 0.025


def json_line(result, stiffness: float | None = None, teeth: int | None = None) -> dict:
    """What `hdcad fem --json` prints, for any of the models: null for what a model does not compute."""
    return {
        "max_von_mises_mpa": result.max_von_mises_mpa,
        "location": result.location,
        "ring_theory_mpa": result.ring_theory_mpa,
        "torsional_stiffness_nm_per_rad": stiffness,
        "teeth_in_contact": teeth,
        "elements": result.elements,
        "seconds": result.seconds,
    }


@dataclass(frozen=True)
class FemResult:
    max_von_mises_mpa: float
    max_hoop_mpa: float  # largest |tangential stress|, the quantity of ring theory
    location: str  # "tooth root", "wall" or "tooth"
    location_xy: tuple
    ring_theory_mpa: float
    nodes: int
    elements: int
    mesh_size_mm: float
    teeth: bool
    seconds: float
    directory: Path

    def to_json(self) -> dict:
        return json_line(self)


def stress_location(design: Design, xy) -> str:
    """Where a flexspline point lies: "wall" below the root circle, "tooth root" up to half a module above it, else "tooth"."""
    rf1 = derive_one(design).rf1
    radius = float(np.hypot(*xy))
    if radius <= rf1 - 1e-3:
        return "wall"
    return "tooth root" if radius <= rf1 + 0.5 * design.gear.module else "tooth"


# --------------------------------------------------------------------------- geometry and mesh


def _mesh(design: Design, size: float, teeth: bool):
    """gmsh mesh of one quarter of the rim cross-section, 0 <= beta <= 90 deg (x, y >= 0).

    The cam, the tooth ring (tooth 0 on the major axis; on the minor axis a root
    space when z1/2 is odd, as z1 = 150, a tooth when it is even; z1 must be even)
    and hence the load are symmetric about both axes. Returns nodes (n, 2), CPE6 connectivity (m, 6) and
    the node indices on the bore, on the major axis (x = 0) and on the minor axis (y = 0).
    """
    z1 = design.gear.z1
    if z1 % 2:
        raise DesignError(f"[gear] z1 = {z1}: the quarter model needs an even z1 (teeth symmetric about both axes)")
    g = derive_one(design)
    r_bore = design.gear.bore_diameter / 2.0

    def build(occ):
        if teeth:
            outer = toothed_loop(occ, flexspline_outline(design))
        else:
            outer = occ.addCurveLoop([occ.addCircle(0, 0, 0, g.rf1)])
        disk = occ.addPlaneSurface([outer])
        ring, _ = occ.cut([(2, disk)], [(2, occ.addDisk(0, 0, 0, r_bore, r_bore))])
        big = 2.0 * float(g.ra1[0])
        quarter, _ = occ.intersect(ring, [(2, occ.addRectangle(0, 0, 0, big, big))])
        return quarter[0][1]

    # size h at the root circle (tooth roots and the rim's outer fibre), growing with the
    # distance from it up to 2 h but no more than a third of the rim (h if h is larger),
    # so that convergence at the roots is affordable and the wall keeps its bending
    field = f"{size} + 0.5 * Fabs(Sqrt(x * x + y * y) - {g.rf1})"
    nodes, tri = mesh_surface(build, field, max(size, min(2 * size, design.gear.rim_thickness / 3)), size / 4)
    radius = np.hypot(nodes[:, 0], nodes[:, 1])
    tol = 1e-7 * r_bore
    sets = {
        "bore": np.flatnonzero(np.abs(radius - r_bore) < tol),
        "major": np.flatnonzero(np.abs(nodes[:, 0]) < tol),
        "minor": np.flatnonzero(np.abs(nodes[:, 1]) < tol),
    }
    return nodes, tri, sets


# --------------------------------------------------------------------------- CalculiX


def write_deck(path: Path, design: Design, nodes, tri, sets, displacement) -> None:
    """CalculiX input deck: nodes, CPE6 elements, material, symmetry, imposed bore displacement,
    and a static step with geometric nonlinearity (NLGEOM: the wall turns by up to about 0.01 rad,
    whose spurious strain in a linear analysis, of order the rotation squared, is a fifth of the
    bending strain)."""
    bore = sets["bore"]
    mat = design.material
    lines = ["** hdcad: flexspline rim cross-section, plane strain, bore displaced by the rigid cam", "*NODE, NSET=NALL"]
    lines += node_lines(nodes)
    lines.append("*ELEMENT, TYPE=CPE6, ELSET=RIM")
    lines += element_lines(tri)
    for name in ("bore", "major", "minor"):
        lines += set_lines(f"*NSET, NSET={name.upper()}", sets[name] + 1)
    lines += [
        "*MATERIAL, NAME=STEEL",
        "*ELASTIC",
        f"{mat.E_gpa * 1e3:.6g}, {mat.nu:.6g}",  # MPa with mm
        "*SOLID SECTION, ELSET=RIM, MATERIAL=STEEL",
        "1.0",
        "*STEP, NLGEOM",
        "*STATIC",
        "*BOUNDARY",
        "MAJOR, 1, 1, 0.0",  # symmetry about the major axis (x = 0)
        "MINOR, 2, 2, 0.0",  # symmetry about the minor axis (y = 0)
    ]
    for n, (ux, uy) in zip(bore, displacement):
        lines.append(f"{n + 1}, 1, 1, {ux:.12g}")
        lines.append(f"{n + 1}, 2, 2, {uy:.12g}")
    lines += ["*NODE FILE", "U", "*EL FILE", "S", "*END STEP", ""]
    path.write_text("\n".join(lines))


def run_fem(design: Design, out_dir: Path, mesh_size: float = MESH_SIZE_MM, teeth: bool = True,
            job: str = "flexspline") -> FemResult:  # fmt: skip
    """Mesh, write the deck into out_dir, run CalculiX there, and read the stresses back."""
    start = time.perf_counter()
    ccx_command()
    nodes, tri, sets = _mesh(design, mesh_size, teeth)  # fused roots: a DesignError before any meshing
    disp = bore_displacement(design, nodes[sets["bore"]])
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_deck(out_dir / f"{job}.inp", design, nodes, tri, sets, disp)
    u, stress = read_frd(run_ccx(out_dir, job), len(nodes))
    vm = von_mises(stress)
    moved = nodes + u[:, :2]
    beta = np.arctan2(moved[:, 0], moved[:, 1])
    tx, ty = np.cos(beta), -np.sin(beta)  # tangential direction in the beta convention
    hoop = stress[:, 0] * tx * tx + stress[:, 1] * ty * ty + 2 * stress[:, 3] * tx * ty
    worst = int(np.argmax(vm))
    g = derive_one(design)
    return FemResult(
        max_von_mises_mpa=float(vm[worst]),
        max_hoop_mpa=float(np.abs(hoop).max()),
        location=stress_location(design, nodes[worst]) if teeth else "wall",
        location_xy=(float(nodes[worst, 0]), float(nodes[worst, 1])),
        ring_theory_mpa=float(ring_bending_stress(design.gear, g, design.material)[0]),
        nodes=len(nodes),
        elements=len(tri),
        mesh_size_mm=mesh_size,
        teeth=teeth,
        seconds=time.perf_counter() - start,
        directory=out_dir,
    )


def staged(run, out_dir: Path):
    """run(stage) in a temporary folder beside out_dir, whose files are moved in only when it succeeded;
    the result with its directory set to out_dir."""
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}."))
    try:
        result = run(stage)
        out_dir.mkdir(exist_ok=True)
        for item in stage.iterdir():
            os.replace(item, out_dir / item.name)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return replace(result, directory=out_dir)


def run_fem_staged(design: Design, out_dir: Path, mesh_size: float = MESH_SIZE_MM, teeth: bool = True) -> FemResult:
    """run_fem into out_dir, whole or not at all."""
    return staged(lambda stage: run_fem(design, stage, mesh_size, teeth), out_dir)
