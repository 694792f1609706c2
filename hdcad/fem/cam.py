"""The rigid wave generator's hold on the flexspline bore (hdcad/MODEL.md 3 kinematics).

A bore point at undeformed polar angle phi keeps its arc length r phi along the
neutral curve and its distance delta/2 inside it, along the cam normal: no slip
between bearing and bore, inextensible neutral line, the same rigid placement as
the teeth. Turning the flexspline by an output rotation relative to the cam moves
every bore point along the neutral curve by r times that angle (the bearing rolls).
"""

from __future__ import annotations

import math

import numpy as np

from ..drive import Drive
from ..model.design import Design

#: Output rotation step (rad) of the central difference giving d(bore position)/d(rotation).
TURN_STEP = 1e-5


def bore_position(drive: Drive | Design, xy: np.ndarray, turn: float = 0.0, depth: float = 0.0) -> np.ndarray:
    """Where the cam puts bore points xy (n, 2) with the flexspline turned by `turn` (rad, beta sense); depth
    (mm): the point that far inside the deformed bore along the cam's normal (a layer under the bore keeps its
    thickness normal to the cam, not along the undeformed radius)."""
    drive = Drive.of(drive)
    kin = drive.kinematics
    phi = np.arctan2(xy[:, 0], xy[:, 1]) + turn
    phi = (phi + math.pi) % (2 * math.pi) - math.pi
    k = kin.at(kin.cam_angle_at_arc(phi * kin.r))
    half = drive.gear.rim_thickness / 2.0 + depth
    theta_n = k.neutral_angle
    return np.column_stack([k.rho * np.sin(theta_n) - half * np.sin(k.mu), k.rho * np.cos(theta_n) - half * np.cos(k.mu)])


def bore_displacement(drive: Drive | Design, xy: np.ndarray) -> np.ndarray:
    """Displacement (n, 2) that the rigid cam imposes on bore points xy."""
    return bore_position(drive, xy) - xy


def bore_turn_rate(drive: Drive | Design, xy: np.ndarray, depth: float = 0.0) -> np.ndarray:
    """d(bore position)/d(output rotation) (n, 2), mm/rad: the bore's motion along the cam per radian (of the
    points depth under it, with depth > 0)."""
    ahead, behind = bore_position(drive, xy, TURN_STEP, depth), bore_position(drive, xy, -TURN_STEP, depth)
    return (ahead - behind) / (2 * TURN_STEP)
