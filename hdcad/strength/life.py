"""The wave-generator bearing's life: its dynamic load rating from its geometry (ISO 281:2007) and
its L10 under the lobes' loads (hdcad/MODEL.md 12.3).

    C_r = b_m f_c (i cos a)^0.7 Z^(2/3) D_w^1.8          (D_w <= 25.4 mm)

b_m = 1.3 (deep-groove ball bearings), f_c from ISO 281's table 2 (single-row radial ball bearings)
at D_w cos a / D_pw, linear between its rows. Each lobe loads the bearing with its teeth's radial
force and the cam's ring force: two load zones. Each zone is taken as a radial load P_lobe on the
bearing, L10 = (C_r / P_lobe)^3 million revolutions of the rings against each other, and the two
zones combine as a system of two equal lives: L = L_zone 2^(-1/e), e = 10/9 (the Weibull slope of
ISO 281's ball bearings). The rings turn against each other at the input speed times (1 + 2/z1).
"""

from __future__ import annotations

import math

import numpy as np

#: ISO 281:2007 table 2, single-row radial (deep-groove) ball bearings: D_w cos a / D_pw and f_c.
FC_RATIO = (0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10, 0.12, 0.14, 0.16, 0.18, 0.20, 0.22,
            0.24, 0.26, 0.28, 0.30, 0.32, 0.34, 0.36, 0.38, 0.40)  # fmt: skip
FC_VALUE = (29.1, 35.8, 40.3, 43.8, 46.7, 49.1, 51.1, 52.8, 54.3, 55.5, 57.5, 58.8, 59.6, 59.9, 59.9, 59.6,
            59.0, 58.2, 57.1, 56.0, 54.6, 53.2, 51.7, 50.0, 48.4)  # fmt: skip
#: b_m of deep-groove ball bearings.
RATING_FACTOR = 1.3
#: Weibull slope of ball bearings' lives (ISO 281): a system of lives L_i has L^(-e) = sum L_i^(-e).
WEIBULL_SLOPE = 10.0 / 9.0
#: Load zones of a two-lobe wave generator.
ZONES = 2


def dynamic_rating(balls: int, ball_diameter: float, pitch_diameter: float, rows: int = 1,
                   contact_angle_deg: float = 0.0) -> float:  # fmt: skip
    """C_r (N) of a radial ball bearing by ISO 281 (balls up to 25.4 mm)."""
    if not 0 < ball_diameter <= 25.4:
        raise ValueError(f"ball diameter {ball_diameter} mm: ISO 281's formula holds up to 25.4 mm")
    cos_a = math.cos(math.radians(contact_angle_deg))
    ratio = ball_diameter * cos_a / pitch_diameter
    if not FC_RATIO[0] <= ratio <= FC_RATIO[-1]:
        raise ValueError(f"D_w cos a / D_pw = {ratio:.4f}: outside ISO 281's table ({FC_RATIO[0]} to {FC_RATIO[-1]})")
    fc = float(np.interp(ratio, FC_RATIO, FC_VALUE))
    return RATING_FACTOR * fc * (rows * cos_a) ** 0.7 * balls ** (2.0 / 3.0) * ball_diameter**1.8


def l10_hours(rating_n: float, lobe_load_n, input_rpm: float, z1: int) -> np.ndarray:
    """L10 (h) of the two-lobe bearing at a lobe load (N): each zone (C/P)^3 million revolutions, the two
    zones in series, the rings turning against each other at input_rpm (1 + 2/z1)."""
    P = np.asarray(lobe_load_n, dtype=float)
    with np.errstate(divide="ignore"):
        revolutions = (rating_n / P) ** 3 * 1e6 * ZONES ** (-1.0 / WEIBULL_SLOPE)
    return revolutions / (60.0 * input_rpm * (1.0 + 2.0 / z1))


def load_for_life(rating_n: float, hours: float, input_rpm: float, z1: int) -> float:
    """The lobe load (N) whose L10 is the given hours (the inverse of l10_hours)."""
    revolutions = hours * 60.0 * input_rpm * (1.0 + 2.0 / z1)
    return rating_n * (revolutions / (1e6 * ZONES ** (-1.0 / WEIBULL_SLOPE))) ** (-1.0 / 3.0)


def lobe_load(torque_nm, pitch_radius: float, alpha_rad, cam_force: float = 0.0) -> np.ndarray:
    """The radial force (N) of one lobe on the bearing: half the tangential tooth force T / r times tan(alpha)
    (both lobes share the torque; the flanks' normal at the pressure angle) and the cam's ring force."""
    return 0.5 * np.asarray(torque_nm, dtype=float) * 1e3 / pitch_radius * np.tan(alpha_rad) + cam_force
