"""The face width of the flexspline (hdcad/MODEL.md 10): sections, coning, and teeth modified along the face.

The FS teeth span the face width F at the cup's open end. Section u in [0, 1] (0 at the open end) lies
l(u) = l_o - u F from the diaphragm's inner face; there the cam deforms the rim by w0 s(u), and the FS profile
shift is x1(u) = x1 + tau (u_d - u) + kappa (u - u_d)^2. Each section is a planar design of MODEL.md 2-6, its
equivalent design X(u) = (x1(u), x2, h1, h2, s w, c - (s - 1) w), so the face is the planar model itself run
over n x N designs in one population call: nothing here computes a clearance of its own.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .design import PLANAR, VARIABLES, Criteria, Design, DesignError
from ..strength.constraints import strength_columns
from .meshing import ANALYSIS_STEP_DEG, Evaluation, evaluate
from .sizes import axial_sizes

#: Columns of the design vector.
_X1, _W, _C = (VARIABLES.index(name) for name in ("x1", "w", "c"))
_TAPER, _CROWNING = VARIABLES.index("taper"), VARIABLES.index("crowning")
#: Two sections closer than this (fractions of the face) are the same section.
SAME_SECTION = 1e-12
#: The search guide counts a section's backlash above Jm up to this (mm).
GUIDE_CAP_MM = 0.1


class Sections(NamedTuple):
    """The cross-sections a design is evaluated at (arrays of the sections' count, ordered by u)."""

    u: np.ndarray  # fraction of the face width from the open end
    distance_mm: np.ndarray  # l(u), from the diaphragm's inner face
    scale: np.ndarray  # s(u) = w0(u) / w0
    weights: np.ndarray  # Phi_a,face = sum of weights x Phi_a(u) (0: a section checked, not averaged)
    design_section: float  # u_d
    law: str

    @property
    def count(self) -> int:
        return len(self.u)

    @property
    def design_index(self) -> int:
        """The row of the design section."""
        return int(np.argmin(np.abs(self.u - self.design_section)))


@dataclass(frozen=True)
class Face:
    """Where a design's sections lie and the coning's scale at each.

    Args:
        law: "none", "linear" or "fe" (MODEL.md 10; hdcad.model.design.CONING_LAWS).
        face_width: F, mm.
        open_end: l_o, the open end's distance from the diaphragm's inner face, mm.
        design_section: u_d.
        count: N, the sections of the face's mean.
        profile: for law "fe", pairs (distance from the open end, bore displacement on the major axis), mm.
    """

    law: str
    face_width: float
    open_end: float
    design_section: float
    count: int
    profile: tuple | None = None

    def distance(self, u) -> np.ndarray:
        """l(u), mm from the diaphragm's inner face."""
        return self.open_end - np.asarray(u, dtype=float) * self.face_width

    def scale(self, u) -> np.ndarray:
        """s(u) = w0(u) / w0: 1 at the design section under every law."""
        u = np.asarray(u, dtype=float)
        if self.law == "none":
            return np.ones_like(u)
        if self.law == "linear":
            return self.distance(u) / self.distance(self.design_section)
        z, w = np.asarray(self.profile, dtype=float).T
        # the FE's displacement relative to the design section's: the cam is made to give w0 there (MODEL.md 10)
        return np.interp(u * self.face_width, z, w) / np.interp(self.design_section * self.face_width, z, w)

    def sections(self, kind: str = "face") -> Sections:
        """The sections of an evaluation: "face", the N evenly spaced sections of the face's mean and the design
        section (a check of weight 0 where it is not one of them); "section", the design section alone."""
        u_d = self.design_section
        if kind == "section":
            u, weights = np.array([u_d]), np.array([1.0])
        else:
            u = np.linspace(0.0, 1.0, self.count)
            weights = np.full(self.count, 1.0 / (self.count - 1))
            weights[[0, -1]] *= 0.5
            if np.min(np.abs(u - u_d)) > SAME_SECTION:
                at = int(np.searchsorted(u, u_d))
                u, weights = np.insert(u, at, u_d), np.insert(weights, at, 0.0)
        return Sections(u, self.distance(u), self.scale(u), weights, u_d, self.law)


def face_of(design: Design) -> Face:
    """The face of a design: its [coning] and the cup's axial sizes of [cad]."""
    k = design.coning
    face_width, cup_length, diaphragm = axial_sizes(design)
    if k.law == "fe" and k.fe_profile is None:
        raise DesignError("coning.law = 'fe': the 3D cup's coning is not computed for this design (hdcad's commands"
                          " compute and cache it: hdcad.fem.coning.with_fe_coning)")  # fmt: skip
    return Face(k.law, face_width, cup_length - diaphragm, k.design_section, k.sections, k.fe_profile)


def evaluation_sections(design: Design, kind: str | None = None, modified: bool | None = None) -> Sections:
    """The sections a design is judged on: those of `kind` ("face" or "section"; the design's objective if None),
    reduced to the design section where every section would be the same design (no coning, straight teeth:
    the planar model, exactly). modified: whether the teeth vary along the face (the design's own mesh if None)."""
    face = face_of(design)
    kind = design.criteria.objective if kind is None else kind
    modified = design.mesh.modified if modified is None else modified
    if face.law == "none" and not modified:
        kind = "section"
    return face.sections(kind)


def profile_shift(x1, taper, crowning, u, design_section: float) -> np.ndarray:
    """x1(u) = x1 + tau (u_d - u) + kappa (u - u_d)^2 (MODEL.md 10), broadcast over designs and sections."""
    return x1 + taper * (design_section - u) + crowning * (u - design_section) ** 2


def section_designs(X, sections: Sections) -> np.ndarray:
    """The equivalent planar designs (n, N, 6) of design vectors X (n, len(VARIABLES)) at the sections."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if X.shape[1] != len(VARIABLES):
        raise ValueError(f"design vectors have {len(VARIABLES)} columns ({', '.join(VARIABLES)}), not {X.shape[1]}")
    s = sections.scale[None, :]
    out = np.repeat(X[:, None, : len(PLANAR)], sections.count, axis=1)
    out[..., _X1] = profile_shift(X[:, _X1, None], X[:, _TAPER, None], X[:, _CROWNING, None], sections.u[None, :],
                                  sections.design_section)  # fmt: skip
    out[..., _W] = s * X[:, _W, None]
    out[..., _C] = X[:, _C, None] - (s - 1.0) * X[:, _W, None]  # rf1 + s w m + c(u) m = ra2: the CS stays
    return out


class FaceEvaluation(NamedTuple):
    """n designs at N sections: per-section arrays (n, N), face figures (n,)."""

    sections: Sections
    designs: np.ndarray  # (n, N, 6) the equivalent planar designs
    evaluation: Evaluation  # the n x N equivalent designs, design by design (row i N + k)
    phi_a: np.ndarray  # (n, N) rad, 0 where a section has no meshing run or no outline
    g_min: np.ndarray  # (n, N) mm
    exit_clearance: np.ndarray  # (n, N) mm, -inf where no exit point
    constraints: np.ndarray  # (n, N, len(CONSTRAINTS)) in the constraints' units
    feasible_sections: np.ndarray  # (n, N)
    window_min: np.ndarray  # (n, N, windows) mm
    w0: np.ndarray  # (n,) of the design section, mm
    c_low: np.ndarray  # (n, N) smallest c up to theta_peak, mm: how far a section without a meshing run is from one
    jm_mm: float  # the meshing threshold Jm

    @property
    def n(self) -> int:
        return self.phi_a.shape[0]

    @property
    def phi_a_face(self) -> np.ndarray:
        """(n,) rad: the mean over the face by the trapezoidal rule (MODEL.md 10)."""
        return self.phi_a @ self.sections.weights

    @property
    def phi_a_min(self) -> np.ndarray:
        """(n,) rad: the smallest section's Phi_a."""
        return self.phi_a.min(axis=1)

    @property
    def valid(self) -> np.ndarray:
        """(n,) every section's outline exists."""
        return self.evaluation.valid.reshape(self.n, -1).all(axis=1)

    @property
    def feasible(self) -> np.ndarray:
        """(n,) feasible at every section."""
        return self.feasible_sections.all(axis=1)

    def objective(self, alpha: float, beta: float, guide: float = 0.0) -> np.ndarray:
        """F_face = alpha Phi_a,face[deg] - beta w0[mm]; with the design section alone, the planar F.

        guide (deg per um): a search's slope on the plateau of designs whose sections do not mesh. Each section
        without a meshing run costs guide times how far its smallest backlash before theta_peak is above Jm,
        with the section's weight; wherever every section meshes this is F_face exactly.
        """
        F = alpha * np.degrees(self.phi_a_face) - beta * self.w0
        if not guide:
            return F
        gap = np.where(self.phi_a > 0, 0.0, np.clip(self.c_low - self.jm_mm, 0.0, GUIDE_CAP_MM)) * 1e3
        return F - guide * (gap @ self.sections.weights)

    def violation(self, criteria: Criteria, module: float, margins=None) -> np.ndarray:
        """(n,) total constraint violation in micrometres, summed over the sections (Evaluation.violation)."""
        return self.evaluation.violation(criteria, module, margins).reshape(self.n, -1).sum(axis=1)

    def row(self, i: int, k: int) -> int:
        """The row of design i's section k in `evaluation`."""
        return i * self.sections.count + k


def evaluate_face(design: Design, X, sections: Sections | None = None, theta_step_deg: float = ANALYSIS_STEP_DEG,
                  keep_curves: bool = False, windows=None, rim_thickness=None) -> FaceEvaluation:  # fmt: skip
    """The designs X (n, len(VARIABLES)) at the sections (the design's own if None), one population call.

    windows: (n, N, k, 2) cam-angle windows per design and section (meshing.evaluate); rim_thickness (n,) per
    design, mm (a manufactured flexspline, MODEL.md 9).
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    sections = evaluation_sections(design) if sections is None else sections
    n, N = len(X), sections.count
    designs = section_designs(X, sections)
    planar = designs.reshape(n * N, len(PLANAR))
    if windows is not None:
        windows = np.asarray(windows, dtype=float)
        windows = np.broadcast_to(windows, (n, N, *windows.shape[-2:])).reshape(n * N, *windows.shape[-2:])
    rim = None if rim_thickness is None else np.repeat(np.broadcast_to(rim_thickness, (n,)), N)
    ev = evaluate(design.gear, planar, design.criteria, theta_step_deg, keep_curves, windows, rim,
                  strength_columns(design))
    phi = np.where(ev.valid, np.nan_to_num(ev.phi_a, nan=0.0), 0.0).reshape(n, N)
    return FaceEvaluation(
        sections=sections,
        designs=designs,
        evaluation=ev,
        phi_a=phi,
        g_min=ev.g_min.reshape(n, N),
        exit_clearance=ev.exit_clearance.reshape(n, N),
        constraints=ev.constraints.reshape(n, N, -1),
        feasible_sections=ev.feasible.reshape(n, N),
        window_min=ev.window_min.reshape(n, N, -1),
        w0=X[:, _W] * design.gear.module,
        c_low=np.where(ev.valid, ev.c_low, np.inf).reshape(n, N),
        jm_mm=design.criteria.Jm_um * 1e-3,
    )


def equivalent_design(design: Design, u: float) -> Design:
    """The planar design file of section u (MODEL.md 10): [mesh] is X(u) with straight teeth, [coning] none."""
    from dataclasses import replace

    from .design import Coning, Mesh

    face = face_of(design)
    one = face.sections("section")._replace(u=np.array([u]), distance_mm=face.distance([u]), scale=face.scale([u]))
    x = section_designs(design.mesh.vector(), one)[0, 0]
    return replace(design.with_mesh(Mesh.from_vector(x)), coning=Coning(), name=f"{design.name}-u{u:g}")
