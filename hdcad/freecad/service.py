"""The service the FreeCAD workbench talks to: hdcad's own process, started once per FreeCAD session.

FreeCAD's Python loads FreeCAD's OpenCascade; importing build123d there would load a
second one beside it. So the workbench never imports hdcad: it starts this module
with hdcad's interpreter (``python -m hdcad.freecad.service``) and sends it requests,
one JSON object per line on stdin, each answered by one JSON object per line on
stdout. The imports are paid once; a rebuild then costs the build itself.

The solids travel as OpenCascade BREP files (text, format version 1, which
FreeCAD 0.20's OpenCascade reads): the very shapes ``hdcad build`` makes,
written without re-approximation, so the volumes agree to rounding.

Requests (``op`` and its arguments; ``tables`` are the design file's sections;
a drive's description carries its tables, the [cad] defaults, the words some
keys take, each key's note and the drive's radii):

- ``templates``: the folder of hdcad's design templates, for a file dialog.
- ``load`` path: the file's tables, every [cad] size resolved, and the defaults.
- ``build`` tables, name, folder, solids: the three parts written as BREP into the folder, with
  their colours and the key of these solids; none when ``solids`` is that key already.
- ``write`` tables, name, path: the design file, written whole.
- ``analyze``, ``check``: the commands' text summaries.
- ``optimize`` tables, name: the optimum's tables; ``{"progress": [generation, total]}``
  lines come first.
- ``report`` tables, name, path: the design review report.

A reply is ``{"ok": true, ...}`` or ``{"ok": false, "error": one line, "kind":
"design" | "failure"}``: "design" for a value that cannot be used (hdcad's
DesignError, the line naming the key and the value), "failure" for the rest.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import asdict, fields
from pathlib import Path

from ..drive import Drive
from ..model.design import (ALGORITHMS, CONING_LAWS, DISTRIBUTIONS, OBJECTIVES, DesignError,
                            design_from_dict, design_to_dict, load_design, tolerances_to_dict)
from ..model.sizes import CadSizes, cad_defaults
from .notes import NOTES

#: The solids of a drive, in the order the workbench shows them.
PARTS = ("flexspline", "circular_spline", "wave_generator")
#: The words some keys take, for the property panel's drop-down lists.
CHOICES = {"optimizer.algorithm": list(ALGORITHMS), "tolerances.distribution": list(DISTRIBUTIONS),
           "criteria.objective": list(OBJECTIVES), "coning.law": list(CONING_LAWS)}  # fmt: skip


def _cad_typed(values: dict) -> dict:
    """[cad] values as their declared kinds: a size written 10 in a file is the float 10.0, as the property is."""
    kinds = {f.name: {"int": int, "bool": bool}.get(str(f.type), float) for f in fields(CadSizes)}
    return {key: kinds[key](value) for key, value in values.items()}


def _tables(drive: Drive) -> dict:
    """Every section of the design as the file would hold it, with each [cad] size resolved."""
    tables = design_to_dict(drive.design)
    tables["cad"] = _cad_typed(asdict(drive.sizes))
    tables.setdefault("tolerances", tolerances_to_dict(drive.design.tolerances))
    coning = asdict(drive.design.coning)
    coning.pop("fe_profile")
    tables.setdefault("coning", coning)
    tables.setdefault("load", asdict(drive.design.load))
    return tables


def _described(drive: Drive, tables: dict | None = None) -> dict:
    """The reply's description of a drive: its tables (made here if None), the [cad] defaults and its radii."""
    geo = drive.geometry
    radii = {key: float(getattr(geo, key)) for key in ("ra1", "rf1", "ra2", "rf2", "a", "b", "w0")}
    defaults = _cad_typed(cad_defaults(drive.design, geo))
    return {"name": drive.name, "tables": tables or _tables(drive), "cad_defaults": defaults, "choices": CHOICES,
            "notes": NOTES, "geometry": radii}  # fmt: skip


def _design(request: dict):
    """The request's design, validated as a file; with `[coning] law = "fe"` its cup's coning (cached or solved)."""
    from ..fem.coning import with_fe_coning

    return with_fe_coning(design_from_dict(request["tables"], name=request.get("name") or "drive"))


def _key(request: dict) -> str:
    """What a request's result depends on: its design's tables and name."""
    return json.dumps([request["tables"], request.get("name")], sort_keys=True)


def _solids_key(tables: dict) -> str:
    """What a drive's solids depend on: its gear data, meshing parameters and [cad] sizes."""
    return json.dumps([tables["gear"], tables["mesh"], tables["cad"]], sort_keys=True)


def _drive(request: dict) -> Drive:
    drive = Drive(_design(request))
    drive.require_solids()  # also checks the [cad] sizes
    return drive


class Service:
    """The requests, with the last built parts kept: a change that leaves the solids as they are costs nothing."""

    def __init__(self, out=None):
        self.out = out or sys.stdout
        self._built = None  # (key, {part name: shape})
        # the last check's request: [its design, its Drive with its solids, its mesh check], which a report of the
        # same design takes, as it takes the parts last built where they are this design's
        self._checked = None

    def _parts(self, key: str) -> dict | None:
        """The parts last built, where their solids' key is this one."""
        return self._built[1] if self._built is not None and self._built[0] == key else None

    def send(self, message: dict) -> None:
        self.out.write(json.dumps(message) + "\n")
        self.out.flush()

    def handle(self, request: dict) -> dict:
        try:
            op = getattr(self, "op_" + str(request.get("op")), None)
            if op is None:
                raise DesignError(f"op = {request.get('op')!r}: unknown request")
            return {"ok": True, **op(request)}
        except DesignError as err:
            return {"ok": False, "kind": "design", "error": str(err)}
        except Exception as err:  # a kernel failure on valid input: one line, the service keeps running
            return {"ok": False, "kind": "failure", "error": f"{type(err).__name__}: {err}".splitlines()[0]}

    def op_load(self, request):
        from ..fem.coning import with_fe_coning

        return _described(Drive(with_fe_coning(load_design(request["path"]))))

    def op_templates(self, request):
        """The folder of hdcad's templates (a checkout's templates/), else the working folder."""
        folder = Path(__file__).resolve().parents[2] / "templates"
        return {"folder": str(folder if folder.is_dir() else Path.cwd())}

    def op_build(self, request):
        """Build and write the parts; none when the request's ``solids`` key says it holds these already."""
        import hashlib

        from ..cad.parts import CircularSpline, Flexspline, WaveGenerator

        drive = _drive(request)
        tables = _tables(drive)
        key = _solids_key(tables)
        solids = hashlib.sha256(key.encode()).hexdigest()[:16]
        described = {**_described(drive, tables), "solids": solids}
        if request.get("solids") == solids:
            return {**described, "parts": {}}
        if self._parts(key) is None:
            self._built = (key, {name: kind(drive) for name, kind in
                                 zip(PARTS, (Flexspline, CircularSpline, WaveGenerator))})  # fmt: skip
        folder = Path(request["folder"])
        parts = {}
        for name, shape in self._built[1].items():
            path = folder / f"{name}.brep"
            _write_brep(shape.wrapped, path)
            color = shape.color
            parts[name] = {"file": str(path), "color": list(tuple(color)[:3]) if color is not None else None}
        return {**described, "parts": parts}

    def op_write(self, request):
        """The design file, validated as a file only, as `hdcad optimize -o` writes one: a design whose solids
        cannot be built (the seed's initial design, its roots fused) is still a design to keep."""
        from ..model.design import write_design

        design = design_from_dict(request["tables"], name=request.get("name") or "drive")
        path = Path(request["path"])
        write_design(design, path)
        return {"path": str(path)}

    def op_analyze(self, request):
        from ..model.analysis import analyze, summary_text

        design = _design(request)
        report = analyze(design)
        return {"text": summary_text(design, report), "report": report}

    def op_check(self, request):
        from ..cad.check import check, summary_text

        drive = _drive(request)
        result = check(drive)
        self._checked = (_key(request), drive, result)
        return {"text": f"hdcad check {drive.name}\n{summary_text(result, drive)}",
                "overlapping": bool(result.overlapping)}  # fmt: skip

    def op_optimize(self, request):
        from ..model.optimum import find_optimum

        design = _design(request)
        best = find_optimum(design, progress=lambda gen, total: self.send({"progress": [gen, total]}))
        starts = design.optimizer.local_starts
        optimum = Drive(best.design)
        return {**_described(optimum), "text": "\n".join(best.lines(starts))}

    def op_report(self, request):
        from ..model.design import write_text_atomic
        from ..report import build_pages

        if self._checked is not None and self._checked[0] == _key(request):
            _, drive, checked = self._checked
        else:
            drive, checked = _drive(request), None
        html, _ = build_pages(drive, None, None, True, True, [], None, check_result=checked,
                              parts=self._parts(_solids_key(_tables(drive))))  # fmt: skip
        write_text_atomic(request["path"], html)
        return {"path": request["path"]}


def _write_brep(shape, path: Path) -> None:
    """A shape as BREP text, format version 1, without triangulation; the file appears only when whole."""
    from OCP.BRepTools import BRepTools
    from OCP.Message import Message_ProgressRange
    from OCP.TopTools import TopTools_FormatVersion

    tmp = path.with_name(f".{path.name}.part")
    ok = BRepTools.Write_s(shape, str(tmp), False, False, TopTools_FormatVersion.TopTools_FormatVersion_VERSION_1,
                           Message_ProgressRange())  # fmt: skip
    if not ok:
        raise RuntimeError(f"{path.name}: the BREP writer failed")
    os.replace(tmp, path)


def _load_kernel() -> None:
    from ..cad import parts  # noqa: F401


def main() -> int:
    """Answer requests until stdin closes. Anything hdcad prints goes to stderr, so stdout carries only replies."""
    import threading

    replies = sys.stdout
    sys.stdout = sys.stderr
    service = Service(replies)
    service.send({"ok": True, "ready": True, "pid": os.getpid()})
    # the CAD kernel loads while the first request (reading a design file) is answered
    threading.Thread(target=_load_kernel, daemon=True).start()
    for line in sys.stdin:
        if not line.strip():
            continue
        try:
            request = json.loads(line)
        except json.JSONDecodeError as err:
            service.send({"ok": False, "kind": "design", "error": f"request: not JSON ({err})"})
            continue
        service.send(service.handle(request))
    return 0


if __name__ == "__main__":
    sys.exit(main())
