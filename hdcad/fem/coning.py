"""The face's coning from the 3D cup (`[coning] law = "fe"`, hdcad/MODEL.md 10), computed once per cup and cached.

The 3D cup on the rigid bearing (hdcad.fem.cup) gives the bore's radial displacement on the major axis along
the teeth; law "fe" takes each section's scale s(u) from it, relative to the design section's (the cam is made
to give w0 there). The profile depends on the cup: its sizes ([gear] bore, rim and bearing, the [cad] sizes of
the cup and the bearing, [material]), and on w0 only through the contact's nonlinearity, which the cache leaves
out: it holds the profile as a fraction of the w0 it was computed at, and says which. One solve takes a minute
or two here, so the profile is kept in hdcad's cache folder ($HDCAD_CACHE, else $XDG_CACHE_HOME/hdcad, else
~/.cache/hdcad) under the cup's key, and every command says where it came from.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
from dataclasses import asdict, replace
from pathlib import Path

from ..drive import Drive
from ..model.design import Design, write_text_atomic

#: Version of the cached profile's model: a change of the cup model makes every earlier profile stale.
MODEL_VERSION = 1
#: The [cad] sizes the cup's coning depends on.
CUP_SIZES = ("face_width", "cup_length", "wall_thickness", "diaphragm_thickness", "hub_diameter", "hub_thickness",
             "cam_width", "bearing_edge_radius")  # fmt: skip


def cache_dir() -> Path:
    """hdcad's cache folder."""
    if os.environ.get("HDCAD_CACHE"):
        return Path(os.environ["HDCAD_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "hdcad"


def cup_key(drive: Drive) -> str:
    """The key of a cup's coning: what its 3D model depends on, hashed."""
    gear = drive.gear
    sizes = asdict(drive.sizes)
    data = {"version": MODEL_VERSION, "bore_diameter": gear.bore_diameter, "rim_thickness": gear.rim_thickness,
            "bearing_thickness": gear.bearing_thickness, "material": asdict(drive.material),
            "cad": {k: sizes[k] for k in CUP_SIZES}}  # fmt: skip
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:20]


def _solve(drive: Drive) -> dict:
    """The 3D cup's bore profile on the major axis, as a fraction of the drive's w0."""
    from .calculix import ccx_command
    from .cup import CupStudy

    ccx_command()  # a missing solver: exit status 1, before anything else
    with tempfile.TemporaryDirectory(prefix="hdcad-coning-") as tmp:
        result = CupStudy(drive).run(Path(tmp))
    w0 = drive.geometry.w0
    return {"w0_mm": w0, "profile": [[z, radial / w0] for z, radial in result.bore_profile_mm],
            "seconds": result.seconds, "elements": result.elements}  # fmt: skip


def with_fe_coning(design: Design, log=None) -> Design:
    """The design with its FE coning profile (law "fe"), from the cache or solved now and cached; any other law
    as it is. log: where the line saying so goes (stderr if None)."""
    if design.coning.law != "fe":
        return design
    log = log or (lambda text: print(text, file=sys.stderr))
    drive = Drive(replace(design, coning=replace(design.coning, law="none")))
    key = cup_key(drive)
    path = cache_dir() / "coning" / f"{key}.json"
    try:
        cached = json.loads(path.read_text())
        log(f"coning: law fe, the 3D cup's profile from the cache ({path}; solved at w0 = {cached['w0_mm'] * 1e3:.1f} um)")
    except (OSError, ValueError, KeyError):
        log("coning: law fe, solving the 3D cup once for this cup (hdcad fem --cup's model) ...")
        cached = _solve(drive)
        write_text_atomic(path, json.dumps(cached, indent=1))
        log(f"coning: solved in {cached['seconds']:.0f} s ({cached['elements']} elements) at w0 ="
            f" {cached['w0_mm'] * 1e3:.1f} um, cached in {path}")  # fmt: skip
    w0 = design.mesh.w * design.gear.module
    profile = tuple((float(z), float(fraction * w0)) for z, fraction in cached["profile"])
    return replace(design, coning=replace(design.coning, fe_profile=profile))
