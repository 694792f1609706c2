"""The flexspline cup buckling in torsion: linear buckling analyses (CalculiX *BUCKLE) against the closed
form of hdcad.strength.buckling (hdcad/MODEL.md 12.4).

Two models of 20-node hexahedra (C3D20R, quadratic), both whole around (a buckle is not symmetric):

- the closed form's own: the wall alone as a tube from the toothed rim's inner end to the diaphragm's
  mid-plane, the diaphragm's end clamped, the rim's end held radially and axially and loaded by a uniform
  shear on its end face. It checks the closed form on its own assumptions;
- the whole cup (the datasheet's): rim, wall and diaphragm as one body of revolution, clamped at the hub,
  its bore held radially under the wave generator (the bearing) and the torque brought in as a uniform
  tangential traction on the rim's outside, where the teeth stand. Its ends are the real ones: the
  diaphragm bends, the rim is held by the bearing only.

Uniform loads go on as each face's consistent nodal forces (-1/12 of its area at its corners, 1/3 at its
mid-sides). *BUCKLE gives the factor on the reference torque at which the stress stiffness cancels the
elastic stiffness: the lowest positive one is the buckling torque.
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
#: Element size (mm) of the whole cup's profile and around it (the XB60's lowest factor moves by under 0.5 % from
#: 3 mm to 1.5 mm).
CUP_BUCKLING_MESH_SIZE_MM = 2.0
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


def _add_uniform_load(force: np.ndarray, corners, mids, area: float) -> None:
    """A uniform load over a quadratic face of area into force: its consistent nodal shares, -1/12 of the area at
    each corner and 1/3 at each mid-side (per unit of the load's intensity)."""
    force[corners] += -area / 12.0
    force[mids] += area / 3.0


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
        _add_uniform_load(force, face_corners, face_mids, area)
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
    return (*_solve_buckling(folder, lines), len(hexes))


def _solve_buckling(folder: Path, lines: list[str]) -> tuple[float, tuple]:
    """Solve a *BUCKLE deck in folder: the lowest positive factor times the reference torque (N m), and the
    factors."""
    (folder / "buckling.inp").write_text("\n".join(lines))
    run_ccx(folder, "buckling")
    factors = read_buckling_factors(folder / "buckling.dat")
    if not factors:
        raise RuntimeError(f"{folder / 'buckling.dat'}: CalculiX wrote no buckling factors")
    positive = sorted(f for f in factors if f > 0)
    return REFERENCE_TORQUE_NM * positive[0], tuple(factors)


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


@dataclass(frozen=True)
class CupMesh:
    """The whole cup as C3D20 elements: nodes (n, 3), connectivity (m, 20) in CalculiX's order, the hub's
    nodes (clamped), the bore's nodes under the wave generator (held radially) and, on the rim's outside,
    the tangential nodal forces per unit torque (N per N mm)."""

    nodes: np.ndarray
    hexes: np.ndarray
    hub: np.ndarray
    bore: np.ndarray
    unit_forces: np.ndarray


def _lines_of(cuts: list[float], size: float, thick: float = 0.0) -> np.ndarray:
    """Half-step coordinates over the grid lines cuts: each interval in ceil(length / size) elements, and at
    least two through an interval of thickness thick (the diaphragm, which bends through it)."""
    out = [cuts[0]]
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        n = max(1, math.ceil((hi - lo) / size - 1e-9))
        if thick and abs(hi - lo - thick) < 1e-9:
            n = max(2, n)
        out += list(np.linspace(lo, hi, 2 * n + 1)[1:])
    return np.array(out)


def cup_mesh(drive, size: float = CUP_BUCKLING_MESH_SIZE_MM) -> CupMesh:
    """The cup's profile (the rim from the bore to the root circle over the face width, the wall, the diaphragm
    from the hub to the wall's outside) on a grid of quadrilaterals of about size, turned whole around the axis
    into 20-node hexahedra: one element through the wall, two through the diaphragm."""
    s = drive.sizes
    r_in, r_hub, r_rim = drive.gear.bore_diameter / 2.0, s.hub_diameter / 2.0, float(drive.geometry.rf1)
    r_wall = r_in + s.wall_thickness
    fw, L, td, cw = s.face_width, s.cup_length, s.diaphragm_thickness, min(s.cam_width, s.face_width)
    rh = _lines_of(sorted({r_hub, r_in, r_wall, r_rim}), size)
    zh = _lines_of(sorted({0.0, cw, fw, L - td, L}), size, thick=td)
    n_t = max(12, int(math.ceil(2 * math.pi * r_in / size / 4)) * 4)

    def inside(rc, zc):
        rim = zc <= fw and r_in <= rc <= r_rim
        wall = r_in <= rc <= r_wall
        diaphragm = zc >= L - td and r_hub <= rc <= r_wall
        return rim or wall or diaphragm

    cells = [(i, k) for i in range(0, len(rh) - 1, 2) for k in range(0, len(zh) - 1, 2)
             if inside(rh[i + 1], zh[k + 1])]  # fmt: skip
    hexes, loaded = [], []
    for a0, c0 in cells:
        a1, am, c1, cm = a0 + 2, a0 + 1, c0 + 2, c0 + 1
        for j in range(n_t):
            b0, b1, bm = 2 * j, (2 * j + 2) % (2 * n_t), 2 * j + 1
            # local (xi, eta, zeta) = (radial, around, along): right-handed, as tube_mesh
            hexes.append([(a0, b0, c0), (a1, b0, c0), (a1, b1, c0), (a0, b1, c0),
                          (a0, b0, c1), (a1, b0, c1), (a1, b1, c1), (a0, b1, c1),
                          (am, b0, c0), (a1, bm, c0), (am, b1, c0), (a0, bm, c0),
                          (am, b0, c1), (a1, bm, c1), (am, b1, c1), (a0, bm, c1),
                          (a0, b0, cm), (a1, b0, cm), (a1, b1, cm), (a0, b1, cm)])  # fmt: skip
            if abs(rh[a1] - r_rim) < 1e-9 and zh[c1] <= fw + 1e-9:  # its outside face: where the teeth stand
                loaded.append(([(a1, b0, c0), (a1, b1, c0), (a1, b1, c1), (a1, b0, c1)],
                               [(a1, bm, c0), (a1, b1, cm), (a1, bm, c1), (a1, b0, cm)],
                               r_rim * (math.pi / n_t) * 2 * (zh[c1] - zh[c0])))  # fmt: skip
    index = -np.ones((len(rh), 2 * n_t, len(zh)), dtype=int)
    points = sorted({p for e in hexes for p in e})
    for n, p in enumerate(points):
        index[p] = n
    a, b, c = np.array(points).T
    t = math.pi * b / n_t
    nodes = np.column_stack([rh[a] * np.cos(t), rh[a] * np.sin(t), zh[c]])
    conn = np.array([[index[p] for p in e] for e in hexes])
    hub = np.flatnonzero(np.abs(rh[a] - r_hub) < 1e-9)
    bore = np.flatnonzero((np.abs(rh[a] - r_in) < 1e-9) & (zh[c] <= cw + 1e-9))
    force = np.zeros(len(nodes))  # tangential, in proportion to each face's area
    for corners, mids, area in loaded:
        _add_uniform_load(force, [index[p] for p in corners], [index[p] for p in mids], area)
    force /= float(np.sum(force * r_rim))  # per N mm of torque
    return CupMesh(nodes, conn, hub, bore, force)


def _cup_deck(drive, mesh: CupMesh, step: list[str], torque_nmm: float, outputs: str = "U") -> list[str]:
    """The whole cup's deck: the hub clamped, the bore held radially under the wave generator, the torque
    (N mm) on the rim's outside; step: the analysis lines (*STATIC or *BUCKLE)."""
    mat = drive.material
    x, y, _ = mesh.nodes.T
    theta = np.arctan2(y, x)
    f = mesh.unit_forces * torque_nmm
    lines = ["** hdcad: the flexspline cup, whole, in torsion", "*NODE, NSET=NALL"]
    lines += node_lines(mesh.nodes) + ["*ELEMENT, TYPE=C3D20R, ELSET=CUP"] + element_lines(mesh.hexes)
    lines += set_lines("*NSET, NSET=HUB", mesh.hub + 1) + set_lines("*NSET, NSET=BORE", mesh.bore + 1)
    lines += ["*TRANSFORM, NSET=BORE, TYPE=C", f"0, 0, 0, 0, 0, {drive.sizes.cup_length:.6g}",
              "*MATERIAL, NAME=STEEL", "*ELASTIC", f"{mat.E_gpa * 1e3:.6g}, {mat.nu:.6g}",
              "*SOLID SECTION, ELSET=CUP, MATERIAL=STEEL",
              "*BOUNDARY", "HUB, 1, 3, 0.0", "BORE, 1, 1, 0.0", "*STEP", *step, "*CLOAD"]  # fmt: skip
    for n in np.flatnonzero(f):  # tangential, in the global axes
        lines += [f"{n + 1}, 1, {-f[n] * math.sin(theta[n]):.12g}", f"{n + 1}, 2, {f[n] * math.cos(theta[n]):.12g}"]
    return lines + ["*NODE FILE", outputs, "*END STEP", ""]


def cup_twist_on_mesh(drive, folder: Path, size: float = CUP_BUCKLING_MESH_SIZE_MM) -> float:
    """The whole cup's torsional stiffness (N m/rad) on the buckling model's mesh and supports, from a static
    solve: the rim's mean turn under the reference torque. It checks that mesh against 11.3's closed form."""
    from .calculix import read_frd_steps

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    mesh = cup_mesh(drive, size)
    torque = REFERENCE_TORQUE_NM * 1e3
    (folder / "twist.inp").write_text("\n".join(_cup_deck(drive, mesh, ["*STATIC"], torque)))
    u = read_frd_steps(run_ccx(folder, "twist"), len(mesh.nodes))[1.0]["DISP"]
    loaded = np.flatnonzero(mesh.unit_forces)
    x, y, _ = mesh.nodes[loaded].T
    turn = float(np.mean((x * u[loaded, 1] - y * u[loaded, 0]) / (x**2 + y**2)))
    return REFERENCE_TORQUE_NM / turn


def cup_buckling_fe(drive, folder: Path, size: float = CUP_BUCKLING_MESH_SIZE_MM) -> tuple[float, tuple, int]:
    """The whole cup's lowest buckling torque (N m) by CalculiX *BUCKLE, its factors, and the element count."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    mesh = cup_mesh(drive, size)
    lines = _cup_deck(drive, mesh, ["*BUCKLE", f"{MODES}"], REFERENCE_TORQUE_NM * 1e3)
    return (*_solve_buckling(folder, lines), len(mesh.hexes))


def cup_buckling(drive, folder: Path, size: float = CUP_BUCKLING_MESH_SIZE_MM) -> Buckling:
    """The drive's whole cup by FE, and the wall's closed form."""
    from ..strength.buckling import cup_buckling_torque

    start = time.perf_counter()
    fe, factors, elements = cup_buckling_fe(drive, folder, size)
    return Buckling(fe, cup_buckling_torque(drive.design, drive.sizes), factors, elements, size,
                    time.perf_counter() - start)  # fmt: skip
