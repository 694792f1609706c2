"""hdcad's FreeCAD workbench: installed into a FreeCAD Mod folder by ``hdcad freecad install``.

The Mod folder is small: its Init.py and InitGui.py put this package's ``mod``
folder (the ``hdcad_freecad`` package, which FreeCAD's Python imports) on
FreeCAD's path and name the interpreter of hdcad's own environment, which the
workbench starts as its build service (:mod:`hdcad.freecad.service`). FreeCAD
never imports hdcad itself, so its OpenCascade and hdcad's do not meet in one
process.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

#: The folder FreeCAD's Python imports hdcad_freecad from.
MOD_PATH = Path(__file__).resolve().parent / "mod"
#: The name of the workbench's folder inside a Mod folder.
FOLDER = "hdcad"
#: The first line of every file install writes: uninstall removes only a folder that carries it.
MARK = "# hdcad FreeCAD workbench: written by `hdcad freecad install`, removed by `hdcad freecad uninstall`"

_INIT = '''{mark}
# hdcad: {package}
# hdcad's interpreter: {python}
import sys

if {path!r} not in sys.path:
    sys.path.append({path!r})
import hdcad_freecad

hdcad_freecad.configure({python!r})
'''

_INIT_GUI = '''{mark}
import FreeCADGui


class HdcadWorkbench(FreeCADGui.Workbench):
    """Harmonic drives: parametric flexspline, circular spline and wave-generator cam."""

    MenuText = "hdcad"
    ToolTip = "Harmonic drives (strain wave gears): meshing optimization and parametric solids"
    Icon = {icon!r}

    def Initialize(self):
        import hdcad_freecad.gui

        hdcad_freecad.gui.initialize(self)

    def GetClassName(self):
        return "Gui::PythonWorkbench"


FreeCADGui.addWorkbench(HdcadWorkbench())
'''


class InstallError(ValueError):
    """A Mod folder that cannot be used: one line naming it."""


def default_mod_dir(freecadcmd: str | None = None) -> Path:
    """The user's FreeCAD Mod folder, as FreeCAD itself names it (its user data folder + Mod)."""
    command = freecadcmd or shutil.which("freecadcmd") or shutil.which("FreeCADCmd")
    if command is None:
        raise RuntimeError("freecadcmd: not found; give the Mod folder with --mod-dir")
    code = "import FreeCAD; print('HDCAD_USER_DATA=' + FreeCAD.getUserAppDataDir())"
    out = subprocess.run([command, "-c", code], capture_output=True, text=True, timeout=120)
    for line in out.stdout.splitlines():
        if line.startswith("HDCAD_USER_DATA="):
            return Path(line.split("=", 1)[1]) / "Mod"
    raise RuntimeError(f"freecadcmd: did not name its user data folder ({out.stderr.strip()[-200:]})")


def install(mod_dir: Path | None = None, python: str | None = None) -> Path:
    """Write the workbench's Mod folder into mod_dir (default: the user's); returns the folder written.

    python: the interpreter of hdcad's environment (default: the one running this).
    """
    mod_dir = Path(mod_dir) if mod_dir is not None else default_mod_dir()
    if mod_dir.exists() and not mod_dir.is_dir():
        raise InstallError(f"--mod-dir = {mod_dir}: is a file")
    target = mod_dir / FOLDER
    if target.exists() and not _ours(target):
        raise InstallError(f"--mod-dir = {mod_dir}: holds a folder {FOLDER}/ that hdcad did not write")
    python = python or sys.executable
    icon = str(MOD_PATH / "hdcad_freecad" / "icons" / "hdcad.svg")
    files = {
        "Init.py": _INIT.format(mark=MARK, package=Path(__file__).resolve().parent.parent, python=python,
                                path=str(MOD_PATH)),
        "InitGui.py": _INIT_GUI.format(mark=MARK, icon=icon),
    }  # fmt: skip
    # written beside the target and moved in whole: a failure leaves the Mod folder as it was
    mod_dir.mkdir(parents=True, exist_ok=True)
    staging = mod_dir / f".{FOLDER}.installing"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir()
    try:
        for name, text in files.items():
            (staging / name).write_text(text)
        if target.exists():
            shutil.rmtree(target)
        staging.rename(target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return target


def _ours(folder: Path) -> bool:
    init = folder / "Init.py"
    return init.is_file() and init.read_text().startswith(MARK)


def uninstall(mod_dir: Path | None = None) -> Path | None:
    """Remove the workbench's folder from mod_dir (default: the user's); returns it, or None if absent."""
    mod_dir = Path(mod_dir) if mod_dir is not None else default_mod_dir()
    target = mod_dir / FOLDER
    if not target.exists():
        return None
    if not _ours(target):
        raise InstallError(f"--mod-dir = {mod_dir}: its {FOLDER}/ folder was not written by hdcad; left as it is")
    shutil.rmtree(target)
    return target
