"""Finite-element studies of the flexspline with gmsh meshes and the CalculiX solver.

Every study has the shape of hdcad.fem.study.Study (mesh, deck, solve, result):

- RimStudy: the deformation alone, a 2D plane-strain quarter of the toothed rim with
  the bore held by the rigid cam (maximum von Mises stress against ring theory);
- TorqueStudy: the whole ring under an output torque, flexspline teeth against
  circular-spline teeth in contact (torsional stiffness, teeth in contact, stress
  under load);
- CupStudy: the 3D cup (smooth rim, wall, diaphragm) pressed onto the rigid bearing
  in contact (the cup's coning and the bearing's edges).
"""

from .calculix import SolverMissing, ccx_command, read_frd, von_mises
from .cam import bore_displacement, bore_position, bore_turn_rate
from .cup import CupStudy
from .rim import RimStudy
from .study import Study, StudyRun, run_study
from .torque import TorqueStudy

__all__ = [
    "CupStudy", "RimStudy", "SolverMissing", "Study", "StudyRun", "TorqueStudy", "bore_displacement", "bore_position",
    "bore_turn_rate", "ccx_command", "read_frd", "run_study", "von_mises",
]  # fmt: skip
