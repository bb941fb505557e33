"""Verification: a block of crushable one-point hexahedra in uniaxial compression shows its
plateau at sigma_c, unloads with E and does not widen (nu = 0), and the platen's work is stored
or dissipated (docs/elements.md, "Crushable foam").

Closed form (LS-DYNA's *MAT_CRUSHABLE_FOAM with nu = 0, which its manual recommends): in
uniaxial stress along z the only nonzero principal stress is sigma_zz = E eps_zz up to the
yield strain sigma_c / E, then sigma_zz = -sigma_c (the plateau; plastic strain
eps_zz + sigma_c / E); unloading follows E from the plateau; the lateral strains stay 0.

A 4 x 4 x 4 block of 1 mm cubes, E = 10 MPa, nu = 0, rho = 40 kg/m^3, sigma_c = 0.5 MPa
(ldem.model.materials.XPS_SIGMA_C), formulation one_point with hourglass type 5 (FB stiffness)
and 6 (Belytschko-Bindeman); bottom face on rollers in z, the planes x = 0 and y = 0 on
rollers in x and y (symmetry), the other lateral faces free; the top face pressed to 3 yield
strains and unloaded by 30 % of that displacement on half cosines, loading over 1.2 ms (150 wave
transits: quasi-static), damping alpha = the first axial frequency. Stress: the platen's
reaction over the face area; strain: platen displacement over the height.

Tolerance: 3 % (issue 12: plateau at sigma_c, unloading slope E).
"""

from __future__ import annotations

import numpy as np
import pytest

from ldem.dynamics.solver import SolverSettings, Watch, load_of, run
from ldem.dynamics.state import State, elastic_energies, kinetic_energy
from ldem.dynamics.step import Workspace, advance, step
from ldem.dynamics.timestep import critical_time_step
from ldem.model import BoundaryConditions, Box, Constraint, ElementSpec, LoadMeasure, Material, Parts, Tie, assemble
from ldem.model.materials import XPS_SIGMA_C
from ldem.model.mesh import structured_hex_mesh
from ldem.run.checkpoint import FORMAT, load_checkpoint, save_checkpoint
from tests.support.ramps import CosineCycle

L, N = 1e-3, 4
H = N * L
E, NU, RHO = 10e6, 0.0, 40.0
TOL = 0.03
T_LOAD = 1.2e-3
PEAK, BACK = 3.0, 0.3


def block(hourglass_type: int, sigma_c=XPS_SIGMA_C):
    """(model, material) of the block, its top face pressed along -z on the cosine cycle."""
    m = Material("foam", E=E, nu=NU, rho=RHO, sigma_c=sigma_c)
    lines = np.linspace(0.0, H, N + 1)
    mesh = structured_hex_mesh(lines, lines, lines, np.zeros((N, N, N), int), ("foam",),
                               ElementSpec("one_point", hourglass_type, 0.1))
    D = PEAK * XPS_SIGMA_C / E * H
    sets = dict(top=Box((None, None, H), (None, None, None)), bottom=Box((None, None, None), (None, None, 0.0)),
                x0=Box((None, None, None), (0.0, None, None)), y0=Box((None, None, None), (None, 0.0, None)))
    ramp = CosineCycle(T_LOAD, T_LOAD * (1.0 + BACK), BACK)
    bcs = BoundaryConditions(sets, (Constraint("bottom", "bottom", (2,)), Constraint("x0", "x0", (0,)),
                                    Constraint("y0", "y0", (1,)),
                                    Constraint("press", "top", (2,), displacement=-D, ramp=ramp)),
                             load=LoadMeasure("press", sign=-1.0))
    return assemble(Parts((m,), None, mesh), Tie(), bcs), m


def compress(hourglass_type: int, rows: int = 200) -> dict:
    """Stress [Pa], platen strain and the largest lateral strain (compression positive) along
    the cycle, and the energies at its end."""
    model, m = block(hourglass_type)
    dt = 0.9 * critical_time_step(model).dt_critical
    alpha = np.pi / (2.0 * H) * np.sqrt(E / RHO)
    state, work = State.initial(model), Workspace.of(model, 1)
    press = model.constraint("press")
    far = np.isclose(model.X[:, 0], H)
    n_steps = int(T_LOAD * (1.0 + BACK) * 1.05 / dt)
    k = max(1, n_steps // rows)
    out = dict(stress=[], platen=[], lateral=[])
    while state.step < n_steps:
        advance(model, state, dt, k, work, alpha=alpha)
        out["stress"].append(load_of(model, work, state.t) / H ** 2)
        out["platen"].append(-press.value(state.t) / H)
        out["lateral"].append(float(np.abs(state.x[far, 0] - model.X[far, 0]).max()) / H)
    out = {key: np.array(v) for key, v in out.items()}
    e = elastic_energies(model, state)
    stored = e["elastic_hex_J"] + e["hex_crushing_J"] + kinetic_energy(model, state.v)
    out.update(material=m, energies=e, work=state.work_external, eps_p=state.hex_eps_p.copy(),
               balance=(stored + state.work_damping - state.work_external) / state.work_external)
    return out


@pytest.fixture(scope="module", params=[5, 6])
def cycle(request):
    return compress(request.param)


def test_plateau_is_sigma_c(cycle):
    s, p = cycle["stress"], cycle["platen"]
    y = XPS_SIGMA_C / E
    peak = int(np.argmax(p))
    on = (np.arange(len(s)) <= peak) & (p > 1.5 * y)
    assert on.sum() >= 10
    assert s[on].min() == pytest.approx(XPS_SIGMA_C, rel=TOL)
    assert s[on].max() == pytest.approx(XPS_SIGMA_C, rel=TOL)
    assert cycle["eps_p"][:, 2].min() < -1.5 * y                # the elements crushed


def test_loading_and_unloading_slopes_are_E(cycle):
    s, p = cycle["stress"], cycle["platen"]
    peak = int(np.argmax(p))
    i = np.arange(len(s))
    for sel in ((i < peak) & (s > 0.15 * XPS_SIGMA_C) & (s < 0.85 * XPS_SIGMA_C),
                (i > peak) & (s < s[peak] - 0.15 * XPS_SIGMA_C)):
        assert sel.sum() >= 10
        assert np.polyfit(p[sel], s[sel], 1)[0] == pytest.approx(E, rel=TOL)


def test_no_lateral_expansion_with_nu_zero(cycle):
    assert cycle["lateral"].max() < 0.01 * cycle["platen"].max()


def test_the_work_of_the_platen_is_stored_or_dissipated(cycle):
    # W = E_elastic + D_crushing + E_kinetic + W_damping to 1 % of W; crushing dissipates most.
    assert abs(cycle["balance"]) < 0.01
    assert cycle["energies"]["hex_crushing_J"] > 0.5 * cycle["work"]


def test_without_sigma_c_the_block_is_linear():
    model, _ = block(5, sigma_c=None)
    assert model.foam is None


def test_a_checkpoint_carries_the_foam_state(tmp_path):
    # crushed halfway, saved, loaded and run on: the same positions and plastic work, bit for bit
    model, _ = block(5)
    dt = 0.9 * critical_time_step(model).dt_critical
    n = int(T_LOAD / dt)
    a, work = State.initial(model), Workspace.of(model, 1)
    advance(model, a, dt, n, work)
    save_checkpoint(tmp_path / "ck.npz", a, Watch(), dict(format=FORMAT))
    b = load_checkpoint(tmp_path / "ck.npz").state()
    assert a.hex_w_p.sum() > 0 and np.array_equal(b.hex_eps_p, a.hex_eps_p)
    advance(model, a, dt, 50, work)
    advance(model, b, dt, 50, Workspace.of(model, 1))
    assert np.array_equal(a.x, b.x) and np.array_equal(a.hex_w_p, b.hex_w_p)


def test_other_formulations_stay_linear_with_a_warning(caplog):
    m = Material("foam", E=E, nu=NU, rho=RHO, sigma_c=XPS_SIGMA_C)
    lines = np.linspace(0.0, H, 3)
    mesh = structured_hex_mesh(lines, lines, lines, np.zeros((2, 2, 2), int), ("foam",), ElementSpec())
    with caplog.at_level("WARNING"):
        model = assemble(Parts((m,), None, mesh), Tie())
    assert model.foam is None
    assert "['foam']" in caplog.text and 'formulation = "one_point"' in caplog.text


def test_advance_of_a_foam_model_is_its_steps():
    # the compiled driver does not run the foam kernel: advance() takes step() n times, with the
    # load's peak taken as the driver takes it
    model, _ = block(6)
    dt = 0.9 * critical_time_step(model).dt_critical
    n = int(0.8 * T_LOAD / dt)
    a, b = State.initial(model), State.initial(model)
    wa, wb = Workspace.of(model, 1), Workspace.of(model, 1)
    peak = advance(model, a, dt, n, wa)
    best = (0.0, 0.0)
    for _ in range(n):
        t_n = (b.step + 1) * dt - dt
        step(model, b, dt, work=wb)
        best = max(best, (load_of(model, wb, t_n), t_n), key=lambda p: p[0])
    assert a.hex_w_p.sum() > 0
    assert np.array_equal(a.x, b.x) and np.array_equal(a.hex_eps_p, b.hex_eps_p)
    assert peak == best and a.work_external == b.work_external


def test_a_state_of_another_model_is_refused():
    model, _ = block(5)
    state = State.initial(model)
    state.hex_eps_p, state.hex_w_p = np.zeros((3, 6)), np.zeros(3)
    with pytest.raises(ValueError, match="64 crushable-foam hexahedra"):
        state.foam_state(model)


def test_the_solver_reports_the_crushing_work_and_balances_it():
    # through ldem.dynamics.solver.run: history rows with hex_crushing_J, energy_error counting it
    model, _ = block(6)
    alpha = np.pi / (2.0 * H) * np.sqrt(E / RHO)
    result = run(model, SolverSettings(t_end=T_LOAD * (1.0 + BACK), damping_alpha=alpha, output_interval=50))
    rows = result.history
    assert all("hex_crushing_J" in r for r in rows)
    assert rows[-1]["hex_crushing_J"] > 0.5 * rows[-1]["external_work_J"]
    assert max(abs(r["energy_error"]) for r in rows[1:]) < 0.01
