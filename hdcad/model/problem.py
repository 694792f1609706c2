"""What the optimizers search: the free variables and their bounds, the sections, F and the constraints.

One problem serves every search (the GA, its refinement, the bound multipliers, the robust search):

- objective "face" (MODEL.md 10): maximise F_face with every constraint at every section of the face; the FS
  teeth's taper and crowning are variables beside the six of one section;
- objective "section" (the seed's): maximise the design section's F with its constraints alone, the six
  variables of MODEL.md 1; taper and crowning stay as the design file has them.

Without coning (law "none") there is nothing along the face for a taper to correct, so the face objective keeps
the file's taper and crowning too, and with straight teeth it is the planar problem exactly.
"""

from __future__ import annotations

import numpy as np

from .design import PLANAR, VARIABLES, Design, DesignError, Mesh, OBJECTIVES
from .face import FaceEvaluation, Sections, evaluate_face, evaluation_sections, face_of
from .meshing import OPTIMIZER_STEP_DEG


class SearchProblem:
    """The designs an optimizer varies, and their evaluation over the sections.

    Args:
        design: gear data, criteria, bounds, coning; its mesh gives the values of the variables held fixed.
        objective: "face" or "section"; the design's [criteria] objective if None.
        names: the free variables (in the order of VARIABLES) in place of the objective's: a face searched with
            straight or only tapered teeth, say.

    Attributes:
        names: the free variables, in the order of the design vector.
        low, high: their bounds.
        sections: the sections every design is evaluated at.
    """

    def __init__(self, design: Design, objective: str | None = None, names: tuple | None = None):
        objective = design.criteria.objective if objective is None else objective
        if objective not in OBJECTIVES:
            raise DesignError(f"objective = {objective!r}: expected one of {', '.join(OBJECTIVES)}")
        self.design = design
        self.objective = objective
        coned = face_of(design).law != "none"
        if names is None:
            names = VARIABLES if objective == "face" and coned else PLANAR
        self.names = tuple(name for name in VARIABLES if name in names)
        self.index = np.array([VARIABLES.index(name) for name in self.names])
        modified = len(self.names) > len(PLANAR) or design.mesh.modified
        self.sections: Sections = evaluation_sections(design, objective, modified)
        low, high = design.optimizer.bounds_arrays()
        self.low, self.high = low[self.index], high[self.index]
        self.fixed = design.mesh.vector()

    @property
    def n_var(self) -> int:
        return len(self.names)

    @property
    def face(self) -> bool:
        """Whether the designs are judged at several sections (else the design section alone: the planar model)."""
        return self.sections.count > 1

    def full(self, Z) -> np.ndarray:
        """Design vectors (k, len(VARIABLES)) of free-variable vectors Z (k, n_var): the rest as the design has it."""
        Z = np.atleast_2d(np.asarray(Z, dtype=float))
        X = np.repeat(self.fixed[None, :], len(Z), axis=0)
        X[:, self.index] = Z
        return X

    def free(self, X) -> np.ndarray:
        """The free variables (k, n_var) of design vectors X (k, len(VARIABLES))."""
        return np.atleast_2d(np.asarray(X, dtype=float))[:, self.index]

    def mesh(self, z) -> Mesh:
        return Mesh.from_vector(self.full(z)[0])

    def evaluate(self, Z, theta_step_deg: float = OPTIMIZER_STEP_DEG, keep_curves: bool = False,
                 windows=None) -> FaceEvaluation:  # fmt: skip
        """The free-variable vectors Z (k, n_var) at every section, in one population call."""
        return evaluate_face(self.design, self.full(Z), self.sections, theta_step_deg, keep_curves, windows)
