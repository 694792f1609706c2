"""The harmonic-drive object (Part::FeaturePython) and its three parts.

Properties are the design file's keys, grouped by section as in the file. A key
that an earlier section already uses is prefixed with its section: the bounds
are ``bounds_x1`` ... ``bounds_c`` and the Monte Carlo seed ``tolerances_seed``.
A [cad] size holds the value the solids use; while it equals hdcad's default
(which follows the gear data) it keeps following it, and once edited to another
value it is written to the file as set.

A recompute sends the properties to hdcad's service, which validates them
exactly as a file, builds the parts and writes them as BREP; the parts read
them back unchanged. A value hdcad cannot use makes the recompute fail with
hdcad's one-line message; the parts keep their last valid shapes.
"""

import json
import os
import shutil
import tempfile
import time

import FreeCAD as App
import Part

from . import ICON, service

#: The sections in the order of a design file (the [cad] sizes after the meshing parameters).
SECTIONS = ("gear", "mesh", "cad", "criteria", "coning", "optimizer", "optimizer.bounds", "material", "load", "tolerances")
#: What the parts are called in the tree, by the service's part names.
PART_LABELS = {"flexspline": "Flexspline", "circular_spline": "CircularSpline", "wave_generator": "WaveGenerator"}
#: Radii and semi-axes of the built drive, mm (hdcad/MODEL.md 2 and 3): read-only results.
RESULTS = {
    "ra1": "flexspline tip radius", "rf1": "flexspline root radius", "ra2": "circular-spline tip radius",
    "rf2": "circular-spline root radius", "a": "cam major semi-axis", "b": "cam minor semi-axis",
    "w0": "radial deformation w0 = w m",
}
HIDDEN, READ_ONLY = 2, 1


def _flat(tables):
    """(section, key, value) in file order; [optimizer.bounds] as its own section."""
    for section in SECTIONS:
        if section == "optimizer.bounds":
            table = tables.get("optimizer", {}).get("bounds", {})
        else:
            table = {k: v for k, v in tables.get(section, {}).items() if not isinstance(v, dict)}
        for key, value in table.items():
            yield section, key, value


def property_names(tables):
    """{property name: "section.key"}: a key taken by an earlier section gets its section's last word."""
    names = {}
    for section, key, _ in _flat(tables):
        name = key if key not in names and key not in RESULTS else f"{section.split('.')[-1]}_{key}"
        names[name] = f"{section}.{key}"
    return names


def _kind(value, choices):
    if isinstance(value, bool):
        return "App::PropertyBool"
    if isinstance(value, int):
        return "App::PropertyInteger"
    if isinstance(value, float):
        return "App::PropertyFloat"
    if isinstance(value, list):
        return "App::PropertyFloatList"
    return "App::PropertyEnumeration" if choices else "App::PropertyString"


def _set(obj, name, value):
    setattr(obj, name, [float(v) for v in value] if isinstance(value, list) else value)


class _Stateless:
    """A proxy with nothing to save: everything is in the object's properties."""

    def __getstate__(self):
        return None

    def __setstate__(self, state):
        return None

    dumps, loads = __getstate__, __setstate__  # FreeCAD 0.21 and later


class _ViewProvider(_Stateless):
    def __init__(self, vobj):
        vobj.Proxy = self

    def attach(self, vobj):
        self.Object = vobj.Object

    def getIcon(self):
        return ICON


class HarmonicDrive(_Stateless):
    """The drive object's proxy: holds no state of its own, everything is in the properties."""

    Type = "hdcad::HarmonicDrive"

    def __init__(self, obj):
        obj.Proxy = self
        obj.addProperty("App::PropertyString", "design_name", "hdcad", "the design's name (reports, file names)")
        obj.addProperty("App::PropertyFile", "source_file", "hdcad", "the design file it was made from")
        obj.addProperty("App::PropertyLinkList", "Group", "hdcad", "the three parts")
        obj.addProperty("App::PropertyMap", "property_keys", "hdcad", "property -> section.key of the file")
        obj.addProperty("App::PropertyMap", "cad_defaults", "hdcad", "hdcad's default of each [cad] size")
        obj.addProperty("App::PropertyString", "other_tables", "hdcad", "sections kept as they are (JSON)")
        obj.addProperty("App::PropertyString", "solids_key", "hdcad", "the service's key of the parts' solids")
        obj.addProperty("App::PropertyFloat", "build_seconds", "results", "time of the last rebuild, s")
        for name, what in RESULTS.items():
            obj.addProperty("App::PropertyFloat", name, "results", f"{what}, mm (hdcad/MODEL.md)")
        for name in ("property_keys", "cad_defaults", "other_tables", "solids_key"):
            obj.setEditorMode(name, HIDDEN)
        for name in ("source_file", "build_seconds", *RESULTS):
            obj.setEditorMode(name, READ_ONLY)

    def set_tables(self, obj, described):
        """Create or update the properties from a service reply (tables, cad defaults, choices)."""
        tables, choices, notes = described["tables"], described.get("choices", {}), described.get("notes", {})
        keys = dict(obj.property_keys)
        for name, where in property_names(tables).items():
            section, key = where.rsplit(".", 1)
            value = _value(tables, section, key)
            if name not in obj.PropertiesList:
                kind = _kind(value, choices.get(where))
                note = f": {notes[where]}" if where in notes else ""
                obj.addProperty(kind, name, section, f"{where}{note} (hdcad/MODEL.md)")
                if kind == "App::PropertyEnumeration":
                    setattr(obj, name, list(choices[where]))
            keys[name] = where
            _set(obj, name, value)
        obj.property_keys = keys
        obj.cad_defaults = {k: json.dumps(v) for k, v in described["cad_defaults"].items()}
        known = set(SECTIONS) | {"optimizer"}
        obj.other_tables = json.dumps({k: v for k, v in tables.items() if k not in known})
        obj.design_name = described.get("name") or obj.design_name

    def execute(self, obj):
        folder = tempfile.mkdtemp(prefix="hdcad-freecad-")
        try:
            start = time.perf_counter()
            reply = service().request("build", tables=tables_of(obj), name=obj.design_name or obj.Name,
                                      folder=folder, solids=obj.solids_key)  # fmt: skip
            shapes = {name: _read(part["file"]) for name, part in reply["parts"].items()}
        finally:
            shutil.rmtree(folder, ignore_errors=True)
        # everything read: now the properties and the parts change together
        cad = reply["tables"]["cad"]
        for name, where in dict(obj.property_keys).items():
            section, key = where.rsplit(".", 1)
            if section == "cad" and key in cad and getattr(obj, name) != cad[key]:
                _set(obj, name, cad[key])
        obj.cad_defaults = {k: json.dumps(v) for k, v in reply["cad_defaults"].items()}
        for name, value in reply["geometry"].items():
            if name in RESULTS:
                setattr(obj, name, value)
        children = {child.part: child for child in obj.Group if hasattr(child, "part")}
        for name, shape in shapes.items():
            child = children.get(name)
            if child is None:
                continue
            child.Shape = shape
            child.volume_mm3 = shape.Volume
            color = reply["parts"][name]["color"]
            if color is not None:
                child.color = tuple(color)
                if App.GuiUp and child.ViewObject is not None:
                    child.ViewObject.ShapeColor = tuple(color)
            child.purgeTouched()  # the parts are this object's output, not inputs of it
        if shapes:  # no shapes: the parts are these solids already (a change elsewhere in the design)
            obj.Shape = Part.makeCompound([shapes[name] for name in PART_LABELS if name in shapes])
        obj.solids_key = reply["solids"]
        obj.build_seconds = time.perf_counter() - start

    def onDocumentRestored(self, obj):
        obj.Proxy = self
        _view(obj, ViewProviderDrive)  # a document saved without the GUI gets its tree in the GUI


class DrivePart(_Stateless):
    """A part of the drive: its shape is written by the drive's recompute."""

    Type = "hdcad::Part"

    def __init__(self, obj, part):
        obj.Proxy = self
        obj.addProperty("App::PropertyString", "part", "hdcad", "which part of the drive")
        obj.addProperty("App::PropertyFloat", "volume_mm3", "hdcad", "volume of the solid, mm^3")
        obj.addProperty("App::PropertyColor", "color", "hdcad", "hdcad's colour of the part")
        obj.part = part
        for name in ("part", "volume_mm3"):
            obj.setEditorMode(name, READ_ONLY)

    def execute(self, obj):
        pass  # the drive object writes the shape

    def onDocumentRestored(self, obj):
        obj.Proxy = self
        _view(obj, ViewProviderPart)


class ViewProviderDrive(_ViewProvider):
    def claimChildren(self):
        return list(self.Object.Group)

    def onDelete(self, vobj, subelements):
        for child in vobj.Object.Group:  # the parts go with the drive
            child.Document.removeObject(child.Name)
        return True


class ViewProviderPart(_ViewProvider):
    def updateData(self, obj, prop):
        if prop == "color" and obj.ViewObject is not None:
            obj.ViewObject.ShapeColor = obj.color[:3]


def _view(obj, kind):
    """Give obj its view provider when the GUI is up and it has none of hdcad's."""
    if App.GuiUp and obj.ViewObject is not None and not isinstance(getattr(obj.ViewObject, "Proxy", None), kind):
        kind(obj.ViewObject)


def _value(tables, section, key):
    if section == "optimizer.bounds":
        return tables["optimizer"]["bounds"][key]
    return tables[section][key]


def _read(path):
    shape = Part.Shape()
    shape.importBrep(path)
    solids = shape.Solids
    return solids[0] if len(solids) == 1 else shape


def tables_of(obj):
    """The design file's tables from a drive object's properties (the [cad] sizes as hdcad_freecad.drive says)."""
    tables = json.loads(obj.other_tables or "{}")
    defaults = dict(obj.cad_defaults)
    for name, where in dict(obj.property_keys).items():
        section, key = where.rsplit(".", 1)
        value = getattr(obj, name)
        if isinstance(value, (list, tuple)):
            value = [float(v) for v in value]
        if section == "cad" and key in defaults and json.dumps(value) == defaults[key]:
            continue  # follows the default
        if section == "optimizer.bounds":
            tables.setdefault("optimizer", {}).setdefault("bounds", {})[key] = value
        else:
            tables.setdefault(section, {})[key] = value
    return tables


def make_drive(doc, path, name=None, recompute=True):
    path = os.path.abspath(str(path))
    described = service().request("load", path=path)
    obj = doc.addObject("Part::FeaturePython", name or "HarmonicDrive")
    HarmonicDrive(obj)
    obj.Label = described["name"]
    obj.source_file = path
    obj.Proxy.set_tables(obj, described)
    children = []
    for part, label in PART_LABELS.items():
        child = doc.addObject("Part::FeaturePython", label)
        DrivePart(child, part)
        child.Label = f"{described['name']} {label}"
        children.append(child)
        _view(child, ViewProviderPart)
    obj.Group = children
    _view(obj, ViewProviderDrive)
    if App.GuiUp:
        obj.ViewObject.Visibility = False  # the parts show the drive; its compound is for export
    if recompute:
        doc.recompute()
    return obj


def import_design(obj, path):
    path = os.path.abspath(str(path))
    described = service().request("load", path=path)
    obj.Proxy.set_tables(obj, described)
    obj.source_file = path
    obj.touch()


def export_design(obj, path):
    reply = service().request("write", tables=tables_of(obj), name=obj.design_name, path=os.path.abspath(str(path)))
    return reply["path"]
