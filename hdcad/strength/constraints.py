"""The strength constraints of the optimizers: g9 (ratcheting) and g10 (fatigue at the rated torque), by the
closed forms on whole populations (hdcad/MODEL.md 6 and 12)."""

from __future__ import annotations


import numpy as np

from ..model.design import Design, DesignError


def strength_columns(design: Design):
    """The function (geometry, Phi_a rad) -> (ratcheting torque N m, Goodman's safety at the rated torque) of
    designs like this one (its bearing, cup, material and load; the circular spline's ring each design's own
    where the file leaves its outer diameter to the default), or None where its criteria set neither limit.

    g10 needs the roots' fatigue notch factor ([material] root_fatigue_factor, which hdcad.fem.roots fills in from
    the rim model of the design file: the population's designs share it)."""
    crit = design.criteria
    if not crit.strength:
        return None
    from dataclasses import replace

    from ..model.sizes import cad_sizes, cad_table, cs_outer_default
    from .fatigue import fatigue_safety, root_load
    from .ratcheting import ratcheting_torque, support_of

    sizes = cad_sizes(design)
    support = support_of(design, sizes)
    # a circular spline the file leaves unsized is each design's own, as its solids and its datasheet have it
    own_ring = "cs_outer_diameter" not in cad_table(design)
    gear, mat, load = design.gear, design.material, design.load
    factor = mat.root_fatigue_factor
    if crit.min_fatigue_safety > 0 and factor is None:
        raise DesignError(f"criteria.min_fatigue_safety = {crit.min_fatigue_safety:g}: needs the roots' fatigue notch"
                          f" factor of the rim model (hdcad.fem.roots.with_root_factor; the command line fills it in)")

    def columns(geometry, phi_a_rad):
        n = np.shape(geometry.w0)
        ring = replace(support, cs_outer_radius=cs_outer_default(geometry.rf2, gear.bore_diameter) / 2) if own_ring else support
        ratchet = ratcheting_torque(ring, gear, geometry) if crit.min_ratcheting_torque > 0 else np.full(n, np.nan)
        safety = np.full(n, np.nan)
        if crit.min_fatigue_safety > 0:
            roots = root_load(geometry, gear, mat, sizes.face_width, np.degrees(phi_a_rad), factor)
            safety = fatigue_safety(roots, load.rated_torque, mat)
        return np.broadcast_to(ratchet, n), np.broadcast_to(safety, n)

    return columns


__all__ = ["strength_columns"]
