"""The anchor catalogue: a commercial drive of the XB60's size, for comparison only.

The closest commercial tooth to the XB60 is a size-25 cup-type strain wave gear at ratio 80
(pitch diameter 63.5 mm, 160 teeth, module 0.397). Its catalogue's figures, as the catalogue
defines them: the wind-up with the wave generator locked as three line segments (slopes K1 up to
T1, K2 up to T2, K3 beyond), the rated torque at 2,000 rpm and the repeated peak torque. hdcad
never tunes its models to them; it prints how far it lands.
"""

from __future__ import annotations

#: Where the figures come from, as every plot and table labels them.
SOURCE = "a commercial size-25 ratio-80 drive (catalogue)"
T1_NM, T2_NM = 14.0, 48.0
K1, K2, K3 = 3.1e4, 5.0e4, 5.7e4  # N m/rad
RATED_TORQUE_NM = 82.0
REPEATED_PEAK_NM = 178.0
#: Lost motion of precision drives: under this (arcmin).
LOST_MOTION_ARCMIN = 1.0


def rotation(torque_nm: float) -> float:
    """The catalogue's three-segment wind-up (rad) at a torque (N m), through the origin."""
    t = abs(torque_nm)
    r = min(t, T1_NM) / K1 + min(max(t - T1_NM, 0.0), T2_NM - T1_NM) / K2 + max(t - T2_NM, 0.0) / K3
    return r if torque_nm >= 0 else -r
