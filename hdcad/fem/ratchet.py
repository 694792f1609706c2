"""The ratcheting torque by finite elements (hdcad/MODEL.md 12.1): the loaded ring of hdcad.fem.torque on the
wave generator's elastic bearing (hdcad.fem.bearing), its bore turned by the output in the mean only (so that it
gives way on its balls as a ring does), the circular spline's ring free to ovalize, turned at the output until the
flexspline's teeth ride over the circular spline's.

The output is turned, not loaded: a stiff spring (DRIVE_SPRING) between a turned node and the output carries the
torque, so the run follows the torque the teeth carry up to its peak and past it, where the teeth start to
ride over and the torque falls. The ratcheting torque is that peak. Where the solver stops converging before
the torque falls (equilibrium lost), it is the last converged torque, and the result says so.

The flanks' forces at the peak are read off the deformed meshes by the deck's contact law (torque.flank_forces):
their moment is the torque the flanks carry in the solved shape, beside the spring's torque. CalculiX pairs
contact points with the other part's faces once an increment, so an increment that slides the flanks far holds
a flank that has passed its mate's tip on the face it left; the two torques then part. The run's increments
(TURN_INCREMENT) are kept short for that reason, and the flanks' share of the peak torque says how far the two
still part.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..drive import Drive
from ..model.design import DesignError
from ..strength.lobe_contact import TIP_ROUND, lobe_in_contact
from ..strength.ratcheting import Support, rings_ride_over, support_of
from .calculix import read_dat_node_values, read_frd_steps, run_ccx
from .bearing import layer_radius
from .cam import bore_position
from .torque import (DRIVE_SPRING, FlankForces, _build, _lobe_angle, _Model, _polar, _touch_rotation, _window,
                     flanks_in_contact, write_deck)  # fmt: skip

#: Element size at the teeth (mm) of the ratcheting run: its torque is set by the rim, the bearing and the
#: circular spline's ring bending, not by the contact's detail.
RATCHET_MESH_SIZE_MM = 0.6
#: Element size (mm) over the top of the flexspline's teeth near the lobes (torque._tip_band_field). CalculiX holds
#: face-to-face contact at the flexspline's integration points, so with faces of RATCHET_MESH_SIZE_MM a tip corner
#: meeting a flank sinks micrometres into it unresisted; faces of a tenth of a millimetre hold it.
RATCHET_TIP_SIZE_MM = 0.1
#: Radius of the tips' corners of both parts, in modules: the estimate's (lobe_contact.TIP_ROUND), an arc tangent
#: to the flank and the tip circle. Where the teeth ride over, their tips meet corner to corner; sharp, the corners
#: of face-to-face contact cross each other by micrometres, and the flexspline's flank points inside the circular
#: spline's corner are pushed along its tip land's normal, radially (MODEL.md 12.1). Rounded, the contact's normal
#: turns from the flank's to the tip's over the round, as on a real tooth's tip edge. The round takes the flanks'
#: last twentieth of a module or so from each tip.
RATCHET_TIP_ROUND = TIP_ROUND
#: Half-width (deg) of the sectors about the major axis where the teeth's tops are refined: the loaded teeth at the
#: peak lie within about 55 deg of the axis on the designs run (the datasheet prints their span); a tooth in contact
#: beyond it is counted and printed.
TIP_SECTOR_DEG = 60.0
#: How far the output is turned, in tooth pitches of the flexspline: past the peak of any design whose teeth
#: ride over before they have turned by a pitch.
TURN_PITCHES = 0.75
#: The torque has passed its peak when it falls this share below it.
PEAK_DROP = 0.02
#: The run is ended once the torque has stayed that far below its peak over this share of the turn: with short
#: increments the contact's re-pairing makes the curve dip by up to about 5 % over a few tenths of a millirad
#: (about 1 % of the turn) and recover, and a dip is not a ride-over. (Where CalculiX stops converging sooner, one
#: increment that far below is taken as past the peak.)
PEAK_HELD_TURN = 0.025
#: The largest increment of the turn, as a share of it. The teeth slide along each other's flanks and over the
#: tips as the parts separate; a longer increment keeps contact on faces the flanks have left (see above),
#: stiffening the curve towards its peak and raising the peak.
TURN_INCREMENT = 0.01
#: From this share of the turn on, the increments are at most FINE_INCREMENT of it: towards the peak the contact
#: reaches the teeth's tops, where a corner can slide past its mate's within a longer increment and the torque
#: rise with it. A peak before it is flagged (FeRatchet.peak_before_fine).
FINE_FROM = 0.2
FINE_INCREMENT = 0.004


#: Half-width (deg) of the sectors about the major axis over which the peak's openings are read.
AXIS_SECTOR_DEG = 2.0


@dataclass(frozen=True)
class PeakShape:
    """How the parts stand at the ratcheting torque's peak, each figure the mean of the two lobes: the terms of
    the estimate's separation (hdcad/MODEL.md 12.1) as the FE has them."""

    cs_opening_mm: float  # the circular spline's outer circle, outwards on the major axis
    bore_give_mm: float  # the flexspline's bore, inwards of where the cam puts it at no load, on the major axis
    radial_n: float  # a lobe's flank forces on the circular spline: outwards
    tangential_n: float  # and in the output's sense
    centre_deg: float  # the teeth's polar angles from the lobe's axis, weighted by their tangential forces
    first_deg: float  # the lobe's teeth in contact: from
    last_deg: float  # to
    tip_overlap_mm: float  # the most loaded tooth's tip corner radially past the tip of the tooth it pushes
    least_overlap_mm: float  # the smallest of those over the teeth in contact: the depth left before one rides over
    ball_load_n: float = math.nan  # the most loaded ball: the bore's largest give times a ball's share of the layer

    @property
    def separation_mm(self) -> float:
        """The two rings' separation on the major axis: the circular spline's opening and the bore's give."""
        return self.cs_opening_mm + self.bore_give_mm

    def to_json(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__} | {"separation_mm": self.separation_mm}


def _resolved(flanks: FlankForces, in_contact: list[int]):
    """The teeth in contact's polar angles and their flank forces on the circular spline, radial (outwards) and
    tangential (towards growing angle)."""
    teeth = np.asarray(in_contact, dtype=int)
    phi, force = _polar(flanks.acting_at[teeth]), flanks.on_cs[teeth]
    return phi, np.sin(phi) * force[:, 0] + np.cos(phi) * force[:, 1], np.cos(phi) * force[:, 0] - np.sin(phi) * force[:, 1]


def peak_shape(drive: Drive, model: _Model, disp: np.ndarray, flanks: FlankForces, in_contact: list[int],
               rotation: float, ball_stiffness: float = math.nan) -> PeakShape:  # fmt: skip
    """The peak's PeakShape from its displacements (deck numbering), flank forces and output rotation (rad);
    ball_stiffness: a ball's share of the foundation's layer (N/mm), for the most loaded ball's load."""
    n_fs = len(model.fs_nodes)
    fs_moved, cs_moved = model.fs_nodes + disp[:n_fs, :2], model.cs_nodes + disp[n_fs:, :2]
    sector = math.radians(AXIS_SECTOR_DEG)

    def on_axis(xy):
        return np.abs(_lobe_angle(_polar(xy))) < sector

    outer = model.outer[on_axis(model.cs_nodes[model.outer])]
    radial_dir = model.cs_nodes[outer] / np.hypot(*model.cs_nodes[outer].T)[:, None]
    cs_opening = float(np.mean(np.einsum("ni,ni->n", disp[n_fs + outer, :2], radial_dir)))
    give = np.hypot(*bore_position(drive, model.fs_nodes[model.bore], rotation).T) - np.hypot(*fs_moved[model.bore].T)
    bore_give = float(np.mean(give[on_axis(model.fs_nodes[model.bore])]))

    teeth = np.asarray(in_contact, dtype=int)
    where = flanks.acting_at[teeth]
    phi, radial, tangential = _resolved(flanks, in_contact)
    from_axis = np.degrees(_lobe_angle(phi))

    fs_r, cs_r = np.hypot(*model.fs_nodes.T), np.hypot(*model.cs_nodes.T)
    fs_tips = np.flatnonzero(fs_r > fs_r.max() - 1e-4)
    cs_tips = np.flatnonzero(cs_r < cs_r.min() + 1e-4)

    def overlap(point):  # the tip corners nearest the tooth's contact: the flexspline's and the one it pushes
        fs = fs_tips[np.argmin(np.hypot(*(fs_moved[fs_tips] - point).T))]
        cs = cs_tips[np.argmin(np.hypot(*(cs_moved[cs_tips] - point).T))]
        return float(np.hypot(*fs_moved[fs]) - np.hypot(*cs_moved[cs]))

    overlaps = [overlap(point) for point in where]
    most = int(np.argmax(flanks.per_tooth[teeth]))
    return PeakShape(cs_opening, bore_give, float(radial.sum() / 2), float(tangential.sum() / 2),
                     float(np.sum(from_axis * tangential) / np.sum(tangential)), float(from_axis.min()),
                     float(from_axis.max()), overlaps[most], min(overlaps), ball_stiffness * float(give.max()))  # fmt: skip


@dataclass(frozen=True)
class FeRatchet:
    torque_nm: float  # the ratcheting torque: the peak (or, equilibrium lost, the last converged torque)
    rotation_rad: float  # the output's rotation there
    passed_peak: bool  # the torque fell past its peak; False: the run stopped converging first
    analytic_nm: float  # hdcad.strength.ratcheting's estimate on the same design section
    curve: tuple  # (rotation rad, torque N m) of every converged increment of the turn
    teeth_in_contact: int  # flexspline teeth in contact at the peak (torque.flanks_in_contact)
    friction: float
    foundation_n_per_mm3: float  # taken at foundation_ball_load_n (ride_over_foundation)
    nodes: int
    mesh_size_mm: float
    seconds: float
    flank_torque_nm: float = math.nan  # the flanks' normal forces' moment at the peak (torque.flank_forces)
    shape: PeakShape | None = None  # how the parts stand at the peak
    tip_size_mm: float = math.nan  # the element size over the teeth's tops near the lobes (NaN: mesh_size_mm)
    beyond_refined: int = 0  # teeth in contact at the peak outside the refined sectors (TIP_SECTOR_DEG)
    fine_from_rad: float = math.nan  # the turned node's rotation from which the increments are short (FINE_FROM)
    peak_before_fine: bool = False  # the peak came before the short increments: it is found to TURN_INCREMENT only
    foundation_ball_load_n: float = math.nan  # the ball load the foundation's secant is taken at (shape.ball_load_n: the FE's)
    directory: Path = field(default=Path("."), repr=False)
    rings_nm: float = math.nan  # the estimate's rings under the FE's flank forces at the peak ride over there (fe_rings)
    rings_at_deg: float = math.nan  # at that tooth, from the lobe's axis
    rings_scale: float = math.nan  # at that multiple of the FE's forces (1: where the FE's peak is)
    estimate_rotation_rad: float = math.nan  # the estimate's wind-up at its peak
    estimate_front_deg: float = math.nan  # and its foremost tooth in contact there, from the lobe's axis
    estimate_along: tuple = (math.nan, math.nan)  # the estimate's torque over the FE's along its curve (estimate_along)

    @property
    def flank_share(self) -> float:
        """The flanks' torque at the peak over the spring's: near 1 where the solved contact is the meshes' own."""
        return self.flank_torque_nm / self.torque_nm

    @property
    def agreement(self) -> float:
        """The estimate over the FE's figure, less 1."""
        return self.analytic_nm / self.torque_nm - 1.0

    def to_json(self) -> dict:
        return {"torque_nm": self.torque_nm, "rotation_rad": self.rotation_rad, "passed_peak": self.passed_peak,
                "analytic_nm": self.analytic_nm, "agreement": self.agreement,
                "curve": [{"rotation_rad": r, "torque_nm": t} for r, t in self.curve],
                "teeth_in_contact": self.teeth_in_contact, "friction": self.friction,
                "bearing_foundation_n_per_mm3": self.foundation_n_per_mm3, "nodes": self.nodes,
                "mesh_size_mm": self.mesh_size_mm, "seconds": self.seconds, "flank_torque_nm": self.flank_torque_nm,
                "flank_share": self.flank_share, "tip_size_mm": self.tip_size_mm, "beyond_refined": self.beyond_refined,
                "fine_from_rad": self.fine_from_rad, "peak_before_fine": self.peak_before_fine,
                "foundation_ball_load_n": self.foundation_ball_load_n, "rings_nm": self.rings_nm,
                "rings_at_deg": self.rings_at_deg, "rings_scale": self.rings_scale,
                "estimate_rotation_rad": self.estimate_rotation_rad, "estimate_front_deg": self.estimate_front_deg,
                "estimate_along": list(self.estimate_along),
                "peak_shape": None if self.shape is None else self.shape.to_json()}  # fmt: skip


def fe_rings(drive: Drive, support: Support, flanks: FlankForces, in_contact: list[int]):
    """The estimate's rings (strength.ratcheting.rings_ride_over) under the flank forces of the teeth in contact at
    the FE's peak, both lobes' teeth at their angles from their lobe's axis at half their force, with friction's
    share at the flanks' friction coefficient against the parts' separation (as the estimate's wedge has it)."""
    phi, radial, tangential = _resolved(flanks, in_contact)
    mu = support.friction  # friction on the circular spline: mu |f| across the normal, inwards
    sense = np.sign(tangential)
    radial, tangential = radial - mu * np.abs(tangential), tangential + mu * sense * radial
    return rings_ride_over(support, drive.gear, drive.geometry, _lobe_angle(phi), radial / 2, tangential / 2, 0.0)


#: The FE's curve is compared with the estimate's from this share of its peak torque on (below it the FE's first
#: increments are the contact's settling).
ALONG_FROM = 0.2


def estimate_along(lobe, rotation: np.ndarray, torque: np.ndarray) -> tuple[float, float]:
    """The smallest and the largest ratio of the estimate's torque (lobe_in_contact's path, with_curve) to the FE's
    at the FE's rotations, from ALONG_FROM of the FE's peak torque up to its peak."""
    path = lobe.curve[0]
    path = path[np.isfinite(path[:, 0])]
    peak = int(np.argmax(torque))
    upto = np.arange(len(torque)) <= peak
    on = upto & (torque > ALONG_FROM * torque[peak])
    if not on.any() or len(path) < 2:
        return math.nan, math.nan
    ratio = np.interp(rotation[on], path[:, 0], path[:, 1]) / torque[on]
    return float(ratio.min()), float(ratio.max())


def ride_over_foundation(drive: Drive, support=None) -> tuple[float, float]:
    """The balls' foundation (N/mm^3) of the ratcheting run and the ball load Q (N) it is taken at: the secant
    stiffness Q/(c Q^(2/3)) of the most loaded ball at the estimate's ratcheting torque (lobe_in_contact's Q), Z
    balls over the circle of the layer under the race (bearing.layer_radius) and the face width, so that each
    ball's share of the layer is its secant."""
    design = drive.design
    support = support_of(design, drive.sizes) if support is None else support
    Q = float(lobe_in_contact(support, design.gear, drive.geometry).ball_load_n[0])
    bearing = support.bearing
    secant = Q / bearing.approach(Q)
    return bearing.spread(secant, layer_radius(drive, race=True), drive.sizes.face_width), Q


def _torque_curve(folder: Path, job: str, rot: int):
    """The converged increments of the turn: their output times, rotations (rad) and torques (N m)."""
    dat = folder / f"{job}.dat"
    if not dat.exists():
        return [], np.zeros(0), np.zeros(0)
    output = read_dat_node_values(dat, rot, "displacements")
    turned = read_dat_node_values(dat, rot + 2, "displacements")
    times = sorted(t for t in turned if t > 2.0 and t in output)
    rotation = np.array([output[t][0] for t in times])
    torque = DRIVE_SPRING * np.array([turned[t][0] - output[t][0] for t in times]) / 1e3
    return times, rotation, torque


def _past_peak(rotation: np.ndarray, torque: np.ndarray, held: float = 0.0) -> bool:
    """After its peak, the torque has stayed PEAK_DROP below it over a rotation of at least held (rad), from the
    first increment that far below to the last (held 0: one such increment)."""
    rotation, torque = np.asarray(rotation, dtype=float), np.asarray(torque, dtype=float)
    if len(torque) < 2:
        return False
    top = int(np.argmax(torque))
    start = None
    for r, fallen in zip(rotation[top + 1:], torque[top + 1:] < (1.0 - PEAK_DROP) * torque[top]):
        start = (r if start is None else start) if fallen else None
        if start is not None and r - start >= held:
            return True
    return False


@dataclass(frozen=True)
class RatchetDeck:
    """A written ratcheting deck: its model, the deck's rotation node and node count, the refined teeth."""

    model: _Model
    rot: int
    nodes: int
    refined: np.ndarray  # the flexspline teeth whose tops are meshed at the tip size
    support: Support
    foundation: float
    ball_load: float  # the ball load (N) the foundation is taken at
    fine_from: float  # the turned node's rotation (rad) from which the increments are short (inf: none)
    turn: float  # the turn beyond the touch (rad)


def ratchet_deck(drive: Drive, path: Path, mesh_size: float, friction: float, tip_size: float | None,
                 turn: float | None = None, turn_increment: float = TURN_INCREMENT,
                 fine: tuple[float, float] | None = (FINE_FROM, FINE_INCREMENT),
                 tip_round: float = RATCHET_TIP_ROUND) -> RatchetDeck:  # fmt: skip
    """Write the ratcheting run's deck to path: the turn beyond the touch (rad; TURN_PITCHES of a pitch if None)
    in increments of at most turn_increment of it, and from fine's share of it on of at most fine's increment
    (None: turn_increment throughout); the tips' corners rounded by tip_round modules (0: sharp)."""
    depth = float(drive.geometry.h0) * drive.gear.module
    teeth, g_model, spaces = _window(drive, depth)  # the pairs a separation of the working depth can bring in
    refined = teeth[np.abs(_lobe_angle(2 * math.pi * teeth / drive.gear.z1)) <= math.radians(TIP_SECTOR_DEG)]
    model = _build(drive, mesh_size, teeth, spaces, None if tip_size is None else (tip_size, refined),
                   tip_round=tip_round * drive.gear.module)  # fmt: skip
    touch = _touch_rotation(drive, g_model)
    support = support_of(drive.design, drive.sizes)
    foundation, ball_load = ride_over_foundation(drive, support)
    turn = TURN_PITCHES * 2.0 * math.pi / drive.gear.z1 if turn is None else turn
    rot, n_nodes = write_deck(path, drive, model, [], touch, friction, foundation, final_outputs=False, free_ring=True,
                              turn_to=touch + turn, race=True, turn_increment=turn_increment, mean_bore=True,
                              fine=fine)  # fmt: skip
    return RatchetDeck(model, rot, n_nodes, refined if tip_size is not None else np.arange(drive.gear.z1), support,
                       foundation, ball_load, math.inf if fine is None else touch + fine[0] * turn, turn)  # fmt: skip


def fe_ratcheting(drive: Drive, folder: Path, mesh_size: float = RATCHET_MESH_SIZE_MM,
                  friction: float | None = None, tip_size: float | None = RATCHET_TIP_SIZE_MM,
                  threads: int = 2) -> FeRatchet:  # fmt: skip
    """The FE ratcheting torque of a drive's design section, run in folder (CalculiX, on that many threads);
    tip_size None leaves the teeth's tops at mesh_size."""
    start = time.perf_counter()
    design = drive.design
    friction = design.material.friction if friction is None else float(friction)
    if not 0 <= friction < 1:
        raise DesignError(f"--friction = {friction:g}: expected 0 <= friction < 1")
    drive.flexspline_outline  # fused roots: no outline to mesh
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    job = "ratchet"
    deck = ratchet_deck(drive, folder / f"{job}.inp", mesh_size, friction, tip_size)
    model, rot, n_nodes, support, foundation = deck.model, deck.rot, deck.nodes, deck.support, deck.foundation
    try:  # ended once the torque has fallen past its peak: the rest of the turn is the teeth riding over
        held = PEAK_HELD_TURN * deck.turn
        run_ccx(folder, job, stop=lambda: _past_peak(*_torque_curve(folder, job, rot)[1:], held), threads=threads)
        stopped = False
    except RuntimeError:
        stopped = True  # the increments fell below the smallest: what converged before is the result
    times, rotation, torque = _torque_curve(folder, job, rot)
    if not times:
        raise RuntimeError(f"CalculiX did not converge on the first increment of the turn in {folder / job}.inp")
    peak = int(np.argmax(torque))
    turned = rotation + torque * 1e3 / DRIVE_SPRING  # the turned node leads the output by the spring's stretch
    passed = _past_peak(rotation, torque)
    if not passed and not stopped:
        raise RuntimeError(f"the turn of {TURN_PITCHES:g} pitch did not reach the ratcheting torque in {folder / job}.inp")
    disp = read_frd_steps(folder / f"{job}.frd", n_nodes, [times[peak]]).get(times[peak], {}).get("DISP")
    if disp is None:
        raise RuntimeError(f"CalculiX left out the displacements of the peak's increment in {folder / job}.frd")
    flanks, in_contact = flanks_in_contact(drive, model, disp)
    per_ball = deck.ball_load / support.bearing.approach(deck.ball_load)  # the most loaded ball's secant, N/mm
    shape = peak_shape(drive, model, disp, flanks, in_contact, float(rotation[peak]), per_ball)
    lobe = lobe_in_contact(support, design.gear, drive.geometry, with_curve=True)
    analytic = float(lobe.torque_nm[0])
    rings = fe_rings(drive, replace(support, friction=friction), flanks, in_contact)
    return FeRatchet(float(torque[peak]), float(rotation[peak]), passed, analytic,
                     tuple(zip(rotation.tolist(), torque.tolist())), len(in_contact), friction, foundation, n_nodes,
                     mesh_size, time.perf_counter() - start, flanks.torque_nm, shape,
                     math.nan if tip_size is None else float(tip_size), len(set(in_contact) - set(deck.refined.tolist())),
                    deck.fine_from, bool(turned[peak] < deck.fine_from - 1e-12), deck.ball_load, folder,
                    rings.torque_nm, math.degrees(rings.at_rad), rings.scale, float(lobe.wind_up_rad[0]),
                    math.degrees(float(lobe.front_rad[0])), estimate_along(lobe, rotation, torque))  # fmt: skip
