"""Plain NumPy references of the Numba kernels (clarity first; for parity tests).

Each ``*_ref`` computes what the kernel of the same name computes, as a new array, with loops
or whole-array expressions that read like the equations of the kernel modules' docstrings.
The reference of the compiled step driver (ldem.kernels.driver) is ldem.dynamics.step.step,
one kernel call per part of the step (tests/verification/test_driver.py).
"""

from __future__ import annotations

import numpy as np

from ldem.kernels.bars import RESIDUAL

_TINY = 1e-300
_SIGNS = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                   [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=np.float64)


# --- bars ----------------------------------------------------------------------------------

def envelope_ref(eps, eps_p, eps_u):
    """Tension envelope (force / EA) of the bilinear law, vectorised [-]."""
    eps = np.asarray(eps, float)
    soft = eps_p * (eps_u - eps) / (eps_u - eps_p)
    return np.where(eps <= eps_p, eps, np.where(eps < eps_u, soft, 0.0))


def bar_law_ref(eps, eps_hist, eps_p, eps_u, law):
    """(s = force / EA, new history) of the bar law at the strain eps (from the crushed length)
    [-], vectorised."""
    if law == RESIDUAL:
        env = np.where(eps < 0, eps, envelope_ref(eps, eps_p, eps_u))
        s = np.minimum(eps - eps_hist, env)
        return s, np.maximum(eps_hist, np.minimum(eps - s, eps_u))
    kappa = np.maximum(eps_hist, eps)
    ratio = np.where(kappa > eps_p, envelope_ref(kappa, eps_p, eps_u) / np.maximum(kappa, _TINY), 1.0)
    return np.where(eps > 0, eps * ratio, eps), kappa


def bar_forces_ref(x, bars, L0, EA, eps_p, eps_u, eps_hist, law, eps_crush=None, eps_c=None, eps_d=None):
    """Reference of :func:`ldem.kernels.bars.bar_forces` on model-order arrays: (f (n_nodes, 3) [N],
    new eps_hist), and with crushing (eps_crush, eps_c, eps_d (n_bars,) [-]) also the new
    eps_crush: the law at the strain from the crushed length, s capped below by
    min(eps + eps_d, 0) - eps_c, the plastic strain lowered by what the cap took."""
    d = x[bars[:, 1]] - x[bars[:, 0]]
    length = np.linalg.norm(d, axis=1)
    eps_total = (length - L0) / L0
    eps = eps_total - (eps_crush if eps_crush is not None else 0.0)
    s, new = bar_law_ref(eps, eps_hist, eps_p, eps_u, law)
    if eps_crush is not None:
        cap = np.minimum(eps_total + eps_d, 0.0) - eps_c
        crushed = eps_crush + np.minimum(s - cap, 0.0)
        s = np.maximum(s, cap)
    g = (EA * s / length)[:, None] * d
    f = np.zeros_like(x)
    np.add.at(f, bars[:, 0], -g)
    np.add.at(f, bars[:, 1], g)
    return (f, new) if eps_crush is None else (f, new, crushed)


# --- hexahedra -----------------------------------------------------------------------------

def centre_gradients_ref(X_e):
    """dN_a/dX (8, 3) [1/m] at the centre of an element with nodes X_e (8, 3) [m]."""
    dN = _SIGNS / 8.0                       # dN_a/dxi at xi = 0
    J0 = X_e.T @ dN                         # dX_i/dxi_j
    return dN @ np.linalg.inv(J0)


def _rotation_ref(F):
    """Orthogonal polar factor of F (3, 3) from its singular value decomposition."""
    W, _, Vt = np.linalg.svd(F)
    return W @ Vt


def _local_ref(x, X, nodes, g):
    """(R, u_l (24,)) of one element with node ids ``nodes`` and centre gradients g (8, 3)."""
    dx = x[nodes] - x[nodes].mean(axis=0)
    dX = X[nodes] - X[nodes].mean(axis=0)
    R = _rotation_ref(dx.T @ g)
    return R, (dx @ R - dX).ravel()


def hex_forces_ref(x, X, hexes, hex_type, K, dNdX):
    """Reference of :func:`ldem.kernels.hex8.hex_forces`: internal forces (n_nodes, 3) [N]."""
    f = np.zeros_like(np.asarray(x, dtype=np.float64))
    for e, nodes in enumerate(hexes):
        t = hex_type[e]
        R, ul = _local_ref(x, X, nodes, dNdX[t])
        f[nodes] += (K[t] @ ul).reshape(8, 3) @ R.T
    return f


def hex_energies_ref(x, X, hexes, hex_type, K, K1):
    """Reference of :func:`ldem.kernels.hex8.hex_energies`: (elastic, hourglass) [J]."""
    elastic = hourglass = 0.0
    for e, nodes in enumerate(hexes):
        t = hex_type[e]
        _, ul = _local_ref(x, X, nodes, centre_gradients_ref(X[nodes]))
        elastic += 0.5 * ul @ K[t] @ ul
        hourglass += 0.5 * ul @ (K[t] - K1[t]) @ ul
    return elastic, hourglass


def hex_stresses_ref(x, X, hexes, hex_type, dNdX, E_of_hex, nu_of_hex):
    """Reference of :func:`ldem.kernels.hex8.hex_stresses`: (n_hex, 6) [Pa], Voigt xx, yy, zz, yz, xz, xy."""
    out = np.empty((len(hexes), 6))
    for e, nodes in enumerate(hexes):
        g = dNdX[hex_type[e]]
        R, ul = _local_ref(x, X, nodes, g)
        eps = 0.5 * (ul.reshape(8, 3).T @ g + g.T @ ul.reshape(8, 3))
        E, nu = E_of_hex[e], nu_of_hex[e]
        sigma = E / (1 + nu) * (eps + nu / (1 - 2 * nu) * np.trace(eps) * np.eye(3))
        s = R @ sigma @ R.T
        out[e] = s[[0, 1, 2, 1, 0, 0], [0, 1, 2, 2, 2, 1]]
    return out


def point_forces_ref(x, v, X, nodes, type_id, b, volume, gamma, Kq, cq, moduli):
    """Reference of :func:`ldem.kernels.onepoint.point_forces`: (f_int (n_nodes, 3),
    viscous hourglass forces (n_nodes, 3)) [N], from the local displacements u_l and the
    velocities v [m/s]: f = R (V B^T sigma + gamma^T Kq (gamma u_l)) + gamma^T cq (gamma v)."""
    f = np.zeros_like(np.asarray(x, dtype=np.float64))
    f_hg = np.zeros_like(f)
    for e, n in enumerate(nodes):
        t = type_id[e]
        R, ul = _local_ref(x, X, n, b[t])
        u = ul.reshape(8, 3)
        eps = 0.5 * (u.T @ b[t] + b[t].T @ u)
        lam, mu = moduli[t]
        sigma = lam * np.trace(eps) * np.eye(3) + 2.0 * mu * eps
        q = (gamma[t] @ u).ravel()                                  # index 3 alpha + i
        f_l = volume[t] * b[t] @ sigma + gamma[t].T @ (Kq[t] @ q).reshape(4, 3)
        visc = gamma[t].T @ (cq[t] * (gamma[t] @ v[n]))
        f[n] += f_l @ R.T + visc
        f_hg[n] += visc
    return f, f_hg


def point_energies_ref(x, X, nodes, type_id, b, volume, gamma, Kq, moduli):
    """Reference of :func:`ldem.kernels.onepoint.point_energies`: (elastic, hourglass) [J]."""
    elastic = hourglass = 0.0
    for e, n in enumerate(nodes):
        t = type_id[e]
        _, ul = _local_ref(x, X, n, b[t])
        u = ul.reshape(8, 3)
        eps = 0.5 * (u.T @ b[t] + b[t].T @ u)
        lam, mu = moduli[t]
        sigma = lam * np.trace(eps) * np.eye(3) + 2.0 * mu * eps
        q = (gamma[t] @ u).ravel()
        h = 0.5 * q @ Kq[t] @ q
        elastic += 0.5 * volume[t] * np.sum(sigma * eps) + h
        hourglass += h
    return elastic, hourglass


# --- time update -----------------------------------------------------------------------------

def leapfrog_ref(x, v, f_int, f_ext, inv_mass, free, dt, alpha):
    """Reference of the leapfrog of :func:`ldem.kernels.integrate.update`: (x, v, damping
    power [W], kinetic energy [J]) as new arrays, internal forces f_int (n_nodes, 3) [N]."""
    c1 = (1.0 - 0.5 * alpha * dt) / (1.0 + 0.5 * alpha * dt)
    c2 = dt / (1.0 + 0.5 * alpha * dt)
    v_new = (c1 * v + c2 * inv_mass[:, None] * (f_ext - f_int)) * free
    m = np.where(inv_mass > 0, 1.0 / np.where(inv_mass > 0, inv_mass, 1.0), 0.0)
    vm2 = np.sum(m[:, None] * (0.5 * (v + v_new)) ** 2)
    return x + dt * v_new, v_new, alpha * vm2, 0.5 * vm2


def foam_update_ref(eps, eps_p, E, nu, sig_c, sig_t, eps_d=np.inf):
    """NumPy reference of ldem.kernels.foam.foam_update: (sigma (6, Voigt) [Pa], new eps_p (6,
    tensor shear), plastic work density [J/m^3]) of strain eps (6, tensor shear) and eps_p."""
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    idx = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))

    def tensor(v):
        t = np.zeros((3, 3))
        for k, (i, j) in enumerate(idx):
            t[i, j] = t[j, i] = v[k]
        return t

    ee = tensor(np.asarray(eps, float) - np.asarray(eps_p, float))
    trial = lam * np.trace(ee) * np.eye(3) + 2 * mu * ee
    sy = sig_c + E * max(0.0, -(eps[0] + eps[1] + eps[2]) - eps_d)
    w, Q = np.linalg.eigh(trial)
    capped = np.clip(w, -sy, sig_t)
    s = (Q * capped) @ Q.T if np.any(capped != w) else trial
    sig = np.array([s[i, j] for i, j in idx])
    el = ((1 + nu) * s - nu * np.trace(s) * np.eye(3)) / E
    new = np.array([eps[k] - el[i, j] for k, (i, j) in enumerate(idx)]) if np.any(capped != w) \
        else np.asarray(eps_p, float).copy()
    weight = np.array([1, 1, 1, 2, 2, 2.0])
    return sig, new, float(np.sum(sig * (new - np.asarray(eps_p, float)) * weight))


def module_stress_ref(x, X, bars, eps_hist, eps_crush) -> np.ndarray:
    """(n_mod, 3, 3) [Pa] the stress of each crushable module of the BarSet ``bars`` at the
    positions x, X the reference positions [m], eps_hist and eps_crush (n_bars,) [-] the bars'
    history and plastic strains: the virial (1 / V) sum_b w_b EA_b s_b sym(e_b D_b^T), s_b the
    bar law's force over EA, of its diagonals, edges and centre links (ldem.kernels.modules)."""
    cm = bars.modules
    d, nrm = cm.diagonals, cm.normals
    vec = x[bars.nodes[:, 1]] - x[bars.nodes[:, 0]]
    ref = X[bars.nodes[:, 1]] - X[bars.nodes[:, 0]]
    length = np.linalg.norm(vec, axis=1)
    s, _ = bar_law_ref(length / bars.L0 - 1.0 - eps_crush, eps_hist, bars.eps_p, bars.eps_u, int(bars.law))
    dyad = vec[:, :, None] / length[:, None, None] * ref[:, None, :]
    dyad = 0.5 * (dyad + dyad.transpose(0, 2, 1))
    has = nrm >= 0
    sn = np.where(has, nrm, 0)
    force = bars.EA * s
    return (np.einsum("mi,mijk->mjk", np.where(has, cm.share, 0.0) * force[sn], dyad[sn])
            + np.einsum("mi,mijk->mjk", force[d], dyad[d])) / cm.volume[:, None, None]


def module_criterion_ref(x, X, bars, eps_hist, eps_crush, eps_dm, W):
    """NumPy reference of :func:`module_range` on the model's bars: x, X (n_nodes, 3) the
    positions and the reference positions [m], the BarSet ``bars``, eps_hist and eps_crush
    (n_bars,) [-]; eps_dm (n_mod,) [-]; W (n_mod,) [J]. Returns (new eps_crush, new W)."""
    cm = bars.modules
    d = cm.diagonals
    EA, L0 = bars.EA, bars.L0
    out, W = np.array(eps_crush, float), np.array(W, float)
    vec = x[bars.nodes[:, 1]] - x[bars.nodes[:, 0]]
    ref = X[bars.nodes[:, 1]] - X[bars.nodes[:, 0]]
    length = np.linalg.norm(vec, axis=1)
    eps = length / L0 - 1.0
    s, _ = bar_law_ref(eps - out, eps_hist, bars.eps_p, bars.eps_u, int(bars.law))
    sigma = module_stress_ref(x, X, bars, eps_hist, out)
    w = EA[d] * L0[d]
    mean = (w * eps[d]).sum(axis=1) / w.sum(axis=1)
    for m in range(len(d)):
        if mean[m] < -eps_dm[m]:
            continue
        lam, vecs = np.linalg.eigh(sigma[m])
        cap = -cm.sigma_c[m]
        if lam[0] >= cap:
            continue
        n = vecs[:, 0]                                                   # the smallest principal stress's
        en = vec[d[m]] @ n / length[d[m]]                                # e_i . n
        K = float(np.sum(EA[d[m]] * en ** 3 * (ref[d[m]] @ n))) / cm.volume[m]
        inc = np.where(s[d[m]] < 0.0, np.maximum(en ** 2 * (lam[0] - cap) / K, s[d[m]]), 0.0)
        W[m] += float(np.sum(EA[d[m]] * L0[d[m]] * inc * (s[d[m]] - inc)))
        out[d[m]] += inc
    return out, W
