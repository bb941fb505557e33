"""Crushable foam in one-point hexahedra (Numba kernels; docs/elements.md, "Crushable foam").

In the spirit of LS-DYNA's *MAT_CRUSHABLE_FOAM (MAT_063): per element, in the corotational
frame of the one-point kernel (ldem.kernels.onepoint: F, its polar factor R, the strain
eps = sym(R^T F) - I) and with the plastic strain eps_p (6, tensor shear) of the state::

    sigma_trial = C : (eps - eps_p)           = sigma_n + C : (eps - eps_n)   (elastic E, nu)
    sigma_i     = min(max(sigma_trial,i, -sigma_y), sigma_t)   each principal stress
    sigma_y     = sigma_c + E max(0, -tr(eps) - eps_D)          plateau, then densification
    eps_p      <- eps - C^-1 : sigma,         w_p += V sigma : (eps_p,new - eps_p,old)

The one-point kernel has already added the elastic force (R V C : eps) b_a of every element;
this kernel adds the difference (R V (sigma - C : eps)) b_a, which is exactly zero (not
computed) for an element that has never yielded. The hourglass forces stay elastic. The
principal stresses come from a cyclic Jacobi iteration, skipped when Gershgorin's discs of
sigma_trial lie inside [-sigma_y, sigma_t]. NumPy reference: ldem.kernels.reference.foam_update_ref.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ldem.kernels.hex8 import _polar, deformation_gradient
from ldem.kernels.onepoint import _rotated_stress, _stress

JACOBI_SWEEPS = 30


@nb.njit(cache=True)
def eigh3(A, Q):
    """Eigenvalues (diagonal of A, overwritten) and eigenvectors (columns of Q) of the
    symmetric A (3, 3), by cyclic Jacobi rotations to a relative off-diagonal of 1e-30."""
    for i in range(3):
        for j in range(3):
            Q[i, j] = 1.0 if i == j else 0.0
    for _ in range(JACOBI_SWEEPS):
        off = A[0, 1] ** 2 + A[0, 2] ** 2 + A[1, 2] ** 2
        if off <= 1e-30 * (A[0, 0] ** 2 + A[1, 1] ** 2 + A[2, 2] ** 2) or off == 0.0:
            return
        for p, q in ((0, 1), (0, 2), (1, 2)):
            apq = A[p, q]
            if apq == 0.0:
                continue
            theta = (A[q, q] - A[p, p]) / (2.0 * apq)
            t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
            if theta < 0.0:
                t = -t
            c = 1.0 / np.sqrt(t * t + 1.0)
            s = t * c
            for k in range(3):
                akp, akq = A[k, p], A[k, q]
                A[k, p], A[k, q] = c * akp - s * akq, s * akp + c * akq
            for k in range(3):
                apk, aqk = A[p, k], A[q, k]
                A[p, k], A[q, k] = c * apk - s * aqk, s * apk + c * aqk
            for k in range(3):
                vkp, vkq = Q[k, p], Q[k, q]
                Q[k, p], Q[k, q] = c * vkp - s * vkq, s * vkp + c * vkq


@nb.njit(cache=True)
def foam_update(eps, eps_p, lam, mu, E, nu, sig_c, sig_t, eps_d, sig, A, Q):
    """The stress update of one element: sig (6, Voigt) [Pa] from the strain eps (6, tensor
    shear) and the plastic strain eps_p (6, tensor shear; updated in place); returns the
    plastic work density of the update [J/m^3] and whether a principal stress was capped.
    lam, mu, E [Pa], nu [-]; sig_c, sig_t [Pa] > 0; eps_d [-] (inf: no densification);
    A, Q (3, 3) work arrays."""
    e0, e1, e2 = eps[0] - eps_p[0], eps[1] - eps_p[1], eps[2] - eps_p[2]
    p = lam * (e0 + e1 + e2)
    m2 = 2.0 * mu
    s0, s1, s2 = p + m2 * e0, p + m2 * e1, p + m2 * e2
    s3, s4, s5 = m2 * (eps[3] - eps_p[3]), m2 * (eps[4] - eps_p[4]), m2 * (eps[5] - eps_p[5])
    sig[0], sig[1], sig[2], sig[3], sig[4], sig[5] = s0, s1, s2, s3, s4, s5
    sy = sig_c + E * max(0.0, -(eps[0] + eps[1] + eps[2]) - eps_d)
    r0, r1, r2 = abs(s4) + abs(s5), abs(s3) + abs(s5), abs(s3) + abs(s4)
    if min(s0 - r0, s1 - r1, s2 - r2) >= -sy and max(s0 + r0, s1 + r1, s2 + r2) <= sig_t:
        return 0.0, False
    A[0, 0], A[1, 1], A[2, 2] = s0, s1, s2
    A[1, 2] = A[2, 1] = s3
    A[0, 2] = A[2, 0] = s4
    A[0, 1] = A[1, 0] = s5
    eigh3(A, Q)
    capped = False
    lp = np.empty(3)
    for i in range(3):
        li = A[i, i]
        lp[i] = min(max(li, -sy), sig_t)
        capped = capped or lp[i] != li
    if not capped:
        return 0.0, False
    for k, (i, j) in enumerate(((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))):
        sig[k] = Q[i, 0] * lp[0] * Q[j, 0] + Q[i, 1] * lp[1] * Q[j, 1] + Q[i, 2] * lp[2] * Q[j, 2]
    tr = sig[0] + sig[1] + sig[2]
    w = 0.0
    for k in range(6):
        el = ((1.0 + nu) * sig[k] - (nu * tr if k < 3 else 0.0)) / E
        new = eps[k] - el
        w += sig[k] * (new - eps_p[k]) * (1.0 if k < 3 else 2.0)
        eps_p[k] = new
    return w, True


@nb.njit(cache=True)
def foam_forces(x, nodes, b, volume, elastic, strength, eps_p, w_p, f):
    """Add the crushable-foam correction of the one-point force into f and advance the state.

    x : (n_rows, 3) current positions [m] (rows of the model's nodes); nodes : (n_f, 8)
    int64 their ids (VTK order); b : (n_f, 8, 3) [1/m] one-point gradients; volume : (n_f,)
    [m^3]; elastic : (n_f, 4) lambda, mu, E [Pa], nu [-]; strength : (n_f, 3) sigma_c,
    sigma_t [Pa], eps_D [-] (inf: none); eps_p : (n_f, 6) plastic strain (tensor shear,
    corotational frame), updated; w_p : (n_f,) plastic work [J], added to; f : (n_rows, 3)
    internal forces [N], added to.
    """
    dx = np.empty((8, 3))
    eps, sig = np.empty(6), np.empty(6)
    A, Q = np.empty((3, 3)), np.empty((3, 3))
    for e in range(nodes.shape[0]):
        nd = nodes[e]
        F = deformation_gradient(x, nd, b[e], dx)
        R = _polar(F[0], F[1], F[2], F[3], F[4], F[5], F[6], F[7], F[8])
        lam, mu, E, nu = elastic[e, 0], elastic[e, 1], elastic[e, 2], elastic[e, 3]
        V = volume[e]
        s_el, st = _stress(R, F, lam, mu, V)
        for k in range(6):
            eps[k] = st[k]
        ep = eps_p[e]
        virgin = ep[0] == 0.0 and ep[1] == 0.0 and ep[2] == 0.0 and ep[3] == 0.0 and ep[4] == 0.0 and ep[5] == 0.0
        w, capped = foam_update(eps, ep, lam, mu, E, nu, strength[e, 0], strength[e, 1], strength[e, 2], sig, A, Q)
        if virgin and not capped:
            continue
        w_p[e] += V * w
        S = _rotated_stress(R, (V * sig[0] - s_el[0], V * sig[1] - s_el[1], V * sig[2] - s_el[2],
                                V * sig[3] - s_el[3], V * sig[4] - s_el[4], V * sig[5] - s_el[5]))
        for a in range(8):
            n = nd[a]
            g0, g1, g2 = b[e, a, 0], b[e, a, 1], b[e, a, 2]
            f[n, 0] += S[0] * g0 + S[1] * g1 + S[2] * g2
            f[n, 1] += S[3] * g0 + S[4] * g1 + S[5] * g2
            f[n, 2] += S[6] * g0 + S[7] * g1 + S[8] * g2


@nb.njit(cache=True)
def foam_energy_correction(x, nodes, b, volume, elastic, eps_p):
    """sum V [0.5 (eps - eps_p) : C : (eps - eps_p) - 0.5 eps : C : eps] [J]: what turns the
    one-point kernel's elastic energy of these elements into their stored energy."""
    dx = np.empty((8, 3))
    out = 0.0
    for e in range(nodes.shape[0]):
        F = deformation_gradient(x, nodes[e], b[e], dx)
        R = _polar(F[0], F[1], F[2], F[3], F[4], F[5], F[6], F[7], F[8])
        lam, mu = elastic[e, 0], elastic[e, 1]
        _, st = _stress(R, F, lam, mu, 1.0)
        ep = eps_p[e]
        for sign, d in ((1.0, 1.0), (-1.0, 0.0)):
            e0, e1, e2 = st[0] - d * ep[0], st[1] - d * ep[1], st[2] - d * ep[2]
            e3, e4, e5 = st[3] - d * ep[3], st[4] - d * ep[4], st[5] - d * ep[5]
            tr = e0 + e1 + e2
            u = 0.5 * lam * tr * tr + mu * (e0 * e0 + e1 * e1 + e2 * e2 + 2.0 * (e3 * e3 + e4 * e4 + e5 * e5))
            out += sign * volume[e] * u
    return out
