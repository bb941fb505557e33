"""Unit and property tests of the bar kernels (paper Fig. 1b, eq. 6; ldem.kernels.bars).

Hand-derived points use eps_p = 0.02, eps_u = 0.10, so that the softening branch is
s = 0.02 (0.10 - eps) / 0.08 (s = force / EA). Rupture energies come from the calibration of
the paper's core material (eqs. 1-2, 12-13): G_f A* with A* of the legacy convention.
Tolerances: 1e-12 relative on closed forms and on Numba/NumPy parity (same arithmetic, other
order of summation); 1e-6 on the trapezoid integral of F du (exact for the piecewise-linear
integrand sampled with its kinks on the grid, up to round-off).
"""

from __future__ import annotations

import numpy as np
import pytest

from ldem.kernels.bars import DAMAGE, RESIDUAL, bar_energies
from ldem.kernels.reference import bar_forces_ref
from ldem.model.lattice import cubic_lattice
from ldem.model.materials import calibrate, preset
from tests.support import kernels

EP, EU = 0.02, 0.10
REL = 1e-12


class OneBar:
    """A bar from node 0 at the origin to node 1 on the x axis, driven by its strain."""

    def __init__(self, L0=1e-3, EA=1.0, eps_p=EP, eps_u=EU, law=RESIDUAL):
        self.bars = np.array([[0, 1]], np.int64)
        self.L0, self.EA = np.array([L0]), np.array([EA])
        self.eps_p, self.eps_u = np.array([eps_p]), np.array([eps_u])
        self.eps_hist = np.zeros(1)
        self.break_step = np.full(1, -1, np.int64)
        self.law = law
        self.step = 0

    def x(self, eps):
        return np.array([[0.0, 0.0, 0.0], [self.L0[0] * (1.0 + eps), 0.0, 0.0]])

    def strain(self, eps):
        """Impose ``eps``; returns s = force / EA (tension positive), advancing the history."""
        f = kernels.bar_forces(self.x(eps), self.bars, self.L0, self.EA, self.eps_p, self.eps_u, self.eps_hist,
                               self.break_step, self.step, self.law)
        self.step += 1
        assert np.allclose(f[0], -f[1], rtol=0, atol=1e-15 * self.EA[0])
        return f[1, 0] / self.EA[0]

    def path(self, eps_values):
        return np.array([self.strain(e) for e in eps_values])

    def energies(self, eps):
        return bar_energies(self.x(eps), self.bars, self.L0, self.EA, self.eps_p, self.eps_u,
                            self.eps_hist, self.law)


def fresh(eps, law=RESIDUAL):
    return OneBar(law=law).strain(eps)


# --- the envelope at hand-derived points -----------------------------------------------------------

@pytest.mark.parametrize("law", [RESIDUAL, DAMAGE])
@pytest.mark.parametrize("eps, s", [
    (0.01, 0.01),                        # elastic, below eps_p
    (EP, EP),                            # at the peak
    (0.06, 0.02 * 0.04 / 0.08),          # softening: 0.01
    (0.09, 0.02 * 0.01 / 0.08),          # softening: 0.0025
    (0.12, 0.0),                         # beyond eps_u
    (-0.05, -0.05),                      # compression is linear
])
def test_envelope_at_hand_derived_points(law, eps, s):
    assert fresh(eps, law) == pytest.approx(s, rel=REL, abs=1e-15)


def test_just_above_peak_is_on_the_softening_branch():
    e = EP * (1 + 1e-6)
    assert fresh(e) == pytest.approx(EP * (EU - e) / (EU - EP), rel=REL)


# --- law 0: residual strain -------------------------------------------------------------------------

def test_residual_unloading_slope_EA_to_the_residual_strain_and_reloading_meets_the_envelope():
    bar = OneBar()
    s1 = bar.path(np.linspace(0.0, 0.06, 61))[-1]
    assert s1 == pytest.approx(0.01, rel=REL)
    eps_r = 0.06 - 0.01                             # the residual strain of that point
    assert bar.eps_hist[0] == pytest.approx(eps_r, rel=REL)
    # Unloading with slope EA (s = eps - eps_r), through zero at eps_r, into compression.
    for e in (0.058, 0.055, eps_r, 0.04, -0.01):
        assert bar.strain(e) == pytest.approx(e - eps_r, rel=REL, abs=1e-15)
    assert bar.eps_hist[0] == pytest.approx(eps_r, rel=REL)
    # Reloading follows the same line up to eps = 0.06, then rejoins the envelope.
    assert bar.strain(0.0599) == pytest.approx(0.0599 - eps_r, rel=1e-10)
    assert bar.strain(0.0601) == pytest.approx(0.02 * (EU - 0.0601) / (EU - EP), rel=1e-10)


def test_a_broken_bar_carries_no_tension_and_compression_only_below_its_residual_length():
    bar = OneBar()
    bar.path(np.linspace(0.0, 0.12, 121))
    assert bar.eps_hist[0] == EU
    for e in (0.5, 0.12, 0.105):
        assert bar.strain(e) == 0.0                 # open crack: no force at l > L0 (1 + eps_u)
    # at l = L0 (1 + eps_u) the strain l / L0 - 1 is eps_u to its rounding (1e-16): no tension
    assert -4e-16 <= bar.strain(EU) <= 0.0
    for e in (0.09, 0.02, -0.03):
        assert bar.strain(e) == pytest.approx(e - EU, rel=REL)   # closed back: compression
    assert bar.eps_hist[0] == EU


def test_break_step_is_the_step_of_rupture_and_is_kept():
    bar = OneBar()
    eps = np.arange(400) * 3.7e-4                    # eps_u = 0.1 is not on the path
    k = int(np.argmax(eps >= EU))
    bar.path(eps[:k])
    assert bar.break_step[0] == -1
    bar.path(eps[k:])
    assert bar.break_step[0] == k
    bar.path([0.0, 0.2])
    assert bar.break_step[0] == k


# --- law 1: damage ------------------------------------------------------------------------------------

def test_damage_law_unloads_to_the_origin():
    bar = OneBar(law=DAMAGE)
    assert bar.path(np.linspace(0.0, 0.06, 61))[-1] == pytest.approx(0.01, rel=REL)
    secant = 0.01 / 0.06
    for e in (0.05, 0.03, 0.001):
        assert bar.strain(e) == pytest.approx(secant * e, rel=REL)
    assert bar.strain(0.0) == 0.0
    assert bar.strain(-0.02) == pytest.approx(-0.02, rel=REL)   # full stiffness in compression
    assert bar.eps_hist[0] == pytest.approx(0.06, rel=REL)
    bar.path([0.12])
    assert bar.strain(0.05) == 0.0 and bar.break_step[0] >= 0


# --- energy: rupture dissipates G_f A* (eq. 6) ----------------------------------------------------------

def _calibrated_bar(kind, law):
    m = preset("core")
    c = calibrate(m, 1e-3)
    if kind == "normal":
        L0, A, eu, A_star = c.L_normal, c.A_normal, c.eps_u_normal, c.A_star_normal
    else:
        L0, A, eu, A_star = c.L_diagonal, c.A_diagonal, c.eps_u_diagonal, c.A_star_diagonal
    return OneBar(L0=L0, EA=m.E * A, eps_p=c.eps_p, eps_u=eu, law=law), m.Gf * A_star


@pytest.mark.parametrize("law", [RESIDUAL, DAMAGE])
@pytest.mark.parametrize("kind", ["normal", "diagonal"])
def test_rupture_dissipates_Gf_times_fracture_area(kind, law):
    bar, GfA = _calibrated_bar(kind, law)
    ep, eu, L0, EA = bar.eps_p[0], bar.eps_u[0], bar.L0[0], bar.EA[0]
    assert 0.5 * EA * ep * eu * L0 == pytest.approx(GfA, rel=REL)   # eq. 6 with eqs. 11-13
    # s(eps) is linear between grid points (eps_p, eps_u on the grid): the trapezoid is exact.
    eps = np.unique(np.concatenate([np.linspace(0, 1.2 * eu, 241), [ep, eu]]))
    s = bar.path(eps)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(eps))]) * EA * L0
    assert work[-1] == pytest.approx(GfA, rel=1e-6)
    elastic, dissipated = bar.energies(eps[-1])
    assert dissipated == pytest.approx(GfA, rel=REL)
    assert elastic == 0.0


@pytest.mark.parametrize("law", [RESIDUAL, DAMAGE])
def test_work_equals_elastic_plus_dissipated_along_the_path(law):
    # bar_energies at every point of a monotonic path: W = E_el + D (first law for one bar).
    # The kinks eps_p and eps_u are grid points, so the trapezoid rule is exact up to round-off.
    bar, _ = _calibrated_bar("normal", law)
    ep, eu, L0, EA = bar.eps_p[0], bar.eps_u[0], bar.L0[0], bar.EA[0]
    eps = np.unique(np.concatenate([np.linspace(0, 1.1 * eu, 221), [ep, eu]]))
    work = 0.0
    s_prev, e_prev = 0.0, 0.0
    for e in eps[1:]:
        s = bar.strain(e)
        work += 0.5 * (s + s_prev) * (e - e_prev) * EA * L0
        s_prev, e_prev = s, e
        el, dis = bar.energies(e)
        assert el + dis == pytest.approx(work, rel=1e-9, abs=1e-12 * 0.5 * EA * ep * eu * L0)


# --- Numba vs NumPy parity and properties on random lattices ----------------------------------------------

def random_case(rng, law, shape=None):
    """A random lattice, random positions (strains about +-0.15), random laws and histories."""
    shape = shape or tuple(int(v) for v in rng.integers(1, 5, size=3))
    lat = cubic_lattice(shape, 1e-3)
    n = lat.n_bars
    x = lat.X + rng.normal(scale=0.06e-3, size=lat.X.shape)
    eps_p = rng.uniform(0.01, 0.03, n)
    eps_u = eps_p * rng.uniform(1.2, 6.0, n)
    hist = rng.uniform(0, 1.0, n) * (eps_u if law == RESIDUAL else 1.5 * eps_u)
    hist[rng.random(n) < 0.3] = 0.0
    EA = rng.uniform(1.0, 10.0, n)
    return lat, x, EA, eps_p, eps_u, hist


def kernel(lat, x, EA, eps_p, eps_u, hist, law, n_chunks=1, step=7):
    """The kernel from a consistent state: a bar whose history already reached eps_u broke
    at an earlier step (3) and keeps it."""
    h = hist.copy()
    brk = np.where(hist >= eps_u, 3, -1).astype(np.int64)
    f = kernels.bar_forces(x, lat.bars, lat.rest_length, EA, eps_p, eps_u, h, brk, step, law, n_chunks)
    return f, h, brk


@pytest.mark.parametrize("law", [RESIDUAL, DAMAGE])
def test_numba_and_numpy_bar_forces_agree(law):
    rng = np.random.default_rng(7 + law)
    for trial in range(6):
        lat, x, EA, eps_p, eps_u, hist = random_case(rng, law)
        f_ref, h_ref = bar_forces_ref(x, lat.bars, lat.rest_length, EA, eps_p, eps_u, hist, law)
        for n_chunks in (1, 3):
            f, h, brk = kernel(lat, x, EA, eps_p, eps_u, hist, law, n_chunks)
            scale = np.abs(f_ref).max()
            assert np.abs(f - f_ref).max() <= REL * scale
            assert np.allclose(h, h_ref, rtol=REL, atol=0)
            assert np.array_equal(brk >= 0, h_ref >= eps_u)
            assert np.array_equal(brk == 3, hist >= eps_u)
            assert np.all(brk[(brk >= 0) & (hist < eps_u)] == 7)
            assert np.any(brk == 7)


@pytest.mark.parametrize("law", [RESIDUAL, DAMAGE])
def test_every_count_of_bars_agrees_with_numpy(law):
    """The plain loop takes four bars at a time and then the rest: counts 0-9 cover both parts."""
    rng = np.random.default_rng(23 + law)
    lat, x, EA, eps_p, eps_u, hist = random_case(rng, law, shape=(2, 2, 1))
    for n in range(10):
        bars, L0 = lat.bars[:n], lat.rest_length[:n]
        f_ref, h_ref = bar_forces_ref(x, bars, L0, EA[:n], eps_p[:n], eps_u[:n], hist[:n], law)
        h, brk = hist[:n].copy(), np.full(n, -1, np.int64)
        f = kernels.bar_forces(x, bars, L0, EA[:n], eps_p[:n], eps_u[:n], h, brk, 7, law)
        assert np.abs(f - f_ref).max(initial=0.0) <= REL * np.abs(f_ref).max(initial=0.0)
        assert np.allclose(h, h_ref, rtol=REL, atol=0)


@pytest.mark.parametrize("law", [RESIDUAL, DAMAGE])
def test_internal_forces_sum_to_zero(law):
    rng = np.random.default_rng(11)
    lat, x, EA, eps_p, eps_u, hist = random_case(rng, law, shape=(4, 3, 3))
    f, _, _ = kernel(lat, x, EA, eps_p, eps_u, hist, law, n_chunks=2)
    assert np.abs(f.sum(axis=0)).max() <= 1e-13 * np.abs(f).sum()
    # Moments too: the bar forces are central (along the bar).
    assert np.abs(np.cross(x, f).sum(axis=0)).max() <= 1e-13 * (np.abs(f).sum() * np.abs(x).max())


def test_rigid_motion_gives_zero_force():
    rng = np.random.default_rng(3)
    lat = cubic_lattice((3, 3, 2), 1e-3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    R = q * np.sign(np.linalg.det(q))                 # a proper rotation, large angle
    x = lat.X @ R.T + np.array([0.3, -1.0, 2.0])
    n = lat.n_bars
    EA = np.full(n, 1e3)
    for law in (RESIDUAL, DAMAGE):
        f, h, brk = kernel(lat, np.ascontiguousarray(x), EA, np.full(n, 0.02), np.full(n, 0.1),
                           np.zeros(n), law)
        # Round-off of lengths ~1e-16 L gives forces ~1e-16 EA; 1e-10 EA leaves a wide margin.
        assert np.abs(f).max() <= 1e-10 * 1e3
        assert np.all(brk == -1)


@pytest.mark.parametrize("law", [RESIDUAL, DAMAGE])
def test_history_never_decreases_and_force_stays_under_the_envelope(law):
    rng = np.random.default_rng(2024 + law)
    n = 500
    many = OneBarArray(n, rng, law)
    for _ in range(300):
        eps = many.eps + rng.normal(scale=0.01, size=n)
        old = many.eps_hist.copy()
        s = many.strain(eps)
        # Law 0 recomputes eps_r as eps - (eps - eps_r) when unloading, which can lose one ulp
        # of eps (found by this test); anything larger would be a real decrease.
        ulp = np.spacing(np.maximum(np.abs(eps), old))
        assert np.all(many.eps_hist >= old - ulp)
        soft = many.eps_p * (many.eps_u - eps) / (many.eps_u - many.eps_p)
        env = np.where(eps <= many.eps_p, eps, np.clip(soft, 0, None))
        assert np.all(s <= env + 1e-15)               # never above the envelope (both laws)
        assert np.all(s[eps >= many.eps_u] <= 0.0)  # no tension beyond eps_u
        if law == RESIDUAL:
            assert np.all(many.eps_hist <= many.eps_u)


class OneBarArray:
    """n independent bars along x (node 2i to 2i+1), driven by a strain per bar."""

    def __init__(self, n, rng, law):
        self.n, self.law = n, law
        self.bars = np.arange(2 * n, dtype=np.int64).reshape(n, 2)
        self.L0 = np.full(n, 1e-3)
        self.EA = np.ones(n)
        self.eps_p = rng.uniform(0.01, 0.03, n)
        self.eps_u = self.eps_p * rng.uniform(1.5, 6.0, n)
        self.eps_hist = np.zeros(n)
        self.brk = np.full(n, -1, np.int64)
        self.eps = np.zeros(n)

    def strain(self, eps):
        self.eps = eps
        x = np.zeros((2 * self.n, 3))
        x[1::2, 0] = self.L0 * (1 + eps)
        f = kernels.bar_forces(x, self.bars, self.L0, self.EA, self.eps_p, self.eps_u, self.eps_hist, self.brk, 0,
                               self.law, n_chunks=2)
        return f[1::2, 0] / self.EA
