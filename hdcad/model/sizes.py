"""The [cad] section of a design file: sizes of the solids beyond the meshing model.

They live in the model layer because the finite-element models use them too
(face width, the circular spline's outer diameter) without a CAD kernel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .design import Design, DesignError
from .geometry import Geometry, derive_one
from .outline import ROOT_FILLET


@dataclass(frozen=True)
class CadSizes:
    """Sizes of the solids, mm. Defaults scale with the bore diameter Db (XB60: Db = 60)."""

    face_width: float
    cup_length: float
    wall_thickness: float
    diaphragm_thickness: float
    hub_diameter: float
    hub_thickness: float
    hub_bore: float
    hub_bolt_circle: float
    hub_bolt_count: int
    hub_bolt_diameter: float
    cs_outer_diameter: float
    cs_bolt_circle: float
    cs_bolt_count: int
    cs_bolt_diameter: float
    cam_width: float
    cam_bore: float
    keyway_width: float
    keyway_depth: float
    root_fillet: float  # modules
    bearing_edge_radius: float  # corner radius of the bearing's outer race (the 3D cup's FE model)
    bearing: bool  # add the flexible bearing to the wave generator as a ring pair
    balls: int  # the flexible bearing's ball count (its Hertz stiffness, hdcad/MODEL.md 11.2)
    ball_diameter: float

    KEYS = (
        "face_width", "cup_length", "wall_thickness", "diaphragm_thickness", "hub_diameter",
        "hub_thickness", "hub_bore", "hub_bolt_circle", "hub_bolt_count", "hub_bolt_diameter",
        "cs_outer_diameter", "cs_bolt_circle", "cs_bolt_count", "cs_bolt_diameter", "cam_width",
        "cam_bore", "keyway_width", "keyway_depth", "root_fillet", "bearing_edge_radius", "bearing",
        "balls", "ball_diameter",
    )  # fmt: skip


def cad_table(design: Design) -> dict:
    """The [cad] keys the design file sets (unknown keys raise DesignError)."""
    table = dict(design.extra.get("cad", {}))
    for key in table:
        if key not in CadSizes.KEYS:
            raise DesignError(f"cad.{key} = {table[key]!r}: unknown key (expected one of {', '.join(CadSizes.KEYS)})")
    return table


def _axial_defaults(D: float) -> dict:
    """The defaults of the cup's axial sizes (the face width's coning needs them before any geometry)."""
    return dict(face_width=round(D / 6.0, 1), cup_length=round(0.7 * D, 1), diaphragm_thickness=round(0.02 * D, 2))


def axial_sizes(design: Design) -> tuple[float, float, float]:
    """Face width, cup length and diaphragm thickness (mm) of the [cad] section, defaults filled in and checked:
    what the coning of MODEL.md 10 reads, without deriving the geometry."""
    table = cad_table(design)
    sizes = {**_axial_defaults(design.gear.bore_diameter), **{k: v for k, v in table.items() if k in
                                                                   ("face_width", "cup_length", "diaphragm_thickness")}}
    for key, value in sizes.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise DesignError(f"cad.{key} = {value!r}: expected a positive number")
    face, cup, diaphragm = (float(sizes[k]) for k in ("face_width", "cup_length", "diaphragm_thickness"))
    if face >= cup - diaphragm:
        raise DesignError(f"cad.face_width = {face}: must be shorter than the cup ({cup} mm less the diaphragm)")
    return face, cup, diaphragm


def cs_outer_default(rf2, bore_diameter: float):
    """The circular spline's outer diameter (mm) where the file leaves it out: its root circle's and 0.3 bore
    diameters, to 0.1 mm (rf2 a float or an array of designs)."""
    return np.round(2 * np.asarray(rf2, dtype=float) + 0.3 * bore_diameter, 1)


def cad_defaults(design: Design, geometry: Geometry | None = None) -> dict:
    """The value each [cad] key takes when the file leaves it out, the other keys as the file sets them."""
    gear = design.gear
    D = gear.bore_diameter
    geo = derive_one(design).at(0) if geometry is None else geometry
    rf2 = geo.rf2
    table = cad_table(design)
    axial = _axial_defaults(D)
    face = table.get("face_width", axial["face_width"])
    default_outer = float(cs_outer_default(rf2, D))
    cs_outer = table.get("cs_outer_diameter", default_outer)
    cam_bore = table.get("cam_bore", round(0.25 * D, 1))
    return dict(
        face_width=axial["face_width"],
        cup_length=axial["cup_length"],
        wall_thickness=gear.rim_thickness,
        diaphragm_thickness=axial["diaphragm_thickness"],
        hub_diameter=round(0.45 * D, 1),
        hub_thickness=round(0.1 * D, 1),
        hub_bore=round(0.2 * D, 1),
        hub_bolt_circle=round(0.33 * D, 1),
        hub_bolt_count=8,
        hub_bolt_diameter=round(0.055 * D, 2),
        cs_outer_diameter=default_outer,
        cs_bolt_circle=round((2 * rf2 + cs_outer) / 2, 2),
        cs_bolt_count=12,
        cs_bolt_diameter=round(0.055 * D, 2),
        cam_width=face,
        cam_bore=round(0.25 * D, 1),
        keyway_width=round(cam_bore / 3.0, 2),
        keyway_depth=round(cam_bore / 6.0, 2),
        root_fillet=ROOT_FILLET,
        bearing_edge_radius=round(D / 120.0, 2),
        bearing=False,
        **_ball_defaults(design, table),
    )


#: Ball spacing on the pitch circle, in ball diameters (a caged thin-section bearing).
BALL_PITCH = 1.3


def _ball_defaults(design: Design, table: dict) -> dict:
    """Balls of a thin-section flexible bearing under the bore Db: diameter Db/10, the outer race Sb thick,
    spaced BALL_PITCH diameters on the pitch circle Db - 2 Sb - d."""
    import math

    gear = design.gear
    d = table.get("ball_diameter", round(gear.bore_diameter / 10.0, 2))
    pitch = gear.bore_diameter - 2 * gear.bearing_thickness - d
    return dict(balls=max(3, int(math.pi * pitch / (BALL_PITCH * d))) if pitch > 0 else 3, ball_diameter=d)


def cad_sizes(design: Design, geometry: Geometry | None = None) -> CadSizes:
    """The [cad] section of a design, defaults filled in and checked (geometry: Geometry.at form, derived if None)."""
    geo = derive_one(design).at(0) if geometry is None else geometry
    table = cad_table(design)
    defaults = cad_defaults(design, geo)
    values = {**defaults, **table}
    for key, value in values.items():
        if key == "bearing":
            if not isinstance(value, bool):
                raise DesignError(f"cad.bearing = {value!r}: expected true or false")
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            if not (key == "root_fillet" and value == 0):
                raise DesignError(f"cad.{key} = {value!r}: expected a positive number")
    for key, least in (("hub_bolt_count", 1), ("cs_bolt_count", 1), ("balls", 3)):
        if float(values[key]) != int(values[key]) or values[key] < least:
            raise DesignError(f"cad.{key} = {values[key]!r}: expected a whole number of at least {least}")
        values[key] = int(values[key])
    sizes = CadSizes(**values)
    _check_sizes(design, geo, sizes)
    return sizes


def _check_sizes(design, geo, s: CadSizes):
    Db = design.gear.bore_diameter
    rf1 = geo.rf1
    if s.face_width >= s.cup_length - s.diaphragm_thickness:
        raise DesignError(f"cad.face_width = {s.face_width}: must be shorter than the cup ({s.cup_length} mm less the diaphragm)")
    if s.wall_thickness >= rf1 - Db / 2 + 1e-12 and s.wall_thickness > design.gear.rim_thickness:
        raise DesignError(f"cad.wall_thickness = {s.wall_thickness}: must not exceed the rim thickness {design.gear.rim_thickness}")
    if not s.hub_bore < s.hub_bolt_circle - s.hub_bolt_diameter:
        raise DesignError(f"cad.hub_bore = {s.hub_bore}: bolts on the {s.hub_bolt_circle} mm circle would cut the bore")
    if not s.hub_bolt_circle + s.hub_bolt_diameter < s.hub_diameter:
        raise DesignError(f"cad.hub_bolt_circle = {s.hub_bolt_circle}: bolts must lie inside the hub ({s.hub_diameter} mm)")
    if not s.hub_diameter < Db:
        raise DesignError(f"cad.hub_diameter = {s.hub_diameter}: must be smaller than the bore {Db}")
    if not s.hub_thickness > s.diaphragm_thickness:
        raise DesignError(f"cad.hub_thickness = {s.hub_thickness}: must exceed the diaphragm {s.diaphragm_thickness}")
    rf2 = geo.rf2
    if not s.cs_outer_diameter / 2 > rf2 + s.cs_bolt_diameter:
        raise DesignError(f"cad.cs_outer_diameter = {s.cs_outer_diameter}: leaves no ring outside the root circle {2 * rf2:.3f}")
    if not (2 * rf2 + s.cs_bolt_diameter < s.cs_bolt_circle < s.cs_outer_diameter - s.cs_bolt_diameter):
        raise DesignError(f"cad.cs_bolt_circle = {s.cs_bolt_circle}: bolts must lie between the root circle and the outside")
    b = geo.b
    if not s.cam_bore / 2 + s.keyway_depth < b - 0.5:
        raise DesignError(f"cad.cam_bore = {s.cam_bore}: bore and keyway leave no cam (minor semi-axis {b:.3f} mm)")
    if not s.bearing_edge_radius < min(s.cam_width, s.face_width) / 4:
        raise DesignError(f"cad.bearing_edge_radius = {s.bearing_edge_radius}: must be under a quarter of the cam width")
    if not s.keyway_width < s.cam_bore:
        raise DesignError(f"cad.keyway_width = {s.keyway_width}: must be narrower than the bore {s.cam_bore}")
    pitch = Db - 2 * design.gear.bearing_thickness - s.ball_diameter
    if not pitch > s.ball_diameter:
        raise DesignError(f"cad.ball_diameter = {s.ball_diameter}: leaves no pitch circle under the bore {Db} and the race"
                          f" {design.gear.bearing_thickness}")  # fmt: skip
    if s.balls * s.ball_diameter >= 3.14159 * pitch:
        raise DesignError(f"cad.balls = {s.balls}: {s.ball_diameter} mm balls do not fit on the {pitch:.2f} mm pitch circle")


