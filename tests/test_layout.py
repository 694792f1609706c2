"""Layout rules: the numeric model never loads the CAD kernel, and the CLI starts without it."""

import subprocess
import sys

from conftest import ROOT


def fresh(code):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)


def test_model_imports_without_cad_kernel():
    code = (
        "import sys, hdcad.model, hdcad.model.optimize, hdcad.model.analysis, hdcad.cli, hdcad.plots\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('OCP', 'build123d', 'cadquery')]\n"
        "print(bad)\n"
        "assert not bad, bad\n"
    )
    out = fresh(code)
    assert out.returncode == 0, out.stderr + out.stdout


def test_top_level_holds_exactly_the_project_files():
    tracked = subprocess.run(["git", "ls-files"], capture_output=True, text=True, cwd=ROOT).stdout.split()
    if not tracked:  # not a checkout (e.g. an sdist): nothing to check
        return
    top = {path.split("/")[0] for path in tracked}
    assert top <= {"pyproject.toml", "hdcad", "templates", "tests", "exports", "README.md", "Makefile", ".ci"}
    assert {"pyproject.toml", "hdcad", "templates", "tests", "exports", "README.md"} <= top


def test_the_kernels_stay_private_to_the_model():
    """Only hdcad/model imports the compiled kernels; everyone else goes through the model's public calls."""
    offenders = []
    for path in (ROOT / "hdcad").rglob("*.py"):
        if path.parent.name == "model" and path.parent.parent.name == "hdcad":
            continue
        text = path.read_text()
        if "_kernels" in text:
            offenders.append(str(path.relative_to(ROOT)))
    assert offenders == []


def test_drive_imports_without_cad_kernel():
    out = fresh("import sys, hdcad\nd = hdcad.Drive.from_file('templates/xb60-initial.toml')\n"
                "assert not [m for m in sys.modules if m.split('.')[0] in ('OCP', 'build123d', 'cadquery')]")
    assert out.returncode == 0, out.stderr
