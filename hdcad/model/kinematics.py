"""The kinematics of one design (hdcad/MODEL.md, section 3) as named arrays.

:class:`CamKinematics` holds one design's cam, neutral curve and the placement of
its flexspline teeth; the compiled kernels behind it stay private to the model.
Angles in radians, lengths in millimetres, in the frame fixed to the wave
generator: y along the cam's major axis, polar angles from +y towards +x.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq

from . import _kernels as kern
from .design import Gear
from .geometry import Geometry
from .meshing import pack


class Kinematics(NamedTuple):
    """MODEL.md 3 at the cam angles theta; every field has theta's shape."""

    theta: np.ndarray  # cam angle of the tooth's cam point (0 on the major axis)
    rho_e: np.ndarray  # polar radius of the cam point
    mu: np.ndarray  # direction of the cam's outward normal
    rho: np.ndarray  # polar radius of the neutral point
    theta_d: np.ndarray  # mu minus the neutral point's polar angle
    cam_arc: np.ndarray  # cam arc length from the major axis
    neutral_arc: np.ndarray  # neutral-curve arc length s = cam_arc + H mu
    phi: np.ndarray  # rotation of the circular spline's frame, z1 s / (z2 r)
    psi: np.ndarray  # tilt of the FS tooth axis against the CS space axis, mu - phi
    tx: np.ndarray  # where the tooth's local origin lands in the CS space frame
    ty: np.ndarray

    @property
    def neutral_angle(self) -> np.ndarray:
        """Polar angle of the neutral point, mu - theta_d."""
        return self.mu - self.theta_d


class CamKinematics:
    """The kinematics of one design.

    Args:
        gear: gear data.
        geometry: that design's derived geometry, as geometry.derive_one gives it.
    """

    def __init__(self, gear: Gear, geometry: Geometry):
        self.gear = gear
        self._params = np.ascontiguousarray(pack(gear, geometry)[0])
        self.r = float(geometry.r)

    def at(self, theta) -> Kinematics:
        """Every quantity of MODEL.md 3 at the cam angles theta (rad)."""
        theta = np.asarray(theta, dtype=float)
        flat = np.ascontiguousarray(theta.ravel())
        out = np.empty((flat.size, 10))
        kern.kinematics_many(self._params, flat, out)
        return Kinematics(theta, *(out[:, j].reshape(theta.shape) for j in range(10)))

    #: Cam angles of the dense table that inverts the neutral-curve arc length.
    ARC_TABLE = 200_001

    @cached_property
    def _arc_table(self) -> tuple[np.ndarray, np.ndarray]:
        table = np.linspace(-math.pi, math.pi, self.ARC_TABLE)
        return table, self.at(table).neutral_arc

    def cam_angle_at_arc(self, s) -> np.ndarray:
        """The cam angle (rad) whose neutral-curve arc length from the major axis is s (mm, |s| <= pi r).

        By linear interpolation in a table of 200,001 angles over one turn: within
        about 1e-10 rad, as s(theta) is smooth and nearly linear.
        """
        table, arc = self._arc_table
        return np.interp(np.asarray(s, dtype=float), arc, table)

    def tooth_cam_angles(self, wg_angle: float = 0.0) -> np.ndarray:
        """Cam angle theta (rad, in (-pi, pi]) of every FS tooth at a wave-generator angle (rad).

        Tooth k, whose undeformed angle relative to the cam is 2 pi k/z1 - (1 + 2/z1)
        wg_angle (the flexspline turns by -2/z1 of the cam with the circular spline
        fixed), sits at the cam angle theta with s(theta)/r equal to it.
        """
        z1 = self.gear.z1
        thetas = np.empty(z1)
        for k in range(z1):
            rel = 2 * math.pi * k / z1 - (1.0 + 2.0 / z1) * wg_angle
            rel = (rel + math.pi) % (2 * math.pi) - math.pi  # (-pi, pi]
            target = rel * self.r
            if abs(abs(rel) - math.pi) < 1e-12:
                thetas[k] = math.pi  # the tooth opposite tooth 0, on the other end of the major axis
            elif rel == 0.0:
                thetas[k] = 0.0
            else:  # s(theta) is odd and increasing on [-pi, pi]
                thetas[k] = brentq(lambda t: kern.kinematics(self._params, t)[5] - target, -math.pi, math.pi,
                                   xtol=1e-14)  # fmt: skip
        return thetas

    def turned_cam_angles(self, wg_angle: float, turn: float) -> np.ndarray:
        """Cam angle (rad) of every FS tooth at a wave-generator angle with the flexspline turned by turn (rad).

        The teeth move along the neutral curve, cam and circular spline held (hdcad/MODEL.md 4, angular
        backlash): tooth k's neutral arc length is r (2 pi k/z1 - (1 + 2/z1) wg_angle + turn). The arc is
        inverted by the model's own Newton iteration, on the lobe folded into [-pi/2, pi/2) (the cam is
        symmetric under a half turn, s(theta + pi) = s(theta) + pi r).
        """
        z1 = self.gear.z1
        u = 2 * np.pi * np.arange(z1) / z1 - (1.0 + 2.0 / z1) * wg_angle + turn
        lobe = np.pi * np.floor(u / np.pi + 0.5)
        folded = np.array([kern.cam_angle_at_neutral_arc(self._params, self.r * v) for v in u - lobe])
        return (folded + lobe + np.pi) % (2 * np.pi) - np.pi

    @property
    def tip_ray(self) -> tuple[np.ndarray, np.ndarray]:
        """The FS right flank's tip point and its outward flank normal, in the tooth's local frame (MODEL.md 4, c)."""
        p = self._params
        return (np.array([p[kern.FS_HI_X], p[kern.FS_HI_Y]]),
                np.array([p[kern.TIP_NORMAL_X], p[kern.TIP_NORMAL_Y]]))  # fmt: skip

    def tooth_placements(self, wg_angle: float = 0.0, cam_angles=None) -> np.ndarray:
        """Placement of every FS tooth on the cam at a wave-generator angle (rad), in the fixed frame.

        Rows (x, y, axis angle): the tooth's local point (0, r) goes to (x, y) and its
        axis to the polar angle given, so a local point (x', y') lands at
        (x, y) + rot(axis) (x', y' - r) (outline.place). The circular spline's space k
        stays at 2 pi k/z2. cam_angles: tooth_cam_angles at this wave-generator angle, if known.
        """
        thetas = self.tooth_cam_angles(wg_angle) if cam_angles is None else np.asarray(cam_angles, dtype=float)
        k = self.at(thetas)
        turned = k.neutral_angle + wg_angle
        return np.column_stack([k.rho * np.sin(turned), k.rho * np.cos(turned), k.mu + wg_angle])
