"""Finite-element check of the flexspline stress: gmsh meshes, CalculiX solves.

The model is a 2D plane-strain cross-section of the flexspline's toothed rim,
the first step the issue allows before the 3D cup; plane strain because the
ring theory of MODEL.md 7 uses E' = E/(1 - nu^2), the rim being restrained
across its face width. The outline is the exact one of hdcad.model.outline
(involute flanks as splines through points of the analytic involute, root
fillets and tip and root arcs as circular arcs), meshed by gmsh with curved
6-node triangles (CalculiX CPE6).

Load: the wave generator is rigid and imposes the neutral-curve displacement of
MODEL.md 3 on the bore. A bore point at undeformed polar angle phi keeps its
arc length r phi along the neutral curve and its distance delta/2 inside it,
along the cam normal (the same rigid placement as the teeth): no slip between
bearing and bore, inextensible neutral line. Linear elastic steel from
[material]. The FE result is the nodal von Mises stress CalculiX writes to its
.frd file (extrapolated from the integration points, averaged at nodes).

Not modelled yet: the 3D cup (diaphragm and hub), and the torque case (teeth
loaded against the circular spline in contact); their JSON fields are null.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .model import _kernels as kern
from .model.design import Design, DesignError
from .model.geometry import derive_one
from .model.meshing import pack
from .model.outline import Arc, Involute, flexspline_outline, rotate
from .model.stress import ring_bending_stress

#: Default element size at the tooth roots (mm; converged within about 1 % on the XB60,
#: see README) and the points per involute flank of the splines.
MESH_SIZE_MM = 0.025
FLANK_POINTS = 16
#: Cam angles of the dense table that inverts the neutral-curve arc length.
ARC_TABLE = 200_001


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
        return {
            "max_von_mises_mpa": self.max_von_mises_mpa,
            "location": self.location,
            "ring_theory_mpa": self.ring_theory_mpa,
            "torsional_stiffness_nm_per_rad": None,
            "teeth_in_contact": None,
            "elements": self.elements,
            "seconds": self.seconds,
        }


def ccx_command() -> str:
    path = shutil.which("ccx")
    if path is None:
        raise DesignError("ccx = missing: install CalculiX (Debian package calculix-ccx)")
    return path


# --------------------------------------------------------------------------- geometry and mesh


def _mesh(design: Design, size: float, teeth: bool):
    """gmsh mesh of one quarter of the rim cross-section, 0 <= beta <= 90 deg (x, y >= 0).

    The cam, the tooth ring (tooth 0 on the major axis; on the minor axis a root
    space when z1/2 is odd, as z1 = 150, a tooth when it is even; z1 must be even)
    and hence the load are symmetric about both axes. Returns nodes (n, 2), CPE6 connectivity (m, 6) and
    the node indices on the bore, on the major axis (x = 0) and on the minor axis (y = 0).
    """
    import gmsh

    z1 = design.gear.z1
    if z1 % 2:
        raise DesignError(f"[gear] z1 = {z1}: the quarter model needs an even z1 (teeth symmetric about both axes)")
    g = derive_one(design)
    r_bore = design.gear.bore_diameter / 2.0
    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 2)
        gmsh.model.add("rim")
        occ = gmsh.model.occ
        if teeth:
            outer = _toothed_loop(occ, flexspline_outline(design))
        else:
            outer = occ.addCurveLoop([occ.addCircle(0, 0, 0, g.rf1)])
        disk = occ.addPlaneSurface([outer])
        ring, _ = occ.cut([(2, disk)], [(2, occ.addDisk(0, 0, 0, r_bore, r_bore))])
        big = 2.0 * float(g.ra1[0])
        quarter, _ = occ.intersect(ring, [(2, occ.addRectangle(0, 0, 0, big, big))])
        occ.synchronize()
        surface = quarter[0][1]
        # size h at the root circle (tooth roots and the rim's outer fibre), growing with the
        # distance from it up to 2 h but no more than a third of the rim (h if h is larger),
        # so that convergence at the roots is affordable and the wall keeps its bending
        field = gmsh.model.mesh.field.add("MathEval")
        gmsh.model.mesh.field.setString(field, "F", f"{size} + 0.5 * Fabs(Sqrt(x * x + y * y) - {g.rf1})")
        gmsh.model.mesh.field.setAsBackgroundMesh(field)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeMax", max(size, min(2 * size, design.gear.rim_thickness / 3)))
        gmsh.option.setNumber("Mesh.MeshSizeMin", size / 4)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.ElementOrder", 2)
        gmsh.option.setNumber("Mesh.HighOrderOptimize", 2)  # curved edges on the outline, none inverted
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        gmsh.model.mesh.generate(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        types, _, elem_nodes = gmsh.model.mesh.getElements(2, surface)
        if list(types) != [9]:  # 6-node triangles only
            raise RuntimeError(f"unexpected gmsh element types {list(types)}")
    finally:
        gmsh.finalize()
    # keep the nodes of the surface's elements (the splines' through-points are mesh nodes too)
    index = np.full(int(tags.max()) + 1, -1)
    index[tags.astype(int)] = np.arange(len(tags))
    conn = index[elem_nodes[0].astype(int)].reshape(-1, 6)
    used = np.unique(conn)
    renumber = np.full(len(tags), -1)
    renumber[used] = np.arange(len(used))
    nodes = coords.reshape(-1, 3)[used, :2]
    tri = renumber[conn]
    # counter-clockwise corners, as CalculiX expects (the surface left by the booleans may face -z)
    a, b, c = (nodes[tri[:, i]] for i in range(3))
    clockwise = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]) < 0
    tri[clockwise] = tri[clockwise][:, [0, 2, 1, 5, 4, 3]]
    radius = np.hypot(nodes[:, 0], nodes[:, 1])
    tol = 1e-7 * r_bore
    sets = {
        "bore": np.flatnonzero(np.abs(radius - r_bore) < tol),
        "major": np.flatnonzero(np.abs(nodes[:, 0]) < tol),
        "minor": np.flatnonzero(np.abs(nodes[:, 1]) < tol),
    }
    return nodes, tri, sets


def _toothed_loop(occ, outline):
    """One closed curve loop of the whole tooth ring, point tags shared between segments."""
    z = outline.teeth
    points = {}

    def point(x, y):
        key = (round(x, 9), round(y, 9))
        if key not in points:
            points[key] = occ.addPoint(x, y, 0)
        return points[key]

    centre = occ.addPoint(0, 0, 0)
    curves = []
    for k in range(z):
        a = 2 * math.pi * k / z

        def turn(p):
            return np.moveaxis(rotate(p, a), -1, 0)

        for seg in outline.segments:
            if isinstance(seg, Involute):
                x, y = turn(seg.points(FLANK_POINTS))
                tags = [point(x[0], y[0])] + [occ.addPoint(xi, yi, 0) for xi, yi in zip(x[1:-1], y[1:-1])]
                tags.append(point(x[-1], y[-1]))
                curves.append(occ.addSpline(tags))
            elif isinstance(seg, Arc):
                x, y = turn(seg.points(3))
                cx, cy = turn(np.array([seg.cx, seg.cy]))
                middle = centre if (seg.cx, seg.cy) == (0.0, 0.0) else occ.addPoint(float(cx), float(cy), 0)
                curves.append(occ.addCircleArc(point(x[0], y[0]), middle, point(x[-1], y[-1])))
            else:
                raise TypeError(seg)
    return occ.addCurveLoop(curves)


# --------------------------------------------------------------------------- load


def bore_displacement(design: Design, xy: np.ndarray) -> np.ndarray:
    """Displacement (n, 2) that the rigid cam imposes on bore points xy by the kinematics of MODEL.md 3."""
    g = derive_one(design)
    p = pack(design.gear, g)[0]
    r = g.r
    table = np.linspace(-math.pi, math.pi, ARC_TABLE)
    arc = np.array([kern.kinematics(p, t)[5] for t in table])  # neutral-curve arc length, odd and increasing
    phi = np.arctan2(xy[:, 0], xy[:, 1])
    theta = np.interp(phi * r, arc, table)
    out = np.empty_like(xy)
    half = design.gear.rim_thickness / 2.0
    for i, t in enumerate(theta):
        _, mu, rho, theta_d, *_ = kern.kinematics(p, t)
        theta_n = mu - theta_d
        out[i] = (rho * math.sin(theta_n) - half * math.sin(mu), rho * math.cos(theta_n) - half * math.cos(mu))
    return out - xy


# --------------------------------------------------------------------------- CalculiX


def write_deck(path: Path, design: Design, nodes, tri, sets, displacement) -> None:
    """CalculiX input deck: nodes, CPE6 elements, material, symmetry, imposed bore displacement,
    and a static step with geometric nonlinearity (NLGEOM: the wall turns by up to about 0.01 rad,
    whose spurious strain in a linear analysis, of order the rotation squared, is a fifth of the
    bending strain)."""
    bore = sets["bore"]
    mat = design.material
    lines = ["** hdcad: flexspline rim cross-section, plane strain, bore displaced by the rigid cam", "*NODE, NSET=NALL"]
    lines += [f"{i + 1}, {x:.12g}, {y:.12g}" for i, (x, y) in enumerate(nodes)]
    lines.append("*ELEMENT, TYPE=CPE6, ELSET=RIM")
    lines += [f"{e + 1}, " + ", ".join(str(n + 1) for n in conn) for e, conn in enumerate(tri)]
    for name in ("bore", "major", "minor"):
        lines.append(f"*NSET, NSET={name.upper()}")
        ids = [str(n + 1) for n in sets[name]]
        lines += [", ".join(ids[i : i + 12]) for i in range(0, len(ids), 12)]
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


def read_frd(path: Path, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodal displacements (n, 3) and stresses (n, 6: SXX SYY SZZ SXY SYZ SZX) of the last
    increment in a CalculiX .frd result file (2D models: the nodes of the model's plane)."""
    fields = {"DISP": np.full((n_nodes, 3), np.nan), "STRESS": np.full((n_nodes, 6), np.nan)}
    block = None
    with open(path) as f:
        for line in f:
            if line.startswith(" -4"):
                block = line.split()[1]
            elif line.startswith(" -3"):
                block = None
            elif block in fields and line.startswith(" -1"):
                node = int(line[3:13])
                if node <= n_nodes:
                    width = fields[block].shape[1]
                    fields[block][node - 1] = [float(line[13 + 12 * i : 25 + 12 * i]) for i in range(width)]
    for name, values in fields.items():
        if np.isnan(values).any():
            raise RuntimeError(f"{path}: {name} missing for some nodes")
    return fields["DISP"], fields["STRESS"]


def von_mises(s: np.ndarray) -> np.ndarray:
    sxx, syy, szz, sxy, syz, szx = s.T
    return np.sqrt(0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3 * (sxy**2 + syz**2 + szx**2))


def run_fem(design: Design, out_dir: Path, mesh_size: float = MESH_SIZE_MM, teeth: bool = True,
            job: str = "flexspline") -> FemResult:  # fmt: skip
    """Mesh, write the deck into out_dir, run CalculiX there, and read the stresses back."""
    start = time.perf_counter()
    ccx = ccx_command()
    nodes, tri, sets = _mesh(design, mesh_size, teeth)  # fused roots: a DesignError before any meshing
    disp = bore_displacement(design, nodes[sets["bore"]])
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    deck = out_dir / f"{job}.inp"
    write_deck(deck, design, nodes, tri, sets, disp)
    env = dict(os.environ, OMP_NUM_THREADS="2", CCX_NPROC_EQUATION_SOLVER="2")
    run = subprocess.run([ccx, "-i", job], cwd=out_dir, capture_output=True, text=True, env=env)
    frd = out_dir / f"{job}.frd"
    if run.returncode != 0 or not frd.exists() or "ERROR" in run.stdout:
        tail = (run.stdout + run.stderr).strip().splitlines()[-3:]
        raise RuntimeError(f"CalculiX failed on {deck}: {' | '.join(tail)}")
    u, stress = read_frd(frd, len(nodes))
    vm = von_mises(stress)
    moved = nodes + u[:, :2]
    beta = np.arctan2(moved[:, 0], moved[:, 1])
    tx, ty = np.cos(beta), -np.sin(beta)  # tangential direction in the beta convention
    hoop = stress[:, 0] * tx * tx + stress[:, 1] * ty * ty + 2 * stress[:, 3] * tx * ty
    worst = int(np.argmax(vm))
    g = derive_one(design)
    radius = float(np.hypot(*nodes[worst]))
    if not teeth or radius <= g.rf1 - 1e-3:
        location = "wall"
    elif radius <= g.rf1 + 0.5 * design.gear.module:
        location = "tooth root"
    else:
        location = "tooth"
    return FemResult(
        max_von_mises_mpa=float(vm[worst]),
        max_hoop_mpa=float(np.abs(hoop).max()),
        location=location,
        location_xy=(float(nodes[worst, 0]), float(nodes[worst, 1])),
        ring_theory_mpa=float(ring_bending_stress(design.gear, g, design.material)[0]),
        nodes=len(nodes),
        elements=len(tri),
        mesh_size_mm=mesh_size,
        teeth=teeth,
        seconds=time.perf_counter() - start,
        directory=out_dir,
    )


def run_fem_staged(design: Design, out_dir: Path, mesh_size: float = MESH_SIZE_MM, teeth: bool = True) -> FemResult:
    """run_fem in a temporary folder beside out_dir, whose files are moved in only when the solve succeeded."""
    import tempfile
    from dataclasses import replace

    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}."))
    try:
        result = run_fem(design, stage, mesh_size, teeth)
        out_dir.mkdir(exist_ok=True)
        for item in stage.iterdir():
            os.replace(item, out_dir / item.name)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return replace(result, directory=out_dir)
