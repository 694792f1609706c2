"""A catalogue page of a drive: what it carries, how long its bearing lasts, how stiff it is
(hdcad/MODEL.md 12.5).

Every line names the mechanism that limits it and where its figure comes from: "FE" (a CalculiX model
of this design), "analytic" (a closed form of hdcad.strength), "FE + analytic" (a closed form fed by an
FE result), or "input" (the design file). The anchor catalogue's figures stand beside them, labelled.

The ratings, from the strength figures:

- rated torque: the lower of the torque of infinite flexspline life at Goodman's safety RATED_SAFETY and
  the torque at which the bearing's L10 is `[load] life_hours` at `[load] speed_rpm`;
- repeated peak torque (the starts and stops): Goodman's safety 1 at the roots, at most the momentary peak;
- momentary peak torque (a rare overload): the lowest of the roots' yield, the ratcheting torque over
  OVERLOAD_SAFETY and the buckling torque over OVERLOAD_SAFETY.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .drive import Drive
from .model import catalogue
from .model.face import evaluate_face
from .strength.buckling import cup_buckling_torque
from .strength.fatigue import fatigue_safety, infinite_life_torque, root_load, yield_torque
from .strength.life import dynamic_rating, l10_hours, load_for_life, lobe_load
from .strength.lobe_contact import lobe_in_contact
from .strength.ratcheting import contact_angle, contact_radius, support_of

#: Goodman's safety of the rated torque (infinite life).
RATED_SAFETY = 1.5
#: Safety of the momentary peak against ratcheting and buckling.
OVERLOAD_SAFETY = 2.0
#: The torques (fractions of the [load] peak) the fatigue curve is printed at.
CURVE_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0)
#: The JSON keys of the ratings, in the page's order, with their labels and units.
RATINGS = (
    ("rated_torque_nm", "rated torque", "N m"),
    ("repeated_peak_nm", "repeated peak torque", "N m"),
    ("momentary_peak_nm", "momentary peak torque", "N m"),
    ("ratcheting_torque_nm", "ratcheting torque", "N m"),
    ("buckling_torque_nm", "buckling torque", "N m"),
    ("bearing_l10_h", "wave-generator bearing L10 at the rated torque", "h"),
)
STIFFNESS_KEYS = (
    ("T1_nm", "T1", "N m"), ("T2_nm", "T2", "N m"), ("K1", "K1", "N m/rad"), ("K2", "K2", "N m/rad"),
    ("K3", "K3", "N m/rad"), ("lost_motion_arcmin", "lost motion", "arcmin"),
    ("hysteresis_arcmin", "hysteresis", "arcmin"),
)  # fmt: skip


def cam_force(drive: Drive) -> float:
    """The force (N) of each lobe that ovalizes the flexspline's rim and the bearing's outer race to w0 (MODEL.md
    11.2's ring, both rings)."""
    from .fem.bearing import race_force, rim_force

    return rim_force(drive) + race_force(drive)


def fe_lobe_loads(stiffness: dict | None) -> tuple[np.ndarray, np.ndarray] | None:
    """The loading branch of `hdcad stiffness`'s curve: torques (N m) and the larger lobe's load on the balls
    through the ring (N), or None without it (a summary without the elastic bearing's loads)."""
    if stiffness is None:
        return None
    curve = stiffness["stiffness"]["curve"]
    applied = [p["applied_nm"] for p in curve]
    top = int(np.argmax(applied))
    rows = [(p["applied_nm"], p.get("bearing_lobe_load_n")) for p in curve[: top + 1]]
    if any(load is None for _, load in rows):
        return None
    torque, load = np.array(rows, dtype=float).T
    return torque, load


def _estimate_shape(lobe) -> dict:
    """How the parts stand at the estimate's ratcheting torque (lobe_in_contact, one design), as the FE's peak_shape
    has them: the teeth in contact, their centre weighted by their tangential forces, the openings on the axis."""
    force, at = lobe.force_n[0], lobe.at_rad[0]
    on = np.isfinite(force) & (force > 0)
    deg = np.degrees(at[on])
    first, last, centre = ((float(deg.min()), float(deg.max()), float(np.sum(deg * force[on]) / np.sum(force[on])))
                           if on.any() else (math.nan,) * 3)  # fmt: skip
    return {"cs_opening_mm": float(lobe.cs_opening_mm[0]), "bore_give_mm": float(lobe.fs_give_mm[0]),
            "ball_load_n": float(lobe.ball_load_n[0]), "wind_up_rad": float(lobe.wind_up_rad[0]),
            "teeth_in_contact": int(on.sum()), "first_deg": first, "last_deg": last, "centre_deg": centre}


def build(drive: Drive, folder: Path | None = None, mesh_size: float | None = None, stiffness: dict | None = None,
          buckling_fe: bool = True, ratcheting_fe: bool = False) -> dict:  # fmt: skip
    """The datasheet of a drive (its JSON). folder: where the FE models run (None: the closed forms alone);
    ratcheting_fe: the ratcheting torque from the loaded ring raised until its teeth ride over (hdcad.fem.ratchet)
    instead of the closed form."""
    design, gear, mat, load, s = drive.design, drive.gear, drive.material, drive.design.load, drive.sizes
    geo = drive.geometry
    m = gear.module
    face = evaluate_face(design, design.mesh.vector()[None, :])
    phi_a_deg = float(np.degrees(face.phi_a_face[0]))

    if folder is None:
        concentration = None
        factor = 1.0
    else:
        from .fem.roots import root_concentration

        concentration = root_concentration(drive, Path(folder) / "rim", mesh_size)
        factor = concentration.fatigue_factor
    roots = root_load(geo, gear, mat, s.face_width, phi_a_deg, factor)
    fatigue_source = "FE + analytic" if concentration is not None else "analytic"

    support = support_of(design, s)
    lobe_at_rat = lobe_in_contact(support, gear, geo)
    ratchet_analytic = float(lobe_at_rat.torque_nm[0])
    ratchet_run = None
    if folder is not None and ratcheting_fe:
        from .fem.ratchet import fe_ratcheting

        ratchet_run = fe_ratcheting(drive, Path(folder) / "ratchet")
    ratchet = ratchet_run.torque_nm if ratchet_run is not None else ratchet_analytic
    buckling_closed = cup_buckling_torque(design, s)
    buckling = None
    if folder is not None and buckling_fe:
        from .fem.buckling import cup_buckling

        buckling = cup_buckling(drive, Path(folder) / "buckling")
    buckling_torque = buckling.fe_nm if buckling is not None else buckling_closed

    # the bearing: the lobes' radial load at a torque, its rating, its life
    bearing = support.bearing
    rating = dynamic_rating(bearing.balls, bearing.ball_diameter, bearing.pitch_diameter)
    alpha_c = float(contact_angle(geo, m))
    R_c = float(contact_radius(geo, m))
    cam = cam_force(drive)
    slope = 0.5 * 1e3 / R_c * math.tan(alpha_c)  # N of lobe load per N m
    allowed = load_for_life(rating, load.life_hours, load.speed_rpm, gear.z1)
    fe = fe_lobe_loads(stiffness)
    if fe is None:
        def lobe(T):
            return lobe_load(T, R_c, alpha_c, cam)

        bearing_torque = max(0.0, (allowed - cam) / slope)
    else:
        # the loaded ring's lobe loads (the ring and its teeth through the balls' foundation) and the race's
        # ring force, which the FE ring has not; past the curve's peak torque the closed form's slope
        from .fem.bearing import race_force

        torque, through_ring = fe
        race = race_force(drive)

        def lobe(T):
            return float(np.interp(T, torque, through_ring) + max(0.0, T - torque[-1]) * slope) + race

        ring_allowed = allowed - race
        if ring_allowed <= through_ring[-1]:
            bearing_torque = float(np.interp(ring_allowed, np.maximum.accumulate(through_ring), torque))
        else:
            bearing_torque = float(torque[-1] + (ring_allowed - through_ring[-1]) / slope)
        bearing_torque = max(0.0, bearing_torque)

    fatigue_torque = float(infinite_life_torque(roots, mat, RATED_SAFETY))
    rated = min(fatigue_torque, bearing_torque)
    rated_limit = (f"flexspline fatigue: Goodman's safety {RATED_SAFETY:g} at the tooth roots (infinite life)"
                   if fatigue_torque <= bearing_torque else
                   f"bearing life: L10 {load.life_hours:g} h at {load.speed_rpm:g} rpm")  # fmt: skip
    yielding = float(yield_torque(roots, mat))
    momentary, momentary_limit = min(
        (yielding, f"the tooth roots' yield strength {mat.yield_strength:g} MPa"),
        (ratchet / OVERLOAD_SAFETY, f"ratcheting over a safety of {OVERLOAD_SAFETY:g}"),
        (buckling_torque / OVERLOAD_SAFETY, f"buckling over a safety of {OVERLOAD_SAFETY:g}"),
    )  # fmt: skip
    repeated = min(float(infinite_life_torque(roots, mat, 1.0)), momentary)
    repeated_limit = ("flexspline fatigue: Goodman's safety 1 at the tooth roots" if repeated < momentary
                      else "the momentary peak torque")  # fmt: skip
    l10 = float(l10_hours(rating, lobe(rated), load.speed_rpm, gear.z1))

    sheet = {
        "name": drive.name,
        "rated_torque_nm": rated,
        "repeated_peak_nm": repeated,
        "momentary_peak_nm": momentary,
        "ratcheting_torque_nm": ratchet,
        "buckling_torque_nm": buckling_torque,
        "fatigue_safety": {
            "rated": float(fatigue_safety(roots, load.rated_torque, mat)),
            "peak": float(fatigue_safety(roots, load.peak_torque, mat)),
            "curve": [[f * load.peak_torque, float(fatigue_safety(roots, f * load.peak_torque, mat))]
                      for f in CURVE_FRACTIONS],
        },  # fmt: skip
        "bearing_l10_h": l10,
        "limits": {
            "rated_torque_nm": rated_limit,
            "repeated_peak_nm": repeated_limit,
            "momentary_peak_nm": momentary_limit,
            "ratcheting_torque_nm": "the teeth ride over: wound up, the lobe's teeth ride out one by one",
            "buckling_torque_nm": "torsional buckling of the cup",
            "bearing_l10_h": "rolling fatigue of the wave-generator bearing (ISO 281)",
        },
        "sources": {
            "rated_torque_nm": fatigue_source if fatigue_torque <= bearing_torque else (
                "analytic" if fe is None else "FE + analytic"),
            "repeated_peak_nm": fatigue_source,
            "momentary_peak_nm": fatigue_source if momentary == yielding else (
                "FE" if (momentary_limit.startswith("buckling") and buckling is not None)
                or (momentary_limit.startswith("ratcheting") and ratchet_run is not None) else "analytic"),
            "ratcheting_torque_nm": "FE" if ratchet_run is not None else "analytic",
            "buckling_torque_nm": "FE" if buckling is not None else "analytic",
            "bearing_l10_h": "analytic" if fe is None else "FE + analytic",
        },
        "load": {"rated_torque_nm": load.rated_torque, "peak_torque_nm": load.peak_torque,
                 "speed_rpm": load.speed_rpm, "life_hours": load.life_hours, "source": "input"},
        "details": {
            "phi_a_face_deg": phi_a_deg,
            "teeth_sharing_a_lobe": max(1.0, phi_a_deg * gear.z1 / 360.0),
            "root_stress_concentration": concentration.stress_concentration if concentration else 1.0,
            "notch_sensitivity": concentration.notch_sensitivity if concentration else None,
            "fatigue_notch_factor": factor,
            "fe_root_range_mpa": concentration.fe_range_mpa if concentration else None,
            "root_sigma_major_mpa": float(roots.sigma_major), "root_sigma_minor_mpa": float(roots.sigma_minor),
            "tooth_root_mpa_per_nm": float(roots.lewis_per_nm), "rim_shear_mpa_per_nm": roots.shear_per_nm,
            "fatigue_torque_nm": fatigue_torque, "bearing_torque_nm": bearing_torque, "yield_torque_nm": yielding,
            "contact_angle_deg": math.degrees(alpha_c), "contact_radius_mm": R_c, "working_depth_mm": float(geo.h0) * m,
            "ride_over_lobe_load_n": float(lobe_at_rat.lobe_load_n[0]),
            "ratcheting_estimate": _estimate_shape(lobe_at_rat),
            "bearing_rating_n": rating, "cam_force_n": cam, "lobe_load_at_rated_n": float(lobe(rated)),
            "lobe_load_source": "closed form" if fe is None else "FE (hdcad stiffness) + the race's ring force",
            "closed_form_lobe_load_at_rated_n": float(lobe_load(rated, R_c, alpha_c, cam)),
            "buckling_closed_form_nm": buckling_closed,
            "ratcheting_analytic_nm": ratchet_analytic,
            "ratcheting_fe": ratchet_run.to_json() if ratchet_run is not None else None,
            "buckling_fe": buckling.to_json() if buckling is not None else None,
            "material": {"tensile_strength": mat.tensile_strength, "yield_strength": mat.yield_strength,
                         "fatigue_strength": mat.fatigue_strength},
        },  # fmt: skip
        "stiffness": None,
        "anchor": {"source": catalogue.SOURCE, "series": list(catalogue.SERIES),
                   **{k: list(v) for k, v in catalogue.ANCHORS.items()}},  # fmt: skip
    }
    if stiffness is not None:
        st = stiffness["stiffness"]
        sheet["stiffness"] = {key: st[key] for key, _, _ in STIFFNESS_KEYS} | {"source": "FE"}
    return sheet


def _along(run: dict) -> str:
    """The estimate's wind-up at its peak and its torque along the FE's curve, where the run has them."""
    low, high = run.get("estimate_along") or (math.nan, math.nan)
    if not (math.isfinite(low) and math.isfinite(high)):
        return ""
    return (f" at {run['estimate_rotation_rad'] * 1e3:.2f} mrad; at the FE's rotations up to its peak the estimate"
            f" carries {low:.2f} to {high:.2f} times its torque")


def _figure(value: float | None, unit: str) -> str:
    if value is None:
        return "-"
    if unit == "N m/rad":
        return f"{value:.3g}"
    if unit == "arcmin":
        return f"{value:.2f}"
    return f"{value:,.0f}" if abs(value) >= 100 else f"{value:.3g}"


def anchor_text(key: str, unit: str) -> str:
    values = catalogue.ANCHORS.get(key)
    if values is None:
        return "-"
    return " / ".join(_figure(v, unit) for v in values)


def lines(sheet: dict) -> list[str]:
    """The page as text: a line per figure with its limit and source, the anchor beside it."""
    series = " / ".join(catalogue.SERIES)
    out = [f"{sheet['name']}: datasheet (hdcad/MODEL.md 12); beside it {series}, {catalogue.SOURCE}"]
    for key, label, unit in RATINGS:
        value = sheet[key]
        ratio = ""
        anchor = catalogue.ANCHORS.get(key)
        if anchor and anchor[0]:
            ratio = f", x{value / anchor[0]:.2f} of {catalogue.SERIES[0]}"
        out.append(f"  {label}: {_figure(value, unit)} {unit} [{sheet['sources'][key]}; {sheet['limits'][key]}]"
                   f" | {series}: {anchor_text(key, unit)} {unit}{ratio}")  # fmt: skip
    f = sheet["fatigue_safety"]
    load = sheet["load"]
    out.append(f"  torque of infinite flexspline life at Goodman's safety {RATED_SAFETY:g}:"
               f" {_figure(sheet['details']['fatigue_torque_nm'], 'N m')} N m; the bearing's L10 of"
               f" {load['life_hours']:g} h at {load['speed_rpm']:g} rpm: {_figure(sheet['details']['bearing_torque_nm'], 'N m')} N m")
    out.append(f"  fatigue safety (Goodman, tooth roots): {f['rated']:.2f} at {load['rated_torque_nm']:g} N m,"
               f" {f['peak']:.2f} at {load['peak_torque_nm']:g} N m ([load], input); against torque: "
               + ", ".join(f"{t:g} N m {n:.2f}" for t, n in f["curve"]))  # fmt: skip
    st = sheet["stiffness"]
    if st is None:
        out.append("  stiffness, lost motion, hysteresis: not computed here (hdcad stiffness; report --stiffness)")
    else:
        out.append("  stiffness [FE]: " + ", ".join(f"{label} {_figure(st[key], unit)} {unit}"
                                                    f" ({anchor_text(key, unit)})" for key, label, unit in STIFFNESS_KEYS))  # fmt: skip
    d = sheet["details"]
    k = ("K_t %.2f from the rim model, q %.2f, K_f %.2f" % (d["root_stress_concentration"], d["notch_sensitivity"],
         d["fatigue_notch_factor"]) if d["fe_root_range_mpa"] is not None else
         "ring theory without the roots' concentration (no rim model ran: --no-fe)")  # fmt: skip
    out.append(f"  roots: {k}; Phi_a over the face {d['phi_a_face_deg']:.2f} deg, {d['teeth_sharing_a_lobe']:.1f} teeth"
               f" share a lobe")
    b = d["buckling_fe"]
    out.append(f"  ratcheting: flank angle {d['contact_angle_deg']:.1f} deg at R_c {d['contact_radius_mm']:.3f} mm, the"
               f" lobe's radial push {d['ride_over_lobe_load_n']:,.0f} N at its ride-over; bearing C_r"
               f" {d['bearing_rating_n']:,.0f} N"
               f" (ISO 281), lobe load {d['lobe_load_at_rated_n']:,.0f} N at the rated torque ({d['lobe_load_source']}"
               + (f"; closed form {d['closed_form_lobe_load_at_rated_n']:,.0f} N" if d["lobe_load_source"] != "closed form"
                  else "") + "); buckling closed form"
               f" {d['buckling_closed_form_nm']:,.0f} N m" + (f", FE {b['fe_nm']:,.0f} N m ({100 * b['agreement']:+.1f} %)"
                                                              if b else ""))  # fmt: skip
    e = d["ratcheting_estimate"]
    out.append(f"  ratcheting estimate: at {e['wind_up_rad'] * 1e3:.2f} mrad, {e['teeth_in_contact']} teeth in contact from"
               f" {e['first_deg']:+.0f} to {e['last_deg']:+.0f} deg (centre {e['centre_deg']:+.1f} deg); on the major axis"
               f" the circular spline opens {e['cs_opening_mm'] * 1e3:.0f} um, the bore gives"
               f" {e['bore_give_mm'] * 1e3:.0f} um; the most loaded ball {e['ball_load_n']:,.0f} N")  # fmt: skip
    r = d.get("ratcheting_fe")
    if r is not None:
        how = "its peak" if r["passed_peak"] else "the last converged increment: equilibrium lost"
        out.append(f"  ratcheting by FE: {r['torque_nm']:,.0f} N m at {r['rotation_rad'] * 1e3:.2f} mrad ({how},"
                   f" {r['teeth_in_contact']} teeth in contact, the flanks' normal forces carry"
                   f" {r['flank_torque_nm']:,.0f} N m of it); analytic {d['ratcheting_analytic_nm']:,.0f} N m"
                   f" ({100 * r['agreement']:+.1f} %)" + _along(r))  # fmt: skip
        if r.get("beyond_refined"):
            out.append(f"  ratcheting by FE: {r['beyond_refined']} teeth in contact at the peak lie outside the sectors"
                       f" whose tooth tops are meshed at {r['tip_size_mm']:g} mm: their corners are held less closely")
        if r.get("peak_before_fine"):
            out.append("  ratcheting by FE: the peak came before the turn's short increments: it is found to the longer ones"
                       " only")
        s = r.get("peak_shape")
        if s is not None:
            out.append(f"  at the FE's peak, on the major axis: the circular spline opens {s['cs_opening_mm'] * 1e3:.0f} um,"
                       f" the bore gives {s['bore_give_mm'] * 1e3:.0f} um (of the working depth's"
                       f" {d['working_depth_mm'] * 1e3:.0f} um); a lobe's flanks push {s['radial_n']:,.0f} N out and"
                       f" {s['tangential_n']:,.0f} N round, from {s['first_deg']:+.0f} to {s['last_deg']:+.0f} deg"
                       f" (centre {s['centre_deg']:+.1f} deg); depth left at the most loaded tooth"
                       f" {s['tip_overlap_mm'] * 1e3:.0f} um, at the least {s['least_overlap_mm'] * 1e3:.0f} um")  # fmt: skip
            if all(math.isfinite(x.get(k, math.nan)) for x, k in ((s, "ball_load_n"), (r, "foundation_ball_load_n"))):
                out.append(f"  ratcheting by FE: the most loaded ball carries {s['ball_load_n']:,.0f} N at the peak; the"
                           f" balls' foundation is their secant at {r['foundation_ball_load_n']:,.0f} N")  # fmt: skip
        if math.isfinite(r.get("rings_scale", math.nan)):
            out.append(f"  ratcheting by FE: the estimate's rings under the FE's flank forces at its peak (friction in)"
                       f" ride over at {r['rings_scale']:.2f} times them, {r['rings_nm']:,.0f} N m, at the tooth at"
                       f" {r['rings_at_deg']:+.1f} deg")  # fmt: skip
    return out


def markdown(sheet: dict) -> str:
    """The page as a Markdown table (summary.md and `hdcad datasheet -o`)."""
    series = " / ".join(catalogue.SERIES)
    rows = [f"| figure | {sheet['name']} | limited by | source | {series} |", "| --- | --- | --- | --- | --- |"]
    for key, label, unit in RATINGS:
        rows.append(f"| {label} | {_figure(sheet[key], unit)} {unit} | {sheet['limits'][key]} | {sheet['sources'][key]}"
                    f" | {anchor_text(key, unit)} {unit} |")  # fmt: skip
    d = sheet["details"]
    rows.append(f"| torque of infinite life at Goodman's safety {RATED_SAFETY:g} | {_figure(d['fatigue_torque_nm'], 'N m')} N m |"
                f" flexspline fatigue at the tooth roots | {sheet['sources']['repeated_peak_nm']} | - |")
    f = sheet["fatigue_safety"]
    rows.append(f"| fatigue safety at {sheet['load']['rated_torque_nm']:g} / {sheet['load']['peak_torque_nm']:g} N m |"
                f" {f['rated']:.2f} / {f['peak']:.2f} | Goodman at the tooth roots | {sheet['sources']['repeated_peak_nm']} | - |")
    if sheet["stiffness"] is not None:
        for key, label, unit in STIFFNESS_KEYS:
            rows.append(f"| {label} | {_figure(sheet['stiffness'][key], unit)} {unit} | the loaded drive's wind-up | FE |"
                        f" {anchor_text(key, unit)} {unit} |")  # fmt: skip
    return "\n".join(rows) + "\n"
