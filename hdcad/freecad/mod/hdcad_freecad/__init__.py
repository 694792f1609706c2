"""hdcad in FreeCAD: parametric harmonic drives whose solids hdcad builds.

After ``hdcad freecad install`` FreeCAD's Python has this package::

    import FreeCAD, hdcad_freecad
    doc = FreeCAD.newDocument()
    drive = hdcad_freecad.make_drive(doc, "exports/xb60/optimum.toml")
    drive.z1, drive.module, drive.x1          # the design file's keys
    flexspline, circular_spline, cam = drive.Group
    drive.module = 0.5; doc.recompute()        # hdcad rebuilds the solids

This package imports FreeCAD's modules only; hdcad itself runs in its own
environment as a service (hdcad_freecad.client), started on first use.
"""

import os

from .client import Service, ServiceError

ICONS = os.path.join(os.path.dirname(__file__), "icons")
ICON = os.path.join(ICONS, "hdcad.svg")  # the workbench's and the drive's; each command has its own

_service = None
_python = None


def configure(python):
    """Name the interpreter of hdcad's environment (the Mod folder's Init.py does)."""
    global _python, _service
    if python != _python and _service is not None:
        _service.stop()
        _service = None
    _python = python


def service():
    """The running service (started on first use)."""
    global _service
    if _service is None:
        if _python is None:
            raise ServiceError("hdcad_freecad: no hdcad interpreter configured; run `hdcad freecad install`")
        _service = Service(_python)
    return _service


def make_drive(doc, path, name=None, recompute=True):
    """A harmonic-drive object made from a design file, with its three parts in its Group.

    The properties are the file's keys, grouped by section (hdcad_freecad.drive
    names the few that two sections share). With recompute (the default) the
    solids are built before it returns; a design hdcad cannot build gives an
    object in error ("Invalid" in obj.State) whose obj.getStatusString() is
    hdcad's one-line message. A file hdcad cannot read raises ServiceError.
    """
    from .drive import make_drive as make

    return make(doc, path, name, recompute)


def import_design(obj, path):
    """Set a drive object's properties from a design file (recompute to rebuild)."""
    from .drive import import_design as load

    load(obj, path)


def export_design(obj, path):
    """Write a drive object's properties as a design file (validated by hdcad, written whole)."""
    from .drive import export_design as write

    return write(obj, path)


__all__ = ["ICON", "ICONS", "ServiceError", "configure", "export_design", "import_design", "make_drive", "service"]
