"""A harmonic drive resolved once: design, geometry, CAD sizes, outlines and kinematics.

Every consumer (parts, checks, finite elements, report) takes a :class:`Drive`,
so each number is computed in one place::

    from hdcad import Drive
    drive = Drive.from_file("templates/xb60-initial.toml")
    drive.geometry.ra1, drive.geometry.b          # mm
    drive.kinematics.at([0.0, 0.1]).psi             # rad

    drive = Drive(gear=dict(z1=150, z2=152, module=0.4, alpha_deg=20.0, bore_diameter=60.0,
                            rim_thickness=0.3, bearing_thickness=1.5),
                  mesh=dict(x1=2.2, x2=2.12, h1=1.9, h2=1.5, w=0.892, c=0.9))

Keyword sections are the design file's tables (plain dicts, or the dataclasses
of hdcad.model) and are validated exactly as a file is; a value that cannot be
used raises DesignError naming the key. This module imports no CAD kernel.
"""

from __future__ import annotations

from dataclasses import asdict, is_dataclass
from functools import cached_property
from pathlib import Path

from dataclasses import replace

import numpy as np

from .model.analysis import analyze
from .model.design import Design, DesignError, Mesh, design_from_dict, load_design
from .model.face import Face, evaluation_sections, face_of, profile_shift
from .model.geometry import Geometry, derive_one
from .model.kinematics import CamKinematics
from .model.outline import RingOutline, circular_spline_outline, fillet_radius, flexspline_outline
from .model.sizes import CadSizes, cad_sizes

#: Sections of a modified tooth ring's solid, evenly spaced over the face, besides the model's own sections:
#: x1(u) is quadratic, so a smooth surface through them is the exact one to far below a micrometre.
SOLID_SECTIONS = 9

#: The design file's sections a Drive takes as keywords.
SECTIONS = ("gear", "mesh", "criteria", "optimizer", "material", "cad", "fem", "report")


class Drive:
    """One design resolved once.

    Args:
        design: a validated Design; or None and the sections as keywords
            (gear=..., mesh=..., criteria=..., ...), each a dict of the file's keys
            or the matching dataclass.
        name: the design's name when built from keywords (file stem otherwise).

    Attributes:
        design: the Design.
        geometry: derived geometry (hdcad/MODEL.md 2), every field a float, mm and rad.
        kinematics: the cam, neutral curve and tooth placements (hdcad/MODEL.md 3).
        sizes, flexspline_outline, circular_spline_outline, analysis: computed on
            first use (the outlines raise DesignError for a pointed tooth or a fused root).
    """

    def __init__(self, design: Design | None = None, /, *, name: str = "drive", **sections):
        if design is None:
            unknown = sorted(set(sections) - set(SECTIONS))
            if unknown:
                raise DesignError(f"{unknown[0]}: unknown section (expected one of {', '.join(SECTIONS)})")
            tables = {key: asdict(value) if is_dataclass(value) else dict(value) for key, value in sections.items()}
            design = design_from_dict(tables, name=name)
        elif sections:
            raise DesignError(f"{sorted(sections)[0]}: give either a Design or the sections, not both")
        self.design = design
        self._geometry = derive_one(design)  # DesignError if the outline cannot exist
        self.geometry: Geometry = self._geometry.at(0)
        self.kinematics = CamKinematics(design.gear, self._geometry)

    @classmethod
    def from_file(cls, path: str | Path) -> "Drive":
        """The drive of a design file (validated; DesignError names the key and the value)."""
        return cls(load_design(path))

    @classmethod
    def of(cls, thing: "Drive | Design") -> "Drive":
        """A Drive as it is, or the Drive of a Design."""
        return thing if isinstance(thing, Drive) else cls(thing)

    def __repr__(self) -> str:
        return f"Drive({self.name!r}, z1={self.gear.z1}, module={self.gear.module}, mesh={self.mesh})"

    @property
    def name(self) -> str:
        return self.design.name

    @property
    def gear(self):
        return self.design.gear

    @property
    def mesh(self) -> Mesh:
        return self.design.mesh

    @property
    def criteria(self):
        return self.design.criteria

    @property
    def material(self):
        return self.design.material

    def with_mesh(self, mesh: Mesh) -> "Drive":
        """The same drive with other meshing parameters."""
        return Drive(self.design.with_mesh(mesh))

    @cached_property
    def sizes(self) -> CadSizes:
        """The [cad] sizes, defaults filled in and checked."""
        return cad_sizes(self.design, self.geometry)

    @cached_property
    def face(self) -> Face:
        """The face width's sections and coning (hdcad/MODEL.md 10)."""
        return face_of(self.design)

    @cached_property
    def solid_sections(self) -> np.ndarray:
        """The sections u (0 at the open end) the flexspline's solid passes through: with teeth modified along
        the face, the model's sections and SOLID_SECTIONS evenly spaced ones; else the open end alone."""
        if not self.mesh.modified:
            return np.array([0.0])
        model = evaluation_sections(self.design, "face").u
        return np.unique(np.round(np.concatenate([model, np.linspace(0.0, 1.0, SOLID_SECTIONS)]), 12))

    @cached_property
    def _fillet_modules(self) -> float:
        """The FS root fillet (modules): the [cad] one, or the largest every solid section's root space allows."""
        requested = self.sizes.root_fillet
        if not self.mesh.modified:
            return requested
        m = self.gear.module
        spaces = [derive_one(self._section_design(u)).at(0).root_space_fs for u in self.solid_sections]
        return min(fillet_radius(space, requested * m) for space in spaces) / m

    def _section_design(self, u: float) -> Design:
        """The design with the FS profile shift of section u and straight teeth (the other radii are u's too)."""
        mesh = self.mesh
        x1 = float(profile_shift(mesh.x1, mesh.taper, mesh.crowning, u, self.face.design_section))
        return self.design.with_mesh(replace(mesh, x1=x1, taper=0.0, crowning=0.0))

    @cached_property
    def flexspline_outline(self) -> RingOutline:
        """One pitch sector of the flexspline's tooth ring at the design section, with the [cad] root fillet (with
        teeth modified along the face, the one fillet every section has)."""
        return flexspline_outline(self.design, self._fillet_modules, self.geometry)

    def flexspline_section_outline(self, u: float) -> RingOutline:
        """The flexspline's tooth ring at section u: the outline of hdcad/MODEL.md 2 with x1(u) (MODEL.md 10)."""
        if not self.mesh.modified:
            return self.flexspline_outline
        return flexspline_outline(self._section_design(u), self._fillet_modules)

    @cached_property
    def circular_spline_outline(self) -> RingOutline:
        """One pitch sector of the circular spline's tooth ring, with the [cad] root fillet."""
        return circular_spline_outline(self.design, self.sizes.root_fillet, self.geometry)

    def tip_rounded_outlines(self, radius: float) -> tuple[RingOutline, RingOutline]:
        """The flexspline's and the circular spline's outlines (design section) with each tip's corners rounded by an
        arc of that radius (mm) tangent to the flank and the tip circle."""
        return (flexspline_outline(self.design, self._fillet_modules, self.geometry, radius),
                circular_spline_outline(self.design, self.sizes.root_fillet, self.geometry, radius))  # fmt: skip

    @cached_property
    def analysis(self) -> dict:
        """Every number of the model for this design (hdcad analyze --json)."""
        return analyze(self.design)

    def require_solids(self) -> None:
        """Raise DesignError before any CAD call where a solid cannot be built (outline or sizes)."""
        self.flexspline_outline
        self.circular_spline_outline
        for u in self.solid_sections:
            self.flexspline_section_outline(float(u))
