"""Unit tests of the central-difference update (ldem.kernels.integrate, paper eq. 3).

References: the NumPy versions of the kernels (ldem.kernels.reference) (parity to 1e-12 relative, same arithmetic); the
exact discrete dispersion of central differences for an undamped oscillator,
Omega dt = 2 arcsin(omega dt / 2), to 1e-6 relative; the free decay exp(-alpha t / 2) of an
oscillator with mass-proportional damping (m x'' + alpha m x' + k x = 0), to 1 %.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from hypothesis import given, settings
from hypothesis import strategies as st

from ldem.dynamics.partition import node_runs
from ldem.dynamics.state import kinetic_energy
from ldem.kernels.reference import leapfrog_ref
from tests.support import kernels

REL = 1e-12


def random_nodes(rng, n):
    x = rng.normal(size=(n, 3))
    v = rng.normal(size=(n, 3))
    f_int = rng.normal(size=(n, 3))
    f_ext = rng.normal(size=(n, 3))
    inv_mass = rng.uniform(0.5, 2.0, n)
    inv_mass[rng.random(n) < 0.1] = 0.0            # massless nodes (no mass of their own)
    free = (rng.random((n, 3)) > 0.2).astype(float)
    return x, v, f_int, f_ext, inv_mass, free


def leapfrog(x, v, f_int, f_ext, inv_mass, free, dt, alpha, n_chunks=1):
    """The time update (ldem.kernels.integrate.update) with internal forces f_int."""
    return kernels.leapfrog(x, v, f_int, f_ext, inv_mass, free, dt, alpha, n_chunks)


@pytest.mark.parametrize("alpha", [0.0, 37.0])
def test_leapfrog_matches_reference(alpha):
    rng = np.random.default_rng(5)
    x, v, f_int, f_ext, inv_mass, free = random_nodes(rng, 1001)
    dt = 1e-3
    x_ref, v_ref, p_ref, k_ref = leapfrog_ref(x, v, f_int, f_ext, inv_mass, free, dt, alpha)
    for n_chunks in (1, 3):
        x1, v1 = x.copy(), v.copy()
        power, kinetic = leapfrog(x1, v1, f_int, f_ext, inv_mass, free, dt, alpha, n_chunks)
        assert np.allclose(x1, x_ref, rtol=REL, atol=REL * np.abs(x).max())
        assert np.allclose(v1, v_ref, rtol=REL, atol=REL * np.abs(v).max())
        assert kinetic == pytest.approx(k_ref, rel=REL)
        assert power == pytest.approx(p_ref, rel=REL, abs=0 if alpha else 1e-300)
        held = free == 0.0
        assert np.all(v1[held] == 0.0) and np.all(x1[held] == x[held])


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 60), st.integers(1, 4), st.integers(0, 2**32 - 1))
def test_node_runs_cover_each_chunk_in_order_all_free_or_all_held(n, n_chunks, seed):
    """The update's runs (ldem.dynamics.partition.node_runs), against their definition: chunk
    c's runs, concatenated, are its nodes in their order; each run is consecutive ids, all free
    or all with a DOF held."""
    rng = np.random.default_rng(seed)
    owner = rng.integers(0, n_chunks, n)
    node_ids = np.argsort(owner, kind="stable").astype(np.int32)
    node_lo = np.searchsorted(owner[node_ids], np.arange(n_chunks + 1)).astype(np.int64)
    fixed = np.where(rng.random(n) < 0.3, rng.integers(1, 8, n), 0).astype(np.uint8)
    runs, run_lo = node_runs(node_ids, node_lo, fixed)
    assert run_lo[0] == 0 and run_lo[-1] == len(runs) and np.all(np.diff(run_lo) >= 0)
    for c in range(n_chunks):
        mine = runs[run_lo[c]:run_lo[c + 1]]
        covered = np.concatenate([np.arange(a, b) for a, b in mine]) if len(mine) else np.zeros(0, int)
        assert np.array_equal(covered, node_ids[node_lo[c]:node_lo[c + 1]])
        for a, b in mine:
            assert b > a and len(set((fixed[a:b] != 0).tolist())) == 1


def test_kinetic_energy():
    v = np.array([[1.0, 2.0, 2.0], [3.0, 0.0, 4.0], [5.0, 5.0, 5.0]])
    model = SimpleNamespace(mass=np.array([2.0, 4.0, 0.0]))   # masses 2, 4, none
    assert kinetic_energy(model, v) == pytest.approx(0.5 * 2 * 9 + 0.5 * 4 * 25, rel=REL)


def oscillate(omega, dt, n_steps, alpha=0.0, x0=1e-3):
    """One node on a spring k = m omega^2 along x; returns x(t_n) for n = 0..n_steps."""
    m = 2.0
    k = m * omega ** 2
    X = np.zeros((1, 3))
    x = np.array([[x0, 0.0, 0.0]])
    v = np.zeros((1, 3))
    f_int = np.zeros((1, 3))
    f_ext = np.zeros((1, 3))
    inv_mass = np.array([1.0 / m])
    free = np.ones((1, 3))
    out = np.empty(n_steps + 1)
    out[0] = x[0, 0]
    for n in range(n_steps):
        f_int[:] = k * (x - X)
        leapfrog(x, v, f_int, f_ext, inv_mass, free, dt, alpha)
        out[n + 1] = x[0, 0]
    return out


def upward_crossings(t, x):
    """Times where x crosses zero upwards, by linear interpolation between samples."""
    i = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    return t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])


def test_period_follows_the_discrete_dispersion_of_central_differences():
    omega = 2 * math.pi * 1e3
    dt = 0.2 / omega                                  # omega dt = 0.2
    n_periods = 500
    n_steps = int(n_periods * 2 * math.pi / 0.2) + 50
    x = oscillate(omega, dt, n_steps)
    t = dt * np.arange(n_steps + 1)
    tc = upward_crossings(t, x)
    period = np.polyfit(np.arange(len(tc)), tc, 1)[0]
    omega_num = 2 * math.pi / period
    omega_exact_discrete = 2.0 / dt * math.asin(omega * dt / 2.0)
    assert omega_num == pytest.approx(omega_exact_discrete, rel=1e-6)
    # The test discriminates: the scheme's frequency differs from omega by (omega dt)^2 / 24.
    assert abs(omega_exact_discrete / omega - 1) > 1e3 * 1e-6
    # Undamped: the amplitude does not decay (the discrete solution is an exact sinusoid).
    assert np.abs(x).max() <= 1e-3 * (1 + 0.02)


def test_mass_proportional_damping_decays_as_exp_minus_alpha_t_over_2():
    omega = 2 * math.pi * 1e3
    alpha = 0.1 * omega                               # damping ratio alpha / (2 omega) = 5 %
    dt = 0.05 / omega
    n_steps = int(40 / (omega * dt))                  # alpha t / 2 = 2 at the end
    x = oscillate(omega, dt, n_steps, alpha=alpha)
    t = dt * np.arange(n_steps + 1)
    # Peaks of |x|, refined by a parabola through the three samples around each.
    a = np.abs(x)
    i = np.flatnonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:])) + 1
    y0, y1, y2 = np.log(a[i - 1]), np.log(a[i]), np.log(a[i + 1])
    shift = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    t_pk = t[i] + shift * dt
    log_pk = y1 - 0.25 * (y0 - y2) * shift
    slope = np.polyfit(t_pk, log_pk, 1)[0]
    assert len(i) >= 10
    assert -2 * slope == pytest.approx(alpha, rel=0.01)
