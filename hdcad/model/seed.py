"""The seed paper's published figures for its XB60-75-40 case study, in one place.

They come from the seed's own, partly stated model and its 3D FEM; hdcad shows
them beside its own figures for comparison and never tunes anything to them
(hdcad/MODEL.md, section 8).
"""

from __future__ import annotations

from typing import NamedTuple

from .design import Mesh


class SeedCase(NamedTuple):
    """One row of the seed's table of weight cases."""

    label: str
    alpha: float | None  # weights of F = alpha Phi_a - beta w0 (None for the initial design)
    beta: float | None
    phi_a_deg: float
    w0_mm: float
    fem_stress_mpa: float  # the seed's FEM maximum flexspline stress


#: The seed's five weight cases and what it reports for each.
CASES = (
    SeedCase("I", 1.0, 2.5, 12.5, 0.364, 339.7),
    SeedCase("II", 1.0, 2.0, 13.5, 0.368, 342.9),
    SeedCase("III", 1.0, 1.5, 16.5, 0.358, 320.1),
    SeedCase("IV", 1.0, 1.0, 16.25, 0.356, 313.5),
    SeedCase("V", 1.0, 0.5, 11.5, 0.388, 383.7),
)
#: The seed's initial design (conventional backlash control).
INITIAL = SeedCase("initial", None, None, 9.25, 0.425, 457.7)

#: The seed's meshing parameters: its initial design and its published optimum.
INITIAL_MESH = Mesh(3.225, 3.275, 1.8, 1.8, 1.0625, 0.2875)
OPTIMUM_MESH = Mesh(3.785, 3.705, 1.725, 1.725, 0.89, 0.6725)

#: The seed's FEM comparison of the initial and the optimized design.
FEM_STRESS_MPA = (457.7, 313.5)  # maximum flexspline stress, initial and optimized
STIFFNESS_NM_PER_RAD = (3.58e4, 3.34e4)  # torsional stiffness, initial and optimized
CONTACT_SHARE = (0.18, 0.32)  # share of the tooth pairs in contact under load, initial and optimized


def stress_ratio() -> float:
    """The seed's optimized over initial FEM stress."""
    return FEM_STRESS_MPA[1] / FEM_STRESS_MPA[0]


def stiffness_ratio() -> float:
    """The seed's optimized over initial torsional stiffness."""
    return STIFFNESS_NM_PER_RAD[1] / STIFFNESS_NM_PER_RAD[0]
