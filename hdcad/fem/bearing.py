"""The elastic foundation the wave generator's flexible bearing gives the flexspline's bore in the
loaded ring model (hdcad/MODEL.md 11.2); the bearing's Hertz contacts are in hdcad.strength.hertz."""

from __future__ import annotations

from ..strength.hertz import Bearing, ring_force
from ..strength.life import lobe_load
from ..strength.ratcheting import contact_angle, contact_radius

#: Thickness (mm) of the layer of elements that carries the elastic bearing under the bore.
LAYER_MM = 0.5


def layer_radius(drive, race: bool = False) -> float:
    """The middle radius (mm) of the balls' layer under the bore (under the outer race, with race): where the
    foundation's pressure acts, so that Z balls spread over its circle give each ball's share its own stiffness."""
    gear = drive.gear
    return gear.bore_diameter / 2.0 - (gear.bearing_thickness if race else 0.0) - LAYER_MM / 2.0


def bearing_of(drive) -> Bearing:
    """The bearing of a drive's design: [cad] balls and ball_diameter, the race Sb, the bore Db."""
    s, gear, mat = drive.sizes, drive.gear, drive.material
    return Bearing(gear.bore_diameter, gear.bearing_thickness, s.balls, s.ball_diameter, mat.E_gpa * 1e3, mat.nu)


def rim_force(drive) -> float:
    """The force (N) of each lobe that ovalizes the flexspline's bare rim to w0 (MODEL.md 11.2's ring)."""
    gear, mat = drive.gear, drive.material
    return ring_force(mat.E_gpa * 1e3, drive.sizes.face_width, gear.rim_thickness,
                      (gear.bore_diameter + gear.rim_thickness) / 2.0, float(drive.geometry.w0))  # fmt: skip


def race_force(drive) -> float:
    """The force (N) of each lobe that ovalizes the bearing's outer race to w0 (MODEL.md 11.2's ring)."""
    gear, mat = drive.gear, drive.material
    return ring_force(mat.E_gpa * 1e3, drive.sizes.face_width, gear.bearing_thickness,
                      (gear.bore_diameter - gear.bearing_thickness) / 2.0, float(drive.geometry.w0))  # fmt: skip


def drive_foundation(drive) -> tuple[float, float, float]:
    """The drive's foundation stiffness (N/mm^3), the radial force (N) of one lobe it is linearized at (the
    cam's ring force plus the teeth's at the rated torque, at the flanks' pressure angle mid-depth as the
    datasheet's), and the most loaded ball's tangent stiffness (N/mm)."""
    bearing = bearing_of(drive)
    geo, module = drive.geometry, drive.gear.module
    force = float(lobe_load(drive.design.load.rated_torque, float(contact_radius(geo, module)),
                            float(contact_angle(geo, module)), rim_force(drive)))  # fmt: skip
    k = bearing.foundation(force, drive.sizes.face_width, layer_radius(drive))  # the wind-up's layer: no race
    return k, force, bearing.ball_stiffness(bearing.radial_load(force))
