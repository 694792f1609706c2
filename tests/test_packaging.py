"""The wheel: built, installed (not editable) into a fresh environment, and run from another folder."""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest
from conftest import ROOT


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A virtual environment holding the built wheel; its dependencies are this environment's (on a .pth path)."""
    tmp = tmp_path_factory.mktemp("wheel")
    # built from a copy, so that the build leaves nothing in the checkout
    source = tmp / "source"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(".venv", ".git", "exports", "build", "__pycache__"))
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp / "dist"), str(source)],
                           capture_output=True, text=True)  # fmt: skip
    assert build.returncode == 0, build.stderr
    wheels = list((tmp / "dist").glob("hdcad-*.whl"))
    assert len(wheels) == 1
    env_dir = tmp / "env"
    venv.create(env_dir, with_pip=False)
    python = env_dir / "bin" / "python"
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip
    # the dependencies from this environment, as a plain path: its editable hdcad is not seen
    with open(os.path.join(site, "dependencies.pth"), "w") as f:
        f.write(sysconfig.get_paths()["purelib"] + "\n")
    install = subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q",
                              str(wheels[0])], capture_output=True, text=True)  # fmt: skip
    assert install.returncode == 0, install.stderr
    return env_dir, tmp


def test_the_wheel_ships_the_model_and_the_report_template(installed):
    env_dir, _ = installed
    out = subprocess.run([str(env_dir / "bin" / "python"), "-c",
                          "import hdcad, pathlib; p = pathlib.Path(hdcad.__file__).parent; print(p);"
                          "print((p / 'MODEL.md').is_file(), (p / 'report.html.j2').is_file())"],
                         capture_output=True, text=True, cwd=env_dir)  # fmt: skip
    assert out.returncode == 0, out.stderr
    where, shipped = out.stdout.splitlines()
    assert str(env_dir) in where  # the installed package, not the checkout
    assert shipped == "True True"


def test_analyze_and_report_run_from_another_folder(installed):
    env_dir, tmp = installed
    work = tmp / "elsewhere"
    work.mkdir()
    hdcad = env_dir / "bin" / "hdcad"
    design = ROOT / "tests" / "benchmarks" / "xb60-feasible.toml"
    out = subprocess.run([str(hdcad), "analyze", str(design), "--json"], capture_output=True, text=True, cwd=work)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["feasible"] is True
    page = work / "review.html"
    out = subprocess.run([str(hdcad), "report", str(design), "--no-check", "--no-solids", "-o", str(page)],
                         capture_output=True, text=True, cwd=work)  # fmt: skip
    assert out.returncode == 0, out.stderr
    html = page.read_text()
    assert "Design review: xb60-feasible" in html and "hdcad/MODEL.md" in html


def test_the_wheel_ships_the_freecad_workbench(installed, tmp_path):
    """An installed hdcad's Mod folder points FreeCAD at the installed package's hdcad_freecad."""
    env_dir, _ = installed
    mod = tmp_path / "Mod"
    out = subprocess.run([str(env_dir / "bin" / "hdcad"), "freecad", "install", "--mod-dir", str(mod)],
                         capture_output=True, text=True, cwd=tmp_path)  # fmt: skip
    assert out.returncode == 0, out.stderr
    init = (mod / "hdcad" / "Init.py").read_text()
    path = next(line.split("'")[1] for line in init.splitlines() if line.startswith("if '"))
    assert path.startswith(str(env_dir))
    names = {p.name for p in (Path(path) / "hdcad_freecad").iterdir()}
    assert {"__init__.py", "client.py", "drive.py", "gui.py", "icons"} <= names
    assert (Path(path) / "hdcad_freecad" / "icons" / "hdcad.svg").is_file()
