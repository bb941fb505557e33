"""Unit tests of the hexahedron formulations (ldem.model.formulation, ldem.model.hourglass,
ldem.model.elements, ldem.kernels.onepoint; docs/elements.md).

Expected values come from outside the code under test: linear fields (patch tests), the exact
3-D pure-bending field (Timoshenko & Goodier), closed forms derived from the formulas of
Flanagan & Belytschko (1981), Belytschko & Bindeman (1993) and the LS-DYNA manuals, rigid
motions, and plain NumPy references (parity). Tolerances are stated per test; 1e-12 relative
is round-off of a few hundred operations, 1e-10 leaves room for the polar factor (5e-14) on
strained, rotated elements.
"""

import numba as nb
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ldem.dynamics.state import State, elastic_energies
from ldem.dynamics.step import Workspace, internal_forces
from ldem.errors import InputError
from ldem.kernels import hex8, onepoint, reference
from ldem.model import ElementSpec, Material, Parts, assemble
from ldem.model.elements import element_matrices, element_types, hex_set, hex_stiffness_batch
from ldem.model.hourglass import HOURGLASS_BASE, centre_gradients, lame, mean_gradients
from ldem.model.mesh import NODE_SIGNS, HexMesh, merge_meshes, structured_hex_mesh
from tests.support import kernels

E, NU, RHO = 7.0e9, 0.33, 1800.0
SPECS = {"IM": ElementSpec(), "SR": ElementSpec("selective_reduced"),
         **{f"t{t}": ElementSpec("one_point", t) for t in range(1, 7)}}
#: Formulations whose one-point part uses the mean gradient and exact volume.
MEAN = {"IM", "SR", "t3", "t5", "t6"}
A_LIN = np.array([[1.0, 0.3, -0.2], [0.1, -0.5, 0.4], [0.25, 0.15, 0.7]]) * 1e-3


def box(lx, ly, lz):
    return (NODE_SIGNS + 1.0) / 2.0 * np.array([lx, ly, lz])


def distorted(seed=1, amp=0.2):
    return box(1.0, 1.0, 1.0) + np.random.default_rng(seed).uniform(-amp, amp, (8, 3))


SHAPES = {"cube": box(1.0, 1.0, 1.0), "box": box(2.0, 1.0, 0.5), "distorted": distorted()}


def matrices(X, spec, nu=NU, E=E):
    return element_matrices(X, E, nu, RHO, spec)


def linear(X, A=A_LIN, c=(1e-4, -2e-4, 3e-4)):
    return (X @ A.T + np.asarray(c)).ravel()


def bending_field(X, fibre, grad, nu, k=1e-3):
    """Exact 3-D pure bending (Timoshenko & Goodier): fibres along ``fibre``, strain varying
    along ``grad``; u_f = k x_f x_g, u_w = -nu k x_w x_g, u_g = -k (x_f^2 + nu (x_g^2 - x_w^2)) / 2."""
    w = 3 - fibre - grad
    x = X - X.mean(axis=0)
    u = np.zeros_like(x)
    u[:, fibre] = k * x[:, fibre] * x[:, grad]
    u[:, w] = -nu * k * x[:, w] * x[:, grad]
    u[:, grad] = -k * (x[:, fibre] ** 2 + nu * (x[:, grad] ** 2 - x[:, w] ** 2)) / 2
    return u.ravel()


def mode_basis():
    """Rows (12, 24): Gamma_alpha (x) e_i, order 3 alpha + i (the hourglass modes of a box)."""
    return np.array([np.kron(HOURGLASS_BASE[a], np.eye(3)[i]) for a in range(4) for i in range(3)])


# --- the description --------------------------------------------------------------------

def test_spec_validation_names_the_key():
    with pytest.raises(InputError, match=r"element.hourglass_type = 7: must be an integer 1-6"):
        ElementSpec("one_point", 7)
    with pytest.raises(InputError, match=r"hourglass_coefficient = 0.0: must be > 0"):
        ElementSpec("one_point", 6, 0.0)
    with pytest.raises(InputError) as err:
        ElementSpec("incompatible_modes", 6, 1.0)
    assert len(err.value.problems) == 2 and all("only with formulation = 'one_point'" in p for p in err.value.problems)
    assert ElementSpec("one_point", 6).label == "one_point IHQ 6 QM 0.1" and ElementSpec("one_point", 2).viscous


def test_mesh_carries_specs_through_merge_and_with_specs():
    lines = np.linspace(0.0, 2e-3, 3)
    a = structured_hex_mesh(lines, lines, lines[:2], np.zeros((2, 2, 1), int), ("m", "n"), SPECS["t6"])
    b = structured_hex_mesh(lines + 2e-3, lines, lines[:2], np.ones((2, 2, 1), int), ("m", "n"))
    m = merge_meshes([a, b], 1e-9)
    assert [m.specs[i] for i in m.spec_id] == [SPECS["t6"]] * 4 + [ElementSpec()] * 4
    m2 = m.with_specs({"n": SPECS["SR"]})
    assert [m2.specs[i] for i in m2.spec_id] == [SPECS["t6"]] * 4 + [SPECS["SR"]] * 4
    with pytest.raises(InputError, match="spec_id of hexes"):
        HexMesh(m.X, m.hexes, m.material_id, m.material_names, np.full(8, 5), m.specs)


def test_types_are_keyed_by_spec_and_rho_only_where_it_matters():
    """Same shape, E, nu: one incompatible-mode type for two densities, two viscous types; a
    different spec is a different type. Default element data are bitwise those of the element."""
    lines = np.linspace(0.0, 2e-3, 3)
    mesh = structured_hex_mesh(lines, lines[:2], lines[:2], np.array([[[0]], [[1]]]), ("a", "b"))
    mats = (Material("a", E=E, nu=NU, rho=1000.0), Material("b", E=E, nu=NU, rho=2000.0))
    ids = np.zeros(2, np.int32)
    assert hex_set(mesh.X, mesh.hexes, mesh.material_id, mats).K.shape[0] == 1
    assert hex_set(mesh.X, mesh.hexes, mesh.material_id, mats, ids, (SPECS["t2"],)).K.shape[0] == 2
    assert hex_set(mesh.X, mesh.hexes, mesh.material_id, mats, np.array([0, 1]), (SPECS["t6"], SPECS["t5"])).K.shape[0] == 2
    tid, K, K1, _ = element_types(mesh.X, mesh.hexes, E, NU)
    K0, K10 = hex_stiffness_batch(mesh.X[mesh.hexes[:1]], [E], [NU])
    assert np.array_equal(K, K0) and np.array_equal(K1, K10)


# --- patch tests ----------------------------------------------------------------------------

@pytest.mark.parametrize("name", SPECS)
@pytest.mark.parametrize("shape", SHAPES)
def test_linear_field_single_element(name, shape):
    """A linear field: f = V B(b)^T sigma, the one-point force of the exact stress, and no
    hourglass force (1e-12 rel.). Source: b . x_j = delta_ij and gamma . x_j = 0 (Flanagan &
    Belytschko 1981); b the mean gradient for IM, S/R, types 3, 5, 6, the centre one else."""
    X = SHAPES[shape]
    K, K1, _ = matrices(X, SPECS[name])
    b, V = (mean_gradients if name in MEAN else centre_gradients)(X[None])
    eps = np.array([A_LIN[0, 0], A_LIN[1, 1], A_LIN[2, 2], A_LIN[1, 2] + A_LIN[2, 1],
                    A_LIN[0, 2] + A_LIN[2, 0], A_LIN[0, 1] + A_LIN[1, 0]])
    lam, mu = lame(E, NU)
    sigma = lam * eps[:3].sum() * np.eye(3) + mu * np.array([[2 * eps[0], eps[5], eps[4]],
                                                             [eps[5], 2 * eps[1], eps[3]],
                                                             [eps[4], eps[3], 2 * eps[2]]])
    f_ref = (V[0] * b[0] @ sigma).ravel()
    u = linear(X)
    assert np.abs(K @ u - f_ref).max() <= 1e-12 * np.abs(f_ref).max()
    assert np.abs((K - K1) @ u).max() <= 1e-12 * np.abs(f_ref).max()


def patch_3x3x3():
    """3 x 3 x 3 unit cubes, the 8 interior nodes moved by up to 0.2 (seed 0)."""
    lines = np.linspace(0.0, 3.0, 4)
    mesh = structured_hex_mesh(lines, lines, lines, np.zeros((3, 3, 3), int), ("m",))
    inner = np.all((mesh.X > 1e-9) & (mesh.X < 3.0 - 1e-9), axis=1)
    X = mesh.X.copy()
    X[inner] += np.random.default_rng(0).uniform(-0.2, 0.2, (inner.sum(), 3))
    return HexMesh(X, mesh.hexes, mesh.material_id, mesh.material_names), inner


#: Schwer, Key, Puik & Bindeman, "An assessment of the LS-DYNA hourglass formulations via the
#: 3D patch test", 5th European LS-DYNA Users Conference (2005): "three of the six hourglass
#: formulations fail this patch test, including the popular default LS-DYNA viscous form".
#: Which three is ldem's reading (the centre-gradient forms 1, 2, 4; docs/elements.md).
PATCH_FAIL = {"t1", "t2", "t4"}


@pytest.mark.parametrize("name", SPECS)
def test_patch_3x3x3_distorted(name):
    """Interior residual of the assembled K (model path) on a linear field: <= 1e-12 of the
    largest nodal force for the passing formulations, > 1e-4 for the failing ones (measured
    3.6e-3; docs/validation.md)."""
    mesh, inner = patch_3x3x3()
    model = assemble(Parts((Material("m", E=E, nu=NU, rho=RHO),), None, mesh.with_specs({"m": SPECS[name]})))
    from ldem.dynamics.statics import stiffness_matrix
    f = (stiffness_matrix(model) @ linear(model.X)).reshape(-1, 3)
    r = np.abs(f[inner]).max() / np.abs(f).max()
    assert (r > 1e-4) if name in PATCH_FAIL else (r <= 1e-12)


# MacNeal & Harder's 3-D patch, as in Schwer et al. (2005), Table 2 (see tests/unit/test_hex8.py).
MH_INNER = np.array([[0.249, 0.342, 0.192], [0.826, 0.288, 0.288], [0.850, 0.649, 0.263],
                     [0.273, 0.750, 0.230], [0.320, 0.186, 0.643], [0.677, 0.305, 0.683],
                     [0.788, 0.693, 0.644], [0.165, 0.745, 0.702]])
MH_HEXES = np.array([[0, 1, 2, 3, 4, 5, 6, 7], [8, 9, 10, 11, 0, 1, 2, 3], [4, 5, 6, 7, 12, 13, 14, 15],
                     [8, 9, 1, 0, 12, 13, 5, 4], [3, 2, 10, 11, 7, 6, 14, 15],
                     [8, 0, 3, 11, 12, 4, 7, 15], [1, 9, 10, 2, 5, 13, 14, 6]])


@pytest.mark.parametrize("name", SPECS)
def test_macneal_harder_patch(name):
    """Schwer et al.'s own patch (7 irregular elements in a unit cube), the exact field
    1e-3 (2x + y + z, x + 2y + z, x + y + 2z) / 2 on every node: residual at the 8 interior
    nodes <= 1e-12 of the largest nodal force for the passing formulations, > 1e-4 for types
    1, 2, 4 (a residual, not a solve: the viscous forms are statically singular)."""
    from ldem.dynamics.statics import stiffness_matrix
    X = np.vstack([MH_INNER, (NODE_SIGNS + 1) / 2])
    mesh = HexMesh(X, MH_HEXES, np.zeros(7, np.int32), ("m",), specs=(SPECS[name],))
    model = assemble(Parts((Material("m", E=1e6, nu=0.25, rho=RHO),), None, mesh))
    A = 0.5e-3 * np.array([[2.0, 1.0, 1.0], [1.0, 2.0, 1.0], [1.0, 1.0, 2.0]])
    f = (stiffness_matrix(model) @ (model.X @ A.T).ravel()).reshape(-1, 3)
    r = np.abs(f[:8]).max() / np.abs(f).max()          # nodes 0-7 are the interior ones (ids kept)
    assert (r > 1e-4) if name in PATCH_FAIL else (r <= 1e-12)


# --- zero-energy modes ------------------------------------------------------------------------

@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("name", SPECS)
def test_zero_energy_modes(name, shape):
    """Without static hourglass control (viscous types) the one-point element has exactly 18
    zero eigenvalues: 6 rigid + 12 hourglass modes; every stiffness form has the 6 rigid ones
    only and is positive semi-definite (1e-12 of the largest eigenvalue)."""
    K, _, _ = matrices(SHAPES[shape], SPECS[name])
    w = np.linalg.eigvalsh(K)
    n_zero = np.sum(w < 1e-12 * w[-1])
    assert w[0] > -1e-12 * w[-1]
    assert n_zero == (18 if SPECS[name].viscous else 6)


# --- Flanagan-Belytschko stiffness (4, 5) ---------------------------------------------------

@pytest.mark.parametrize("qm", [0.05, 0.1, 1.0])
def test_fb_stiffness_closed_form_on_a_cube(qm):
    """Unit cube: K - K1 = k sum Gamma Gamma^T (x) I3 with k = QM (lambda + 2 mu) V (b . b) / 8
    = 3 QM (lambda + 2 mu) / 16 (b_a = signs / 4 on a unit cube; ldem's reading of the FB form,
    docs/elements.md); types 4 and 5 agree (1e-12)."""
    lam, mu = lame(E, NU)
    ref = 3.0 * qm * (lam + 2 * mu) / 16.0 * np.kron(HOURGLASS_BASE.T @ HOURGLASS_BASE, np.eye(3))
    for t in (4, 5):
        K, K1, _ = matrices(SHAPES["cube"], ElementSpec("one_point", t, qm))
        assert np.abs(K - K1 - ref).max() <= 1e-12 * np.abs(ref).max()


def test_fb_types_4_and_5_differ_only_on_distorted_elements():
    """Type 4 (centre gradient, V0 = 8 det J0) and 5 (mean gradient, exact V): equal on boxes
    (1e-12), different (> 1e-3) on a distorted element."""
    for shape, X in SHAPES.items():
        K4, K5 = matrices(X, SPECS["t4"])[0], matrices(X, SPECS["t5"])[0]
        d = np.abs(K4 - K5).max() / np.abs(K5).max()
        assert (d > 1e-3) if shape == "distorted" else (d <= 1e-12)


# --- Belytschko-Bindeman (6) ------------------------------------------------------------------

@pytest.mark.parametrize("fibre,grad", [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)])
@pytest.mark.parametrize("nu", [0.0, 0.25, 0.33, 0.45])
def test_type6_qm1_equals_incompatible_modes_in_pure_bending(fibre, grad, nu):
    """2 x 1 x 0.5 box in exact pure bending: energy of type 6 with QM = 1 = that of the
    incompatible-mode element = E k^2 I l / 2, forces equal (1e-10 rel.). Source: LS-DYNA
    keyword manual, *HOURGLASS: 'QM=1.0 gives an accurate coarse mesh bending stiffness'."""
    X = SHAPES["box"]
    u = bending_field(X, fibre, grad, nu)
    K6 = matrices(X, ElementSpec("one_point", 6, 1.0), nu)[0]
    Kim = matrices(X, ElementSpec(), nu)[0]
    L = np.ptp(X, axis=0)
    exact = 0.5 * E * 1e-6 * L[3 - fibre - grad] * L[grad] ** 3 / 12 * L[fibre]
    assert 0.5 * u @ K6 @ u == pytest.approx(exact, rel=1e-10)
    assert 0.5 * u @ Kim @ u == pytest.approx(exact, rel=1e-10)
    assert np.abs((K6 - Kim) @ u).max() <= 1e-10 * np.abs(Kim @ u).max()


def bb_box_closed_form(a, b, c, E, nu):
    """Kq (12, 12) of type 6 at QM = 1 on q = gamma / 8 . u for a box with half-lengths a, b, c
    (V = 8abc), derived by hand from the ASQBI assumed strain (docs/elements.md):
      bending pairs, plane stress across their gradient direction: (V/3) E/(1-nu^2)
        [[1/s1^2, nu/(s1 s2)], [., 1/s2^2]], s the half-length along the displaced component;
      warping (x h1), (y h2), (z h3): (V/3) mu [(q_x1/b + q_y2/a)^2 + (q_x1/c + q_z3/a)^2
        + (q_y2/c + q_z3/b)^2] as 1/2 q^T Kq q;
      twist (i h4): (V/9) E / a_i^2, uncoupled."""
    V = 8 * a * b * c
    _, mu = lame(E, nu)
    half = (a, b, c)
    K = np.zeros((12, 12))
    for (m1, m2) in [((2, 1), (1, 2)), ((2, 0), (0, 2)), ((1, 0), (0, 1))]:
        s1, s2 = half[m1[1]], half[m2[1]]
        k = V / 3 * E / (1 - nu ** 2)
        i1, i2 = 3 * m1[0] + m1[1], 3 * m2[0] + m2[1]
        K[i1, i1] += k / s1 ** 2
        K[i2, i2] += k / s2 ** 2
        K[i1, i2] = K[i2, i1] = k * nu / (s1 * s2)
    for p, r, sp, sr in [(0, 4, b, a), (0, 8, c, a), (4, 8, c, b)]:
        v = np.zeros(12)
        v[p], v[r] = 1 / sp, 1 / sr
        K += V / 3 * mu * np.outer(v, v)
    for i in range(3):
        K[9 + i, 9 + i] = V / 9 * E / half[i] ** 2
    return K


@pytest.mark.parametrize("dims", [(1.0, 1.0, 1.0), (2.0, 1.0, 0.5), (10.0, 1.0, 0.1)])
@pytest.mark.parametrize("nu", [0.0, 0.3, 0.49])
def test_type6_closed_form_on_boxes(dims, nu):
    """The stored Kq (unnormalised gamma, so 1/64 of the gamma/8 form) equals the hand-derived
    closed form times QM (1e-12 rel.), and the nodal K - K1 is G^T Kq G (1e-12)."""
    X = box(*dims)
    qm = 0.3
    h = hex_set(X, np.arange(8)[None], np.zeros(1, np.int32), (Material("m", E=E, nu=nu, rho=RHO),),
                np.zeros(1, np.int32), (ElementSpec("one_point", 6, qm),))
    ref = qm * bb_box_closed_form(*(np.array(dims) / 2), E, nu) / 64.0
    assert np.abs(h.point.Kq[0] - ref).max() <= 1e-12 * np.abs(ref).max()
    M = mode_basis()
    assert np.abs(M @ (h.K[0] - h.K1[0]) @ M.T - 64.0 * ref).max() <= 1e-12 * np.abs(64.0 * ref).max()


def test_type6_linear_in_qm_and_objective():
    """K(QM) - K1 = QM (K(1) - K1) (1e-12); a rotated element has the rotated K (1e-12)."""
    Q = Rotation.from_rotvec([0.3, 0.8, -0.5]).as_matrix()
    T = np.kron(np.eye(8), Q)
    for X in SHAPES.values():
        K1v, K1 = matrices(X, ElementSpec("one_point", 6, 1.0))[:2]
        for qm in (0.001, 0.1, 2.0):
            Kq = matrices(X, ElementSpec("one_point", 6, qm))[0]
            assert np.abs(Kq - K1 - qm * (K1v - K1)).max() <= 1e-12 * np.abs(K1v - K1).max()
        Kr = matrices(X @ Q.T, ElementSpec("one_point", 6, 1.0))[0]
        assert np.abs(T @ K1v @ T.T - Kr).max() <= 1e-12 * np.abs(K1v).max()


def test_type6_does_not_lock_when_incompressible():
    """nu 0.3 -> 0.49999 at fixed E: the stiffest hourglass mode of type 6 grows < 1.5 x
    (keyword manual: QM = 1 'does not lock in the incompressible limit'), that of the
    incompatible-mode element (its twist modes carry lambda) > 1000 x."""
    X, M = SHAPES["box"], mode_basis()

    def top(spec, nu):
        K, K1, _ = matrices(X, spec, nu)
        return np.linalg.eigvalsh(M @ (K - K1) @ M.T).max()
    six = ElementSpec("one_point", 6, 1.0)
    assert top(six, 0.49999) / top(six, 0.3) < 1.5
    assert top(ElementSpec(), 0.49999) / top(ElementSpec(), 0.3) > 1000


# --- viscous forms (1, 2, 3) -----------------------------------------------------------------

@pytest.mark.parametrize("t", [1, 2, 3])
def test_viscous_forms_have_no_static_stiffness_and_the_manuals_coefficient(t):
    """K = K1 (no hourglass stiffness); on a 1 cm cube C (Gamma_alpha (x) e_i) = 8 a_h
    (Gamma_alpha (x) e_i) with a_h = QM rho c V^(2/3) / 4, c = sqrt((lambda + 2 mu) / rho)
    (LS-DYNA theory manual, hourglass control; OpenRadioss shvis3.F has the same h/4 rho c
    V^(2/3)), so f is linear in the hourglass velocity (1e-12); C has rank 12."""
    X = 0.01 * SHAPES["cube"]
    lam, mu = lame(E, NU)
    for qm in (0.05, 0.1):
        K, K1, C = matrices(X, ElementSpec("one_point", t, qm))
        assert np.array_equal(K, K1)
        a_h = qm * RHO * np.sqrt((lam + 2 * mu) / RHO) * (1e-6) ** (2 / 3) / 4
        for v in mode_basis():
            assert np.abs(C @ (2.5 * v) - 2.5 * 8 * a_h * v).max() <= 1e-12 * 20 * a_h
        w = np.linalg.eigvalsh(C)
        assert np.sum(w > 1e-12 * w[-1]) == 12


def test_viscous_forces_on_linear_velocity_fields():
    """Distorted element, linear velocity: types 2, 3 no force (1e-12 of a_h |v|); type 1
    (base vectors, not orthogonal to linear fields) > 1e-3 (Schwer et al. 2005)."""
    X = SHAPES["distorted"]
    v = linear(X)
    lam, mu = lame(E, NU)
    for t in (1, 2, 3):
        _, V = (mean_gradients if t == 3 else centre_gradients)(X[None])
        a_h = 0.1 * RHO * np.sqrt((lam + 2 * mu) / RHO) * V[0] ** (2 / 3) / 4
        ratio = np.abs(matrices(X, ElementSpec("one_point", t))[2] @ v).max() / (a_h * np.abs(v).max())
        assert (ratio > 1e-3) if t == 1 else (ratio <= 1e-12)


# --- the vector kernel ------------------------------------------------------------------------

def random_mesh(seed, amp, n=(3, 2, 2)):
    rng = np.random.default_rng(seed)
    lines = [np.cumsum(np.r_[0.0, rng.uniform(0.5e-3, 1.5e-3, k)]) for k in n]
    mesh = structured_hex_mesh(*lines, np.zeros(n, int), ("m",))
    return mesh.X + rng.uniform(-amp, amp, mesh.X.shape) * 0.5e-3, mesh.hexes, rng


def one_point_set(X, hexes, spec):
    return hex_set(X, hexes, np.zeros(len(hexes), np.int32), (Material("m", E=E, nu=NU, rho=RHO),),
                   np.zeros(len(hexes), np.int32), (spec,))


def kernel_forces(h, x, v, n_chunks=1):
    return kernels.point_forces(x, v, h.nodes, h.type_id, h.point.kernel_args(), h.has_viscous, n_chunks)


@pytest.mark.parametrize("kind", ["boxes", "rotated", "distorted"])   # affine path (box blocks of Kq
@pytest.mark.parametrize("t", range(1, 7))                             # for type 6, or full) and the general one
def test_kernel_parity(t, kind):
    """Vector kernel = NumPy reference = the 24 x 24 matrix form R K u_l + C v (hex8 kernel with
    the type's K, plus the damping matrices), on a strained (1 %), rotated, translated mesh
    with random velocities; chunked as one, two and N_CHUNKS buffers; energies 0.5 u_l.K u_l
    and 0.5 u_l.(K - K1) u_l (hex8.hex_energies too on parallelepipeds: it takes R from the
    centre gradients, which differ from the mean ones of types 3, 5, 6 on distorted elements).
    Tolerance 1e-10 of the largest force / of the energy."""
    amp = 0.2 if kind == "distorted" else 0.0
    X, hexes, rng = random_mesh(t, amp)
    if kind == "rotated":
        X = X @ Rotation.from_rotvec([0.2, 0.4, -0.3]).as_matrix().T
    h = one_point_set(X, hexes, ElementSpec("one_point", t, 0.1))
    assert bool(h.point.affine.all()) == (kind != "distorted" or t == 1)
    if t == 6:
        assert set(h.point.hg_kind) == {3 if kind == "boxes" else 2}
    Q = Rotation.from_rotvec([0.7, -1.9, 1.1]).as_matrix()
    x = (X + 1e-5 * rng.normal(size=X.shape)) @ Q.T + np.array([1e-3, 2e-3, 0.0])
    v = rng.normal(size=X.shape)
    p = h.point
    f_ref, hg_ref = reference.point_forces_ref(x, v, X, h.nodes, h.type_id, p.b, p.volume, p.gamma, p.Kq, p.cq,
                                               p.moduli)
    scale = np.abs(f_ref).max()
    for n_chunks in (1, 2, hex8.N_CHUNKS):
        f, hg = kernel_forces(h, x, v, n_chunks)
        assert np.abs(f - f_ref).max() <= 1e-10 * scale
        if h.has_viscous:
            assert np.abs(hg - hg_ref).max() <= 1e-10 * scale
    f_mat = kernels.hex_forces(x, X, h.nodes, h.type_id, h.K, p.b)
    C = h.damping_matrices()[h.type_id]
    np.add.at(f_mat, h.nodes, np.einsum("eij,ej->ei", C, v[h.nodes].reshape(-1, 24)).reshape(-1, 8, 3))
    assert np.abs(f_mat - f_ref).max() <= 1e-10 * scale
    el, hg_e = onepoint.point_energies(x, h.nodes, h.type_id, *p.energy_args())
    el_ref, hg_e_ref = reference.point_energies_ref(x, X, h.nodes, h.type_id, p.b, p.volume, p.gamma, p.Kq, p.moduli)
    el_mat, hg_mat = hex8.hex_energies(x, X, h.nodes, h.type_id, h.K, h.K1)
    for got, hg_got in [(el, hg_e)] + ([(el_mat, hg_mat)] if amp == 0.0 else []):
        assert got == pytest.approx(el_ref, rel=1e-10)
        assert abs(hg_got - hg_e_ref) <= 1e-10 * el_ref


ROTATIONS = [Rotation.from_euler("z", 90, degrees=True).as_matrix(),
             Rotation.from_rotvec(np.array([1.0, 2.0, 2.0]) / 3 * 3.1).as_matrix(),
             Rotation.from_rotvec([0.7, -1.9, 1.1]).as_matrix()]


@pytest.mark.parametrize("amp", [0.0, 0.2])
@pytest.mark.parametrize("t", [2, 4, 6])
def test_kernel_rigid_motion_and_objectivity(t, amp):
    """Rotation (90 deg, near 180 deg, arbitrary) + translation of the reference: force below
    1e-12 of a 1e-3 strain's force; of a deformed state: the rotated force (1e-10 rel.). No
    velocities (the viscous part is tested for linear velocity fields above)."""
    X, hexes, rng = random_mesh(10 + t, amp)
    h = one_point_set(X, hexes, ElementSpec("one_point", t, 0.1))
    zero = np.zeros_like(X)
    x = X + 1e-3 * X @ np.diag([1.0, -0.3, 0.2]) + 2e-7 * rng.normal(size=X.shape)
    f = kernel_forces(h, x, zero)[0]
    scale = np.abs(kernel_forces(h, X + 1e-3 * X @ np.diag([1.0, 0, 0]), zero)[0]).max()
    shift = np.array([0.3, -1.0, 2.0]) * 1e-3
    for Q in ROTATIONS:
        assert np.abs(kernel_forces(h, X @ Q.T + shift, zero)[0]).max() <= 1e-12 * scale
        assert np.abs(kernel_forces(h, x @ Q.T + shift, zero)[0] - f @ Q.T).max() <= 1e-10 * np.abs(f).max()


@pytest.mark.parametrize("t", [1, 2, 3])
def test_kernel_viscous_force_of_a_prescribed_hourglass_velocity(t):
    """One 1 cm cube at rest in its reference position, velocities v = s (Gamma_alpha (x) e_i):
    the kernel's force, less that at v = 0 (round-off of the elastic force of the reference
    positions), is 8 a_h v (the manual's coefficient, test above), all of it in the hourglass
    buffer, and linear in s (1e-12)."""
    X = 0.01 * SHAPES["cube"]
    h = one_point_set(X, np.arange(8)[None], ElementSpec("one_point", t, 0.1))
    lam, mu = lame(E, NU)
    a_h = 0.1 * RHO * np.sqrt((lam + 2 * mu) / RHO) * (1e-6) ** (2 / 3) / 4
    f0 = kernel_forces(h, X.copy(), np.zeros_like(X))[0]
    for s in (1e-3, 2.5e-3):
        for mode in mode_basis():
            v = s * mode.reshape(8, 3)
            f, hg = kernel_forces(h, X.copy(), v)
            assert np.abs(f - f0 - 8 * a_h * v).max() <= 1e-12 * 8 * a_h * s
            assert np.abs(hg - 8 * a_h * v).max() <= 1e-12 * 8 * a_h * s


def test_mixed_model_dispatch_and_energies():
    """A mesh of two halves, one_point type 6 and incompatible_modes (boxes: both on the vector
    kernel): internal_forces and elastic_energies are those of the 24 x 24 matrices, with the
    one-point elements' own hourglass energy reported apart (1e-10 rel.)."""
    lines = np.linspace(0.0, 4e-3, 5)
    mesh = structured_hex_mesh(lines, lines[:3], lines[:2], np.repeat([0, 1], 2)[:, None, None] * np.ones((4, 2, 1), int),
                               ("a", "b"))
    mats = (Material("a", E=E, nu=NU, rho=RHO), Material("b", E=E / 2, nu=0.25, rho=RHO))
    model = assemble(Parts(mats, None, mesh.with_specs({"a": ElementSpec("one_point", 6, 0.5)})))
    h = model.hexes
    assert h.point_group.n_hex == 4 and h.modes_group.n_hex == 4 and h.vector_group.n_hex == 8
    assert h.matrix_group.n_hex == 0          # boxes: the incompatible-mode elements run on the vector kernel
    rng = np.random.default_rng(3)
    state = State.initial(model)
    state.x = model.X + 1e-6 * rng.normal(size=model.X.shape)
    work = Workspace.of(model, 2)
    internal_forces(model, state, work)
    ref = reference.hex_forces_ref(state.x, model.X, h.nodes, h.type_id, h.K, h.dNdX)   # boxes: b = dNdX
    assert np.abs(work.f[:model.n_nodes] - ref).max() <= 1e-10 * np.abs(ref).max()
    e = elastic_energies(model, state)
    e_ref = reference.hex_energies_ref(state.x, model.X, h.nodes, h.type_id, h.K, h.K1)
    one = h.one_point
    e_one = reference.hex_energies_ref(state.x, model.X, h.nodes[one], h.type_id[one], h.K, h.K1)
    assert e["elastic_hex_J"] == pytest.approx(e_ref[0], rel=1e-10)
    assert e["hourglass_J"] == pytest.approx(e_ref[1], rel=1e-10)
    assert e["hourglass_one_point_J"] == pytest.approx(e_one[1], rel=1e-10)


# --- the time step of viscous control --------------------------------------------------------

def test_viscous_time_step_bound_is_the_stability_limit():
    """A free 1 cm cube, viscous type 2 with QM = 0.5: lambda_max(M^-1 C) = 64 a_h / (rho V)
    = 16 QM c / V^(1/3) (C's eigenvalue 8 a_h, nodal mass rho V / 8), and the critical step is
    2 / lambda_max when below the elastic one (1e-10). The lagged force f = C v(n-1/2) makes the
    hourglass velocity grow by |1 - dt lambda| per step: a run from an hourglass velocity at
    0.95 of the bound decays, at 1.05 it grows (50 steps)."""
    from ldem.dynamics.step import step
    from ldem.dynamics.timestep import critical_time_step
    X = 0.01 * SHAPES["cube"]
    mesh = HexMesh(X, np.arange(8)[None], np.zeros(1, np.int32), ("m",), specs=(ElementSpec("one_point", 2, 0.5),))
    model = assemble(Parts((Material("m", E=E, nu=NU, rho=RHO),), None, mesh))
    lam, mu = lame(E, NU)
    rate = 16 * 0.5 * np.sqrt((lam + 2 * mu) / RHO) / 0.01
    report = critical_time_step(model)
    assert report.dt_critical == pytest.approx(2.0 / rate, rel=1e-10)
    assert report.governing_part.startswith("hex viscous hourglass")
    for factor, grows in ((0.95, False), (1.05, True)):
        state = State_with_velocity(model, 1e-3 * mode_basis()[4].reshape(8, 3))
        for _ in range(50):
            step(model, state, factor * report.dt_critical)
        assert (np.abs(state.v).max() > 1e-3) == grows


def State_with_velocity(model, v):
    from ldem.dynamics.state import State
    s = State.initial(model)
    s.v = np.array(v, dtype=float)
    return s


# --- configs, scenarios and the run's hourglass check --------------------------------------------

BLOCK = dict(x=dict(lines=[0.0, 1e-3, 2e-3]), y=dict(lines=[0.0, 1e-3]), z=dict(lines=[0.0, 1e-3]), material="m")


def generic(blocks):
    return dict(materials=dict(m=dict(E=E, nu=NU, rho=RHO)), hex_blocks=blocks, solver=dict(t_end=1e-4))


def test_generic_config_element_per_block():
    """[[hex_blocks]] element = {...} sets every element of its block (merged meshes keep it);
    a hourglass key with another formulation, or QM <= 0, is one message naming the key."""
    from ldem.scenarios.generic import from_config
    second = dict(BLOCK, x=dict(lines=[2e-3, 3e-3]), element=dict(formulation="one_point", hourglass_type=6,
                                                                   hourglass_coefficient=1.0))
    h = from_config(generic([BLOCK, second])).model.hexes
    assert [h.specs[i].label for i in h.spec_id] == ["incompatible_modes"] * 2 + ["one_point IHQ 6 QM 1"]
    bad = dict(BLOCK, element=dict(formulation="selective_reduced", hourglass_type=4))
    with pytest.raises(InputError) as err:
        from_config(generic([bad, dict(BLOCK, element=dict(formulation="one_point", hourglass_coefficient=0.0))]))
    assert [p.split(":")[0] for p in err.value.problems] == ["hex_blocks[0].element.hourglass_type = 4",
                                                             "hex_blocks[1].element.hourglass_coefficient = 0.0"]
    assert "only with formulation = 'one_point'" in err.value.problems[0]


SMALL = dict(type="sandwich_bending", geometry=dict(length=0.5, span=0.45),
             lattice=dict(enabled=False, shape=[20, 5, 1], module_size=2e-3),
             mesh=dict(h_far=0.025, h_core_far=0.025), random_field=dict(cv=0.0))


def test_sandwich_elements_per_material():
    """[scenario.elements.skin|core|glue] set each material's hexahedra; the glue's table only
    in the all-FE model; the removed skin_hourglass_fraction is an unknown key."""
    from ldem.scenarios.sandwich import build, parse_params
    el = dict(skin=dict(formulation="one_point", hourglass_type=6, hourglass_coefficient=1.0),
              glue=dict(formulation="selective_reduced"))
    h = build(parse_params(SMALL | dict(elements=el))).model.hexes
    names = [m.name for m in build(parse_params(SMALL)).model.materials]
    by_material = {names[m]: {h.specs[s].label for s in h.spec_id[h.material_id == m]} for m in np.unique(h.material_id)}
    assert by_material == dict(skin={"one_point IHQ 6 QM 1"}, core={"incompatible_modes"}, glue={"selective_reduced"})
    hybrid = SMALL | dict(lattice=dict(SMALL["lattice"], enabled=True), elements=dict(glue=dict(formulation="one_point")))
    with pytest.raises(InputError, match=r"scenario.elements.glue: the glue has hexahedra only in the all-FE model"):
        parse_params(hybrid)
    with pytest.raises(InputError, match="scenario.mesh.skin_hourglass_fraction: unknown key"):
        parse_params(SMALL | dict(mesh=dict(SMALL["mesh"], skin_hourglass_fraction=0.5)))


def test_hourglass_check_of_a_run(caplog):
    """summary entries (and one logged warning) when the one-point hexahedra's hourglass energy
    plus viscous work exceeds 10 % of the internal energy, over the rows with at least 1 % of
    the largest internal energy; none for a model without one-point elements."""
    from ldem.scenarios.generic import from_config, hourglass_summary
    sc = from_config(generic([dict(BLOCK, element=dict(formulation="one_point", hourglass_type=2))]))
    hist = dict(elastic_bars_J=np.zeros(4), elastic_hex_J=np.array([1e-9, 1.0, 2.0, 4.0]),
                hourglass_one_point_J=np.array([1.0, 0.05, 0.1, 0.2]), hourglass_damping_J=np.array([0, 0, 0.1, 0.4]))
    with caplog.at_level("WARNING"):
        out = hourglass_summary(sc.model, hist)
    assert out["hourglass_energy_max_ratio"] == pytest.approx(0.15, rel=1e-12)
    assert "15 %" in out["hourglass_energy_warning"] and len(caplog.records) == 1
    hist["hourglass_damping_J"] = np.zeros(4)
    assert hourglass_summary(sc.model, hist)["hourglass_energy_warning"] is None
    assert hourglass_summary(from_config(generic([BLOCK])).model, hist) == {}


@nb.njit(cache=True)
def _one_at_a_time(x, v, nodes, type_id, beta, volume, Kq, cq, moduli, hg_kind, f, f_hg):
    """The affine elements' forces, one element after the other (onepoint._affine_element)."""
    q, Q = np.empty(12), np.empty(12)
    for e in range(nodes.shape[0]):
        t = type_id[e]
        onepoint._affine_element(x, v, nodes[e], t, beta, volume, Kq, cq, moduli, hg_kind[t], q, Q, f, f_hg)


@pytest.mark.parametrize("spec", [ElementSpec(), ElementSpec("one_point", 6, 0.1)])
def test_box_blocks_give_the_numbers_of_one_element_at_a_time(spec):
    """The box path (onepoint._box_block: BLOCK elements per vectorized loop, Newton's iteration
    masked per element) adds, bit for bit, what the elements add one at a time: full and
    partial blocks, runs cut by elements of another path, strains from 0 (one Newton step) to
    5 % (more steps) in one block."""
    rng = np.random.default_rng(5)
    lines = [np.cumsum(np.r_[0.0, rng.uniform(0.5e-3, 1.5e-3, k)]) for k in (9, 5, 2)]
    mesh = structured_hex_mesh(*lines, np.zeros((9, 5, 2), int), ("m",))
    X = mesh.X
    h = one_point_set(X, mesh.hexes, spec)
    assert set(h.point.hg_kind) == {onepoint.HG_BLOCKS} and h.n_hex > 3 * onepoint.BLOCK
    scale = np.where(X[:, 0] < np.median(X[:, 0]), 0.0, rng.uniform(0.0, 0.05, len(X)))[:, None]
    x = (X + scale * 1e-3 * rng.normal(size=X.shape)) @ Rotation.from_rotvec([0.3, -1.2, 0.8]).as_matrix().T
    args = list(h.point.kernel_args())           # b, gamma, beta, affine, volume, Kq, cq, moduli, hg_kind, box
    for cut in (0, 7):                           # every 7th type on the full-Kq product: runs cut short
        kind = args[8].copy()
        if cut:
            kind[::cut] = onepoint.HG_FULL
        run_args = (*args[:8], kind, args[9])
        nodes = h.nodes.astype(np.uint32)
        f = np.zeros_like(x)
        onepoint.point_forces(x, x, nodes, np.array([0, h.n_hex]), h.type_id, *run_args, f, np.zeros((0, 3)))
        f_one = np.zeros_like(x)
        _one_at_a_time(x, x, nodes, h.type_id, args[2], args[4], args[5], args[6], args[7], kind, f_one,
                       np.zeros((0, 3)))
        assert np.array_equal(f, f_one)
        assert np.abs(f).max() > 0.0


@pytest.mark.parametrize("kind", ["boxes", "rotated", "distorted"])
def test_incompatible_modes_run_on_the_vector_kernel_with_their_own_stiffness(kind):
    """The default element on parallelepipeds (boxes, rotated) runs on the vector kernel with
    K = K1 + G^T Kq G (ldem.model.elements.modes_point_data): its forces are those of the
    24 x 24 matrix kernel (hex8, R from the centre gradients) to 1e-12 of the largest force,
    on a strained, rotated, translated mesh, with 1 and 3 chunks; its energies those of
    hex8.hex_energies (1e-12). Distorted elements stay on the matrix kernel."""
    amp = 0.2 if kind == "distorted" else 0.0
    X, hexes, rng = random_mesh(21, amp)
    if kind == "rotated":
        X = X @ Rotation.from_rotvec([0.2, 0.4, -0.3]).as_matrix().T
    h = one_point_set(X, hexes, ElementSpec())
    assert h.vector.all() == (kind != "distorted") and h.vector.any() == (kind != "distorted")
    if kind == "distorted":
        return
    assert set(h.point.hg_kind) == {3 if kind == "boxes" else 2}          # box blocks, or the full Kq
    G = np.einsum("nxa,ij->nxiaj", h.point.gamma, np.eye(3)).reshape(-1, 12, 24)
    split = np.einsum("nia,nij,njb->nab", G, h.point.Kq, G)
    assert np.abs(h.K1 + split - h.K).max() <= 1e-12 * np.abs(h.K).max()
    Q = Rotation.from_rotvec([0.7, -1.9, 1.1]).as_matrix()
    x = (X + 1e-5 * rng.normal(size=X.shape)) @ Q.T + np.array([1e-3, 2e-3, 0.0])
    f_mat = kernels.hex_forces(x, X, h.nodes, h.type_id, h.K, h.dNdX)
    for n_chunks in (1, 3):
        f_vec, _ = kernels.point_forces(x, np.zeros_like(x), h.nodes, h.type_id, h.point.kernel_args(), False,
                                        n_chunks)
        assert np.abs(f_vec - f_mat).max() <= 1e-12 * np.abs(f_mat).max()
    el, hg = onepoint.point_energies(x, h.nodes, h.type_id, *h.point.energy_args())
    el_mat, hg_mat = hex8.hex_energies(x, X, h.nodes, h.type_id, h.K, h.K1)
    assert el == pytest.approx(el_mat, rel=1e-12) and hg == pytest.approx(hg_mat, rel=1e-12, abs=1e-12 * el_mat)
