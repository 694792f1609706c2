"""The flexspline cup's wall buckling in torsion: a linear buckling analysis (CalculiX *BUCKLE) against the
closed form of hdcad.strength.buckling (hdcad/MODEL.md 12.4).

The model is the closed form's: the wall alone, a whole tube of 20-node hexahedra (C3D20R, one through the
thickness, quadratic), from the toothed rim's inner end to the diaphragm's mid-plane. The diaphragm's end
is clamped; the rim's end is held radially and axially (the rim on its bearing, stiff in its plane) and
carries the torque as a uniform shear on its end face (each face's consistent nodal forces: -1/12 at its
corners, 1/3 at its mid-sides). *BUCKLE gives the factor on that reference torque at which the tube's
stress stiffness cancels its elastic stiffness: the lowest is the buckling torque.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .calculix import element_lines, node_lines, run_ccx, set_lines

#: Element size (mm) around the tube and along it; one element through the wall (the XB60's lowest factor moves
#: by 0.3 % from 2 mm to 0.8 mm).
BUCKLING_MESH_SIZE_MM = 1.5
#: Reference torque of the *BUCKLE step (N m): the factors multiply it.
REFERENCE_TORQUE_NM = 100.0
#: Modes *BUCKLE looks for.
MODES = 4
#: Largest difference of the FE and the closed form the check allows.
BUCKLING_AGREEMENT = 0.20


@dataclass(frozen=True)
class Buckling:
    """The wall's buckling torque, N m, by FE and by the closed form."""

    fe_nm: float
    closed_form_nm: float
    factors: tuple
    elements: int
    mesh_size_mm: float
    seconds: float

    @property
    def agreement(self) -> float:
        return self.fe_nm / self.closed_form_nm - 1.0

    def to_json(self) -> dict:
        return {"fe_nm": self.fe_nm, "closed_form_nm": self.closed_form_nm, "agreement": self.agreement,
                "factors": list(self.factors), "elements": self.elements, "mesh_size_mm": self.mesh_size_mm,
                "seconds": self.seconds, "passed": abs(self.agreement) <= BUCKLING_AGREEMENT}  # fmt: skip


def tube_mesh(radius: float, thickness: float, length: float, size: float):
    """A whole tube of C3D20 elements: nodes (n, 3), connectivity (m, 20) in CalculiX's order, and the node
    indices of its two ends (z = 0 and z = length). One element through the wall."""
    n_t = max(12, int(math.ceil(2 * math.pi * radius / size / 4)) * 4)
    n_z = max(2, int(math.ceil(length / size)))
    index = -np.ones((3, 2 * n_t, 2 * n_z + 1), dtype=int)  # (through, around, along), half steps
    coords = []
    for a in range(3):
        for b in range(2 * n_t):
            for c in range(2 * n_z + 1):
                if (a % 2) + (b % 2) + (c % 2) <= 1:  # a 20-node element has no face or body centres
                    index[a, b, c] = len(coords)
                    r = radius - thickness / 2 + thickness * a / 2
                    t = math.pi * b / n_t
                    coords.append((r * math.cos(t), r * math.sin(t), length * c / (2 * n_z)))
    nodes = np.array(coords)
    hexes = []
    for j in range(n_t):
        b0, b1, bm = 2 * j, (2 * j + 2) % (2 * n_t), 2 * j + 1
        for k in range(n_z):
            c0, c1, cm = 2 * k, 2 * k + 2, 2 * k + 1
            # local (xi, eta, zeta) = (radial, around, along): right-handed
            corner = [(0, b0, c0), (2, b0, c0), (2, b1, c0), (0, b1, c0),
                      (0, b0, c1), (2, b0, c1), (2, b1, c1), (0, b1, c1)]  # fmt: skip
            mids = [(1, b0, c0), (2, bm, c0), (1, b1, c0), (0, bm, c0),
                    (1, b0, c1), (2, bm, c1), (1, b1, c1), (0, bm, c1),
                    (0, b0, cm), (2, b0, cm), (2, b1, cm), (0, b1, cm)]  # fmt: skip
            hexes.append([index[p] for p in corner + mids])
    hexes = np.array(hexes)
    ends = (np.unique(index[:, :, 0][index[:, :, 0] >= 0]), np.unique(index[:, :, -1][index[:, :, -1] >= 0]))
    return nodes, hexes, ends, n_t


def end_shear_loads(nodes: np.ndarray, hexes: np.ndarray, torque_nmm: float) -> np.ndarray:
    """Tangential nodal forces (N) on the z = 0 end face of the tube that carry a torque (N mm) as a uniform
    shear: each element's end face (corners 0-3, mid-sides 8-11) gets its area's share, -1/12 at its corners
    and 1/3 at its mid-sides."""
    force = np.zeros(len(nodes))
    r = np.hypot(nodes[:, 0], nodes[:, 1])
    for e in hexes:
        face_corners, face_mids = e[:4], e[8:12]
        if np.any(nodes[face_corners, 2] > 1e-9):
            continue
        xy = nodes[face_corners, :2]
        (ax, ay), (bx, by) = xy[2] - xy[0], xy[3] - xy[1]
        area = 0.5 * abs(ax * by - ay * bx)  # a uniform shear: forces in proportion to area
        force[face_corners] += -area / 12.0
        force[face_mids] += area / 3.0
    return force * torque_nmm / float(np.sum(force * r))  # the shear that carries exactly the torque


def buckling_fe(radius: float, thickness: float, length: float, E_mpa: float, nu: float, folder: Path,
                size: float = BUCKLING_MESH_SIZE_MM) -> tuple[float, tuple, int]:  # fmt: skip
    """The tube's lowest buckling torque (N m) by CalculiX *BUCKLE, its factors, and the element count."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    nodes, hexes, (loaded, clamped), _ = tube_mesh(radius, thickness, length, size)
    forces = end_shear_loads(nodes, hexes, REFERENCE_TORQUE_NM * 1e3)
    lines = ["** hdcad: the flexspline cup's wall in torsion, linear buckling", "*NODE, NSET=NALL"]
    lines += node_lines(nodes) + ["*ELEMENT, TYPE=C3D20R, ELSET=WALL"] + element_lines(hexes)
    lines += set_lines("*NSET, NSET=LOADED", loaded + 1) + set_lines("*NSET, NSET=CLAMPED", clamped + 1)
    lines += ["*TRANSFORM, NSET=LOADED, TYPE=C", f"0, 0, 0, 0, 0, {length:.6g}",
              "*MATERIAL, NAME=STEEL", "*ELASTIC", f"{E_mpa:.6g}, {nu:.6g}",
              "*SOLID SECTION, ELSET=WALL, MATERIAL=STEEL",
              "*BOUNDARY", "CLAMPED, 1, 3, 0.0", "LOADED, 1, 1, 0.0", "LOADED, 3, 3, 0.0",
              "*STEP", "*BUCKLE", f"{MODES}", "*CLOAD"]  # fmt: skip
    lines += [f"{n + 1}, 2, {forces[n]:.12g}" for n in loaded if forces[n] != 0.0]  # tangential: the local 2
    lines += ["*NODE FILE", "U", "*END STEP", ""]
    (folder / "buckling.inp").write_text("\n".join(lines))
    run_ccx(folder, "buckling")
    factors = read_buckling_factors(folder / "buckling.dat")
    if not factors:
        raise RuntimeError(f"{folder / 'buckling.dat'}: CalculiX wrote no buckling factors")
    positive = sorted(f for f in factors if f > 0)
    return REFERENCE_TORQUE_NM * positive[0], tuple(factors), len(hexes)


def read_buckling_factors(path: Path) -> list[float]:
    """The buckling factors of a CalculiX .dat file (its "B U C K L I N G   F A C T O R" table)."""
    text = Path(path).read_text()
    at = text.find("B U C K L I N G")
    if at < 0:
        return []
    factors = []
    for line in text[at:].splitlines()[1:]:
        match = re.match(r"^\s*(\d+)\s+([-+0-9.Ee]+)\s*$", line)
        if match:
            factors.append(float(match.group(2)))
        elif factors and line.strip():
            break
    return factors


def cup_buckling(drive, folder: Path, size: float = BUCKLING_MESH_SIZE_MM) -> Buckling:
    """The drive's cup wall by FE and by the closed form."""
    from ..strength.buckling import cup_buckling_torque

    start = time.perf_counter()
    s, gear, mat = drive.sizes, drive.gear, drive.material
    R = gear.bore_diameter / 2.0 + s.wall_thickness / 2.0
    length = s.cup_length - s.diaphragm_thickness / 2.0 - s.face_width
    fe, factors, elements = buckling_fe(R, s.wall_thickness, length, mat.E_gpa * 1e3, mat.nu, folder, size)
    return Buckling(fe, cup_buckling_torque(drive.design, s), factors, elements, size, time.perf_counter() - start)
