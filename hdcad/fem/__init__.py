"""Finite-element studies of the flexspline with gmsh meshes and the CalculiX solver.

Every study has the shape of hdcad.fem.study.Study (mesh, deck, solve, result):

- RimStudy: the deformation alone, a 2D plane-strain quarter of the toothed rim with
  the bore held by the rigid cam (maximum von Mises stress against ring theory);
- TorqueStudy: the whole ring under an output torque, flexspline teeth against
  circular-spline teeth in contact (torsional stiffness, teeth in contact, stress
  under load);
- CupStudy: the 3D cup (smooth rim, wall, diaphragm) pressed onto the rigid bearing
  in contact (the cup's coning and the bearing's edges).

The loaded drive (`hdcad stiffness`, hdcad/MODEL.md 11) is a load path rather than one
study: hdcad.fem.windup runs the ring of TorqueStudy on the ball bearing of
hdcad.fem.bearing through the loop, with the cup in torsion of hdcad.fem.twist in series.
"""

from ..model.design import DesignError
from .calculix import SolverMissing, ccx_command, read_frd, von_mises
from .cam import bore_displacement, bore_position, bore_turn_rate
from .cup import CupStudy
from .rim import RimStudy
from .study import Study, StudyRun, run_study
from .torque import TorqueStudy



def study_for(drive, mesh_size: float | None = None, torque: float | None = None, cup: bool = False,
              free_cylinder: bool = False, smooth: bool = False, compare: bool = False) -> Study:  # fmt: skip
    """The study that `hdcad fem`'s options name; options that contradict each other are bad input (DesignError)."""
    if cup and torque is not None:
        raise DesignError(f"--torque = {torque}: the 3D cup carries no torque (its rim has no teeth); leave out --cup")
    if cup and smooth:
        raise DesignError("--smooth: the 3D cup's rim is always smooth; leave out --smooth")
    if free_cylinder and not cup:
        raise DesignError("--free-cylinder: a variant of the 3D cup; give --cup too")
    if free_cylinder and compare:
        raise DesignError("--compare: the free cylinder is a check, not a design's cup; leave out one")
    if torque is not None and smooth:
        raise DesignError(f"--torque = {torque}: a smooth rim has no teeth to carry it; leave out --smooth")
    if cup:
        return CupStudy(drive, mesh_size, free_cylinder=free_cylinder)
    if torque is not None:
        return TorqueStudy(drive, mesh_size, torque=torque)
    return RimStudy(drive, mesh_size, teeth=not smooth)


__all__ = [
    "study_for",
    "CupStudy", "RimStudy", "SolverMissing", "Study", "StudyRun", "TorqueStudy", "bore_displacement", "bore_position",
    "bore_turn_rate", "ccx_command", "read_frd", "run_study", "von_mises",
]  # fmt: skip
