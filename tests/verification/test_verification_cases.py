"""Verification cases of issue 3 §6 (ldem.scenarios.verification), each against its reference
with the tolerance stated there (the TOL_* below), plus one config run end to end through
ldem.run.execute.

References: patch test (uniform stress C : eps, zero stress under a rigid rotation); Timoshenko
cantilever (Cowper's kappa); Euler load pi^2 E' I / L^2 of a pinned strut (plane strain); the
same strain on both sides of a lattice/hex interface and the reflected energy
((Z1 - Z2) / (Z1 + Z2))^2 of a pulse crossing it; sandwich beam theory (Allen 1969).
The Euler column uses 2 elements through the depth (the config uses 4). Runs in about 20 s.
"""

import json
import tomllib
from pathlib import Path

import numba
import pytest

from ldem.dynamics.solver import run
from ldem.errors import InputError
from ldem.post.summary import columns
from ldem.scenarios import from_config
from ldem.scenarios import verification as v

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "verification"
KEYS = ("case", "measured", "reference", "reference_source", "relative_error")

TOL_PATCH = 1e-10          # round-off: the element passes the patch test exactly
TOL_CANTILEVER = 0.05      # issue 3: within 5 % of Timoshenko beam theory
TOL_EULER = 0.05           # issue 3: within 5 % of pi^2 E I / L^2
TOL_STRAIN = 0.02          # issue 3: uniform strain across the interface within 2 %
TOL_REFLECTION = 0.01      # reflected energy fraction minus ((Z1 - Z2) / (Z1 + Z2))^2, absolute: the
#                            interface adds 3 (delta / l)^2 = 0.14 (L / l)^2, so pulses >= 8 modules pass
TOL_REFLECTION_SPRING = 0.1   # vs the long-wave limit 3 (delta / l)^2, next term O(12 (L / l)^2)
TOL_SANDWICH_THEORY = 0.05
TOL_SANDWICH_MODELS = 0.02
TOL_4PB = 0.03             # issue 11: line and rotating pad vs sandwich beam theory (a line's local
#                            indentation softens the load point by ~1.5 %; the beam has none)
TOL_4PB_CLAMPED = 0.10     # a fixed pad clamps the slope: stiffer than theory, by less than this
TOL_CONTACT_LINE = 0.015   # issue 12: a cylinder or a free pad in contact vs the bonded line at mid-span: the
#                            load spreads over a contact a few mm wide instead of a line (the line's local
#                            indentation, ~1.5 % of the load point, bounds the change at mid-span)
TOL_CONTACT_SUPPORT = 0.05  # a support cylinder: its indentation (skin and core over a contact a few mm wide),
#                            absent from beam theory and from the node-line support, adds to the mid-span
#                            deflection, which is measured from the undeformed position

#: The tolerance of every check of every case.
TOLERANCES = dict(
    patch=dict(uniform_stress=TOL_PATCH, rigid_rotation=TOL_PATCH, rotated_patch=TOL_PATCH),
    cantilever=dict(tip_deflection=TOL_CANTILEVER),
    euler_column=dict(peak_load=TOL_EULER, plateau_load=TOL_EULER),
    hybrid_patch=dict(uniform_strain=TOL_STRAIN, uniform_strain_lateral_fixed=TOL_STRAIN,
                      reflection=TOL_REFLECTION, reflection_rho_x4=TOL_REFLECTION,
                      reflection_vs_interface_compliance=TOL_REFLECTION_SPRING),
    elastic_sandwich_3pb=dict(hybrid_vs_theory=TOL_SANDWICH_THEORY, all_fe_vs_theory=TOL_SANDWICH_THEORY,
                              hybrid_vs_all_fe=TOL_SANDWICH_MODELS),
    elastic_sandwich_4pb=dict(line_load_point=TOL_4PB, line_mid_span=TOL_4PB, rotating_pad_load_point=TOL_4PB,
                              rotating_pad_mid_span=TOL_4PB, pad_load_point=TOL_4PB_CLAMPED,
                              pad_mid_span=TOL_4PB_CLAMPED),
)
#: The checks of elastic_sandwich_4pb's contact introductions (contact = true).
CONTACT_4PB = dict(cylinder_mid_span=TOL_4PB, contact_pad_mid_span=TOL_4PB, cylinders_mid_span=TOL_4PB + TOL_CONTACT_SUPPORT,
                   cylinder_vs_line_mid_span=TOL_CONTACT_LINE, contact_pad_vs_line_mid_span=TOL_CONTACT_LINE,
                   cylinders_vs_line_mid_span=TOL_CONTACT_SUPPORT)
BONDED_4PB = set(TOLERANCES["elastic_sandwich_4pb"])
TOLERANCES["elastic_sandwich_4pb"].update(CONTACT_4PB)


def run_case(case: str, **params) -> dict:
    """Build, run and evaluate one case without writing files; returns its summary entries."""
    vm = v.build(v.parse_params({"type": "verification", "case": case, **params}))
    if vm.static:       # the few explicit steps only make ``ldem run`` write its files
        return vm.summarise(None, {}, [])
    obs = vm.observers()
    result = run(vm.model, vm.settings, observers=obs)
    return vm.summarise(result, columns(result.history), obs)


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """These models have tens to thousands of elements: one thread is faster than two, and
    does not stall when other processes load the cores."""
    n = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(n)


def assert_checks(summary):
    """Every check of the case within its tolerance (and every check has one)."""
    tolerances = TOLERANCES[summary["case"]]
    assert set(summary["checks"]) <= set(tolerances), set(summary["checks"]) - set(tolerances)
    for name, c in summary["checks"].items():
        assert c["relative_error"] <= tolerances[name], (name, c["measured"], c["reference"])
    top = summary["checks"][summary["primary_check"]]
    assert summary["relative_error"] == top["relative_error"] <= tolerances[summary["primary_check"]]
    assert all(k in summary for k in KEYS)


def test_patch_test_distorted_block_and_rotations():
    r = run_case("patch")
    assert set(r["checks"]) == {"uniform_stress", "rigid_rotation", "rotated_patch"}
    assert all(TOLERANCES["patch"][name] == 1e-10 for name in r["checks"])
    assert_checks(r)


@pytest.mark.parametrize("slenderness", [10.0, 20.0])
def test_cantilever_two_elements_through_height(slenderness):
    r = run_case("cantilever", slenderness=slenderness, n_height=2)
    assert r["primary_check"] == "tip_deflection" and TOLERANCES["cantilever"]["tip_deflection"] == 0.05
    assert_checks(r)


def test_euler_column_buckles_at_the_euler_load():
    r = run_case("euler_column", n_depth=2)
    assert TOLERANCES["euler_column"][r["primary_check"]] == 0.05
    assert_checks(r)
    assert r["max_kinetic_to_elastic"] < 0.01          # quasi-static


def test_hybrid_patch_strain_and_wave():
    r = run_case("hybrid_patch")
    assert set(r["checks"]) == set(TOLERANCES["hybrid_patch"])
    assert TOLERANCES["hybrid_patch"]["uniform_strain"] == 0.02
    assert r["checks"]["reflection"]["reference"] == 0.0
    assert_checks(r)
    assert r["reflected_fraction_all_hex_control"] < r["checks"]["reflection"]["measured"]
    assert r["wave_energy_drift"] < 0.01               # undamped: the energy is conserved


def test_reflection_grows_for_short_pulses():
    """The interface reflects more of a shorter pulse (about (L / pulse length)^2): the
    measurement sees it, so a small value for the long pulse is not an artefact."""
    p = v.parse_params(dict(type="verification", case="hybrid_patch", wave_modules=30))
    short, long_ = (v.wave_reflection(p, pulse_length=n) for n in (8.0, 20.0))
    assert short > 3 * long_


def test_elastic_sandwich_hybrid_and_all_fe():
    r = run_case("elastic_sandwich_3pb")
    k = r["initial_stiffness_N_per_mm"]
    assert set(k) == {"hybrid", "all_fe", "theory"}
    assert set(r["checks"]) == set(TOLERANCES["elastic_sandwich_3pb"])
    assert TOLERANCES["elastic_sandwich_3pb"]["hybrid_vs_all_fe"] == 0.02
    assert_checks(r)


def test_elastic_sandwich_4pb_line_pad_and_rotating_pad():
    """The fixed pad clamps the slope under the load: stiffer than the line and the rotating pad,
    which agree with beam theory (the rotating pad's mid-span within 0.5 % of the line's)."""
    r = run_case("elastic_sandwich_4pb", sandwich={"lattice": {"shape": [200, 10, 1]}}, contact=False)
    k = r["stiffness_N_per_mm"]
    assert set(r["checks"]) == BONDED_4PB
    assert_checks(r)
    assert k["pad"]["mid_span"] > 1.02 * k["line"]["mid_span"]
    assert k["rotating_pad"]["mid_span"] == pytest.approx(k["line"]["mid_span"], rel=0.005)


def test_elastic_sandwich_4pb_in_contact():
    """A rigid cylinder, a rigid pad (both turning freely) and support cylinders in penalty
    contact at 10 kN: the mid-span stiffness against beam theory and the bonded line, and the
    penetration below 1 % of the skin thickness (issue 12)."""
    r = run_case("elastic_sandwich_4pb", sandwich={"lattice": {"shape": [200, 10, 1]}})
    assert set(r["checks"]) == set(TOLERANCES["elastic_sandwich_4pb"])
    assert_checks(r)
    assert max(r["penetration_over_skin"].values()) < 0.01


def test_every_config_parses():
    names = sorted(p.stem for p in CONFIGS.glob("*.toml"))
    assert names == sorted(["patch", "cantilever", "euler_column", "hybrid_patch", "elastic_sandwich_3pb",
                            "elastic_sandwich_4pb"])
    for path in CONFIGS.glob("*.toml"):
        data = tomllib.loads(path.read_text())
        assert v.parse_params(data["scenario"]).case == path.stem


def test_config_runs_end_to_end(tmp_path):
    from ldem.run.execute import run_file
    run_file(CONFIGS / "cantilever.toml", tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in KEYS:
        assert key in summary
    assert summary["completed"]
    assert_checks(summary)
    assert summary["relative_error"] < 0.05


@pytest.mark.parametrize("data, key", [
    (dict(case="cantilevr"), "scenario.case"),
    (dict(case="patch", n_elemnts=3), "scenario.n_elemnts"),
    (dict(case="euler_column", n_depth=3), "scenario.n_depth"),
    (dict(case="hybrid_patch", wave_modules=10), "scenario.wave_modules"),
    (dict(case="elastic_sandwich_3pb", sandwich=dict(use_lattice=False)), "scenario.sandwich.use_lattice"),
    (dict(case="elastic_sandwich_3pb", sandwich=dict(lattice=dict(enabled=False))),
     "scenario.sandwich.lattice.enabled"),
    (dict(case="elastic_sandwich_3pb", sandwich=dict(geometry=dict(slise="free"))),
     "scenario.sandwich.geometry.slise"),
])
def test_input_errors_name_the_key(data, key):
    with pytest.raises(InputError) as err:
        from_config(dict(scenario=dict(type="verification", **data)))
    assert any(line.startswith(key) for line in err.value.problems)
