"""Faults injected into valid runs: a full disk, an output folder that cannot be written, a CAD kernel or gmsh
that fails, a design file that changes while a sweep runs. Each failure is one line, exit status 1 (the input was valid), and writes nothing."""

import json
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ROOT

from hdcad.cli import main

FEASIBLE = ROOT / "tests" / "benchmarks" / "xb60-feasible.toml"
#: Largest file a process may write (bytes) on the "full disk": far less than any STEP file or report.
FULL_DISK_BYTES = 64 * 1024


def hdcad_on_a_full_disk(*args, cwd=None):
    """The CLI with its writes limited to FULL_DISK_BYTES a file: a write past it fails as a full disk's does
    (Python ignores SIGXFSZ, so the write raises EFBIG instead of killing the process)."""

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (FULL_DISK_BYTES, FULL_DISK_BYTES))

    return subprocess.run([sys.executable, "-m", "hdcad.cli", *map(str, args)], capture_output=True, text=True,
                          preexec_fn=limit, cwd=cwd)  # fmt: skip


def _nothing_left(folder: Path, before: set) -> list:
    return sorted(p.name for p in folder.iterdir() if p.name not in before)


def test_build_on_a_full_disk_is_one_line_and_leaves_nothing(tmp_path):
    before = set(p.name for p in tmp_path.iterdir())
    run = hdcad_on_a_full_disk("build", FEASIBLE, "-o", tmp_path / "cad", "--format", "step,stl")
    assert run.returncode == 1, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and run.stderr.startswith("hdcad: error:"), run.stderr
    assert _nothing_left(tmp_path, before) == []  # no cad folder, no hidden staging folder


def test_report_on_a_full_disk_is_one_line_and_leaves_nothing(tmp_path):
    run = hdcad_on_a_full_disk("report", FEASIBLE, "--no-solids", "--no-check", "-o", tmp_path / "report.html")
    assert run.returncode == 1, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and "report.html: File too large" in run.stderr, run.stderr
    assert list(tmp_path.iterdir()) == []


#: Root writes into any folder whatever its mode: the CLI runs without the two capabilities that let it.
WITHOUT_OVERRIDE = ["--bounding-set=-dac_override,-dac_read_search", "--inh-caps=-dac_override,-dac_read_search"]


def hdcad_bound_by_permissions(*args, cwd=None):
    """The CLI bound by the folders' modes: as itself, or under root without CAP_DAC_OVERRIDE (setpriv)."""
    prefix = []
    if os.geteuid() == 0:
        setpriv = shutil.which("setpriv")
        assert setpriv, "setpriv (util-linux) is needed to take root's permission override away"
        prefix = [setpriv, *WITHOUT_OVERRIDE]
    return subprocess.run([*prefix, sys.executable, "-m", "hdcad.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd)  # fmt: skip


@pytest.mark.parametrize("command", ["build", "report", "sweep"])
def test_a_read_only_output_folder_is_one_line_and_leaves_nothing(tmp_path, command):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(SWEEP.format(base=ROOT / "templates" / "xb60-initial.toml"))
    folder = tmp_path / "read-only"
    folder.mkdir()
    args = {"build": ("build", FEASIBLE, "-o", folder / "cad", "--format", "step"),
            "report": ("report", FEASIBLE, "--no-solids", "--no-check", "-o", folder / "report.html"),
            "sweep": ("sweep", sweep, "-o", folder / "out", "--workers", "1")}[command]  # fmt: skip
    folder.chmod(0o555)
    try:
        run = hdcad_bound_by_permissions(*args)
    finally:
        folder.chmod(0o755)
    assert run.returncode == 1, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and run.stderr.startswith("hdcad: error:"), run.stderr
    assert str(folder) in run.stderr and "Permission denied" in run.stderr, run.stderr
    assert list(folder.iterdir()) == []


def test_a_cad_kernel_failure_is_one_line_exit_1_and_writes_nothing(tmp_path, monkeypatch, capsys):
    from hdcad.cad import parts

    def fails(*args, **kwargs):
        raise ValueError("BRep_API: command not done")

    monkeypatch.setattr(parts, "_extrude", fails)
    assert main(["build", str(FEASIBLE), "-o", str(tmp_path / "cad")]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "CAD kernel could not build" in err and "command not done" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args", [("--smooth",), ("--cup",)])
def test_a_gmsh_failure_is_one_line_exit_1_and_writes_nothing(tmp_path, monkeypatch, capsys, args):
    import gmsh

    def fails(*a, **k):
        raise Exception("Invalid boundary mesh (overlapping facets) on surface 1")

    monkeypatch.setattr(gmsh.model.mesh, "generate", fails)
    assert main(["fem", str(FEASIBLE), *args, "-o", str(tmp_path / "fem")]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "gmsh could not mesh" in err and "overlapping facets" in err
    assert list(tmp_path.iterdir()) == []


SWEEP = """
[sweep]
name = "changing"
base = "{base}"
weights = [[1.0, 1.5], [1.0, 1.0], [1.0, 0.5]]
seeds = [3]
population = 24
generations = 4
local_starts = 1
[sweep.tolerances.none]

[[sweep.sizes]]
name = "xb60"
"""


def test_a_design_file_changed_while_a_sweep_runs(tmp_path):
    """Every point of a running sweep is of the design file as it was read when the sweep began, whenever the
    file changes; the rerun sees the change and computes every point again, of the new file."""
    base = tmp_path / "base.toml"
    text = (ROOT / "templates" / "xb60-initial.toml").read_text()
    base.write_text(text)
    spec = tmp_path / "sweep.toml"
    spec.write_text(SWEEP.format(base=base))
    run = subprocess.Popen([sys.executable, "-m", "hdcad.cli", "sweep", spec, "-o", tmp_path / "out", "--workers", "1",
                            "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    points = tmp_path / "out" / "points"
    deadline = time.time() + 600
    while not (points.exists() and any(points.glob("*.json"))):
        assert time.time() < deadline and run.poll() is None, run.stderr and run.stderr.read()
        time.sleep(0.1)
    done_when_changed = len(list(points.glob("*.json")))
    # a thicker rim: every point's optimum and w0 would change with it
    changed = text.replace("rim_thickness = 0.3", "rim_thickness = 0.35")
    assert changed != text
    base.write_text(changed)
    out, err = run.communicate(timeout=600)
    assert run.returncode == 0, err
    assert done_when_changed < 3  # the change landed while points were still to run
    first = json.loads(out)
    assert first["computed"] == 3
    old = {p.name: json.loads(p.read_text()) for p in points.glob("*.json")}
    assert len(old) == 3 and {r["rim_thickness"] for r in old.values()} == {0.3}
    again = subprocess.run([sys.executable, "-m", "hdcad.cli", "sweep", spec, "-o", tmp_path / "out", "--workers", "1",
                            "--json"], capture_output=True, text=True)  # fmt: skip
    assert again.returncode == 0, again.stderr
    second = json.loads(again.stdout)
    assert second["skipped"] == 0 and second["computed"] == 3
    new = [json.loads(p.read_text()) for p in points.glob("*.json") if p.name not in old]
    assert len(new) == 3 and {r["rim_thickness"] for r in new} == {0.35}
    assert {r["w0_mm"] for r in new}.isdisjoint({r["w0_mm"] for r in old.values()})
