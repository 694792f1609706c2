"""The cam's deformation alone: a 2D plane-strain quarter of the flexspline's toothed rim.

Plane strain because the ring theory of hdcad/MODEL.md 7 uses E' = E/(1 - nu^2),
the rim being restrained across its face width. The outline is the exact one of
hdcad.model.outline (involute flanks as splines through points of the analytic
involute, root fillets and tip and root arcs as circular arcs), meshed by gmsh
with curved 6-node triangles (CalculiX CPE6).

Load: the wave generator is rigid and imposes the neutral-curve displacement of
hdcad/MODEL.md 3 on the bore (hdcad.fem.cam). Linear elastic steel from
[material]. The FE result is the nodal von Mises stress CalculiX writes to its
.frd file (extrapolated from the integration points, averaged at nodes).

The quarter carries no torque: the loaded case, teeth in contact with the
circular spline, is hdcad.fem.torque; the cup's wall and diaphragm are in
hdcad.fem.cup.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model.design import DesignError
from .calculix import element_lines, node_lines, read_frd, run_ccx, set_lines, von_mises
from .cam import bore_displacement
from .mesh import mesh_surface, toothed_loop
from .study import Study, json_line, ring_theory_mpa, stress_location

#: Default element size at the tooth roots (mm; `make validate` runs its convergence).
MESH_SIZE_MM = 0.025
#: Model of the deformation alone, in one line.
RIM_MODEL = "2D plane strain, bore displaced by the rigid cam, NLGEOM"


@dataclass(frozen=True)
class RimResult:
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
    #: The signed hoop stress (MPa) of the outer surface at the FS roots (root circle and fillets, or the smooth
    #: rim's outside), its largest tension and compression over the quarter: the stress range a root passes
    #: through in a turn of the wave generator (hdcad/MODEL.md 12.2).
    root_hoop_max_mpa: float = float("nan")
    root_hoop_min_mpa: float = float("nan")

    def to_json(self) -> dict:
        return json_line(self)

    def summary(self) -> dict:
        return {**self.to_json(), "teeth": self.teeth, "mesh_size_mm": self.mesh_size_mm, "max_hoop_mpa": self.max_hoop_mpa,
                "root_hoop_max_mpa": self.root_hoop_max_mpa, "root_hoop_min_mpa": self.root_hoop_min_mpa}


@dataclass(frozen=True)
class _RimMesh:
    nodes: np.ndarray  # (n, 2)
    tri: np.ndarray  # CPE6 connectivity (m, 6)
    sets: dict  # node indices on the bore, on the major axis (x = 0) and on the minor axis (y = 0)


class RimStudy(Study):
    """The quarter rim under the cam's deformation; option teeth (default True: the toothed rim, else smooth)."""

    summary_key = "result"
    folder = "fem"
    job = "flexspline"
    default_size = MESH_SIZE_MM
    max_size = 1.0
    size_meaning = "element size at the tooth roots"

    @property
    def teeth(self) -> bool:
        return self.options.get("teeth", True)

    @property
    def variant(self) -> str:
        return "toothed" if self.teeth else "smooth"

    def describe(self) -> str:
        return RIM_MODEL

    def validate(self) -> None:
        z1 = self.drive.gear.z1
        if z1 % 2:
            raise DesignError(f"gear.z1 = {z1}: the quarter model needs an even z1 (teeth symmetric about both axes)")
        if self.teeth:
            self.drive.flexspline_outline  # fused roots have no outline to mesh

    def mesh(self) -> _RimMesh:
        """gmsh mesh of one quarter of the rim cross-section, 0 <= beta <= 90 deg (x, y >= 0).

        The cam, the tooth ring (tooth 0 on the major axis; on the minor axis a root
        space when z1/2 is odd, as z1 = 150, a tooth when it is even) and hence the
        load are symmetric about both axes.
        """
        drive, size = self.drive, self.mesh_size
        g = drive.geometry
        r_bore = drive.gear.bore_diameter / 2.0

        def build(occ):
            if self.teeth:
                outer = toothed_loop(occ, drive.flexspline_outline)
            else:
                outer = occ.addCurveLoop([occ.addCircle(0, 0, 0, g.rf1)])
            disk = occ.addPlaneSurface([outer])
            ring, _ = occ.cut([(2, disk)], [(2, occ.addDisk(0, 0, 0, r_bore, r_bore))])
            big = 2.0 * g.ra1
            quarter, _ = occ.intersect(ring, [(2, occ.addRectangle(0, 0, 0, big, big))])
            return quarter[0][1]

        # size h at the root circle (tooth roots and the rim's outer fibre), growing with the
        # distance from it up to 2 h but no more than a third of the rim (h if h is larger),
        # so that convergence at the roots is affordable and the wall keeps its bending
        field = f"{size} + 0.5 * Fabs(Sqrt(x * x + y * y) - {g.rf1})"
        nodes, tri = mesh_surface(build, field, max(size, min(2 * size, drive.gear.rim_thickness / 3)), size / 4)
        radius = np.hypot(nodes[:, 0], nodes[:, 1])
        tol = 1e-7 * r_bore
        sets = {
            "bore": np.flatnonzero(np.abs(radius - r_bore) < tol),
            "major": np.flatnonzero(np.abs(nodes[:, 0]) < tol),
            "minor": np.flatnonzero(np.abs(nodes[:, 1]) < tol),
        }
        return _RimMesh(nodes, tri, sets)

    def deck(self, mesh: _RimMesh, folder: Path) -> None:
        """Nodes, CPE6 elements, material, symmetry, the imposed bore displacement, and a static step
        with geometric nonlinearity (NLGEOM: the wall turns by up to about 0.01 rad, whose spurious
        strain in a linear analysis, of order the rotation squared, is a fifth of the bending strain)."""
        bore = mesh.sets["bore"]
        displacement = bore_displacement(self.drive, mesh.nodes[bore])
        mat = self.drive.material
        lines = ["** hdcad: flexspline rim cross-section, plane strain, bore displaced by the rigid cam", "*NODE, NSET=NALL"]
        lines += node_lines(mesh.nodes)
        lines.append("*ELEMENT, TYPE=CPE6, ELSET=RIM")
        lines += element_lines(mesh.tri)
        for name in ("bore", "major", "minor"):
            lines += set_lines(f"*NSET, NSET={name.upper()}", mesh.sets[name] + 1)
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
        (folder / f"{self.job}.inp").write_text("\n".join(lines))

    def solve(self, mesh: _RimMesh, folder: Path):
        return read_frd(run_ccx(folder, self.job), len(mesh.nodes))

    def result(self, mesh: _RimMesh, solved, folder: Path, seconds: float) -> RimResult:
        u, stress = solved
        nodes = mesh.nodes
        vm = von_mises(stress)
        moved = nodes + u[:, :2]
        beta = np.arctan2(moved[:, 0], moved[:, 1])
        tx, ty = np.cos(beta), -np.sin(beta)  # tangential direction in the beta convention
        hoop = stress[:, 0] * tx * tx + stress[:, 1] * ty * ty + 2 * stress[:, 3] * tx * ty
        worst = int(np.argmax(vm))
        root = self._root_surface(mesh)
        return RimResult(
            max_von_mises_mpa=float(vm[worst]),
            max_hoop_mpa=float(np.abs(hoop).max()),
            location=stress_location(self.drive, nodes[worst]) if self.teeth else "wall",
            location_xy=(float(nodes[worst, 0]), float(nodes[worst, 1])),
            ring_theory_mpa=ring_theory_mpa(self.drive),
            nodes=len(nodes),
            elements=len(mesh.tri),
            mesh_size_mm=self.mesh_size,
            teeth=self.teeth,
            seconds=seconds,
            directory=folder,
            root_hoop_max_mpa=float(hoop[root].max()),
            root_hoop_min_mpa=float(hoop[root].min()),
        )

    def _root_surface(self, mesh: _RimMesh) -> np.ndarray:
        """Indices of the outline's nodes at the FS roots: on the boundary (an edge of one triangle), from the
        root circle out to 1.5 root fillets above it (the smooth rim: its outside)."""
        tri = mesh.tri[:, :3]
        edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
        unique, count = np.unique(edges, axis=0, return_counts=True)
        boundary = np.unique(unique[count == 1])
        rf1 = self.drive.geometry.rf1
        band = 1.5 * self.drive._fillet_modules * self.drive.gear.module if self.teeth else 0.0
        radius = np.hypot(mesh.nodes[boundary, 0], mesh.nodes[boundary, 1])
        return boundary[(radius >= rf1 - 1e-6) & (radius <= rf1 + band + 1e-6)]

    def lines(self, r: RimResult) -> list[str]:
        x, y = r.location_xy
        where = f"{r.location} at ({x:.3f}, {y:.3f}) mm, {from_major_axis(x, y):.2f} deg from the major axis"
        return [f"  h = {r.mesh_size_mm:g} mm, {r.elements} elements: max von Mises {r.max_von_mises_mpa:.1f} MPa"
                f" ({where}); max hoop {r.max_hoop_mpa:.1f} MPa; ring theory {r.ring_theory_mpa:.1f} MPa;"
                f" {'toothed' if r.teeth else 'smooth'} rim; {r.seconds:.1f} s"]  # fmt: skip

    def convergence_line(self, r: RimResult) -> str:
        return self.lines(r)[0]

    def compare_with(self, other):
        if self.teeth:
            try:
                other.flexspline_outline
            except DesignError as err:
                smooth = RimStudy(self.drive, self.mesh_size, teeth=False)
                note = f"{other.name} has no toothed outline ({err}); both compared as smooth rims"
                return RimStudy(other, self.mesh_size, teeth=False), smooth, note
        return self.with_drive(other), self, ""


def from_major_axis(x, y) -> float:
    """Polar angle (deg) of a point from the nearer end of the major axis (+y or -y), signed in the beta sense."""
    import math

    return (math.degrees(math.atan2(x, y)) + 90.0) % 180.0 - 90.0
