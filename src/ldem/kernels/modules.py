"""The module criterion of crushing: a crushable module yields on its principal stresses (Numba
kernels; docs/calibration.md, "The module criterion").

Each step, before the bar forces, the stress of each crushable module is the virial of its
bars' forces (the bar law's, at the strain from the crushed length and with the history) with their reference vectors D_b (the nominal stress, force per initial
area, as a data sheet's sigma_c and the foam hexahedra's stress; symmetric part),

    sigma = (1 / V) sum_b w_b EA_b s_b sym(e_b D_b^T),       s_b = s_law(eps_b - eps_pc,b)

over its eight diagonals (w = 1), its twelve edges and six centre links (w_b: the module's
share of the bar's force), with the bars' current directions e_b and volume V in the
reference configuration. Where its
smallest principal stress sigma_3 (direction n) is below -sigma_c, the module's diagonals take
the plastic strain of a flow along n,

    d eps_pc,i = a (e_i . n)^2,     a = (sigma_3 + sigma_c) / K <= 0,
    K = (1 / V) sum_i EA_i (e_i . n)^3 (D_i . n),

which brings n . sigma . n back to -sigma_c (the principal-stress cap of a crushable foam,
LS-DYNA's MAT_063). The diagonals see an axial flow as a volume change (e_i . n)^2 = 1/3: along
a lattice axis the flow lowers the three principal stresses alike, so that one flow brings a
hydrostatic state to the cap too; the other principal stresses are lowered, never raised, and
are capped at the next steps if they still exceed it. A diagonal crushes in compression only: its increment is held between
its elastic strain s_i and 0 (never past its unstressed length), so that the work is never
negative. It is added in every row that holds the diagonal (ldem.kernels.owned); the
diagonals have no cap of their own. The work it dissipates,
sum_i EA_i L0_i d eps_pc,i (s_i - d eps_pc,i), the work of the returned forces on the plastic
shortening, is added to the module's W: with the central-difference scheme's energy identity
it balances exactly where a diagonal's elastic strain stays constant while it crushes (on a
plateau); elsewhere (a module that crushes while its normal bars still load) it leaves an
error of the order of the step's strain increment (docs/calibration.md). Below its densification strain (the mean strain of its
diagonals under -eps_D) a module does not flow. The normal bars keep their own cap (ldem.kernels.
bars), which holds them at sigma_c in uniaxial stress.

The kernel reads the node positions of the model's rows only (no ghost rows) and the plastic
strains of the normal bars, and writes those of its own diagonals: it runs before the force
region, where the ghost rows are filled and the normal bars crush. Every module is computed the
same way on any number of chunks: the results do not depend on the number of threads.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ldem.kernels.bars import _bar_law

_TWO_PI_3 = 2.0 * math.pi / 3.0


@nb.njit(cache=True, inline="always")
def _unit(x, y, z):
    n = math.sqrt(x * x + y * y + z * z)
    return x / n, y / n, z / n


@nb.njit(cache=True, inline="always")
def _vector(a11, a22, a33, a12, a13, a23, lam):
    """An eigenvector of the symmetric 3 x 3 matrix for its eigenvalue lam: the largest cross
    product of two rows of A - lam I, and its squared norm."""
    r1x, r1y, r1z = a11 - lam, a12, a13
    r2x, r2y, r2z = a12, a22 - lam, a23
    r3x, r3y, r3z = a13, a23, a33 - lam
    ax, ay, az = r1y * r2z - r1z * r2y, r1z * r2x - r1x * r2z, r1x * r2y - r1y * r2x
    bx, by, bz = r1y * r3z - r1z * r3y, r1z * r3x - r1x * r3z, r1x * r3y - r1y * r3x
    cx, cy, cz = r2y * r3z - r2z * r3y, r2z * r3x - r2x * r3z, r2x * r3y - r2y * r3x
    na, nb_, nc = ax * ax + ay * ay + az * az, bx * bx + by * by + bz * bz, cx * cx + cy * cy + cz * cz
    if na >= nb_ and na >= nc:
        return ax, ay, az, na
    if nb_ >= nc:
        return bx, by, bz, nb_
    return cx, cy, cz, nc


@nb.njit(cache=True, inline="always")
def _orthogonal(ux, uy, uz):
    """A unit vector orthogonal to the unit vector u."""
    if abs(ux) <= abs(uy) and abs(ux) <= abs(uz):
        return _unit(0.0, uz, -uy)
    if abs(uy) <= abs(uz):
        return _unit(-uz, 0.0, ux)
    return _unit(uy, -ux, 0.0)


@nb.njit(cache=True, inline="always")
def _pair(a11, a22, a33, a12, a13, a23, first, second):
    """Unit eigenvectors (u, w) for the eigenvalues first (the better separated) and second:
    w from its cross products made orthogonal to u, or any direction orthogonal to u where the
    second eigenvalue is double."""
    x, y, z, n = _vector(a11, a22, a33, a12, a13, a23, first)
    ux, uy, uz = _unit(x, y, z)
    x, y, z, n = _vector(a11, a22, a33, a12, a13, a23, second)
    c = x * ux + y * uy + z * uz
    x, y, z = x - c * ux, y - c * uy, z - c * uz
    if n > 0.0 and x * x + y * y + z * z > 1e-20 * n:
        wx, wy, wz = _unit(x, y, z)
    else:
        wx, wy, wz = _orthogonal(ux, uy, uz)
    return ux, uy, uz, wx, wy, wz


@nb.njit(cache=True)
def eig_sym3(a11, a22, a33, a12, a13, a23):
    """Eigenvalues l1 >= l2 >= l3 and orthonormal eigenvectors (rows) of a symmetric 3 x 3
    matrix (closed form: the trigonometric solution of the characteristic cubic; each vector
    from cross products of the rows of A - l I, the better separated eigenvalue first).
    Returns (l1, l2, l3, v1 (3,), v2, v3) as a tuple of 12 floats."""
    q = (a11 + a22 + a33) / 3.0
    b11, b22, b33 = a11 - q, a22 - q, a33 - q
    off = a12 * a12 + a13 * a13 + a23 * a23
    p2 = (b11 * b11 + b22 * b22 + b33 * b33 + 2.0 * off) / 6.0
    scale = abs(a11) + abs(a22) + abs(a33) + abs(a12) + abs(a13) + abs(a23)
    if p2 <= (1e-14 * scale) ** 2:                       # isotropic: every direction is principal
        return q, q, q, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    p = math.sqrt(p2)
    det = (b11 * (b22 * b33 - a23 * a23) - a12 * (a12 * b33 - a23 * a13) + a13 * (a12 * a23 - b22 * a13))
    r = min(max(0.5 * det / (p * p * p), -1.0), 1.0)
    phi = math.acos(r) / 3.0
    l1 = q + 2.0 * p * math.cos(phi)
    l3 = q + 2.0 * p * math.cos(phi + _TWO_PI_3)
    l2 = 3.0 * q - l1 - l3
    if l1 - l2 >= l2 - l3:                               # l1 the better separated
        v1x, v1y, v1z, v3x, v3y, v3z = _pair(a11, a22, a33, a12, a13, a23, l1, l3)
    else:
        v3x, v3y, v3z, v1x, v1y, v1z = _pair(a11, a22, a33, a12, a13, a23, l3, l1)
    v2x, v2y, v2z = v3y * v1z - v3z * v1y, v3z * v1x - v3x * v1z, v3x * v1y - v3y * v1x
    return l1, l2, l3, v1x, v1y, v1z, v2x, v2y, v2z, v3x, v3y, v3z


@nb.njit(cache=True, inline="always")
def _bar(x, nodes, m, i):
    """(dx, dy, dz, length) of bar i of module m [m]."""
    a = nodes[m, i, 0]
    b = nodes[m, i, 1]
    dx = x[b, 0] - x[a, 0]
    dy = x[b, 1] - x[a, 1]
    dz = x[b, 2] - x[a, 2]
    return dx, dy, dz, np.sqrt(dx * dx + dy * dy + dz * dz)


@nb.njit(cache=True, inline="always")
def _virial(g, dx, dy, dz, ex, ey, ez):
    """The six components (11, 22, 33, 12, 13, 23) of g sym(d e^T)."""
    return (g * dx * ex, g * dy * ey, g * dz * ez, 0.5 * g * (dx * ey + dy * ex), 0.5 * g * (dx * ez + dz * ex),
            0.5 * g * (dy * ez + dz * ey))


@nb.njit(cache=True, error_model="numpy")
def module_range(x, dnodes, dref, drow, copy_lo, copies, nnodes, nref, nrow, ncoef, inv_volume, ab, table, rec,
                 hist, crush, law, sigma_c, eps_dm, W, lo, hi):
    """Apply the module criterion to modules lo:hi.

    x (n_rows, 3) [m]; dnodes (n_mod, 8, 2) model node ids of each diagonal (as its bar), dref
    (n_mod, 8, 3) [m] its vector in the reference configuration; drow (n_mod, 8) the row of
    the bar arrays (ab, crush) that holds each diagonal; copies[copy_lo[8 m + i]:copy_lo[8 m +
    i + 1]] every row of diagonal i of module m; nnodes (n_mod, 18, 2), nref (n_mod, 18, 3),
    nrow (n_mod, 18) the normal bars' nodes, reference vectors and a row of each (-1: none),
    ncoef (n_mod, 18) [1/m^3] the module's share of each over its volume; inv_volume (n_mod,)
    [1/m^3]; ab (r, 3), table (n_kinds, 5), rec (r, 2), hist (r,), crush (r,), law as
    ldem.kernels.bars (the bars' forces are the law's, with their history); sigma_c (n_mod,)
    [Pa]; eps_dm (n_mod,) [-] the densification strain of the diagonals' mean; W (n_mod,) [J]
    the work each module dissipated, updated.
    """
    for m in range(lo, hi):
        s11 = s22 = s33 = s12 = s13 = s23 = 0.0
        for i in range(18):
            j = nrow[m, i]
            if j < 0:
                continue
            k = ab[j, 2]
            dx, dy, dz, length = _bar(x, nnodes, m, i)
            s, _ = _bar_law((length - table[k, 0]) * table[k, 1] - crush[j], hist[j], rec[j, 0], rec[j, 1], law)
            g = ncoef[m, i] * table[k, 2] * s / length
            t11, t22, t33, t12, t13, t23 = _virial(g, dx, dy, dz, nref[m, i, 0], nref[m, i, 1], nref[m, i, 2])
            s11, s22, s33, s12, s13, s23 = s11 + t11, s22 + t22, s33 + t33, s12 + t12, s13 + t13, s23 + t23
        sw = 0.0
        s_tot = 0.0
        for i in range(8):
            j = drow[m, i]
            k = ab[j, 2]
            dx, dy, dz, length = _bar(x, dnodes, m, i)
            eps = (length - table[k, 0]) * table[k, 1]
            s, _ = _bar_law(eps - crush[j], hist[j], rec[j, 0], rec[j, 1], law)
            g = inv_volume[m] * table[k, 2] * s / length
            t11, t22, t33, t12, t13, t23 = _virial(g, dx, dy, dz, dref[m, i, 0], dref[m, i, 1], dref[m, i, 2])
            s11, s22, s33, s12, s13, s23 = s11 + t11, s22 + t22, s33 + t33, s12 + t12, s13 + t13, s23 + t23
            w = table[k, 2] * table[k, 0]
            sw += w
            s_tot += w * eps
        cap = -sigma_c[m]
        # Gershgorin: no principal stress below the cap, no flow (the common case)
        if min(s11 - abs(s12) - abs(s13), s22 - abs(s12) - abs(s23), s33 - abs(s13) - abs(s23)) >= cap:
            continue
        if s_tot / sw < -eps_dm[m]:                   # densified: elastic again
            continue
        e = eig_sym3(s11, s22, s33, s12, s13, s23)
        l3, nx, ny, nz = e[2], e[9], e[10], e[11]
        if l3 >= cap:
            continue
        K = 0.0                    # d(n.sigma.n) / da: the diagonals' stiffness along n
        for i in range(8):
            k = ab[drow[m, i], 2]
            dx, dy, dz, length = _bar(x, dnodes, m, i)
            pn = dx * nx + dy * ny + dz * nz
            K += inv_volume[m] * table[k, 2] * pn ** 3 * (dref[m, i, 0] * nx + dref[m, i, 1] * ny
                                                          + dref[m, i, 2] * nz) / length ** 3
        a_n = (l3 - cap) / K
        work = 0.0
        for i in range(8):
            j = drow[m, i]
            k = ab[j, 2]
            dx, dy, dz, length = _bar(x, dnodes, m, i)
            pn = dx * nx + dy * ny + dz * nz
            s, _ = _bar_law((length - table[k, 0]) * table[k, 1] - crush[j], hist[j], rec[j, 0], rec[j, 1], law)
            d = max(a_n * pn * pn / (length * length), s)   # a diagonal crushes in compression only
            if d < 0.0:
                work += table[k, 2] * table[k, 0] * d * (s - d)
                for r in range(copy_lo[8 * m + i], copy_lo[8 * m + i + 1]):
                    crush[copies[r]] += d
        W[m] += work


@nb.njit(cache=True, inline="always")
def module_chunk(x, modules, c):
    """:func:`module_range` on chunk c's modules; modules = (dnodes, dref, drow, copy_lo, copies,
    nnodes, nref, nrow, ncoef, inv_volume, ab, table, rec, hist, crush, law, sigma_c, eps_dm, W,
    m_lo)."""
    (dnodes, dref, drow, copy_lo, copies, nnodes, nref, nrow, ncoef, inv_volume, ab, table, rec, hist, crush, law,
     sigma_c, eps_dm, W, m_lo) = modules
    module_range(x, dnodes, dref, drow, copy_lo, copies, nnodes, nref, nrow, ncoef, inv_volume, ab, table, rec, hist,
                 crush, law, sigma_c, eps_dm, W, m_lo[c], m_lo[c + 1])
