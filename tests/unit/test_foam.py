"""The stress update of the crushable foam (ldem.kernels.foam) by hand and against its NumPy
reference: uniaxial and hydrostatic compression, the tension cut-off, elastic unloading,
densification, and the principal stresses of the Jacobi iteration."""

from __future__ import annotations

import numpy as np
import pytest

from ldem.dynamics.state import State
from ldem.dynamics.step import Workspace, internal_forces
from ldem.kernels.foam import eigh3, foam_update
from ldem.kernels.reference import foam_update_ref
from ldem.model import ElementSpec, Material, Parts, Tie, assemble
from ldem.model.mesh import structured_hex_mesh

E, SIG_C, SIG_T = 10e6, 0.5e6, 0.3e6


def update(eps, eps_p, nu=0.0, eps_d=np.inf, sig_t=SIG_T):
    """(sigma, eps_p after, work density, capped) of the kernel."""
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    ep = np.array(eps_p, float)
    sig = np.empty(6)
    w, capped = foam_update(np.array(eps, float), ep, lam, mu, E, nu, SIG_C, sig_t, eps_d, sig, np.empty((3, 3)),
                            np.empty((3, 3)))
    return sig, ep, w, capped


def test_uniaxial_compression_caps_at_sigma_c_and_unloads_with_E():
    y = SIG_C / E
    sig, ep, w, capped = update([-3 * y, 0, 0, 0, 0, 0], np.zeros(6))
    assert capped
    assert sig[0] == pytest.approx(-SIG_C, rel=1e-12)
    assert np.allclose(sig[1:], 0.0, atol=1e-6)
    assert ep[0] == pytest.approx(-2 * y, rel=1e-12)                  # nu = 0: no lateral plastic strain
    assert w == pytest.approx(SIG_C * 2 * y, rel=1e-12)               # the plateau times the plastic strain
    back, ep2, w2, capped2 = update([-2.5 * y, 0, 0, 0, 0, 0], ep)     # unloading: E, no new plastic work
    assert not capped2 and w2 == 0.0
    assert (back[0] - sig[0]) / (0.5 * y) == pytest.approx(E, rel=1e-12)
    assert np.array_equal(ep2, ep)


def test_hydrostatic_compression_caps_every_principal_stress():
    y = SIG_C / E
    sig, ep, w, _ = update([-2 * y] * 3 + [0, 0, 0], np.zeros(6), nu=0.2)
    assert np.allclose(sig[:3], -SIG_C, rtol=1e-12) and np.allclose(sig[3:], 0.0, atol=1e-6)
    ref = foam_update_ref([-2 * y] * 3 + [0, 0, 0], np.zeros(6), E, 0.2, SIG_C, SIG_T)
    assert np.allclose(sig, ref[0], rtol=1e-12, atol=1e-6) and np.allclose(ep, ref[1], rtol=1e-10, atol=1e-16)
    assert w == pytest.approx(ref[2], rel=1e-10)


def test_tension_cut_off_and_densification():
    y = SIG_C / E
    sig, *_ = update([3 * y, 0, 0, 0, 0, 0], np.zeros(6))
    assert sig[0] == pytest.approx(SIG_T, rel=1e-12)
    eps_d = 0.5
    sig, *_ = update([-(eps_d + 0.1), 0, 0, 0, 0, 0], np.zeros(6), eps_d=eps_d)   # 0.1 beyond eps_D
    assert sig[0] == pytest.approx(-(SIG_C + E * 0.1), rel=1e-12)


def test_shear_below_yield_is_elastic_and_beyond_is_capped_in_principal_axes():
    y = SIG_C / E
    sig, ep, w, capped = update([0, 0, 0, 0, 0, 0.2 * y], np.zeros(6))   # tensor shear: sigma_xy = E eps_xy (nu 0)
    assert not capped and sig[5] == pytest.approx(0.2 * SIG_C)
    sig, ep, w, capped = update([0, 0, 0, 0, 0, 2 * y], np.zeros(6))     # principal +-2 sigma_c
    assert capped and w > 0
    assert sig[5] == pytest.approx(0.5 * (SIG_T + SIG_C), rel=1e-12)     # (sigma_1 - sigma_3) / 2
    assert sig[0] == pytest.approx(0.5 * (SIG_T - SIG_C), rel=1e-12)


def test_kernel_matches_reference_on_random_states():
    rng = np.random.default_rng(12)
    y = SIG_C / E
    for _ in range(200):
        nu = rng.uniform(0.0, 0.3)
        eps = rng.normal(0.0, 2 * y, 6)
        eps_p = rng.normal(0.0, y, 6) * (rng.random() < 0.5)
        sig, ep, w, _ = update(eps, eps_p, nu=nu, eps_d=0.01)
        rs, rep, rw = foam_update_ref(eps, eps_p, E, nu, SIG_C, SIG_T, 0.01)
        assert np.allclose(sig, rs, rtol=1e-10, atol=1e-8 * SIG_C)
        assert np.allclose(ep, rep, rtol=1e-10, atol=1e-10 * y)
        assert w == pytest.approx(rw, rel=1e-8, abs=1e-10 * SIG_C * y)
        assert w >= -1e-12 * SIG_C * y                                      # dissipation is never negative


def test_jacobi_eigenpairs_match_numpy():
    rng = np.random.default_rng(3)
    for _ in range(100):
        M = rng.normal(size=(3, 3))
        M = M + M.T
        A, Q = M.copy(), np.empty((3, 3))
        eigh3(A, Q)
        assert np.allclose(np.sort(np.diag(A)), np.linalg.eigvalsh(M), atol=1e-13 * np.abs(M).max())
        assert np.allclose(Q @ np.diag(np.diag(A)) @ Q.T, M, atol=1e-13 * np.abs(M).max())


@pytest.mark.parametrize("hourglass_type", [4, 5, 6])
def test_element_force_is_the_rotated_foam_stress(hourglass_type):
    # one element under a homogeneous deformation x = Q (I + eps) X (no hourglass mode): the
    # forces of the step's kernels are f_a = V (R sigma R^T) (R b_a) = V R sigma b_a, sigma from
    # the reference update, R = Q (the polar factor of F = Q (I + eps))
    h = 1e-3
    mesh = structured_hex_mesh([0, h], [0, 2 * h], [0, 1.5 * h], np.zeros((1, 1, 1), int), ("f",),
                               ElementSpec("one_point", hourglass_type, 0.1))
    model = assemble(Parts((Material("f", E=E, nu=0.2, rho=40.0, sigma_c=SIG_C, sigma_p=SIG_T),), None, mesh), Tie())
    y = SIG_C / E
    eps = np.array([[-3 * y, 0.4 * y, 0.1 * y], [0.4 * y, 0.5 * y, -0.2 * y], [0.1 * y, -0.2 * y, -y]])
    c, s = np.cos(0.7), np.sin(0.7)
    Q = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]) @ np.array([[1, 0, 0], [0, c, s], [0, -s, c]])
    F = Q @ (np.eye(3) + eps)
    state = State.initial(model)
    state.x[:] = model.X @ F.T
    work = Workspace.of(model, 1)
    internal_forces(model, state, work)
    foam = model.foam
    sig, ep, w = foam_update_ref(eps[[0, 1, 2, 1, 0, 0], [0, 1, 2, 2, 2, 1]], np.zeros(6), E, 0.2, SIG_C, SIG_T)
    S = np.array([[sig[0], sig[5], sig[4]], [sig[5], sig[1], sig[3]], [sig[4], sig[3], sig[2]]])
    expected = foam.volume[0] * foam.b[0] @ (Q @ S).T      # R sigma (R b_a): the global stress on the rotated gradient
    assert np.allclose(work.f[foam.nodes[0]], expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    assert np.allclose(state.hex_eps_p[0], ep, rtol=1e-9, atol=1e-12)
    assert state.hex_w_p[0] == pytest.approx(foam.volume[0] * w, rel=1e-9)
