"""Internal forces of one-point hexahedra with hourglass control (Numba kernels; docs/elements.md).

Per element, the vector form of f = R (K u_l) + C v with K = V B(b)^T C B(b) + G^T Kq G,
G = gamma (x) I3 and C = cq gamma^T gamma (x) I3 (ldem.model.elements)::

    F   = sum_a (x_a - x_c) b_a^T,  R = polar factor of F      (as ldem.kernels.hex8)
    eps = sym(R^T F) - I                                        one-point strain (= sym grad u_l)
    s   = V (lambda tr(eps) I + 2 mu eps)
    h   = sum_a gamma_a (x_a - x_c)  (4 x 3), q = R^T h         hourglass displacements (= gamma u_l)
    H   = R Kq q (type 6), kq h (types 4, 5: isotropic, no rotation), 0 (viscous types)
    G   = cq sum_a gamma_a v_a                                  viscous types 1-3, v = v(t_n - dt/2)
    f_a += (R s) b_a + sum_alpha gamma_alpha,a (H_alpha + G_alpha)

gamma . x_j = 0 and b . x_j = delta_ij on the reference positions make R^T F - I and q the
strain and hourglass displacements of u_l = R^T (x - x_c) - (X - X_c) without forming u_l; the
viscous C is isotropic, so it acts on the global velocities.

Affine types (parallelepipeds, and type 1 on any shape: b_a = B s_a, gamma = Gamma, the base
vectors; ldem.model.hourglass.walsh_form) take the sums over the 8 nodes as fast Walsh
transforms in the basis (xi, eta, zeta, eta zeta, zeta xi, xi eta, xi eta zeta) of the nodal
signs (:func:`_wht`, :func:`_iwht`: 24 additions per component instead of 8 x 7
multiply-adds), with B = beta[:3].T; the other types loop over b and gamma. Boxes (affine,
block-sparse Kq, no viscous part) run BLOCK at a time (:func:`_box_block`): each step of the
element is a loop over the block's lanes that the compiler vectorizes, with the numbers of one
element at a time. The NumPy references (``*_ref``) are in ldem.kernels.reference.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ldem.kernels.fma import dot3, fma
from ldem.kernels.hex8 import N_CHUNKS, POLAR_MAX_ITER, POLAR_TOL, _newton, _polar, deformation_gradient, polar_pair

_FM = set()   # no fast-math: the same numbers whatever a kernel is inlined into (the step, the driver)
HG_NONE, HG_ISOTROPIC, HG_FULL, HG_BLOCKS = 0, 1, 2, 3   # as ldem.model.hourglass


# --- the Walsh transforms of the affine path ---------------------------------------------

@nb.njit(cache=True, inline="always")
def _wht(d0, d1, d2, d3, d4, d5, d6, d7):
    """sum_a w_a d_a for w = xi, eta, zeta, eta zeta, zeta xi, xi eta, xi eta zeta (VTK order)."""
    p0, p1, p2, p3 = d0 + d4, d1 + d5, d2 + d6, d3 + d7
    m0, m1, m2, m3 = d4 - d0, d5 - d1, d6 - d2, d7 - d3
    a1, a2, b1, b2 = p1 - p0, p2 - p3, m1 - m0, m2 - m3
    return (a1 + a2, (p2 + p3) - (p0 + p1), (m0 + m1) + (m2 + m3),
            (m2 + m3) - (m0 + m1), b1 + b2, a2 - a1, b2 - b1)


@nb.njit(cache=True, inline="always")
def _iwht(c0, c1, c2, c3, c4, c5, c6):
    """Nodal values (VTK order) of sum_w c_w w_a, w as in :func:`_wht`."""
    s1, s2 = c1 + c5, c1 - c5
    e0, e1, e2, e3 = -c0 - s2, c0 - s1, c0 + s1, -c0 + s2
    t1, t2, u1, u2 = c2 + c3, c2 - c3, c4 + c6, c4 - c6
    o0, o1, o2, o3 = t2 - u2, t2 + u2, t1 + u1, t1 - u1
    return e0 - o0, e1 - o1, e2 - o2, e3 - o3, e0 + o0, e1 + o1, e2 + o2, e3 + o3


@nb.njit(cache=True, inline="always")
def _transform(x, nd):
    """The Walsh coefficients (3 x 7-tuples, one per component) of the nodal values x[nd]."""
    n0, n1, n2, n3, n4, n5, n6, n7 = nd[0], nd[1], nd[2], nd[3], nd[4], nd[5], nd[6], nd[7]
    return (_wht(x[n0, 0], x[n1, 0], x[n2, 0], x[n3, 0], x[n4, 0], x[n5, 0], x[n6, 0], x[n7, 0]),
            _wht(x[n0, 1], x[n1, 1], x[n2, 1], x[n3, 1], x[n4, 1], x[n5, 1], x[n6, 1], x[n7, 1]),
            _wht(x[n0, 2], x[n1, 2], x[n2, 2], x[n3, 2], x[n4, 2], x[n5, 2], x[n6, 2], x[n7, 2]))


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _affine_gradient(D0, D1, D2, B):
    """sum_a d_a b_a^T (9-tuple, row-major) with b_a,k = sum_j B[3 j + k] s_a,j (B: beta[:3], a
    9-tuple, row-major)."""
    return (dot3(D0[0], B[0], D0[1], B[3], D0[2], B[6]), dot3(D0[0], B[1], D0[1], B[4], D0[2], B[7]),
            dot3(D0[0], B[2], D0[1], B[5], D0[2], B[8]), dot3(D1[0], B[0], D1[1], B[3], D1[2], B[6]),
            dot3(D1[0], B[1], D1[1], B[4], D1[2], B[7]), dot3(D1[0], B[2], D1[1], B[5], D1[2], B[8]),
            dot3(D2[0], B[0], D2[1], B[3], D2[2], B[6]), dot3(D2[0], B[1], D2[1], B[4], D2[2], B[7]),
            dot3(D2[0], B[2], D2[1], B[5], D2[2], B[8]))


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _affine_nodal(m0, m1, m2, B, h1, h2, h3, h4):
    """Nodal values of one component of m . b_a + sum_alpha Gamma_alpha,a h_alpha (B as in
    :func:`_affine_gradient`)."""
    return _iwht(dot3(m0, B[0], m1, B[1], m2, B[2]), dot3(m0, B[3], m1, B[4], m2, B[5]),
                 dot3(m0, B[6], m1, B[7], m2, B[8]), h1, h2, h3, h4)


@nb.njit(cache=True, inline="always")
def _base(beta, t):
    """beta[t, :3] as a 9-tuple, row-major."""
    B = beta[t]
    return B[0, 0], B[0, 1], B[0, 2], B[1, 0], B[1, 1], B[1, 2], B[2, 0], B[2, 1], B[2, 2]


@nb.njit(cache=True, inline="always")
def _blocks_of(Kq, t):
    """The 24 entries of a box's block-sparse Kq[t] (HG_BLOCKS: warping (0, 4, 8), bending
    (1, 3), (2, 6), (5, 7), twist 9, 10, 11), in the order :func:`_box_hourglass` reads them."""
    K = Kq[t]
    return (K[0, 0], K[0, 4], K[0, 8], K[4, 0], K[4, 4], K[4, 8], K[8, 0], K[8, 4], K[8, 8],
            K[1, 1], K[1, 3], K[3, 1], K[3, 3], K[2, 2], K[2, 6], K[6, 2], K[6, 6],
            K[5, 5], K[5, 7], K[7, 5], K[7, 7], K[9, 9], K[10, 10], K[11, 11])


@nb.njit(cache=True)
def box_data(beta, volume, Kq, moduli):
    """(n_types, 36) per type, what the box path (:func:`_box_block`) reads, in one row:
    beta[:3] (:func:`_base`) [1/m], lambda, mu [Pa], volume [m^3], the entries
    :func:`_blocks_of` of Kq [N/m] (one contiguous row per type instead of reads spread over
    four arrays)."""
    n = volume.shape[0]
    out = np.empty((n, 36))
    for t in range(n):
        B = _base(beta, t)
        K = _blocks_of(Kq, t)
        for j in range(9):
            out[t, j] = B[j]
        out[t, 9], out[t, 10], out[t, 11] = moduli[t, 0], moduli[t, 1], volume[t]
        for j in range(24):
            out[t, 12 + j] = K[j]
    return out


# --- shared parts ----------------------------------------------------------------------

@nb.njit(cache=True, inline="always", fastmath=_FM)
def _stiffness_product(Kq, kind, t, q, Q):
    """Q = Kq[t] q (12): all 144 entries, or the 24 of a box aligned with the axes (HG_BLOCKS:
    warping (0, 4, 8), bending (1, 3), (2, 6), (5, 7), twist 9, 10, 11)."""
    if kind == HG_BLOCKS:
        K = Kq[t]
        q0, q4, q8 = q[0], q[4], q[8]
        Q[0] = dot3(K[0, 0], q0, K[0, 4], q4, K[0, 8], q8)
        Q[4] = dot3(K[4, 0], q0, K[4, 4], q4, K[4, 8], q8)
        Q[8] = dot3(K[8, 0], q0, K[8, 4], q4, K[8, 8], q8)
        Q[1], Q[3] = fma(K[1, 1], q[1], K[1, 3] * q[3]), fma(K[3, 1], q[1], K[3, 3] * q[3])
        Q[2], Q[6] = fma(K[2, 2], q[2], K[2, 6] * q[6]), fma(K[6, 2], q[2], K[6, 6] * q[6])
        Q[5], Q[7] = fma(K[5, 5], q[5], K[5, 7] * q[7]), fma(K[7, 5], q[5], K[7, 7] * q[7])
        Q[9], Q[10], Q[11] = K[9, 9] * q[9], K[10, 10] * q[10], K[11, 11] * q[11]
        return
    for i in range(12):
        Q[i] = 0.0
    for j in range(12):
        qj = q[j]
        for i in range(12):
            Q[i] += Kq[t, j, i] * qj          # Kq symmetric: its rows are its columns


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _stress(R, F, lam, mu, V):
    """V sigma (6: xx, yy, zz, yz, xz, xy) [N m] and the strain sym(R^T F) - I (6, tensor shear)."""
    u00 = dot3(R[0], F[0], R[3], F[3], R[6], F[6])
    u11 = dot3(R[1], F[1], R[4], F[4], R[7], F[7])
    u22 = dot3(R[2], F[2], R[5], F[5], R[8], F[8])
    u01 = dot3(R[0], F[1], R[3], F[4], R[6], F[7])
    u10 = dot3(R[1], F[0], R[4], F[3], R[7], F[6])
    u02 = dot3(R[0], F[2], R[3], F[5], R[6], F[8])
    u20 = dot3(R[2], F[0], R[5], F[3], R[8], F[6])
    u12 = dot3(R[1], F[2], R[4], F[5], R[7], F[8])
    u21 = dot3(R[2], F[1], R[5], F[4], R[8], F[7])
    e00, e11, e22 = u00 - 1.0, u11 - 1.0, u22 - 1.0
    e12, e02, e01 = 0.5 * (u12 + u21), 0.5 * (u02 + u20), 0.5 * (u01 + u10)
    p = lam * (e00 + e11 + e22)
    m2 = 2.0 * mu
    s = (V * (p + m2 * e00), V * (p + m2 * e11), V * (p + m2 * e22), V * m2 * e12, V * m2 * e02, V * m2 * e01)
    return s, (e00, e11, e22, e12, e02, e01)


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _rotated_stress(R, s):
    """R s (9-tuple, row-major) of s (6, Voigt): the one-point force is (R s) b_a."""
    return (dot3(R[0], s[0], R[1], s[5], R[2], s[4]), dot3(R[0], s[5], R[1], s[1], R[2], s[3]),
            dot3(R[0], s[4], R[1], s[3], R[2], s[2]), dot3(R[3], s[0], R[4], s[5], R[5], s[4]),
            dot3(R[3], s[5], R[4], s[1], R[5], s[3]), dot3(R[3], s[4], R[4], s[3], R[5], s[2]),
            dot3(R[6], s[0], R[7], s[5], R[8], s[4]), dot3(R[6], s[5], R[7], s[1], R[8], s[3]),
            dot3(R[6], s[4], R[7], s[3], R[8], s[2]))


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _generalized(R, h, Kq, kind, t, q, Q, H):
    """H (12, index 3 alpha + i, global) of the stiffness forms from h (12, global):
    kq h (isotropic), or R Kq (R^T h) (full or blocks)."""
    if kind == HG_ISOTROPIC:
        k = Kq[t, 0, 0]
        for i in range(12):
            H[i] = k * h[i]
        return
    for al in range(4):
        h0, h1, h2 = h[3 * al], h[3 * al + 1], h[3 * al + 2]
        q[3 * al] = dot3(R[0], h0, R[3], h1, R[6], h2)
        q[3 * al + 1] = dot3(R[1], h0, R[4], h1, R[7], h2)
        q[3 * al + 2] = dot3(R[2], h0, R[5], h1, R[8], h2)
    _stiffness_product(Kq, kind, t, q, Q)
    for al in range(4):
        Q0, Q1, Q2 = Q[3 * al], Q[3 * al + 1], Q[3 * al + 2]
        H[3 * al] = dot3(R[0], Q0, R[1], Q1, R[2], Q2)
        H[3 * al + 1] = dot3(R[3], Q0, R[4], Q1, R[5], Q2)
        H[3 * al + 2] = dot3(R[6], Q0, R[7], Q1, R[8], Q2)


# --- one element of each path ----------------------------------------------------------

@nb.njit(cache=True, inline="always", fastmath=_FM)
def _rotate_back(R, h0, h1, h2):
    """R^T h (3-tuple) of a global vector h."""
    return dot3(R[0], h0, R[3], h1, R[6], h2), dot3(R[1], h0, R[4], h1, R[7], h2), dot3(R[2], h0, R[5], h1, R[8], h2)


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _box_hourglass(R, X0, X1, X2, K):
    """:func:`_affine_hourglass` of a box's block-sparse Kq (HG_BLOCKS; K its 24 entries,
    :func:`_blocks_of`), in registers: the same products as :func:`_stiffness_product` on
    q = R^T h, then R Q."""
    q0, q1, q2 = _rotate_back(R, X0[3], X1[3], X2[3])
    q3, q4, q5 = _rotate_back(R, X0[4], X1[4], X2[4])
    q6, q7, q8 = _rotate_back(R, X0[5], X1[5], X2[5])
    q9, q10, q11 = _rotate_back(R, X0[6], X1[6], X2[6])
    Q0 = dot3(K[0], q0, K[1], q4, K[2], q8)
    Q4 = dot3(K[3], q0, K[4], q4, K[5], q8)
    Q8 = dot3(K[6], q0, K[7], q4, K[8], q8)
    Q1, Q3 = fma(K[9], q1, K[10] * q3), fma(K[11], q1, K[12] * q3)
    Q2, Q6 = fma(K[13], q2, K[14] * q6), fma(K[15], q2, K[16] * q6)
    Q5, Q7 = fma(K[17], q5, K[18] * q7), fma(K[19], q5, K[20] * q7)
    Q9, Q10, Q11 = K[21] * q9, K[22] * q10, K[23] * q11
    return ((dot3(R[0], Q0, R[1], Q1, R[2], Q2), dot3(R[0], Q3, R[1], Q4, R[2], Q5),
             dot3(R[0], Q6, R[1], Q7, R[2], Q8), dot3(R[0], Q9, R[1], Q10, R[2], Q11)),
            (dot3(R[3], Q0, R[4], Q1, R[5], Q2), dot3(R[3], Q3, R[4], Q4, R[5], Q5),
             dot3(R[3], Q6, R[4], Q7, R[5], Q8), dot3(R[3], Q9, R[4], Q10, R[5], Q11)),
            (dot3(R[6], Q0, R[7], Q1, R[8], Q2), dot3(R[6], Q3, R[7], Q4, R[8], Q5),
             dot3(R[6], Q6, R[7], Q7, R[8], Q8), dot3(R[6], Q9, R[7], Q10, R[8], Q11)))


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _affine_hourglass(R, X0, X1, X2, Kq, kind, t, q, Q):
    """(H_x, H_y, H_z), each (H_1..H_4) of one component, global: the generalized hourglass
    forces of the stiffness forms from the Walsh coefficients X0, X1, X2 of the positions."""
    if kind == HG_ISOTROPIC:
        k = Kq[t, 0, 0]
        return ((k * X0[3], k * X0[4], k * X0[5], k * X0[6]), (k * X1[3], k * X1[4], k * X1[5], k * X1[6]),
                (k * X2[3], k * X2[4], k * X2[5], k * X2[6]))
    if kind == HG_BLOCKS:
        return _box_hourglass(R, X0, X1, X2, _blocks_of(Kq, t))
    for al in range(4):
        h0, h1, h2 = X0[3 + al], X1[3 + al], X2[3 + al]
        q[3 * al] = dot3(R[0], h0, R[3], h1, R[6], h2)
        q[3 * al + 1] = dot3(R[1], h0, R[4], h1, R[7], h2)
        q[3 * al + 2] = dot3(R[2], h0, R[5], h1, R[8], h2)
    _stiffness_product(Kq, kind, t, q, Q)
    return ((dot3(R[0], Q[0], R[1], Q[1], R[2], Q[2]), dot3(R[0], Q[3], R[1], Q[4], R[2], Q[5]),
             dot3(R[0], Q[6], R[1], Q[7], R[2], Q[8]), dot3(R[0], Q[9], R[1], Q[10], R[2], Q[11])),
            (dot3(R[3], Q[0], R[4], Q[1], R[5], Q[2]), dot3(R[3], Q[3], R[4], Q[4], R[5], Q[5]),
             dot3(R[3], Q[6], R[4], Q[7], R[5], Q[8]), dot3(R[3], Q[9], R[4], Q[10], R[5], Q[11])),
            (dot3(R[6], Q[0], R[7], Q[1], R[8], Q[2]), dot3(R[6], Q[3], R[7], Q[4], R[8], Q[5]),
             dot3(R[6], Q[6], R[7], Q[7], R[8], Q[8]), dot3(R[6], Q[9], R[7], Q[10], R[8], Q[11])))


@nb.njit(cache=True, fastmath=_FM)
def _affine_finish(v, nd, t, B, X0, X1, X2, F, R, volume, Kq, cq, moduli, kind, q, Q, f, f_hg):
    """Add the forces of an affine element with nodes nd (8,) into f (and f_hg), from the
    Walsh coefficients X0, X1, X2 of its positions, F and its rotation R. Called, not
    inlined: its three call sites would compile it three times (the kernel's compilation took
    42 s inlined, 12 s called), and the call costs nothing measurable (docs/performance.md)."""
    s, _ = _stress(R, F, moduli[t, 0], moduli[t, 1], volume[t])
    S = _rotated_stress(R, s)
    z = (0.0, 0.0, 0.0, 0.0)
    H0, H1, H2 = _affine_hourglass(R, X0, X1, X2, Kq, kind, t, q, Q) if kind != HG_NONE else (z, z, z)
    f0 = _affine_nodal(S[0], S[1], S[2], B, H0[0], H0[1], H0[2], H0[3])
    f1 = _affine_nodal(S[3], S[4], S[5], B, H1[0], H1[1], H1[2], H1[3])
    f2 = _affine_nodal(S[6], S[7], S[8], B, H2[0], H2[1], H2[2], H2[3])
    c = cq[t]
    if c != 0.0:
        V0, V1, V2 = _transform(v, nd)
        g0 = _iwht(0.0, 0.0, 0.0, c * V0[3], c * V0[4], c * V0[5], c * V0[6])
        g1 = _iwht(0.0, 0.0, 0.0, c * V1[3], c * V1[4], c * V1[5], c * V1[6])
        g2 = _iwht(0.0, 0.0, 0.0, c * V2[3], c * V2[4], c * V2[5], c * V2[6])
        for a in range(8):
            n = nd[a]
            f_hg[n, 0] += g0[a]
            f_hg[n, 1] += g1[a]
            f_hg[n, 2] += g2[a]
            f[n, 0] += f0[a] + g0[a]
            f[n, 1] += f1[a] + g1[a]
            f[n, 2] += f2[a] + g2[a]
    else:
        for a in range(8):
            n = nd[a]
            f[n, 0] += f0[a]
            f[n, 1] += f1[a]
            f[n, 2] += f2[a]


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _affine_element(x, v, nd, t, beta, volume, Kq, cq, moduli, kind, q, Q, f, f_hg):
    """Add the forces of an affine element with nodes nd (8,) into f (and f_hg)."""
    B = _base(beta, t)
    X0, X1, X2 = _transform(x, nd)
    F = _affine_gradient(X0, X1, X2, B)
    R = _polar(F[0], F[1], F[2], F[3], F[4], F[5], F[6], F[7], F[8])
    _affine_finish(v, nd, t, B, X0, X1, X2, F, R, volume, Kq, cq, moduli, kind, q, Q, f, f_hg)


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _affine_pair(x, v, na, nb_, ta, tb, beta, volume, Kq, cq, moduli, hg_kind, q, Q, f, f_hg):
    """:func:`_affine_element` of two elements, their polar decompositions interleaved (the
    same numbers as one at a time)."""
    Ba, Bb = _base(beta, ta), _base(beta, tb)
    Xa0, Xa1, Xa2 = _transform(x, na)
    Xb0, Xb1, Xb2 = _transform(x, nb_)
    Fa = _affine_gradient(Xa0, Xa1, Xa2, Ba)
    Fb = _affine_gradient(Xb0, Xb1, Xb2, Bb)
    Ra, Rb = polar_pair(Fa, Fb)
    _affine_finish(v, na, ta, Ba, Xa0, Xa1, Xa2, Fa, Ra, volume, Kq, cq, moduli, hg_kind[ta], q, Q, f, f_hg)
    _affine_finish(v, nb_, tb, Bb, Xb0, Xb1, Xb2, Fb, Rb, volume, Kq, cq, moduli, hg_kind[tb], q, Q, f, f_hg)


#: Elements per block of the box path (:func:`_box_block`): its loops run over all BLOCK lanes
#: (a compile-time trip count and row stride, so that the compiler vectorizes them).
BLOCK = 16
#: Rows of a block's scratch (BLOCK lanes each): positions, type data (beta[:3], lambda, mu, V,
#: the 24 entries of Kq), Walsh coefficients, F, R, Newton's done flag, nodal forces.
_P, _T, _C, _F, _R, _DONE, _OUT, BLOCK_ROWS = 0, 24, 60, 81, 90, 99, 100, 124


@nb.njit(cache=True, inline="always")
def _boxes(affine, kind, cq, t):
    """Whether type t takes the box path: affine, block-sparse Kq, no viscous part."""
    return affine[t] != 0 and kind[t] == HG_BLOCKS and cq[t] == 0.0


@nb.njit(cache=True, inline="always")
def _lanes(S, r, e):
    """Rows r:r + 9 of lane e of a block's scratch S (9-tuple)."""
    return (S[r * BLOCK + e], S[(r + 1) * BLOCK + e], S[(r + 2) * BLOCK + e], S[(r + 3) * BLOCK + e],
            S[(r + 4) * BLOCK + e], S[(r + 5) * BLOCK + e], S[(r + 6) * BLOCK + e], S[(r + 7) * BLOCK + e],
            S[(r + 8) * BLOCK + e])


@nb.njit(cache=True, inline="always")
def _lanes7(S, r, e):
    """Rows r:r + 7 of lane e of S (the Walsh coefficients of one component)."""
    return (S[r * BLOCK + e], S[(r + 1) * BLOCK + e], S[(r + 2) * BLOCK + e], S[(r + 3) * BLOCK + e],
            S[(r + 4) * BLOCK + e], S[(r + 5) * BLOCK + e], S[(r + 6) * BLOCK + e])


@nb.njit(cache=True, inline="always")
def _lane_wht(S, r, e):
    """:func:`_wht` of rows r:r + 8 of lane e of S (the 8 nodal values of one component)."""
    return _wht(S[r * BLOCK + e], S[(r + 1) * BLOCK + e], S[(r + 2) * BLOCK + e], S[(r + 3) * BLOCK + e],
                S[(r + 4) * BLOCK + e], S[(r + 5) * BLOCK + e], S[(r + 6) * BLOCK + e], S[(r + 7) * BLOCK + e])


@nb.njit(cache=True, inline="always")
def _gather_lane(x, nodes, type_id, box, g, e, S):
    """Lane e of S: the positions of element g and its type's row of ``box``."""
    nd = nodes[g]
    t = type_id[g]
    for a in range(8):
        k = nd[a]
        S[(_P + a) * BLOCK + e] = x[k, 0]
        S[(_P + 8 + a) * BLOCK + e] = x[k, 1]
        S[(_P + 16 + a) * BLOCK + e] = x[k, 2]
    for j in range(36):
        S[(_T + j) * BLOCK + e] = box[t, j]


@nb.njit(cache=True, fastmath=_FM, error_model="numpy")
def _box_block(x, nodes, type_id, box, e0, n, S, f):
    """Add the forces of the n <= BLOCK box-path elements e0:e0 + n into f: the steps of
    :func:`_affine_element` taken one at a time over the block, each a loop over the BLOCK
    lanes that the compiler vectorizes (the same operations per element, so the same numbers;
    Newton's iteration stops for each element at its own test). Lanes past n repeat the last
    element and are not added. box: :func:`box_data`; S: scratch (BLOCK_ROWS * BLOCK,)."""
    for e in range(BLOCK):                               # gather (scalar)
        _gather_lane(x, nodes, type_id, box, e0 + min(e, n - 1), e, S)
    for e in range(BLOCK):                               # Walsh coefficients, F; R = F
        X0, X1, X2 = _lane_wht(S, _P, e), _lane_wht(S, _P + 8, e), _lane_wht(S, _P + 16, e)
        F = _affine_gradient(X0, X1, X2, _lanes(S, _T, e))
        for j in range(7):
            S[(_C + j) * BLOCK + e] = X0[j]
            S[(_C + 7 + j) * BLOCK + e] = X1[j]
            S[(_C + 14 + j) * BLOCK + e] = X2[j]
        for j in range(9):
            S[(_F + j) * BLOCK + e] = F[j]
            S[(_R + j) * BLOCK + e] = F[j]
        S[_DONE * BLOCK + e] = 0.0
    for _ in range(POLAR_MAX_ITER):                      # Newton (hex8._polar), masked per element
        left = 0
        for e in range(BLOCK):
            r = _lanes(S, _R, e)
            rn, change2 = _newton(r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8])
            keep = S[_DONE * BLOCK + e] != 0.0
            for j in range(9):
                S[(_R + j) * BLOCK + e] = r[j] if keep else rn[j]
            stop = keep or change2 < POLAR_TOL * POLAR_TOL
            S[_DONE * BLOCK + e] = 1.0 if stop else 0.0
            left += 0 if stop else 1
        if left == 0:
            break
    for e in range(BLOCK):                               # stress, hourglass, nodal forces
        X0, X1, X2 = _lanes7(S, _C, e), _lanes7(S, _C + 7, e), _lanes7(S, _C + 14, e)
        F, R, B = _lanes(S, _F, e), _lanes(S, _R, e), _lanes(S, _T, e)
        s, _ = _stress(R, F, S[(_T + 9) * BLOCK + e], S[(_T + 10) * BLOCK + e], S[(_T + 11) * BLOCK + e])
        Sr = _rotated_stress(R, s)
        K = _lanes(S, _T + 12, e) + _lanes(S, _T + 21, e) + _lanes7(S, _T + 30, e)[:6]
        H0, H1, H2 = _box_hourglass(R, X0, X1, X2, K)
        f0 = _affine_nodal(Sr[0], Sr[1], Sr[2], B, H0[0], H0[1], H0[2], H0[3])
        f1 = _affine_nodal(Sr[3], Sr[4], Sr[5], B, H1[0], H1[1], H1[2], H1[3])
        f2 = _affine_nodal(Sr[6], Sr[7], Sr[8], B, H2[0], H2[1], H2[2], H2[3])
        for a in range(8):
            S[(_OUT + a) * BLOCK + e] = f0[a]
            S[(_OUT + 8 + a) * BLOCK + e] = f1[a]
            S[(_OUT + 16 + a) * BLOCK + e] = f2[a]
    for e in range(n):                                   # scatter (scalar, in element order)
        nd = nodes[e0 + e]
        for a in range(8):
            k = nd[a]
            f[k, 0] += S[(_OUT + a) * BLOCK + e]
            f[k, 1] += S[(_OUT + 8 + a) * BLOCK + e]
            f[k, 2] += S[(_OUT + 16 + a) * BLOCK + e]


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _project(gamma, t, d, nd, gather, h):
    """h[3 alpha + i] = sum_a gamma[t, alpha, a] d_a,i, d (8, 3) (or d[nd] when gather)."""
    for al in range(4):
        h0 = h1 = h2 = 0.0
        for a in range(8):
            g = gamma[t, al, a]
            r = nd[a] if gather else a
            h0 += g * d[r, 0]
            h1 += g * d[r, 1]
            h2 += g * d[r, 2]
        h[3 * al], h[3 * al + 1], h[3 * al + 2] = h0, h1, h2


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _general_element(x, v, nd, t, b, gamma, volume, Kq, cq, moduli, kind, dx, h, q, Q, H, f, f_hg):
    """Add the forces of a (distorted) element with nodes nd (8,) into f (and f_hg)."""
    F = deformation_gradient(x, nd, b[t], dx)
    R = _polar(F[0], F[1], F[2], F[3], F[4], F[5], F[6], F[7], F[8])
    s, _ = _stress(R, F, moduli[t, 0], moduli[t, 1], volume[t])
    S = _rotated_stress(R, s)
    if kind != HG_NONE:
        _project(gamma, t, dx, nd, False, h)
        _generalized(R, h, Kq, kind, t, q, Q, H)
    c = cq[t]
    if c != 0.0:
        _project(gamma, t, v, nd, True, H)
        for i in range(12):
            H[i] *= c
    for a in range(8):
        n = nd[a]
        g0, g1, g2 = b[t, a, 0], b[t, a, 1], b[t, a, 2]
        p0 = p1 = p2 = 0.0
        if kind != HG_NONE or c != 0.0:
            for al in range(4):
                g = gamma[t, al, a]
                p0 += g * H[3 * al]
                p1 += g * H[3 * al + 1]
                p2 += g * H[3 * al + 2]
            if c != 0.0:
                f_hg[n, 0] += p0
                f_hg[n, 1] += p1
                f_hg[n, 2] += p2
        f[n, 0] += S[0] * g0 + S[1] * g1 + S[2] * g2 + p0
        f[n, 1] += S[3] * g0 + S[4] * g1 + S[5] * g2 + p1
        f[n, 2] += S[6] * g0 + S[7] * g1 + S[8] * g2 + p2


# --- kernels ---------------------------------------------------------------------------

@nb.njit(cache=True, fastmath=_FM, error_model="numpy")
def _point_range(x, v, nodes, type_id, b, gamma, beta, affine, volume, Kq, cq, moduli, hg_kind, box, lo, hi, f,
                 f_hg):
    """Add the forces of rows lo:hi of the element lists into f (n_rows, 3) [N], the viscous
    part also into f_hg; runs of box-path elements in blocks (:func:`_box_block`), other
    consecutive affine elements two at a time (:func:`_affine_pair`)."""
    dx = np.empty((8, 3))
    h, q, Q, H = np.empty(12), np.empty(12), np.empty(12), np.empty(12)
    S = np.empty(BLOCK_ROWS * BLOCK)
    e = lo
    while e < hi:
        t = type_id[e]
        if _boxes(affine, hg_kind, cq, t):
            n = 1
            while n < BLOCK and e + n < hi and _boxes(affine, hg_kind, cq, type_id[e + n]):
                n += 1
            _box_block(x, nodes, type_id, box, e, n, S, f)
            e += n
            continue
        if affine[t] and e + 1 < hi and affine[type_id[e + 1]] and not _boxes(affine, hg_kind, cq, type_id[e + 1]):
            _affine_pair(x, v, nodes[e], nodes[e + 1], t, type_id[e + 1], beta, volume, Kq, cq, moduli, hg_kind, q, Q,
                         f, f_hg)
            e += 2
            continue
        if affine[t]:
            _affine_element(x, v, nodes[e], t, beta, volume, Kq, cq, moduli, hg_kind[t], q, Q, f, f_hg)
        else:
            _general_element(x, v, nodes[e], t, b, gamma, volume, Kq, cq, moduli, hg_kind[t], dx, h, q, Q, H,
                             f, f_hg)
        e += 1


@nb.njit(cache=True)
def point_chunk(x, v, nodes, lo, type_id, b, gamma, beta, affine, volume, Kq, cq, moduli, hg_kind, box, c, f, f_hg):
    """Add the forces of chunk c's elements into f and f_hg (ldem.kernels.owned)."""
    _point_range(x, v, nodes, type_id, b, gamma, beta, affine, volume, Kq, cq, moduli, hg_kind, box, lo[c], lo[c + 1],
                 f, f_hg)


@nb.njit(cache=True, parallel=True)
def point_forces(x, v, nodes, lo, type_id, b, gamma, beta, affine, volume, Kq, cq, moduli, hg_kind, box, f, f_hg):
    """Add the internal forces of the vector kernel's hexahedra into f.

    x : (n_rows, 3) current positions [m], v : (n_rows, 3) velocities v(t_n - dt/2) [m/s]
    (read by the viscous types only), extended rows (ldem.kernels.owned: nodes, then the
    chunks' ghost rows, filled); nodes : (n, 8) uint32, VTK order, extended node ids of the
    elements of each chunk, lo : (n_chunks + 1,) int64 their row ranges; type_id : (n,) int32
    into the per-type data of ldem.model.elements.OnePointData (``kernel_args()``): b
    (n_types, 8, 3) [1/m], gamma (n_types, 4, 8), beta (n_types, 7, 3) [1/m], affine
    (n_types,) int8, volume (n_types,) [m^3], Kq (n_types, 12, 12) [N/m], cq (n_types,)
    [N s/m], moduli (n_types, 2) lambda, mu [Pa], hg_kind (n_types,) int8, box (n_types, 36)
    (:func:`box_data`); f : (n_rows, 3) [N], added to; f_hg : the viscous hourglass forces
    alone, added too (same shape; (0, 3) when no type is viscous).
    """
    for c in nb.prange(lo.shape[0] - 1):
        point_chunk(x, v, nodes, lo, type_id, b, gamma, beta, affine, volume, Kq, cq, moduli, hg_kind, box, np.int64(c),
                    f, f_hg)


@nb.njit(cache=True, fastmath=_FM)
def _point_energies_range(x, nodes, type_id, b, gamma, beta, affine, volume, Kq, moduli, hg_kind, lo, hi):
    dx = np.empty((8, 3))
    h, q, Q, H = np.empty(12), np.empty(12), np.empty(12), np.empty(12)
    elastic = hourglass = 0.0
    for e in range(lo, hi):
        t = type_id[e]
        nd = nodes[e]
        if affine[t]:
            X0, X1, X2 = _transform(x, nd)
            F = _affine_gradient(X0, X1, X2, _base(beta, t))
            for al in range(4):
                h[3 * al], h[3 * al + 1], h[3 * al + 2] = X0[3 + al], X1[3 + al], X2[3 + al]
        else:
            F = deformation_gradient(x, nd, b[t], dx)
            _project(gamma, t, dx, nd, False, h)
        R = _polar(F[0], F[1], F[2], F[3], F[4], F[5], F[6], F[7], F[8])
        s, eps = _stress(R, F, moduli[t, 0], moduli[t, 1], volume[t])
        elastic += 0.5 * (s[0] * eps[0] + s[1] * eps[1] + s[2] * eps[2]
                          + 2.0 * (s[3] * eps[3] + s[4] * eps[4] + s[5] * eps[5]))
        if hg_kind[t] != HG_NONE:
            _generalized(R, h, Kq, hg_kind[t], t, q, Q, H)
            w = 0.0
            for i in range(12):
                w += h[i] * H[i]           # q . Kq q = h . R Kq R^T h (R orthogonal)
            elastic += 0.5 * w
            hourglass += 0.5 * w
    return elastic, hourglass


@nb.njit(cache=True, parallel=True)
def point_energies(x, nodes, type_id, b, gamma, beta, affine, volume, Kq, moduli, hg_kind):
    """(elastic, hourglass) energy [J] of one-point hexahedra: sums of 0.5 u_l.K u_l and of
    its stiffness hourglass part 0.5 q.Kq q (0 for the viscous types). Arrays as
    :func:`point_forces`."""
    n = nodes.shape[0]
    parts = np.zeros((N_CHUNKS, 2))
    for k in nb.prange(N_CHUNKS):
        el, hg = _point_energies_range(x, nodes, type_id, b, gamma, beta, affine, volume, Kq, moduli, hg_kind,
                                       (n * k) // N_CHUNKS, (n * (k + 1)) // N_CHUNKS)
        parts[k, 0] = el
        parts[k, 1] = hg
    return parts[:, 0].sum(), parts[:, 1].sum()
