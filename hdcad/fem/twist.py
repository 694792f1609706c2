"""The flexspline cup's wall and diaphragm in torsion: the compliance in series with the teeth
(hdcad/MODEL.md 11.3).

The output torque enters the cup at its toothed rim and leaves at the hub. Between them the
wall twists as a tube and the diaphragm as an annular plate. Both closed forms (Roark,
"Formulas for Stress and Strain", 7th ed., table 10.1 case 1 and the annular plate's shear
tau = T / (2 pi r^2 t)):

    wall       theta = T L / (G J),  J = pi/2 (ro^4 - ri^4), L from the face's inner end to the diaphragm's mid-plane
    diaphragm  theta = T / (4 pi G t) (1/a^2 - 1/b^2),  a the hub's radius, b the wall's mid-radius

The FE model is the 3D cup's mesh (hdcad.fem.cup, the same profile and elements, without the
bearing's sleeve): a quarter, linear, the hub clamped and the rim turned as a rigid ring by a
small rotation; the torque is the rim's reaction moment. The torsion of an axisymmetric body
has no radial or axial displacement, so the quarter's cut planes hold those two and leave the
hoop free: exact for this load.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..drive import Drive
from .calculix import element_lines, node_lines, read_frd_steps, run_ccx, set_lines
from .cup import CUP_LAYERS, CUP_MESH_SIZE_MM, _mesh, _profile

#: Rotation (rad) imposed on the rim: the model is linear, any small angle gives the same stiffness.
TWIST_RAD = 1e-4
#: Largest difference of the FE and the closed form allowed by the check.
TWIST_AGREEMENT = 0.05


@dataclass(frozen=True)
class CupTwist:
    """The cup's torsional stiffness at the output, N m/rad."""

    fe_nm_per_rad: float
    closed_form_nm_per_rad: float
    wall_nm_per_rad: float  # the wall's closed form alone
    diaphragm_nm_per_rad: float  # the diaphragm's closed form alone
    wall_length_mm: float
    elements: int
    seconds: float = 0.0

    @property
    def agreement(self) -> float:
        """FE over closed form, less 1."""
        return self.fe_nm_per_rad / self.closed_form_nm_per_rad - 1.0

    def to_json(self) -> dict:
        return {"fe_nm_per_rad": self.fe_nm_per_rad, "closed_form_nm_per_rad": self.closed_form_nm_per_rad,
                "wall_nm_per_rad": self.wall_nm_per_rad, "diaphragm_nm_per_rad": self.diaphragm_nm_per_rad,
                "wall_length_mm": self.wall_length_mm, "agreement": self.agreement, "elements": self.elements,
                "passed": abs(self.agreement) <= TWIST_AGREEMENT}  # fmt: skip


def closed_form(drive: Drive) -> tuple[float, float, float]:
    """The wall's, the diaphragm's and the cup's torsional stiffness (N m/rad) of the closed forms."""
    s, mat = drive.sizes, drive.material
    G = mat.E_gpa * 1e3 / (2.0 * (1.0 + mat.nu))  # MPa
    ri = drive.gear.bore_diameter / 2.0
    ro = ri + s.wall_thickness
    length = s.cup_length - s.diaphragm_thickness / 2.0 - s.face_width
    J = math.pi / 2.0 * (ro**4 - ri**4)
    wall = G * J / length  # N mm / rad
    a, b = s.hub_diameter / 2.0, ri + s.wall_thickness / 2.0
    diaphragm = 4.0 * math.pi * G * s.diaphragm_thickness / (1.0 / a**2 - 1.0 / b**2)
    cup = 1.0 / (1.0 / wall + 1.0 / diaphragm)
    return wall / 1e3, diaphragm / 1e3, cup / 1e3


def cup_twist(drive: Drive, folder: Path, mesh_size: float = CUP_MESH_SIZE_MM) -> CupTwist:
    """Solve the cup in torsion in folder (CalculiX) and compare with the closed form."""
    import time

    start = time.perf_counter()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    p = _profile(drive, False)
    layers = max(4, round(CUP_LAYERS * CUP_MESH_SIZE_MM / mesh_size))
    nodes, hexes, in_sleeve = _mesh(p, mesh_size, layers)
    hexes = hexes[~in_sleeve]
    used = np.unique(hexes)
    renumber = np.full(len(nodes), -1)
    renumber[used] = np.arange(len(used))
    nodes, hexes = nodes[used], renumber[hexes]
    x, y, z = nodes.T
    r = np.hypot(x, y)
    tol = 1e-6
    s = drive.sizes
    rim = np.flatnonzero(z <= p.face_width + tol)
    hub = np.flatnonzero(np.abs(r - s.hub_diameter / 2.0) < tol)
    on_major, on_minor = np.abs(x) < tol, np.abs(y) < tol  # the y-z plane (radial = y) and the x-z plane
    mat = drive.material
    lines = ["** hdcad: the flexspline cup in torsion, quarter, linear", "*NODE, NSET=NALL"]
    lines += node_lines(nodes) + ["*ELEMENT, TYPE=C3D20R, ELSET=CUP"] + element_lines(hexes)
    lines += set_lines("*NSET, NSET=RIM", rim + 1) + set_lines("*NSET, NSET=HUB", hub + 1)
    lines += set_lines("*NSET, NSET=MAJOR", np.flatnonzero(on_major & (z > p.face_width + tol)) + 1)
    lines += set_lines("*NSET, NSET=MINOR", np.flatnonzero(on_minor & (z > p.face_width + tol)) + 1)
    lines += ["*MATERIAL, NAME=STEEL", "*ELASTIC", f"{mat.E_gpa * 1e3:.6g}, {mat.nu:.6g}",
              "*SOLID SECTION, ELSET=CUP, MATERIAL=STEEL", "*STEP", "*STATIC", "*BOUNDARY",
              "HUB, 1, 3, 0.0", "MAJOR, 2, 3, 0.0", "MINOR, 1, 1, 0.0", "MINOR, 3, 3, 0.0"]  # fmt: skip
    for n in rim:  # a rigid rotation of the rim about the axis: u = theta (-y, x)
        lines += [f"{n + 1}, 1, 1, {-TWIST_RAD * y[n]:.12g}", f"{n + 1}, 2, 2, {TWIST_RAD * x[n]:.12g}"]
    lines += ["*NODE FILE", "U, RF", "*END STEP", ""]
    (folder / "twist.inp").write_text("\n".join(lines))
    steps = read_frd_steps(run_ccx(folder, "twist"), len(nodes))
    last = steps.get(1.0, {})
    if "FORC" not in last:
        raise RuntimeError(f"{folder / 'twist.frd'}: CalculiX left out the reaction forces")
    rf = last["FORC"]
    moment = 4.0 * float(np.sum(x[rim] * rf[rim, 1] - y[rim] * rf[rim, 0]))  # N mm, the whole cup
    wall, diaphragm, cup = closed_form(drive)
    return CupTwist(moment / TWIST_RAD / 1e3, cup, wall, diaphragm,
                    s.cup_length - s.diaphragm_thickness / 2.0 - s.face_width, len(hexes),
                    time.perf_counter() - start)  # fmt: skip
