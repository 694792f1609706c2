"""Layout rules: the numeric model never loads the CAD kernel, and the CLI starts without it."""

import os
import subprocess
import sys

import pytest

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
    from conftest import tool

    tracked = subprocess.run([tool("git"), "ls-files"], capture_output=True, text=True, cwd=ROOT).stdout.split()
    if not tracked:  # not a checkout (e.g. an sdist): nothing to check, which CI (a clone) never is
        if os.environ.get("CI"):
            pytest.fail("git ls-files lists nothing: CI runs on a clone")
        pytest.skip("not a git checkout")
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


def test_a_missing_package_fails_under_ci_and_skips_elsewhere(tmp_path):
    """conftest.package: where CI is set, a test module whose package cannot be imported fails the run."""
    (tmp_path / "test_needs.py").write_text("from conftest import package\npackage('no_such_package_hdcad')\n"
                                            "def test_it():\n    pass\n")
    results = {}
    for ci in ("1", ""):
        env = {k: v for k, v in os.environ.items() if k != "CI"} | ({"CI": ci} if ci else {})
        run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tmp_path),
                              "--rootdir", str(tmp_path), "-c", os.devnull, "--confcutdir", str(tmp_path)],
                             capture_output=True, text=True, cwd=ROOT / "tests", env=env | {"PYTHONPATH": str(ROOT / "tests")})  # fmt: skip
        results[ci] = run
    assert results["1"].returncode != 0 and "no_such_package_hdcad" in results["1"].stdout
    assert results[""].returncode in (0, 5) and "1 skipped" in results[""].stdout  # 5: the module skipped whole
