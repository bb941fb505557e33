"""Plain NumPy references of the contact kernels (ldem.kernels.contact), for parity tests.

Whole-array expressions that read like the equations of ldem.kernels.contact: the capsule's
gap and normal, the penalty force, the stick points and Coulomb's cap, the moment, and the
free rotation's moment balance.
"""

from __future__ import annotations

import numpy as np


def capsule_gap_ref(p, centre, theta, geometry):
    """(g (n,) [m], n (n, 2), s (n,) [m]) of the points p (n, 2) [m] against the capsule of
    ``centre`` (2,), angle theta, geometry [half-length, radius]."""
    h, r = geometry
    t = np.array([np.cos(theta), np.sin(theta)])
    d = p - centre
    s = np.clip(d @ t, -h, h)
    e = d - s[:, None] * t
    dist = np.linalg.norm(e, axis=1)
    on_axis = dist == 0
    normal = np.where(on_axis[:, None], np.array([-t[1], t[0]]), e / np.where(on_axis, 1.0, dist)[:, None])
    return dist - r, normal, s


def body_forces_ref(x, ids, k, mu, centre, theta, geometry, anchor):
    """(fc (n_c, 3) [N], out (N_OUT,), new anchor (n_c, 4)) of :func:`ldem.kernels.contact.body_forces`."""
    centre = np.asarray(centre, float)
    p = x[ids]
    g, n, _ = capsule_gap_ref(p[:, :2], centre, theta, geometry)
    act = g < 0
    fn = np.where(act, -k * g, 0.0)
    f = np.zeros((len(ids), 3))
    f[:, :2] = fn[:, None] * n
    arm = p[:, :2] - centre
    moment = -np.sum(arm[:, 0] * f[:, 1] - arm[:, 1] * f[:, 0])
    e_t = dissipation = 0.0
    new = anchor.copy()
    new[~act, 3] = 0.0
    if mu > 0:
        c, s_ = np.cos(theta), np.sin(theta)
        R = np.array([[c, -s_], [s_, c]])
        a = np.zeros((len(ids), 3))
        a[:, :2] = np.where(anchor[:, 3:4] > 0, centre + anchor[:, :2] @ R.T, p[:, :2] - g[:, None] * n)
        a[:, 2] = np.where(anchor[:, 3] > 0, anchor[:, 2], p[:, 2])
        d = p - a
        n3 = np.column_stack([n, np.zeros(len(ids))])
        d_t = d - np.sum(d * n3, axis=1)[:, None] * n3
        ft = -k[:, None] * d_t
        size = np.linalg.norm(ft, axis=1)
        cap = mu * fn
        slide = act & (size > cap)
        scale = np.where(slide, cap / np.where(size > 0, size, 1.0), 1.0)
        dissipation = float(np.sum(np.where(slide, cap * (size - cap) / k, 0.0)))
        ft = ft * scale[:, None]
        q = p[:, :2] + ft[:, :2] / k[:, None]
        g2, n2, _ = capsule_gap_ref(q, centre, theta, geometry)
        a_slide = np.column_stack([q - g2[:, None] * n2, p[:, 2] + ft[:, 2] / k])
        a = np.where(slide[:, None], a_slide, a)
        ft[~act] = 0.0
        e_t = float(np.sum(np.where(act, 0.5 * np.sum(ft * ft, axis=1) / k, 0.0)))
        moment -= np.sum((a[:, 0] - centre[0]) * ft[:, 1] - (a[:, 1] - centre[1]) * ft[:, 0])
        f += ft
        local = (a[:, :2] - centre) @ R
        new[act] = np.column_stack([local, a[:, 2], np.ones(len(ids))])[act]
    out = np.zeros(10)
    out[0:3] = f.sum(axis=0)
    out[3] = moment
    out[4] = float(np.sum(0.5 * k * np.where(act, g, 0.0) ** 2))
    out[5] = e_t
    out[6] = dissipation
    out[7] = float(np.max(-g[act])) if act.any() else 0.0
    out[8] = float(np.sum(np.where(act, k * np.sum(arm * arm, axis=1), 0.0)))
    out[9] = float(act.sum())
    return f, out, new


def rigid_contact_ref(x, ids, k, mu, centre, theta, geometry, free, anchor, max_iterations=60, tol=1e-12):
    """(theta, fc, out, new anchor) of :func:`ldem.kernels.contact.rigid_contact`."""
    if free:
        size = geometry[0] + geometry[1]
        for _ in range(max_iterations):
            _, out, _ = body_forces_ref(x, ids, k, mu, centre, theta, geometry, anchor)
            if out[8] <= 0 or abs(out[3]) <= tol * size * np.abs(out[:3]).sum():
                break
            step = out[3] / out[8]
            if theta + step == theta:
                break
            theta += step
    f, out, new = body_forces_ref(x, ids, k, mu, centre, theta, geometry, anchor)
    return theta, f, out, new
