"""Unit tests of the module criterion of crushing (ldem.kernels.modules): the closed-form
eigenproblem against LAPACK, the kernel against its NumPy reference on random states, through
the Workspace's rows (every copy of a diagonal in a chunk's halo), the return to the cap, the
module's stress in a homogeneous strain against the lattice's closed form, its exact
dissipation, and the state in checkpoints."""

from __future__ import annotations

import numpy as np
import pytest

from ldem.dynamics.solver import Watch
from ldem.dynamics.state import State, elastic_energies
from ldem.dynamics.step import Workspace, internal_forces
from ldem.kernels.modules import eig_sym3, module_chunk
from ldem.kernels.reference import module_criterion_ref, module_stress_ref
from ldem.model import BoundaryConditions, LatticePart, Material, Parts, assemble, cubic_lattice, lattice_bars, preset
from ldem.run.checkpoint import FORMAT, load_checkpoint, save_checkpoint

L = 1e-3


def crushable_block(densification=None, shape=(4, 3, 3), mixed=True):
    core = Material(**{**preset("core").__dict__, "sigma_c": 0.5e6, "densification_strain": densification})
    glue = preset("glue")
    lat = cubic_lattice(shape, L)
    cells = (np.arange(lat.n_cells) % 3 == 0).astype(np.int64) * mixed   # a third of the modules not crushable
    bars = lattice_bars(lat, cells, (core, glue))
    mass = lat.node_mass(np.array([core.rho, glue.rho])[cells])
    return assemble(Parts((core, glue), LatticePart(lat.X, mass, bars)), None, BoundaryConditions({}))


def squeezed(model, rng, strain=0.02):
    """Positions compressed along z by ``strain`` with random noise of 0.2 % of a module."""
    x = model.X.copy()
    x[:, 2] *= 1.0 - strain
    return x + rng.normal(scale=2e-3 * L, size=x.shape)


def test_the_closed_form_eigenproblem_agrees_with_lapack():
    rng = np.random.default_rng(7)
    cases = [rng.normal(size=(3, 3)) for _ in range(300)]
    cases += [np.diag([1.0, 1.0, -2.0]), np.diag([3.0, -1.0, -1.0]), np.eye(3), np.zeros((3, 3)),
              np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])]
    for a in cases:
        a = 0.5 * (a + a.T)
        out = np.array(eig_sym3(a[0, 0], a[1, 1], a[2, 2], a[0, 1], a[0, 2], a[1, 2]))
        lam, vec = out[:3], out[3:].reshape(3, 3)
        scale = max(np.abs(a).max(), 1e-300)
        np.testing.assert_allclose(lam, np.linalg.eigvalsh(a)[::-1], atol=1e-12 * scale)
        np.testing.assert_allclose(vec @ vec.T, np.eye(3), atol=1e-10)          # orthonormal
        np.testing.assert_allclose(vec @ a @ vec.T, np.diag(lam), atol=1e-10 * scale)


@pytest.mark.parametrize("densification", [None, 0.02])
@pytest.mark.parametrize("n_chunks", [1, 3])
def test_the_kernel_follows_its_reference(densification, n_chunks):
    model = crushable_block(densification)
    b = model.bars
    assert 0 < b.n_modules < model.bars.kind.sum() // 8
    rng = np.random.default_rng(3)
    state, work = State.initial(model), Workspace.of(model, n_chunks)
    state.eps_crush[:] = -rng.uniform(0, 0.01, b.n_bars) * np.isfinite(b.eps_c)
    state.eps_hist[:] = rng.uniform(0, 0.005, b.n_bars) * (rng.random(b.n_bars) < 0.3)   # some residual strains
    crush, W = state.eps_crush.copy(), state.module_state(model).copy()
    eps_dm = b.eps_d[b.modules.diagonals[:, 0]]
    for k in range(3):
        state.x[:] = squeezed(model, rng, 0.01 * (k + 1))
        work.f[:] = 0.0
        crush, W = module_criterion_ref(state.x, model.X, b, state.eps_hist, crush, eps_dm, W)
        work.load(state)
        modules = work.modules(model, state)
        for c in range(n_chunks):
            module_chunk(np.ascontiguousarray(np.concatenate([state.x, state.x[work.part.ghost_node]])), modules, c)
        work.save_history(state)
        np.testing.assert_allclose(state.module_work, W, rtol=1e-10, atol=1e-18)
        np.testing.assert_allclose(state.eps_crush, crush, rtol=1e-10, atol=1e-15)
        rows = work.crush                             # every copy of a diagonal moved with its home row
        np.testing.assert_array_equal(rows, state.eps_crush[work.part.bars.ids])
    d = b.modules.diagonals
    assert np.any(crush[d] < 0) and np.all(W >= 0) and np.any(W > 0)


def lattice_stiffness(m):
    """The cubic lattice's elastic constants in the lattice's axes (docs/calibration.md):
    C11 = E (1 - nu) / ((1 + nu)(1 - 2 nu)) (the constrained modulus M), C12 = C44 =
    nu E / ((1 + nu)(1 - 2 nu)) [Pa]."""
    c12 = m.nu * m.E / ((1 + m.nu) * (1 - 2 * m.nu))
    return m.E * (1 - m.nu) / ((1 + m.nu) * (1 - 2 * m.nu)), c12, c12


def test_an_interior_module_has_the_lattice_stress_of_a_homogeneous_strain():
    model = crushable_block(shape=(3, 3, 3), mixed=False)
    b, m = model.bars, preset("core")
    eps = 1e-6 * np.array([[3.0, 1.0, -2.0], [1.0, -4.0, 0.5], [-2.0, 0.5, 1.0]])
    x = model.X + model.X @ eps.T
    sigma = module_stress_ref(x, model.X, b, np.zeros(b.n_bars), np.zeros(b.n_bars))
    centre = model.X[b.nodes[b.modules.diagonals[:, 0], 0]]
    inner = int(np.argmin(np.linalg.norm(centre - 1.5 * L, axis=1)))    # the module in the middle
    c11, c12, c44 = lattice_stiffness(m)
    e = np.diag(eps)
    expected = np.diag(c11 * e + c12 * (e.sum() - e)) + 2 * c44 * (eps - np.diag(e))
    np.testing.assert_allclose(sigma[inner], expected, rtol=1e-4, atol=1e-4 * np.abs(expected).max())


@pytest.mark.parametrize("history", [0.0, 1e-3])
@pytest.mark.parametrize("strain", [[0, 0, 1], [1, 1, 1], [0.3, -0.2, 1.0]])
def test_one_step_returns_the_smallest_principal_stress_to_the_cap(strain, history):
    # A homogeneous compression past the cap (below the normal bars' own): after one step of the
    # criterion the centre module's smallest principal stress is -sigma_c (exact along a lattice
    # axis and in a hydrostatic state; to within the change of its direction otherwise), and the
    # dissipation is the work of the returned forces on the plastic shortening, also for bars
    # with a residual strain (the module's stress and work are those of the bar law, with its
    # history).
    model = crushable_block(shape=(3, 3, 3), mixed=False)
    b = model.bars
    state, work = State.initial(model), Workspace.of(model, 1)
    c11 = lattice_stiffness(preset("core"))[0]
    state.eps_hist[:] = history * (b.kind == 1)
    state.x[:] = model.X - model.X * (np.asarray(strain) * 1.2 * 0.5e6 / c11 + history)
    crush0 = state.eps_crush.copy()
    internal_forces(model, state, work)
    work.save_history(state)
    sigma = module_stress_ref(state.x, model.X, b, state.eps_hist, state.eps_crush)
    s3 = np.linalg.eigvalsh(sigma)[:, 0]
    centre = model.X[b.nodes[b.modules.diagonals[:, 0], 0]]
    inner = int(np.argmin(np.linalg.norm(centre - 1.5 * L, axis=1)))
    assert s3[inner] == pytest.approx(-0.5e6, rel=1e-9 if strain != [0.3, -0.2, 1.0] else 0.01)
    # the work of the returned forces on the plastic shortening (what the central-difference
    # energy identity dissipates on a plateau)
    d = b.modules.diagonals
    eps = np.linalg.norm(state.x[b.nodes[d, 1]] - state.x[b.nodes[d, 0]], axis=-1) / b.L0[d] - 1.0
    s = eps - state.eps_crush[d] - state.eps_hist[d]
    dp = state.eps_crush[d] - crush0[d]
    assert np.any(dp < 0)
    expected = float(np.sum(b.EA[d] * b.L0[d] * dp * s))
    assert elastic_energies(model, state)["crushing_J"] == pytest.approx(expected, rel=1e-9)


def test_a_checkpoint_carries_the_modules_state(tmp_path):
    model = crushable_block()
    rng = np.random.default_rng(0)
    state, work = State.initial(model), Workspace.of(model, 1)
    state.x[:] = squeezed(model, rng)
    internal_forces(model, state, work)
    assert np.any(state.module_work > 0)
    save_checkpoint(tmp_path / "ck.npz", state, Watch(), dict(format=FORMAT))
    back = load_checkpoint(tmp_path / "ck.npz").state()
    assert np.array_equal(back.module_work, state.module_work)


def test_a_state_from_an_earlier_crushing_law_is_refused_if_its_bars_crushed():
    model = crushable_block()
    state = State.initial(model)
    virgin = State(x=state.x, v=state.v, eps_hist=state.eps_hist, break_step=state.break_step, c_vel=state.c_vel,
                   eps_crush=state.eps_crush.copy())                 # a checkpoint without module_work
    assert virgin.module_state(model).shape == (model.bars.n_modules,)   # none crushed: virgin modules
    crushed = State(x=state.x, v=state.v, eps_hist=state.eps_hist, break_step=state.break_step,
                    c_vel=state.c_vel, eps_crush=np.where(np.isfinite(model.bars.eps_c), -1e-3, 0.0))
    with pytest.raises(ValueError, match="earlier crushing law"):
        crushed.module_state(model)
