"""Gradients and hourglass control of the one-point hexahedron, as LS-DYNA defines them.

LS-DYNA's ELFORM 1 (one point, Flanagan & Belytschko 1981, IJNME 17, 679) with *HOURGLASS
IHQ 1-6 (LS-DYNA keyword and theory manuals; docs/elements.md gives sources and decisions)::

    centre:  b0 = J0^-T dN/dxi (0),  V0 = 8 det J0               types 1, 2, 4
    mean:    b = (1/V) int dN/dx dV,  V exact (2 x 2 x 2)         types 3, 5, 6
    gamma_alpha = Gamma_alpha - (Gamma_alpha . x_j) b_j           (4, 8), unnormalised
    q_alpha,i   = gamma_alpha . u_i                               hourglass displacements (12)
    1-3 viscous:  f = a_h gamma^T qdot,  a_h = QM rho c V^(2/3) / 4,  c = sqrt((lambda + 2 mu) / rho)
                  (type 1 with the base vectors Gamma, 2 and 3 with gamma)
    4-5 FB:       f = kq gamma^T q,      kq = QM (lambda + 2 mu) V (b . b) / 8   (ldem's reading)
    6 BB:         f = gamma^T Kq q,      Kq = QM / 64 T (sum_g D_g^T C D_g det J_g) T^T

with D the ASQBI assumed strain of Belytschko & Bindeman (1993, CMAME 105, 225) per unit
amplitude of gamma / 8 . u in the element frame R0 = polar(J0) (3-D operator as in Code_Aster's
HEXS8, doc R3.06.11), nu_bar = nu / (1 - nu), and T = I4 (x) R0 taking it to the model's axes.
The stiffness of a one-point element is K = V B(b)^T C B(b) + G^T Kq G with G = gamma (x) I3;
viscous types add C = a_h gamma^T gamma (x) I3.
"""

from __future__ import annotations

import numpy as np

from ldem.model.formulation import EXACT_VOLUME_TYPES, VISCOUS_TYPES
from ldem.model.mesh import _GAUSS, NODE_SIGNS, _jacobians, _shape_derivatives

#: Hourglass base vectors Gamma (4, 8): nodal values of eta zeta, zeta xi, xi eta, xi eta zeta
#: (Flanagan & Belytschko 1981, table 2; the LS-DYNA theory manual, "Hourglass control").
HOURGLASS_BASE = np.stack([NODE_SIGNS[:, 1] * NODE_SIGNS[:, 2], NODE_SIGNS[:, 2] * NODE_SIGNS[:, 0],
                           NODE_SIGNS[:, 0] * NODE_SIGNS[:, 1], NODE_SIGNS.prod(axis=1)])
#: The Walsh basis of the kernel (7, 8): xi, eta, zeta, then the four base vectors.
WALSH = np.vstack([NODE_SIGNS.T, HOURGLASS_BASE])
HG_NONE, HG_ISOTROPIC, HG_FULL, HG_BLOCKS = 0, 1, 2, 3
#: The couplings of type 6 on a box aligned with the axes (index 3 alpha + i): the warping modes
#: (x h1, y h2, z h3), the three bending pairs (y h1, x h2), (z h1, x h3), (z h2, y h3), and
#: the twist modes (i h4) alone; 24 of the 144 entries (docs/elements.md, closed form).
BLOCKS = ((0, 4, 8), (1, 3), (2, 6), (5, 7), (9,), (10,), (11,))
_BLOCK_MASK = np.zeros((12, 12), bool)
for _blk in BLOCKS:
    _BLOCK_MASK[np.ix_(_blk, _blk)] = True
#: beta's h-part and c below this (relative) make a type affine (a parallelepiped, or type 1).
AFFINE_TOL = 1e-12


def lame(E, nu):
    """(lambda, mu) [Pa] of Young's modulus E [Pa] and Poisson's ratio nu."""
    E, nu = np.asarray(E, float), np.asarray(nu, float)
    return E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu))


def elasticity_matrix(E, nu) -> np.ndarray:
    """Isotropic C (..., 6, 6) [Pa], Voigt order xx, yy, zz, yz, xz, xy, engineering shear."""
    E, nu = np.broadcast_arrays(np.asarray(E, dtype=np.float64), np.asarray(nu, dtype=np.float64))
    lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    mu = E / (2.0 * (1.0 + nu))
    C = np.zeros(E.shape + (6, 6))
    C[..., :3, :3] = lam[..., None, None]
    for i in range(3):
        C[..., i, i] += 2.0 * mu
        C[..., 3 + i, 3 + i] = mu
    return C


def mean_gradients(X):
    """Flanagan-Belytschko mean gradients b = (1/V) int dN/dx dV (n, 8, 3) [1/m] and the exact
    volumes V (n,) [m^3] of elements X (n, 8, 3) [m]; 2 x 2 x 2 Gauss is exact (det J dN/dx is
    quadratic in xi). b . x_j = delta_ij and b . 1 = 0 for any shape."""
    J = _jacobians(X, _GAUSS)
    det = np.linalg.det(J)
    g = np.einsum("gaj,egjk->egak", _shape_derivatives(_GAUSS), np.linalg.inv(J))
    V = det.sum(axis=1)
    return np.einsum("eg,egak->eak", det, g) / V[:, None, None], V


def centre_gradients(X):
    """Centre gradients b0 = dN/dx (0) (n, 8, 3) [1/m] and the one-point volumes V0 = 8 det J0
    (n,) [m^3] of elements X (n, 8, 3) [m]."""
    J0 = _jacobians(X, np.zeros((1, 3)))[:, 0]
    b0 = np.einsum("aj,ejk->eak", _shape_derivatives(np.zeros((1, 3)))[0], np.linalg.inv(J0))
    return b0, 8.0 * np.linalg.det(J0)


def hourglass_vectors(X, b):
    """gamma (n, 4, 8) = Gamma - (Gamma . x_j) b_j of elements X (n, 8, 3) [m] with gradients
    b (n, 8, 3) [1/m]: gamma . 1 = gamma . x_j = 0, so q = gamma . u vanishes for linear u."""
    hx = np.einsum("xa,eak->exk", HOURGLASS_BASE, X)                  # (n, 4, 3)
    return HOURGLASS_BASE[None] - np.einsum("exk,eak->exa", hx, b)


def mode_matrix(gamma) -> np.ndarray:
    """sum_alpha gamma_alpha gamma_alpha^T (x) I3 (..., 24, 24) of gamma (..., 4, 8)."""
    gram = np.einsum("...xa,...xb->...ab", gamma, gamma)
    return np.einsum("...ab,ij->...aibj", gram, np.eye(3)).reshape(gamma.shape[:-2] + (24, 24))


def generalized_to_nodal(gamma, Kq) -> np.ndarray:
    """G^T Kq G (n, 24, 24) with G = gamma (x) I3, gamma (n, 4, 8), Kq (n, 12, 12) on index 3 alpha + i."""
    n = gamma.shape[0]
    K = np.einsum("nxa,nxiyj,nyb->naibj", gamma, Kq.reshape(n, 4, 3, 4, 3), gamma)
    return K.reshape(n, 24, 24)


def fb_coefficient(b, V, E, nu, qm):
    """kq = QM (lambda + 2 mu) V (b . b) / 8 [N/m] of the FB stiffness forms (types 4, 5):
    ldem's reading, not a quotation (docs/elements.md). With lumped mass rho V / 8,
    QM = (omega_hourglass / omega_max)^2, omega_max^2 = 8 (lambda + 2 mu) b . b / rho."""
    lam, mu = lame(E, nu)
    return qm * (lam + 2.0 * mu) * V * np.einsum("eak,eak->e", b, b) / 8.0


def viscous_coefficient(V, E, nu, rho, qm):
    """a_h = QM rho c V^(2/3) / 4 [kg/s] (LS-DYNA theory manual, hourglass control), with the
    dilatational wave speed c = sqrt((lambda + 2 mu) / rho)."""
    lam, mu = lame(E, nu)
    rho = np.asarray(rho, float)
    return qm * rho * np.sqrt((lam + 2.0 * mu) / rho) * np.asarray(V, float) ** (2.0 / 3.0) / 4.0


def _dh_dxi(xi) -> np.ndarray:
    """d h_alpha / d xi_k (4, 3) of h = (eta zeta, zeta xi, xi eta, xi eta zeta) at xi (3,)."""
    x, y, z = xi
    return np.array([[0.0, z, y], [z, 0.0, x], [y, x, 0.0], [y * z, x * z, x * y]])


# (strain row, displacement component i, modes alpha, gradient index j, factor): the ASQBI
# strain of u_i = h_alpha. Normal strain of each mode kept; its Poisson term -nu_bar in the one
# direction across which the mode's strain varies, -nu for the twist mode 4 and the terms that
# vanish on a box; shear only of the warping modes (u_x ~ h1, u_y ~ h2, u_z ~ h3).
_ASQBI = [(0, 0, (0, 1, 2, 3), 0, "1"), (1, 0, (2,), 0, "nub"), (1, 0, (0, 3), 0, "nu"),
          (2, 0, (1,), 0, "nub"), (2, 0, (0, 3), 0, "nu"), (5, 0, (0, 1), 1, "1"), (4, 0, (0, 2), 2, "1"),
          (1, 1, (0, 1, 2, 3), 1, "1"), (0, 1, (2,), 1, "nub"), (0, 1, (1, 3), 1, "nu"),
          (2, 1, (0,), 1, "nub"), (2, 1, (1, 3), 1, "nu"), (5, 1, (0, 1), 0, "1"), (3, 1, (1, 2), 2, "1"),
          (2, 2, (0, 1, 2, 3), 2, "1"), (0, 2, (1,), 2, "nub"), (0, 2, (2, 3), 2, "nu"),
          (1, 2, (0,), 2, "nub"), (1, 2, (2, 3), 2, "nu"), (4, 2, (0, 2), 0, "1"), (3, 2, (1, 2), 1, "1")]


def asqbi_strains(dh, nu) -> np.ndarray:
    """D (n, 6, 12): ASQBI strain (Voigt xx, yy, zz, yz, xz, xy) per unit q[3 alpha + i], from
    dh (n, 4, 3) = d h_alpha / d x_j at a point and nu (n,)."""
    n = dh.shape[0]
    factor = {"1": np.ones(n), "nu": -nu, "nub": -nu / (1.0 - nu)}
    D = np.zeros((n, 6, 4, 3))
    for row, i, modes, j, f in _ASQBI:
        for a in modes:
            D[:, row, a, i] = factor[f] * dh[:, a, j]
    return D.reshape(n, 6, 12)


def asqbi_stiffness(X, E, nu) -> np.ndarray:
    """Kq (n, 12, 12) [N/m] of type 6 at QM = 1 on q = gamma . u (unnormalised gamma, the
    model's axes) for elements X (n, 8, 3) [m]: the 2 x 2 x 2 integral of D^T C D in the
    element frame R0 = polar(J0), each point with its own J^-1 (docs/elements.md)."""
    E, nu = np.asarray(E, float), np.asarray(nu, float)
    Xc = X - X.mean(axis=1, keepdims=True)
    W, _, Vt = np.linalg.svd(_jacobians(Xc, np.zeros((1, 3)))[:, 0])
    R0 = W @ Vt
    Xl = np.einsum("eai,eij->eaj", Xc, R0)                            # R0^T x_a
    C = np.broadcast_to(elasticity_matrix(E, nu), (len(X), 6, 6))
    Kq = np.zeros((len(X), 12, 12))
    for xi in _GAUSS:
        J = _jacobians(Xl, xi[None])[:, 0]
        dh = np.einsum("xk,ekj->exj", _dh_dxi(xi), np.linalg.inv(J))
        D = asqbi_strains(dh, nu)
        Kq += np.linalg.det(J)[:, None, None] * np.swapaxes(D, 1, 2) @ C @ D
    T = np.einsum("xy,eij->exiyj", np.eye(4), R0).reshape(len(X), 12, 12)
    Kq = T @ Kq @ np.swapaxes(T, 1, 2) / 64.0                          # gamma / 8 -> gamma
    return 0.5 * (Kq + np.swapaxes(Kq, 1, 2))


def block_form(Kq) -> tuple:
    """(Kq, hg_kind) of full hourglass stiffnesses Kq (n, 12, 12): HG_BLOCKS where the entries
    outside BLOCKS vanish to AFFINE_TOL (a box aligned with the axes; they are set to zero),
    else HG_FULL."""
    Kq = np.array(Kq, dtype=np.float64)
    off = np.abs(np.where(_BLOCK_MASK, 0.0, Kq)).max(axis=(1, 2)) <= AFFINE_TOL * np.abs(Kq).max(axis=(1, 2))
    Kq[off] = np.where(_BLOCK_MASK, Kq[off], 0.0)
    return Kq, np.where(off, HG_BLOCKS, HG_FULL).astype(np.int8)


def walsh_form(b, gamma):
    """(beta (n, 7, 3) [1/m], affine (n,) int8, b, gamma): the gradients b (n, 8, 3) [1/m] as
    b_a = sum_w beta_w w_a (w the rows of WALSH), and whether the element is affine: beta's
    h-part vanishes and gamma is the base Gamma, to AFFINE_TOL (a parallelepiped; type 1
    with its centre gradients on any shape). For affine elements beta's h-part is set to
    zero and b and gamma are rebuilt from it (a change at round-off level)."""
    beta = np.einsum("wa,eak->ewk", WALSH, b) / 8.0
    affine = ((np.abs(beta[:, 3:]).max(axis=(1, 2)) <= AFFINE_TOL * np.abs(beta).max(axis=(1, 2)))
              & (np.abs(gamma - HOURGLASS_BASE).max(axis=(1, 2)) <= AFFINE_TOL))
    beta[affine, 3:] = 0.0
    b = np.where(affine[:, None, None], np.einsum("wa,ewk->eak", WALSH, beta), b)
    gamma = np.where(affine[:, None, None], HOURGLASS_BASE, gamma)
    return beta, affine.astype(np.int8), b, gamma


def one_point_data(X, E, nu, rho, hourglass_type: int, qm: float) -> dict:
    """The vector-kernel data of one-point elements X (n, 8, 3) [m] of one hourglass type:
    b (n, 8, 3), volume (n,), gamma (n, 4, 8), beta, affine (:func:`walsh_form`), Kq
    (n, 12, 12), cq (n,), hg_kind (n,) (ldem.model.elements.OnePointData); E [Pa], nu,
    rho [kg/m^3] (n,)."""
    n = X.shape[0]
    b, V = mean_gradients(X) if hourglass_type in EXACT_VOLUME_TYPES else centre_gradients(X)
    gamma = np.broadcast_to(HOURGLASS_BASE, (n, 4, 8)).copy() if hourglass_type == 1 else hourglass_vectors(X, b)
    beta, affine, b, gamma = walsh_form(b, gamma)
    Kq, cq, kind = np.zeros((n, 12, 12)), np.zeros(n), np.full(n, HG_NONE, np.int8)
    if hourglass_type in (4, 5):
        Kq = fb_coefficient(b, V, E, nu, qm)[:, None, None] * np.eye(12)
        kind[:] = HG_ISOTROPIC
    elif hourglass_type == 6:
        Kq, kind = block_form(qm * asqbi_stiffness(X, E, nu))
    elif hourglass_type in VISCOUS_TYPES:
        cq = viscous_coefficient(V, E, nu, rho, qm)
    return dict(b=b, volume=V, gamma=gamma, beta=beta, affine=affine, Kq=Kq, cq=cq, hg_kind=kind)
