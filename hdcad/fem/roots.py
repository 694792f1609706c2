"""The flexspline's tooth roots in fatigue: their stress concentration over ring theory, from the rim model
(hdcad.fem.rim), and the fatigue notch factor that the closed forms of hdcad.strength.fatigue take
(hdcad/MODEL.md 12.2).

K_t is the rim model's range of the roots' hoop stress (its largest tension, at the major axis, less its largest
compression, at the minor axis) over ring theory's range; K_f = 1 + q (K_t - 1) with the steel's notch
sensitivity q at the root fillet's radius. The optimizers' g10 takes the design file's K_f for the whole
population: one rim model per design file, kept in hdcad's cache folder (hdcad.fem.coning.cache_dir).
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import dataclass, replace
from pathlib import Path

from ..drive import Drive
from ..model.design import Design, write_text_atomic
from ..strength.fatigue import fatigue_notch_factor, notch_sensitivity, ring_root_stresses
from .coning import cache_dir
from .rim import RimStudy
from .study import StudyRun


@dataclass(frozen=True)
class RootConcentration:
    """The tooth roots' stress concentration over ring theory, and what fatigue feels of it."""

    stress_concentration: float  # K_t: the rim model's root stress range over ring theory's (1: none ran)
    notch_sensitivity: float  # q
    fatigue_factor: float  # K_f = 1 + q (K_t - 1)
    fe_range_mpa: float | None  # the rim model's root hoop stress range, max - min
    source: str  # "FE" or "none"


def fillet_mm(drive: Drive) -> float:
    return max(drive._fillet_modules * drive.gear.module, 1e-3)


def root_concentration(drive: Drive, folder: Path | None, mesh_size: float | None = None) -> RootConcentration:
    """K_t and K_f of the drive's roots from the rim model run in folder; with no folder, none (K = 1)."""
    mat = drive.material
    q = notch_sensitivity(mat.tensile_strength, fillet_mm(drive))
    if folder is None:
        return RootConcentration(1.0, q, 1.0, None, "none")
    study = RimStudy(drive, mesh_size)
    result = study.run_staged(Path(folder))
    write_text_atomic(Path(folder) / "summary.json", json.dumps(StudyRun(study, result).summary(), indent=1, default=str))
    major, minor = ring_root_stresses(drive.geometry, drive.gear, mat)
    fe_range = result.root_hoop_max_mpa - result.root_hoop_min_mpa
    k_t = fe_range / float(major - minor)
    return RootConcentration(k_t, q, fatigue_notch_factor(k_t, mat.tensile_strength, fillet_mm(drive)), fe_range, "FE")


def roots_key(drive: Drive, mesh_size: float | None) -> str:
    """What the rim model of the roots depends on: the gear, the design section's six, the fillet, the material."""
    d = drive.design
    text = json.dumps([d.gear.__dict__, list(map(float, d.mesh.planar())), drive._fillet_modules,
                       d.material.E_gpa, d.material.nu, d.material.tensile_strength, mesh_size], sort_keys=True)  # fmt: skip
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def with_root_factor(design: Design, mesh_size: float | None = None, log=None) -> Design:
    """The design with [material] root_fatigue_factor from its rim model (cached, or solved now) where its criteria
    set min_fatigue_safety; any other design as it is."""
    if not design.criteria.min_fatigue_safety > 0 or design.material.root_fatigue_factor is not None:
        return design
    log = log or (lambda text: print(text, file=sys.stderr))
    drive = Drive(design)
    path = cache_dir() / "roots" / f"{roots_key(drive, mesh_size)}.json"
    try:
        cached = json.loads(path.read_text())
        factor = float(cached["fatigue_factor"])
        log(f"roots: K_f {factor:.3f} of the rim model from the cache ({path})")
    except (OSError, ValueError, KeyError):
        import tempfile

        from ..model.design import DesignError

        try:
            drive.flexspline_outline
            log("roots: solving the rim model once for the tooth roots' concentration (hdcad fem's model) ...")
        except DesignError as err:  # a starting design outside the feasible region: its optimum is meshable
            from ..model.optimize import optimize, with_mesh

            free = replace(design.criteria, min_ratcheting_torque=0.0, min_fatigue_safety=0.0)
            log(f"roots: the design file's rim cannot be meshed ({err}); the rim model of its optimum without g9"
                f" and g10 gives the roots' concentration ...")
            plain = replace(design, criteria=free)
            drive = Drive(with_mesh(plain, optimize(plain, progress=False)))
        with tempfile.TemporaryDirectory() as scratch:
            found = root_concentration(drive, Path(scratch) / "rim", mesh_size)
        factor = found.fatigue_factor
        write_text_atomic(path, json.dumps(found.__dict__, indent=1))
        log(f"roots: K_t {found.stress_concentration:.3f}, K_f {factor:.3f}, cached in {path}")
    return replace(design, material=replace(design.material, root_fatigue_factor=factor))
