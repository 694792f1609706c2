"""Finite-element checks of the flexspline with gmsh meshes and the CalculiX solver.

- rim: the deformation alone, a 2D plane-strain quarter of the toothed rim with
  the bore held by the rigid cam (maximum von Mises stress against ring theory);
- torque: the whole ring under an output torque, flexspline teeth against
  circular-spline teeth in contact (torsional stiffness, teeth in contact, stress
  under load);
- cup: the 3D cup (smooth rim, wall, diaphragm) pressed onto the rigid bearing
  in contact (the cup's coning and the bearing's edges).
"""

from .calculix import ccx_command, read_frd, von_mises
from .cam import bore_displacement, bore_position, bore_turn_rate
from .rim import MESH_SIZE_MM, FemResult, run_fem, run_fem_staged

__all__ = [
    "MESH_SIZE_MM", "FemResult", "bore_displacement", "bore_position", "bore_turn_rate", "ccx_command",
    "read_frd", "run_fem", "run_fem_staged", "von_mises",
]  # fmt: skip
