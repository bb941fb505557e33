"""Unit and property tests of the compressive branch of the bar law (crushing; ldem.kernels.bars).

Hand-derived points use eps_p = 0.02, eps_u = 0.10 in tension (as tests/unit/test_bars.py) and
eps_c = 0.01, densification eps_d = 0.05 in compression (s = force / EA): the plateau is
s = -0.01 for -0.05 <= eps <= -0.01 on first loading, s = eps + 0.04 below -0.05. Tolerances:
1e-12 relative on closed forms and on Numba/NumPy parity (same arithmetic); 1e-9 on the
trapezoid integral of F du (exact for the piecewise-linear path with its kinks on the grid).
"""

from __future__ import annotations

import numpy as np
import pytest

from ldem.kernels.bars import DAMAGE, RESIDUAL, bar_energies, crushing_energies
from ldem.kernels.reference import bar_forces_ref
from tests.support import kernels
from tests.unit.test_bars import random_case as plain_case

EP, EU, EC, ED = 0.02, 0.10, 0.01, 0.05
REL = 1e-12


class CrushBar:
    """A bar from the origin along x, driven by its strain, with a compressive plateau."""

    def __init__(self, law=RESIDUAL, eps_d=np.inf, L0=1e-3, EA=1.0):
        self.bars = np.array([[0, 1]], np.int64)
        self.L0, self.EA = np.array([L0]), np.array([EA])
        self.eps_p, self.eps_u = np.array([EP]), np.array([EU])
        self.eps_c, self.eps_d = np.array([EC]), np.array([eps_d])
        self.hist, self.crush = np.zeros(1), np.zeros(1)
        self.brk = np.full(1, -1, np.int64)
        self.law = law

    def x(self, eps):
        return np.array([[0.0, 0.0, 0.0], [self.L0[0] * (1.0 + eps), 0.0, 0.0]])

    def strain(self, eps):
        f = kernels.bar_forces(self.x(eps), self.bars, self.L0, self.EA, self.eps_p, self.eps_u, self.hist,
                               self.brk, 0, self.law, crush=self.crush, eps_c=self.eps_c, eps_d=self.eps_d)
        return f[1, 0] / self.EA[0]

    def path(self, eps_values):
        return np.array([self.strain(e) for e in eps_values])

    def energies(self, eps):
        return crushing_energies(self.x(eps), self.bars, self.L0, self.EA, self.eps_p, self.eps_u, self.hist,
                                 self.law, self.crush, self.eps_c, self.eps_d)


@pytest.mark.parametrize("law", [RESIDUAL, DAMAGE])
def test_elastic_then_plateau_then_unloading_with_EA(law):
    bar = CrushBar(law)
    assert bar.strain(-0.005) == pytest.approx(-0.005, rel=REL)           # elastic
    assert bar.crush[0] == 0.0
    s = bar.path(np.linspace(-0.005, -0.03, 26))
    assert np.allclose(s[5:], -EC, rtol=REL)                               # the plateau from eps = -eps_c
    assert bar.crush[0] == pytest.approx(-0.03 + EC, rel=REL)              # plastic strain eps + eps_c
    for e in (-0.025, -0.02, -0.01):                                       # unloading with EA
        assert bar.strain(e) == pytest.approx(e + 0.02, rel=REL)
    assert bar.crush[0] == pytest.approx(-0.02, rel=REL)                   # kept


def test_tension_is_measured_from_the_crushed_length():
    bar = CrushBar()
    bar.path(np.linspace(0.0, -0.03, 31))                                  # eps_pc = -0.02
    assert bar.strain(-0.02) == pytest.approx(0.0, abs=1e-15)              # unloaded at the crushed length
    assert bar.strain(-0.01) == pytest.approx(0.01, rel=1e-10)             # elastic tension from it
    assert bar.strain(0.0) == pytest.approx(EP, rel=1e-10)                 # the peak at eps - eps_pc = eps_p
    e = 0.04                                                               # softening at eps - eps_pc = 0.06
    assert bar.strain(e) == pytest.approx(EP * (EU - 0.06) / (EU - EP), rel=1e-10)
    assert bar.hist[0] == pytest.approx(0.06 - 0.01, rel=1e-10)            # residual strain from the crushed length


def test_a_broken_bar_stays_broken_after_crushing():
    bar = CrushBar()
    bar.path(np.linspace(0.0, 0.12, 121))
    assert bar.hist[0] == EU and bar.brk[0] >= 0
    bar.path(np.linspace(0.12, -0.05, 171))            # closes back past L0 (1 + eps_u), then crushes
    assert bar.strain(-0.05) == pytest.approx(-EC, rel=REL)
    for e in (0.0, 0.05, 0.2):
        assert bar.strain(e) <= 0.0                    # no tension ever again


def test_densification_returns_the_stiffness_EA():
    bar = CrushBar(eps_d=ED)
    s = bar.path(np.linspace(0.0, -0.08, 81))
    eps = np.linspace(0.0, -0.08, 81)
    assert np.allclose(s[(eps <= -EC) & (eps >= -ED)], -EC, rtol=REL)
    dense = eps < -ED - 1e-12
    assert np.allclose(s[dense], eps[dense] + ED - EC, rtol=1e-10)
    assert bar.crush[0] == pytest.approx(-ED + EC, rel=1e-10)             # no plastic strain once dense
    assert bar.strain(-0.07) == pytest.approx(-0.07 + ED - EC, rel=1e-10)  # unloading with EA
    assert bar.strain(-0.04) == pytest.approx(-0.04 + ED - EC, rel=1e-10)


@pytest.mark.parametrize("law", [RESIDUAL, DAMAGE])
def test_work_equals_elastic_plus_dissipated_through_crushing_and_cracking(law):
    # Compress onto the plateau, unload, pull to the softening branch, compress again:
    # W = E_el + D_fracture + D_crushing at every point (first law for one bar).
    bar = CrushBar(law, EA=2.0)
    legs = [np.linspace(0, -0.04, 41), np.linspace(-0.04, 0.05, 91), np.linspace(0.05, -0.06, 111)]
    eps = np.concatenate([legs[0], legs[1][1:], legs[2][1:]])
    work, s_prev = 0.0, 0.0
    for e_prev, e in zip(eps[:-1], eps[1:]):
        s = bar.strain(e)
        work += 0.5 * (s + s_prev) * (e - e_prev) * bar.EA[0] * bar.L0[0]
        s_prev = s
        el, frac, crush = bar.energies(e)
        assert el + frac + crush == pytest.approx(work, rel=1e-9, abs=1e-15)
    assert crush > 0.0 and frac > 0.0


# --- parity, and the plain law unchanged -----------------------------------------------------------------

def random_case(rng, law):
    """test_bars' random lattice and laws, with random plastic strains, yield and densification
    strains (some bars without either)."""
    lat, x, EA, eps_p, eps_u, hist = plain_case(rng, law)
    n = lat.n_bars
    crush = -rng.uniform(0, 0.05, n) * (rng.random(n) < 0.5)
    eps_c = np.where(rng.random(n) < 0.8, rng.uniform(0.002, 0.02, n), np.inf)
    eps_d = np.where(rng.random(n) < 0.5, rng.uniform(0.03, 0.1, n), np.inf)
    return lat, x, EA, eps_p, eps_u, hist, crush, eps_c, eps_d


@pytest.mark.parametrize("law", [RESIDUAL, DAMAGE])
def test_numba_and_numpy_crushing_forces_agree(law):
    rng = np.random.default_rng(31 + law)
    for trial in range(6):
        lat, x, EA, ep, eu, hist, crush, ec, ed = random_case(rng, law)
        f_ref, h_ref, c_ref = bar_forces_ref(x, lat.bars, lat.rest_length, EA, ep, eu, hist, law, crush, ec, ed)
        for n_chunks in (1, 3):
            h, c, brk = hist.copy(), crush.copy(), np.full(lat.n_bars, -1, np.int64)
            f = kernels.bar_forces(x, lat.bars, lat.rest_length, EA, ep, eu, h, brk, 7, law, n_chunks,
                                   crush=c, eps_c=ec, eps_d=ed)
            assert np.abs(f - f_ref).max() <= REL * np.abs(f_ref).max()
            assert np.allclose(h, h_ref, rtol=REL, atol=0)
            assert np.allclose(c, c_ref, rtol=REL, atol=1e-300)
            assert np.all(c <= crush)                 # the plastic strain never increases


@pytest.mark.parametrize("law", [RESIDUAL, DAMAGE])
def test_without_crushing_the_law_is_bit_identical(law):
    # eps_c = inf for every bar runs the crushing loop; it gives the plain law's numbers exactly.
    rng = np.random.default_rng(5 + law)
    lat, x, EA, ep, eu, hist, _, _, _ = random_case(rng, law)
    n = lat.n_bars
    h0, b0 = hist.copy(), np.full(n, -1, np.int64)
    f0 = kernels.bar_forces(x, lat.bars, lat.rest_length, EA, ep, eu, h0, b0, 3, law)
    h1, b1, c1 = hist.copy(), np.full(n, -1, np.int64), np.zeros(n)
    inf = np.full(n, np.inf)
    f1 = kernels.bar_forces(x, lat.bars, lat.rest_length, EA, ep, eu, h1, b1, 3, law, crush=c1, eps_c=inf, eps_d=inf)
    assert np.array_equal(f0, f1) and np.array_equal(h0, h1) and np.array_equal(b0, b1)
    assert np.all(c1 == 0.0)
    e0 = bar_energies(x, lat.bars, lat.rest_length, EA, ep, eu, h0, law)
    e1 = crushing_energies(x, lat.bars, lat.rest_length, EA, ep, eu, h1, law, c1, inf, inf)
    assert e1[2] == 0.0
    if law == RESIDUAL:     # in compression the damage law's secant energy 0.5 s eps is 0.5 s^2 to round-off
        assert e0 == e1[:2]
