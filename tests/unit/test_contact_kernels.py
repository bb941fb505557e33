"""The contact kernels (ldem.kernels.contact) against their NumPy references
(ldem.kernels.reference_contact) on random inputs, and hand-derived cases: the capsule's gap,
no force without penetration, Coulomb's cap at slip, the moment-free angle of a free body."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ldem.kernels.contact import (DISSIPATION, E_NORMAL, E_TANGENT, FX, FY, MOMENT, N_OUT, body_forces, capsule_gap,
                                  rigid_contact)
from ldem.kernels.reference_contact import body_forces_ref, capsule_gap_ref, rigid_contact_ref

GEOMETRIES = [np.array([0.0, 0.01]), np.array([0.008, 0.002])]      # a cylinder, a pad


def random_nodes(rng, n=40, spread=0.012):
    x = np.zeros((n, 3))
    x[:, :2] = rng.uniform(-spread, spread, (n, 2))
    x[:, 2] = rng.uniform(-1e-3, 1e-3, n)
    return x


@pytest.mark.parametrize("geometry", GEOMETRIES)
def test_capsule_gap_matches_reference(geometry):
    rng = np.random.default_rng(1)
    p = rng.uniform(-0.02, 0.02, (200, 2))
    c, th = np.array([0.001, -0.002]), 0.3
    g_ref, n_ref, s_ref = capsule_gap_ref(p, c, th, geometry)
    for i in range(len(p)):
        g, nx, ny, s = capsule_gap(p[i, 0], p[i, 1], c[0], c[1], math.cos(th), math.sin(th), *geometry)
        assert g == pytest.approx(g_ref[i], abs=1e-15)
        assert (nx, ny, s) == pytest.approx((n_ref[i, 0], n_ref[i, 1], s_ref[i]), abs=1e-13)


@pytest.mark.parametrize("geometry", GEOMETRIES)
@pytest.mark.parametrize("mu", [0.0, 0.3])
def test_body_forces_match_reference(geometry, mu):
    rng = np.random.default_rng(2)
    x = random_nodes(rng)
    ids = np.arange(len(x), dtype=np.int64)
    k = rng.uniform(1e5, 2e5, len(x))
    anchor = np.zeros((len(x), 4))
    held = rng.random(len(x)) < 0.5              # half the nodes carry a stick point from before
    anchor[held] = np.column_stack([rng.uniform(-0.01, 0.01, (held.sum(), 2)), rng.uniform(-1e-3, 1e-3, held.sum()),
                                    np.ones(held.sum())])
    centre, theta = np.array([0.0005, 0.0003]), 0.2
    f_ref, out_ref, new_ref = body_forces_ref(x, ids, k, mu, centre, theta, geometry, anchor)
    fc, out, a = np.zeros((len(x), 3)), np.zeros(N_OUT), anchor.copy()
    body_forces(x, ids, k, mu, centre, theta, geometry, a, fc, True, out)
    assert np.allclose(fc, f_ref, rtol=1e-12, atol=1e-12 * np.abs(f_ref).max())
    assert np.allclose(out, out_ref, rtol=1e-10, atol=1e-14)
    assert np.allclose(a, new_ref, rtol=1e-12, atol=1e-15)


def test_no_force_without_penetration():
    """Nodes at or outside the surface get exactly zero force and lose their stick points."""
    x = np.array([[0.0, 0.01, 0.0], [0.02, 0.0, 0.0], [0.0, -0.0100001, 0.0]])
    ids = np.arange(3, dtype=np.int64)
    anchor = np.ones((3, 4))
    fc, out = np.full((3, 3), 7.0), np.zeros(N_OUT)
    body_forces(x, ids, np.full(3, 1e6), 0.5, np.zeros(2), 0.0, GEOMETRIES[0], anchor, fc, True, out)
    assert np.all(fc == 0.0) and np.all(out == 0.0) and np.all(anchor[:, 3] == 0.0)


def test_penalty_force_and_energy_of_one_node():
    """A node 1 um inside a cylinder of 10 mm, k = 1e6 N/m: f = k g along the normal, E = k g^2 / 2."""
    x = np.array([[0.0, -0.009999, 0.0]])
    fc, out = np.zeros((1, 3)), np.zeros(N_OUT)
    body_forces(x, np.zeros(1, np.int64), np.array([1e6]), 0.0, np.zeros(2), 0.0, GEOMETRIES[0], np.zeros((1, 4)),
                fc, True, out)
    assert fc[0] == pytest.approx([0.0, -1.0, 0.0], abs=1e-9)
    assert out[E_NORMAL] == pytest.approx(0.5e6 * 1e-12, rel=1e-6)


def test_friction_sticks_then_slips_at_mu_fn():
    """A node pressed 1 um into the flat face of a pad (f_n = 1 N) and moved along the face: the
    tangential force is k d while k d < mu f_n (stick), then exactly mu f_n (slip), and the
    slip dissipates mu f_n times the slip's length."""
    k, mu, geometry = 1e6, 0.4, GEOMETRIES[1]
    anchor, fc, out = np.zeros((1, 4)), np.zeros((1, 3)), np.zeros(N_OUT)
    y = -geometry[1] + 1e-6                           # below the pad's lower face by 1 um inside
    ids = np.zeros(1, np.int64)
    dissipated, forces = 0.0, []
    for dx in np.linspace(0.0, 1e-6, 11):             # k dx from 0 to 1 N, the cap is 0.4 N
        x = np.array([[dx, y, 0.0]])
        body_forces(x, ids, np.array([k]), mu, np.zeros(2), 0.0, geometry, anchor, fc, True, out)
        forces.append(fc[0, 0])
        dissipated += out[DISSIPATION]
    forces = np.array(forces)
    assert fc[0, 1] == pytest.approx(-1.0, rel=1e-9)         # the normal force, down out of the pad
    assert np.allclose(forces[:5], -k * np.linspace(0, 1e-6, 11)[:5], rtol=1e-9, atol=1e-15)   # stick
    assert np.allclose(forces[5:], -mu * 1.0, rtol=1e-9)                                         # slip
    assert dissipated == pytest.approx(mu * 1.0 * (1e-6 - mu / k), rel=1e-6)
    assert out[E_TANGENT] == pytest.approx(0.5 * mu ** 2 / k, rel=1e-9)


def test_free_body_turns_to_zero_moment():
    """A pad pressed on a sloped row of nodes: turning freely it takes the angle with no moment
    (to MOMENT_TOLERANCE), the reference finds the same angle, a fixed pad has a moment."""
    geometry = GEOMETRIES[1]
    xs = np.linspace(-0.009, 0.009, 19)
    x = np.column_stack([xs, -geometry[1] + 2e-6 + 0.002 * xs, np.zeros(19)])
    ids = np.arange(19, dtype=np.int64)
    k = np.full(19, 1e6)
    fc, out = np.zeros((19, 3)), np.zeros(N_OUT)
    rigid_contact(x, ids, k, 0.0, np.zeros(2), 0.0, geometry, False, np.zeros((19, 4)), fc, out)
    fixed_moment = out[MOMENT]
    assert abs(fixed_moment) > 1e-6
    theta = rigid_contact(x, ids, k, 0.0, np.zeros(2), 0.0, geometry, True, np.zeros((19, 4)), fc, out)
    size = (geometry[0] + geometry[1]) * (abs(out[FX]) + abs(out[FY]))
    assert abs(out[MOMENT]) <= 1e-12 * size
    assert theta == pytest.approx(0.002, rel=0.05)            # it follows the slope of the row
    theta_ref, _, out_ref, _ = rigid_contact_ref(x, ids, k, 0.0, np.zeros(2), 0.0, geometry, True,
                                                 np.zeros((19, 4)))
    assert theta == pytest.approx(theta_ref, rel=1e-9)
    assert out[FY] == pytest.approx(out_ref[1], rel=1e-9)
