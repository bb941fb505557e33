"""Penalty contact of rigid bodies along z with the nodes of the model (ldem.model.contact).

The body's cross-section is a capsule: the points within r of a segment of half-length h
through its centre c along t = (cos theta, sin theta, 0). For a node at p::

    s = clamp((p - c) . t, -h, h),   q = c + s t,   g = |p - q| - r,   n = (p - q) / |p - q|

(in the xy-plane). While g < 0 the node gets f_n = -k g n, the energy 0.5 k g^2 is stored;
for g >= 0 the force is exactly zero. With friction (mu > 0) a stick point a on the body's
surface (held in the body's frame, so that it moves and turns with the body) pulls the node
with the tangential spring f_t = -k (d - (d . n) n), d = p - a; when |f_t| > mu |f_n| the
node slides: f_t is scaled to mu |f_n|, the stick point moves to the surface point under
p + f_t / k, and the slip dissipates mu |f_n| (|f_trial| - mu |f_n|) / k. The stick point is
set (zero tangential force) when a node comes into contact and forgotten when it leaves.

The body takes -f at the node (normal) and at the stick point (tangential): its moment about
the axis, M = sum ((p - c) x (-f_n) + (a - c) x (-f_t))_z, is -dE/dtheta. A body that turns
freely takes the angle with M = 0 (:func:`rigid_contact`): the structure's energy minimised
over theta, whose Hessian is at most that at fixed theta, so the free rotation needs no
inertia and keeps the time step of the fixed one.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

#: Outputs of :func:`body_forces` (the columns of ``out``).
FX, FY, FZ, MOMENT, E_NORMAL, E_TANGENT, DISSIPATION, PENETRATION, K_THETA, N_ACTIVE = range(10)
N_OUT = 10
#: Iterations of the free rotation's moment balance, and its tolerance relative to the
#: moment of the contact forces at the body's size.
MAX_ITERATIONS = 60
MOMENT_TOLERANCE = 1e-12


@nb.njit(cache=True, inline="always")
def capsule_gap(px, py, cx, cy, tx, ty, h, r):
    """(g [m], nx, ny, s [m]) of the point (px, py) [m] against the capsule of centre (cx, cy),
    direction (tx, ty), half-length h and radius r [m]: the signed gap, the outward normal and
    the coordinate of the nearest point of the segment (a point on the segment gets the
    normal (-ty, tx))."""
    dx = px - cx
    dy = py - cy
    s = dx * tx + dy * ty
    if s > h:
        s = h
    elif s < -h:
        s = -h
    ex = dx - s * tx
    ey = dy - s * ty
    d = math.sqrt(ex * ex + ey * ey)
    if d > 0.0:
        return d - r, ex / d, ey / d, s
    return -r, -ty, tx, s


@nb.njit(cache=True)
def body_forces(x, ids, k, mu, centre, theta, geometry, anchor, fc, commit, out):
    """Contact forces of one rigid body on its nodes at positions x.

    x : (n_rows, 3) positions [m] (rows = node ids); ids : (n_c,) int64 the body's nodes; k :
    (n_c,) penalties [N/m]; mu : friction coefficient; centre : (2,) the body's centre [m];
    theta : its angle [rad]; geometry : (2,) [half-length, radius] [m]; anchor : (n_c, 4) stick
    points [xi_x, xi_y (body frame, from the centre) [m], z [m], 1.0 if set], updated when
    ``commit``; fc : (n_c, 3) the forces on the nodes [N], set; out : (N_OUT,) set to the force
    on the structure (FX, FY, FZ) [N], the moment on the body MOMENT [N m], the stored energies
    E_NORMAL, E_TANGENT [J], the slip's DISSIPATION [J], the largest PENETRATION -g [m] (0
    without contact), K_THETA = sum k |p - c|^2 over the touching nodes [N m] (a bound of
    d^2 E / d theta^2) and N_ACTIVE.
    """
    h = geometry[0]
    r = geometry[1]
    cx = centre[0]
    cy = centre[1]
    tx = math.cos(theta)
    ty = math.sin(theta)
    for j in range(N_OUT):
        out[j] = 0.0
    for i in range(ids.shape[0]):
        node = ids[i]
        px = x[node, 0]
        py = x[node, 1]
        pz = x[node, 2]
        g, nx, ny, s = capsule_gap(px, py, cx, cy, tx, ty, h, r)
        if not g < 0.0:
            fc[i, 0] = 0.0
            fc[i, 1] = 0.0
            fc[i, 2] = 0.0
            if commit:
                anchor[i, 3] = 0.0
            continue
        ki = k[i]
        fn = -ki * g
        fx = fn * nx
        fy = fn * ny
        fz = 0.0
        out[E_NORMAL] += 0.5 * ki * g * g
        if -g > out[PENETRATION]:
            out[PENETRATION] = -g
        dx = px - cx
        dy = py - cy
        out[MOMENT] -= dx * fy - dy * fx
        out[K_THETA] += ki * (dx * dx + dy * dy)
        out[N_ACTIVE] += 1.0
        if mu > 0.0:
            # the stick point in the model's frame (a new contact: the surface point under p)
            if anchor[i, 3] > 0.0:
                ax = cx + tx * anchor[i, 0] - ty * anchor[i, 1]
                ay = cy + ty * anchor[i, 0] + tx * anchor[i, 1]
                az = anchor[i, 2]
            else:
                ax = px - g * nx
                ay = py - g * ny
                az = pz
            ddx = px - ax
            ddy = py - ay
            ddz = pz - az
            dn = ddx * nx + ddy * ny
            gx = -ki * (ddx - dn * nx)
            gy = -ki * (ddy - dn * ny)
            gz = -ki * ddz
            ft = math.sqrt(gx * gx + gy * gy + gz * gz)
            cap = mu * fn
            if ft > cap:
                scale = cap / ft
                out[DISSIPATION] += cap * (ft - cap) / ki
                gx *= scale
                gy *= scale
                gz *= scale
                # the stick point follows: the surface point under p + f_t / k
                qx = px + gx / ki
                qy = py + gy / ki
                g2, n2x, n2y, _ = capsule_gap(qx, qy, cx, cy, tx, ty, h, r)
                ax = qx - g2 * n2x
                ay = qy - g2 * n2y
                az = pz + gz / ki
                ft = cap
            out[E_TANGENT] += 0.5 * ft * ft / ki
            out[MOMENT] -= (ax - cx) * gy - (ay - cy) * gx
            fx += gx
            fy += gy
            fz += gz
            if commit:
                ex = ax - cx
                ey = ay - cy
                anchor[i, 0] = tx * ex + ty * ey
                anchor[i, 1] = -ty * ex + tx * ey
                anchor[i, 2] = az
                anchor[i, 3] = 1.0
        fc[i, 0] = fx
        fc[i, 1] = fy
        fc[i, 2] = fz
        out[FX] += fx
        out[FY] += fy
        out[FZ] += fz


@nb.njit(cache=True)
def rigid_contact(x, ids, k, mu, centre, theta, geometry, free, anchor, fc, out):
    """The contact of one rigid body at x (arguments as :func:`body_forces`); returns its angle
    [rad]: ``theta`` if it does not turn (``free`` False), else the angle from ``theta`` on at
    which the moment on it vanishes (iterations theta += M / K_THETA, monotone since K_THETA
    bounds dM/dtheta, until |M| <= MOMENT_TOLERANCE x the moment of the contact forces at the
    body's size). Commits the stick points at that angle."""
    if free:
        size = geometry[0] + geometry[1]
        for _ in range(MAX_ITERATIONS):
            body_forces(x, ids, k, mu, centre, theta, geometry, anchor, fc, False, out)
            scale = size * (abs(out[FX]) + abs(out[FY]) + abs(out[FZ]))
            if out[K_THETA] <= 0.0 or abs(out[MOMENT]) <= MOMENT_TOLERANCE * scale:
                break
            step = out[MOMENT] / out[K_THETA]
            if theta + step == theta:
                break
            theta += step
    body_forces(x, ids, k, mu, centre, theta, geometry, anchor, fc, True, out)
    return theta


@nb.njit(cache=True)
def contacts_forces(x, c_ids, c_lo, c_k, c_body, centres, thetas, f_out, anchor, fc, outs):
    """Every body's contact at x: body b owns the nodes c_ids[c_lo[b]:c_lo[b + 1]].

    c_k : (n_cn,) penalties [N/m]; c_body : (n_bodies, 4) per body [mu, half-length, radius,
    free (1.0) or fixed (0.0)]; centres : (n_bodies, 2) [m]; thetas : (n_bodies,) angles
    [rad], updated; anchor : (n_cn, 4), fc : (n_cn, 3), outs : (n_bodies, N_OUT) as
    :func:`body_forces`; f_out : (n_rows, 3) the forces on the nodes are added to it [N].
    """
    for b in range(c_body.shape[0]):
        lo = c_lo[b]
        hi = c_lo[b + 1]
        thetas[b] = rigid_contact(x, c_ids[lo:hi], c_k[lo:hi], c_body[b, 0], centres[b], thetas[b], c_body[b, 1:3],
                                  c_body[b, 3] > 0.0, anchor[lo:hi], fc[lo:hi], outs[b])
        for i in range(lo, hi):
            node = c_ids[i]
            f_out[node, 0] += fc[i, 0]
            f_out[node, 1] += fc[i, 1]
            f_out[node, 2] += fc[i, 2]


@nb.njit(cache=True)
def contact_gaps(x, ids, centre, theta, geometry, g, normal):
    """The signed gaps g (n_c,) [m] and outward normals normal (n_c, 2) of the nodes ``ids`` at
    positions x against one body (arguments as :func:`body_forces`), set."""
    tx = math.cos(theta)
    ty = math.sin(theta)
    for i in range(ids.shape[0]):
        gi, nx, ny, _ = capsule_gap(x[ids[i], 0], x[ids[i], 1], centre[0], centre[1], tx, ty, geometry[0],
                                    geometry[1])
        g[i] = gi
        normal[i, 0] = nx
        normal[i, 1] = ny


def empty_anchor(n: int) -> np.ndarray:
    """(n, 4) stick points of n contact nodes, none set."""
    return np.zeros((n, 4))


@nb.njit(cache=True)
def contact_step(x, c_ids, c_lo, c_k, c_body, centres, before, after, thetas, f_out, anchor, fc, outs):
    """The contact of one explicit step n: every body's forces at x (n_rows, 3) [m] with the
    bodies at ``centres`` (n_bodies, 2) [m] (arguments as :func:`contacts_forces`), set into
    f_out at the contact nodes (zeroed there first; f_out is zero elsewhere); returns (the
    work of the moving bodies, sum_b F_b . (after_b - before_b) / 2 with their centres at
    t_n+1 and t_n-1 [J]; the energy the slip dissipated [J]), summed body after body."""
    for i in range(c_ids.shape[0]):
        node = c_ids[i]
        f_out[node, 0] = 0.0
        f_out[node, 1] = 0.0
        f_out[node, 2] = 0.0
    contacts_forces(x, c_ids, c_lo, c_k, c_body, centres, thetas, f_out, anchor, fc, outs)
    work = 0.0
    dissipated = 0.0
    for b in range(c_body.shape[0]):
        for d in range(2):
            work += outs[b, FX + d] * (0.5 * (after[b, d] - before[b, d]))
        dissipated += outs[b, DISSIPATION]
    return work, dissipated
