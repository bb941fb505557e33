"""Element data of the corotational 8-node hexahedra (paper Section 3, SOLID164; docs/elements.md).

Every formulation (:mod:`ldem.model.formulation`) is, in the element's corotational frame, a
linear element: a stiffness K (24 x 24) and, for viscous hourglass control, a damping
C = a_h gamma^T gamma (x) I3 (24 x 24), with K = K_1 + K_hg, K_1 = V B(b)^T C B(b) the
one-point (constant-strain) part:

* ``incompatible_modes``: the trilinear element with Wilson's incompatible modes, statically
  condensed, with Taylor's correction (Taylor, Beresford & Wilson 1976, Int. J. Numer. Meth.
  Eng. 10, 1211)::

      u = sum_a N_a u_a + sum_m P_m alpha_m,   P = (1 - xi^2, 1 - eta^2, 1 - zeta^2)
      K = K_cc - K_ci K_ii^-1 K_ic

  with 2 x 2 x 2 Gauss points, the mode gradients taken with the centre Jacobian J0 and scaled
  by det J0 / det J (so that the patch test is passed on distorted meshes);
* ``one_point`` (ELFORM 1) with hourglass types 1-6 (:mod:`ldem.model.hourglass`);
* ``selective_reduced`` (ELFORM 2): 2 x 2 x 2 deviatoric, one-point (mean) volumetric.

Elements of equal shape, material and formulation share one set of data (:func:`hex_types`);
:class:`HexSet` holds them in model node ids.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ldem.errors import InputError
from ldem.kernels.onepoint import box_data
from ldem.model import hourglass as hg
from ldem.model.formulation import ElementSpec
from ldem.model.hourglass import elasticity_matrix
from ldem.model.mesh import _GAUSS, _centre_gradients_batch, _jacobians, _shape_derivatives


@dataclass(frozen=True, eq=False)
class OnePointData:
    """Per element type, the data of the one-point element (ldem.kernels.onepoint); the rows
    of the other types are zero.

    b (n_types, 8, 3) [1/m]: the gradients of the one-point strain (mean or centre);
    volume (n_types,) [m^3]; gamma (n_types, 4, 8) [-]: hourglass shape vectors, unnormalised
    (the base vectors Gamma for type 1); beta (n_types, 7, 3) [1/m], affine (n_types,) int8:
    b in the kernel's Walsh basis, and whether the fast (affine) path applies
    (ldem.model.hourglass.walsh_form); Kq (n_types, 12, 12) [N/m]: hourglass stiffness on
    q = gamma u (index 3 alpha + i, the model's axes), kq I for types 4 and 5; cq (n_types,)
    [N s/m]: the viscous coefficient a_h of types 1-3; moduli (n_types, 2) [Pa]: lambda, mu;
    hg_kind (n_types,) int8: 0 no hourglass stiffness, 1 isotropic (kq = Kq[0, 0]), 2 full Kq.
    """

    b: np.ndarray
    volume: np.ndarray
    gamma: np.ndarray
    beta: np.ndarray
    affine: np.ndarray
    Kq: np.ndarray
    cq: np.ndarray
    moduli: np.ndarray
    hg_kind: np.ndarray

    FIELDS = ("b", "volume", "gamma", "beta", "affine", "Kq", "cq", "moduli", "hg_kind")

    @staticmethod
    def zeros(n: int) -> "OnePointData":
        return OnePointData(np.zeros((n, 8, 3)), np.zeros(n), np.zeros((n, 4, 8)), np.zeros((n, 7, 3)),
                            np.zeros(n, np.int8), np.zeros((n, 12, 12)), np.zeros(n), np.zeros((n, 2)),
                            np.zeros(n, np.int8))

    def kernel_args(self) -> tuple:
        """The per-type arguments of ldem.kernels.onepoint.point_forces."""
        return (self.b, self.gamma, self.beta, self.affine, self.volume, self.Kq, self.cq, self.moduli,
                self.hg_kind, self.box)

    @cached_property
    def box(self) -> np.ndarray:
        """(n_types, 36): the box path's row per type (ldem.kernels.onepoint.box_data)."""
        return box_data(self.beta, self.volume, self.Kq, self.moduli)

    def energy_args(self) -> tuple:
        """The per-type arguments of ldem.kernels.onepoint.point_energies."""
        return self.b, self.gamma, self.beta, self.affine, self.volume, self.Kq, self.moduli, self.hg_kind


@dataclass(frozen=True, eq=False)
class ElementGroup:
    """The elements one force kernel runs: ids (n,) int64 into the HexSet, their nodes (n, 8)
    int64 and type ids (n,) int32 (contiguous copies; the HexSet's own arrays when the group
    holds every element)."""

    ids: np.ndarray
    nodes: np.ndarray
    type_id: np.ndarray

    @property
    def n_hex(self) -> int:
        return len(self.ids)


@dataclass(frozen=True, eq=False)
class HexSet:
    """Hexahedra in model node ids and their element data.

    nodes (n_hex, 8) int64 (VTK order); material_id (n_hex,) int32; spec_id (n_hex,) int32
    into specs (ElementSpec); type_id (n_hex,) int32 into the per-type data: K, K1
    (n_types, 24, 24) [N/m], the centre gradients dNdX (n_types, 8, 3) [1/m] and the
    one-point data ``point`` (:class:`OnePointData`); see :func:`hex_types`.
    """

    nodes: np.ndarray
    material_id: np.ndarray
    type_id: np.ndarray
    K: np.ndarray
    K1: np.ndarray
    dNdX: np.ndarray
    spec_id: np.ndarray | None = None
    specs: tuple = (ElementSpec(),)
    point: OnePointData | None = None

    def __post_init__(self):
        if self.spec_id is None:
            object.__setattr__(self, "spec_id", np.zeros(len(self.nodes), np.int32))
        if self.point is None:
            object.__setattr__(self, "point", OnePointData.zeros(len(self.K)))

    @property
    def n_hex(self) -> int:
        return len(self.nodes)

    @cached_property
    def one_point(self) -> np.ndarray:
        """(n_hex,) bool: the elements of the one-point formulation (the vector kernel)."""
        return np.array([s.one_point for s in self.specs], bool)[self.spec_id] if self.n_hex else np.zeros(0, bool)

    @cached_property
    def viscous(self) -> np.ndarray:
        """(n_hex,) bool: the one-point elements with viscous hourglass control."""
        return np.array([s.viscous for s in self.specs], bool)[self.spec_id] if self.n_hex else np.zeros(0, bool)

    @property
    def has_viscous(self) -> bool:
        return bool(np.any(self.viscous))

    @cached_property
    def vector(self) -> np.ndarray:
        """(n_hex,) bool: the elements the vector kernel runs (ldem.kernels.onepoint): the
        one-point formulation, and the incompatible-mode element on types whose vector data
        are filled (parallelepipeds: K = K1 + G^T Kq G exactly; see :func:`hex_types`)."""
        if not self.n_hex:
            return np.zeros(0, bool)
        incompatible = np.array([s.formulation == "incompatible_modes" for s in self.specs], bool)[self.spec_id]
        return self.one_point | (incompatible & (self.point.affine[self.type_id] != 0))

    @cached_property
    def matrix_group(self) -> ElementGroup:
        """The elements of the 24 x 24 matrix kernel (incompatible_modes on distorted elements,
        selective_reduced)."""
        return self._group(~self.vector)

    @cached_property
    def vector_group(self) -> ElementGroup:
        """The elements of the vector kernel (:attr:`vector`)."""
        return self._group(self.vector)

    @cached_property
    def point_group(self) -> ElementGroup:
        """The elements of the one-point formulation (their own hourglass energy is reported)."""
        return self._group(self.one_point)

    @cached_property
    def modes_group(self) -> ElementGroup:
        """The incompatible-mode elements that the vector kernel runs."""
        return self._group(self.vector & ~self.one_point)

    def _group(self, mask) -> ElementGroup:
        if mask.all():
            return ElementGroup(np.arange(self.n_hex), self.nodes, self.type_id)
        ids = np.flatnonzero(mask)
        return ElementGroup(ids, np.ascontiguousarray(self.nodes[ids]), np.ascontiguousarray(self.type_id[ids]))

    def damping_matrices(self) -> np.ndarray:
        """C (n_types, 24, 24) [N s/m] of the viscous hourglass control (zero for other types):
        f = C v, C = a_h sum_alpha gamma_alpha gamma_alpha^T (x) I3."""
        p = self.point
        return p.cq[:, None, None] * hg.mode_matrix(p.gamma)

    @staticmethod
    def empty() -> "HexSet":
        return HexSet(np.zeros((0, 8), np.int64), np.zeros(0, np.int32), np.zeros(0, np.int32),
                      np.zeros((0, 24, 24)), np.zeros((0, 24, 24)), np.zeros((0, 8, 3)))


def hex_set(X, nodes, material_id, materials, spec_id=None, specs=(ElementSpec(),)) -> HexSet:
    """The HexSet of elements ``nodes`` (n_hex, 8) at model positions X (n_nodes, 3) [m], with
    ``material_id`` (n_hex,) indexing ``materials`` and ``spec_id`` (n_hex,) indexing
    ``specs`` (default: all the incompatible-mode element)."""
    E, nu, rho = (np.array([getattr(m, k) for m in materials])[material_id] for k in ("E", "nu", "rho"))
    spec_id = np.zeros(len(nodes), np.int32) if spec_id is None else np.asarray(spec_id, np.int32)
    type_id, K, K1, dNdX, point = hex_types(X, nodes, E, nu, rho, spec_id, specs)
    return HexSet(nodes=np.asarray(nodes, np.int64), material_id=np.asarray(material_id, np.int32),
                  type_id=type_id, K=K, K1=K1, dNdX=dNdX, spec_id=spec_id, specs=tuple(specs), point=point)


def strain_operator(d) -> np.ndarray:
    """Strain operator (..., 6, 3 n) from gradients d (..., n, 3) of n scalar fields."""
    n = d.shape[-2]
    B = np.zeros(d.shape[:-2] + (6, 3 * n))
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    B[..., 0, 0::3], B[..., 1, 1::3], B[..., 2, 2::3] = dx, dy, dz
    B[..., 3, 1::3], B[..., 3, 2::3] = dz, dy
    B[..., 4, 0::3], B[..., 4, 2::3] = dz, dx
    B[..., 5, 0::3], B[..., 5, 1::3] = dy, dx
    return B


def gauss_gradients(X):
    """(B (n, 8, 6, 24) strain operators, det J (n, 8)) at the 2 x 2 x 2 Gauss points of
    elements X (n, 8, 3) [m]."""
    J = _jacobians(X, _GAUSS)
    B = strain_operator(np.einsum("gaj,egjk->egak", _shape_derivatives(_GAUSS), np.linalg.inv(J)))
    return B, np.linalg.det(J)


def hex_stiffness_batch(X, E, nu, taylor: bool = True):
    """Condensed stiffness K and its one-point part K_1 of elements X (n, 8, 3) [m].

    E (n,) [Pa], nu (n,). Returns K, K1 (n, 24, 24) [N/m], dofs ordered (node, component).
    ``taylor=False`` gives Wilson's original element (fails the patch test when distorted).
    """
    X = np.asarray(X, dtype=np.float64)
    E, nu = (np.broadcast_to(np.asarray(v, dtype=np.float64), X.shape[:1]) for v in (E, nu))
    K, K1 = np.empty((X.shape[0], 24, 24)), np.empty((X.shape[0], 24, 24))
    for i in range(0, X.shape[0], 256):                              # blocks stay in cache
        K[i:i + 256], K1[i:i + 256] = _stiffness_block(X[i:i + 256], E[i:i + 256], nu[i:i + 256], taylor)
    return K, K1


def _stiffness_block(X, E, nu, taylor):
    C = elasticity_matrix(E, nu)[:, None]                            # (n, 1, 6, 6)
    J = _jacobians(X, _GAUSS)                                        # (n, 8, 3, 3)
    det = np.linalg.det(J)
    B = strain_operator(np.einsum("gaj,egjk->egak", _shape_derivatives(_GAUSS), np.linalg.inv(J)))
    J0 = np.einsum("eai,aj->eij", X, _shape_derivatives(np.zeros((1, 3)))[0])
    dP = np.zeros((8, 3, 3))                                         # dP_m/dxi_j at Gauss points
    for m in range(3):
        dP[:, m, m] = -2.0 * _GAUSS[:, m]
    if taylor:
        scale = (np.linalg.det(J0)[:, None] / det)[:, :, None, None]
        G = strain_operator(np.einsum("gmj,ejk->egmk", dP, np.linalg.inv(J0)) * scale)
    else:
        G = strain_operator(np.einsum("gmj,egjk->egmk", dP, np.linalg.inv(J)))
    n, w = X.shape[0], det[:, :, None, None]
    # sum over Gauss points and strain components as one (.., 48) contraction per element
    CB, CG = (C @ B).reshape(n, 48, 24), (C @ G).reshape(n, 48, 9)
    BwT, GwT = np.swapaxes((B * w).reshape(n, 48, 24), 1, 2), np.swapaxes((G * w).reshape(n, 48, 9), 1, 2)
    Kcc, Kic, Kii = BwT @ CB, GwT @ CB, GwT @ CG
    K = Kcc - np.swapaxes(Kic, 1, 2) @ np.linalg.solve(Kii, Kic)
    V = det.sum(axis=1)
    Bbar = np.sum(B * w, axis=1) / V[:, None, None]
    K1 = V[:, None, None] * (np.swapaxes(Bbar, 1, 2) @ C[:, 0] @ Bbar)
    return 0.5 * (K + np.swapaxes(K, 1, 2)), 0.5 * (K1 + np.swapaxes(K1, 1, 2))


def hex_stiffness(X_e, E: float, nu: float):
    """(K, K1), each (24, 24) [N/m], of one incompatible-mode element with nodes X_e (8, 3) [m]."""
    K, K1 = hex_stiffness_batch(np.asarray(X_e, dtype=np.float64)[None], [E], [nu])
    return K[0], K1[0]


def one_point_stiffness(b, V, E, nu) -> np.ndarray:
    """K_1 = V B(b)^T C B(b) (n, 24, 24) [N/m] of gradients b (n, 8, 3) [1/m], volumes V (n,) [m^3]."""
    B = strain_operator(b)
    K1 = V[:, None, None] * (np.swapaxes(B, 1, 2) @ elasticity_matrix(E, nu) @ B)
    return 0.5 * (K1 + np.swapaxes(K1, 1, 2))


def selective_reduced_stiffness(X, E, nu):
    """(K, K1) (n, 24, 24) [N/m] of LS-DYNA's ELFORM 2 for elements X (n, 8, 3) [m]::

        K = sum_g B_g^T C_dev B_g det J_g + k V (m^T B(b))^T (m^T B(b)),   C_dev = C - k m m^T

    k = lambda + 2 mu / 3, m = (1, 1, 1, 0, 0, 0), b the mean gradients (Hughes' mean-dilatation
    B-bar in linear elasticity); K1 with the mean gradients."""
    E, nu = np.asarray(E, float), np.asarray(nu, float)
    lam, mu = hg.lame(E, nu)
    k = lam + 2.0 * mu / 3.0
    m = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    C_dev = elasticity_matrix(E, nu) - k[:, None, None] * np.outer(m, m)
    B, det = gauss_gradients(X)
    K = np.einsum("egsi,est,egtj,eg->eij", B, C_dev, B, det)
    b, V = hg.mean_gradients(X)
    bv = m @ strain_operator(b)                                       # (n, 24): V dV/du / V
    K = K + (k * V)[:, None, None] * bv[:, :, None] * bv[:, None, :]
    return 0.5 * (K + np.swapaxes(K, 1, 2)), one_point_stiffness(b, V, E, nu)


def _spec_data(X, E, nu, rho, spec: ElementSpec):
    """(K, K1, OnePointData) of n elements X (n, 8, 3) of one formulation."""
    n = X.shape[0]
    if spec.formulation == "incompatible_modes":
        K, K1 = hex_stiffness_batch(X, E, nu)
        return K, K1, modes_point_data(X, K, K1, E, nu)
    if spec.formulation == "selective_reduced":
        K, K1 = selective_reduced_stiffness(X, E, nu)
        return K, K1, OnePointData.zeros(n)
    d = hg.one_point_data(X, E, nu, rho, spec.hourglass_type, spec.hourglass_coefficient)
    K1 = one_point_stiffness(d["b"], d["volume"], E, nu)
    K = K1 + hg.generalized_to_nodal(d["gamma"], d["Kq"])
    lam, mu = hg.lame(E, nu)
    point = OnePointData(moduli=np.column_stack([lam, mu]), **{k: d[k] for k in OnePointData.FIELDS if k != "moduli"})
    return 0.5 * (K + np.swapaxes(K, 1, 2)), K1, point


def modes_point_data(X, K, K1, E, nu) -> OnePointData:
    """The vector-kernel data of incompatible-mode elements X (n, 8, 3) [m] with stiffness K
    and its one-point part K1 (n, 24, 24) [N/m]: their own K, to round-off, on parallelepipeds.

    K - K1 vanishes on the linear fields (the element passes the patch test), which are the
    null space of G = gamma (x) I3 (the Flanagan-Belytschko hourglass vectors of the mean
    gradients), so K = K1 + G^T Kq G exactly with Kq = (G G^T)^-1 G (K - K1) G^T (G G^T)^-1
    (12 x 12, the 24 entries of BLOCKS on a box aligned with the axes). The vector kernel takes
    the rotation from the same gradients as the matrix kernel (mean = centre gradients on a
    parallelepiped), so it gives today's forces to round-off. Only the affine types
    (parallelepipeds: ldem.model.hourglass.walsh_form) get data; on the others the rotation
    would differ (mean against centre gradients) and the matrix kernel runs them."""
    n = X.shape[0]
    b, V = hg.mean_gradients(X)
    beta, affine, b, gamma = hg.walsh_form(b, hg.hourglass_vectors(X, b))
    G = np.einsum("nxa,ij->nxiaj", gamma, np.eye(3)).reshape(n, 12, 24)
    P = np.linalg.solve(G @ np.swapaxes(G, 1, 2), G)                 # (G G^T)^-1 G
    Kq, kind = hg.block_form(P @ (K - K1) @ np.swapaxes(P, 1, 2))
    Kq = 0.5 * (Kq + np.swapaxes(Kq, 1, 2))
    lam, mu = hg.lame(E, nu)
    point = OnePointData(b=b, volume=V, gamma=gamma, beta=beta, affine=affine, Kq=Kq, cq=np.zeros(n),
                         moduli=np.column_stack([lam, mu]), hg_kind=kind)
    keep = affine.astype(bool)
    zero = OnePointData.zeros(n)
    return OnePointData(**{k: np.where(keep.reshape((n,) + (1,) * (getattr(point, k).ndim - 1)),
                                       getattr(point, k), getattr(zero, k)).astype(getattr(zero, k).dtype)
                           for k in OnePointData.FIELDS})


#: Digits below the decade of the smallest element to which two elements' shapes must agree to
#: share a type: 4, a shape tolerance of 1e-4 of that decade (0.1 um for millimetre elements),
#: so the shared stiffness is that of each element to order 1e-4. Perfect meshes group as with
#: any finer tolerance (their equal elements agree to round-off); an imperfect mesh (a buckling
#: mode of 0.1 skin thicknesses) would otherwise make nearly every element its own type, at
#: four times the cost of the matrix kernel (docs/performance.md).
TYPE_DECIMALS = 4


def hex_types(X, hexes, E_of_hex, nu_of_hex, rho_of_hex, spec_of_hex, specs, decimals: int = TYPE_DECIMALS):
    """Group elements of equal shape, material and formulation; element data once per group.

    Two elements share a type when their node positions relative to node 0 agree after
    rounding to ``decimals`` digits below the decade of the smallest element (one rounding
    grid for the whole mesh, so equal elements of sizes either side of a power of ten still
    match; :data:`TYPE_DECIMALS`), E, nu and the ElementSpec (``specs[spec_of_hex]``) are equal, and, for viscous
    hourglass control (the only data that depend on it), rho. Returns type_id (n_hex,) int32,
    K, K1 (n_types, 24, 24) [N/m], the centre gradients dNdX (n_types, 8, 3) [1/m] and the
    OnePointData, all from the first element of each type.
    """
    Xe = np.asarray(X, dtype=np.float64)[np.asarray(hexes)]
    n = Xe.shape[0]
    E, nu, rho = (np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)) for v in (E_of_hex, nu_of_hex, rho_of_hex))
    if n == 0:
        return (np.zeros(0, np.int32), np.zeros((0, 24, 24)), np.zeros((0, 24, 24)), np.zeros((0, 8, 3)),
                OnePointData.zeros(0))
    unique = list(dict.fromkeys(specs))                               # equal specs, one index
    sid = np.array([unique.index(s) for s in specs], np.int64)[np.broadcast_to(np.asarray(spec_of_hex), (n,))]
    viscous = np.array([s.viscous for s in unique])[sid]
    rel = (Xe - Xe[:, :1]).reshape(n, 24)
    size = np.abs(rel).max(axis=1)
    quantum = 10.0 ** (math.floor(math.log10(size.min())) - decimals)
    if size.max() / quantum > 2.0 ** 62:
        raise InputError([f"element_types: element sizes from {size.min():g} m to {size.max():g} m "
                          f"with decimals = {decimals}: too many digits for int64 keys; lower decimals"])
    rho_key = np.ascontiguousarray(np.where(viscous, rho, 0.0))
    key = np.column_stack((np.rint(rel / quantum).astype(np.int64),
                           np.ascontiguousarray(E).view(np.int64), np.ascontiguousarray(nu).view(np.int64),
                           rho_key.view(np.int64), sid))
    _, first, type_id = np.unique(key, axis=0, return_index=True, return_inverse=True)
    n_types = len(first)
    K, K1 = np.zeros((n_types, 24, 24)), np.zeros((n_types, 24, 24))
    point = OnePointData.zeros(n_types)
    for s in np.unique(sid[first]):
        t = np.flatnonzero(sid[first] == s)
        f = first[t]
        K[t], K1[t], data = _spec_data(Xe[f], E[f], nu[f], rho[f], unique[s])
        for name in OnePointData.FIELDS:
            getattr(point, name)[t] = getattr(data, name)
    return type_id.reshape(-1).astype(np.int32), K, K1, _centre_gradients_batch(Xe[first]), point


def element_types(X, hexes, E_of_hex, nu_of_hex, decimals: int = TYPE_DECIMALS):
    """(type_id, K, K1, dNdX) of :func:`hex_types` for incompatible-mode elements (no rho)."""
    type_id, K, K1, dNdX, _ = hex_types(X, hexes, E_of_hex, nu_of_hex, 0.0, 0, (ElementSpec(),), decimals)
    return type_id, K, K1, dNdX


def element_matrices(X_e, E: float, nu: float, rho: float, spec: ElementSpec = ElementSpec()):
    """(K, K1, C), each (24, 24), of one element with nodes X_e (8, 3) [m]: stiffness and its
    one-point part [N/m], viscous hourglass damping [N s/m]; E [Pa], rho [kg/m^3]."""
    _, K, K1, _, p = hex_types(np.asarray(X_e, float), np.arange(8)[None], E, nu, rho, 0, (spec,))
    return K[0], K1[0], p.cq[0] * hg.mode_matrix(p.gamma[0])
