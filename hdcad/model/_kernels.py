"""Compiled kernels of the meshing model (MODEL.md sections 3 to 6).

One design is a row of ``params`` (layout below, filled by ``meshing.pack``);
the kernels loop over designs in parallel and over cam angles inside, so the
optimizer evaluates a whole population in one call.

Coordinates: x, y with y along the axis of interest and polar angles measured
from +y towards +x, as in MODEL.md. In these coordinates an involute flank whose
polar angle is K - inv(alpha_R) is the standard counter-clockwise involute of its
base circle started at the standard angle pi/2 - K, which gives the closed forms
used below: the flank point of roll angle u is T(u) + rb u d(u) with
T(u) = rb (cos g, sin g), d(u) = (sin g, -cos g), g = pi/2 - K + u, and d(u) is the
flank normal pointing away from the tooth (FS) or into the CS material (CS space
flank).

Scipy's incomplete elliptic integral is called from compiled code through its
C entry point, so the exact cam arc length of MODEL.md 3.4 costs no Python call.
"""

from __future__ import annotations

import math

import llvmlite.binding as llvm
import numba as nb
import numpy as np
from numba import types
from numba.extending import get_cython_function_address

llvm.add_symbol(
    "hdcad_ellipeinc", get_cython_function_address("scipy.special.cython_special", "ellipeinc")
)
_ellipeinc = types.ExternalFunction("hdcad_ellipeinc", types.float64(types.float64, types.float64))

# Layout of one design row.
Z1, Z2, A, B, M_ELL, E_ELL, H, R_NEUTRAL = 0, 1, 2, 3, 4, 5, 6, 7
RB1, K1, RF1, RA1, RA1E, RF1E = 8, 9, 10, 11, 12, 13
RB2, K2, RA2, RA2E, RF2, RF2E = 14, 15, 16, 17, 18, 19
NPARAM = 20

HALF_PI = 0.5 * math.pi
INF = np.inf
NAN = np.nan


# --------------------------------------------------------------------------- kinematics


@nb.njit(cache=True, fastmath=False)
def placement(p, theta):
    """MODEL.md 3: (psi, tx, ty) placing the FS tooth of cam angle theta in the CS frame.

    A local FS point (x', y') lies at (x' cos psi + y' sin psi + tx,
    -x' sin psi + y' cos psi + ty).
    """
    a = p[A]
    b = p[B]
    st = math.sin(theta)
    ct = math.cos(theta)
    rho_e = a * b / math.sqrt(a * a * st * st + b * b * ct * ct)
    px = rho_e * st
    py = rho_e * ct
    mu = math.atan2(px / (b * b), py / (a * a))
    nx = px + p[H] * math.sin(mu)
    ny = py + p[H] * math.cos(mu)
    rho = math.sqrt(nx * nx + ny * ny)
    theta_d = mu - math.atan2(nx, ny)
    t = math.atan2(a * st, b * ct)
    cam_arc = a * (p[E_ELL] - _ellipeinc(HALF_PI - t, p[M_ELL]))
    neutral_arc = cam_arc + p[H] * mu
    phi = p[Z1] * neutral_arc / (p[Z2] * p[R_NEUTRAL])
    psi = mu - phi
    r = p[R_NEUTRAL]
    tx = rho * math.sin(psi - theta_d) - r * math.sin(psi)
    ty = rho * math.cos(psi - theta_d) - r * math.cos(psi)
    return psi, tx, ty


@nb.njit(cache=True)
def kinematics(p, theta):
    """Intermediate quantities of MODEL.md 3 (for tests and reports)."""
    a = p[A]
    b = p[B]
    st = math.sin(theta)
    ct = math.cos(theta)
    rho_e = a * b / math.sqrt(a * a * st * st + b * b * ct * ct)
    px = rho_e * st
    py = rho_e * ct
    mu = math.atan2(px / (b * b), py / (a * a))
    nx = px + p[H] * math.sin(mu)
    ny = py + p[H] * math.cos(mu)
    rho = math.sqrt(nx * nx + ny * ny)
    theta_d = mu - math.atan2(nx, ny)
    t = math.atan2(a * st, b * ct)
    cam_arc = a * (p[E_ELL] - _ellipeinc(HALF_PI - t, p[M_ELL]))
    neutral_arc = cam_arc + p[H] * mu
    phi = p[Z1] * neutral_arc / (p[Z2] * p[R_NEUTRAL])
    return rho_e, mu, rho, theta_d, cam_arc, neutral_arc, phi, mu - phi


# --------------------------------------------------------------------------- flank helpers


@nb.njit(cache=True, inline="always")
def half_angle(K, rb, R):
    """K - inv(alpha_R); K below the base circle (radial flank)."""
    if R <= rb:
        return K
    tan_a = math.sqrt(R * R - rb * rb) / rb
    return K - (tan_a - math.atan(tan_a))


@nb.njit(cache=True, inline="always")
def _point_dist(qx, qy, px, py):
    return math.hypot(qx - px, qy - py)


@nb.njit(cache=True)
def flank_distance(qx, qy, rb, K, r_lo, r_hi):
    """Distance from q to the right flank {R (sin h(R), cos h(R)), r_lo <= R <= r_hi}.

    Above the base circle the flank is an involute: the feet of the normals
    from q lie on the two tangents from q to the base circle, at roll angles
    u = K - beta_q +- atan(L/rb) with L = sqrt(|q|^2 - rb^2), and the distance
    along such a normal is |+-L - rb u|. The minimum over the flank is at one of
    these feet (if on the flank) or at an end. Below the base circle the flank is a
    radial segment.
    """
    best = INF
    lo = max(r_lo, rb)
    if lo < r_hi:
        d2 = qx * qx + qy * qy
        if d2 > rb * rb:
            L = math.sqrt(d2 - rb * rb)
            beta = math.atan2(qx, qy)
            spread = math.atan(L / rb)
            for sign in (1.0, -1.0):
                u = K - beta + sign * spread
                if u >= 0.0:
                    foot = rb * math.sqrt(1.0 + u * u)
                    if lo <= foot <= r_hi:
                        d = abs(sign * L - rb * u)
                        if d < best:
                            best = d
        for R in (lo, r_hi):
            h = half_angle(K, rb, R)
            d = _point_dist(qx, qy, R * math.sin(h), R * math.cos(h))
            if d < best:
                best = d
    if r_lo < rb:
        top = min(rb, r_hi)
        sx = math.sin(K)
        cy = math.cos(K)
        s = qx * sx + qy * cy
        s = min(max(s, r_lo), top)
        d = _point_dist(qx, qy, s * sx, s * cy)
        if d < best:
            best = d
    return best


@nb.njit(cache=True)
def arc_distance(qx, qy, radius, beta0, beta1):
    """Distance from q to the arc of the given radius about the origin, beta0 <= beta <= beta1."""
    beta = math.atan2(qx, qy)
    if beta0 <= beta <= beta1:
        return abs(math.hypot(qx, qy) - radius)
    d0 = _point_dist(qx, qy, radius * math.sin(beta0), radius * math.cos(beta0))
    d1 = _point_dist(qx, qy, radius * math.sin(beta1), radius * math.cos(beta1))
    return min(d0, d1)


# --------------------------------------------------------------------------- signed distances


@nb.njit(cache=True)
def sd_cs(p, X, Y):
    """Signed distance from a CS-frame point to the circular spline (negative inside).

    The CS boundary is periodic (pitch 2 pi/z2) and mirror-symmetric about each
    space axis, so the point is folded into the wedge [0, pi/z2] of space 0, where
    the boundary is the root half-arc, the right space flank and the tip half-arc.
    Within MODEL.md's five teeth (k = -2..2) this equals the distance to them for
    every point near the FS tooth.
    """
    pitch = 2.0 * math.pi / p[Z2]
    beta = math.atan2(X, Y)
    k = math.floor(beta / pitch + 0.5)
    beta = abs(beta - k * pitch)
    R = math.hypot(X, Y)
    qx = R * math.sin(beta)
    qy = R * math.cos(beta)
    rb2 = p[RB2]
    K2v = p[K2]
    d = flank_distance(qx, qy, rb2, K2v, p[RA2E], p[RF2E])
    if p[RF2E] >= p[RF2]:  # open root: arc on rf2 from the axis to the flank foot
        d = min(d, arc_distance(qx, qy, p[RF2], 0.0, half_angle(K2v, rb2, p[RF2])))
    if p[RA2E] <= p[RA2]:  # tip arc on ra2 from the flank to the tooth axis
        d = min(d, arc_distance(qx, qy, p[RA2], half_angle(K2v, rb2, p[RA2]), 0.5 * pitch))
    inside = R >= p[RA2] and (R >= p[RF2] or beta >= half_angle(K2v, rb2, R))
    return -d if inside else d


@nb.njit(cache=True)
def sd_fs(p, cpsi, spsi, tx, ty, X, Y):
    """Signed distance from a CS-frame point to the placed FS tooth (negative inside).

    The FS tooth is its own pitch sector |beta| <= pi/z1: both flanks, the tip arc
    and the root arcs out to the sector edges (half a root space on each side).
    It is mirror-symmetric about its axis, so the point is folded onto x' >= 0.
    """
    dx = X - tx
    dy = Y - ty
    x = abs(cpsi * dx - spsi * dy)
    y = spsi * dx + cpsi * dy
    rb1 = p[RB1]
    K1v = p[K1]
    half_pitch = math.pi / p[Z1]
    d = flank_distance(x, y, rb1, K1v, p[RF1E], p[RA1E])
    if p[RA1E] >= p[RA1]:
        d = min(d, arc_distance(x, y, p[RA1], 0.0, half_angle(K1v, rb1, p[RA1])))
    if p[RF1E] <= p[RF1]:
        d = min(d, arc_distance(x, y, p[RF1], half_angle(K1v, rb1, p[RF1]), half_pitch))
    R = math.hypot(x, y)
    beta = math.atan2(x, y)
    inside = beta <= half_pitch and (R <= p[RF1] or (R <= p[RA1] and beta <= half_angle(K1v, rb1, R)))
    return -d if inside else d


# --------------------------------------------------------------------------- c and g


@nb.njit(cache=True)
def _line_involute_roots(px, py, nx, ny, rb, K, u_lo, u_hi, out_t):
    """Parameters t of P + t n on the involute (rb, K) with roll u in [u_lo, u_hi].

    f(u) = cross(F(u) - P, n) has f'(u) = rb u sin(nu - g(u)), so it is monotone
    between the points where the flank tangent is parallel to n; each such
    interval holds at most one root, found by safeguarded Newton. Returns the count.
    """
    lam = HALF_PI - K
    nu = math.atan2(ny, nx)
    # split points u* = nu - lam - k pi inside (u_lo, u_hi)
    splits = np.empty(6)
    count = 0
    splits[count] = u_lo
    count += 1
    base = nu - lam
    k0 = math.floor((base - u_hi) / math.pi)
    for k in range(int(k0), int(k0) + 4):
        u_star = base - k * math.pi
        if u_lo < u_star < u_hi and count < 5:
            splits[count] = u_star
            count += 1
    splits[count] = u_hi
    count += 1
    splits[:count].sort()
    found = 0
    for i in range(count - 1):
        ua = splits[i]
        ub = splits[i + 1]
        fa = _f_line(px, py, nx, ny, rb, lam, ua)
        fb = _f_line(px, py, nx, ny, rb, lam, ub)
        if fa == 0.0:
            u = ua
        elif fb == 0.0:
            u = ub
        elif (fa < 0.0) == (fb < 0.0):
            continue
        else:
            u = ua - fa * (ub - ua) / (fb - fa)
            for _ in range(60):
                f = _f_line(px, py, nx, ny, rb, lam, u)
                if f == 0.0:
                    break
                if (f < 0.0) == (fa < 0.0):
                    ua = u
                    fa = f
                else:
                    ub = u
                    fb = f
                g = lam + u
                slope = rb * u * (math.cos(g) * ny - math.sin(g) * nx)
                nxt = u - f / slope if slope != 0.0 else 0.5 * (ua + ub)
                if not (ua < nxt < ub):
                    nxt = 0.5 * (ua + ub)
                if abs(nxt - u) < 1e-15:
                    u = nxt
                    break
                u = nxt
        g = lam + u
        fx = rb * (math.cos(g) + u * math.sin(g))
        fy = rb * (math.sin(g) - u * math.cos(g))
        out_t[found] = (fx - px) * nx + (fy - py) * ny
        found += 1
    return found


@nb.njit(cache=True, inline="always")
def _f_line(px, py, nx, ny, rb, lam, u):
    g = lam + u
    fx = rb * (math.cos(g) + u * math.sin(g))
    fy = rb * (math.sin(g) - u * math.cos(g))
    return (fx - px) * ny - (fy - py) * nx


@nb.njit(cache=True)
def backlash(p, theta):
    """Tip-normal backlash c(theta) in mm (MODEL.md 4); NaN where the normal misses the flank."""
    psi, tx, ty = placement(p, theta)
    cpsi = math.cos(psi)
    spsi = math.sin(psi)
    rb1 = p[RB1]
    R = p[RA1E]
    h = half_angle(p[K1], rb1, R)
    lx = R * math.sin(h)
    ly = R * math.cos(h)
    roll = math.sqrt(max(R * R - rb1 * rb1, 0.0)) / rb1
    nlx = math.cos(p[K1] - roll)
    nly = -math.sin(p[K1] - roll)
    px = lx * cpsi + ly * spsi + tx
    py = -lx * spsi + ly * cpsi + ty
    nx = nlx * cpsi + nly * spsi
    ny = -nlx * spsi + nly * cpsi
    rb2 = p[RB2]
    lo = max(p[RA2E], rb2)
    u_lo = math.sqrt(lo * lo / (rb2 * rb2) - 1.0)
    u_hi = math.sqrt(p[RF2E] * p[RF2E] / (rb2 * rb2) - 1.0)
    ts = np.empty(6)
    n = _line_involute_roots(px, py, nx, ny, rb2, p[K2], u_lo, u_hi, ts)
    best = NAN
    for i in range(n):
        if not (abs(ts[i]) >= abs(best)):
            best = ts[i]
    return best


@nb.njit(cache=True, inline="always")
def _fs_vertex(p, R, mirror, cpsi, spsi, tx, ty):
    h = half_angle(p[K1], p[RB1], R)
    x = R * math.sin(h) * mirror
    y = R * math.cos(h)
    return x * cpsi + y * spsi + tx, -x * spsi + y * cpsi + ty


@nb.njit(cache=True)
def _common_normal_feet(p, psi, tx, ty, out):
    """Feet of the common normals of the FS right flank and the CS space-0 right flank.

    A common normal of two involutes is a common tangent of their base circles:
    e = (cos g, sin g) with dot(O1, e) = rb2 - rb1, O1 = (tx, ty) the FS centre.
    Writes up to 2 FS feet and 2 CS feet as rows (x, y, side) with side 0 for FS
    and 1 for CS; returns the count.
    """
    rb1 = p[RB1]
    rb2 = p[RB2]
    E = math.hypot(tx, ty)
    delta = rb2 - rb1
    count = 0
    if E <= abs(delta) or E == 0.0:
        return 0
    omega = math.atan2(ty, tx)
    spread = math.acos(delta / E)
    lam1 = HALF_PI - p[K1] - psi
    lam2 = HALF_PI - p[K2]
    fs_lo = max(p[RF1E], rb1)
    cs_lo = max(p[RA2E], rb2)
    for sign in (1.0, -1.0):
        g = omega + sign * spread
        ex = math.cos(g)
        ey = math.sin(g)
        dx = ey
        dy = -ex
        v = (g - lam1 + math.pi) % (2.0 * math.pi) - math.pi
        if v >= 0.0:
            foot = rb1 * math.sqrt(1.0 + v * v)
            if fs_lo <= foot <= p[RA1E]:
                out[count, 0] = tx + rb1 * ex + rb1 * v * dx
                out[count, 1] = ty + rb1 * ey + rb1 * v * dy
                out[count, 2] = 0.0
                count += 1
        u = (g - lam2 + math.pi) % (2.0 * math.pi) - math.pi
        if u >= 0.0:
            foot = rb2 * math.sqrt(1.0 + u * u)
            if cs_lo <= foot <= p[RF2E]:
                out[count, 0] = rb2 * ex + rb2 * u * dx
                out[count, 1] = rb2 * ey + rb2 * u * dy
                out[count, 2] = 1.0
                count += 1
    return count


@nb.njit(cache=True)
def clearance(p, theta):
    """Profile clearance g(theta) in mm (MODEL.md 4): signed distance of the solids.

    g is the minimum of the signed distance of boundary points of one solid to
    the other over a candidate set that holds the minimiser whenever the solids
    are apart: the corners of both outlines (tips, flank feet, base-circle
    junctions), the feet of the flank-flank common normals and the points of the
    tip and root arcs on the line of centres. Where the solids overlap the same
    candidates give the penetration depth at corners and common normals.
    """
    psi, tx, ty = placement(p, theta)
    cpsi = math.cos(psi)
    spsi = math.sin(psi)
    best = INF
    ra2 = p[RA2]
    ra1 = p[RA1]

    # FS corners (both sides) against the CS.
    for mirror in (1.0, -1.0):
        for which in range(3):
            if which == 0:
                R = p[RA1E]
            elif which == 1:
                R = p[RF1E]
            else:
                R = p[RB1]
                if not (p[RF1E] < R < p[RA1E]):
                    continue
            X, Y = _fs_vertex(p, R, mirror, cpsi, spsi, tx, ty)
            if ra2 - math.hypot(X, Y) >= best:
                continue  # inside the CS tip circle by more than the best so far
            d = sd_cs(p, X, Y)
            if d < best:
                best = d

    # CS corners of the spaces -1, 0, 1 that face the FS tooth, against the FS.
    pitch = 2.0 * math.pi / p[Z2]
    h_tip = half_angle(p[K2], p[RB2], p[RA2E])
    h_root = half_angle(p[K2], p[RB2], p[RF2E])
    for k in range(-1, 2):
        axis = k * pitch
        for side in (1.0, -1.0):
            if (k == -1 and side < 0) or (k == 1 and side > 0):
                continue  # corners beyond the neighbouring teeth
            for which in range(2):
                if which == 0:
                    R = p[RA2E]
                    ang = axis + side * h_tip
                else:
                    R = p[RF2E]
                    ang = axis + side * h_root
                X = R * math.sin(ang)
                Y = R * math.cos(ang)
                if math.hypot(X - tx, Y - ty) - ra1 >= best:
                    continue
                d = sd_fs(p, cpsi, spsi, tx, ty, X, Y)
                if d < best:
                    best = d

    # Flank-flank common normals, right side and (by mirror symmetry) left side.
    feet = np.empty((4, 3))
    for mirror in (1.0, -1.0):
        n = _common_normal_feet(p, mirror * psi, mirror * tx, ty, feet)
        for i in range(n):
            X = mirror * feet[i, 0]
            Y = feet[i, 1]
            if feet[i, 2] == 0.0:
                if ra2 - math.hypot(X, Y) >= best:
                    continue
                d = sd_cs(p, X, Y)
            else:
                if math.hypot(X - tx, Y - ty) - ra1 >= best:
                    continue
                d = sd_fs(p, cpsi, spsi, tx, ty, X, Y)
            if d < best:
                best = d

    # Arcs on the line of centres (tip against root, radially): the common normal
    # of two circular arcs, kept where its foot lies on the arc.
    E = math.hypot(tx, ty)
    if E > 0.0:
        ux = tx / E
        uy = ty / E
        fs_tip_open = p[RA1E] >= ra1
        fs_root_open = p[RF1E] <= p[RF1]
        cs_tip_open = p[RA2E] <= ra2
        cs_root_open = p[RF2E] >= p[RF2]
        fs_tip_half = half_angle(p[K1], p[RB1], ra1)
        fs_root_half = half_angle(p[K1], p[RB1], p[RF1])
        cs_tip_half = half_angle(p[K2], p[RB2], ra2)
        cs_root_half = half_angle(p[K2], p[RB2], p[RF2])
        for sign in (1.0, -1.0):
            # local polar angle of the direction sign*u about the FS centre
            lx = sign * (cpsi * ux - spsi * uy)
            ly = sign * (spsi * ux + cpsi * uy)
            beta_fs = abs(math.atan2(lx, ly))
            for which in range(2):
                if which == 0:
                    if not (fs_tip_open and beta_fs <= fs_tip_half):
                        continue
                    radius = ra1
                else:
                    if not (fs_root_open and fs_root_half <= beta_fs <= math.pi / p[Z1]):
                        continue
                    radius = p[RF1]
                X = tx + sign * radius * ux
                Y = ty + sign * radius * uy
                if ra2 - math.hypot(X, Y) >= best:
                    continue
                d = sd_cs(p, X, Y)
                if d < best:
                    best = d
            beta = math.atan2(sign * ux, sign * uy)
            beta_cs = abs(beta - pitch * math.floor(beta / pitch + 0.5))
            for which in range(2):
                if which == 0:
                    if not (cs_tip_open and beta_cs >= cs_tip_half):
                        continue
                    radius = ra2
                else:
                    if not (cs_root_open and beta_cs <= cs_root_half):
                        continue
                    radius = p[RF2]
                X = sign * radius * ux
                Y = sign * radius * uy
                if math.hypot(X - tx, Y - ty) - ra1 >= best:
                    continue
                d = sd_fs(p, cpsi, spsi, tx, ty, X, Y)
                if d < best:
                    best = d
    return best


@nb.njit(cache=True)
def exit_radius(p, theta):
    """CS-frame radius of the FS tooth's axis point at the effective tip radius."""
    psi, tx, ty = placement(p, theta)
    R = p[RA1E]
    return math.hypot(R * math.sin(psi) + tx, R * math.cos(psi) + ty)


# --------------------------------------------------------------------------- per design


@nb.njit(cache=True)
def _in_mesh(p, theta, jm):
    c = backlash(p, theta)
    return c == c and c <= jm


@nb.njit(cache=True)
def _bisect_in_mesh(p, inside, outside, jm, tol):
    """Boundary between a theta in the meshing set and one outside it."""
    while abs(outside - inside) > tol:
        mid = 0.5 * (inside + outside)
        if _in_mesh(p, mid, jm):
            inside = mid
        else:
            outside = mid
    return 0.5 * (inside + outside)


# Layout of the per-design results.
(
    OUT_PHI_A, OUT_PHI_TOTAL, OUT_PHI_STEP, OUT_RUN_START, OUT_RUN_END, OUT_PEAK,
    OUT_THETA_X, OUT_EXIT_G, OUT_G_MIN, OUT_THETA_G_MIN,
) = range(10)  # fmt: skip
NOUT = 10

GOLDEN = 0.5 * (math.sqrt(5.0) - 1.0)


@nb.njit(cache=True)
def evaluate_design(p, thetas, jm, c_row, g_row, out):
    """Curves and scalar results of one design on the cam-angle grid ``thetas`` (rad)."""
    n = thetas.size
    for k in range(n):
        c_row[k] = backlash(p, thetas[k])
        g_row[k] = clearance(p, thetas[k])

    # theta_peak: first interior local maximum of c where c is defined.
    peak = thetas[n - 1]
    for k in range(1, n - 1):
        a0 = c_row[k - 1]
        a1 = c_row[k]
        a2 = c_row[k + 1]
        if a0 == a0 and a1 == a1 and a2 == a2 and a1 > a0 and a1 >= a2:
            peak = thetas[k]
            break
    out[OUT_PEAK] = peak

    # Runs of {c defined, c <= Jm}, ends refined by bisection to 1e-6 deg.
    tol = math.radians(1e-6)
    total = 0.0
    first_start = NAN
    first_end = NAN
    k = 0
    while k < n:
        c = c_row[k]
        if not (c == c and c <= jm):
            k += 1
            continue
        k_start = k
        while k + 1 < n and c_row[k + 1] == c_row[k + 1] and c_row[k + 1] <= jm:
            k += 1
        k_end = k
        start = thetas[0] if k_start == 0 else _bisect_in_mesh(p, thetas[k_start], thetas[k_start - 1], jm, tol)
        end = thetas[n - 1] if k_end == n - 1 else _bisect_in_mesh(p, thetas[k_end], thetas[k_end + 1], jm, tol)
        total += end - start
        if first_start != first_start and start < peak:
            first_start = start
            first_end = end
        k += 1
    out[OUT_PHI_TOTAL] = total
    out[OUT_RUN_START] = first_start
    out[OUT_RUN_END] = first_end
    if first_start == first_start:
        out[OUT_PHI_A] = first_end - first_start
        # the seed's count: 0.25 deg times the 0.25-deg grid points inside the first run
        step = math.radians(0.25)
        count = 0
        for j in range(361):
            t = j * step
            if first_start - 1e-12 <= t <= first_end + 1e-12:
                count += 1
        out[OUT_PHI_STEP] = count * step
    else:
        out[OUT_PHI_A] = 0.0
        out[OUT_PHI_STEP] = 0.0

    # Exit point: first theta where the FS tip point is inside the CS tip circle.
    target = p[RA2E]
    theta_x = NAN
    prev = thetas[0]
    for k in range(n):
        if exit_radius(p, thetas[k]) <= target:
            if k == 0:
                theta_x = thetas[0]
            else:
                lo = prev
                hi = thetas[k]
                for _ in range(200):
                    mid = 0.5 * (lo + hi)
                    if mid == lo or mid == hi:
                        break
                    if exit_radius(p, mid) <= target:
                        hi = mid
                    else:
                        lo = mid
                theta_x = hi
            break
        prev = thetas[k]
    out[OUT_THETA_X] = theta_x
    out[OUT_EXIT_G] = clearance(p, theta_x) if theta_x == theta_x else -INF

    # Minimum of g: grid minimum refined by golden-section search on its bracket.
    kmin = 0
    for k in range(1, n):
        if g_row[k] < g_row[kmin]:
            kmin = k
    lo = thetas[max(kmin - 1, 0)]
    hi = thetas[min(kmin + 1, n - 1)]
    best_t = thetas[kmin]
    best_g = g_row[kmin]
    x1 = hi - GOLDEN * (hi - lo)
    x2 = lo + GOLDEN * (hi - lo)
    f1 = clearance(p, x1)
    f2 = clearance(p, x2)
    for _ in range(40):
        if f1 < f2:
            hi = x2
            x2 = x1
            f2 = f1
            x1 = hi - GOLDEN * (hi - lo)
            f1 = clearance(p, x1)
        else:
            lo = x1
            x1 = x2
            f1 = f2
            x2 = lo + GOLDEN * (hi - lo)
            f2 = clearance(p, x2)
        if hi - lo < 1e-9:
            break
    for t, f in ((x1, f1), (x2, f2)):
        if f < best_g:
            best_g = f
            best_t = t
    out[OUT_G_MIN] = best_g
    out[OUT_THETA_G_MIN] = best_t


@nb.njit(cache=True, parallel=True)
def evaluate_population(params, thetas, jm, c_curves, g_curves, out):
    """evaluate_design for every row of params, in parallel over designs."""
    for i in nb.prange(params.shape[0]):
        evaluate_design(params[i], thetas, jm, c_curves[i], g_curves[i], out[i])


@nb.njit(cache=True, parallel=True)
def curves_at(params, thetas, c_out, g_out):
    """c and g of every design at the given angles (rad), no refinement."""
    for i in nb.prange(params.shape[0]):
        for k in range(thetas.size):
            c_out[i, k] = backlash(params[i], thetas[k])
            g_out[i, k] = clearance(params[i], thetas[k])
