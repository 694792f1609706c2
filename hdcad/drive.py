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

from .model.analysis import analyze
from .model.design import Design, DesignError, Mesh, design_from_dict, load_design
from .model.geometry import Geometry, derive_one
from .model.kinematics import CamKinematics
from .model.outline import RingOutline, circular_spline_outline, flexspline_outline
from .model.sizes import CadSizes, cad_sizes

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
    def flexspline_outline(self) -> RingOutline:
        """One pitch sector of the flexspline's tooth ring, with the [cad] root fillet."""
        return flexspline_outline(self.design, self.sizes.root_fillet, self.geometry)

    @cached_property
    def circular_spline_outline(self) -> RingOutline:
        """One pitch sector of the circular spline's tooth ring, with the [cad] root fillet."""
        return circular_spline_outline(self.design, self.sizes.root_fillet, self.geometry)

    @cached_property
    def analysis(self) -> dict:
        """Every number of the model for this design (hdcad analyze --json)."""
        return analyze(self.design)

    def require_solids(self) -> None:
        """Raise DesignError before any CAD call where a solid cannot be built (outline or sizes)."""
        self.flexspline_outline
        self.circular_spline_outline
