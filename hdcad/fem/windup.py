"""The whole drive's wind-up, as a catalogue measures it (hdcad/MODEL.md 11): the wave generator
locked, the circular spline fixed, the output loaded from 0 to the peak torque, down through 0
to minus the peak, and back to 0.

What twists, in series:

- the toothed ring in contact (hdcad.fem.torque's 2D model: flexspline rim and teeth, circular
  spline), with Coulomb friction on the flanks ([material] friction);
- its bore on the wave generator's elastic ball bearing (hdcad.fem.bearing: a layer under the
  bore that is as stiff radially as the balls' Hertz contacts and free in shear, the balls carrying no
  tangential force), the torque brought into the bore in the mean only, as the cup's wall brings it
  (a uniform shear flow: write_deck's mean_bore); solved on its half, each cut node tied to its image half
  a turn away, where the drive has that symmetry (torque.half_ring_cuts), its teeth out of the contact
  window's sectors meshed coarser (torque.OUT_OF_MESH_SIZE);
- the cup's wall and diaphragm in torsion (hdcad.fem.twist), linear, in series at every torque.

The ring and the bearing are one CalculiX run through every load level (friction makes the
path matter); a second run beside it, on a bearing RIGID_BEARING times stiffer, on the loading branch, splits
the ring's share from the bearing's. The catalogue's figures are read from the curve (fit_three_segments,
lost_motion, hysteresis).
"""

from __future__ import annotations

import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..drive import Drive
from ..model.design import DesignError
from .bearing import drive_foundation
from .calculix import read_dat_node_values, read_dat_nodes, read_frd_steps, run_ccx
from .torque import (
    CONTACT_WINDOW_MM,
    TORQUE_MESH_SIZE_MM,
    _build,
    _runs,
    _touch_rotation,
    HOLD_SPRING,
    OUT_OF_MESH_SIZE,
    _window,
    bearing_contact,
    flanks_in_contact,
    level_times,
    write_deck,
)
from .twist import cup_twist

#: Load levels from 0 to the peak (each branch), by default and at least.
LEVELS, MIN_LEVELS = 8, 2
#: Lost motion is read at plus and minus this share of the rated torque (the catalogues' 3 to 5 %).
LOST_MOTION_SHARE = 0.04
#: The largest change of torque in one increment, as a share of the peak: a load step of more is split into equal
#: increments. Friction makes the result depend on the path, and CalculiX pairs the contact points with the other
#: part's faces once an increment: within one increment a flank that leaves its mate stays held by the contact
#: elements of the previous one, which carry torque across a gap the meshes show. Longer increments leave the
#: loading branch softer than the path they split, and hold the way down off the ring's free position at zero
#: torque; the positive and negative branches then no longer mirror each other.
INCREMENT_SHARE = 1.0 / LEVELS
#: Increments of the step that eases the torque down to the lost motion's level, where most flanks leave their
#: mates at once (16 of them to 6 on the XB60's optimum). In fewer, the elements CalculiX keeps from the
#: increment before hold the ring off the loading branch: back from 10 N m to 3.2 N m (h 0.4, friction 0.1,
#: the half ring), 0.0209 mrad off it in one increment, 0.0033 in two, and in four or eight none to the six
#: digits the rotation is printed to. Back from 20 N m (the full curve's last level) eight bring it onto the
#: loading branch at h 0.4 but not at h 0.2, where the coarse increments above leave a remainder: the loop's
#: mid-curve there is an upper bound, and the lost motion is read on the loading branches (hdcad/MODEL.md 11.4).
EASING_INCREMENTS = 8
#: The compliance split's rigid bearing: the balls' foundation this many times over (the same mean hold). Only
#: its rotation is read: on so stiff a layer the held surface's turn, linear in the rotation where the cam's
#: surface is curved, leaves an overclosure of second order that reads as a pressure growing with the
#: rotation's square, not as a lobe load.
RIGID_BEARING = 1e3
#: Radians to arcmin.
ARCMIN = 180.0 * 60.0 / math.pi


def load_path(peak: float, levels: int, rated: float) -> np.ndarray:
    """The output torques (N m) of the load steps: 0, up to the peak in `levels` even steps (with the
    lost motion's level and the rated torque among them), down through 0 to minus the peak, back to 0."""
    up = np.unique(np.concatenate([peak * np.arange(1, levels + 1) / levels,
                                   [LOST_MOTION_SHARE * rated, min(rated, peak)]]))  # fmt: skip
    down = up[::-1][1:]
    return np.concatenate([[0.0], up, down, [0.0], -up, -down, [0.0]])


def increments(path: np.ndarray, ease_to: float | None = None) -> np.ndarray:
    """The equal increments of each load step: none carries more than INCREMENT_SHARE of the peak torque, and a
    step that eases the torque's size down to ease_to (N m, the lost motion's level) takes EASING_INCREMENTS at
    least."""
    path = np.asarray(path, dtype=float)
    step = np.abs(np.diff(np.concatenate([[0.0], path])))
    largest = INCREMENT_SHARE * np.abs(path).max()
    parts = np.maximum(1, np.ceil(step / largest - 1e-9)).astype(int)
    if ease_to is not None:
        size = np.abs(path)
        easing = np.flatnonzero(np.isclose(size, ease_to) & (np.concatenate([[0.0], size[:-1]]) > size))
        parts[easing] = np.maximum(parts[easing], EASING_INCREMENTS)
    return parts


def branches(path: np.ndarray) -> dict:
    """Indices into the path of each branch: loading (0 -> peak), unloading (peak -> -peak), reloading (-peak -> 0)."""
    top, bottom = int(np.argmax(path)), int(np.argmin(path))
    return {"loading": np.arange(0, top + 1), "unloading": np.arange(top, bottom + 1),
            "reloading": np.arange(bottom, len(path))}  # fmt: skip


def _at(torque, rotation, index, level) -> float:
    """The rotation where a monotone branch (indices into the path) passes a torque level (linear between steps)."""
    t, r = np.asarray(torque)[index], np.asarray(rotation)[index]
    order = np.argsort(t)
    return float(np.interp(level, t[order], r[order]))


def lost_motion(path: np.ndarray, torque: np.ndarray, rotation: np.ndarray, level: float) -> float:
    """The rotation at +level less that at -level (rad), each on the branch that loads the ring from its free
    position at zero torque (0 -> +peak, and 0 -> -peak on the way down): the catalogue's mid-curve where friction
    leaves no loop at the level (hdcad/MODEL.md 11.4). path: the applied torques (they name the branches); torque:
    what the teeth carry at each step."""
    b = branches(path)
    up, down = b["loading"], b["unloading"]
    return _at(torque, rotation, up, level) - _at(torque, rotation, down[path[down] <= 0], -level)


def mid_curve_lost_motion(path: np.ndarray, torque: np.ndarray, rotation: np.ndarray, level: float) -> float:
    """The loop's mid-curve rotation at +level less that at -level (rad), each the mean of the loop's two branches
    there: the catalogue's reading, which takes the ways down from the peaks in too."""
    b = branches(path)
    up, down, back = b["loading"], b["unloading"], b["reloading"]
    plus = (_at(torque, rotation, up, level) + _at(torque, rotation, down[path[down] >= 0], level)) / 2
    minus = (_at(torque, rotation, down[path[down] <= 0], -level) + _at(torque, rotation, back, -level)) / 2
    return plus - minus


def hysteresis(path: np.ndarray, torque: np.ndarray, rotation: np.ndarray) -> float:
    """The loop's width at zero torque (rad): where the unloading from the positive peak crosses zero less
    where the reloading from the negative one does."""
    b = branches(path)
    return _at(torque, rotation, b["unloading"], 0.0) - _at(torque, rotation, b["reloading"], 0.0)


@dataclass(frozen=True)
class ThreeSegments:
    """A catalogue's wind-up: slopes K1 up to T1, K2 to T2, K3 beyond (N m/rad), through the origin."""

    T1: float
    T2: float
    K1: float
    K2: float
    K3: float

    def rotation(self, torque) -> np.ndarray:
        t = np.abs(np.asarray(torque, float))
        r = np.minimum(t, self.T1) / self.K1 + np.clip(t - self.T1, 0, self.T2 - self.T1) / self.K2
        r = r + np.maximum(t - self.T2, 0) / self.K3
        return np.sign(torque) * r


def _compliances(t, r, T1, T2):
    """The segments' compliances (rad per N m, none negative) nearest the curve, and the squared error."""
    from scipy.optimize import nnls

    basis = np.stack([np.minimum(t, T1), np.clip(t - T1, 0, T2 - T1), np.maximum(t - T2, 0)], axis=1)
    c, _ = nnls(basis, r)
    return c, float(np.sum((basis @ c - r) ** 2))


def fit_three_segments(torque: np.ndarray, rotation: np.ndarray) -> ThreeSegments:
    """The three-segment line through the origin nearest the loading curve (least squares in rotation), its
    break torques searched over the torques' range; a curve too short for three segments gives T1 = T2."""
    from scipy.optimize import minimize

    t, r = np.asarray(torque, float), np.asarray(rotation, float)
    top = float(t.max())
    grid = np.linspace(0.02, 0.98, 25) * top
    best = min(((a, b) for a in grid for b in grid if b > a), key=lambda p: _compliances(t, r, *p)[1])

    def error(p):
        a, b = sorted(np.clip(p, 1e-9 * top, top))
        return _compliances(t, r, a, max(b, a * (1 + 1e-9)))[1]

    found = minimize(error, best, method="Nelder-Mead", options={"xatol": 1e-6 * top, "fatol": 1e-30, "maxiter": 400})
    T1, T2 = sorted(np.clip(found.x, 1e-9 * top, top))
    c, _ = _compliances(t, r, T1, T2)
    K = [1.0 / ci if ci > 0 else math.inf for ci in c]
    return ThreeSegments(float(T1), float(T2), *K)


@dataclass(frozen=True)
class WindupPoint:
    torque_nm: float
    rotation_rad: float  # the whole drive at the output
    ring_rad: float  # the ring and the bearing (the 2D run)
    cup_rad: float
    teeth_in_contact: int
    contact_share: float
    max_tooth_force_n: float
    compliance_share: dict  # part -> share of the wind-up (loading branch), else None
    applied_nm: float  # the step's applied torque: what the teeth carry and the hold spring's
    bearing_lobe_load_n: float | None = None  # the larger lobe's radial load on the balls (elastic bearing), N
    flank_torque_nm: float | None = None  # the flanks' normal forces' moment on the circular spline (flank_forces)


@dataclass(frozen=True)
class Windup:
    points: tuple
    fit: ThreeSegments
    secant_stiffness_rated: float
    lost_motion_arcmin: float  # on the loading branches (lost_motion)
    hysteresis_arcmin: float
    rated_torque_nm: float
    peak_torque_nm: float
    friction: float
    foundation_n_per_mm3: float | None
    ball_stiffness_n_per_mm: float | None
    cup: object  # CupTwist
    checks: dict
    window_mm: float = CONTACT_WINDOW_MM
    nodes: int = 0  # of the ring's run: the half ring's where it is solved on its half
    mesh_size_mm: float = TORQUE_MESH_SIZE_MM
    seconds: float = 0.0
    directory: Path = field(default=Path("."), repr=False)
    half_ring: bool = False
    graded_mesh: bool = False  # the teeth out of the contact window's sectors at torque.OUT_OF_MESH_SIZE h
    lost_motion_mid_curve_arcmin: float = math.nan  # the loop's mid-curve (mid_curve_lost_motion)

    @property
    def rated_point(self) -> WindupPoint:
        """The loading branch's point at the rated torque (the load path holds it)."""
        return next(p for p in self.points if p.applied_nm == self.rated_torque_nm)

    def to_json(self) -> dict:
        f = self.fit
        return {
            "curve": [{"torque_nm": p.torque_nm, "rotation_rad": p.rotation_rad, "ring_rad": p.ring_rad,
                       "cup_rad": p.cup_rad, "teeth_in_contact": p.teeth_in_contact, "contact_share": p.contact_share,
                       "max_tooth_force_n": p.max_tooth_force_n, "compliance_share": p.compliance_share,
                       "applied_nm": p.applied_nm, "bearing_lobe_load_n": p.bearing_lobe_load_n,
                       "flank_torque_nm": p.flank_torque_nm}
                      for p in self.points],
            "T1_nm": f.T1, "T2_nm": f.T2, "K1": f.K1, "K2": f.K2, "K3": f.K3,
            "secant_stiffness_rated": self.secant_stiffness_rated,
            "lost_motion_arcmin": self.lost_motion_arcmin, "hysteresis_arcmin": self.hysteresis_arcmin,
            "lost_motion_mid_curve_arcmin": self.lost_motion_mid_curve_arcmin,
            "rated_torque_nm": self.rated_torque_nm, "peak_torque_nm": self.peak_torque_nm,
            "friction": self.friction, "bearing_foundation_n_per_mm3": self.foundation_n_per_mm3,
            "ball_stiffness_n_per_mm": self.ball_stiffness_n_per_mm, "cup": self.cup.to_json(),
            "checks": self.checks, "contact_window_mm": self.window_mm, "nodes": self.nodes, "half_ring": self.half_ring,
            "graded_mesh": self.graded_mesh,
            "mesh_size_mm": self.mesh_size_mm, "seconds": self.seconds,
        }  # fmt: skip


@dataclass(frozen=True)
class RingJob:
    """One CalculiX run of the ring through a load path: its job name, the output torques (N m), the bearing's
    foundation (N/mm^3, None for the rigid cam) and the lost motion's level (N m) whose easing steps take
    EASING_INCREMENTS (increments), if any; parts: each step's increments, where not increments(path, ease_to)."""

    name: str
    path: np.ndarray
    foundation: float | None
    ease_to: float | None = None
    parts: np.ndarray | None = None

    def increments(self) -> np.ndarray:
        return increments(self.path, self.ease_to) if self.parts is None else np.asarray(self.parts, dtype=int)


def _ring_runs(drive: Drive, folder: Path, jobs: list, size: float, friction: float, mean_bore: bool = False,
               half: bool = True, graded: bool = False) -> dict:  # fmt: skip
    """The ring's runs (RingJob) on one mesh, solved side by side, each result by its job's name; the contact
    window doubles, for the runs whose contact reaches its last pair at either peak, until it does not. mean_bore:
    on the foundation, the bore turned in the mean (write_deck); half: the half ring, where the drive has its
    half-turn symmetry (torque.half_ring_cuts); graded: the teeth out of the contact window's sectors meshed coarser
    (torque.OUT_OF_MESH_SIZE).

    Side by side because one CalculiX run keeps the two cores busy only part of the time (its contact search and
    much of each increment's bookkeeping run on one): the runs after the first take one thread each."""
    z1 = drive.gear.z1
    window = CONTACT_WINDOW_MM
    pending, done = list(jobs), {}
    while pending:
        teeth, g_model, spaces = _window(drive, window)
        model = _build(drive, size, teeth, spaces, half=half, graded=graded)
        touch = _touch_rotation(drive, g_model)
        decks = {job.name: write_deck(folder / f"{job.name}.inp", drive, model, list(job.path), touch, friction,
                                      job.foundation, final_outputs=False, hold=True, increments=job.increments(),
                                      mean_bore=mean_bore)
                 for job in pending}  # fmt: skip
        cancel = threading.Event()  # one run failed or the command was interrupted: the others end too
        with ThreadPoolExecutor(max_workers=len(pending)) as pool:
            solving = [pool.submit(run_ccx, folder, job.name, cancel.is_set, 2 if i == 0 else 1)
                       for i, job in enumerate(pending)]  # fmt: skip
            try:
                frds = [run.result() for run in solving]
            except BaseException:
                cancel.set()
                raise
        wider = []
        edge = {k for run in _runs(model.teeth, z1) for k in (run[0], run[-1])}  # the window's last pairs
        for job, frd in zip(pending, frds):
            result = _ring_result(drive, folder, job, frd, model, decks[job.name], window)
            at_peaks = [result["in_contact"][int(np.argmax(job.path))], result["in_contact"][int(np.argmin(job.path))]]
            if any(k in edge for teeth_now in at_peaks for k in teeth_now) and len(model.teeth) < z1:
                wider.append(job)
            else:
                done[job.name] = result
        pending = wider
        window *= 2
    return done


def _ring_result(drive: Drive, folder: Path, job: RingJob, frd: Path, model, deck: tuple, window: float) -> dict:
    """What one ring run gives at its load levels: the rotation, the torque the teeth carry, the teeth in contact,
    the flank forces, and each lobe's load on the bearing (None on the rigid cam)."""
    rot, n_nodes = deck
    path = job.path
    times = level_times(path)
    steps = read_frd_steps(frd, n_nodes, times)  # the levels' results, not every increment's
    rotations = read_dat_node_values(folder / f"{job.name}.dat", rot)
    missing = [t for t in times if t not in rotations or "DISP" not in steps.get(t, {})]
    if missing:
        raise RuntimeError(f"CalculiX left out the results of the load level at {path[times.index(missing[0])]:g} N m"
                           f" (time {missing[0]:g}) in {folder / job.name}.frd")
    flanks, in_contact = zip(*(flanks_in_contact(drive, model, steps[t]["DISP"]) for t in times))
    rotation = np.array([rotations[t][0] for t in times])
    carried = path - HOLD_SPRING * rotation / 1e3  # N m: the hold spring's share taken off
    lobes = None
    if job.foundation is not None:  # each lobe's radial load on the bearing, from the layer's compression
        layer = bearing_contact(drive, model)
        k = len(layer.bore_ids)
        shown = read_dat_nodes(folder / f"{job.name}.dat", np.concatenate([layer.bore_ids, layer.held_ids]),
                               "displacements")  # fmt: skip
        lobes = [layer.lobe_loads(shown[t][:k], shown[t][k:], job.foundation, drive.sizes.face_width) for t in times]
    return {"rotation": rotation, "torque": carried, "in_contact": in_contact, "flanks": flanks, "window": window,
            "nodes": n_nodes, "model": model, "lobe_loads": lobes, "half_ring": model.cuts is not None}  # fmt: skip


def _ring_run(drive: Drive, folder: Path, job: str, path: np.ndarray, size: float, friction: float,
              foundation: float | None, mean_bore: bool = False, half: bool = True, graded: bool = False,
              ease_to: float | None = None) -> dict:  # fmt: skip
    """One run of the ring through the load path (_ring_runs, RingJob)."""
    return _ring_runs(drive, folder, [RingJob(job, np.asarray(path, dtype=float), foundation, ease_to)], size,
                      friction, mean_bore, half, graded)[job]  # fmt: skip


def windup(drive: Drive, folder: Path, peak: float | None = None, levels: int = LEVELS, friction: float | None = None,
           mesh_size: float = TORQUE_MESH_SIZE_MM, split: bool = True, half: bool = True,
           graded: bool = True) -> Windup:  # fmt: skip
    """The drive's wind-up through the load path in folder (CalculiX). peak and friction default to the design's
    [load] peak_torque and [material] friction; half: the ring solved on its half (torque.half_ring_cuts) where the
    drive has the symmetry; graded: the teeth out of the contact window's sectors meshed coarser; split: also run
    a rigid bearing (RIGID_BEARING) on the loading branch, for the compliance split."""
    start = time.perf_counter()
    design = drive.design
    peak = design.load.peak_torque if peak is None else float(peak)
    friction = design.material.friction if friction is None else float(friction)
    rated = min(design.load.rated_torque, peak)
    if not peak > 0:
        raise DesignError(f"--peak = {peak:g}: expected a positive torque (N m)")
    if levels < MIN_LEVELS:
        raise DesignError(f"--levels = {levels}: expected at least {MIN_LEVELS}")
    if not 0 <= friction < 1:
        raise DesignError(f"--friction = {friction:g}: expected 0 <= friction < 1")
    drive.flexspline_outline  # fused roots: no outline to mesh
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = load_path(peak, levels, rated)
    foundation, ring_force, k_ball = drive_foundation(drive)
    up = branches(path)["loading"]
    jobs = [RingJob("windup", path, foundation, LOST_MOTION_SHARE * rated)]
    if split:
        jobs.append(RingJob("rigid", path[up], RIGID_BEARING * foundation))
    runs = _ring_runs(drive, folder, jobs, mesh_size, friction, mean_bore=True, half=half, graded=graded)
    elastic, rigid = runs["windup"], runs.get("rigid")
    cup = cup_twist(drive, folder / "cup")
    ring = elastic["rotation"]
    carried = elastic["torque"]
    cup_rad = carried / cup.fe_nm_per_rad
    total = ring + cup_rad
    z1 = drive.gear.z1
    points = []
    for i, t in enumerate(carried):
        share = None
        if rigid is not None and i in up and path[i] > 0:
            r_rigid = rigid["rotation"][i]
            share = {"ring": float(r_rigid / total[i]), "bearing": float((ring[i] - r_rigid) / total[i]),
                     "cup": float(cup_rad[i] / total[i])}  # fmt: skip
        n = len(elastic["in_contact"][i])
        points.append(WindupPoint(float(t), float(total[i]), float(ring[i]), float(cup_rad[i]), n, n / z1,
                                  float(elastic["flanks"][i].per_tooth.max()), share, float(path[i]),
                                  float(elastic["lobe_loads"][i].max()), elastic["flanks"][i].torque_nm))  # fmt: skip
    fit = fit_three_segments(carried[up], total[up])
    at_rated = _at(carried, total, up, rated)
    checks = {"cup_twist_fe_vs_closed_form": cup.agreement, "cup_twist_passed": bool(abs(cup.agreement) <= 0.05),
              "bearing_ring_force_n": ring_force,
              "bearing_lobe_load": lobe_load_check(drive, path, elastic["lobe_loads"], rated),
              # what holds the ring at zero torque where no flank touches: nothing, once the settling steps
              # (hdcad.fem.torque.SETTLE_STEPS) have let CalculiX's kept contact elements go
              "free_ring_torque_nm": max((abs(float(carried[i])) for i in range(len(path))
                                          if path[i] == 0 and not elastic["in_contact"][i]), default=0.0)}  # fmt: skip
    return Windup(
        points=tuple(points), fit=fit, secant_stiffness_rated=rated / at_rated,
        lost_motion_arcmin=lost_motion(path, carried, total, LOST_MOTION_SHARE * rated) * ARCMIN,
        lost_motion_mid_curve_arcmin=mid_curve_lost_motion(path, carried, total, LOST_MOTION_SHARE * rated) * ARCMIN,
        hysteresis_arcmin=hysteresis(path, carried, total) * ARCMIN, rated_torque_nm=rated, peak_torque_nm=peak,
        friction=friction, foundation_n_per_mm3=foundation, ball_stiffness_n_per_mm=k_ball, cup=cup, checks=checks,
        window_mm=elastic["window"], nodes=elastic["nodes"], mesh_size_mm=mesh_size, half_ring=elastic["half_ring"],
        graded_mesh=graded,
        seconds=time.perf_counter() - start, directory=folder,
    )  # fmt: skip


def _lobe_line(c: dict, rated: float) -> str:
    return (f"  each lobe's load on the balls (FE): {c['fe_at_zero_n']:,.0f} N at zero torque (the bare rim's ring force"
            f" {c['bare_rim_ring_force_n']:,.1f} N: the teeth stiffen the ring), rising by {c['fe_rise_to_rated_n']:,.0f} N"
            f" to the rated {rated:g} N m (closed form at the flanks' pressure angle mid-depth:"
            f" {c['closed_form_rise_to_rated_n']:,.0f} N, {100 * c['rise_agreement']:+.1f} %)")


def lobe_load_check(drive: Drive, path: np.ndarray, lobe_loads: list, rated: float) -> dict:
    """The FE's lobe loads on the bearing beside MODEL.md 12.3's closed forms: their rise from zero to the rated
    torque against half the teeth's tangential force T / R_c times tan(alpha_c), the involute's pressure angle
    at R_c, the middle of the working depth (the datasheet's; the FE's spreads over the teeth in contact, each
    at its own flank angle), and at zero torque the bare rim's ring force (the FE's ring has its teeth, which
    stiffen it in bending: the FE's figure is the larger)."""
    from ..strength.life import lobe_load
    from ..strength.ratcheting import contact_angle, contact_radius
    from .bearing import rim_force

    geo, module = drive.geometry, drive.gear.module
    rim = rim_force(drive)
    up = branches(path)["loading"]
    largest = np.array([lobe_loads[i].max() for i in up])
    at_zero = float(largest[0])
    at_rated = float(np.interp(rated, path[up], largest))
    rise = float(lobe_load(rated, float(contact_radius(geo, module)), float(contact_angle(geo, module))))
    return {"fe_at_zero_n": at_zero, "bare_rim_ring_force_n": float(rim), "fe_rise_to_rated_n": at_rated - at_zero,
            "closed_form_rise_to_rated_n": rise, "rise_agreement": rise / (at_rated - at_zero) - 1.0}  # fmt: skip


def lines(w: Windup, name: str) -> list[str]:
    """The wind-up for people, a line each: the catalogue's figures, the anchor beside them, the checks."""
    from ..model import catalogue

    f = w.fit
    cup = w.cup
    out = [
        f"hdcad stiffness {name}: wave generator locked, circular spline fixed, 0 -> {w.peak_torque_nm:g} -> 0 ->"
        f" -{w.peak_torque_nm:g} -> 0 N m, friction {w.friction:g}; {w.nodes} nodes"
        f"{' (the half ring, tied to its image half a turn on)' if w.half_ring else ''}, h {w.mesh_size_mm:g} mm"
        f"{f' ({OUT_OF_MESH_SIZE:g} h on the teeth out of mesh)' if w.graded_mesh else ''}, {w.seconds:.0f} s",
        f"  catalogue fit: T1 {f.T1:.1f} N m, T2 {f.T2:.1f} N m, K1 {f.K1:.3g}, K2 {f.K2:.3g}, K3 {f.K3:.3g} N m/rad;"
        f" secant at the rated {w.rated_torque_nm:g} N m: {w.secant_stiffness_rated:.3g} N m/rad",
        f"  {catalogue.SOURCE}: T1 {catalogue.T1_NM:g}, T2 {catalogue.T2_NM:g} N m, K1 {catalogue.K1:.3g},"
        f" K2 {catalogue.K2:.3g}, K3 {catalogue.K3:.3g} N m/rad: K3 here / there = {f.K3 / catalogue.K3:.2f}",
        f"  lost motion at +-{100 * LOST_MOTION_SHARE:g} % of the rated torque: {w.lost_motion_arcmin:.3f} arcmin on the"
        f" loading branches (the loop's mid-curve, with the ways down: {w.lost_motion_mid_curve_arcmin:.3f}); hysteresis"
        f" at zero torque after +-{w.peak_torque_nm:g} N m: {w.hysteresis_arcmin:.3f} arcmin",
        f"  bearing: {w.foundation_n_per_mm3:.4g} N/mm^3 under the bore (balls {w.ball_stiffness_n_per_mm:.4g} N/mm each,"
        f" linearized at {w.checks['bearing_ring_force_n']:.0f} N a lobe)",
        _lobe_line(w.checks["bearing_lobe_load"], w.rated_torque_nm),
        f"  cup in torsion: FE {cup.fe_nm_per_rad:.4g} N m/rad, closed form {cup.closed_form_nm_per_rad:.4g} (wall"
        f" {cup.wall_nm_per_rad:.4g}, diaphragm {cup.diaphragm_nm_per_rad:.4g}): {100 * cup.agreement:+.2f} %",
        "  tooth forces and the flanks' torque: penalty x overclosure on the deformed meshes; what they leave of the"
        " torque carried is friction's (it helps while the torque rises, holds against the flanks while it falls)",
        "  torque N m | rotation mrad | teeth in contact | largest tooth force N | flanks' torque N m | share: ring,"
        " bearing, cup",
    ]  # fmt: skip
    for p in w.points:
        share = p.compliance_share
        split = "" if share is None else f"{share['ring']:.2f}, {share['bearing']:.2f}, {share['cup']:.2f}"
        out.append(f"  {p.torque_nm:10.1f} | {p.rotation_rad * 1e3:13.4f} | {p.teeth_in_contact:4d} ({100 * p.contact_share:4.1f} %)"
                   f"    | {p.max_tooth_force_n:21.0f} | {p.flank_torque_nm:18.1f} | {split}")  # fmt: skip
    return out
