"""The numeric model of hdcad: meshing geometry, kinematics, backlash, constraints.

This package imports only numpy, scipy, numba and pymoo; the CAD kernel (OCP,
build123d, cadquery) is never loaded from here.
"""

from .design import (
    VARIABLES,
    Criteria,
    Design,
    DesignError,
    Gear,
    Material,
    Mesh,
    OptimizerSettings,
    load_design,
    write_design,
)
from .geometry import Geometry, derive, derive_one
from .constraints import CONSTRAINTS
from .meshing import Evaluation, curves, evaluate

__all__ = [
    "VARIABLES",
    "CONSTRAINTS",
    "Criteria",
    "Design",
    "DesignError",
    "Evaluation",
    "Gear",
    "Geometry",
    "Material",
    "Mesh",
    "OptimizerSettings",
    "curves",
    "derive",
    "derive_one",
    "evaluate",
    "load_design",
    "write_design",
]
