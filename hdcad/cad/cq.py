"""CadQuery entry point: the same parts as cq.Workplane objects, from the same solids.

The solids are built once by hdcad.cad.parts (build123d) and handed to CadQuery
as its own Shape type; there is no second geometry path.

    from hdcad import Drive
    from hdcad.cad.cq import flexspline
    wp = flexspline(Drive.from_file("design.toml"))   # a cq.Workplane holding the flexspline solid
"""

from __future__ import annotations

import cadquery as cq

from ..drive import Drive
from ..model.design import Design
from . import parts


def _workplane(part) -> cq.Workplane:
    return cq.Workplane("XY").newObject([cq.Shape.cast(part.wrapped)])


def flexspline(drive: Drive | Design) -> cq.Workplane:
    """The flexspline cup (undeformed) as a Workplane."""
    return _workplane(parts.Flexspline(drive))


def circular_spline(drive: Drive | Design) -> cq.Workplane:
    """The circular spline as a Workplane."""
    return _workplane(parts.CircularSpline(drive))


def wave_generator(drive: Drive | Design) -> cq.Workplane:
    """The wave-generator cam as a Workplane."""
    return _workplane(parts.WaveGenerator(drive))


def deformed_rim(drive: Drive | Design, wg_angle: float = 0.0) -> cq.Workplane:
    """The flexspline teeth placed on the cam at a wave-generator angle (degrees)."""
    return _workplane(parts.deformed_rim(drive, wg_angle))
