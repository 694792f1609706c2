"""Run by freecadcmd from tests/test_freecad.py: the drive object made, changed, broken, exported, saved, reopened.

Reads its settings from the JSON in HDCAD_FREECAD_TEST and writes what it saw as JSON to the file named there;
the test compares it with hdcad's own numbers.
"""

import json
import math
import os
import time

import FreeCAD as App

import hdcad_freecad

settings = json.loads(os.environ["HDCAD_FREECAD_TEST"])
seen = {}


def plain(value):
    return [plain(v) for v in value] if isinstance(value, (list, tuple)) else value


def parts(drive):
    out = {}
    for child in drive.Group:
        shape = child.Shape
        on_face = [math.hypot(v.X, v.Y) for v in shape.Vertexes if abs(v.Z) < 1e-9]
        out[child.part] = {
            "label": child.Label, "type": child.TypeId, "valid": shape.isValid(), "solids": len(shape.Solids),
            "volume": shape.Volume, "color": plain(child.color)[:3], "state": plain(child.State),
            "r_min": min(on_face), "r_max": max(on_face), "height": shape.BoundBox.ZLength,
        }
    return out


def snapshot(drive):
    return {
        "state": plain(drive.State), "status": drive.getStatusString(), "build_seconds": drive.build_seconds,
        "ra1": drive.ra1, "ra2": drive.ra2, "parts": parts(drive),
        "results": {key: getattr(drive, key) for key in ("ra1", "rf1", "ra2", "rf2", "a", "b", "w0")},
        "properties": {name: [drive.getGroupOfProperty(name), plain(getattr(drive, name))]
                       for name in drive.property_keys},
    }


try:
    doc = App.newDocument("drive")
    start = time.perf_counter()
    drive = hdcad_freecad.make_drive(doc, settings["design"])
    seen["first_seconds"] = time.perf_counter() - start
    seen["type"] = [drive.TypeId, drive.Proxy.Type, [c.Proxy.Type for c in drive.Group]]
    seen["keys"] = dict(drive.property_keys)
    seen["tooltips"] = {name: drive.getDocumentationOfProperty(name) for name in drive.property_keys}
    seen["made"] = snapshot(drive)
    seen["compound_volume"] = drive.Shape.Volume

    doc.recompute()  # nothing changed: nothing rebuilt
    seen["unchanged"] = snapshot(drive)

    # a criterion changed: the drive recomputes, the solids stay the very same shapes
    hashes = [c.Shape.hashCode() for c in drive.Group]
    drive.J0_um = drive.J0_um + 0.5
    doc.recompute()
    seen["same_solids"] = {"state": plain(drive.State), "kept": [c.Shape.hashCode() for c in drive.Group] == hashes,
                           "build_seconds": drive.build_seconds}  # fmt: skip
    drive.J0_um = drive.J0_um - 0.5
    doc.recompute()

    for name, value in settings["change"].items():
        setattr(drive, name, value)
    start = time.perf_counter()
    doc.recompute()
    seen["rebuild_seconds"] = time.perf_counter() - start
    seen["changed"] = snapshot(drive)
    seen["changed_rebuilt"] = [c.Shape.hashCode() for c in drive.Group] != hashes

    for label, (name, value) in settings["impossible"].items():
        good = getattr(drive, name)
        setattr(drive, name, value)
        doc.recompute()
        seen[label] = snapshot(drive)
        setattr(drive, name, good)
    doc.recompute()
    seen["recovered"] = snapshot(drive)

    # the service killed: the next recompute starts another
    import signal

    killed = hdcad_freecad.service()._process.pid
    os.kill(killed, signal.SIGKILL)
    drive.x1 = drive.x1 + 1e-4
    doc.recompute()
    seen["after_kill"] = {**snapshot(drive), "killed": killed, "pid": hdcad_freecad.service()._process.pid}
    drive.x1 = drive.x1 - 1e-4
    doc.recompute()

    drive.face_width = settings["face_width"]  # a [cad] size set: the cam width follows it
    doc.recompute()
    seen["face_width"] = snapshot(drive)
    seen["exported"] = hdcad_freecad.export_design(drive, settings["exported"])
    again = hdcad_freecad.make_drive(doc, settings["exported"], name="Imported")
    seen["imported"] = snapshot(again)

    doc.saveAs(settings["fcstd"])
    name = drive.Name
    App.closeDocument(doc.Name)
    doc = App.openDocument(settings["fcstd"])
    drive = doc.getObject(name)
    seen["reopened"] = snapshot(drive)
    seen["reopened_group"] = [c.Name for c in drive.Group]
    drive.module = settings["reopened_module"]
    doc.recompute()
    seen["reopened_rebuilt"] = snapshot(drive)
except Exception:
    import traceback

    seen["error"] = traceback.format_exc()
with open(settings["out"], "w") as handle:
    json.dump(seen, handle)
