"""Rigid bodies in penalty contact (ldem.model.contact, ldem.dynamics.contact) against Hertz's
line contact, and the explicit step with contact: no tension, the time step, the energy
balance, exact resume, and the compiled driver bit for bit against the readable step.

Hertz line contact (K. L. Johnson, Contact Mechanics, 1985, eqs. 4.45-4.47), a rigid cylinder
of radius R pressed by P per unit length on an elastic half-space in plane strain::

    a = sqrt(4 P R / (pi E*)),   p0 = 2 P / (pi a),   E* = E / (1 - nu^2)

The block is 40 a wide and 20 a deep (the half-space approximation: the pressure of a line
contact is settled within a few a; a block twice as wide and deep changed a / a_Hertz by 0.3 %
and p0 / p0_Hertz by 0.1 % when this test was set up), with
elements of a / 5 over |x| < 2 a (10 elements across the contact), graded to 8 a / 5 away from
it; one element thick with u_z = 0. Tolerance 5 % (issue 12): the linear element resolves the
elliptical pressure to a few per cent at 10 elements, the penalty's compliance adds its own
(below 1 % at 100 times the auto penalty; the auto penalty is for the time step, not for
resolving Hertz at 10 elements, docs/contact.md).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ldem.dynamics.contact import ContactArrays, centres
from ldem.dynamics.solver import SolverSettings, run
from ldem.dynamics.state import State
from ldem.dynamics.statics import solve_contact, stiffness_matrix
from ldem.dynamics.solver import load_of
from ldem.dynamics.step import Workspace, advance, step
from ldem.dynamics.timestep import DT_SAFETY, critical_time_step, largest_eigenvalue
from ldem.kernels.contact import FY, N_ACTIVE, contacts_forces
from ldem.model import (BoundaryConditions, Box, Constraint, Cylinder, LoadMeasure, Material, Pad, Parts, Penalty,
                        RigidBody, RigidMotion, assemble)
from ldem.model.mesh import graded_lines, join_lines, structured_hex_mesh, uniform_lines
from ldem.post.summary import columns
import scipy.sparse as sp

E, NU, RHO = 1.0e9, 0.3, 1000.0
E_STAR = E / (1 - NU ** 2)
TOL_HERTZ = 0.05


def hertz_block(a, R, delta, factor):
    """A plane-strain block under a rigid cylinder lowered by delta [m] (statics), elements a / 5
    under it; returns (model, h)."""
    h = a / 5
    fine, far = 2 * a, 20 * a
    xs = join_lines([graded_lines(-far, -fine, 8 * h, h), uniform_lines(-fine, fine, h), graded_lines(fine, far, h,
                                                                                                      8 * h)])
    ys = join_lines([graded_lines(-far, -fine, 8 * h, h), uniform_lines(-fine, 0.0, h)])
    mesh = structured_hex_mesh(xs, ys, np.array([0.0, h]), np.zeros((len(xs) - 1, len(ys) - 1, 1), int), ("block",))
    tol = 1e-6 * h
    sets = dict(top=Box((-3 * a, 0.0, None), (3 * a, 0.0, None), tol), bottom=Box((None, -far, None), (None, -far, None),
                                                                                  tol), all=Box())
    body = RigidBody("indenter", Cylinder(R), (0.0, R), "top", RigidMotion(1, -delta), Penalty(None, factor))
    bcs = BoundaryConditions(sets, (Constraint("bottom", "bottom", (0, 1)), Constraint("plane", "all", (2,))),
                             contacts=(body,))
    return assemble(Parts((Material("block", E=E, nu=NU, rho=RHO),), None, mesh), bcs=bcs), h


def nodal_contact_forces(model, u):
    """(x (n_c,) [m], the body's downward force on each contact node (n_c,) [N]) at displacements u."""
    a = ContactArrays.of(model)
    contacts_forces(model.X + u, a.ids, a.lo, a.k, a.body, centres(model, 0.0), np.zeros(1), a.f,
                    np.zeros((len(a.ids), 4)), a.fc, a.out)
    return model.X[a.ids, 0], -a.fc[:, 1]


def hertz_ratios(factor):
    """(a / a_Hertz, p0 / p0_Hertz, a_Hertz / h) of the static contact. a from the second moment
    of the nodal forces (sum f x^2 / sum f = a^2 / 4 for the elliptical pressure), p0 from the
    force of the centre nodes over their tributary area h x h."""
    a, R = 2e-3, 0.1
    model, h = hertz_block(a, R, 8e-5, factor)
    u, _, _ = solve_contact(model, 0.0)
    x, f = nodal_contact_forces(model, u)
    thickness = h
    P = f.sum() / thickness
    a_h = math.sqrt(4 * P * R / (math.pi * E_STAR))
    p0_h = 2 * P / (math.pi * a_h)
    a_m = 2 * math.sqrt(np.sum(f * x ** 2) / f.sum())
    p0_m = f[np.isclose(x, 0.0, atol=1e-9)].sum() / (h * thickness)
    return a_m / a_h, p0_m / p0_h, a_h / h


def test_hertz_line_contact_half_width_and_peak_pressure():
    """Ten elements across the contact: a and p0 within 5 % of Hertz (penalty 100 x auto)."""
    a_ratio, p_ratio, a_over_h = hertz_ratios(20.0)
    assert 4.5 < a_over_h < 5.5                       # about 10 elements across the contact
    assert a_ratio == pytest.approx(1.0, rel=TOL_HERTZ)
    assert p_ratio == pytest.approx(1.0, rel=TOL_HERTZ)


# --- the explicit step -------------------------------------------------------------------


class PushWithdraw:
    """A ramp that pushes and withdraws: sin(pi t / T) for t < 1.5 T, then -1 (down to 1, back up
    past the start to -1)."""

    def __init__(self, T):
        self.T = T

    def __call__(self, t):
        return math.sin(math.pi * min(t, 1.5 * self.T) / self.T) if t > 0 else 0.0

    def values(self, t):
        return np.array([self(float(s)) for s in np.ravel(t)]).reshape(np.shape(t))


def small_block(shape, motion, friction=0.0, penalty=None):
    """A plane-strain block 40 x 10 mm of 1 mm elements, bottom held, under a rigid cylinder
    (R = 20 mm) or pad (20 mm, edges 2 mm) touching its top at x = 20 mm."""
    mm = 1e-3
    mesh = structured_hex_mesh(np.linspace(0, 40 * mm, 41), np.linspace(0, 10 * mm, 11), np.array([0.0, mm]),
                               np.zeros((40, 10, 1), int), ("block",))
    tol = 1e-6 * mm
    sets = dict(top=Box((None, 10 * mm, None), (None, 10 * mm, None), tol), bottom=Box((None, 0.0, None),
                                                                                      (None, 0.0, None), tol),
                all=Box())
    r = shape.edge_radius
    body = RigidBody("indenter", shape, (20 * mm, 10 * mm + r), "top", motion, Penalty(penalty, 0.2, friction))
    bcs = BoundaryConditions(sets, (Constraint("bottom", "bottom", (0, 1)), Constraint("plane", "all", (2,))),
                             load=LoadMeasure("indenter", 1, 1.0, -1.0), contacts=(body,))
    return assemble(Parts((Material("block", E=E, nu=NU, rho=RHO),), None, mesh), bcs=bcs)


def steps(model, dt, n, alpha=0.0):
    """(state, force of the body on the block along y per step [N], active nodes per step)."""
    state, work = State.initial(model), Workspace.of(model)
    fy, active = np.zeros(n), np.zeros(n)
    for i in range(n):
        step(model, state, dt, alpha=alpha, work=work)
        fy[i], active[i] = work.contact.out[0, FY], work.contact.out[0, N_ACTIVE]
    return state, fy, active


def test_no_tension_on_unloading():
    """Pushed 50 um and withdrawn past the start: the body only ever pushes (F_y <= 0), and once
    it has lifted off its force is exactly zero at every later step."""
    T = 2e-3
    model = small_block(Cylinder(0.02), RigidMotion(1, -5e-5, PushWithdraw(T)))
    dt = DT_SAFETY * critical_time_step(model).dt_critical
    n = int(2.0 * T / dt)
    _, fy, active = steps(model, dt, n, alpha=2000.0)
    assert fy.min() < -1.0                            # it pushed (about 10^2 N)
    assert np.all(fy <= 0.0)                          # and never pulled
    touching = np.flatnonzero(active > 0)
    lift_off = touching[-1] + 1
    assert lift_off < n - 100                         # it lifted off well before the end
    assert np.all(fy[lift_off:] == 0.0)
    assert np.all(active[lift_off:] == 0.0)


def test_auto_penalty_keeps_the_time_step():
    """omega_max^2 of M^-1 (K + k I on every contact node) stays below (1 / DT_SAFETY)^2
    omega_max^2 of the model without contact (the bound of ldem.model.contact), and the explicit
    run at DT_SAFETY x dt_crit of the model without contact stays stable with the body pressed in."""
    for shape in (Cylinder(0.02), Pad(0.02, 0.002)):
        model = small_block(shape, RigidMotion(1, -5e-5, PushWithdraw(2e-3)))
        c = model.contacts[0]
        lam0 = largest_eigenvalue(model)
        dofs = (3 * c.node_ids[:, None] + np.arange(3)).ravel()
        Kc = sp.coo_matrix((np.repeat(c.k, 3), (dofs, dofs)), shape=(3 * model.n_nodes,) * 2)
        lam = largest_eigenvalue(model, matrix=(stiffness_matrix(model) + Kc).tocsr())
        assert lam <= 1.2 * lam0 * (1 + 1e-6) < lam0 / DT_SAFETY ** 2
    dt = DT_SAFETY * critical_time_step(model).dt_critical
    settings = SolverSettings(t_end=2e-3, dt=dt, output_interval=50, energy_tolerance=0.05)
    h = columns(run(model, settings).history)
    assert np.all(np.isfinite(h["load_N"])) and h["load_N"].max() > 1.0
    assert np.abs(h["energy_error"][h["external_work_J"] > 0.05 * h["external_work_J"].max()]).max() < 0.01


def test_energy_balance_with_friction():
    """A pad pressed into the block with friction mu = 0.03 (the block spreads under it and slips
    at the pad's ends; with mu = 0.3 it sticks): the work of the moving body equals the energy
    stored in the block and in the penalty springs plus friction's dissipation, within 1 % (the
    scheme's O(dt^2) balance)."""
    model = small_block(Pad(0.02, 0.002), RigidMotion(1, -1e-4, PushWithdraw(2e-3)), friction=0.03)
    dt = DT_SAFETY * critical_time_step(model).dt_critical
    settings = SolverSettings(t_end=1e-3, dt=dt, output_interval=25, damping_alpha=1000.0)
    h = columns(run(model, settings).history)
    assert h["friction_J"][-1] > 0.0 and np.all(np.diff(h["friction_J"]) >= 0.0)
    assert h["contact_J"].max() > 0.0
    big = h["external_work_J"] > 0.05 * h["external_work_J"].max()
    assert np.abs(h["energy_error"][big]).max() < 0.01


def test_resume_from_a_copied_state_is_exact():
    """The stick points and angles are part of the state: stepping on from a copy of the state
    (a new Workspace, as a resume from a checkpoint) gives the same numbers bit for bit."""
    model = small_block(Pad(0.02, 0.002), RigidMotion(1, -1e-4, PushWithdraw(1e-3), "free"), friction=0.3)
    dt = DT_SAFETY * critical_time_step(model).dt_critical
    state, work = State.initial(model), Workspace.of(model)
    for _ in range(300):
        step(model, state, dt, work=work)
    copy = State(**{k: np.copy(getattr(state, k)) for k in State.ARRAYS}, **{k: getattr(state, k)
                                                                             for k in State.SCALARS})
    assert np.any(copy.anchor[:, 3] > 0)
    other = Workspace.of(model)
    for _ in range(200):
        step(model, state, dt, work=work)
        step(model, copy, dt, work=other)
    for k in State.ARRAYS:
        assert np.array_equal(getattr(state, k), getattr(copy, k)), k
    for k in State.SCALARS:
        assert getattr(state, k) == getattr(copy, k), k


def test_load_is_the_bodys_force_and_its_displacement():
    """output.load naming a rigid body: load_N is sign x scale x its force on the structure
    along the load's component, the load-point displacement its prescribed motion."""
    model = small_block(Cylinder(0.02), RigidMotion(1, -5e-5, PushWithdraw(2e-3)))
    model = replace(model, load=LoadMeasure("indenter", 1, 2.0, -1.0))
    dt = DT_SAFETY * critical_time_step(model).dt_critical
    result = run(model, SolverSettings(t_end=5e-4, dt=dt, output_interval=20))
    h = columns(result.history)
    work = Workspace.of(model)
    state = State.initial(model)
    n_last = int(h["step"][-1])
    for _ in range(n_last + 1):
        step(model, state, dt, work=work)
    assert h["load_N"][-1] == -2.0 * work.contact.out[0, FY]
    t = h["time_s"][-1]
    assert h["load_point_displacement_m"][-1] == -1.0 * model.contacts[0].body.value(t)


@pytest.mark.parametrize("shape, rotation, mu", [(Cylinder(0.02), "fixed", 0.0), (Pad(0.02, 0.002), "free", 0.03)])
def test_driver_with_contact_matches_step(shape, rotation, mu):
    """advance() (the compiled driver) over stretches of any length gives the state of step()
    repeated, bit for bit, with a moving body (stick points, a free pad's angle, the friction
    work included) and the same peak of the body's load; on two chunks the motion is the same
    bit for bit and the works to 1e-12 (sums in another order)."""
    model = small_block(shape, RigidMotion(1, -1e-4, PushWithdraw(1e-3), rotation), friction=mu)
    dt = DT_SAFETY * critical_time_step(model).dt_critical
    ref, w_ref = State.initial(model), Workspace.of(model, 1)
    peak_ref = 0.0
    for n_chunks in (1, 2):
        s, w = State.initial(model), Workspace.of(model, n_chunks)
        peak = (0.0, 0.0)
        for stretch in (7, 100, 333, 200):
            if n_chunks == 1:
                for _ in range(stretch):
                    step(model, ref, dt, work=w_ref)
                    peak_ref = max(peak_ref, load_of(model, w_ref, ref.t - dt))
            peak = advance(model, s, dt, stretch, w, peak=peak)
        for k in ("x", "v", "eps_hist", "break_step", "c_vel", "theta", "anchor"):
            assert np.array_equal(getattr(s, k), getattr(ref, k)), (n_chunks, k)
        for k in ("work_external", "work_damping", "work_friction"):
            assert getattr(s, k) == pytest.approx(getattr(ref, k), rel=1e-12 if n_chunks > 1 else 0.0, abs=0.0), k
        assert peak[0] == peak_ref > 1.0
    assert mu == 0.0 or ref.work_friction > 0.0
