import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

TESTS = Path(__file__).parent
ROOT = TESTS.parent
sys.path.insert(0, str(TESTS))

from hdcad.model import Gear  # noqa: E402

XB60 = Gear(z1=150, z2=152, module=0.4, alpha_deg=20.0, bore_diameter=60.0, rim_thickness=0.3, bearing_thickness=1.5)
SEED_INITIAL = np.array([3.225, 3.275, 1.8, 1.8, 1.0625, 0.2875])
SEED_OPTIMUM = np.array([3.785, 3.705, 1.725, 1.725, 0.89, 0.6725])

#: Designs that exercise every kind of real outline (MODEL.md 2).
OUTLINE_CASES = {
    "seed-initial (fused FS root)": (XB60, SEED_INITIAL),
    "seed-optimum (pointed CS tooth, fused FS root)": (XB60, SEED_OPTIMUM),
    "open outlines, apart": (XB60, np.array([2.4272, 2.44, 2.2, 1.6597, 0.9858, 0.799])),
    "pointed FS tooth": (XB60, np.array([1.0, 1.6, 2.2, 1.8, 1.0, 0.4])),
    "fused CS root": (XB60, np.array([3.0, 1.5, 1.6, 2.2, 1.0, 0.4])),
    "deep interference": (XB60, np.array([3.5, 3.0, 1.8, 1.8, 1.2, 0.2])),
    "FS flank starting at the base circle": (
        Gear(z1=100, z2=102, module=0.5, alpha_deg=20.0, bore_diameter=46.0, rim_thickness=0.3, bearing_thickness=1.5),
        np.array([0.0, 0.0, 1.6, 1.6, 1.0, 0.5]),
    ),
}


def planar(design):
    """The design judged in its design section alone, the planar model (MODEL.md 2-9): no coning, the seed's
    section objective."""
    from dataclasses import replace

    from hdcad.model.design import Coning

    return replace(design, coning=Coning(), criteria=replace(design.criteria, objective="section"))


def tool(name: str) -> str:
    """The path of a command a test needs. Missing: a failure where CI is set (CI installs every tool), a skip elsewhere."""
    path = shutil.which(name)
    if path is None:
        message = f"{name} is not installed (make test installs it)"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return path


def package(name: str):
    """A Python package a test module needs, imported. Missing: a failure where CI is set (make test installs
    every package; pytest.importorskip would skip silently), a skip elsewhere."""
    import importlib

    try:
        return importlib.import_module(name)
    except ImportError as err:
        message = f"{name} cannot be imported ({err}; make test installs it)"
        if os.environ.get("CI"):
            pytest.fail(message, pytrace=False)
        pytest.skip(message, allow_module_level=True)


@pytest.fixture(scope="session")
def ccx():
    return tool("ccx")


@pytest.fixture(scope="session")
def freecadcmd():
    return tool("freecadcmd")


@pytest.fixture(scope="session")
def chromium():
    return tool("chromium")


@pytest.fixture
def xb60():
    return XB60


@pytest.fixture
def templates():
    return ROOT / "templates"


#: The modules that take minutes, slowest first. make test runs the modules on two workers (pytest-xdist,
#: a module to a worker), taking them in collection order: the long ones first, so that both end together.
SLOWEST_MODULES = ["test_sweep", "test_cli", "test_report", "test_freecad", "test_fem_cup", "test_reference",
                   "test_face", "test_cad", "test_check", "test_strength", "test_angular", "test_face_solids",
                   "test_faults", "test_optimizer"]  # fmt: skip


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(SLOWEST_MODULES)}
    items.sort(key=lambda item: rank.get(item.path.stem, len(rank)))  # stable: a module's own order stays


def shared_folder(tmp_path_factory, name: str, make) -> Path:
    """A folder that make(folder) fills once per test session, whichever of the xdist workers asks first (the
    others wait on its lock): an expensive result two modules need is computed once."""
    import fcntl

    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # the session's folder, above each worker's own
    folder, done = base / name, base / f"{name}.done"
    with open(base / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir()
            make(folder)
            done.touch()
    return folder


@pytest.fixture(scope="session")
def torque_run(tmp_path_factory):
    """One loaded solve (hdcad fem --torque, coarse) of a feasible XB60 design through the command line:
    the design, the JSON line, the summary's "torque" entry, and the output folder (with summary.json)."""
    import json
    import subprocess

    tool("ccx")
    from hdcad.model import Mesh, load_design
    from hdcad.model.design import write_design

    def solve(tmp):
        design = load_design(ROOT / "templates" / "xb60-initial.toml").with_mesh(
            Mesh(2.4272, 2.44, 2.2, 1.6597, 0.9858, 0.799))  # fmt: skip
        write_design(design, tmp / "feasible.toml")
        out = subprocess.run([sys.executable, "-m", "hdcad.cli", "fem", str(tmp / "feasible.toml"), "--torque",
                              str(TORQUE_NM), "--mesh-size", "0.2", "--json", "-o", str(tmp / "fem")],
                             capture_output=True, text=True)  # fmt: skip
        assert out.returncode == 0, out.stderr
        (tmp / "line.json").write_text(out.stdout)

    tmp = shared_folder(tmp_path_factory, "torque", solve)
    summary = json.loads((tmp / "fem" / "summary.json").read_text())
    return load_design(tmp / "feasible.toml"), json.loads((tmp / "line.json").read_text()), summary["torque"], tmp / "fem"


@pytest.fixture(scope="session")
def template_optimum(tmp_path_factory) -> Path:
    """The template's optimum as `hdcad optimize` writes it by default (make run's exports/xb60/optimum.toml),
    searched once per test session: the design file."""

    def search(folder):
        from hdcad.model import load_design
        from hdcad.model.design import write_design
        from hdcad.model.optimize import optimize

        template = load_design(ROOT / "templates" / "xb60-initial.toml")
        write_design(template.with_mesh(optimize(template, progress=False).mesh), folder / "xb60-optimum.toml")

    return shared_folder(tmp_path_factory, "template-optimum", search) / "xb60-optimum.toml"


#: Output torque of the coarse loaded solve (N m).
TORQUE_NM = 20.0
