"""Quasi-static loading of the sandwich panels: the first bending frequency and the kinetic ramp.

References: Rayleigh's quotient with the static deflection shape against the Timoshenko-type
frequency of the simply supported sandwich beam (ldem.scenarios.sandwich.first_frequency);
for the ramp, E_kin / E_el = (v / (omega u))^2 of a motion in the static shape, which the
"kinetic" ramp holds at ``kinetic_ratio`` while its rate grows with the displacement.
"""

import numpy as np
import pytest

from ldem.io.results import read_history
from ldem.runner import execute, prepare
from ldem.scenarios.sandwich import SandwichParams, first_frequency, materials_of, rayleigh_frequency

#: Rayleigh's quotient with the static shape of a centrally loaded beam lies 0.7 % above the
#: exact first frequency in pure bending; with core shear and the overhangs a few per cent.
TOL_FREQUENCY = 0.03
#: the kinetic ratio in the growth phase: the design value within 50 % (higher modes of the
#: start and the core's local motion add to the static-shape motion), and below the issue's
#: 5 % from kinetic_from on.
TOL_RATIO = 0.5
RATIO_LIMIT = 0.05


@pytest.mark.parametrize("test", ["three_point", "four_point"])
def test_rayleigh_frequency_of_a_uniform_beam_matches_beam_theory(test):
    p = SandwichParams(type="sandwich_bending", test=test)
    mats = materials_of(p)
    skin, core, _ = mats
    x = np.linspace(0.0, p.mid_x if p.half_model else p.length, 20001)
    mu = p.width * (2 * p.skin_thickness * skin.rho + p.core_thickness * core.rho)   # [kg/m]
    mass = np.full(len(x), mu * (x[1] - x[0]) / p.width)        # a slice 1 m thick
    X = np.c_[x, np.zeros_like(x), np.zeros_like(x)]
    omega = rayleigh_frequency(p, X, mass, load_scale=p.width * (2 if p.half_model else 1))
    assert omega / (2 * np.pi) / first_frequency(p, mats) == pytest.approx(1.0, abs=TOL_FREQUENCY)


def test_kinetic_ramp_holds_the_kinetic_ratio(tmp_path):
    """A short all-FE panel (450 mm span) loaded by the kinetic ramp to 10 mm."""
    ratio_design = 0.03
    data = dict(title="kinetic ramp", scenario=dict(
        type="sandwich_bending", test="three_point", length=0.5, span=0.45, use_lattice=False,
        lattice_shape=[20, 5, 1], module_size=2e-3, max_displacement=0.01, loading_time=0.05,
        h_far=0.025, h_core_far=0.025, mass_scaling_dt=2e-6, cv=0.0, output_interval=100,
        kinetic_ratio=ratio_design, stop_load_fraction=None))
    prep = prepare(data)
    ramp = next(c.ramp for c in prep.model.constraints if c.name == "load")
    execute(prep, tmp_path)
    h = read_history(tmp_path / "history.csv")
    u = np.abs(h["load_point_displacement_m"])
    ratio = h["kinetic_J"] / np.maximum(h["elastic_hex_J"] + h["elastic_bars_J"] + h["fracture_J"], 1e-30)
    _, _, _, t2, _, _ = ramp.kinetic_phases()
    loaded = u >= ramp.start_fraction * 0.01
    growth = loaded & (h["time_s"] <= t2)
    assert growth.sum() >= 10
    assert np.all(np.abs(ratio[growth] / ratio_design - 1) < TOL_RATIO)
    assert ratio[loaded].max() < RATIO_LIMIT
