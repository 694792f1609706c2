"""The 3D flexspline cup pressed onto the rigid wave generator: rim, wall and diaphragm.

What is modelled:
- One quarter of the cup (0 <= beta <= 90 deg; cam and cup are symmetric about the
  planes through the axis and the major or the minor axis), meshed by gmsh as a
  revolved structured mesh of the cup's profile: 20-node hexahedra (C3D20R), one
  through the wall, finer at the bearing's edges and the diaphragm fold.
- The profile of hdcad.cad.parts (sizes from [cad]) with a smooth rim of outer
  radius rf1 in place of the teeth: 150 teeth in 3D are beyond a 2-core machine.
  The teeth's root concentration is the 2D model's (hdcad.fem.rim); the teeth's
  axial stiffness is missing here, so the rim bends along the axis more easily
  than a toothed one.
- The wave generator as the seed models it: its flexible bearing rigid, so the
  bearing's outer surface is the cam offset by Sb (hdcad/MODEL.md 3: the bore of the
  deformed flexspline), over the cam's width from the open end. It is a sleeve of
  elements whose every node is prescribed, in frictionless surface-to-surface
  contact with the bore (linear penalty). The sleeve starts as the undeformed bore
  and is moved onto the cam, so the cup is pressed on as in assembly and is free
  to lift off where the cam does not hold it.
- The sleeve's edges are rounded to [cad] bearing_edge_radius (a bearing race's
  corner, default Db/120): a sharp rigid edge gives a stress that grows without
  bound as the mesh is refined, and the largest stress depends on this radius.
- The diaphragm clamped where it meets the hub (the hub, five times thicker, taken as
  rigid); NLGEOM; linear elastic steel from [material].

What it adds to the cross-section: the cup's coning (the rim's ellipse fades
towards the diaphragm, which bends the rim and the wall along the axis and loads
the bearing's edge) and the stress at the diaphragm fold.

``free_cylinder=True`` keeps only the rim, held in symmetry at the open end (a
cylinder of twice the face width on a cam as wide): away from its ends it is the
ring of the model's ring theory, the check of this model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from ..drive import Drive
from ..model.design import Design
from .calculix import element_lines, node_lines, read_frd_steps, run_ccx, set_lines, von_mises
from .cam import bore_position
from .mesh import element_nodes
from .study import Study, json_line, ring_theory_mpa

#: Element size (mm) along the profile away from the bearing's edges and the fold.
CUP_MESH_SIZE_MM = 2.0
#: Hexahedra over the quarter circumference at CUP_MESH_SIZE_MM (scaled with 1/size).
CUP_LAYERS = 12
#: Zones either side of the bearing's edges, EDGE_ZONE times its corner radius, meshed at 1/8 of the
#: size (the rim bears on the inner edge round the major axis and on the open end's round the
#: minor axis); the zone (mm) around the diaphragm fold, at 1/4.
EDGE_ZONE = 2.0
FOLD_ZONE_MM = 2.0
#: Thickness (mm) of the sleeve of elements that carries the rigid bearing surface.
SLEEVE_MM = 0.5
#: Quadratic hexahedra through the rim, the wall and the sleeve: the hoop bending stress is linear
#: through the wall, which one 20-node element holds exactly.
THROUGH_WALL = 1
#: Contact penalty, in multiples of E per mm of overclosure.
PENALTY_E_PER_MM = 1.0
#: gmsh's 20-node hexahedron -> CalculiX C3D20 node order (edges 12..19 differ).
HEX20_TO_CCX = [0, 1, 2, 3, 4, 5, 6, 7, 8, 11, 13, 9, 16, 18, 19, 17, 10, 12, 14, 15]
#: Corners (0-based, CalculiX order) of the faces S1..S6 of a C3D20.
HEX_FACES = ((0, 1, 2, 3), (4, 7, 6, 5), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 4, 0))


@dataclass(frozen=True)
class CupResult:
    max_von_mises_mpa: float
    location: str  # "rim", "wall", "diaphragm fold" or "diaphragm"
    location_rz: tuple  # radius and axial position (z = 0 at the open end), mm
    location_beta_deg: float  # polar angle from the major axis
    rim_hoop_mpa: float  # largest |hoop stress| on the rim
    mid_hoop_mpa: float  # |hoop stress| on the rim's outer fibre, major axis, open end (free cylinder: its middle)
    ring_theory_mpa: float
    major_radial_mm: tuple  # radial displacement of the bore on the major axis at z = 0 and at the bearing's inner edge
    w0_mm: float
    bore_profile_mm: tuple  # (z from the open end, radial displacement) of the bore on the major axis over the teeth
    sections: tuple  # (u, z, FE radial displacement, the linear law's w0 s(u)) at the face's sections (MODEL.md 10)
    contact_pressure_mpa: float
    contact_beta_deg: tuple  # (from, to) deg from the major axis of the contact on the bearing's open half and inner half, or None
    warp_mm: tuple  # the diaphragm edge's axial warping amplitude, and the inextensional shell's R A' / 4 (None for the free cylinder)
    free_cylinder: bool
    edge_radius_mm: float
    nodes: int
    elements: int
    mesh_size_mm: float
    seconds: float
    directory: Path

    def to_json(self) -> dict:
        return json_line(self)

    def summary(self) -> dict:
        return {**self.to_json(), "location_rz_mm": list(self.location_rz), "location_beta_deg": self.location_beta_deg,
                "rim_hoop_mpa": self.rim_hoop_mpa, "open_end_hoop_mpa": self.mid_hoop_mpa,
                "major_axis_radial_mm": list(self.major_radial_mm), "w0_mm": self.w0_mm,
                "bore_profile_mm": [list(p) for p in self.bore_profile_mm],
                "sections": [{"u": u, "z_mm": z, "fe_radial_mm": fe, "linear_mm": lin, "ratio": fe / lin}
                             for u, z, fe, lin in self.sections],
                "max_contact_pressure_mpa": self.contact_pressure_mpa,
                "contact_beta_deg": {"open_half": self.contact_beta_deg[0], "inner_half": self.contact_beta_deg[1]},
                "diaphragm_warp_mm": self.warp_mm[0], "inextensional_warp_mm": self.warp_mm[1],
                "free_cylinder": self.free_cylinder, "mesh_size_mm": self.mesh_size_mm, "nodes": self.nodes,
                "bearing_edge_radius_mm": self.edge_radius_mm}  # fmt: skip


@dataclass(frozen=True)
class _Profile:
    rs: list  # radii of the grid lines
    zs: list  # axial positions of the grid lines (z = 0 at the open end)
    r_in: float
    rim_out: float
    cam_width: float
    face_width: float
    sizes: object
    free_cylinder: bool

    @property
    def edge_zone(self) -> float:
        return EDGE_ZONE * self.sizes.bearing_edge_radius

    def cup(self, rc, zc) -> bool:
        """Is the grid cell centred at (rc, zc) flexspline?"""
        s = self.sizes
        if self.free_cylinder:
            return zc <= self.face_width and self.r_in <= rc <= self.rim_out
        L, t = s.cup_length, s.diaphragm_thickness
        rim = zc <= self.face_width and self.r_in <= rc <= self.rim_out
        wall = self.r_in <= rc <= self.r_in + s.wall_thickness
        diaphragm = zc >= L - t and s.hub_diameter / 2 <= rc <= self.r_in + s.wall_thickness
        return rim or wall or diaphragm

    def sleeve(self, rc, zc) -> bool:
        return zc <= self.cam_width and self.r_in - SLEEVE_MM <= rc <= self.r_in


def _profile(drive: Drive, free_cylinder: bool) -> _Profile:
    s = drive.sizes
    r_in = drive.gear.bore_diameter / 2
    rim_out = drive.geometry.rf1
    fw = s.face_width
    cw = fw if free_cylinder else min(s.cam_width, fw)  # the bearing sits under the teeth
    rs = {r_in - SLEEVE_MM, r_in, rim_out}
    zone = EDGE_ZONE * s.bearing_edge_radius
    zs = {0.0, cw - zone, cw, fw}
    if not free_cylinder:
        L, t = s.cup_length, s.diaphragm_thickness
        rs |= {s.hub_diameter / 2, r_in - FOLD_ZONE_MM, r_in + s.wall_thickness}
        zs |= {zone, cw + zone, L - t - FOLD_ZONE_MM, L - t, L}
        top = L
    else:
        top = fw
    zs = sorted(z for z in zs if 0.0 <= z <= top)
    rs = sorted(rs)
    return _Profile(rs, zs, r_in, rim_out, cw, fw, s, free_cylinder)


def _divisions(p: _Profile, size: float, along_z: bool, lo: float, hi: float) -> int:
    """Element count of a profile curve from lo to hi (along z or along r). It depends only on the
    curve's own range, so the opposite sides of every grid rectangle get the same count."""
    length = hi - lo
    s = p.sizes
    if not along_z:
        thin = max(s.wall_thickness, p.rim_out - p.r_in, SLEEVE_MM) + 1e-6
        if length <= thin:  # through the wall, the rim or the sleeve
            return THROUGH_WALL
        fine = lo >= p.r_in - FOLD_ZONE_MM - 1e-6
        return max(1, math.ceil(length / (size / 4 if fine else size)))
    mid = (lo + hi) / 2
    if p.free_cylinder:
        edge = abs(mid - p.cam_width) <= p.edge_zone
    else:
        edge = abs(mid - p.cam_width) <= p.edge_zone or mid <= p.edge_zone
        fold = s.cup_length - s.diaphragm_thickness
        if abs(length - s.diaphragm_thickness) < 1e-6 and mid > fold:  # through the diaphragm: it bends
            return max(2, math.ceil(length / (size / 2)))
        if mid >= fold - FOLD_ZONE_MM:
            return max(2, math.ceil(length / (size / 4)))
    return max(2, math.ceil(length / (size / 8 if edge else size)))


def _mesh(p: _Profile, size: float, layers: int):
    """Nodes (n, 3), C3D20 connectivity (CalculiX order) and, per element, whether it is sleeve."""
    import gmsh

    from .mesh import gmsh_errors

    gmsh.initialize(interruptible=False)
    try:
        with gmsh_errors("the cup"):
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.option.setNumber("General.NumThreads", 1)
            gmsh.model.add("cup")
            occ = gmsh.model.occ
            groups = {"cup": [], "sleeve": []}
            for i in range(len(p.rs) - 1):
                for j in range(len(p.zs) - 1):
                    rc, zc = (p.rs[i] + p.rs[i + 1]) / 2, (p.zs[j] + p.zs[j + 1]) / 2
                    for name, inside in (("cup", p.cup), ("sleeve", p.sleeve)):
                        if inside(rc, zc):
                            groups[name].append(occ.addRectangle(p.rs[i], p.zs[j], 0, p.rs[i + 1] - p.rs[i],
                                                                 p.zs[j + 1] - p.zs[j]))  # fmt: skip
            # each body conforming within itself; the two share no nodes (they meet only in contact)
            for name in groups:
                occ.fragment([(2, c) for c in groups[name]], [])
            occ.rotate(occ.getEntities(2), 0, 0, 0, 1, 0, 0, math.pi / 2)  # profile (r, z) into the x-z plane
            occ.synchronize()
            for _, tag in gmsh.model.getEntities(1):
                x0, _, z0, x1, _, z1 = gmsh.model.getBoundingBox(1, tag)
                along_z = (z1 - z0) > (x1 - x0)
                lo, hi = (z0, z1) if along_z else (x0, x1)
                tol = 1e-5  # gmsh bounding boxes carry a tolerance
                gmsh.model.mesh.setTransfiniteCurve(tag, _divisions(p, size, along_z, lo + tol, hi - tol) + 1)
            for _, tag in gmsh.model.getEntities(2):
                gmsh.model.mesh.setTransfiniteSurface(tag)
                gmsh.model.mesh.setRecombine(2, tag)
            # the x-z plane (beta = 90 deg) swept by +90 deg about z to the y-z plane (beta = 0): the quarter x, y >= 0
            occ.revolve(gmsh.model.getEntities(2), 0, 0, 0, 0, 0, 1, math.pi / 2, numElements=[layers], recombine=True)
            occ.synchronize()
            gmsh.option.setNumber("Mesh.ElementOrder", 2)
            gmsh.option.setNumber("Mesh.SecondOrderIncomplete", 1)  # 20-node hexahedra
            gmsh.model.mesh.generate(3)
            tags, coords, _ = gmsh.model.mesh.getNodes()
            conns = []
            for _, vol in gmsh.model.getEntities(3):
                types, _, elem_nodes = gmsh.model.mesh.getElements(3, vol)
                if list(types) != [17]:
                    raise RuntimeError(f"gmsh: unexpected cup element types {list(types)}")
                conns.append(elem_nodes[0].reshape(-1, 20))
    finally:
        gmsh.finalize()
    nodes, hexes = element_nodes(tags, coords, np.concatenate(conns))
    # positive volume: bottom face (corners 0-3) counter-clockwise seen from the top (4-7)
    c = nodes[hexes[:, :8]]
    volume = np.einsum("ij,ij->i", np.cross(c[:, 1] - c[:, 0], c[:, 3] - c[:, 0]), c[:, 4] - c[:, 0])
    flip = volume < 0
    swap = [4, 5, 6, 7, 0, 1, 2, 3, 16, 17, 10, 18, 12, 19, 14, 15, 8, 9, 11, 13]  # bottom <-> top, gmsh order
    hexes[flip] = hexes[flip][:, swap]
    hexes = hexes[:, HEX20_TO_CCX]
    corners = nodes[hexes[:, :8]]
    radius = np.hypot(corners[..., 0], corners[..., 1]).mean(axis=1)  # not the chord's centre: that falls inside
    return nodes, hexes, np.array([p.sleeve(rc, zc) for rc, zc in zip(radius, corners[..., 2].mean(axis=1))])


def bearing_table(drive: Drive) -> tuple[np.ndarray, np.ndarray]:
    """Polar angle (from the major axis) and radius of the rigid bearing's outer surface, the
    deformed bore of hdcad/MODEL.md 3 (the neutral curve less delta/2), over a quarter turn."""
    r_in = drive.gear.bore_diameter / 2
    phi = np.linspace(-0.01, math.pi / 2 + 0.01, 4001)
    xy = np.stack([r_in * np.sin(phi), r_in * np.cos(phi)], axis=1)
    moved = bore_position(drive, xy)
    beta = np.arctan2(moved[:, 0], moved[:, 1])
    if not np.all(np.diff(beta) > 0):
        raise RuntimeError("the deformed bore is not star-shaped about the axis")
    return beta, np.hypot(moved[:, 0], moved[:, 1])


def bearing_radius(drive: Drive | Design, beta: np.ndarray) -> np.ndarray:
    """Radius (mm) of the rigid bearing's outer surface at polar angles beta (rad, from the major axis)."""
    table_beta, table_r = bearing_table(Drive.of(drive))
    folded = np.abs((np.asarray(beta) + math.pi / 2) % math.pi - math.pi / 2)  # symmetric about both axes
    return np.interp(folded, table_beta, table_r)


def edge_drop(z: np.ndarray, width: float, radius: float, both_ends: bool) -> np.ndarray:
    """How far (mm) the bearing's edges, rounded to `radius`, fall short of its surface at axial positions z."""
    e = radius
    d = width - np.asarray(z, float)  # from the inner edge
    if both_ends:
        d = np.minimum(d, np.asarray(z, float))
    inset = np.clip(e - d, 0.0, e)
    return e - np.sqrt(e * e - inset * inset)


def _faces_on(hexes: np.ndarray, elements: np.ndarray, on: np.ndarray) -> list[tuple[int, int]]:
    """(element, face k) for faces S{k+1} of the given elements whose four corners are all `on`."""
    out = []
    for k, corners in enumerate(HEX_FACES):
        hit = on[hexes[elements][:, corners]].all(axis=1)
        out += [(int(e), k) for e in elements[hit]]
    return sorted(out)


@dataclass
class _CupMesh:
    """The quarter's mesh and where its parts are."""

    profile: _Profile
    nodes: np.ndarray  # (n, 3)
    hexes: np.ndarray  # C3D20 connectivity, CalculiX order
    in_sleeve: np.ndarray  # per element: the bearing's sleeve (else the cup)

    TOL = 1e-6

    @cached_property
    def cup_elements(self) -> np.ndarray:
        return np.flatnonzero(~self.in_sleeve)

    @cached_property
    def sleeve_elements(self) -> np.ndarray:
        return np.flatnonzero(self.in_sleeve)

    @cached_property
    def is_cup(self) -> np.ndarray:
        """Per node: the flexspline's (else the sleeve's)."""
        out = np.zeros(len(self.nodes), bool)
        out[np.unique(self.hexes[self.cup_elements])] = True
        return out

    @cached_property
    def cup(self) -> np.ndarray:
        return np.flatnonzero(self.is_cup)

    @cached_property
    def radius(self) -> np.ndarray:
        return np.hypot(self.nodes[:, 0], self.nodes[:, 1])


class CupStudy(Study):
    """The 3D cup (option free_cylinder: the rim alone, the check against ring theory)."""

    summary_key = "cup"
    folder = "fem-cup"
    job = "cup"
    default_size = CUP_MESH_SIZE_MM
    max_size = 4.0
    size_meaning = "element size along the cup; 1/8 of it at the bearing's edges"

    @property
    def free_cylinder(self) -> bool:
        return self.options.get("free_cylinder", False)

    def describe(self) -> str:
        return cup_model(self.drive.sizes.bearing_edge_radius, self.free_cylinder)

    def mesh(self) -> _CupMesh:
        p = _profile(self.drive, self.free_cylinder)
        layers = max(4, round(CUP_LAYERS * CUP_MESH_SIZE_MM / self.mesh_size))
        return _CupMesh(p, *_mesh(p, self.mesh_size, layers))

    def deck(self, m: _CupMesh, folder: Path) -> None:
        p, nodes, hexes, tol = m.profile, m.nodes, m.hexes, m.TOL
        x, y, z = nodes.T
        r = m.radius
        s = p.sizes
        cup_el, sleeve_el, cup = m.cup_elements, m.sleeve_elements, m.cup
        sleeve = np.flatnonzero(~m.is_cup)
        on_bore = m.is_cup & (np.abs(r - p.r_in) < tol) & (z <= p.cam_width + p.edge_zone + tol)
        on_bearing = ~m.is_cup & (np.abs(r - p.r_in) < tol)
        bore_faces = _faces_on(hexes, cup_el, on_bore)
        bearing_faces = _faces_on(hexes, sleeve_el, on_bearing)
        major = cup[np.abs(x[cup]) < tol]  # the y-z plane: ux = 0
        minor = cup[np.abs(y[cup]) < tol]  # the x-z plane: uy = 0
        if self.free_cylinder:
            held = cup[np.abs(z[cup]) < tol]  # symmetry about the middle of a cylinder twice as long
            held_line = "HELD, 3, 3, 0.0"
        else:
            held = cup[np.abs(r[cup] - s.hub_diameter / 2) < tol]  # the diaphragm's root on the hub
            held_line = "HELD, 1, 3, 0.0"
        # the sleeve moved onto the bearing: each node along its own radius, keeping its depth under the surface
        beta = np.arctan2(x[sleeve], y[sleeve])
        drop = edge_drop(z[sleeve], p.cam_width, s.bearing_edge_radius, not self.free_cylinder)
        target = bearing_radius(self.drive, beta) - drop - (p.r_in - r[sleeve])
        grow = target / r[sleeve] - 1.0
        mat = self.drive.material
        E = mat.E_gpa * 1e3
        what = "free cylinder (rim only)" if self.free_cylinder else "cup (smooth rim)"
        lines = [f"** hdcad: flexspline {what}, quarter, pressed onto the rigid bearing in frictionless contact",
                 "*NODE, NSET=NALL"]  # fmt: skip
        lines += node_lines(nodes)
        lines += ["*ELEMENT, TYPE=C3D20R, ELSET=CUP"] + element_lines(hexes[cup_el])
        lines += ["*ELEMENT, TYPE=C3D20R, ELSET=SLEEVE"] + element_lines(hexes[sleeve_el], len(cup_el) + 1)
        number = np.empty(len(hexes), int)  # element numbers in the deck
        number[cup_el] = np.arange(1, len(cup_el) + 1)
        number[sleeve_el] = np.arange(len(cup_el) + 1, len(hexes) + 1)
        for name, ids in (("HELD", held), ("MAJOR", major), ("MINOR", minor)):
            lines += set_lines(f"*NSET, NSET={name}", ids + 1)
        lines += ["*SURFACE, NAME=BORE, TYPE=ELEMENT"] + [f"{number[e]}, S{k + 1}" for e, k in bore_faces]
        lines += ["*SURFACE, NAME=BEARING, TYPE=ELEMENT"] + [f"{number[e]}, S{k + 1}" for e, k in bearing_faces]
        lines += [
            "*MATERIAL, NAME=STEEL", "*ELASTIC", f"{E:.6g}, {mat.nu:.6g}",
            "*SOLID SECTION, ELSET=CUP, MATERIAL=STEEL", "*SOLID SECTION, ELSET=SLEEVE, MATERIAL=STEEL",
            "*SURFACE INTERACTION, NAME=BEARING", "*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR",
            f"{PENALTY_E_PER_MM * E:.6g}",
            "*CONTACT PAIR, INTERACTION=BEARING, TYPE=SURFACE TO SURFACE", "BORE, BEARING",
            "*STEP, NLGEOM, INC=400", "*STATIC", "0.25, 1.0, 1e-5, 0.25",
            "*BOUNDARY", held_line, "MAJOR, 1, 1, 0.0", "MINOR, 2, 2, 0.0",
        ]  # fmt: skip
        for n, g in zip(sleeve, grow):
            lines += [f"{n + 1}, 1, 1, {x[n] * g:.12g}", f"{n + 1}, 2, 2, {y[n] * g:.12g}", f"{n + 1}, 3, 3, 0.0"]
        lines += ["*NODE FILE", "U", "*EL FILE", "S", "*CONTACT FILE", "CSTR", "*END STEP", ""]
        (folder / f"{self.job}.inp").write_text("\n".join(lines))

    def solve(self, m: _CupMesh, folder: Path) -> dict:
        steps = read_frd_steps(run_ccx(folder, self.job), len(m.nodes))
        last = steps.get(1.0, {})
        if not {"DISP", "STRESS"} <= set(last) or np.isnan(last["STRESS"][m.cup]).any():
            raise RuntimeError(f"{folder / self.job}.frd: the solve did not reach the cam's full displacement")
        return last

    def result(self, m: _CupMesh, last: dict, folder: Path, seconds: float) -> CupResult:
        p, nodes, tol, cup = m.profile, m.nodes, m.TOL, m.cup
        x, y, z = nodes.T
        r = m.radius
        s = p.sizes
        u, stress = last["DISP"], last["STRESS"]
        vm = np.where(m.is_cup, von_mises(stress), 0.0)
        worst = int(np.argmax(vm))
        moved = nodes + u
        b = np.arctan2(moved[:, 0], moved[:, 1])
        tx, ty = np.cos(b), -np.sin(b)  # the hoop direction
        hoop = stress[:, 0] * tx * tx + stress[:, 1] * ty * ty + 2 * stress[:, 3] * tx * ty
        on_rim = m.is_cup & (z <= p.face_width + tol) & (r <= p.rim_out + tol)
        end = cup[(np.abs(z[cup]) < tol) & (np.abs(r[cup] - p.rim_out) < tol) & (np.abs(x[cup]) < tol)]
        radial = np.hypot(moved[:, 0], moved[:, 1]) - r
        bore_major = cup[(np.abs(r[cup] - p.r_in) < tol) & (np.abs(x[cup]) < tol)]
        at_end = bore_major[np.argmin(z[bore_major])]
        at_edge = bore_major[np.argmin(np.abs(z[bore_major] - p.cam_width))]
        teeth = bore_major[z[bore_major] <= p.face_width + tol]
        teeth = teeth[np.argsort(z[teeth])]
        profile = tuple((float(z[n]), float(radial[n])) for n in teeth)
        pressure = np.nan_to_num(last.get("CONTACT", np.zeros((len(nodes), 4)))[:, 3])
        touching = cup[(np.abs(r[cup] - p.r_in) < tol) & (pressure[cup] > 0.01 * max(pressure.max(), 1e-12))]
        halves = (z[touching] < p.cam_width / 2, z[touching] >= p.cam_width / 2)
        spans = []
        for half in halves:  # the open half and the inner half of the bearing
            b_half = np.degrees(np.abs(np.arctan2(x[touching[half]], y[touching[half]])))
            spans.append((float(b_half.min()), float(b_half.max())) if len(b_half) else None)
        warp = (None, None)
        if not self.free_cylinder:
            # The wall as an inextensional shell: radial w = A(z) cos 2 beta needs the axial u = -R A'(z) / 4 cos 2 beta
            # (no axial, hoop or shear strain of the mid-surface). A' from the bore's ovalization where the wall
            # starts and at the fold, against the axial warping of the diaphragm's edge.
            def amplitude(values, at_z):
                ring = cup[(np.abs(r[cup] - p.r_in) < tol) & (np.abs(z[cup] - at_z) < tol)]
                on_major, on_minor = ring[np.abs(x[ring]) < tol], ring[np.abs(y[ring]) < tol]
                return float((values[on_major].mean() - values[on_minor].mean()) / 2)

            wall_start, fold = p.cam_width + p.edge_zone, s.cup_length - s.diaphragm_thickness
            slope = (amplitude(radial, fold) - amplitude(radial, wall_start)) / (fold - wall_start)
            warp = (amplitude(u[:, 2], fold), -p.r_in * slope / 4)
        return CupResult(
            max_von_mises_mpa=float(vm[worst]),
            location=_where(r[worst], z[worst], p),
            location_rz=(float(r[worst]), float(z[worst])),
            location_beta_deg=math.degrees(math.atan2(x[worst], y[worst])),
            rim_hoop_mpa=float(np.abs(hoop[on_rim]).max()),
            mid_hoop_mpa=float(np.abs(hoop[end]).max()),
            ring_theory_mpa=ring_theory_mpa(self.drive),
            major_radial_mm=(float(radial[at_end]), float(radial[at_edge])),
            w0_mm=self.drive.geometry.w0,
            bore_profile_mm=profile,
            sections=self._sections(profile),
            contact_pressure_mpa=float(pressure.max()),
            contact_beta_deg=tuple(spans),
            warp_mm=warp,
            free_cylinder=self.free_cylinder,
            edge_radius_mm=s.bearing_edge_radius,
            nodes=len(nodes),
            elements=len(m.cup_elements),
            mesh_size_mm=self.mesh_size,
            seconds=seconds,
            directory=folder,
        )

    def _sections(self, profile) -> tuple:
        """(u, z, the FE's radial displacement, the linear law's w0 s(u)) at the face's sections (MODEL.md 10)."""
        if self.free_cylinder:
            return ()
        from dataclasses import replace

        from ..model.face import face_of

        design = self.drive.design
        face = face_of(replace(design, coning=replace(design.coning, law="linear", fe_profile=None)))
        rows = face.sections()
        z, radial = np.array(profile).T
        w0 = self.drive.geometry.w0
        return tuple((float(u), float(u * face.face_width), float(np.interp(u * face.face_width, z, radial)),
                      float(w0 * s)) for u, s in zip(rows.u, rows.scale))  # fmt: skip

    def lines(self, r: CupResult) -> list[str]:
        rr, zz = r.location_rz
        end, edge = r.major_radial_mm
        where = "middle" if r.free_cylinder else "open end"
        lines = [
            f"  h = {r.mesh_size_mm:g} mm, {r.elements} elements, {r.seconds:.0f} s",
            f"  max von Mises {r.max_von_mises_mpa:.1f} MPa: {r.location} at radius {rr:.3f} mm, {zz:.3f} mm from the"
            f" {where}, {abs(r.location_beta_deg):.1f} deg from the major axis",
            f"  rim hoop stress up to {r.rim_hoop_mpa:.1f} MPa; {r.mid_hoop_mpa:.1f} MPa on the outer fibre at the"
            f" {where} on the major axis; ring theory {r.ring_theory_mpa:.1f} MPa",
            f"  bore on the major axis moved out {end * 1e3:.1f} um at the {where} and"
            f" {edge * 1e3:.1f} um at the bearing's inner edge (w0 = {r.w0_mm * 1e3:.1f} um)",
            f"  bearing contact: up to {r.contact_pressure_mpa:.1f} MPa; {_span(r.contact_beta_deg[0])} on the bearing's"
            f" {'outer' if r.free_cylinder else 'open-end'} half, {_span(r.contact_beta_deg[1])} on its inner half",
        ]  # fmt: skip
        if not r.free_cylinder:
            lines.append(f"  the diaphragm's edge warps axially by +-{abs(r.warp_mm[0]) * 1e3:.1f} um; the wall as an"
                         f" inextensional shell (u = -R A'/4 for its ovalization A): {abs(r.warp_mm[1]) * 1e3:.1f} um")  # fmt: skip
            lines.append("  coning at the face's sections (hdcad/MODEL.md 10; u = 0 at the open end): the bore's radial"
                         " displacement on the major axis against the linear law w0 l(u)/l_d")
            for u, z, fe, lin in r.sections:
                lines.append(f"    u = {u:5.3f} ({z:5.2f} mm): FE {fe * 1e3:7.1f} um, linear {lin * 1e3:7.1f} um, ratio"
                             f" {fe / lin:.4f}, FE - w0 {(fe - r.w0_mm) * 1e3:+6.1f} um")  # fmt: skip
        return lines

    def convergence_line(self, r: CupResult) -> str:
        return (f"  h = {r.mesh_size_mm:g} mm, {r.elements} elements: max von Mises {r.max_von_mises_mpa:.1f} MPa"
                f" ({r.location}), rim hoop {r.rim_hoop_mpa:.1f} MPa, open-end hoop {r.mid_hoop_mpa:.1f} MPa;"
                f" {r.seconds:.0f} s")  # fmt: skip


def _span(span) -> str:
    return "none" if span is None else f"from {span[0]:.1f} to {span[1]:.1f} deg from the major axis"


def cup_model(edge_radius: float, free_cylinder: bool = False) -> str:
    """One line saying what the model is."""
    body = "the rim alone, a free cylinder held in symmetry at mid length" if free_cylinder else \
        "the flexspline cup (smooth rim of outer radius rf1, wall, diaphragm clamped at the hub)"
    return (f"3D quarter, C3D20R, {body}, pressed onto the rigid bearing (the cam offset by Sb, edges rounded"
            f" {edge_radius:g} mm) in frictionless contact, NLGEOM")


def _where(r, z, p: _Profile) -> str:
    if z <= p.face_width + 1e-6 and r >= p.r_in - 1e-6:
        return "rim"
    s = p.sizes
    fold = s.cup_length - s.diaphragm_thickness
    if abs(z - fold) <= FOLD_ZONE_MM and r >= p.r_in - FOLD_ZONE_MM:
        return "diaphragm fold"
    return "wall" if r >= p.r_in - 1e-6 else "diaphragm"
