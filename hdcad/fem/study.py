"""The shape of every finite-element study, and what all of them share.

A study is one model of a drive at one element size: ``mesh`` builds the gmsh
mesh, ``deck`` writes the CalculiX input, ``solve`` runs CalculiX and reads its
results, ``result`` turns them into the study's figures. Everything around that
is written once here: the staged output folder (whole or not at all), the mesh
convergence at twice and half the size, the comparison with a second design
next to the seed's own ratio, the summary.json that `hdcad report --fem` reads,
and the JSON line of `hdcad fem --json`.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..drive import Drive
from ..model.design import Design, DesignError, staging_folder, write_text_atomic
from ..model.stress import ring_bending_stress


class FemError(RuntimeError):
    """The environment failed a study on valid input (CalculiX missing, a solver or mesher failure)."""


def json_line(result) -> dict:
    """What `hdcad fem --json` prints, for any of the studies: null for what a study does not compute."""
    return {
        "max_von_mises_mpa": result.max_von_mises_mpa,
        "location": result.location,
        "ring_theory_mpa": result.ring_theory_mpa,
        "torsional_stiffness_nm_per_rad": getattr(result, "torsional_stiffness_nm_per_rad", None),
        "teeth_in_contact": getattr(result, "teeth_in_contact", None),
        "elements": result.elements,
        "seconds": result.seconds,
    }


def stress_location(drive: Drive, xy) -> str:
    """Where a flexspline point lies: "wall" below the root circle, "tooth root" up to half a module above it, else "tooth"."""
    rf1 = drive.geometry.rf1
    radius = float(np.hypot(*xy))
    if radius <= rf1 - 1e-3:
        return "wall"
    return "tooth root" if radius <= rf1 + 0.5 * drive.gear.module else "tooth"


def ring_theory_mpa(drive: Drive) -> float:
    """The ring-theory bending stress of the drive's rim (hdcad/MODEL.md 7)."""
    return float(ring_bending_stress(drive.gear, drive._geometry, drive.material)[0])


def staged(run, out_dir: Path):
    """run(stage) in a temporary folder beside out_dir, whose files are moved in only when it succeeded;
    the result with its directory set to out_dir."""
    out_dir = Path(out_dir)
    with staging_folder(out_dir) as stage:
        result = run(stage)
        out_dir.mkdir(exist_ok=True)
        for item in list(stage.iterdir()):
            target = out_dir / item.name
            if item.is_dir() and target.is_dir():  # a folder cannot replace one with files: the old goes first,
                os.replace(target, stage / f".replaced.{item.name}")  # into the stage, which is removed
            os.replace(item, target)
    return replace(result, directory=out_dir)


class Study:
    """One finite-element model of a drive at one element size (subclasses fill in the steps).

    Args:
        drive: the drive (a Design is resolved to one).
        mesh_size: the element size (mm) the study's ``size_meaning`` names; its default if None.
        options: the study's own (teeth for the rim, torque for the loaded ring, free_cylinder for the cup).
    """

    summary_key = "result"  # the study's entry in summary.json
    folder = "fem"  # default output folder under exports/<design name>/
    job = "flexspline"  # name of the deck
    default_size = 0.1
    max_size = 1.0
    size_meaning = "element size"
    variant = "variant"  # subfolder of a variant of this study run for a comparison

    def __init__(self, drive: Drive | Design, mesh_size: float | None = None, **options):
        self.drive = Drive.of(drive)
        self.mesh_size = self.default_size if mesh_size is None else float(mesh_size)
        if not 0 < self.mesh_size <= self.max_size:
            raise DesignError(f"--mesh-size = {self.mesh_size:g}: must be positive and at most {self.max_size:g} for"
                              f" this model")  # fmt: skip
        self.options = options

    # -- the steps, per study
    def describe(self) -> str:
        """One line: what is modelled."""
        raise NotImplementedError

    def validate(self) -> None:
        """DesignError before any folder is made where this drive cannot have this model."""

    def mesh(self):
        raise NotImplementedError

    def deck(self, mesh, folder: Path) -> None:
        raise NotImplementedError

    def solve(self, mesh, folder: Path):
        raise NotImplementedError

    def result(self, mesh, solved, folder: Path, seconds: float):
        raise NotImplementedError

    def lines(self, result) -> list[str]:
        """The result for people, a line each."""
        raise NotImplementedError

    def convergence_line(self, result) -> str:
        return f"  h = {result.mesh_size_mm:g} mm, {result.elements} elements: max von Mises {result.max_von_mises_mpa:.1f} MPa"

    def compare_with(self, other: Drive) -> tuple["Study | None", "Study | None", str]:
        """The study of another drive to compare with, this drive's study to compare it to (self, or a
        variant both can have), and a note ("" if none). None for the first: no comparison possible."""
        return self.with_drive(other), self, ""

    def ratios(self, mine, theirs) -> dict:
        """The comparison's figures: the stress ratio next to ring theory's and the seed's."""
        from ..model import seed

        ratio = mine.max_von_mises_mpa / theirs.max_von_mises_mpa
        return {"ours_max_von_mises_mpa": mine.max_von_mises_mpa, "ratio": ratio,
                "ring_theory_ratio": mine.ring_theory_mpa / theirs.ring_theory_mpa,
                "seed_ratio": seed.stress_ratio(), "seed_mpa": list(seed.FEM_STRESS_MPA)}  # fmt: skip

    def ratio_line(self, names: tuple[str, str], figures: dict) -> str:
        from ..model import seed

        return (f"stress ratio {names[0]} / {names[1]}: {figures['ratio']:.3f} (ring theory {figures['ring_theory_ratio']:.3f});"
                f" the seed's FEM: {seed.FEM_STRESS_MPA[1]} / {seed.FEM_STRESS_MPA[0]} MPa = {seed.stress_ratio():.3f}")  # fmt: skip

    # -- written once
    def with_size(self, mesh_size: float) -> "Study":
        return type(self)(self.drive, mesh_size, **self.options)

    def with_drive(self, drive: Drive | Design) -> "Study":
        return type(self)(drive, self.mesh_size, **self.options)

    def run(self, folder: Path):
        """mesh, deck, solve and result in folder."""
        start = time.perf_counter()
        self.validate()
        mesh = self.mesh()
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        self.deck(mesh, folder)
        solved = self.solve(mesh, folder)
        return self.result(mesh, solved, folder, time.perf_counter() - start)

    def run_staged(self, out_dir: Path):
        """run into out_dir, whole or not at all."""
        self.validate()
        return staged(self.run, out_dir)


@dataclass
class StudyRun:
    """A study's result with its mesh convergence and its comparison, as `hdcad fem` reports them."""

    study: Study
    result: object
    convergence: list = field(default_factory=list)  # results at 2h, h and h/2, coarse first
    compare: dict | None = None
    text: list = field(default_factory=list)  # the comparison's lines

    def summary(self) -> dict:
        out = {"design": self.study.drive.name, "model": self.study.describe(),
               self.study.summary_key: self.result.summary()}  # fmt: skip
        if self.convergence:
            out["convergence"] = [r.summary() for r in self.convergence]
        if self.compare is not None:
            out["compare"] = self.compare
        return out

    def lines(self) -> list[str]:
        lines = [f"hdcad fem {self.study.drive.name}: {self.study.describe()}"] + self.study.lines(self.result)
        lines.append(f"  deck and results in {self.result.directory}/")
        if self.convergence:
            lines.append(f"mesh convergence ({self.study.size_meaning} at twice and half the size):")
            lines += [self.study.convergence_line(r) for r in self.convergence]
        return lines + self.text


def run_study(study: Study, out_dir: Path, convergence: bool = False, compare: Drive | None = None) -> StudyRun:
    """The study into out_dir, with the convergence and the comparison asked for, and its summary.json."""
    study.validate()
    if compare is not None:
        Drive.of(compare)
    out_dir = Path(out_dir)
    result = study.run_staged(out_dir)
    run = StudyRun(study, result)
    if convergence:
        runs = [result] + [study.with_size(h).run_staged(out_dir / f"h{h:g}")
                           for h in (2 * study.mesh_size, study.mesh_size / 2)]  # fmt: skip
        run.convergence = sorted(runs, key=lambda r: -r.mesh_size_mm)
    if compare is not None:
        other = Drive.of(compare)
        theirs_study, mine_study, note = study.compare_with(other)
        if note:
            run.text.append(note)
        if theirs_study is None:
            run.compare = {"design": other.name, "missing": note}
        else:
            mine = result if mine_study is study else mine_study.run_staged(out_dir / mine_study.variant)
            theirs = theirs_study.run_staged(out_dir / other.name)
            if mine is not result:
                run.text += mine_study.lines(mine)[:1]
            run.text += [f"{other.name}:"] + theirs_study.lines(theirs)
            figures = study.ratios(mine, theirs)
            run.text.append(study.ratio_line((study.drive.name, other.name), figures))
            run.compare = {"design": other.name, **theirs.summary(), **figures}
    write_text_atomic(out_dir / "summary.json", _json(run.summary()))
    return run


def _json(data) -> str:
    import json

    return json.dumps(data, indent=1)
