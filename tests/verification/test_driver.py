"""The compiled step driver (ldem.kernels.driver through ldem.dynamics.step.advance) against its
readable reference, ldem.dynamics.step.step repeated.

The model has every part a step has: a lattice block that fractures, tied to a hex mesh with
incompatible-mode elements (boxes: the vector kernel; a distorted column: the matrix kernel)
and one-point elements with viscous hourglass control (IHQ 2), a fixed support, a prescribed
displacement on the kinetic ramp, a nodal force load that the history calls the load, and
mass-proportional damping.

* Same number of chunks: advance() over stretches of any length gives the state of step()
  repeated, bit for bit (positions, velocities, bar history, break steps, velocities of the
  constrained DOFs, the works), and the peak load of the steps (1, 2 and 3 chunks).
* The same with crushing bars and with crushable-foam one-point elements.
* Another number of chunks: the motion is the same bit for bit (every node receives its
  forces in the same order, ldem.kernels.owned); the works are sums in another order, equal
  to 1e-12 relative.
"""

from __future__ import annotations

import numpy as np
import pytest

from ldem.dynamics.solver import load_of
from ldem.dynamics.state import State
from ldem.dynamics.step import Workspace, advance, step
from ldem.dynamics.timestep import critical_time_step
from ldem.model import (BoundaryConditions, Box, Constraint, ElementSpec, LatticePart, Material, Parts, Ramp, assemble,
                        cubic_lattice, lattice_bars, preset)
from ldem.model.boundary import Force, LoadMeasure
from ldem.model.materials import XPS_SIGMA_C
from ldem.model.mesh import HexMesh, structured_hex_mesh
from ldem.model.tie import Tie

ARRAYS = ("x", "v", "eps_hist", "break_step", "c_vel", "eps_crush", "module_work")
WORKS = ("work_external", "work_damping", "work_hourglass_damping")


def hybrid_model(sigma_c=None, soft_sigma_c=None):
    """A lattice of 8 x 3 x 2 modules of 1 mm on top of a mesh of 1 mm elements, 8 x 3 x 2;
    sigma_c [Pa]: a crushable core (the press crushes it); soft_sigma_c [Pa]: the one-point
    elements of crushable foam (the pull yields them at their tension cut-off)."""
    L = 1e-3
    core = Material(**{**preset("core").__dict__, "sigma_c": sigma_c})
    lat = cubic_lattice((8, 3, 2), L, origin=(0.0, 0.0, 2 * L))
    bars = lattice_bars(lat, np.zeros(lat.n_cells, np.int64), (core,))
    lines = [np.linspace(0, 8 * L, 9), np.linspace(0, 3 * L, 4), np.linspace(0, 2 * L, 3)]
    cells = np.zeros((8, 3, 2), int)
    cells[5:] = 1
    mesh = structured_hex_mesh(*lines, cells, ("skin", "soft"))
    X = mesh.X.copy()
    column = np.isclose(X[:, 0], 2 * L) & (X[:, 2] < 1.5 * L)      # a distorted column: the matrix kernel
    X[column, 0] += 0.2 * L * np.sin(7.0 * X[column, 1] / L)
    mesh = HexMesh(X, mesh.hexes, mesh.material_id, mesh.material_names)
    mesh = mesh.with_specs({"soft": ElementSpec("one_point", 2, 0.1)})
    mats = (core, Material("skin", E=2e10, nu=0.3, rho=1800.0),
            Material("soft", E=3e9, nu=0.3, rho=1200.0, sigma_c=soft_sigma_c))
    sets = dict(left=Box((None, None, None), (0.0, None, None)), right=Box((8 * L, None, 3 * L), (None, None, None)),
                top=Box((3 * L, None, 4 * L), (5 * L, None, None)))
    bcs = BoundaryConditions(sets, (Constraint("fix", "left", (0, 1, 2)),
                                    Constraint("pull", "right", (0,), displacement=0.3 * L,
                                               ramp=Ramp("kinetic", 2e-4, growth_rate=2e4, start_fraction=0.05))),
                             (Force("press", "top", 2, -40.0, Ramp("smooth_linear", 1e-4, 2e-5)),),
                             load=LoadMeasure("press", sign=-1.0))
    model = assemble(Parts(mats, LatticePart(lat.X, lat.node_mass(core.rho), bars), mesh), Tie(1e-7), bcs)
    return model, 0.9 * critical_time_step(model).dt_critical


@pytest.fixture(scope="module")
def hybrid():
    model, dt = hybrid_model()
    h = model.hexes
    assert h.matrix_group.n_hex > 0 and h.vector_group.n_hex > 0 and h.has_viscous and model.forces
    return model, dt


def by_steps(model, dt, n, n_chunks, alpha):
    state, work = State.initial(model), Workspace.of(model, n_chunks)
    peak = (0.0, 0.0)
    for _ in range(n):
        step(model, state, dt, alpha=alpha, work=work)
        load = load_of(model, work, state.t - dt)
        if load > peak[0]:
            peak = (load, state.t - dt)
    return state, peak


def by_driver(model, dt, stretches, n_chunks, alpha):
    state, work = State.initial(model), Workspace.of(model, n_chunks)
    peak = (0.0, 0.0)
    for n in stretches:
        peak = advance(model, state, dt, n, work, alpha=alpha, peak=peak)
    return state, peak


@pytest.mark.parametrize("n_chunks", [1, 2, 3])
def test_driver_is_step_repeated_bit_for_bit(hybrid, n_chunks):
    model, dt = hybrid
    alpha = 2e3
    ref, ref_peak = by_steps(model, dt, 900, n_chunks, alpha)
    got, peak = by_driver(model, dt, [1, 2, 397, 500], n_chunks, alpha)
    assert np.count_nonzero(ref.break_step >= 0) > 0          # bars broke within the steps compared
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    for name in WORKS + ("step", "t"):
        assert getattr(got, name) == getattr(ref, name), name
    assert peak == ref_peak and peak[0] > 0


def test_driver_leaves_held_dofs_to_the_leapfrog_only_when_they_rest(hybrid):
    """The driver imposes only the moving DOFs (the pull) while the fixed support rests at its
    reference position, and all of them from a state where a held DOF is displaced: step()
    repeated, bit for bit, in both cases (the support's DOF is set back to its position)."""
    model, dt = hybrid
    work = Workspace.of(model, 2)
    assert 0 < len(work.c_moving) < len(work.c_node) and work.held_at_rest(State.initial(model))
    for displaced in (False, True):
        states = []
        for run in ("steps", "driver"):
            state, w = State.initial(model), Workspace.of(model, 2)
            if displaced:
                state.x[w.c_node[0], w.c_comp[0]] += 1e-6
            assert w.held_at_rest(state) == (not displaced)
            if run == "steps":
                for _ in range(300):
                    step(model, state, dt, alpha=2e3, work=w)
            else:
                advance(model, state, dt, 300, w, alpha=2e3)
            states.append(state)
        ref, got = states
        for name in ARRAYS:
            np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
        for name in WORKS:
            assert getattr(got, name) == getattr(ref, name), name


@pytest.mark.parametrize("n_chunks", [1, 2])
def test_driver_is_step_repeated_bit_for_bit_with_crushing(n_chunks):
    model, dt = hybrid_model(sigma_c=XPS_SIGMA_C)
    assert model.bars.crushes
    ref, ref_peak = by_steps(model, dt, 900, n_chunks, 2e3)
    got, peak = by_driver(model, dt, [1, 2, 397, 500], n_chunks, 2e3)
    assert np.count_nonzero(ref.eps_crush < 0) > 0              # bars crushed within the steps compared
    assert np.count_nonzero(ref.module_work > 0) > 0            # and modules (ldem.kernels.modules)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    for name in WORKS + ("step", "t"):
        assert getattr(got, name) == getattr(ref, name), name
    assert peak == ref_peak


def test_crushing_does_not_depend_on_the_number_of_chunks():
    model, dt = hybrid_model(sigma_c=XPS_SIGMA_C)
    one, _ = by_driver(model, dt, [400, 500], 1, 2e3)
    three, _ = by_driver(model, dt, [400, 500], 3, 2e3)
    assert np.count_nonzero(one.module_work > 0) > 0
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(three, name), getattr(one, name), err_msg=name)


@pytest.mark.parametrize("n_chunks", [1, 2])
def test_driver_is_step_repeated_bit_for_bit_with_crushable_foam(n_chunks):
    model, dt = hybrid_model(soft_sigma_c=1e6)
    assert model.foam is not None and model.foam.n_foam > 0
    ref, ref_peak = by_steps(model, dt, 900, n_chunks, 2e3)
    got, peak = by_driver(model, dt, [1, 2, 397, 500], n_chunks, 2e3)
    assert np.count_nonzero(ref.hex_w_p > 0) > 0                # foam elements yielded within the steps compared
    for name in ARRAYS + ("hex_eps_p", "hex_w_p"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    for name in WORKS + ("step", "t"):
        assert getattr(got, name) == getattr(ref, name), name
    assert peak == ref_peak


def test_the_motion_does_not_depend_on_the_number_of_chunks(hybrid):
    model, dt = hybrid
    one, _ = by_driver(model, dt, [900], 1, 2e3)
    for n_chunks in (2, 3):
        other, _ = by_driver(model, dt, [450, 450], n_chunks, 2e3)
        for name in ARRAYS:
            np.testing.assert_array_equal(getattr(other, name), getattr(one, name), err_msg=name)
        for name in WORKS:
            assert getattr(other, name) == pytest.approx(getattr(one, name), rel=1e-12, abs=1e-300), name
