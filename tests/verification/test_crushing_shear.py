"""Verification: in simple shear a crushable lattice and a block of crushable-foam hexahedra
start to crush at the same shear stress, tau = sigma_c (docs/calibration.md, "The module
criterion").

Closed form. In simple shear gamma_xz the principal stresses are +-tau (and 0), so a foam that
yields on its principal stresses (the foam hexahedra, in the spirit of LS-DYNA's MAT_063)
crushes at tau = sigma_c. In the lattice the normal bars keep their length and the diagonals
are stretched or shortened by gamma / 3; the module's stress has the same principal stresses,
+-tau, so the module criterion crushes it at tau = sigma_c, along the compressed principal
direction (1, 0, -1) / sqrt(2): only the shortened diagonals flow ((e . n)^2 = 2/3; 0 for
the stretched ones). After the onset they hold their force and the stretched ones go on: the
lattice's tangent is half its shear modulus nu E / ((1 - 2 nu)(1 + nu)).

Both blocks are driven through the step's own force kernels (ldem.dynamics.step.
internal_forces: the module criterion, the bars, the foam) by an affine simple shear, gamma
from 0 to twice the lattice's onset strain in 400 increments (quasi-static, no dynamics), on
the core preset made ten times as stiff, so that gamma stays below 0.007 (small strain). tau: the internal forces on the nodes above a plane between the
top layer and the one below it, over the block's cross-section. Onset: tau before the first
increment whose tangent falls 10 % below the initial one.

Tolerance: 3 % on the onset (issue 12, as the uniaxial plateaus) and on the lattice's tangent
after the onset. The lattice's curve is also
checked against the NumPy references of the two kernels (ldem.kernels.reference), increment by
increment, to 1e-9.
"""

from __future__ import annotations

import numpy as np
import pytest

from ldem.dynamics.state import State
from ldem.dynamics.step import Workspace, internal_forces
from ldem.kernels.reference import bar_forces_ref, module_criterion_ref
from ldem.model import (BoundaryConditions, ElementSpec, LatticePart, Material, Parts, Tie, assemble, cubic_lattice,
                        lattice_bars, preset)
from ldem.model.materials import XPS_SIGMA_C
from ldem.model.mesh import structured_hex_mesh

L, N = 1e-3, 3
H = N * L
TOL = 0.03
STEPS = 400


def core() -> Material:
    """The core preset with sigma_c = 0.5 MPa, ten times as stiff (E = 280 MPa): the onset
    strains (sigma_c / G, below 0.005) keep the finite-strain terms, of order gamma, below 0.5 %."""
    m = preset("core")
    return Material(**{**m.__dict__, "E": 10.0 * m.E, "sigma_c": XPS_SIGMA_C})


def lattice_block():
    m = core()
    lat = cubic_lattice((N, N, N), L)
    bars = lattice_bars(lat, np.zeros(lat.n_cells, np.int64), (m,))
    return assemble(Parts((m,), LatticePart(lat.X, lat.node_mass(m.rho), bars)), None, BoundaryConditions({})), m


def foam_block():
    m = core()
    lines = np.linspace(0.0, H, N + 1)
    mesh = structured_hex_mesh(lines, lines, lines, np.zeros((N, N, N), int), (m.name,),
                               ElementSpec("one_point", 6, 0.1))
    return assemble(Parts((m,), None, mesh), Tie(), BoundaryConditions({})), m


def shear(model, gamma_max: float) -> tuple[np.ndarray, np.ndarray]:
    """(gamma, tau [Pa]) along the affine simple shear u_x = gamma z."""
    state, work = State.initial(model), Workspace.of(model, 1)
    X = model.X
    top = X[:, 2] > H - 0.75 * L + 1e-12            # above the plane z = H - 3L/4 (lattice: the top corners)
    gammas = np.linspace(0.0, gamma_max, STEPS + 1)[1:]
    tau = []
    for g in gammas:
        state.x[:] = X
        state.x[:, 0] += g * X[:, 2]
        work.f[:] = 0.0
        internal_forces(model, state, work)
        tau.append(work.f[:model.n_nodes][top, 0].sum() / H ** 2)
        state.step += 1
    return gammas, np.array(tau)


def shear_ref(model, gamma_max: float) -> np.ndarray:
    """tau [Pa] of :func:`shear` on a lattice from the NumPy references: the module criterion,
    then the bars."""
    b, X = model.bars, model.X
    top = X[:, 2] > H - 0.75 * L + 1e-12
    hist, crush, W = np.zeros(b.n_bars), np.zeros(b.n_bars), np.zeros(b.n_modules)
    eps_dm = np.full(b.n_modules, np.inf)
    tau = []
    for g in np.linspace(0.0, gamma_max, STEPS + 1)[1:]:
        x = X.copy()
        x[:, 0] += g * X[:, 2]
        crush, W = module_criterion_ref(x, X, b, hist, crush, eps_dm, W)
        f, hist, crush = bar_forces_ref(x, b.nodes, b.L0, b.EA, b.eps_p, b.eps_u, hist, int(b.law), crush, b.eps_c,
                                        b.eps_d)
        tau.append(f[top, 0].sum() / H ** 2)
    return np.array(tau)


def onset(gamma, tau) -> float:
    """tau before the first increment whose tangent falls 10 % below the first one [Pa]."""
    tangent = np.diff(np.concatenate([[0.0], tau])) / np.diff(np.concatenate([[0.0], gamma]))
    i = int(np.argmax(tangent < 0.9 * tangent[0]))
    assert i > 0
    return float(tau[i - 1])


@pytest.fixture(scope="module")
def curves():
    lat, m = lattice_block()
    G = m.nu * m.E / ((1 - 2 * m.nu) * (1 + m.nu))      # the lattice's shear modulus
    gamma_max = 2.0 * m.sigma_c / G
    foam, _ = foam_block()
    return dict(lattice=shear(lat, gamma_max), foam=shear(foam, gamma_max), G=G, material=m, model=lat,
                reference=shear_ref(lat, gamma_max))


def test_the_lattice_shears_with_its_modulus(curves):
    gamma, tau = curves["lattice"]
    assert tau[0] / gamma[0] == pytest.approx(curves["G"], rel=1e-6)


def test_the_kernels_follow_their_references(curves):
    _, tau = curves["lattice"]
    np.testing.assert_allclose(tau, curves["reference"], rtol=1e-9, atol=1e-9 * curves["material"].sigma_c)


@pytest.mark.parametrize("block", ["lattice", "foam"])
def test_simple_shear_crushes_at_sigma_c(curves, block):
    assert onset(*curves[block]) == pytest.approx(curves["material"].sigma_c, rel=TOL)


def test_the_lattice_and_the_foam_crush_at_the_same_shear_stress(curves):
    assert onset(*curves["lattice"]) == pytest.approx(onset(*curves["foam"]), rel=TOL)


def test_after_the_onset_the_lattice_stiffens_at_half_its_shear_modulus(curves):
    gamma, tau = curves["lattice"]
    late = gamma > 1.1 * curves["material"].sigma_c / curves["G"]
    tangent = np.polyfit(gamma[late], tau[late], 1)[0]
    assert tangent == pytest.approx(0.5 * curves["G"], rel=TOL)


def test_in_shear_the_module_crushes_its_shortened_diagonals_only(curves):
    lat = curves["model"]
    b = lat.bars
    state, work = State.initial(lat), Workspace.of(lat, 1)
    state.x[:, 0] += 2.0 * curves["material"].sigma_c / curves["G"] * lat.X[:, 2]
    internal_forces(lat, state, work)
    d0 = lat.X[b.nodes[:, 1]] - lat.X[b.nodes[:, 0]]
    shortened = (b.kind == 1) & (d0[:, 0] * d0[:, 2] < 0)          # u_x = gamma z shortens x z < 0
    assert np.any(state.eps_crush[shortened] < 0.0) and np.all(state.eps_crush[~shortened] == 0.0)
    assert np.all(state.module_work > 0.0)


def affine_stress(model, grad_max: np.ndarray, steps: int = STEPS) -> np.ndarray:
    """(steps, 3, 3) [Pa] the block's stress along the affine path x = X + s grad_max X, s from
    0 to 1, through the step's force kernels. Foam hexahedra: sigma_ij the j-force on the
    nodes beyond the plane x_i = H - 3L/4 over the cross-section. Lattice: the traction on the
    mid-plane x_i = H / 2 + L / 4 from the forces of the bars that cross it (the faces' modules
    lack the centre links across the face, so a plane near a face reads their boundary layer)."""
    state, work = State.initial(model), Workspace.of(model, 1)
    X = model.X
    b = model.bars
    out = []
    for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
        state.x[:] = X + s * X @ grad_max.T
        work.f[:] = 0.0
        internal_forces(model, state, work)
        work.save_history(state)
        if b.n_bars:
            d = state.x[b.nodes[:, 1]] - state.x[b.nodes[:, 0]]
            length = np.linalg.norm(d, axis=1)
            force = b.EA * (length / b.L0 - 1.0 - state.eps_crush) / length        # f / l
            sig = np.empty((3, 3))
            for i in range(3):
                lo, hi = X[b.nodes[:, 0], i], X[b.nodes[:, 1], i]
                cut = 0.5 * H + 0.25 * L
                crossing = (np.minimum(lo, hi) < cut) & (np.maximum(lo, hi) > cut)
                sign = np.sign(hi - lo)[crossing]
                sig[i] = (force[crossing, None] * d[crossing] * sign[:, None]).sum(axis=0) / H ** 2
        else:
            f = work.f[:model.n_nodes]
            sig = np.array([[f[X[:, i] > H - 0.75 * L + 1e-12, j].sum() for j in range(3)] for i in range(3)]) / H ** 2
        out.append(sig)
        state.step += 1
    return np.array(out)


def principal_onset(sigma: np.ndarray) -> float:
    """The smallest principal stress [Pa] before the first increment whose rate falls 10 %
    below the first one."""
    s3 = np.linalg.eigvalsh(0.5 * (sigma + sigma.transpose(0, 2, 1)))[:, 0]
    rate = np.diff(np.concatenate([[0.0], s3]))
    i = int(np.argmax(rate > 0.9 * rate[0]))          # s3 < 0 decreases: the rate is negative
    assert i > 0
    return float(s3[i - 1])


#: affine paths (displacement gradients over e = 2 sigma_c / E): uniaxial strain, with a simple
#: shear as large or half as large, and hydrostatic compression
PATHS = {"uniaxial strain": [[0, 0, 0], [0, 0, 0], [0, 0, -1]],
         "uniaxial strain + shear": [[0, 0, 1], [0, 0, 0], [0, 0, -1]],
         "uniaxial strain + half shear": [[0, 0, 0.5], [0, 0, 0], [0, 0, -1]],
         "hydrostatic": [[-1, 0, 0], [0, -1, 0], [0, 0, -1]]}


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("block", ["lattice", "foam"])
def test_compression_crushes_when_the_smallest_principal_stress_reaches_sigma_c(block, path):
    # The principal stresses of the lattice (C11, C12, C44 of the cubic lattice) and of the foam
    # hexahedra (isotropic) differ along a path, but both criteria cap the smallest principal
    # stress at -sigma_c: the lattice's module criterion and the foam's MAT_063. (A criterion
    # on the module's mean diagonal strain crushed confined compression at (1 - nu) / (1 + nu)
    # sigma_c and hydrostatic compression at sigma_c / 3.)
    model, m = lattice_block() if block == "lattice" else foam_block()
    e = 2.0 * m.sigma_c / m.E
    sigma = affine_stress(model, e * np.array(PATHS[path], float), steps=200)
    assert principal_onset(sigma) == pytest.approx(-m.sigma_c, rel=TOL)
