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
MOMENTARY_PEAK_NM = 332.0
#: The datasheet's anchors: each figure of the two series of the size-25 ratio-80 drive, the cup-type CSG (the
#: high-torque series) and CSF (the standard one); None where a series' table gives none.
SERIES = ("CSG-25-80", "CSF-25-80")
ANCHORS = {
    "rated_torque_nm": (82.0, None),
    "repeated_peak_nm": (178.0, None),
    "momentary_peak_nm": (332.0, None),
    "ratcheting_torque_nm": (880.0, 680.0),
    "buckling_torque_nm": (1700.0, 1000.0),
    "bearing_l10_h": (10000.0, 7000.0),
    "T1_nm": (14.0, None), "T2_nm": (48.0, None),
    "K1": (3.1e4, None), "K2": (5.0e4, None), "K3": (5.7e4, None),
    "lost_motion_arcmin": (1.0, None),
}  # fmt: skip
#: Lost motion of precision drives: under this (arcmin).
LOST_MOTION_ARCMIN = 1.0


def rotation(torque_nm: float) -> float:
    """The catalogue's three-segment wind-up (rad) at a torque (N m), through the origin."""
    t = abs(torque_nm)
    r = min(t, T1_NM) / K1 + min(max(t - T1_NM, 0.0), T2_NM - T1_NM) / K2 + max(t - T2_NM, 0.0) / K3
    return r if torque_nm >= 0 else -r
