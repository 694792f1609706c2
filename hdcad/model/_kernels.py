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
# Precomputed per design (meshing.pack): half-angles at the outline radii and the
# end points of the flanks and arcs, so the distance kernels need no trigonometry
# for them.
H_RA1, H_RF1, H_RA1E, H_RF1E, H_RA2, H_RF2, H_RA2E, H_RF2E = range(20, 28)
FS_LO_X, FS_LO_Y, FS_HI_X, FS_HI_Y, FS_ROOT_END_X, FS_ROOT_END_Y = range(28, 34)
CS_LO_X, CS_LO_Y, CS_HI_X, CS_HI_Y, CS_TIP_END_X, CS_TIP_END_Y = range(34, 40)
FS_RADIAL_X, FS_RADIAL_Y = 40, 41  # FS flank foot when it lies below the base circle
COS_PITCH, SIN_PITCH = 42, 43  # of the CS pitch angle 2 pi/z2
# Outward normal of the FS right flank at the tip point (local frame), and the
# roll-angle range of the CS space flank, for c.
TIP_NORMAL_X, TIP_NORMAL_Y, CS_ROLL_LO, CS_ROLL_HI = 44, 45, 46, 47
NPARAM = 48

HALF_PI = 0.5 * math.pi
INF = np.inf
NAN = np.nan


# --------------------------------------------------------------------------- kinematics


@nb.njit(cache=True)
def placement(p, theta):
    """MODEL.md 3: (psi, tx, ty) placing the FS tooth of cam angle theta in the CS frame.

    A local FS point (x', y') lies at (x' cos psi + y' sin psi + tx,
    -x' sin psi + y' cos psi + ty).
    """
    psi, _, _, tx, ty = placement_sc(p, math.sin(theta), math.cos(theta))
    return psi, tx, ty


@nb.njit(cache=True, inline="always")
def cam_arc_length(p, st, ct):
    """MODEL.md 3.4: exact cam arc length from the major axis to polar angle theta."""
    t = math.atan2(p[A] * st, p[B] * ct)
    return p[A] * (p[E_ELL] - _ellipeinc(HALF_PI - t, p[M_ELL]))


@nb.njit(cache=True)
def placement_sc(p, st, ct):
    """placement from sin and cos of theta; also returns cos psi and sin psi."""
    return placement_arc(p, st, ct, cam_arc_length(p, st, ct))


@nb.njit(cache=True, inline="always")
def placement_arc(p, st, ct, cam_arc):
    """placement from sin and cos of theta and the cam arc length up to theta.

    The directions of the cam normal (mu) and of the neutral point (theta_N) are
    used through their unit vectors, and psi - theta_d = theta_N - phi, so only
    mu and phi need trigonometry.
    """
    mu, smu, cmu, nx, ny = _neutral_point(p, st, ct)
    phi = p[Z1] * (cam_arc + p[H] * mu) / (p[Z2] * p[R_NEUTRAL])
    return _in_cs_frame(p, mu, smu, cmu, nx, ny, phi)


@nb.njit(cache=True, inline="always")
def _neutral_point(p, st, ct):
    """MODEL.md 3.1-3.3: the cam normal's direction mu (and its sine, cosine) and the neutral point."""
    a = p[A]
    b = p[B]
    H_ = p[H]
    rho_e = a * b / math.sqrt(a * a * st * st + b * b * ct * ct)
    px = rho_e * st
    py = rho_e * ct
    gx = px / (b * b)
    gy = py / (a * a)
    mu = math.atan2(gx, gy)
    g = math.sqrt(gx * gx + gy * gy)
    smu = gx / g
    cmu = gy / g
    return mu, smu, cmu, px + H_ * smu, py + H_ * cmu


@nb.njit(cache=True, inline="always")
def _in_cs_frame(p, mu, smu, cmu, nx, ny, phi):
    """MODEL.md 3.6-3.7: (psi, cos psi, sin psi, tx, ty) of the tooth at the neutral point (nx, ny) with axis mu,
    in the CS frame turned by phi."""
    r = p[R_NEUTRAL]
    sphi = math.sin(phi)
    cphi = math.cos(phi)
    spsi = smu * cphi - cmu * sphi  # psi = mu - phi
    cpsi = cmu * cphi + smu * sphi
    # rho (sin, cos)(theta_N - phi), the neutral point (nx, ny) turned back by phi
    tx = nx * cphi - ny * sphi - r * spsi
    ty = ny * cphi + nx * sphi - r * cpsi
    return mu - phi, cpsi, spsi, tx, ty


#: Gauss-Legendre nodes and weights on [-1, 1] for the arc-length increments of a grid.
GAUSS_X = np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)])
GAUSS_W = np.array([5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0])


def grid_arc_nodes(thetas):
    """(sin^2, cos^2, sin cos, weight) of the Gauss nodes of every grid step, shared by all designs."""
    lo = thetas[:-1, None]
    half = 0.5 * np.diff(thetas)[:, None]
    nodes = lo + half * (1.0 + GAUSS_X[None, :])
    s = np.sin(nodes)
    c = np.cos(nodes)
    return np.ascontiguousarray(np.stack([s * s, c * c, s * c, half * GAUSS_W[None, :]]))


@nb.njit(cache=True)
def grid_cam_arc(p, sin0, cos0, nodes, arc):
    """Cam arc length at every grid angle: the exact value at the first angle plus
    Gauss-Legendre increments of ds/dtheta = sqrt(rho^2 + rho'^2), whose rounding
    is below 1e-13 mm for steps up to 2 deg (the integrand is analytic and nearly
    constant), at a tenth of the cost of one elliptic integral per angle."""
    a2 = p[A] * p[A]
    b2 = p[B] * p[B]
    ab = p[A] * p[B]
    d2 = a2 - b2
    arc[0] = cam_arc_length(p, sin0, cos0)
    for k in range(nodes.shape[1]):
        inc = 0.0
        for j in range(nodes.shape[2]):
            D = a2 * nodes[0, k, j] + b2 * nodes[1, k, j]
            q = d2 * nodes[2, k, j] / D
            inc += nodes[3, k, j] * ab / math.sqrt(D) * math.sqrt(1.0 + q * q)
        arc[k + 1] = arc[k] + inc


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
    cam_arc = cam_arc_length(p, st, ct)
    neutral_arc = cam_arc + p[H] * mu
    phi = p[Z1] * neutral_arc / (p[Z2] * p[R_NEUTRAL])
    return rho_e, mu, rho, theta_d, cam_arc, neutral_arc, phi, mu - phi


@nb.njit(cache=True)
def kinematics_many(p, thetas, out):
    """kinematics and placement at every cam angle: rows (rho_e, mu, rho, theta_d, cam_arc, neutral_arc, phi,
    psi, tx, ty) of out (n, 10)."""
    for k in range(thetas.size):
        rho_e, mu, rho, theta_d, cam_arc, neutral_arc, phi, psi = kinematics(p, thetas[k])
        _, tx, ty = placement(p, thetas[k])
        out[k, 0], out[k, 1], out[k, 2], out[k, 3], out[k, 4] = rho_e, mu, rho, theta_d, cam_arc
        out[k, 5], out[k, 6], out[k, 7], out[k, 8], out[k, 9] = neutral_arc, phi, psi, tx, ty


# --------------------------------------------------------------------------- flank helpers


@nb.njit(cache=True, inline="always")
def half_angle(K, rb, R):
    """K - inv(alpha_R); K below the base circle (radial flank)."""
    if R <= rb:
        return K
    tan_a = math.sqrt(R * R - rb * rb) / rb
    return K - (tan_a - math.atan(tan_a))


@nb.njit(cache=True, inline="always")
def _norm(x, y):
    return math.sqrt(x * x + y * y)


@nb.njit(cache=True, inline="always")
def _point_dist(qx, qy, px, py):
    dx = qx - px
    dy = qy - py
    return math.sqrt(dx * dx + dy * dy)


@nb.njit(cache=True, inline="always")
def flank_distance(qx, qy, beta, rb, K, r_lo, r_hi, e0x, e0y, e1x, e1y):
    """Distance from q (polar angle beta) to a right flank over [r_lo, r_hi].

    Above the base circle the flank is an involute: the feet of the normals from
    q lie on the two tangents from q to the base circle, at roll angles
    u = K - beta +- atan(L/rb) with L = sqrt(|q|^2 - rb^2), and the distance
    along such a normal is |+-L - rb u|. The minimum over the flank is at one of
    these feet (if on the flank) or at an end, e0 at max(r_lo, rb) and e1 at r_hi.
    Below the base circle the flank is the radial segment r_lo..rb at angle K.
    """
    best = min(_point_dist(qx, qy, e0x, e0y), _point_dist(qx, qy, e1x, e1y))
    lo = max(r_lo, rb)
    d2 = qx * qx + qy * qy
    if d2 > rb * rb:
        L = math.sqrt(d2 - rb * rb)
        spread = math.atan(L / rb)
        u = K - beta + spread
        if u >= 0.0:
            foot2 = rb * rb * (1.0 + u * u)
            if lo * lo <= foot2 <= r_hi * r_hi:
                best = min(best, abs(L - rb * u))
        u = K - beta - spread
        if u >= 0.0:
            foot2 = rb * rb * (1.0 + u * u)
            if lo * lo <= foot2 <= r_hi * r_hi:
                best = min(best, L + rb * u)
    if r_lo < rb:
        sx = math.sin(K)
        cy = math.cos(K)
        t = min(max(qx * sx + qy * cy, r_lo), min(rb, r_hi))
        best = min(best, _point_dist(qx, qy, t * sx, t * cy))
    return best


@nb.njit(cache=True, inline="always")
def arc_distance(qx, qy, beta, radius, beta0, beta1, ex, ey):
    """Distance from q (polar angle beta) to the arc of the given radius over beta0..beta1.

    Off the arc's angular range the nearest point is an end; the end shared with
    the flank is already counted by flank_distance, so only the free end e is.
    """
    if beta0 <= beta <= beta1:
        return abs(math.sqrt(qx * qx + qy * qy) - radius)
    return _point_dist(qx, qy, ex, ey)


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
    if k != 0.0:
        ang = k * pitch
        ca = math.cos(ang)
        sa = math.sin(ang)
        X, Y = X * ca - Y * sa, X * sa + Y * ca
        beta -= ang
    qx = abs(X)
    qy = Y
    beta = abs(beta)
    d = flank_distance(
        qx, qy, beta, p[RB2], p[K2], p[RA2E], p[RF2E],
        p[CS_LO_X], p[CS_LO_Y], p[CS_HI_X], p[CS_HI_Y],
    )  # fmt: skip
    if p[RF2E] >= p[RF2]:  # open root: arc on rf2 from the axis to the flank foot
        d = min(d, arc_distance(qx, qy, beta, p[RF2], 0.0, p[H_RF2], 0.0, p[RF2]))
    if p[RA2E] <= p[RA2]:  # tip arc on ra2 from the flank to the tooth axis
        d = min(
            d,
            arc_distance(
                qx, qy, beta, p[RA2], p[H_RA2], 0.5 * pitch, p[CS_TIP_END_X], p[CS_TIP_END_Y],
            ),
        )  # fmt: skip
    R2 = qx * qx + qy * qy
    inside = False
    if R2 >= p[RA2] * p[RA2]:
        if R2 >= p[RF2] * p[RF2]:
            inside = True
        else:
            inside = beta >= half_angle(p[K2], p[RB2], math.sqrt(R2))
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
    beta = math.atan2(x, y)
    half_pitch = math.pi / p[Z1]
    d = flank_distance(
        x, y, beta, p[RB1], p[K1], p[RF1E], p[RA1E],
        p[FS_LO_X], p[FS_LO_Y], p[FS_HI_X], p[FS_HI_Y],
    )  # fmt: skip
    if p[RA1E] >= p[RA1]:
        d = min(d, arc_distance(x, y, beta, p[RA1], 0.0, p[H_RA1], 0.0, p[RA1]))
    if p[RF1E] <= p[RF1]:
        d = min(d, arc_distance(x, y, beta, p[RF1], p[H_RF1], half_pitch, p[FS_ROOT_END_X], p[FS_ROOT_END_Y]))
    R2 = x * x + y * y
    inside = False
    if beta <= half_pitch:
        if R2 <= p[RF1] * p[RF1]:
            inside = True
        elif R2 <= p[RA1] * p[RA1]:
            inside = beta <= half_angle(p[K1], p[RB1], math.sqrt(R2))
    return -d if inside else d


# --------------------------------------------------------------------------- c and g


@nb.njit(cache=True)
def _line_involute_root(px, py, nx, ny, rb, lam, ua, ub):
    """t of the crossing of P + t n with the involute in the roll bracket [ua, ub], or NaN.

    Safeguarded Newton on f(u) = cross(F(u) - P, n), which is monotone in the bracket.
    """
    fa = _f_line(px, py, nx, ny, rb, lam, ua)
    fb = _f_line(px, py, nx, ny, rb, lam, ub)
    if fa == 0.0:
        u = ua
    elif fb == 0.0:
        u = ub
    elif (fa < 0.0) == (fb < 0.0):
        return NAN
    else:
        # start at the roll of the flank point at |P|: the crossing lies within
        # micrometres of it wherever c matters, so Newton needs two or three steps
        r2 = px * px + py * py
        u = math.sqrt(max(r2 / (rb * rb) - 1.0, 0.0))
        if not (ua < u < ub):
            u = ua - fa * (ub - ua) / (fb - fa)
        for _ in range(60):
            f = _f_line(px, py, nx, ny, rb, lam, u)
            if f == 0.0:
                break
            if (f < 0.0) == (fa < 0.0):
                ua = u
            else:
                ub = u
            g = lam + u
            slope = rb * u * (math.cos(g) * ny - math.sin(g) * nx)
            nxt = u - f / slope if slope != 0.0 else 0.5 * (ua + ub)
            if not (ua < nxt < ub):
                nxt = 0.5 * (ua + ub)
            done = abs(nxt - u) <= 1e-15 * (1.0 + abs(u))
            u = nxt
            if done:
                break
    g = lam + u
    fx = rb * (math.cos(g) + u * math.sin(g))
    fy = rb * (math.sin(g) - u * math.cos(g))
    return (fx - px) * nx + (fy - py) * ny


@nb.njit(cache=True)
def _line_involute_t(px, py, nx, ny, rb, K, u_lo, u_hi):
    """t of P + t n on the involute (rb, K) with roll u in [u_lo, u_hi]; smallest |t|, NaN if none.

    f(u) = cross(F(u) - P, n) has f'(u) = rb u sin(nu - lam - u), so it is
    monotone between the rolls u* = nu - lam - k pi where the flank tangent is
    parallel to n; the flank (a roll range well under pi) holds at most one u*,
    hence at most two crossings.
    """
    lam = HALF_PI - K
    base = math.atan2(ny, nx) - lam
    u_star = base - math.pi * math.floor((base - u_lo) / math.pi)  # first u* >= u_lo
    if u_lo < u_star < u_hi:
        t1 = _line_involute_root(px, py, nx, ny, rb, lam, u_lo, u_star)
        t2 = _line_involute_root(px, py, nx, ny, rb, lam, u_star, u_hi)
        if t1 != t1 or (t2 == t2 and abs(t2) < abs(t1)):
            return t2
        return t1
    return _line_involute_root(px, py, nx, ny, rb, lam, u_lo, u_hi)


@nb.njit(cache=True, inline="always")
def _f_line(px, py, nx, ny, rb, lam, u):
    g = lam + u
    fx = rb * (math.cos(g) + u * math.sin(g))
    fy = rb * (math.sin(g) - u * math.cos(g))
    return (fx - px) * ny - (fy - py) * nx


@nb.njit(cache=True)
def backlash(p, theta):
    """Tip-normal backlash c(theta) in mm (MODEL.md 4); NaN where the normal misses the flank."""
    _, cpsi, spsi, tx, ty = placement_sc(p, math.sin(theta), math.cos(theta))
    return backlash_placed(p, cpsi, spsi, tx, ty)


@nb.njit(cache=True)
def backlash_placed(p, cpsi, spsi, tx, ty):
    """c in mm for the FS tooth placed by (psi, tx, ty)."""
    lx = p[FS_HI_X]
    ly = p[FS_HI_Y]
    nlx = p[TIP_NORMAL_X]
    nly = p[TIP_NORMAL_Y]
    px = lx * cpsi + ly * spsi + tx
    py = -lx * spsi + ly * cpsi + ty
    nx = nlx * cpsi + nly * spsi
    ny = -nlx * spsi + nly * cpsi
    return _line_involute_t(px, py, nx, ny, p[RB2], p[K2], p[CS_ROLL_LO], p[CS_ROLL_HI])


@nb.njit(cache=True, inline="always")
def _to_cs(x, y, cpsi, spsi, tx, ty):
    return x * cpsi + y * spsi + tx, -x * spsi + y * cpsi + ty


@nb.njit(cache=True)
def _common_normals(p, psi, cpsi, spsi, tx, ty, best):
    """Feet of the common normals of the FS flanks and the facing CS space-0 flanks.

    A common normal of two involutes is a common tangent of their base circles:
    e = (cos g, sin g) with dot(O1, e) = rb2 - rb1, O1 the FS centre, so
    cos(g - omega) = (rb2 - rb1)/|O1| with omega the direction of O1; e follows
    without trigonometry. The right flanks are taken in the placed configuration,
    the left ones in its mirror image (MODEL.md 3). Returns min(best, signed
    distances of the feet that lie on their flanks).
    """
    rb1 = p[RB1]
    rb2 = p[RB2]
    E = math.sqrt(tx * tx + ty * ty)
    delta = rb2 - rb1
    if E <= abs(delta):
        return best
    c_s = delta / E  # cos and sin of the spread about omega
    s_s = math.sqrt(1.0 - c_s * c_s)
    fs_lo2 = max(p[RF1E], rb1) ** 2
    fs_hi2 = p[RA1E] ** 2
    cs_lo2 = max(p[RA2E], rb2) ** 2
    cs_hi2 = p[RF2E] ** 2
    lam2 = HALF_PI - p[K2]
    for mirror in (1.0, -1.0):
        mtx = mirror * tx
        c_w = mtx / E
        s_w = ty / E
        lam1 = HALF_PI - p[K1] - mirror * psi
        for sign in (1.0, -1.0):
            ex = c_w * c_s - sign * s_w * s_s
            ey = s_w * c_s + sign * c_w * s_s
            g = math.atan2(ey, ex)
            v = _wrap_pi(g - lam1)
            if v >= 0.0:
                foot2 = rb1 * rb1 * (1.0 + v * v)
                if fs_lo2 <= foot2 <= fs_hi2:
                    X = mirror * (mtx + rb1 * ex + rb1 * v * ey)
                    Y = ty + rb1 * ey - rb1 * v * ex
                    if _skip_not(_cs_bound(p, X, Y), best):
                        best = min(best, sd_cs(p, X, Y))
            u = _wrap_pi(g - lam2)
            if u >= 0.0:
                foot2 = rb2 * rb2 * (1.0 + u * u)
                if cs_lo2 <= foot2 <= cs_hi2:
                    X = mirror * (rb2 * ex + rb2 * u * ey)
                    Y = rb2 * ey - rb2 * u * ex
                    if _skip_not(_fs_bound(p, cpsi, spsi, tx, ty, X, Y), best):
                        best = min(best, sd_fs(p, cpsi, spsi, tx, ty, X, Y))
    return best


@nb.njit(cache=True, inline="always")
def _wrap_pi(angle):
    """An angle difference within one turn, brought to [-pi, pi]."""
    if angle < -math.pi:
        return angle + 2.0 * math.pi
    if angle > math.pi:
        return angle - 2.0 * math.pi
    return angle


@nb.njit(cache=True, inline="always")
def _skip_not(bound, best):
    """Whether a candidate with this distance bound must still be evaluated.

    A positive bound means the point is certainly outside the other solid, so its
    signed distance is at least the bound; a zero bound decides nothing (the point
    may be inside, with a negative distance, which matters where solids overlap).
    """
    return bound == 0.0 or bound < best


@nb.njit(cache=True, inline="always")
def _cs_bound(p, X, Y):
    """A lower bound of the distance from a point outside to the CS, cheaper than sd_cs.

    The CS material lies in {R >= rf2} and in {R >= ra2, angle from the nearest
    space axis >= the smallest space half-angle}, the one at the flank's root end.
    """
    R = math.sqrt(X * X + Y * Y)
    pitch = 2.0 * math.pi / p[Z2]
    beta = math.atan2(X, Y)
    off = abs(beta - pitch * math.floor(beta / pitch + 0.5))
    to_root = max(p[RF2] - R, 0.0)
    to_teeth = max(p[RA2] - R, 0.0)
    gap = p[H_RF2E] - off
    if gap > 0.0:
        to_teeth = max(to_teeth, R * math.sin(min(gap, HALF_PI)))
    return min(to_root, to_teeth)


@nb.njit(cache=True, inline="always")
def _fs_bound(p, cpsi, spsi, tx, ty, X, Y):
    """A lower bound of the distance from a point outside to the FS tooth, cheaper than sd_fs.

    The tooth lies in the disk R <= rf1 and in the sector R <= ra1, |beta| <= the
    flank's largest half-angle (at its foot).
    """
    dx = X - tx
    dy = Y - ty
    x = abs(cpsi * dx - spsi * dy)
    y = spsi * dx + cpsi * dy
    R = math.sqrt(x * x + y * y)
    to_root = max(R - p[RF1], 0.0)
    to_tooth = max(R - p[RA1], 0.0)
    gap = math.atan2(x, y) - p[H_RF1E]
    if gap > 0.0:
        to_tooth = max(to_tooth, R * math.sin(min(gap, HALF_PI)))
    return min(to_root, to_tooth)


@nb.njit(cache=True)
def clearance(p, theta):
    """Profile clearance g(theta) in mm (MODEL.md 4); see clearance_placed."""
    psi, cpsi, spsi, tx, ty = placement_sc(p, math.sin(theta), math.cos(theta))
    return clearance_placed(p, psi, cpsi, spsi, tx, ty)


@nb.njit(cache=True)
def clearance_placed(p, psi, cpsi, spsi, tx, ty):
    """Profile clearance g(theta) in mm (MODEL.md 4): signed distance of the solids.

    g is the minimum of the signed distance of boundary points of one solid to
    the other over a candidate set that holds the minimiser whenever the solids
    are apart: the corners of both outlines (tips, flank feet, base-circle
    junctions), the feet of the flank-flank common normals and the points of the
    tip and root arcs on the line of centres. Where the solids overlap the same
    candidates give the penetration depth at corners and common normals.
    Candidates are taken nearest first, and one whose distance has a lower bound
    (_cs_bound, _fs_bound) at or above the best so far is skipped: a skipped point
    lies outside the other solid, so it cannot lower the minimum.
    """
    best = INF
    ra2 = p[RA2]
    ra1 = p[RA1]

    # Tip corners first, the closing (right, for theta > 0) side first: they are
    # the nearest points almost everywhere, so the bounds below prune the rest.
    first = 1.0 if psi >= 0.0 else -1.0
    pitch = 2.0 * math.pi / p[Z2]
    for mirror in (first, -first):
        X, Y = _to_cs(mirror * p[FS_HI_X], p[FS_HI_Y], cpsi, spsi, tx, ty)
        best = min(best, sd_cs(p, X, Y))
        best = min(best, sd_fs(p, cpsi, spsi, tx, ty, mirror * p[CS_LO_X], p[CS_LO_Y]))

    # FS flank feet and base-circle junctions against the CS.
    for mirror in (1.0, -1.0):
        for which in range(2):
            if which == 0:
                x = p[FS_LO_X]
                y = p[FS_LO_Y]
            else:
                if not (p[RF1E] < p[RB1] < p[RA1E]):
                    continue
                x = p[FS_RADIAL_X]
                y = p[FS_RADIAL_Y]
            X, Y = _to_cs(mirror * x, y, cpsi, spsi, tx, ty)
            if _skip_not(_cs_bound(p, X, Y), best):
                best = min(best, sd_cs(p, X, Y))

    # The other CS corners of the spaces -1, 0, 1 that face the FS tooth.
    for k in range(-1, 2):
        ca = p[COS_PITCH]
        sa = k * p[SIN_PITCH]
        if k == 0:
            ca = 1.0
        for side in (1.0, -1.0):
            if (k == -1 and side < 0) or (k == 1 and side > 0):
                continue  # corners beyond the neighbouring teeth
            for which in range(2):
                if which == 0:
                    if k == 0:
                        continue  # done above
                    x = side * p[CS_LO_X]
                    y = p[CS_LO_Y]
                else:
                    x = side * p[CS_HI_X]
                    y = p[CS_HI_Y]
                X = x * ca + y * sa
                Y = -x * sa + y * ca
                if _skip_not(_fs_bound(p, cpsi, spsi, tx, ty, X, Y), best):
                    best = min(best, sd_fs(p, cpsi, spsi, tx, ty, X, Y))

    # Flank-flank common normals, right side and (mirrored) left side.
    best = _common_normals(p, psi, cpsi, spsi, tx, ty, best)

    # Arcs on the line of centres (tip against root, radially): the common normal
    # of two circular arcs, kept where its foot lies on the arc.
    E = _norm(tx, ty)
    if E > 0.0:
        ux = tx / E
        uy = ty / E
        fs_tip_open = p[RA1E] >= ra1
        fs_root_open = p[RF1E] <= p[RF1]
        cs_tip_open = p[RA2E] <= ra2
        cs_root_open = p[RF2E] >= p[RF2]
        fs_tip_half = p[H_RA1]
        fs_root_half = p[H_RF1]
        cs_tip_half = p[H_RA2]
        cs_root_half = p[H_RF2]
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
                if not _skip_not(_cs_bound(p, X, Y), best):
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
                if not _skip_not(_fs_bound(p, cpsi, spsi, tx, ty, X, Y), best):
                    continue
                d = sd_fs(p, cpsi, spsi, tx, ty, X, Y)
                if d < best:
                    best = d
    return best


@nb.njit(cache=True, inline="always")
def radial_gap(p, cpsi, spsi, tx, ty):
    """A lower bound of g: the CS material lies outside radius min(ra2, ra2e), and
    the FS tooth inside the pitch sector |beta| <= pi/z1 of its tip circle ra1.

    A sector point T + r e(beta) has |.|^2 = |T|^2 + r^2 + 2 r T.e(beta), and
    T.e(beta) <= T.e(psi) + |T| |beta - psi| because e is a unit-speed curve.
    """
    ra1 = p[RA1]
    T2 = tx * tx + ty * ty
    te = tx * spsi + ty * cpsi
    outer = math.sqrt(max(T2 + ra1 * ra1 + 2.0 * ra1 * (te + math.sqrt(T2) * math.pi / p[Z1]), 0.0))
    return min(p[RA2], p[RA2E]) - outer


@nb.njit(cache=True)
def exit_radius(p, theta):
    """CS-frame radius of the FS tooth's axis point at the effective tip radius."""
    psi, tx, ty = placement(p, theta)
    R = p[RA1E]
    return math.hypot(R * math.sin(psi) + tx, R * math.cos(psi) + ty)


@nb.njit(cache=True)
def tip_points(params, thetas):
    """The polar angle in the wave generator's frame and the radius of the FS teeth's axis points at their effective
    tip radii: design i's tooth of cam angle thetas[i, j] at [i, j]. The angle is the CS space's, phi of MODEL.md
    3.6, and the tip's within that space's frame."""
    n, m = thetas.shape
    angle = np.empty((n, m))
    radius = np.empty((n, m))
    for i in range(n):
        p = params[i]
        R = p[RA1E]
        for j in range(m):
            st, ct = math.sin(thetas[i, j]), math.cos(thetas[i, j])
            arc = cam_arc_length(p, st, ct)
            mu, _, _, _, _ = _neutral_point(p, st, ct)
            phi = p[Z1] * (arc + p[H] * mu) / (p[Z2] * p[R_NEUTRAL])
            psi, _, _, tx, ty = placement_arc(p, st, ct, arc)
            x, y = R * math.sin(psi) + tx, R * math.cos(psi) + ty
            angle[i, j] = phi + math.atan2(x, y)
            radius[i, j] = math.hypot(x, y)
    return angle, radius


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
    OUT_THETA_X, OUT_EXIT_G, OUT_G_MIN, OUT_THETA_G_MIN, OUT_C_LOW,
) = range(11)  # fmt: skip
NOUT = 11

GOLDEN = 0.5 * (math.sqrt(5.0) - 1.0)


@nb.njit(cache=True)
def evaluate_design(p, thetas, sin_t, cos_t, arc_nodes, jm, g_skip, win_lo, win_hi, c_row, g_row, out, win_row):
    """Curves and scalar results of one design on the cam-angle grid ``thetas`` (rad).

    sin_t, cos_t and arc_nodes (grid_arc_nodes) depend on the grid only and are
    shared by all designs. Where the radial gap bound of g exceeds g_skip (mm),
    g_row holds that bound instead of g (INF: g everywhere); the minimum of g is
    then exact wherever it is at most g_skip. win_row[j] is the minimum of g over
    the cam-angle window [win_lo[j], win_hi[j]] (see window_minimum).
    """
    n = thetas.size
    tip_radius = np.empty(n)  # CS-frame radius of the FS tip's axis point
    cam_arc = np.empty(n)
    grid_cam_arc(p, sin_t[0], cos_t[0], arc_nodes, cam_arc)
    for k in range(n):
        psi, cpsi, spsi, tx, ty = placement_arc(p, sin_t[k], cos_t[k], cam_arc[k])
        c_row[k] = backlash_placed(p, cpsi, spsi, tx, ty)
        gap = radial_gap(p, cpsi, spsi, tx, ty)
        g_row[k] = gap if gap > g_skip else clearance_placed(p, psi, cpsi, spsi, tx, ty)
        tip_radius[k] = _norm(p[RA1E] * spsi + tx, p[RA1E] * cpsi + ty)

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
    # the smallest c on the grid up to the peak: how far a design without a meshing run is from one
    low = INF
    for k in range(n):
        if thetas[k] > peak:
            break
        if c_row[k] == c_row[k] and c_row[k] < low:
            low = c_row[k]
    out[OUT_C_LOW] = low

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
        if tip_radius[k] <= target:
            if k == 0:
                theta_x = thetas[0]
            else:
                # Illinois regula falsi on the smooth radius, to 1e-13 rad
                lo = prev
                hi = thetas[k]
                f_lo = tip_radius[k - 1] - target
                f_hi = tip_radius[k] - target
                side = 0
                for _ in range(100):
                    mid = hi - f_hi * (hi - lo) / (f_hi - f_lo)
                    if not (lo < mid < hi):
                        mid = 0.5 * (lo + hi)
                    f_mid = exit_radius(p, mid) - target
                    if f_mid <= 0.0:
                        hi = mid
                        f_hi = f_mid
                        if side == -1:
                            f_lo *= 0.5
                        side = -1
                    else:
                        lo = mid
                        f_lo = f_mid
                        if side == 1:
                            f_hi *= 0.5
                        side = 1
                    if hi - lo < 1e-13 or f_mid == 0.0:
                        break
                theta_x = hi
            break
        prev = thetas[k]
    out[OUT_THETA_X] = theta_x
    out[OUT_EXIT_G] = clearance(p, theta_x) if theta_x == theta_x else -INF

    # Minimum of g: every grid local minimum that could hold the minimum is refined
    # by golden-section search on its bracket. Between grid points g can dip below
    # the grid values by about its slope times the step (a V where a tip corner
    # passes a corner), so a local minimum is refined unless even a dip of twice
    # its neighbouring differences keeps it above the best so far.
    kmin = 0
    for k in range(1, n):
        if g_row[k] < g_row[kmin]:
            kmin = k
    # Screen every candidate with a few golden steps, then finish the ones that
    # can still hold the minimum (a screened value is an upper bound of its dip).
    cand_lo = np.empty(n)
    cand_hi = np.empty(n)
    cand_g = np.empty(n)
    cand_t = np.empty(n)
    m = 0
    for k in range(n):
        left = g_row[k - 1] if k > 0 else INF
        right = g_row[k + 1] if k < n - 1 else INF
        if not (g_row[k] <= left and g_row[k] <= right):
            continue
        jump = 0.0
        if k > 0:
            jump = max(jump, abs(g_row[k] - left))
        if k < n - 1:
            jump = max(jump, abs(right - g_row[k]))
        if k == kmin or g_row[k] - 2.0 * jump < g_row[kmin]:
            lo, hi, g_k, t_k = _golden(p, thetas[max(k - 1, 0)], thetas[min(k + 1, n - 1)], g_row[k], thetas[k],
                                       SCREEN_WIDTH)  # fmt: skip
            cand_lo[m], cand_hi[m], cand_g[m], cand_t[m] = lo, hi, g_k, t_k
            m += 1
    best_g = INF
    best_t = thetas[kmin]
    screened_best = cand_g[:m].min()
    for i in range(m):
        if cand_g[i] <= screened_best + SCREEN_MARGIN:
            _, _, g_k, t_k = _golden(p, cand_lo[i], cand_hi[i], cand_g[i], cand_t[i], 2e-6)
            if g_k < best_g:
                best_g = g_k
                best_t = t_k
    out[OUT_G_MIN] = best_g
    out[OUT_THETA_G_MIN] = best_t
    for j in range(win_lo.size):
        win_row[j] = window_minimum(p, thetas, g_row, win_lo[j], win_hi[j]) if win_lo[j] <= win_hi[j] else INF


@nb.njit(cache=True)
def window_minimum(p, thetas, g_row, lo, hi):
    """Minimum of g over the cam angles [lo, hi]: the smallest grid value in the
    window refined by golden-section search between its grid neighbours (clipped
    to the window). A grid value above the skip margin is returned as it is (a
    lower bound of g far from J0)."""
    n = thetas.size
    kb = -1
    best = INF
    for k in range(n):
        if lo <= thetas[k] <= hi and g_row[k] < best:
            best = g_row[k]
            kb = k
    if kb < 0:  # a window between two grid points
        _, _, g, _ = _golden(p, lo, hi, INF, lo, WINDOW_WIDTH)
        return g
    a = max(thetas[max(kb - 1, 0)], lo)
    b = min(thetas[min(kb + 1, n - 1)], hi)
    _, _, g, _ = _golden(p, a, b, best, thetas[kb], WINDOW_WIDTH)
    return g


#: Final bracket (rad) of a window minimum: fine enough that its rounding (the
#: slope of a V-shaped dip times the bracket, about 1e-6 um) stays far below the
#: changes a finite-difference step of the design makes.
WINDOW_WIDTH = 2e-9


#: Bracket width (rad) after the screening steps, and how far above the best
#: screened value (mm) a candidate is still finished.
SCREEN_WIDTH = 5e-4
SCREEN_MARGIN = 5e-4


@nb.njit(cache=True)
def _golden(p, lo, hi, best_g, best_t, width):
    """Golden-section search for the minimum of g on [lo, hi] down to the given width (rad, 2e-6 = 1e-4 deg).

    Returns the final bracket and the best (g, theta) seen, starting from (best_g, best_t).
    """
    x1 = hi - GOLDEN * (hi - lo)
    x2 = lo + GOLDEN * (hi - lo)
    f1 = clearance(p, x1)
    f2 = clearance(p, x2)
    for _ in range(80):
        if hi - lo < width:
            break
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
    for t, f in ((x1, f1), (x2, f2)):
        if f < best_g:
            best_g = f
            best_t = t
    return lo, hi, best_g, best_t


#: Designs per chunk of the parallel loops (set by the callers through
#: numba.parallel_chunksize; it cannot be set inside a cached kernel). The cost of
#: a design varies with its refinements, and small chunks handed out as threads
#: free up keep both cores busy where equal up-front halves leave one idle.
PARALLEL_CHUNK = 4


@nb.njit(cache=True, parallel=True)
def evaluate_population(params, thetas, arc_nodes, jm, g_skip, win_lo, win_hi, c_curves, g_curves, out, win_out):
    """evaluate_design for every row of params, in parallel over designs."""
    sin_t = np.sin(thetas)
    cos_t = np.cos(thetas)
    for i in nb.prange(params.shape[0]):
        evaluate_design(params[i], thetas, sin_t, cos_t, arc_nodes, jm, g_skip, win_lo[i], win_hi[i], c_curves[i],
                        g_curves[i], out[i], win_out[i])  # fmt: skip


@nb.njit(cache=True, parallel=True)
def curves_at(params, thetas, c_out, g_out):
    """c and g of every design at the given angles (rad), no refinement."""
    for i in nb.prange(params.shape[0]):
        p = params[i]
        for k in range(thetas.size):
            psi, cpsi, spsi, tx, ty = placement_sc(p, math.sin(thetas[k]), math.cos(thetas[k]))
            c_out[i, k] = backlash_placed(p, cpsi, spsi, tx, ty)
            g_out[i, k] = clearance_placed(p, psi, cpsi, spsi, tx, ty)


# --------------------------------------------------------------------------- angular backlash


@nb.njit(cache=True)
def neutral_arc(p, theta):
    """MODEL.md 3.5: the neutral arc length s = Se + H mu at cam angle theta (|theta| < pi)."""
    st = math.sin(theta)
    ct = math.cos(theta)
    mu = _neutral_point(p, st, ct)[0]
    return cam_arc_length(p, st, ct) + p[H] * mu


@nb.njit(cache=True)
def cam_angle_at_neutral_arc(p, s):
    """The cam angle whose neutral arc length is s (|s| < pi r), by the secant method to 1e-15 rad.

    s(theta) is smooth, odd and increasing with ds/dtheta within a few per cent of
    r, so from s / r and a step of slope r the secant converges in four or five
    evaluations.
    """
    return cam_angle_near(p, s, 0.0, 0.0, p[R_NEUTRAL])[0]


@nb.njit(cache=True)
def cam_angle_near(p, s, s_near, t_near, slope):
    """cam_angle_at_neutral_arc from a neighbouring arc length s_near, its cam angle t_near and the slope ds/dtheta
    there (from the major axis: 0, 0, r): a neighbour's saves about half the evaluations. Returns the angle and the
    secant's last slope over a step of more than 1e-9 mm (the next guess's)."""
    t0 = t_near + (s - s_near) / slope
    f0 = neutral_arc(p, t0) - s
    t1 = t0 - f0 / slope
    for _ in range(50):
        if t1 == t0:
            break
        f1 = neutral_arc(p, t1) - s
        if f1 == 0.0 or f1 == f0:
            break
        if abs(f1 - f0) > 1e-9:
            slope = (f1 - f0) / (t1 - t0)
        t2 = t1 - f1 * (t1 - t0) / (f1 - f0)
        t0, f0, t1 = t1, f1, t2
        if abs(t1 - t0) <= 1e-15:
            break
    return t1, slope


@nb.njit(cache=True)
def turned_clearance(p, u, phi, delta):
    """g of the FS tooth of undeformed angle u (rad, relative to the cam) with the flexspline turned by delta,
    against the CS space frame phi it sits in at delta = 0 (hdcad/MODEL.md 4, angular backlash)."""
    return _turned(p, u, phi, delta, -u, 0.0, p[R_NEUTRAL])[0]


@nb.njit(cache=True)
def _turned(p, u, phi, delta, delta_near, t_near, slope):
    """turned_clearance, its cam angle sought from a neighbouring turn's, delta_near's cam angle t_near and the
    slope ds/dtheta there (cam_angle_near); returns g, the cam angle and the slope."""
    r = p[R_NEUTRAL]
    theta, slope = cam_angle_near(p, r * (u + delta), r * (u + delta_near), t_near, slope)
    st = math.sin(theta)
    ct = math.cos(theta)
    mu, smu, cmu, nx, ny = _neutral_point(p, st, ct)
    psi, cpsi, spsi, tx, ty = _in_cs_frame(p, mu, smu, cmu, nx, ny, phi)
    return clearance_placed(p, psi, cpsi, spsi, tx, ty), theta, slope


# Layout of the angular backlash results: the turn closing a clearance in each
# direction (rad, both >= 0), the teeth that close, the smallest clearance at rest (mm).
ANG_PLUS, ANG_MINUS, ANG_TOOTH_PLUS, ANG_TOOTH_MINUS, ANG_REST = range(5)
NANG = 5
#: A tooth counts as closed at a clearance of 1e-8 mm: the turn is then within
#: 1e-8 mm / (dg/d delta) of the root, under 1e-3 arcsec.
CONTACT_MM = 1e-8


@nb.njit(cache=True)
def _first_contact(p, u, phi, sign, g0, lipschitz, limit, theta0, slope0):
    """The smallest turn d in (0, limit) with g(sign d) = 0, or limit if there is none; theta0 the cam angle of
    the tooth at rest and slope0 ds/dtheta there (cam_angle_near), each turn's cam angle sought from the last one's.

    Sphere tracing: |dg/d delta| <= lipschitz, so a step of g / lipschitz cannot
    pass the first root; a secant step that lands beyond the root is kept as the
    bracket of an Illinois search, one that lands short is a new safe point.
    """
    d = 0.0
    g = g0
    d_prev = -1.0
    g_prev = 0.0
    last, theta, slope = 0.0, theta0, slope0  # the last turn evaluated, its cam angle and slope
    for _ in range(400):
        if g <= CONTACT_MM:
            return d
        nxt = d + g / lipschitz
        if d_prev >= 0.0 and g_prev > g:
            secant = d + g * (d - d_prev) / (g_prev - g)
            if secant > nxt:
                nxt = min(secant, limit)
        if nxt >= limit:
            nxt = limit
        g_nxt, theta, slope = _turned(p, u, phi, sign * nxt, sign * last, theta, slope)
        last = nxt
        if g_nxt < 0.0:
            # bracket [d, nxt]: Illinois regula falsi on g
            lo, hi, f_lo, f_hi = d, nxt, g, g_nxt
            side = 0
            for _ in range(200):
                mid = hi - f_hi * (hi - lo) / (f_hi - f_lo)
                if not (lo < mid < hi):
                    mid = 0.5 * (lo + hi)
                f_mid, theta, slope = _turned(p, u, phi, sign * mid, sign * last, theta, slope)
                last = mid
                if f_mid < 0.0:
                    hi, f_hi = mid, f_mid
                    if side == -1:
                        f_lo *= 0.5
                    side = -1
                else:
                    lo, f_lo = mid, f_mid
                    if side == 1:
                        f_hi *= 0.5
                    side = 1
                if f_mid <= CONTACT_MM and f_mid >= 0.0 or hi - lo < 1e-13:
                    return lo
            return lo
        if nxt >= limit:
            return limit
        d_prev, g_prev = d, g
        d, g = nxt, g_nxt
    return d


@nb.njit(cache=True)
def angular_backlash(p, wg, lipschitz, out):
    """The flexspline turns that close the smallest clearance at wave-generator angle wg (hdcad/MODEL.md 4).

    Every FS tooth k sits at the undeformed angle u = 2 pi k/z1 - (1 + 2/z1) wg,
    folded into [-pi/2, pi/2) (the two lobes are alike), in the CS space frame
    phi = z1 u / z2. Teeth are tried in the order of a lower bound of their
    clearance at rest (radial_gap), and one whose clearance exceeds lipschitz
    times the best turn so far cannot close first. NaN where the teeth overlap at
    rest; a turn of half an FS pitch is the limit (a tooth that passes it would
    change spaces).
    """
    z1 = int(p[Z1])
    limit = math.pi / z1
    # with z1 even, tooth k + z1/2 folds onto tooth k (its u is larger by pi): the first half is every tooth
    if z1 % 2 == 0:
        z1 //= 2
    u = np.empty(z1)
    phi = np.empty(z1)
    place = np.empty((z1, 5))
    bound = np.empty(z1)  # a lower bound of each tooth's clearance at rest
    rest_angle = np.empty((z1, 2))  # each tooth's cam angle at rest and ds/dtheta there (_first_contact's start)
    for k in range(z1):
        uk = 2.0 * math.pi * k / p[Z1] - (1.0 + 2.0 / p[Z1]) * wg
        uk -= math.pi * math.floor(uk / math.pi + 0.5)
        u[k] = uk
        phi[k] = p[Z1] * uk / p[Z2]
        theta, rest_angle[k, 1] = cam_angle_near(p, p[R_NEUTRAL] * uk, 0.0, 0.0, p[R_NEUTRAL])
        rest_angle[k, 0] = theta
        mu, smu, cmu, nx, ny = _neutral_point(p, math.sin(theta), math.cos(theta))
        psi, cpsi, spsi, tx, ty = _in_cs_frame(p, mu, smu, cmu, nx, ny, phi[k])
        place[k, 0], place[k, 1], place[k, 2], place[k, 3], place[k, 4] = psi, cpsi, spsi, tx, ty
        bound[k] = radial_gap(p, cpsi, spsi, tx, ty)
    order = np.argsort(bound)
    g0 = np.full(z1, NAN)  # exact clearance at rest, computed where a bound cannot decide
    rest = INF
    for j in range(z1):
        k = order[j]
        if bound[k] >= rest:
            break
        g0[k] = clearance_placed(p, place[k, 0], place[k, 1], place[k, 2], place[k, 3], place[k, 4])
        rest = min(rest, g0[k])
    out[ANG_REST] = rest
    if not rest > 0.0:
        out[ANG_PLUS] = NAN
        out[ANG_MINUS] = NAN
        out[ANG_TOOTH_PLUS] = -1
        out[ANG_TOOTH_MINUS] = -1
        return
    for direction in range(2):
        sign = 1.0 if direction == 0 else -1.0
        best = limit
        tooth = -1
        for j in range(z1):
            k = order[j]
            if bound[k] >= lipschitz * best:
                break
            if g0[k] != g0[k]:
                g0[k] = clearance_placed(p, place[k, 0], place[k, 1], place[k, 2], place[k, 3], place[k, 4])
            if g0[k] >= lipschitz * best:
                continue
            d = _first_contact(p, u[k], phi[k], sign, g0[k], lipschitz, best, rest_angle[k, 0], rest_angle[k, 1])
            if d < best:
                best = d
                tooth = k
        out[ANG_PLUS + direction] = best if tooth >= 0 else NAN
        out[ANG_TOOTH_PLUS + direction] = tooth


@nb.njit(cache=True, parallel=True)
def angular_backlash_population(params, lipschitz, wg_angles, out):
    """angular_backlash of every design (rows of params) at every wave-generator angle: out (n, k, NANG)."""
    for i in nb.prange(params.shape[0]):
        for j in range(wg_angles.size):
            angular_backlash(params[i], wg_angles[j], lipschitz[i], out[i, j])


@nb.njit(cache=True)
def lobe_teeth(p, lip, reach, at, depth, gap):
    """One lobe's teeth at wave-generator angle 0 (tooth 0 on the major axis, the others within a quarter turn of
    it): their tips' polar angles (rad, the wave generator's frame), how far each tip stands over the circular
    spline's effective tip circle (mm), and the flexspline turn (rad) that closes its working flank (inf: none
    within half a pitch; not sought for a tooth whose tip stands no more than `reach` mm over). Returns their
    count."""
    z1 = int(p[Z1])
    limit = math.pi / p[Z1]
    R = p[RA1E]
    over = min(p[RA2], p[RA2E])
    count = 0
    r = p[R_NEUTRAL]
    u_last, theta, slope = 0.0, 0.0, r  # the last tooth's u, cam angle and ds/dtheta there (the major axis first)
    for tooth in range(-(z1 // 4) - 1, z1 // 4 + 2):
        u = 2.0 * math.pi * tooth / p[Z1]
        if not -0.5 * math.pi <= u < 0.5 * math.pi:
            continue
        k = count
        count += 1
        theta, slope = cam_angle_near(p, r * u, r * u_last, theta, slope)
        u_last = u
        st, ct = math.sin(theta), math.cos(theta)
        arc = cam_arc_length(p, st, ct)
        mu, smu, cmu, nx, ny = _neutral_point(p, st, ct)
        phi = p[Z1] * (arc + p[H] * mu) / (p[Z2] * r)
        psi, _, _, tx, ty = placement_arc(p, st, ct, arc)
        x, y = R * math.sin(psi) + tx, R * math.cos(psi) + ty
        at[k] = phi + math.atan2(x, y)
        depth[k] = math.hypot(x, y) - over
        space = p[Z1] * u / p[Z2]
        if depth[k] <= reach:
            gap[k] = math.inf
            continue
        # its clearance at rest, from the same placement (turned_clearance at no turn)
        psi, cpsi, spsi, tx, ty = _in_cs_frame(p, mu, smu, cmu, nx, ny, space)
        g0 = clearance_placed(p, psi, cpsi, spsi, tx, ty)
        if g0 <= 0.0:
            gap[k] = 0.0  # in contact at rest
        else:
            turn = _first_contact(p, u, space, 1.0, g0, lip, limit, theta, slope)
            gap[k] = math.inf if turn >= limit else turn
    return count


@nb.njit(cache=True, parallel=True)
def lobe_teeth_population(params, lipschitz, reach, at, depth, gap, count):
    """lobe_teeth of every design (rows of params) into rows of at, depth, gap; count[i] their number."""
    for i in nb.prange(params.shape[0]):
        count[i] = lobe_teeth(params[i], lipschitz[i], reach[i], at[i], depth[i], gap[i])
