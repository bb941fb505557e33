"""Unit tests of the bar-law calibration (paper Section 2, eqs. 1-2, 6-7, 11-16; Table 1).

Every expected value is derived by hand from the equations, written here as the arithmetic that
gives it, with its tolerance. Numbers of the paper's Table 1 (Section 4.2) and Section 5.1.2.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from ldem.errors import CalibrationError, InputError
from ldem.model.materials import (
    C_A_DEFAULT,
    Material,
    bar_strains,
    calibrate,
    crushing_strains,
    delta,
    diagonal_area,
    fracture_areas,
    normal_area,
    preset,
)

L = 1e-3  # module size of the paper's lattice [m] (Section 5.1.2)
L_D = math.sqrt(3.0) / 2.0 * L  # diagonal bar length [m]
REL = 1e-12  # closed forms evaluated in floating point

# Table 1, SI units.
CORE = dict(E=28e6, nu=0.30, rho=40.0, Gf=133.0, sigma_p=0.7e6)
GLUE = dict(E=162e6, nu=0.25, rho=1500.0, Gf=3324.0, sigma_p=13e6)


def core(**kw) -> Material:
    return Material(name="core", **{**CORE, **kw})


def glue(**kw) -> Material:
    return Material(name="glue", **{**GLUE, **kw})


# --- eqs. 1-2: bar areas ------------------------------------------------------------------------

def test_normal_and_diagonal_areas_for_nu_quarter():
    # nu = 1/4: A_n = L^2 / 2.5; delta = 2.25 / 2 = 1.125; A_d = (2/sqrt 3) 1.125 A_n.
    assert normal_area(0.25, L) == pytest.approx(0.4e-6, rel=REL)
    assert delta(0.25) == pytest.approx(1.125, rel=REL)
    assert diagonal_area(0.25, L) == pytest.approx(0.9e-6 / math.sqrt(3.0), rel=REL)


def test_normal_and_diagonal_areas_for_nu_030():
    # nu = 0.3: A_n = L^2 / 2.6; delta = 2.7 / 1.6 = 1.6875.
    assert normal_area(0.30, L) == pytest.approx(1e-6 / 2.6, rel=REL)
    assert delta(0.30) == pytest.approx(1.6875, rel=REL)
    assert diagonal_area(0.30, L) == pytest.approx(2 / math.sqrt(3) * 1.6875 * 1e-6 / 2.6, rel=REL)


@pytest.mark.parametrize("nu", [0.0, 0.1, 0.2, 0.25, 0.3, 1 / 3, 0.45])
def test_normal_area_equals_legacy_delta_form(nu):
    # (9 + 8 delta) / (18 + 24 delta) = 36 / (72 (1 + nu)) after multiplying by (4 - 8 nu).
    d = 9 * nu / (4 - 8 * nu)
    assert normal_area(nu, L) == pytest.approx((9 + 8 * d) / (18 + 24 * d) * L**2, rel=REL)


def test_areas_scale_with_square_of_module_size():
    assert normal_area(0.25, 3 * L) == pytest.approx(9 * normal_area(0.25, L), rel=REL)
    assert diagonal_area(0.25, 3 * L) == pytest.approx(9 * diagonal_area(0.25, L), rel=REL)


# --- eqs. 15-16 and 12: K_c, d_eq, s, eps_p -------------------------------------------------------

def test_toughness_is_sqrt_of_fracture_energy_times_modulus():
    cal = calibrate(core(), L)
    assert cal.Kc == pytest.approx(math.sqrt(133.0 * 28e6), rel=REL)  # 0.0610 MPa m^0.5
    assert cal.Kc == pytest.approx(0.0610e6, rel=1e-3)


def test_equivalent_length_is_toughness_over_strength_squared():
    # d_eq = s^2 R_e = K_c^2 / sigma_p^2 = G_f E / sigma_p^2 = 133 * 28e6 / 0.49e12 = 7.6 mm.
    assert calibrate(core(), L).d_eq == pytest.approx(7.6e-3, rel=REL)
    assert calibrate(glue(), L).d_eq == pytest.approx(3324 * 162e6 / 13e6**2, rel=REL)


def test_characteristic_size_cancels_out_of_d_eq_but_sets_s():
    a, b = calibrate(core(Re=0.010), L), calibrate(core(Re=0.100), L)
    assert a.d_eq == pytest.approx(b.d_eq, rel=REL)
    # s = K_c / (sigma_p sqrt(R_e)); s^2 R_e = d_eq.
    assert a.s == pytest.approx(math.sqrt(133 * 28e6) / (0.7e6 * math.sqrt(0.010)), rel=REL)
    assert b.s == pytest.approx(a.s / math.sqrt(10.0), rel=REL)
    assert a.s**2 * 0.010 == pytest.approx(a.d_eq, rel=REL)
    assert math.isnan(calibrate(core(), L).s)  # no R_e: s is undefined


@pytest.mark.parametrize("mat, eps_p", [(core, 0.7 / 28), (glue, 13 / 162)])
def test_critical_strain_is_strength_over_modulus_in_the_chain(mat, eps_p):
    # eps_p = sqrt(G_f / (d_eq E)) with d_eq = G_f E / sigma_p^2 gives sigma_p / E.
    assert calibrate(mat(), L).eps_p == pytest.approx(eps_p, rel=REL)


def test_given_toughness_overrides_the_chain():
    # The paper's K_c = 0.0651 MPa m^0.5 gives its d_eq = (0.0651 / 0.7)^2 = 8.649 mm (paper 8.64).
    cal = calibrate(core(Kc=0.0651e6, Re=0.010), L)
    assert cal.Kc == 0.0651e6
    assert cal.d_eq == pytest.approx((0.0651 / 0.7) ** 2, rel=REL)
    assert cal.s == pytest.approx(0.0651 / 0.7 / 0.1, rel=REL)  # 0.93, as the paper
    assert cal.eps_p == pytest.approx(math.sqrt(133 / ((0.0651 / 0.7) ** 2 * 28e6)), rel=REL)


def test_given_equivalent_length_overrides_the_chain():
    cal = calibrate(core(d_eq=0.00864, Re=0.010, Kc=1.0e6), L)
    assert cal.d_eq == 0.00864
    assert cal.s == pytest.approx(math.sqrt(0.864), rel=REL)  # s = sqrt(d_eq / R_e), eq. 16
    assert cal.eps_p == pytest.approx(math.sqrt(133 / (0.00864 * 28e6)), rel=REL)  # 0.02345
    # without sigma_p the material is still complete
    assert calibrate(core(sigma_p=None, d_eq=0.00864), L).d_eq == 0.00864


# --- eqs. 7 and 13: eps_u, the two conventions of A*_i ---------------------------------------------

def test_ultimate_strain_of_eq_13_legacy():
    # legacy: A*_n / A_n = (3/22) 2 (1 + nu) = 7.8 / 22 for nu = 0.3, same ratio on diagonals.
    r = 3 / 22 * 2.6
    cal = calibrate(core(), L)
    assert cal.eps_u_normal == pytest.approx(0.025 * 7.6e-3 * r * 2 / L, rel=REL)  # 0.1347
    assert cal.eps_u_diagonal == pytest.approx(0.025 * 7.6e-3 * r * 2 / L_D, rel=REL)  # 0.1556
    assert cal.area_ratio_normal == pytest.approx(r, rel=REL)
    assert cal.area_ratio_diagonal == pytest.approx(r, rel=REL)


def test_bar_strains_on_arrays_of_fracture_energy():
    Gf = np.array([100.0, 133.0, 400.0])
    eps_p, eps_u = bar_strains(Gf, 7.6e-3, 28e6, 0.35, L)
    assert eps_p.shape == (3,)
    np.testing.assert_allclose(eps_p, np.sqrt(Gf / (7.6e-3 * 28e6)), rtol=REL)
    np.testing.assert_allclose(eps_u, eps_p * 7.6e-3 * 0.35 * 2 / L, rtol=REL)


@pytest.mark.parametrize("mat", [core, glue])
def test_legacy_diagonal_over_normal_ultimate_strain_is_two_over_sqrt3(mat):
    cal = calibrate(mat(), L, "legacy")
    assert cal.eps_u_diagonal / cal.eps_u_normal == pytest.approx(2 / math.sqrt(3), rel=REL)


@pytest.mark.parametrize("nu", [0.20, 0.25, 0.30])
def test_text_convention_fracture_area_is_3_22_of_bar_length_squared(nu):
    a_n, a_d = fracture_areas(nu, L, "text")
    assert a_n == pytest.approx(3 / 22 * L**2, rel=REL)
    assert a_d == pytest.approx(3 / 22 * L_D**2, rel=REL)  # = (3/22)(3/4) L^2


@pytest.mark.parametrize("nu", [0.20, 0.25, 0.30])
def test_legacy_convention_keeps_area_ratio_equal_on_both_kinds(nu):
    a_n, a_d = fracture_areas(nu, L, "legacy")
    assert a_n == pytest.approx(3 / 22 * L**2, rel=REL)
    assert a_d / diagonal_area(nu, L) == pytest.approx(3 / 22 * 2 * (1 + nu), rel=REL)


def test_text_convention_ultimate_strain_ratio():
    # eps_u_d / eps_u_n = (A*_d / A_d)(L / L_d) / (A*_n / A_n) = 0.75 / delta (0.444 for nu = 0.3).
    cal = calibrate(core(), L, "text")
    assert cal.eps_u_diagonal / cal.eps_u_normal == pytest.approx(0.75 / 1.6875, rel=REL)


def test_unknown_fracture_area_convention_is_an_input_error():
    with pytest.raises(InputError, match="fracture_area"):
        calibrate(core(), L, "paper")


@pytest.mark.parametrize("convention", ["legacy", "text"])
@pytest.mark.parametrize("mat", [core, glue])
def test_one_bar_taken_to_rupture_dissipates_Gf_times_fracture_area(mat, convention):
    # Eq. 6: area of the OAB triangle times the bar length, 0.5 E A_i eps_p eps_u L_i = G_f A*_i.
    m = mat()
    c = calibrate(m, L, convention)
    for A, A_star, L_i, eps_u in [(c.A_normal, c.A_star_normal, c.L_normal, c.eps_u_normal),
                                  (c.A_diagonal, c.A_star_diagonal, c.L_diagonal, c.eps_u_diagonal)]:
        work = 0.5 * m.E * A * c.eps_p * eps_u * L_i
        assert work == pytest.approx(m.Gf * A_star, rel=1e-12)


def test_c_A_is_three_twentysecond():
    assert C_A_DEFAULT == 3 / 22


# --- eq. 14: the largest module size ----------------------------------------------------------------

def test_largest_module_size_works_and_one_percent_more_fails():
    # eps_u_n >= eps_p  <=>  L <= 2 d_eq (A*_n / A_n) = 2 * 7.6 mm * 7.8 / 22 = 5.389 mm (legacy);
    # the diagonal bound is 2/sqrt(3) larger, so the normal bar governs.
    L_max = 2 * 7.6e-3 * 7.8 / 22
    assert calibrate(core(), L).max_spacing == pytest.approx(L_max, rel=1e-12)
    cal = calibrate(core(), L_max)
    assert cal.eps_u_normal == pytest.approx(cal.eps_p, rel=1e-12)
    calibrate(core(), calibrate(core(), L).max_spacing)  # the size the code reports also works
    with pytest.raises(CalibrationError) as err:
        calibrate(core(), 1.01 * L_max)
    msg = str(err.value)
    assert "core" in msg
    assert "d_eq = 0.0076 m" in msg
    assert "0.005389 m" in msg


def test_largest_module_size_of_glue():
    # 2 d_eq (3/22)(2.5) with d_eq = 3324 * 162e6 / 13e6^2 = 3.186 mm: 2.172 mm.
    L_max = 2 * (3324 * 162e6 / 13e6**2) * 7.5 / 22
    assert calibrate(glue(), L).max_spacing == pytest.approx(L_max, rel=1e-12)
    assert L_max == pytest.approx(2.172e-3, rel=1e-3)
    with pytest.raises(CalibrationError, match="glue"):
        calibrate(glue(), 1.01 * L_max)


def test_text_convention_largest_module_size_is_set_by_diagonal():
    # text, nu = 0.3: A*_d / A_d = (3/22)(3/4) / ((2/sqrt 3) delta / 2.6); bound 2 d_eq r_d L / L_d.
    r_d = 3 / 22 * 0.75 / (2 / math.sqrt(3) * 1.6875 / 2.6)
    L_max = 2 * 7.6e-3 * r_d * 2 / math.sqrt(3)
    assert calibrate(core(), L, "text").max_spacing == pytest.approx(L_max, rel=1e-12)


def test_material_without_fracture_energy_cannot_be_calibrated():
    with pytest.raises(CalibrationError, match="skin"):
        calibrate(preset("skin"), L)


def test_non_positive_spacing_is_an_input_error():
    with pytest.raises(InputError, match="spacing"):
        calibrate(core(), 0.0)


# --- warnings and input errors ------------------------------------------------------------------------

@pytest.mark.parametrize("nu", [0.15, 0.35])
def test_poisson_ratio_outside_020_030_warns(nu):
    with pytest.warns(UserWarning, match=f"nu = {nu}"):
        calibrate(core(nu=nu), L)


@pytest.mark.parametrize("nu", [0.20, 0.25, 0.30])
def test_poisson_ratio_inside_020_030_does_not_warn(nu):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        calibrate(core(nu=nu), L)


@pytest.mark.parametrize("field, value", [("E", -28e6), ("nu", 0.5), ("nu", 0.7), ("Gf", -80.0),
                                          ("rho", 0.0), ("sigma_p", -1.0), ("Re", -0.01),
                                          ("d_eq", 0.0), ("Kc", -1.0), ("E", float("nan"))])
def test_invalid_field_raises_input_error_naming_the_key(field, value):
    with pytest.raises(InputError) as err:
        core(**{field: value})
    assert f"materials.core.{field} = " in str(err.value)


def test_fracturing_material_needs_strength_or_equivalent_length():
    with pytest.raises(InputError) as err:
        core(sigma_p=None)
    assert "materials.core.sigma_p" in str(err.value)


def test_all_problems_are_reported_at_once():
    with pytest.raises(InputError) as err:
        core(E=-1.0, Gf=-1.0)
    assert len(err.value.problems) == 2


# --- presets -------------------------------------------------------------------------------------------

def test_presets_hold_table_1():
    for name, table in [("core", CORE), ("glue", GLUE)]:
        m = preset(name)
        assert {k: getattr(m, k) for k in table} == table
    skin = preset("skin")
    assert (skin.E, skin.nu, skin.rho, skin.Gf) == (7000e6, 0.33, 1300.0, None)
    with pytest.raises(InputError, match="preset"):
        preset("steel")


# --- crushing (docs/calibration.md, "Crushing") --------------------------------------------------------

def test_crushing_strains_are_the_bar_strains_of_uniaxial_stress_sigma_c():
    # Uniaxial stress sigma along z: eps_zz = sigma / E, eps_xx = eps_yy = -nu sigma / E; a
    # normal bar along z takes eps_zz, a diagonal (1, 1, 1) / sqrt(3) the mean of the three.
    m = Material("foam", E=28e6, nu=0.30, rho=40.0, Gf=133.0, sigma_p=0.7e6, sigma_c=0.5e6)
    normal, diagonal = crushing_strains(m)
    assert normal == pytest.approx(0.5e6 / 28e6, rel=1e-15)
    assert diagonal == pytest.approx((1.0 - 2 * 0.30) / 3 * 0.5e6 / 28e6, rel=1e-15)
    # At those strains the stress of a lattice module (eqs. 1-2) is sigma_c: the normal bars
    # carry E eps_c,n / (1 + nu), the diagonals (4 delta / 3) E eps_c,d / (1 + nu).
    sigma = m.E * normal / (1 + m.nu) + 4 * delta(m.nu) / 3 * m.E * diagonal / (1 + m.nu)
    assert sigma == pytest.approx(m.sigma_c, rel=1e-14)


def test_crushable_lattice_bars_get_their_kind_strains_and_others_none():
    from ldem.model.lattice import cubic_lattice
    from ldem.model.bars import lattice_bars

    foam = Material(**{**preset("core").__dict__, "sigma_c": 0.5e6, "densification_strain": 0.6})
    lat = cubic_lattice((2, 1, 2), 1e-3)
    cells = np.array([0, 0, 1, 1])[: lat.n_cells]
    bars = lattice_bars(lat, cells, (foam, preset("glue")))
    normal, diagonal = crushing_strains(foam)
    on = bars.material_id == 0
    assert np.all(bars.eps_c[on & (bars.kind == 0)] == normal)
    assert np.all(np.isinf(bars.eps_c[on & (bars.kind == 1)]))     # diagonals crush by their module only
    # the module criterion: each foam module's eight diagonals, none of the glue's; its edges
    # and centre links with the module's share of their force
    cm = bars.modules
    d = cm.diagonals
    assert d.shape == (int(np.sum(cells == 0)), 8) and np.all(cm.eps_c == diagonal)
    assert np.all(cm.sigma_c == foam.sigma_c) and np.allclose(cm.volume, 1e-9, rtol=1e-12)
    assert np.all(bars.material_id[d] == 0) and np.all(bars.kind[d] == 1)
    has = cm.normals >= 0
    assert np.all(bars.kind[cm.normals[has]] == 0) and has.sum(axis=1).max() <= 18
    assert np.all((cm.share[has] > 0) & (cm.share[has] <= 1)) and np.all(cm.share[~has] == 0)
    assert np.all(bars.eps_c_uniaxial()[on & (bars.kind == 1)] == diagonal)
    assert np.all(bars.eps_d[on] == 0.6)
    assert np.all(np.isinf(bars.eps_c[~on])) and np.all(np.isinf(bars.eps_d[~on]))
    plain = lattice_bars(lat, cells, (preset("core"), preset("glue")))
    assert not plain.crushes and plain.eps_c is None


def test_crushing_keys_need_each_other_and_a_plateau():
    with pytest.raises(InputError, match=r"materials.x.densification_strain = 0.5: needs materials.x.sigma_c"):
        Material("x", E=28e6, nu=0.3, rho=40.0, densification_strain=0.5)
    with pytest.raises(InputError, match=r"must be > sigma_c / E = 0.01786"):
        Material("x", E=28e6, nu=0.3, rho=40.0, sigma_c=0.5e6, densification_strain=0.01)
    with pytest.raises(InputError, match=r"materials.x.sigma_c = 0.0 Pa: must be > 0"):
        Material("x", E=28e6, nu=0.3, rho=40.0, sigma_c=0.0)
