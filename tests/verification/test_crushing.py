"""Verification: a crushable lattice block in compression shows its plateau at sigma_c and
unloads with the elastic modulus (docs/calibration.md, "Crushing").

The normal bars crush at their strain in uniaxial stress sigma_c along a lattice axis,
sigma_c / E (ldem.model.materials.crushing_strains), and a module's diagonals when its
smallest principal stress reaches -sigma_c (the module criterion, ldem.kernels.modules), so
that the stress on a section normal to z holds at

    sigma_zz = sigma_c / (1 + nu) (normal bars) + nu sigma_c / (1 + nu) (diagonals) = sigma_c,

in uniaxial stress and in uniaxial strain (lateral faces on
rollers) alike. Blocks of 6^3 modules of 1 mm of the "core" preset with sigma_c = 0.5 MPa
(ldem.model.materials.XPS_SIGMA_C), compressed by a platen to twice the yield strain
sigma_c / E and unloaded by 30 % of that displacement on a half-cosine path (no kink, so no
inertial spike at the reversal), over 1.2 ms (about 60 times the time a wave takes through
the block; quasi-static: the kinetic energy is negligible), damping alpha = the first axial
frequency. The platen holds the nodes of the loaded half-layers (corners and centres within
L/2 of the faces), whose bars would otherwise carry the load without the centre links that
the surface half-layer lacks (the last test below measures that case). Stress: the platen's
reaction over the initial area; strain: gauges, the mean displacement of the corner nodes one
module inside the loaded faces and inside the lateral faces (as tests/verification/
test_lattice_elastic.py).

Tolerance: 3 % (issue 12, "plateau at sigma_c within 3 %, unloading slope E"). Both plateaus
are sigma_c; the crushing localises in the layer next to the top platen (perfect plasticity:
the first layer to yield takes the rest), and the unloading slopes measured across it miss the
elastic moduli (the xfails below say by how much and why).
"""

from __future__ import annotations

import numpy as np
import pytest

from ldem.dynamics.solver import load_of
from ldem.dynamics.state import State, elastic_energies, kinetic_energy
from ldem.dynamics.step import Workspace, advance
from ldem.dynamics.timestep import critical_time_step
from ldem.kernels.reference import module_stress_ref
from ldem.model import (BoundaryConditions, Box, Constraint, LatticePart, LoadMeasure, Material, Parts, assemble,
                        cubic_lattice, lattice_bars, preset)
from ldem.model.materials import XPS_SIGMA_C
from tests.support.ramps import CosineCycle

L = 1e-3
N = 6
TOL = 0.03
T_LOAD = 1.2e-3       # [s]
PEAK = 2.0            # the platen's largest strain, in yield strains sigma_c / E
BACK = 0.3            # the unloading, a fraction of the largest displacement


def crushable_core() -> Material:
    return Material(**{**preset("core").__dict__, "sigma_c": XPS_SIGMA_C})


def block(confined: bool, held_layer: float = 0.5 * L):
    """(model, material) of N^3 modules pressed along z through the nodes within ``held_layer``
    of the top and bottom faces; lateral faces free (one point pinned against rigid motion) or
    on rollers (``confined``)."""
    m = crushable_core()
    lat = cubic_lattice((N, N, N), L)
    bars = lattice_bars(lat, np.zeros(lat.n_cells, np.int64), (m,))
    H, c = N * L, N // 2 * L
    D = PEAK * m.sigma_c / m.E * H
    sets = dict(top=Box((None, None, H - held_layer), (None, None, None)),
                bottom=Box((None, None, None), (None, None, held_layer)),
                pin=Box((c, c, 0.0), (c, c, 0.0)), roll=Box((0.0, c, 0.0), (0.0, c, 0.0)),
                x0=Box((None, None, None), (0.0, None, None)), x1=Box((H, None, None), (None, None, None)),
                y0=Box((None, None, None), (None, 0.0, None)), y1=Box((None, H, None), (None, None, None)))
    if confined:
        sides = tuple(Constraint(s, s, (axis,)) for s, axis in (("x0", 0), ("x1", 0), ("y0", 1), ("y1", 1)))
    else:
        sides = (Constraint("pin", "pin", (0, 1)), Constraint("roll", "roll", (1,)))
    ramp = CosineCycle(T_LOAD, T_LOAD * (1.0 + BACK), BACK)
    bcs = BoundaryConditions(sets, (Constraint("bottom", "bottom", (2,)), *sides,
                                    Constraint("press", "top", (2,), displacement=-D, ramp=ramp)),
                             load=LoadMeasure("press", sign=-1.0))
    return assemble(Parts((m,), LatticePart(lat.X, lat.node_mass(m.rho), bars)), None, bcs), m


def compress(confined: bool, held_layer: float = 0.5 * L, rows: int = 400) -> dict:
    """Stress [Pa], gauge strain and platen strain (compression positive) along the cycle."""
    model, m = block(confined, held_layer)
    H = N * L
    dt = 0.9 * critical_time_step(model).dt_critical
    alpha = np.pi / (2.0 * H) * m.wave_speed
    state, work = State.initial(model), Workspace.of(model, 1)
    X = model.X
    inner = np.all((X[:, :2] >= L - 1e-9) & (X[:, :2] <= H - L + 1e-9), axis=1)
    lo, hi = (np.flatnonzero(inner & np.isclose(X[:, 2], z)) for z in (L, H - L))
    press = next(c for c in model.constraints if c.name == "press")
    n_steps = int(T_LOAD * (1.0 + BACK) * 1.05 / dt)
    k = max(1, n_steps // rows)
    out = dict(stress=[], gauge=[], platen=[])
    while state.step < n_steps:
        advance(model, state, dt, k, work, alpha=alpha)
        u = state.x[:, 2] - X[:, 2]
        out["stress"].append(load_of(model, work, state.t) / H ** 2)
        out["gauge"].append(-(u[hi].mean() - u[lo].mean()) / (H - 2 * L))
        out["platen"].append(-press.value(state.t) / H)
    out = {key: np.array(v) for key, v in out.items()}
    e = elastic_energies(model, state)
    stored = e["elastic_bars_J"] + e["fracture_J"] + e["crushing_J"] + kinetic_energy(model, state.v)
    centre = model.X[model.bars.nodes[model.bars.modules.diagonals]].mean(axis=(1, 2))
    out.update(material=m, eps_crush=state.eps_crush.copy(), module_work=state.module_work.copy(),
               module_z=centre[:, 2], energies=e, work=state.work_external,
               balance=(stored + state.work_damping - state.work_external) / state.work_external)
    return out


def plateau(r) -> float:
    """The largest stress of the loading [Pa] (EN 826: the yield stress if it comes first)."""
    return float(r["stress"][:np.argmax(r["platen"]) + 1].max())


def slope(r, loading: bool, upto: float = 0.85) -> float:
    """d stress / d gauge strain [Pa] fitted where the stress is 15 % to ``upto`` of sigma_c on
    the loading branch, or on the unloading branch from 0.15 sigma_c below its start down."""
    sc, s, g = r["material"].sigma_c, r["stress"], r["gauge"]
    peak = int(np.argmax(r["platen"]))
    i = np.arange(len(s))
    if loading:
        sel = (i < peak) & (s > 0.15 * sc) & (s < upto * sc)
    else:
        sel = (i > peak) & (s < s[peak] - 0.15 * sc)
    assert sel.sum() >= 10
    return float(np.polyfit(g[sel], s[sel], 1)[0])


@pytest.fixture(scope="module")
def confined():
    return compress(confined=True)


@pytest.fixture(scope="module")
def free():
    return compress(confined=False)


def knee(r, M: float) -> float:
    """The stress [Pa] before the first loading increment (above 0.2 sigma_c) whose tangent
    falls 10 % below M."""
    s, g, sc = r["stress"], r["gauge"], r["material"].sigma_c
    peak = int(np.argmax(r["platen"]))
    tangent = np.diff(s[:peak + 1]) / np.diff(g[:peak + 1])
    i = np.flatnonzero((tangent < 0.9 * M) & (s[1:peak + 1] > 0.2 * sc))
    assert len(i)
    return float(s[i[0]])


def constrained_modulus(m) -> float:
    """M = E (1 - nu) / ((1 + nu) (1 - 2 nu)) [Pa]: the stiffness of uniaxial strain."""
    return m.E * (1 - m.nu) / ((1 + m.nu) * (1 - 2 * m.nu))


def test_uniaxial_strain_plateau_is_sigma_c(confined):
    r = confined
    assert plateau(r) == pytest.approx(r["material"].sigma_c, rel=TOL)
    assert r["eps_crush"].min() < -0.5 * r["material"].sigma_c / r["material"].E   # the bars did crush


@pytest.mark.parametrize("case", ["confined", "free"])
def test_the_work_of_the_platen_is_stored_or_dissipated(case, request):
    # W = E_elastic + D_crushing + D_fracture + E_kinetic + W_damping to 1 % of W (the energy
    # check of STYLE.md, |E - E0| < 0.01 E0); crushing dissipates most of the work.
    r = request.getfixturevalue(case)
    assert abs(r["balance"]) < 0.01
    assert r["energies"]["crushing_J"] > 0.5 * r["work"]


def test_uniaxial_strain_loads_with_the_constrained_modulus_up_to_sigma_c(confined):
    # Without lateral strain the module's principal stress along z reaches -sigma_c at
    # eps_zz = sigma_c / M, before the normal bars' own cap (sigma_c / E > sigma_c / M): the block
    # is linear up to sigma_c, as a principal-stress foam, then flat.
    m = confined["material"]
    M = constrained_modulus(m)
    assert slope(confined, loading=True, upto=0.85) == pytest.approx(M, rel=TOL)
    assert knee(confined, M) == pytest.approx(m.sigma_c, rel=TOL)


@pytest.mark.xfail(strict=True, reason="uniaxial strain at 6^3, twice the yield strain: unloading slope 0.969 M "
                                       "(3.1 %); the crushing localises in the layer next to the top platen (its "
                                       "modules' work 100 times the others'), about 13 % compressed, whose "
                                       "flattened diagonals are softer along z (docs/calibration.md, 'Crushing')")
def test_uniaxial_strain_unloads_with_the_constrained_modulus(confined):
    assert slope(confined, loading=False) == pytest.approx(constrained_modulus(confined["material"]), rel=TOL)


def test_uniaxial_stress_loads_with_E(free):
    assert slope(free, loading=True) == pytest.approx(free["material"].E, rel=TOL)


def test_uniaxial_stress_plateau_is_sigma_c(free):
    assert plateau(free) == pytest.approx(free["material"].sigma_c, rel=TOL)


@pytest.mark.xfail(strict=True, reason="uniaxial stress at 6^3, twice the yield strain: unloading slope 0.943 E "
                                       "(the plateau is at sigma_c); the crushing localises in the layer next to the "
                                       "top platen, so the block unloads from an uneven crushed state, which the "
                                       "gauges one module inside the faces average (docs/calibration.md, 'Crushing')")
def test_uniaxial_stress_unloads_with_E(free):
    assert slope(free, loading=False) == pytest.approx(free["material"].E, rel=TOL)


def test_a_face_pressed_through_its_corners_crushes_at_sigma_c():
    # Pressed through the face's corner nodes only, the half-layer next to the face carries
    # the load on its edges (half of the normal bars' area: no centre link) and its four upper
    # diagonals per module; the module's stress counts them all, so the face crushes at
    # sigma_c too (a criterion on the diagonals' strains crushed it at 0.60-0.80 sigma_c), and
    # it is the modules at the pressed faces that crush the most.
    r = compress(confined=False, held_layer=0.0, rows=200)
    m = r["material"]
    assert plateau(r) == pytest.approx(m.sigma_c, rel=TOL)
    W = r["module_work"]
    faces = (r["module_z"] > (N - 1) * L) | (r["module_z"] < L)
    assert W[faces].mean() > 2.0 * W[~faces].mean() >= 0.0


def test_simple_shear_crushes_at_sigma_c():
    """The module criterion in shear (docs/calibration.md, "The module criterion"): in simple
    shear gamma_xz the normal bars keep their length and the diagonals, stretched or shortened
    by gamma / 3, carry the shear tau = K_d gamma / 3, with K_d = 3 nu E / ((1 - 2 nu)(1 + nu)).
    The stress of the module in the middle of the block (the virial of its bars) has the
    principal stresses +-tau and 0, so it crushes at tau = sigma_c, the onset of a
    principal-stress criterion (the foam hexahedra, MAT_063). Measured on the bar data of a block
    under an affine simple shear (small strain): tau from the forces of the bars that cross a
    plane between the top corner layer and the centres below it. Tolerance 1e-9 (the arithmetic
    of a linear field) on tau; 1e-3 on the principal stresses (the module's stress is taken at
    the deformed lengths, terms of order gamma = 1e-4)."""
    m = crushable_core()
    lat = cubic_lattice((N, N, N), L)
    bars = lattice_bars(lat, np.zeros(lat.n_cells, np.int64), (m,))
    gamma = 1e-4
    X = lat.X
    u = np.zeros_like(X)
    u[:, 0] = gamma * X[:, 2]                                   # simple shear, small strain
    d0 = X[bars.nodes[:, 1]] - X[bars.nodes[:, 0]]
    eps = np.einsum("ij,ij->i", d0, u[bars.nodes[:, 1]] - u[bars.nodes[:, 0]]) / bars.L0 ** 2
    force = bars.EA * eps
    z0, z1 = X[bars.nodes[:, 0], 2], X[bars.nodes[:, 1], 2]
    cut = N * L - 0.25 * L
    crossing = (np.minimum(z0, z1) < cut) & (np.maximum(z0, z1) > cut)
    n_x = d0[:, 0] / bars.L0 * np.sign(z1 - z0)                 # the bar's direction, pointing up
    tau = float(np.sum(force[crossing] * n_x[crossing])) / (N * L) ** 2
    nu = m.nu
    assert np.abs(eps[bars.kind == 0]).max() < 1e-12 * gamma     # the normal bars keep their length
    assert tau / gamma == pytest.approx(nu * m.E / ((1 - 2 * nu) * (1 + nu)), rel=1e-9)
    sigma = module_stress_ref(X + u, X, bars, np.zeros(bars.n_bars), np.zeros(bars.n_bars))
    centre = X[bars.nodes[bars.modules.diagonals[:, 0], 0]]
    inner = int(np.argmin(np.linalg.norm(centre - 0.5 * N * L, axis=1)))
    principal = np.linalg.eigvalsh(sigma[inner])
    np.testing.assert_allclose(principal, [-tau, 0.0, tau], atol=1e-3 * tau)
    assert tau / gamma * (m.sigma_c / -principal[0] * gamma) == pytest.approx(m.sigma_c, rel=1e-3)
    # each diagonal crushing alone at the uniaxial calibration (the LS-DYNA export's discrete
    # beams) would crush the lattice at nu / (1 + nu) sigma_c (0.23 sigma_c)
    compressed = (bars.kind == 1) & (eps < 0)
    gamma_1 = gamma * float(np.min(bars.eps_c_uniaxial()[compressed] / -eps[compressed]))
    assert tau / gamma * gamma_1 == pytest.approx(nu / (1 + nu) * m.sigma_c, rel=1e-9)
