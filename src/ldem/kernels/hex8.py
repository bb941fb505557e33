"""Internal forces of corotational 8-node hexahedra (Numba kernels; docs/elements.md).

Per element, with the reference centre gradients g_a = dN_a/dX (8, 3) and centroids x_c, X_c::

    F0  = sum_a (x_a - x_c) g_a^T                     deformation gradient at the centre
    R   = polar factor of F0:  R <- (R + R^-T) / 2     (Newton, from R = F0)
    u_l = R^T (x_a - x_c) - (X_a - X_c)               local displacements (24,)
    f_a += R (K u_l)_a                                 global nodal internal force

K (24, 24) is the condensed stiffness of the element's type (ldem.model.elements.element_types).
Elastic energy 0.5 u_l.K u_l; hourglass energy 0.5 u_l.(K - K1) u_l. The kernels take
arrays and scalars only; their NumPy references (``*_ref``) are in ldem.kernels.reference.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ldem.kernels.fma import dot3, fma

#: Newton's iteration for R stops when the change (Frobenius norm) is below this. The
#: convergence is quadratic (|R_k+1 - R| <= |R_k^-1| |R_k - R|^2 / 2, Higham 2008, Thm 8.12) and
#: the change of step k+1 is ~ |R_k - R|, so the error left is ~ change^2 / 2 < 5e-14.
POLAR_TOL = 3e-7
POLAR_MAX_ITER = 30
_FM = set()   # no fast-math: the same numbers whatever a kernel is inlined into (the step, the driver)
#: Chunks of elements of the parallel loops (a compile-time constant: numba.get_num_threads()
#: inside a kernel would stop Numba from caching it). Fewer threads than chunks stays correct.
N_CHUNKS = max(2, nb.config.NUMBA_NUM_THREADS)
_SIGNS = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                   [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=np.float64)


@nb.njit(cache=True, inline="always")
def _newton(r00, r01, r02, r10, r11, r12, r20, r21, r22):
    """One step R <- (R + R^-T) / 2 of Newton's iteration for the polar factor: (the new R,
    9 entries row-major, and the squared Frobenius norm of the change)."""
    c00 = fma(r11, r22, -(r12 * r21))
    c01 = fma(r12, r20, -(r10 * r22))
    c02 = fma(r10, r21, -(r11 * r20))
    c10 = fma(r02, r21, -(r01 * r22))
    c11 = fma(r00, r22, -(r02 * r20))
    c12 = fma(r01, r20, -(r00 * r21))
    c20 = fma(r01, r12, -(r02 * r11))
    c21 = fma(r02, r10, -(r00 * r12))
    c22 = fma(r00, r11, -(r01 * r10))
    h = 0.5 / dot3(r00, c00, r01, c01, r02, c02)       # R^-T = cofactor(R) / det(R)
    d00, d01, d02 = fma(h, c00, -0.5 * r00), fma(h, c01, -0.5 * r01), fma(h, c02, -0.5 * r02)
    d10, d11, d12 = fma(h, c10, -0.5 * r10), fma(h, c11, -0.5 * r11), fma(h, c12, -0.5 * r12)
    d20, d21, d22 = fma(h, c20, -0.5 * r20), fma(h, c21, -0.5 * r21), fma(h, c22, -0.5 * r22)
    change2 = (dot3(d00, d00, d01, d01, d02, d02) + dot3(d10, d10, d11, d11, d12, d12)
               + dot3(d20, d20, d21, d21, d22, d22))    # Frobenius: rotation invariant
    return ((r00 + d00, r01 + d01, r02 + d02, r10 + d10, r11 + d11, r12 + d12, r20 + d20, r21 + d21, r22 + d22),
            change2)


@nb.njit(cache=True, inline="always")
def _polar(r00, r01, r02, r10, r11, r12, r20, r21, r22):
    """Orthogonal polar factor (9 entries, row-major) of F by Newton's iteration (R + R^-T) / 2."""
    R = (r00, r01, r02, r10, r11, r12, r20, r21, r22)
    for _ in range(POLAR_MAX_ITER):
        R, change2 = _newton(R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8])
        if change2 < POLAR_TOL * POLAR_TOL:
            break
    return R


@nb.njit(cache=True, inline="always")
def polar_pair(A, B):
    """The polar factors of two matrices A, B (9-tuples, row-major), their Newton iterations
    interleaved (two independent chains: the iteration is bound by its latency, a division per
    step); each stops at its own test, so each factor is the one :func:`_polar` gives."""
    done_a = done_b = False
    for _ in range(POLAR_MAX_ITER):
        if not done_a:
            A, ca = _newton(A[0], A[1], A[2], A[3], A[4], A[5], A[6], A[7], A[8])
            done_a = ca < POLAR_TOL * POLAR_TOL
        if not done_b:
            B, cb = _newton(B[0], B[1], B[2], B[3], B[4], B[5], B[6], B[7], B[8])
            done_b = cb < POLAR_TOL * POLAR_TOL
        if done_a and done_b:
            break
    return A, B


@nb.njit(cache=True, inline="always")
def gather_centre(x, nd, d):
    """Fills d (8, 3) with the positions x of the nodes nd (8,) and returns their centre
    (c0, c1, c2) [m]."""
    c0 = c1 = c2 = 0.0
    for a in range(8):
        n = nd[a]
        d[a, 0], d[a, 1], d[a, 2] = x[n, 0], x[n, 1], x[n, 2]
        c0 += d[a, 0]
        c1 += d[a, 1]
        c2 += d[a, 2]
    return 0.125 * c0, 0.125 * c1, 0.125 * c2


@nb.njit(cache=True, inline="always")
def deformation_gradient(x, nd, g, dx):
    """F = sum_a (x_a - x_c) g_a^T (9-tuple, row-major) of the element with nodes nd (8,) and
    gradients g (8, 3) [1/m]; fills dx (8, 3) with x_a - x_c. Shared by this kernel (centre
    gradients) and the one-point kernel's general path (its own gradients b)."""
    c0, c1, c2 = gather_centre(x, nd, dx)
    f00 = f01 = f02 = f10 = f11 = f12 = f20 = f21 = f22 = 0.0
    for a in range(8):
        d0, d1, d2 = dx[a, 0] - c0, dx[a, 1] - c1, dx[a, 2] - c2
        dx[a, 0], dx[a, 1], dx[a, 2] = d0, d1, d2
        g0, g1, g2 = g[a, 0], g[a, 1], g[a, 2]
        f00 += d0 * g0
        f01 += d0 * g1
        f02 += d0 * g2
        f10 += d1 * g0
        f11 += d1 * g1
        f12 += d1 * g2
        f20 += d2 * g0
        f21 += d2 * g1
        f22 += d2 * g2
    return f00, f01, f02, f10, f11, f12, f20, f21, f22


@nb.njit(cache=True, inline="always")
def _local_displacements(x, X, nd, g, dx, dX, ul):
    """Rotation R (9-tuple, row-major) of the element with nodes nd (8,); fills u_l (24,).
    dx, dX (8, 3) scratch."""
    F = deformation_gradient(x, nd, g, dx)
    Xc0, Xc1, Xc2 = gather_centre(X, nd, dX)
    R = _polar(F[0], F[1], F[2], F[3], F[4], F[5], F[6], F[7], F[8])
    for a in range(8):
        d0, d1, d2 = dx[a, 0], dx[a, 1], dx[a, 2]
        ul[3 * a] = R[0] * d0 + R[3] * d1 + R[6] * d2 - (dX[a, 0] - Xc0)
        ul[3 * a + 1] = R[1] * d0 + R[4] * d1 + R[7] * d2 - (dX[a, 1] - Xc1)
        ul[3 * a + 2] = R[2] * d0 + R[5] * d1 + R[8] * d2 - (dX[a, 2] - Xc2)
    return R


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _matvec(Kt, ul, fl):
    """fl = Kt ul for a symmetric Kt (24, 24), as axpys over rows (vectorised, no reductions)."""
    for i in range(24):
        fl[i] = 0.0
    for j in range(0, 24, 6):
        u0, u1, u2, u3, u4, u5 = ul[j], ul[j + 1], ul[j + 2], ul[j + 3], ul[j + 4], ul[j + 5]
        for i in range(24):
            fl[i] += (fma(Kt[j, i], u0, Kt[j + 1, i] * u1) + fma(Kt[j + 2, i], u2, Kt[j + 3, i] * u3)
                      + fma(Kt[j + 4, i], u4, Kt[j + 5, i] * u5))


@nb.njit(cache=True, fastmath=_FM, error_model="numpy")
def _forces_range(x, X, nodes, hex_type, K, dNdX, lo, hi, f):
    """Add the forces of rows lo:hi of the element lists into f (n_rows, 3) [N]."""
    dx = np.empty((8, 3))
    dX = np.empty((8, 3))
    ul = np.empty(24)
    fl = np.empty(24)
    for e in range(lo, hi):
        t = hex_type[e]
        nd = nodes[e]
        R = _local_displacements(x, X, nd, dNdX[t], dx, dX, ul)
        _matvec(K[t], ul, fl)
        for a in range(8):
            n = nd[a]
            f0, f1, f2 = fl[3 * a], fl[3 * a + 1], fl[3 * a + 2]
            f[n, 0] += R[0] * f0 + R[1] * f1 + R[2] * f2
            f[n, 1] += R[3] * f0 + R[4] * f1 + R[5] * f2
            f[n, 2] += R[6] * f0 + R[7] * f1 + R[8] * f2


@nb.njit(cache=True)
def hex_chunk(x, X, nodes, lo, hex_type, K, dNdX, c, f):
    """Add the forces of chunk c's elements into f (ldem.kernels.owned)."""
    _forces_range(x, X, nodes, hex_type, K, dNdX, lo[c], lo[c + 1], f)


@nb.njit(cache=True, parallel=True)
def hex_forces(x, X, nodes, lo, hex_type, K, dNdX, f):
    """Add the corotational internal forces of hexahedra into f.

    x, X : (n_rows, 3) current and reference positions [m], extended rows (ldem.kernels.owned:
    nodes, then the chunks' ghost rows, filled); nodes : (n, 8) uint32, VTK order, extended
    node ids of the elements of each chunk, lo : (n_chunks + 1,) int64 their row ranges;
    hex_type : (n,) int32 into K (n_types, 24, 24) [N/m], symmetric, and dNdX (n_types, 8, 3)
    [1/m] (ldem.model.elements.element_types); f : (n_rows, 3) internal forces [N], added to.
    """
    for c in nb.prange(lo.shape[0] - 1):
        hex_chunk(x, X, nodes, lo, hex_type, K, dNdX, np.int64(c), f)


@nb.njit(cache=True, inline="always")
def _centre_gradients(X, hexes, e, g):
    """g (8, 3) = dN_a/dX at the centre of element e from its reference nodes [1/m]."""
    j00 = j01 = j02 = j10 = j11 = j12 = j20 = j21 = j22 = 0.0
    for a in range(8):
        n = hexes[e, a]
        s0, s1, s2 = _SIGNS[a, 0] * 0.125, _SIGNS[a, 1] * 0.125, _SIGNS[a, 2] * 0.125
        j00 += X[n, 0] * s0
        j01 += X[n, 0] * s1
        j02 += X[n, 0] * s2
        j10 += X[n, 1] * s0
        j11 += X[n, 1] * s1
        j12 += X[n, 1] * s2
        j20 += X[n, 2] * s0
        j21 += X[n, 2] * s1
        j22 += X[n, 2] * s2
    c00, c01, c02 = j11 * j22 - j12 * j21, j12 * j20 - j10 * j22, j10 * j21 - j11 * j20
    c10, c11, c12 = j02 * j21 - j01 * j22, j00 * j22 - j02 * j20, j01 * j20 - j00 * j21
    c20, c21, c22 = j01 * j12 - j02 * j11, j02 * j10 - j00 * j12, j00 * j11 - j01 * j10
    inv_det = 1.0 / (j00 * c00 + j01 * c01 + j02 * c02)
    for a in range(8):          # g_a = J0^-T dN_a/dxi, and J0^-T = cofactor(J0) / det
        s0, s1, s2 = _SIGNS[a, 0] * 0.125, _SIGNS[a, 1] * 0.125, _SIGNS[a, 2] * 0.125
        g[a, 0] = (c00 * s0 + c01 * s1 + c02 * s2) * inv_det
        g[a, 1] = (c10 * s0 + c11 * s1 + c12 * s2) * inv_det
        g[a, 2] = (c20 * s0 + c21 * s1 + c22 * s2) * inv_det


@nb.njit(cache=True, fastmath=_FM)
def _energies_range(x, X, hexes, hex_type, K, K1, lo, hi):
    dx = np.empty((8, 3))
    dX = np.empty((8, 3))
    g = np.empty((8, 3))
    ul = np.empty(24)
    fl = np.empty(24)
    f1 = np.empty(24)
    elastic = hourglass = 0.0
    for e in range(lo, hi):
        t = hex_type[e]
        _centre_gradients(X, hexes, e, g)
        _local_displacements(x, X, hexes[e], g, dx, dX, ul)
        _matvec(K[t], ul, fl)
        _matvec(K1[t], ul, f1)
        for i in range(24):
            elastic += 0.5 * ul[i] * fl[i]
            hourglass += 0.5 * ul[i] * (fl[i] - f1[i])
    return elastic, hourglass


@nb.njit(cache=True, parallel=True)
def hex_energies(x, X, hexes, hex_type, K, K1):
    """(elastic, hourglass) energy of all hexahedra [J]: sums of 0.5 u_l.K u_l, 0.5 u_l.K_hg u_l.

    x, X : (n_nodes, 3) [m]; hexes : (n_hex, 8) int64; hex_type : (n_hex,) int32;
    K, K1 : (n_types, 24, 24) [N/m]. K_hg = K - K1 is the part beyond constant strain.
    The rotation uses centre gradients computed here from X (no dNdX argument).
    """
    n_chunks = N_CHUNKS
    n = hexes.shape[0]
    parts = np.zeros((n_chunks, 2))
    for c in nb.prange(n_chunks):
        el, hg = _energies_range(x, X, hexes, hex_type, K, K1, (n * c) // n_chunks, (n * (c + 1)) // n_chunks)
        parts[c, 0] = el
        parts[c, 1] = hg
    return parts[:, 0].sum(), parts[:, 1].sum()


@nb.njit(cache=True)
def _stresses_range(x, X, hexes, hex_type, dNdX, E_of_hex, nu_of_hex, lo, hi, out):
    dx = np.empty((8, 3))
    dX = np.empty((8, 3))
    ul = np.empty(24)
    H = np.empty((3, 3))
    S = np.empty((3, 3))
    for e in range(lo, hi):
        g = dNdX[hex_type[e]]
        R = _local_displacements(x, X, hexes[e], g, dx, dX, ul)
        for i in range(3):
            for j in range(3):
                s = 0.0
                for a in range(8):
                    s += ul[3 * a + i] * g[a, j]
                H[i, j] = s
        E, nu = E_of_hex[e], nu_of_hex[e]
        lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
        two_mu = E / (1.0 + nu)
        tr = H[0, 0] + H[1, 1] + H[2, 2]
        for i in range(3):
            for j in range(3):
                S[i, j] = 0.5 * two_mu * (H[i, j] + H[j, i])
            S[i, i] += lam * tr
        for k, (i, j) in enumerate(((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))):
            s = 0.0
            for p in range(3):
                for q in range(3):
                    s += R[3 * i + p] * S[p, q] * R[3 * j + q]
            out[e, k] = s


@nb.njit(cache=True, parallel=True)
def hex_stresses(x, X, hexes, hex_type, dNdX, E_of_hex, nu_of_hex):
    """Stress at the element centres in the global frame, R (C : sym grad u_l) R^T [Pa].

    x, X : (n_nodes, 3) [m]; hexes : (n_hex, 8) int64; hex_type : (n_hex,) int32 into
    dNdX (n_types, 8, 3) [1/m]; E_of_hex [Pa], nu_of_hex : (n_hex,). Returns (n_hex, 6) in
    Voigt order xx, yy, zz, yz, xz, xy. For post-processing (the incompatible modes have
    zero gradient at the centre, so this is the element's own centre stress).
    """
    n_chunks = N_CHUNKS
    n = hexes.shape[0]
    out = np.empty((n, 6))
    for c in nb.prange(n_chunks):
        _stresses_range(x, X, hexes, hex_type, dNdX, E_of_hex, nu_of_hex,
                        (n * c) // n_chunks, (n * (c + 1)) // n_chunks, out)
    return out
