"""CadQuery entry point: the same parts as cq.Workplane objects, from the same solids.

The solids are built once by hdcad.cad.parts (build123d) and handed to CadQuery
as its own Shape type; there is no second geometry path.

    import cadquery as cq
    from hdcad.cad.cq import flexspline
    wp = flexspline(design)          # a cq.Workplane holding the flexspline solid
"""

from __future__ import annotations

import cadquery as cq

from ..model.design import Design
from . import parts


def _workplane(part) -> cq.Workplane:
    return cq.Workplane("XY").newObject([cq.Shape.cast(part.wrapped)])


def flexspline(design: Design) -> cq.Workplane:
    """The flexspline cup (undeformed) as a Workplane."""
    return _workplane(parts.Flexspline(design))


def circular_spline(design: Design) -> cq.Workplane:
    """The circular spline as a Workplane."""
    return _workplane(parts.CircularSpline(design))


def wave_generator(design: Design) -> cq.Workplane:
    """The wave-generator cam as a Workplane."""
    return _workplane(parts.WaveGenerator(design))


def deformed_rim(design: Design, wg_angle: float = 0.0) -> cq.Workplane:
    """The flexspline teeth placed on the cam at a wave-generator angle (degrees)."""
    return _workplane(parts.deformed_rim(design, wg_angle))
