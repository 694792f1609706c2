"""Ratcheting by the lobe in contact: each tooth's load from its own closure as the output winds up (hdcad/MODEL.md
12.1).

The flexspline turns against the held circular spline by the wind-up phi. Each tooth of a lobe closes its
working flank when phi passes its no-load gap (the turn that closes its profile clearance, MODEL.md 4), and then
carries the tangential force

    F_i = k_m (R_c (phi - gap_i) + t_i - s_i tan alpha_c)

with k_m the tooth pair's mesh stiffness, s_i the two rings' radial separation at the tooth (which opens its
flank by s tan alpha_c) and t_i their relative tangential displacement there (the flexspline's less the
circular spline's, in the torque's sense), both linear in every tooth's force through the rings' Fourier series
of hdcad.strength.ratcheting. Each tooth pushes the parts apart by F_i tan(alpha_c - rho). A tooth rides out when
its separation reaches its no-load depth less the reach of the two tips' rounds; its load passes to the others.
The path is piecewise linear in phi between events (a tooth closes, opens, or rides out), which are found
exactly; the ratcheting torque is the largest torque 2 R_c sum F_i on the path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from ..model.angular import lobe_teeth
from . import ratcheting
from .ratcheting import Support, contact_angle, contact_radius

#: The tips' rounds, in modules: an arc tangent to the flank and the tip circle at each tip corner of both parts
#: (a broken tip edge). Where the two rounds meet, the contact's normal turns from the flanks' towards radial and
#: a tooth can no longer hold its load: it rides out when the overlap left is their reach (lobe_in_contact).
TIP_ROUND = 0.05
#: The tooth pair's mesh stiffness per face width along the line of action, N/(mm um): ISO 6336-1's single
#: stiffness c' of solid steel spur gears of a standard basic rack. Halving it moves the torque by under 3 %.
MESH_STIFFNESS = 14.0
#: Events (a tooth closes, opens or rides out) on a lobe's path, at most, per tooth.
EVENTS_PER_TOOTH = 20
#: The foundation's fixed point: the most loaded ball's relative change on the last pass. The torque goes as about
#: Q^(1/20), so it is then within 0.05 %; each pass, stepping to the fixed point of the next pass's power law in Q,
#: cuts Q's error by far more than the tenfold of a plain pass.
BALL_LOAD_TOLERANCE = 1e-2
#: Passes of that fixed point, at most.
PASSES = 30


@nb.njit(cache=True)
def _mode_tables(at, m, modes):
    """cos and sin of n psi_i for the even modes n = 2, 4, ... 2 modes, (m, modes) each, by the angle-sum
    recurrence: the rings' tables of cos n (psi_i - psi_j) are their products (_add_ring)."""
    cos_t = np.empty((m, modes))
    sin_t = np.empty((m, modes))
    for i in range(m):
        c1, s1 = math.cos(2.0 * at[i]), math.sin(2.0 * at[i])
        c, s = c1, s1
        for q in range(modes):
            cos_t[i, q] = c
            sin_t[i, q] = s
            c, s = c * c1 - s * s1, s * c1 + c * s1
    return cos_t, sin_t


@nb.njit(cache=True)
def _add_ring(cos_t, sin_t, m, R, EI, k, EA, z, wedge, S, T):
    """Add one ring's separation S and relative tangential displacement T at the teeth (mm per N of tangential
    force at each tooth, with its radial push wedge times it) to S and T: the Fourier series of
    hdcad.strength.ratcheting.ring_opening over the even modes, the displacement read at the contact radius z off
    the ring's middle radius R and the loads acting there (each brings 1 - (n^2 - 1) z / R to mode n).

    Mode n's terms in cos n (psi_i - psi_j) and sin n (psi_i - psi_j) split into products of the teeth's own
    cos n psi and sin n psi, so each sum over the modes is a matrix product."""
    modes = cos_t.shape[1]
    hoop = 1.0 / (math.pi * R * (EA / R**2 + k))
    bend = np.empty(modes)  # each mode's coefficient of the radial load's opening, C_n
    cross = np.empty(modes)  # of the tangential load's opening and the radial load's turn, C_n f_n / n
    turn = np.empty(modes)  # of the tangential load's turn, C_n f_n^2 / n^2
    for q in range(modes):
        n = 2.0 * (q + 1)
        bend[q] = 2.0 * R**3 / (math.pi * (EI * (n * n - 1.0) ** 2 + k * R**4))
        f = 1.0 - (n * n - 1.0) * z / R
        cross[q] = bend[q] * f / n
        turn[q] = cross[q] * f / n
    c, s = cos_t[:m], sin_t[:m]
    ct, st = np.ascontiguousarray(c.T), np.ascontiguousarray(s.T)
    # sum_n C_n cos n (psi_i - psi_j), sum_n c_n sin n (psi_i - psi_j), the turn's like the first
    wr = (c * bend) @ ct + (s * bend) @ st
    wt = (s * cross) @ ct - (c * cross) @ st
    vt = (c * turn) @ ct + (s * turn) @ st
    # the radial load's turn is minus the tangential load's opening (Maxwell); T is the flexspline's displacement
    # less the circular spline's: each ring's own enters with a minus
    for i in range(m):
        for j in range(m):
            S[i, j] += (hoop + wr[i, j]) * wedge + wt[i, j]
            T[i, j] -= vt[i, j] - wt[i, j] * wedge


#: A tooth's force (N), closure and separation past its limit (mm) counted as 0 when the contact is made consistent.
FORCE_TOLERANCE_N, GAP_TOLERANCE_MM = 1e-9, 1e-12
#: Changes of the teeth in contact that update the inverse of their closures' matrix before it is formed afresh.
REFRESH = 32


@nb.njit(cache=True)
def _invert(MT, idx, k, G):
    """G[:k, :k]: the inverse of M on the teeth idx[:k] (MT = M transposed)."""
    sub = np.empty((k, k))
    for r in range(k):
        for c in range(k):
            sub[r, c] = MT[idx[c], idx[r]]
    G[:k, :k] = np.linalg.inv(sub)


@nb.njit(cache=True)
def _join(MT, ST, idx, k, G, MA, SA, active, where, j):
    """Tooth j joins the k teeth idx[:k] in contact: G, their matrix's inverse, bordered by its row and column
    (MT, ST: M and S transposed; MA, SA: their columns of the teeth in contact, a row each; active, where: each
    tooth's contact and row). Returns the new count."""
    gu = np.zeros(k)  # G M[A, j]
    vg = np.zeros(k)  # M[j, A] G
    for r in range(k):
        mj = MT[j, idx[r]]  # M[idx[r], j]
        for c in range(k):
            vg[c] += MA[r, j] * G[r, c]
        for c in range(k):
            gu[c] += G[c, r] * mj
    s = MT[j, j]
    for r in range(k):
        s -= MA[r, j] * gu[r]
    for r in range(k):
        g = gu[r] / s
        for c in range(k):
            G[r, c] += g * vg[c]
        G[r, k] = -g
        G[k, r] = -vg[r] / s
    G[k, k] = 1.0 / s
    idx[k] = j
    MA[k, :] = MT[j, :]
    SA[k, :] = ST[j, :]
    active[j] = True
    where[j] = k
    return k + 1


@nb.njit(cache=True)
def _leave(idx, k, G, MA, SA, active, where, j):
    """Tooth j leaves the k teeth in contact: moved to the last row, then cut from G (_join's arrays). Returns the
    new count."""
    p = where[j]
    last = k - 1
    if p != last:
        idx[p], idx[last] = idx[last], idx[p]
        for r in range(k):
            G[r, p], G[r, last] = G[r, last], G[r, p]
        for c in range(k):
            G[p, c], G[last, c] = G[last, c], G[p, c]
        for c in range(MA.shape[1]):
            MA[p, c], MA[last, c] = MA[last, c], MA[p, c]
            SA[p, c], SA[last, c] = SA[last, c], SA[p, c]
        where[idx[p]] = p
    pivot = G[last, last]
    for r in range(last):
        g = G[r, last] / pivot
        for c in range(last):
            G[r, c] -= g * G[last, c]
    active[j] = False
    where[j] = -1
    return last


@nb.njit(cache=True)
def _path(M, S, gap, limit, Rc, m, force, curve):
    """The lobe's path in the wind-up: the largest torque's sum of tangential forces (N), its wind-up (rad), the
    forces then (into force); curve (k, 2), if it has rows, takes the (wind-up, force sum) just after and just
    before each event, NaN after the last. NaN where the events run out before the lobe rides over.

    At each wind-up the contact is made consistent first (a ride-out moves every other tooth's force at once):
    a tooth in contact whose force is negative opens, one past its limit rides out, one out of contact whose
    closure is positive closes, one change at a time, until none is left; then the stretch to the next event is
    linear in phi. The forces on the teeth in contact A are phi a - b, M_AA a = R_c, M_AA b = R_c gap_A, with the
    inverse of M_AA updated as each tooth joins or leaves; every tooth's separation and closure follow from
    M and S times a and b."""
    active = np.zeros(m, dtype=np.bool_)
    out = np.zeros(m, dtype=np.bool_)
    eligible = np.zeros(m, dtype=np.bool_)
    for i in range(m):
        eligible[i] = np.isfinite(gap[i]) and limit[i] > 0.0
    MT, ST = np.ascontiguousarray(M.T), np.ascontiguousarray(S.T)
    idx = np.zeros(m, dtype=np.int64)  # the teeth in contact, idx[:k], in the order of G's rows
    where = np.full(m, -1)  # each tooth's row of G, -1 out of contact
    G = np.zeros((m, m))
    MA, SA = np.zeros((m, m)), np.zeros((m, m))  # row r: the column of M, of S, of tooth idx[r]
    k, changes = 0, 0
    phi = 0.0
    best, best_phi = 0.0, 0.0
    a, b = np.zeros(m), np.zeros(m)  # every tooth's force phi a - b (0 out of contact)
    a_in, b_in = np.zeros(m), np.zeros(m)  # the same on idx[:k]
    Ma, Mb, Sa, Sb = np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m)  # M a, M b, S a, S b
    curve[:, :] = np.nan
    step = 0
    ended = False
    for _ in range(EVENTS_PER_TOOTH * m + 1):
        if changes >= REFRESH:
            _invert(MT, idx, k, G)
            changes = 0
        a[:] = 0.0
        b[:] = 0.0
        for r in range(k):
            sa, sb = 0.0, 0.0
            for c in range(k):
                sa += G[r, c]
                sb += G[r, c] * gap[idx[c]]
            a_in[r], b_in[r] = Rc * sa, Rc * sb
            a[idx[r]], b[idx[r]] = a_in[r], b_in[r]
        Ma[:] = 0.0
        Mb[:] = 0.0
        Sa[:] = 0.0
        Sb[:] = 0.0
        for r in range(k):
            ar, br = a_in[r], b_in[r]
            for i in range(m):
                Ma[i] += MA[r, i] * ar
                Mb[i] += MA[r, i] * br
                Sa[i] += SA[r, i] * ar
                Sb[i] += SA[r, i] * br
        # consistency at this phi: the most negative force opens, else the first past its limit rides out, else the
        # most closed tooth out of contact closes
        worst, worst_f = -1, -FORCE_TOLERANCE_N
        rider = -1
        for i in range(m):
            if active[i]:
                f = phi * a[i] - b[i]
                if f < worst_f:
                    worst, worst_f = i, f
                if rider < 0 and phi * Sa[i] - Sb[i] > limit[i] + GAP_TOLERANCE_MM:
                    rider = i
        change = worst if worst >= 0 else rider
        if change >= 0:
            out[change] = worst < 0
            k = _leave(idx, k, G, MA, SA, active, where, change)
            changes += 1
            continue
        joiner, most = -1, GAP_TOLERANCE_MM
        for i in range(m):
            if eligible[i] and not active[i] and not out[i]:
                closure = Rc * (phi - gap[i]) - (phi * Ma[i] - Mb[i])
                if closure > most:
                    joiner, most = i, closure
        if joiner >= 0:
            k = _join(MT, ST, idx, k, G, MA, SA, active, where, joiner)
            changes += 1
            continue
        total = 0.0
        for r in range(k):
            total += phi * a_in[r] - b_in[r]
        if step < curve.shape[0]:  # the stretch's start: the torque just after the last event
            curve[step, 0] = phi
            curve[step, 1] = total
        step += 1
        if best > 0.0 and total < 0.3 * best:  # the lobe has ridden over: what stays in mesh carries a fraction
            ended = True
            break
        # on this stretch F = phi a - b, a closed tooth's closure phi ca - cb, the separation phi sa - sb
        nxt, kind, who = math.inf, -1, -1
        for i in range(m):
            if active[i]:
                if a[i] < 0.0:
                    t = b[i] / a[i]
                    if phi < t < nxt:
                        nxt, kind, who = t, 1, i
                if Sa[i] > 0.0:
                    t = max((limit[i] + Sb[i]) / Sa[i], phi)
                    if t < nxt:
                        nxt, kind, who = t, 2, i
            elif eligible[i] and not out[i]:
                ca, cb = Rc - Ma[i], Rc * gap[i] - Mb[i]
                if ca > 0.0:
                    t = max(cb / ca, phi)
                    if t < nxt:
                        nxt, kind, who = t, 0, i
        if kind < 0:
            ended = True  # nothing more closes, opens or rides out
            break
        total = 0.0
        for r in range(k):
            total += nxt * a_in[r] - b_in[r]
        if step < curve.shape[0]:
            curve[step, 0] = nxt
            curve[step, 1] = total
        step += 1
        if total > best:
            best, best_phi = total, nxt
            for i in range(m):
                force[i] = nxt * a[i] - b[i] if active[i] else 0.0
        phi = nxt
        if kind == 0:
            k = _join(MT, ST, idx, k, G, MA, SA, active, where, who)
        else:
            out[who] = kind == 2
            k = _leave(idx, k, G, MA, SA, active, where, who)
        changes += 1
    if not ended:
        return math.nan, math.nan
    return best, best_phi


#: The columns of a design's row of lobe_in_contact's kernel (_ring_rows).
(ROW_RC, ROW_ALPHA, ROW_FRICTION, ROW_REACH, ROW_KM, ROW_CS_R, ROW_CS_EI, ROW_CS_EA, ROW_FS_R, ROW_FS_EI, ROW_FS_EA,
 ROW_APPROACH, ROW_SPACING) = range(13)  # fmt: skip


@nb.njit(cache=True)
def _kept_teeth(at, depth, gap, count, reach):
    """The lobe's teeth that can carry load (their flanks close within half a pitch, their tips reach past the
    rounds): polar angles, gaps and the separations (mm) at which they ride out."""
    keep = np.flatnonzero(np.isfinite(gap[:count]) & (depth[:count] > reach))
    return at[keep], gap[keep], depth[keep] - reach


@nb.njit(cache=True)
def _ring(cos_t, sin_t, m, row, ring):
    """One ring's (S, T) at the teeth (_add_ring): ring = (middle radius R, E I, foundation k (0: free), E A) of
    _ring_constants; the teeth's contact at R_c, the radial pushes by the row's wedge."""
    R, EI, k, EA = ring
    S, T = np.zeros((m, m)), np.zeros((m, m))
    _add_ring(cos_t, sin_t, m, R, EI, k, EA, row[ROW_RC] - R, math.tan(row[ROW_ALPHA] - row[ROW_FRICTION]), S, T)
    return S, T


@nb.njit(cache=True)
def _ring_constants(row, Q):
    """The two rings' (R, E I, foundation, E A): the circular spline's, free, and the rim's with the race on the
    balls' secant foundation k_w (N/mm^2) at the most loaded ball's load Q (N)."""
    k_w = Q ** (1.0 / 3.0) / (row[ROW_APPROACH] * row[ROW_SPACING])
    return (row[ROW_CS_R], row[ROW_CS_EI], 0.0, row[ROW_CS_EA]), (row[ROW_FS_R], row[ROW_FS_EI], k_w, row[ROW_FS_EA])


@nb.njit(cache=True)
def _system(S, T, row):
    """M of the teeth's closures, M F = R_c (phi - gap) on the teeth in contact: the teeth's own compliance 1/k_m,
    the flanks opened by the separation (tan alpha_c S), less the rings' tangential displacement T."""
    M = math.tan(row[ROW_ALPHA]) * S - T
    for i in range(S.shape[0]):
        M[i, i] += 1.0 / row[ROW_KM]
    return M


@nb.njit(cache=True, parallel=True)
def _lobes(teeth_at, teeth_depth, teeth_gap, teeth_count, ring, modes, out_scalars, out_at, out_force, out_curve):
    """lobe_in_contact's kernel over designs: their lobes' teeth at no load (angular.lobe_teeth's arrays), ring
    (n, 13) their rows (ROW_*); out_scalars (n, 7): the peak's force
    sum (N), wind-up (rad), ball load Q (N), the lobe's radial load (N), the foremost tooth's angle (rad), and at
    the tooth nearest the axis the circular spline's opening and the rim's give (mm); out_curve (n, k, 2): each
    design's path (_path; k = 0 leaves it out); modes: the rings' even modes."""
    for d in nb.prange(ring.shape[0]):
        row = ring[d]
        if teeth_count[d] < 0 or not np.all(np.isfinite(row)) or row[ROW_ALPHA] <= row[ROW_FRICTION]:
            out_scalars[d, :] = np.nan  # no outline, or teeth that cannot be wedged apart
            continue
        at, gap, limit = _kept_teeth(teeth_at[d], teeth_depth[d], teeth_gap[d], teeth_count[d], row[ROW_REACH])
        m = at.size
        cos_t, sin_t = _mode_tables(at, m, modes)
        Q = 5e3
        used = Q
        force = np.zeros(m)
        best, phi = 0.0, 0.0
        S_cs, T_cs = _ring(cos_t, sin_t, m, row, _ring_constants(row, Q)[0])
        S_fs = np.zeros((m, m))
        for _ in range(PASSES):  # the balls' secant foundation at the most loaded ball's load, to its fixed point
            rim = _ring_constants(row, Q)[1]
            k_w = rim[2]  # (the fixed point's next Q below)
            S_fs, T_fs = _ring(cos_t, sin_t, m, row, rim)
            S = S_cs + S_fs
            best, phi = _path(_system(S, T_cs + T_fs, row), S, gap, limit, row[ROW_RC], m, force, out_curve[d])
            used = Q
            give = np.max(S_fs @ force) if m else 0.0  # the rim's largest give under the peak's loads
            # at most the lobe's load: where the balls' foundation is stiffer than the rim spreads, the ball under the
            # load takes it alone (ratcheting.ride_over)
            lobe_load = math.tan(row[ROW_ALPHA] - row[ROW_FRICTION]) * best
            Q_new = min(max(k_w * row[ROW_SPACING] * give, 1e-9), max(lobe_load, 1e-9))
            done = not np.isfinite(best) or abs(Q_new / Q - 1.0) < BALL_LOAD_TOLERANCE
            # the next pass's load goes as about Q^(1/12) (ratcheting.BALL_LOAD_TOLERANCE): step to that law's fixed
            # point, Q_new (Q_new / Q)^(1/11), rather than to Q_new
            Q = Q_new * (Q_new / Q) ** (1.0 / 11.0)
            if done:
                break
        Q = used  # the load whose secant the path was solved on
        front = -math.inf
        axis = 0
        for i in range(m):
            if force[i] > 0.0:
                front = max(front, at[i])
            if abs(at[i]) < abs(at[axis]):
                axis = i
        out_scalars[d, 0] = best
        out_scalars[d, 1] = phi
        out_scalars[d, 2] = Q
        out_scalars[d, 3] = math.tan(row[ROW_ALPHA] - row[ROW_FRICTION]) * best
        out_scalars[d, 4] = front
        out_scalars[d, 5] = np.dot(S_cs[axis], force) if m else 0.0
        out_scalars[d, 6] = np.dot(S_fs[axis], force) if m else 0.0
        out_at[d, :m] = at
        out_force[d, :m] = force


@dataclass(frozen=True)
class LobeInContact:
    """The lobes of designs at their ratcheting torque (arrays over designs, (n,); the teeth (n, m), NaN past a
    design's own teeth)."""

    torque_nm: np.ndarray
    wind_up_rad: np.ndarray  # the output's turn against the circular spline there
    ball_load_n: np.ndarray  # the most loaded ball, Q
    lobe_load_n: np.ndarray  # the teeth's radial push on one lobe, P
    front_rad: np.ndarray  # the foremost tooth in contact, polar angle from the lobe's axis
    cs_opening_mm: np.ndarray  # on the major axis (the tooth nearest it): the circular spline's ring, outwards
    fs_give_mm: np.ndarray  # and the rim and race on the balls, inwards
    at_rad: np.ndarray  # the teeth's tips' polar angles
    force_n: np.ndarray  # each tooth's tangential force (0 out of contact)
    curve: np.ndarray  # (n, k, 2) the path's (wind-up rad, torque N m) at each event, after and before (with_curve)


def round_reach(tip_round: float, module: float, alpha_c) -> np.ndarray:
    """How deep (mm) the two tips' rounds (tip_round modules each) reach where they meet: each round is tangent to
    its flank at rho (1 - sin alpha_c) below its tip, and below the two together the contact's normal passes
    through both rounds' centres, steeper than the flanks' (hdcad/MODEL.md 12.1)."""
    return 2.0 * tip_round * module * (1.0 - np.sin(alpha_c))


def mesh_stiffness(face_width: float, alpha_c) -> np.ndarray:
    """k_m (N/mm): a tooth pair's tangential stiffness, MESH_STIFFNESS over the face width, turned from the line
    of action to the tangent (cos^2 alpha_c: the force and the approach each project by cos alpha_c)."""
    return MESH_STIFFNESS * 1e3 * face_width * np.cos(alpha_c) ** 2


def _ring_rows(support: Support, gear, geometry, tip_round: float):
    """The designs' lobes' teeth at no load (angular.lobe_teeth, those within the rounds' reach left out) and
    their rows of the lobe's constants (ROW_*)."""
    geometry = geometry.as_population()
    n = geometry.a.shape[0]
    module = gear.module
    Rc = np.broadcast_to(contact_radius(geometry, module), (n,))
    alpha = np.broadcast_to(contact_angle(geometry, module), (n,))
    E, b = support.E_mpa, support.face_width
    rf2 = np.broadcast_to(np.asarray(geometry.rf2, dtype=float), (n,))
    cs_outer = np.broadcast_to(np.asarray(support.cs_outer_radius, dtype=float), (n,))
    t = np.maximum(cs_outer - rf2, 1e-6)
    rim = support.rim_thickness + support.bearing.race_thickness
    ring = np.column_stack(np.broadcast_arrays(
        Rc, alpha, math.atan(support.friction), round_reach(tip_round, module, alpha), mesh_stiffness(b, alpha),
        0.5 * (cs_outer + rf2), E * b * t**3 / 12.0, E * b * t, 0.5 * support.bore_diameter,
        support.bending_stiffness, E * b * rim, support.approach_constant, support.ball_spacing)).astype(float)  # fmt: skip
    return lobe_teeth(gear, geometry, ring[:, ROW_REACH]), np.ascontiguousarray(ring)


def _lobe_system(support: Support, gear, geometry, ball_load: float, tip_round: float = TIP_ROUND):
    """One design's lobe as the kernel solves it, the balls' foundation at ball_load (N): (M, S, gaps, ride-out
    separations, R_c), for the checks of the path (tests/test_strength.py)."""
    teeth, ring = _ring_rows(support, gear, geometry, tip_round)
    row = ring[0]
    at, gap, limit = _kept_teeth(teeth.at_rad[0], teeth.depth_mm[0], teeth.turn_rad[0], teeth.count[0], row[ROW_REACH])
    cos_t, sin_t = _mode_tables(at, at.size, int(ratcheting.RING_MODES))
    (S_cs, T_cs), (S_fs, T_fs) = (_ring(cos_t, sin_t, at.size, row, ring) for ring in _ring_constants(row, ball_load))
    S = S_cs + S_fs
    return _system(S, T_cs + T_fs, row), S, gap, limit, float(row[ROW_RC])


def lobe_in_contact(support: Support, gear, geometry, tip_round: float = TIP_ROUND,
                    with_curve: bool = False) -> LobeInContact:  # fmt: skip
    """The lobes of designs (Geometry arrays or Geometry.at floats) wound up to their ratcheting torque, each
    tooth loaded by its own closure (hdcad/MODEL.md 12.1); tip_round in modules (0: sharp tips); with_curve keeps
    each design's path."""
    teeth, ring = _ring_rows(support, gear, geometry, tip_round)
    n = ring.shape[0]
    Rc, alpha, rho = ring[:, ROW_RC], ring[:, ROW_ALPHA], ring[:, ROW_FRICTION]
    m = teeth.at_rad.shape[1]
    scalars = np.zeros((n, 7))
    at = np.full((n, m), np.nan)
    force = np.full((n, m), np.nan)
    curve = np.full((n, 2 * EVENTS_PER_TOOTH * m if with_curve else 0, 2), np.nan)
    _lobes(teeth.at_rad, teeth.depth_mm, teeth.turn_rad, teeth.count, ring, int(ratcheting.RING_MODES), scalars, at,
           force, curve)
    curve[..., 1] *= 2.0 * Rc[:, None] / 1e3
    wedge = alpha - rho
    with np.errstate(invalid="ignore"):
        torque = np.where(wedge > 0, 2.0 * scalars[:, 0] * Rc / 1e3, np.inf)
    torque = np.where((teeth.count < 0) | np.isnan(wedge), np.nan, torque)  # no outline: no torque either way
    return LobeInContact(torque, scalars[:, 1], scalars[:, 2], scalars[:, 3], scalars[:, 4], scalars[:, 5],
                         scalars[:, 6], at, force, curve)
