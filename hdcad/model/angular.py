"""The drive's no-load angular backlash (hdcad/MODEL.md 4): the flexspline's free turn at the output.

At a wave-generator angle, with the cam and the circular spline held, the
flexspline turns by an output angle delta: each tooth moves along the neutral
curve (its neutral arc length grows by r delta), keeps its place and tilt on the
cam as the kinematics of MODEL.md 3 give them, and faces the CS space it sat in.
The turn that closes the smallest clearance in each direction, summed, is the
angular backlash a catalogue prints, in arcseconds at the output. Every tooth
pair is computed, from the compiled model; the mesh check measures the same
turns on the solids.

The tooth pattern relative to the cam repeats when the wave generator turns by
360/z2 deg (every tooth then stands where its neighbour stood), so one such pitch
of wave-generator angles covers every position.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from . import _kernels as kern
from .design import Design
from .geometry import Geometry, derive_one
from .meshing import pack

#: Arcseconds per radian.
ARCSEC = 180.0 / math.pi * 3600.0
#: Wave-generator angles over one pitch of the tooth pattern, by default.
WG_ANGLES = 8


def lipschitz(geometry: Geometry, z1: int) -> np.ndarray:
    """A bound of |dg/d delta| (mm/rad) for every design of the geometry.

    A tooth point moves by r d delta times (1 + kappa l) at most: the neutral
    point runs at unit speed along its arc, the tooth turns with the curvature
    kappa <= 1/(b^2/a + H) of the neutral curve (largest on the major axis), and
    every point of the tooth's pitch sector lies within l = ra1 - r + ra1 pi/z1
    of the neutral point. The signed distance of two solids changes by no more
    than the largest displacement of a point; a 2 % margin covers rounding.
    """
    kappa = 1.0 / (geometry.b**2 / geometry.a + geometry.H)
    reach = np.abs(geometry.ra1 - geometry.r) + geometry.ra1 * math.pi / z1
    return np.atleast_1d(1.02 * geometry.r * (1.0 + kappa * reach)).astype(float)


def pattern_pitch_deg(z2: int) -> float:
    """Wave-generator turn after which the tooth pattern relative to the cam repeats."""
    return 360.0 / z2


class AngularBacklash(NamedTuple):
    """The no-load angular backlash at each wave-generator angle (arrays of the angles' length)."""

    wg_angle_deg: np.ndarray
    plus_arcsec: np.ndarray  # turn towards increasing cam angle that closes a clearance
    minus_arcsec: np.ndarray  # turn the other way (a positive number)
    plus_tooth: np.ndarray  # FS tooth that closes first in each direction (-1: none within half a pitch)
    minus_tooth: np.ndarray
    rest_clearance_um: np.ndarray  # smallest clearance at rest (<= 0: the teeth overlap; no backlash)

    @property
    def total_arcsec(self) -> np.ndarray:
        return self.plus_arcsec + self.minus_arcsec

    @property
    def largest_arcsec(self) -> float:
        return float(np.max(self.total_arcsec)) if np.all(np.isfinite(self.total_arcsec)) else math.nan

    def to_json(self) -> dict:
        def finite(v):
            return float(v) if np.isfinite(v) else None

        return {
            "points": [
                {"wg_angle_deg": float(a), "plus_arcsec": finite(p), "minus_arcsec": finite(m),
                 "total_arcsec": finite(p + m), "plus_tooth": int(tp), "minus_tooth": int(tm)}
                for a, p, m, tp, tm in zip(self.wg_angle_deg, self.plus_arcsec, self.minus_arcsec, self.plus_tooth,
                                           self.minus_tooth)
            ],  # fmt: skip
            "largest_arcsec": finite(self.largest_arcsec),
        }


def _wg_angles(z2: int, wg_angles_deg) -> np.ndarray:
    if wg_angles_deg is None:
        return np.arange(WG_ANGLES) * pattern_pitch_deg(z2) / WG_ANGLES
    return np.atleast_1d(np.asarray(wg_angles_deg, dtype=float))


def angular_backlash_population(params: np.ndarray, bounds: np.ndarray, wg_angles_deg: np.ndarray) -> np.ndarray:
    """(n, k, 5) kernel results (rad, teeth, mm) for parameter rows (meshing.pack) at k wave-generator angles."""
    out = np.empty((len(params), len(wg_angles_deg), kern.NANG))
    kern.angular_backlash_population(np.ascontiguousarray(params), np.ascontiguousarray(bounds),
                                     np.radians(np.asarray(wg_angles_deg, dtype=float)), out)  # fmt: skip
    return out


def angular_backlash(design: Design, wg_angles_deg=None, geometry: Geometry | None = None) -> AngularBacklash:
    """The angular backlash of one design at wave-generator angles (deg; default WG_ANGLES over one pitch)."""
    geometry = derive_one(design) if geometry is None else geometry
    angles = _wg_angles(design.gear.z2, wg_angles_deg)
    out = angular_backlash_population(pack(design.gear, geometry), lipschitz(geometry, design.gear.z1), angles)[0]
    return AngularBacklash(
        wg_angle_deg=angles,
        plus_arcsec=out[:, kern.ANG_PLUS] * ARCSEC,
        minus_arcsec=out[:, kern.ANG_MINUS] * ARCSEC,
        plus_tooth=out[:, kern.ANG_TOOTH_PLUS].astype(int),
        minus_tooth=out[:, kern.ANG_TOOTH_MINUS].astype(int),
        rest_clearance_um=out[:, kern.ANG_REST] * 1e3,
    )


class LobeTeeth(NamedTuple):
    """One lobe's flexspline teeth at no load, wave-generator angle 0 (tooth 0 on the major axis, the others within
    a quarter turn of it), for n designs: rows (n, m), NaN past a design's count."""

    at_rad: np.ndarray  # the tip's polar angle in the wave generator's frame (tip_overlaps's)
    depth_mm: np.ndarray  # how far the tip, at its effective radius, stands over the CS's effective tip circle
    turn_rad: np.ndarray  # the flexspline turn towards growing cam angle that closes the tooth's profile clearance
    count: np.ndarray  # (n,) the teeth of each design's lobe; -1 where its outline cannot exist


def lobe_teeth(gear, geometry: Geometry, reach=None) -> LobeTeeth:
    """The teeth of one lobe of designs (Geometry arrays) at no load, each with the turn that closes it (MODEL.md
    4: the turn of the angular backlash, tooth by tooth; 0 where it touches at rest, inf where no turn of half a
    pitch closes it). reach (n,) mm: a tooth whose tip stands no more than that over has no turn sought (inf)."""
    geometry = geometry.as_population()
    params = np.ascontiguousarray(pack(gear, geometry))
    n = params.shape[0]
    m = int(gear.z1) // 2 + 2
    at, depth, turn = (np.full((n, m), np.nan) for _ in range(3))
    count = np.full(n, -1, dtype=np.int64)
    lip = np.broadcast_to(lipschitz(geometry, gear.z1), (n,)).astype(float)
    reach = np.broadcast_to(-np.inf if reach is None else np.asarray(reach, dtype=float), (n,)).astype(float)
    valid = np.all(np.isfinite(params), axis=1) & np.array([reason is None for reason in geometry.invalid], dtype=bool)
    rows = np.flatnonzero(valid)
    if rows.size:
        sub = [np.ascontiguousarray(v[rows]) for v in (at, depth, turn, count)]
        kern.lobe_teeth_population(params[rows], np.ascontiguousarray(lip[rows]), np.ascontiguousarray(reach[rows]),
                                   *sub)  # fmt: skip
        for full, part in zip((at, depth, turn, count), sub):
            full[rows] = part
    return LobeTeeth(at, depth, turn, count)


def angular_lines(figures: dict) -> list[str]:
    """The angular backlash of AngularBacklash.to_json as text lines."""
    points = figures["points"]
    if figures["largest_arcsec"] is None:
        return ["Angular backlash at the output (hdcad/MODEL.md 4): none, the teeth overlap at rest"]
    lines = [f"Angular backlash at the output, no load (hdcad/MODEL.md 4): largest {figures['largest_arcsec']:.2f} arcsec"
             f" over one pitch of the tooth pattern ({len(points)} wave-generator angles):"]  # fmt: skip
    lines.append("  " + "  ".join(f"{p['wg_angle_deg']:.3f} deg {p['total_arcsec']:.2f}" for p in points))
    worst = max(points, key=lambda p: p["total_arcsec"])
    lines.append(f"  at {worst['wg_angle_deg']:.3f} deg: +{worst['plus_arcsec']:.2f} (FS tooth {worst['plus_tooth']})"
                 f" and -{worst['minus_arcsec']:.2f} arcsec (FS tooth {worst['minus_tooth']})")  # fmt: skip
    return lines
