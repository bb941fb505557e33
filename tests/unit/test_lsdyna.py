"""Tests of the LS-DYNA deck exporter (ldem.io.lsdyna, ldem.io.lsdyna_cards; docs/lsdyna.md).

There is no LS-DYNA here. The deck is read back by PyDyna (ansys-dyna-core), a reader built
from the keyword manual's card layouts, with its warnings made errors (it only warns when a
value spills out of its columns), and by ldem's own reader (which keeps every row of every
table; tests/support/lsdyna_reader.py). The model: a lattice of 3 x 2 x 2 modules of 1 mm (XPS core, G_f varied by +-30 % so
that bars fall into several strength classes) tied on its face x = 3 mm to 2 x 2 x 2 hexahedra
of GRP skin, held at x = 0 and pulled at x = 5 mm.

Tolerances follow the written precision: 9 significant digits in 16-character fields (nodes,
masses), 13 in 20-character fields (curve points), 4 to 6 in 10-character fields; 1e-12 on
values computed in memory.
"""

from __future__ import annotations

import json
import math
import types
import warnings
from dataclasses import replace

import numpy as np
import pytest
from ansys.dyna.core import Deck

from ldem.cli import main
from ldem.dynamics.solver import SolverSettings
from ldem.errors import InputError
from ldem.io import lsdyna_cards as cards
from ldem.io.config import read_toml
from ldem.io import lsdyna_rigid as rigid
from ldem.io.lsdyna import UNITS, export_problems, lattice_masses, strength_classes, write_deck
from ldem.io.lsdyna_curves import (COMPRESSION, TAIL, curve_lcint, loading_curve, ramp_points,
                                   rediscretisation_errors)
from ldem.kernels.bars import DAMAGE
from ldem.kernels.reference import bar_forces_ref, envelope_ref
from ldem.model import (BarSet, BoundaryConditions, Box, Constraint, Contact, Cylinder, ElementSpec, Gauge, HexSet,
                        LatticePart, LoadMeasure, Model, Parts, Ramp, RigidBody, Tie, assemble, lattice_bars)
from ldem.model.contact import Pad, Penalty, RigidMotion
from ldem.model.contact import gaps as ldem_gaps
from ldem.model.lattice import cubic_lattice
from ldem.model.materials import Material, preset
from ldem.model.mesh import lumped_masses, structured_hex_mesh
from ldem.run.execute import prepare
from tests.support import lsdyna_reader as rd
from tests.support.configs import tension_toml

SETTINGS = SolverSettings(t_end=1.2e-3, damping_alpha=100.0, output_interval=50)
DT = 1e-7
N_CLASSES = 4
R9, R13 = 1e-8, 1e-11  # relative precision of 9 and 13 written significant digits (with margin)


def small_model(hexes=True, law=0, sigma_c=None, hex_material=1, spec=ElementSpec(), densification=None) -> Model:
    core = Material(**{**preset("core").__dict__, "sigma_c": sigma_c, "densification_strain": densification})
    skin = preset("skin")
    mats = [core, skin]
    lat = cubic_lattice((3, 2, 2), 1e-3)
    gf = lambda i, p: mats[i].Gf * (1.0 + 0.3 * np.sin(2e3 * p[:, 0] + 3e3 * p[:, 1] + 5e3 * p[:, 2]))  # noqa: E731
    bars = lattice_bars(lat, np.zeros(lat.n_cells, np.int64), mats, gf, law=law)
    mesh = None
    x_max = lat.X[:, 0].max()
    if hexes:
        mesh = structured_hex_mesh([3e-3, 4e-3, 5e-3], [0.0, 1e-3, 2e-3], [0.0, 1e-3, 2e-3],
                                   np.full((2, 2, 2), hex_material, np.int64), ("core", "skin"), spec)
        x_max = max(x_max, mesh.X[:, 0].max())
    node_sets = {"left": Box(hi=(0.0, None, None)), "right": Box(lo=(x_max, None, None))}
    cons = (Constraint("support, left", "left", (0, 1, 2)),
            Constraint("pull", "right", (0,), 2e-4, Ramp("smooth_linear", 1e-3, 1e-4)))
    bcs = BoundaryConditions(node_sets, constraints=cons, gauges=(Gauge("tip", "right", 0),),
                             load=LoadMeasure("pull"))
    return assemble(Parts(tuple(mats), LatticePart(lat.X, lat.node_mass(core.rho), bars), mesh), Tie(1e-9), bcs)


@pytest.fixture(scope="module")
def model():
    return small_model()


def pydyna(text: str) -> Deck:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        deck = Deck()
        deck.loads(text)
    return deck


def kwds(deck, kind, sub=None):
    return list(deck.get_kwds_by_type(kind) if sub is None else deck.get_kwds_by_full_type(kind, sub))


def export(model, tmp_path, units="SI", **kw):
    path = tmp_path / f"model_{units}.k"
    report = write_deck(model, SETTINGS, DT, path, units=units, n_classes=N_CLASSES, title="small, test", **kw)
    return path.read_text(), report


# --- round trip ------------------------------------------------------------------------------

@pytest.mark.parametrize("units", sorted(UNITS))
def test_pydyna_round_trip(model, tmp_path, units):
    """Nodes, connectivity, masses, curves, parts, sets and controls read back by PyDyna."""
    text, report = export(model, tmp_path, units)
    u = UNITS[units]
    deck = pydyna(text)
    (nodes,) = kwds(deck, "NODE")
    df = nodes.nodes
    np.testing.assert_array_equal(df["nid"].to_numpy(), np.arange(1, model.n_nodes + 1))
    X = df[["x", "y", "z"]].to_numpy(float) * u.length
    np.testing.assert_allclose(X, model.X, rtol=R9, atol=R9 * np.abs(model.X).max())

    sc = strength_classes(model.bars, N_CLASSES)
    (disc,) = kwds(deck, "ELEMENT", "DISCRETE")
    el = disc.elements
    np.testing.assert_array_equal(el[["n1", "n2"]].to_numpy(int), model.bars.nodes + 1)
    np.testing.assert_array_equal(el["pid"].to_numpy(int), sc.bar_class + 1)
    np.testing.assert_array_equal(el["s"].to_numpy(float), 1.0)
    (sol,) = kwds(deck, "ELEMENT", "SOLID")
    np.testing.assert_array_equal(sol.elements[[f"n{k}" for k in range(1, 9)]].to_numpy(int), model.hexes.nodes + 1)
    ids = np.r_[el["eid"].to_numpy(int), sol.elements["eid"].to_numpy(int)]
    assert len(set(ids.tolist())) == len(ids)

    masses = kwds(deck, "ELEMENT", "MASS")
    m_lat = lattice_masses(model)
    nid = np.array([m.nid for m in masses]) - 1
    np.testing.assert_array_equal(nid, np.flatnonzero(m_lat > 0))
    np.testing.assert_allclose(np.array([m.mass for m in masses]) * u.mass, m_lat[nid], rtol=R9)

    curves = {c.lcid: c for c in kwds(deck, "DEFINE", "CURVE")}
    mats = {m.mid: m for m in kwds(deck, "MAT", "SPRING_GENERAL_NONLINEAR")}
    assert sorted(mats) == list(range(1, sc.n_classes + 1))
    for i in range(sc.n_classes):
        m = mats[i + 1]
        EA, L0 = sc.EA[i], sc.L0[i]
        pts = curves[m.lcdl].curves[["a1", "o1"]].to_numpy(float) * [u.length, u.force]
        np.testing.assert_allclose(pts, loading_curve(sc.eps_p[i], sc.eps_u[i], EA, L0), rtol=R13, atol=R13 * EA)
        assert curves[m.lcdl].lcint == report["lcint"]
        unl = curves[m.lcdu].curves[["a1", "o1"]].to_numpy(float) * [u.length, u.force]
        np.testing.assert_allclose(np.diff(unl[:, 1]) / np.diff(unl[:, 0]), EA / L0, rtol=R13)
        f_p = EA * sc.eps_p[i]
        assert m.beta == 0.0 and 0.999 * f_p < m.tyi * u.force < f_p and m.cyi * u.force < -EA

    parts = {int(p.parts["pid"][0]): p.parts.iloc[0] for p in kwds(deck, "PART")}
    assert all(parts[i + 1]["secid"] == 1 and parts[i + 1]["mid"] == i + 1 for i in range(sc.n_classes))
    (hex_pid,) = set(sol.elements["pid"].to_numpy(int))
    assert parts[hex_pid]["secid"] == 2 and parts[hex_pid]["hgid"] == 1
    (hg,) = kwds(deck, "HOURGLASS")
    (ss,) = kwds(deck, "SECTION", "SOLID")
    assert (hg.ihq, hg.qm, ss.elform) == (6, 1.0, 1)
    (elastic,) = kwds(deck, "MAT", "ELASTIC")
    skin = model.materials[1]
    assert math.isclose(elastic.e * u.stress, skin.E, rel_tol=1e-5)
    assert math.isclose(elastic.ro * u.density, skin.rho, rel_tol=1e-5) and elastic.pr == skin.nu

    sets = {s.sid: s for s in kwds(deck, "SET", "NODE_LIST")}
    for g, c in enumerate(model.constraints):
        assert list(sets[g + 1].nodes) == (model.node_sets[c.node_set] + 1).tolist()
        assert sets[g + 1].title == c.name.replace(",", ";")
    (spc,) = kwds(deck, "BOUNDARY", "SPC_SET")
    assert (spc.nsid, spc.dofx, spc.dofy, spc.dofz) == (1, 1, 1, 1)
    (mot,) = kwds(deck, "BOUNDARY", "PRESCRIBED_MOTION_SET")
    pull = model.constraints[1]
    assert (mot.nsid, mot.dof, mot.vad) == (2, 1, 2)
    assert math.isclose(mot.sf * u.length, pull.displacement, rel_tol=1e-6)
    ramp = curves[mot.lcid].curves[["a1", "o1"]].to_numpy(float)
    np.testing.assert_allclose(ramp * [u.time, 1.0], ramp_points(pull.ramp, SETTINGS.t_end), rtol=R13, atol=R13)

    (term,) = kwds(deck, "CONTROL", "TERMINATION")
    (ts,) = kwds(deck, "CONTROL", "TIMESTEP")
    (damp,) = kwds(deck, "DAMPING", "GLOBAL")
    assert math.isclose(term.endtim * u.time, SETTINGS.t_end, rel_tol=1e-6)
    assert math.isclose(damp.valdmp / u.time, SETTINGS.damping_alpha, rel_tol=1e-6) and damp.lcid == 0
    np.testing.assert_allclose(curves[ts.lctm].curves["o1"].to_numpy(float) * u.time, DT, rtol=R13)
    assert deck.title == "small; test"


def test_own_reader_agrees(model, tmp_path):
    """ldem's reader gives the same nodes, masses and elements (it keeps every table row)."""
    text, _ = export(model, tmp_path, "kg-mm-ms")
    deck = rd.read_deck(text)
    X = np.array([[c["x"], c["y"], c["z"]] for c in rd.table(deck, "NODE", "NODE")]) * 1e-3
    np.testing.assert_allclose(X, model.X, rtol=R9, atol=R9 * np.abs(model.X).max())
    masses = rd.table(deck, "ELEMENT_MASS", "ELEMENT_MASS")
    m = np.zeros(model.n_nodes)
    m[[c["nid"] - 1 for c in masses]] = [c["mass"] for c in masses]
    np.testing.assert_allclose(m, lattice_masses(model), rtol=R9)
    bars = rd.table(deck, "ELEMENT_DISCRETE", "ELEMENT_DISCRETE")
    np.testing.assert_array_equal([[c["n1"], c["n2"]] for c in bars], model.bars.nodes + 1)


# --- card layouts ----------------------------------------------------------------------------

def test_every_card_fits_its_columns(model, tmp_path):
    """Every line of every card type matches its layout: fields right-aligned in their columns,
    numbers parse, reals carry a decimal point and a leading blank, no commas, no tabs."""
    text = export(model, tmp_path, "t-mm-s")[0] + export(foam_model(), tmp_path / "foam", "t-mm-s")[0]
    text += export(with_bodies(model), tmp_path / "rigid", "t-mm-s")[0]
    used = set()
    for kw in rd.split_keywords(text):
        for line, n, lay in zip(kw.lines, kw.line_numbers, kw.layouts):
            used.add(lay)
            fields = cards.LAYOUTS[lay]
            assert "\t" not in line and "," not in line, f"line {n}"
            assert len(line) <= sum(w for _, _, w in fields) <= 80, f"line {n}: {line!r}"
            pos = 0
            for name, kind, w in fields:
                raw = line[pos:pos + w].ljust(w)
                pos += w
                if kind == cards.S or not raw.strip():
                    continue
                assert raw[-1] != " " and " " not in raw.strip(), f"line {n} field {name}: {raw!r}"
                if kind == cards.I:
                    int(raw)
                else:
                    float(raw)
                    assert raw[0] == " " and "." in raw, f"line {n} field {name}: {raw!r}"
    assert used == set(cards.LAYOUTS), f"layouts never written: {set(cards.LAYOUTS) - used}"


TABLES = {"NODE": "nodes", "ELEMENT_SOLID": "elements", "ELEMENT_DISCRETE": "elements", "ELEMENT_SHELL": "elements",
          "CURVE_POINT": "curves",
          "PART": "parts", "HEADING": "parts"}


def _pydyna_rows(kw, k) -> list:
    """(our card, PyDyna's values of it) for every card of keyword ``kw`` read as ``k``."""
    cards = kw.cards()
    if kw.name == "PART":
        return [(c, k.parts.iloc[0].to_dict()) for c in cards]
    rows = [c for c in cards if c["_layout"] in TABLES]
    frame = getattr(k, TABLES[rows[0]["_layout"]]).rename(columns={"a1": "a", "o1": "o"}) if rows else None
    out = [(c, frame.iloc[i].to_dict()) for i, c in enumerate(rows)]
    ids = [v for c in cards if c["_layout"] == "NODE_IDS" for n, v in c.items() if n != "_layout" and v is not None]
    if ids:
        assert list(k.nodes) == ids
    singles = [c for c in cards if c["_layout"] not in TABLES and c["_layout"] != "NODE_IDS"]
    return out + [(c, {n: getattr(k, n) for n in c if hasattr(k, n)}) for c in singles]


def test_pydyna_reads_every_field_where_we_wrote_it(model, tmp_path):
    """Field by field, PyDyna (whose card layouts come from the keyword manual) reads back what
    ldem's layouts put in each column, for every keyword and card written."""
    text, _ = export(model, tmp_path, "kg-mm-ms")
    ours = [kw for kw in rd.split_keywords(text) if kw.name != "TITLE"]
    theirs = list(pydyna(text).all_keywords)
    base = [kw.name.removesuffix("_TITLE").removesuffix("_ID") for kw in ours]
    assert base == [k.keyword if k.keyword == k.subkeyword else f"{k.keyword}_{k.subkeyword}" for k in theirs]
    checked = set()
    for kw, k in zip(ours, theirs):
        for c, got in _pydyna_rows(kw, k):
            for name, value in c.items():
                if name == "_layout" or value is None or name not in got:
                    continue
                ok = got[name] == value if isinstance(value, str) else got[name] == pytest.approx(value, rel=1e-12)
                assert ok, f"*{kw.name} {name}: {got[name]!r} != {value!r}"
                checked.add((c["_layout"], name))
    written = {(lay, n) for kw in ours for c in kw.cards() for lay in [c["_layout"]] for n, v in c.items()
               if n != "_layout" and v is not None and lay != "NODE_IDS"}
    assert written - checked == set()


def test_card_formatting():
    """Reals take the most digits that fit; integers that do not fit are refused."""
    assert cards.real(28e6, 10) == "     2.8E7" and cards.real(0.0001, 10) == "    0.0001"
    assert cards.real(-1.23456789e-13, 16) == " -1.23456789E-13" and cards.real(-5.5555556e-4, 10) == " -5.556E-4"
    assert float(cards.real(1 / 3, 20)) == pytest.approx(1 / 3, rel=1e-16)
    with pytest.raises(ValueError):
        cards.card("NODE", 123456789)
    assert cards.text("*a, b\n", 80) == "a; b" and cards.text("\u00e9", 80) == "?" and len(cards.text("x" * 99, 70)) == 70


# --- the bar law -----------------------------------------------------------------------------

def test_loading_curve_is_the_bar_law():
    """Interpolated, the curve is EA times the envelope of ldem's law (linear in compression,
    flat zero after rupture); the area under its tension part is G_f A* = EA eps_p eps_u L0 / 2."""
    EA, L0, ep, eu = 3.0, 1e-3, 0.02, 0.11
    pts = loading_curve(ep, eu, EA, L0)
    eps = np.linspace(-2.0 * eu, 1.5 * eu, 2001)
    expected = EA * np.where(eps < 0.0, eps, envelope_ref(eps, ep, eu))
    np.testing.assert_allclose(np.interp(eps * L0, pts[:, 0], pts[:, 1]), expected, atol=1e-12 * EA)
    assert pts[-1, 1] == pts[-2, 1] == 0.0 and np.all(np.diff(pts[:, 0]) > 0)
    tension = pts[1:]
    area = np.sum(0.5 * (tension[1:, 1] + tension[:-1, 1]) * np.diff(tension[:, 0]))
    assert area == pytest.approx(0.5 * EA * ep * eu * L0, rel=1e-12)


@pytest.mark.parametrize("ratio", [1.01, 2.0, 5.4, 40.0])
def test_rediscretisation_error_within_tolerance(ratio):
    """LS-DYNA resamples material curves at LCINT equal steps; the peak is cut by <= h / d_u."""
    for tol in (1e-2, 2e-3):
        peak, energy = rediscretisation_errors(loading_curve(0.02, 0.02 * ratio, 1.0, 1e-3), curve_lcint(tol))
        assert 0.0 <= peak <= tol and abs(energy) <= tol


def test_strength_classes_bound_and_report():
    """Within a group (material, kind, L0, EA, eps_u / eps_p kept exactly) log-uniform bins give
    a largest relative error on eps_p of (q - 1) / (q + 1), q = (max / min)^(1 / n)."""
    rng = np.random.default_rng(3)
    n = 2000
    kind = rng.integers(0, 2, n).astype(np.int8)
    EA = np.array([1.0, 0.5, 0.25])[rng.integers(0, 3, n)] * np.where(kind, 0.7, 1.0)
    L0 = np.where(kind, math.sqrt(3) / 2e3, 1e-3)
    eps_p = 0.02 * np.exp(0.15 * rng.standard_normal(n))
    eps_u = eps_p * np.where(kind, 4.0, 6.0)
    bars = BarSet(np.zeros((n, 2), np.int64), L0, EA, eps_p, eps_u, kind, np.zeros(n, np.int32), np.ones(n))
    for n_cls in (1, 8, 64):
        sc = strength_classes(bars, n_cls)
        c = sc.bar_class
        assert sc.n_groups == 6 and sc.n_classes <= 6 * n_cls
        np.testing.assert_array_equal(sc.EA[c], EA)
        np.testing.assert_array_equal(sc.L0[c], L0)
        np.testing.assert_allclose(sc.eps_u[c] / sc.eps_p[c], eps_u / eps_p, rtol=1e-12)
        rel = np.abs(sc.eps_p[c] / eps_p - 1.0)
        for g in {(k, e) for k, e in zip(kind, EA)}:
            sel = (kind == g[0]) & (EA == g[1])
            q = (eps_p[sel].max() / eps_p[sel].min()) ** (1.0 / n_cls)
            assert rel[sel].max() <= (q - 1.0) / (q + 1.0) * (1 + 1e-12)
        assert sc.errors["eps_p_max_rel_error"] == pytest.approx(rel.max(), rel=1e-12)
        energy = sc.EA[c] * sc.eps_p[c] * sc.eps_u[c] * sc.L0[c] / (EA * eps_p * eps_u * L0) - 1.0
        assert sc.errors["energy_max_rel_error"] == pytest.approx(np.abs(energy).max(), rel=1e-9)
        assert np.sum(sc.n_bars) == n


def test_equal_bars_make_one_exact_class(model):
    b = model.bars
    full = lambda v: np.full(b.n_bars, v)  # noqa: E731
    same = BarSet(b.nodes, full(1e-3), full(2.0), full(0.02), full(0.1), np.zeros(b.n_bars, np.int8),
                  np.zeros(b.n_bars, np.int32), b.Gf)
    sc = strength_classes(same, 64)
    assert sc.n_classes == 1 and sc.errors["eps_p_max_rel_error"] < 1e-15


# --- masses, ramps -----------------------------------------------------------------------------

def test_masses_split_between_lattice_and_hexes(model):
    """Lumped masses + the hexahedra's rho V / 8 give back the model's nodal masses."""
    rho = np.array([m.rho for m in model.materials])[model.hexes.material_id]
    m_hex = lumped_masses(model.X, model.hexes.nodes, rho)
    np.testing.assert_allclose(lattice_masses(model) + m_hex, model.mass, rtol=1e-12, atol=1e-20)
    assert lattice_masses(model).sum() == pytest.approx(40.0 * 12e-9, rel=1e-12)  # rho V of the lattice
    lat = small_model(hexes=False)
    np.testing.assert_array_equal(lattice_masses(lat), lat.mass)


def test_masses_below_the_hexahedra_refused(model):
    light = Model(**{**model.__dict__, "mass": model.mass * 0.5})
    with pytest.raises(InputError, match="below the hexahedra"):
        lattice_masses(light)


@pytest.mark.parametrize("kind", Ramp.KINDS)
def test_ramp_points_interpolate_the_ramp(kind):
    """The displacement curve follows the ramp (also past its duration) to past t_end."""
    ramp = Ramp(kind, 1e-3, 2e-4, growth_rate=1.0e4, start_fraction=0.05)
    pts = ramp_points(ramp, 1.5e-3, tol=1e-5)
    t = np.linspace(0.0, pts[-1, 0], 20001)
    err = np.abs(np.interp(t, pts[:, 0], pts[:, 1]) - np.array([ramp(s) for s in t]))
    assert err.max() <= 1e-5 and pts[0].tolist() == [0.0, 0.0] and pts[-1, 0] > 1.5e-3


# --- bad input -------------------------------------------------------------------------------

def test_damage_law_is_refused_and_nothing_written(tmp_path):
    """The damage law (secant unloading) cannot be expressed: a clear InputError, no file."""
    m = small_model(law=DAMAGE)
    path = tmp_path / "out.k"
    with pytest.raises(InputError) as err:
        write_deck(m, SETTINGS, DT, path)
    assert "damage" in str(err.value) and "residual" in str(err.value)
    assert list(tmp_path.iterdir()) == []
    path.write_text("old deck\n")
    with pytest.raises(InputError):
        write_deck(m, SETTINGS, DT, path, units="inch", n_classes=0)
    assert path.read_text() == "old deck\n"


def test_all_option_problems_at_once(model):
    problems = export_problems(model, "inch", 0)
    assert len(problems) == 2 and "units = 'inch'" in problems[0] and "classes = 0" in problems[1]


def test_bad_bars_are_named(model):
    b = model.bars
    eps_u = np.where(np.arange(b.n_bars) == 7, b.eps_p, b.eps_u)
    bars = BarSet(b.nodes, b.L0, b.EA, b.eps_p, eps_u, b.kind, b.material_id, b.Gf)
    m = Model(**{**model.__dict__, "bars": bars})
    (problem,) = export_problems(m, "SI", 64)
    assert problem.startswith("bars [7] ") and "eps_u <= eps_p" in problem


def test_failed_write_leaves_no_file(model, tmp_path, monkeypatch):
    """A write that fails at the rename leaves the old deck and no temporary file."""
    path = tmp_path / "model.k"
    path.write_text("old deck\n")

    def fail(*args):
        raise OSError("disk full")
    monkeypatch.setattr("ldem.io.atomic.os.replace", fail)
    with pytest.raises(OSError):
        write_deck(model, SETTINGS, DT, path)
    assert path.read_text() == "old deck\n" and [p.name for p in tmp_path.iterdir()] == ["model.k"]


def test_ids_past_eight_digits_refused():
    big = types.SimpleNamespace(bars=BarSet.empty(), hexes=HexSet.empty(), n_nodes=60_000_000, forces=(), contacts=())
    (problem,) = export_problems(big, "SI", 64)
    assert "8-digit" in problem


# --- without hexahedra; from a config file ------------------------------------------------------

def test_lattice_only_model(tmp_path):
    m = small_model(hexes=False)
    text, report = export(m, tmp_path)
    deck = pydyna(text)
    assert not kwds(deck, "ELEMENT", "SOLID") and not kwds(deck, "HOURGLASS")
    assert report["mass_lattice_kg"] == pytest.approx(report["mass_model_kg"], rel=1e-12)
    assert len(kwds(deck, "ELEMENT", "MASS")) == m.n_nodes


def test_hexahedra_only_model(tmp_path):
    """Without bars: no discrete parts, no lumped masses (all mass from the density)."""
    skin = preset("skin")
    mesh = structured_hex_mesh([0.0, 1e-3, 2e-3], [0.0, 1e-3], [0.0, 1e-3], np.zeros((2, 1, 1), np.int64),
                               ("skin",))
    m = assemble(Parts((skin,), None, mesh), Tie(1e-9))
    assert m.bars.n_bars == 0 and m.constraints == ()
    text, report = export(m, tmp_path)
    deck = pydyna(text)
    assert report["n_bar_parts"] == 0 and report["n_masses"] == 0
    assert not kwds(deck, "ELEMENT", "DISCRETE") and not kwds(deck, "ELEMENT", "MASS")
    assert len(kwds(deck, "ELEMENT", "SOLID")[0].elements) == 2


def test_mass_scaling_gives_dt2ms(model, tmp_path):
    """A mass-scaled model asks LS-DYNA for the same smallest step (TSSFAC |DT2MS| = dt) and
    warns about hexahedra that LS-DYNA would scale on top of the nodal masses written."""
    text, report = export(model, tmp_path, "kg-mm-ms", mass_scaling_dt=5e-7)
    (ts,) = kwds(pydyna(text), "CONTROL", "TIMESTEP")
    assert ts.dt2ms < 0 and ts.tssfac * -ts.dt2ms * 1e-3 == pytest.approx(5e-7, rel=2e-4)
    assert len(report["warnings"]) == 1 and "8 hexahedra" in report["warnings"][0]


def test_a_crushable_lattice_warns_of_reloading_after_crushing_and_of_the_module_criterion(tmp_path):
    text, report = export(small_model(hexes=False, sigma_c=0.5e6), tmp_path)
    pydyna(text)
    w, modules = report["warnings"]
    assert "materials ['core'] crush in compression" in w and "back into tension" in w
    assert "module criterion" in modules and "uniaxial stress" in modules and "principal stresses" in modules
    assert "linear in compression" not in text
    assert "crush in compression" in next(line for line in text.splitlines() if line.startswith("$ warning:"))


def foam_model() -> Model:
    """small_model with its hexahedra of a crushable core (sigma_c 0.5 MPa, densification at 0.6),
    one_point type 6: crushable foam (ldem.model.foam)."""
    core = Material(**{**preset("core").__dict__, "sigma_c": 0.5e6, "densification_strain": 0.6})
    model = small_model(sigma_c=0.5e6, hex_material=0, spec=ElementSpec("one_point", 6, 1.0))
    return Model(**{**model.__dict__, "materials": (core,) + model.materials[1:]})


@pytest.mark.parametrize("units", ["SI", "t-mm-s"])
def test_crushable_foam_hexahedra_are_written_mat_crushable_foam(tmp_path, units):
    model = foam_model()
    core = model.materials[0]
    text, report = export(model, tmp_path, units)
    deck = pydyna(text)
    u = UNITS[units]
    (mat,) = kwds(deck, "MAT", "CRUSHABLE_FOAM")
    assert mat.e * u.stress == pytest.approx(core.E, rel=R9) and mat.pr == pytest.approx(core.nu)
    assert mat.tsc * u.stress == pytest.approx(core.sigma_p, rel=R9) and mat.damp == 0.0
    (curve,) = [c for c in kwds(deck, "DEFINE", "CURVE") if c.lcid == mat.lcid]
    pts = curve.curves[["a1", "o1"]].to_numpy(float) * [1.0, u.stress]
    np.testing.assert_allclose(pts, [[0, 0.5e6], [0.6, 0.5e6], [1.0, 0.5e6 + core.E * 0.4]], rtol=R9)
    parts = [p.parts.iloc[0] for p in kwds(deck, "PART")]
    assert [int(p["mid"]) for p in parts].count(mat.mid) == 1
    assert not any(e.mid == mat.mid for e in kwds(deck, "MAT", "ELASTIC"))
    (w,) = [w for w in report["warnings"] if "hexahedra of materials" in w]
    assert "8 one_point hexahedra of materials ['core'] are crushable foam" in w and "DAMP = 0" in w


CONFIG = tension_toml(displacement="4.0e-4", duration="1e-3", rise_time="1e-4", t_end="1e-3",
                      solver_extra="damping_alpha = 50.0")


def test_export_config(tmp_path, capsys):
    """`ldem export-dyna`: the model of a config file as a deck, and its report beside it."""
    cfg = tmp_path / "tension.toml"
    cfg.write_text(CONFIG)
    out = tmp_path / "deck" / "tension.k"
    assert main(["export-dyna", str(cfg), "--out", str(out), "--units", "t-mm-s", "--classes", "8"]) == 0
    report = json.loads((tmp_path / "deck" / "tension.k.json").read_text())
    assert out.is_file() and report["units"] == "t-mm-s" and report["n_bars"] > 0
    deck = pydyna(out.read_text())
    assert deck.title == "tension; 4 x 2 x 2 modules"
    assert len(kwds(deck, "ELEMENT", "MASS")) == report["n_masses"]
    prep = prepare(read_toml(cfg))   # what the command does, with units it does not offer
    with pytest.raises(InputError, match="units"):
        write_deck(prep.model, prep.settings, prep.dt, tmp_path / "x.k", units="cgs")
    assert not (tmp_path / "x.k").exists()


# --- element formulations: parts per (material, formulation) -----------------------------------

def mixed_model() -> Model:
    """small_model's lattice tied to three blocks of 1 x 2 x 2 hexahedra: skin one_point IHQ 6
    QM 0.5, core selective_reduced, skin incompatible_modes."""
    from ldem.model import ElementSpec
    from ldem.model.mesh import merge_meshes
    base = small_model(hexes=False)
    lines = [0.0, 1e-3, 2e-3]
    blocks = [(3e-3, 1, ElementSpec("one_point", 6, 0.5)), (4e-3, 0, ElementSpec("selective_reduced")),
              (5e-3, 1, ElementSpec())]
    mesh = merge_meshes([structured_hex_mesh([x, x + 1e-3], lines, lines, np.full((1, 2, 2), m, np.int64),
                                             ("core", "skin"), spec) for x, m, spec in blocks], 1e-9)
    lat = LatticePart(base.X, base.mass, base.bars)
    node_sets = {"left": Box(hi=(0.0, None, None)), "right": Box(lo=(6e-3, None, None))}
    cons = (Constraint("support", "left", (0, 1, 2)), Constraint("pull", "right", (0,), 2e-4, Ramp("linear", 1e-3)))
    return assemble(Parts(base.materials, lat, mesh), Tie(1e-9),
                    BoundaryConditions(node_sets, constraints=cons, load=LoadMeasure("pull")))


def test_solid_parts_per_material_and_formulation(tmp_path):
    """One part per (material, formulation): *SECTION_SOLID ELFORM 1 (one_point and the
    incompatible-mode element) or 2 (selective_reduced), *HOURGLASS IHQ / QM per part (6 / 0.5
    for one_point IHQ 6, 6 / 1.0 for the incompatible-mode element, none for ELFORM 2), read
    back by PyDyna; every card still fits its columns and reads back field by field."""
    m = mixed_model()
    text, report = export(m, tmp_path)
    deck = pydyna(text)
    (sol,) = kwds(deck, "ELEMENT", "SOLID")
    parts = {int(p.parts["pid"][0]): p.parts.iloc[0] for p in kwds(deck, "PART")}
    sections = {s.secid: s.elform for s in kwds(deck, "SECTION", "SOLID")}
    hourglass = {h.hgid: (h.ihq, h.qm) for h in kwds(deck, "HOURGLASS")}
    mats = {e.mid: e for e in kwds(deck, "MAT", "ELASTIC")}
    pid = sol.elements["pid"].to_numpy(int)
    h = m.hexes
    expected = {("skin", "one_point IHQ 6 QM 0.5"): (1, (6, 0.5)), ("core", "selective_reduced"): (2, None),
                ("skin", "incompatible_modes"): (1, (6, 1.0))}
    got = {}
    for e in range(h.n_hex):
        p = parts[pid[e]]
        key = (m.materials[h.material_id[e]].name, h.specs[h.spec_id[e]].label)
        got[key] = (sections[p["secid"]], hourglass.get(p["hgid"]) if p["hgid"] else None)
        assert mats[p["mid"]].e == pytest.approx(m.materials[h.material_id[e]].E, rel=1e-5)
    assert got == expected
    assert [(r["material"], r["formulation"], r["n_hex"]) for r in report["hex_parts"]] == [
        ("core", "selective_reduced", 4), ("skin", "one_point IHQ 6 QM 0.5", 4), ("skin", "incompatible_modes", 4)]
    test_every_card_fits_its_columns(m, tmp_path)
    test_pydyna_reads_every_field_where_we_wrote_it(m, tmp_path)


# --- rigid bodies in contact ---------------------------------------------------------------------

def with_bodies(model) -> Model:
    """``model`` with a pad (turned by 0.1 rad, free to turn, mu = 0.2) pressed down on its top
    face and a fixed roller under its bottom face."""
    top = np.flatnonzero(model.X[:, 1] >= 2e-3 - 1e-12)
    bottom = np.flatnonzero(model.X[:, 1] <= 1e-12)
    press = RigidBody("press", Pad(2e-3, 0.5e-3), (1.5e-3, 2.6e-3), "top",
                      RigidMotion(1, -1e-4, Ramp("smooth_linear", 1e-3, 1e-4), "free"), Penalty(1e5, friction=0.2),
                      angle=0.1)
    roller = RigidBody("roller", Cylinder(1e-3), (1.5e-3, -1.0e-3), "bottom")
    return replace(model, contacts=(Contact(press, top, np.full(len(top), 1e5)),
                                    Contact(roller, bottom, np.full(len(bottom), 1e5))))


@pytest.fixture(scope="module")
def sandwich():
    """A small three-point-bending sandwich: a free loading cylinder with friction 0.1 and two
    supporting cylinders (docs/contact.md), 20 x 3 x 1 modules of 2 mm."""
    from ldem.scenarios.sandwich import build, parse_params
    p = parse_params(dict(type="sandwich_bending", lattice=dict(shape=[20, 3, 1], module_size=2e-3),
                          mesh=dict(h_far=0.04, h_core_far=0.04),
                          loading=dict(device="cylinder", device_rotation="free", device_friction=0.1,
                                       support_device="cylinder")))
    return build(p).model


def _surface_gaps(body, points) -> np.ndarray:
    """Signed distances [m] of ``points`` (n, 3) from the body's true surface (ldem's own gap)."""
    g, _ = ldem_gaps(Contact(body, np.arange(len(points)), np.ones(len(points))), points)
    return g


def test_rigid_shells_lie_on_the_body_surface(model):
    """Shell nodes on the cylinder / pad surface to 1e-12 of its radius; facet midpoints inside by
    at most the sag FACET_SAG r, which is the shells' thickness; the shells span the model's z."""
    z = (model.X[:, 2].min(), model.X[:, 2].max())
    for c in with_bodies(model).contacts:
        nodes, shells = rigid.rigid_mesh(c.body, z)
        r = c.body.shape.edge_radius
        assert np.abs(_surface_gaps(c.body, nodes)).max() <= 1e-12 * r
        mid = 0.5 * (nodes[shells[:, 0]] + nodes[shells[:, 1]])
        sag = -_surface_gaps(c.body, mid)
        assert sag.min() >= -1e-12 * r and sag.max() <= rigid.FACET_SAG * r
        assert rigid.shell_thickness(c.body) == pytest.approx(sag.max(), rel=1e-9)
        assert nodes[:, 2].min() < z[0] and nodes[:, 2].max() > z[1]
        e1, e2 = nodes[shells[:, 1]] - nodes[shells[:, 0]], nodes[shells[:, 3]] - nodes[shells[:, 0]]
        normal = np.cross(e1, e2)[:, :2]
        assert np.all(np.einsum("ij,ij->i", normal, mid[:, :2] - c.body.centre()) > 0)   # outward


def test_rigid_shells_in_the_deck(model, tmp_path):
    """The deck's shell nodes (read back, 9 digits) lie on the bodies' surfaces; each body is one
    rigid part of *MAT_RIGID (steel), its section as thick as its facets' sag."""
    m = with_bodies(model)
    text, report = export(m, tmp_path, "t-mm-s")
    deck = pydyna(text)
    (nodes,) = kwds(deck, "NODE")
    X = nodes.nodes[["x", "y", "z"]].to_numpy(float) * 1e-3
    np.testing.assert_allclose(X[:m.n_nodes], m.X, rtol=R9, atol=R9 * np.abs(m.X).max())
    (shells,) = kwds(deck, "ELEMENT", "SHELL")
    el = shells.elements
    rigid_mats = {r.mid: r for r in kwds(deck, "MAT", "RIGID")}
    parts = {int(p.parts["pid"][0]): p.parts.iloc[0] for p in kwds(deck, "PART")}
    sections = {s.secid: s for s in kwds(deck, "SECTION", "SHELL")}
    for c, row in zip(m.contacts, report["rigid_bodies"]):
        pid = row["part"]
        mine = el[el["pid"] == pid]
        assert len(mine) == row["n_shells"] and parts[pid]["mid"] in rigid_mats
        ids = np.unique(mine[["n1", "n2", "n3", "n4"]].to_numpy(int)) - 1
        assert ids.min() >= m.n_nodes
        r = c.body.shape.edge_radius
        assert np.abs(_surface_gaps(c.body, X[ids])).max() <= 1e-8 * (r + np.abs(X).max())
        mat = rigid_mats[parts[pid]["mid"]]
        assert (mat.ro * 1e12, mat.e * 1e6, mat.pr) == pytest.approx((rigid.RIGID_RHO, rigid.RIGID_E, rigid.RIGID_NU))
        assert sections[parts[pid]["secid"]].t1 * 1e-3 == pytest.approx(rigid.shell_thickness(c.body), rel=1e-5)
    assert [w for w in report["warnings"] if "rigid" in w] == [w for w in report["warnings"] if "['press']" in w]
    test_pydyna_reads_every_field_where_we_wrote_it(m, tmp_path)


def test_contact_cards_reference_exactly_the_contact_nodes(sandwich, tmp_path):
    """Per body: *CONTACT_AUTOMATIC_NODES_TO_SURFACE, its SURFA a node set (type 4) of exactly the
    contact's nodes (deck ids = index + 1), its SURFB the body's rigid part (type 3), FS = FD = mu,
    LS-DYNA's penalty unscaled; constraints: fixed supports, the loading cylinder free about z."""
    text, report = export(sandwich, tmp_path)
    deck = pydyna(text)
    sets = {s.sid: s for s in kwds(deck, "SET", "NODE_LIST")}
    contacts = {k.cid: k for k in kwds(deck, "CONTACT", "AUTOMATIC_NODES_TO_SURFACE")}
    rigid_mats = {r.mid: r for r in kwds(deck, "MAT", "RIGID")}
    assert len(contacts) == len(sandwich.contacts) == 3
    for j, (c, row) in enumerate(zip(sandwich.contacts, report["rigid_bodies"])):
        k = contacts[j + 1]
        assert (k.surfatyp, k.surfbtyp, k.surfb) == (4, 3, row["part"]) and k.heading == c.name
        assert list(sets[k.surfa].nodes) == (c.node_ids + 1).tolist()
        assert k.fs == k.fd == pytest.approx(c.body.penalty.friction) and k.sfsa == k.sfsb == 1.0
        mat = rigid_mats[row["part"]]
        assert mat.cmo == 1.0
        assert (mat.con1, mat.con2) == ((6.0, 4.0) if c.name == "load" else (7.0, 7.0))
    assert any("turn freely" in w for w in report["warnings"])
    assert not any("not written" in w for w in report["warnings"])
    assert "reaction of 'load' (RCFORC)" in text and "*DATABASE_RCFORC" in text


def test_prescribed_rigid_motion_uses_the_load_ramp(sandwich, tmp_path):
    """The loading body moves by *BOUNDARY_PRESCRIBED_MOTION_RIGID along y (DOF 2, VAD 2), SF =
    its amplitude, LCID the curve of its ramp (as for prescribed displacements); supports do not."""
    for units in ("SI", "kg-mm-ms"):
        text, report = export(sandwich, tmp_path, units)
        u = UNITS[units]
        deck = pydyna(text)
        (mot,) = kwds(deck, "BOUNDARY", "PRESCRIBED_MOTION_RIGID")
        load = next(c for c in sandwich.contacts if c.name == "load")
        assert (mot.pid, mot.dof, mot.vad) == (report["rigid_bodies"][0]["part"], 2, 2)
        assert mot.sf * u.length == pytest.approx(load.body.motion.displacement, rel=1e-6)
        curves = {c.lcid: c for c in kwds(deck, "DEFINE", "CURVE")}
        ramp = curves[mot.lcid].curves[["a1", "o1"]].to_numpy(float) * [u.time, 1.0]
        np.testing.assert_allclose(ramp, ramp_points(load.body.motion.ramp, SETTINGS.t_end), rtol=R13, atol=R13)
        assert curves[mot.lcid].title == "ramp of load"


# --- crushing ----------------------------------------------------------------------------------

def _crush_law(eps, EA, eps_c, eps_d):
    """ldem's monotonic compression (ldem.kernels.bars): EA max(eps, min(eps + eps_d, 0) - eps_c)."""
    return EA * np.maximum(eps, np.minimum(eps + eps_d, 0.0) - eps_c)


@pytest.mark.parametrize("eps_d", [np.inf, 0.6])
def test_crushing_curve_has_the_plateau_and_densification(eps_d):
    EA, L0, ep, eu, ec = 3.0, 1e-3, 0.02, 0.11, 0.018
    pts = loading_curve(ep, eu, EA, L0, ec, eps_d)
    comp = pts[pts[:, 0] < 0]
    plateau = comp[np.isclose(comp[:, 1], comp[:, 1].max())]
    assert plateau[:, 1] == pytest.approx(-EA * ec, rel=1e-12) and plateau[-1, 0] == pytest.approx(-ec * L0, rel=1e-12)
    eps = np.linspace(pts[0, 0] / L0, 0.0, 4001)
    np.testing.assert_allclose(np.interp(eps * L0, pts[:, 0], pts[:, 1]), _crush_law(eps, EA, ec, eps_d),
                               rtol=0, atol=1e-12 * EA)
    inside = np.linspace(-ec, 0.0, 101)
    np.testing.assert_allclose(np.interp(inside * L0, pts[:, 0], pts[:, 1]), EA * inside, rtol=1e-12, atol=1e-15)
    end_slope = (pts[1, 1] - pts[0, 1]) / (pts[1, 0] - pts[0, 0])
    assert end_slope == pytest.approx(EA / L0 if np.isfinite(eps_d) else 0.0, abs=1e-9 * EA / L0)
    np.testing.assert_array_equal(pts[-4:], loading_curve(ep, eu, EA, L0)[1:])   # tension unchanged
    peak, energy = rediscretisation_errors(pts, curve_lcint(2e-3, (pts[-1, 0] - pts[0, 0]) / (eu * L0)))
    assert 0.0 <= peak <= 2e-3 and abs(energy) <= 2e-3


def test_non_crushable_curves_are_unchanged():
    EA, L0, ep, eu = 3.0, 1e-3, 0.02, 0.11
    d_u = eu * L0
    expected = [[-COMPRESSION * d_u, -COMPRESSION * EA / L0 * d_u], [0, 0], [ep * L0, EA * ep], [d_u, 0],
                [(1 + TAIL) * d_u, 0]]
    np.testing.assert_array_equal(loading_curve(ep, eu, EA, L0), expected)
    np.testing.assert_array_equal(loading_curve(ep, eu, EA, L0, np.inf, 0.6), expected)


def test_s06_with_the_curves_follows_ldem_in_compression_and_unloading():
    """One bar compressed past densification and unloaded to zero force: ldem's kernel
    (reference) against S06 as its card describes it, the loading curve while loading, the
    unloading line of slope EA / L0 shifted to where unloading starts."""
    EA, L0, ep, eu, ec, ed = 3.0, 1e-3, 0.02, 0.11, 0.018, 0.3
    pts = loading_curve(ep, eu, EA, L0, ec, ed)
    down = np.linspace(0.0, -0.4, 401)
    d1 = down[-1] * L0
    f1 = np.interp(d1, pts[:, 0], pts[:, 1])
    up = np.linspace(down[-1], down[-1] - f1 / EA, 201)[1:]
    s06 = np.r_[np.interp(down * L0, pts[:, 0], pts[:, 1]), f1 + EA / L0 * (up * L0 - d1)]
    bars = np.array([[0, 1]])
    hist, crush = np.zeros(1), np.zeros(1)
    ldem = []
    for eps in np.r_[down, up]:
        x = np.array([[0.0, 0, 0], [L0 * (1 + eps), 0, 0]])
        f, hist, crush = bar_forces_ref(x, bars, np.array([L0]), np.array([EA]), np.array([ep]), np.array([eu]),
                                        hist, 0, crush, np.array([ec]), np.array([ed]))
        ldem.append(f[1, 0])
    np.testing.assert_allclose(ldem, s06, rtol=0, atol=1e-9 * EA)


def test_crushable_bars_in_the_deck(tmp_path):
    """Each crushable class's curve has its plateau at -EA eps_c of its bars (13 written digits)
    and CYI just inside it; the classes keep eps_c exactly (normal and diagonal differ)."""
    m = small_model(hexes=False, sigma_c=0.5e6, densification=0.6)
    text, report = export(m, tmp_path)
    deck = pydyna(text)
    sc = strength_classes(m.bars, N_CLASSES)
    np.testing.assert_array_equal(sc.eps_c[sc.bar_class], m.bars.eps_c_uniaxial())
    assert any("module criterion" in w for w in report["warnings"])
    np.testing.assert_array_equal(sc.eps_d[sc.bar_class], m.bars.eps_d)
    curves = {c.lcid: c for c in kwds(deck, "DEFINE", "CURVE")}
    mats = {k.mid: k for k in kwds(deck, "MAT", "SPRING_GENERAL_NONLINEAR")}
    for i in range(sc.n_classes):
        f_c = sc.EA[i] * sc.eps_c[i]
        pts = curves[mats[i + 1].lcdl].curves[["a1", "o1"]].to_numpy(float)
        comp = pts[pts[:, 0] < 0]
        assert comp[1, 1] == pytest.approx(-f_c, rel=1e-12) and comp[2, 1] == pytest.approx(-f_c, rel=1e-12)
        assert comp[2, 0] == pytest.approx(-sc.eps_c[i] * sc.L0[i], rel=1e-12)
        assert -f_c < mats[i + 1].cyi < -0.999 * f_c
        assert report["classes"][i]["eps_c"] == sc.eps_c[i]
    assert report["lcint"] == curve_lcint(2e-3, max((0.6 * 1.5 * L + e_u * L * 1.5) / (e_u * L)
                                                    for L, e_u in zip(sc.L0, sc.eps_u)))


def test_strength_classes_bin_by_eps_c():
    """Bars equal but for eps_c fall into different classes, each keeping its eps_c."""
    n = 40
    one = np.ones(n)
    eps_c = np.where(np.arange(n) % 2, 0.01, 0.02)
    bars = BarSet(np.zeros((n, 2), np.int64), 1e-3 * one, one, 0.02 * one, 0.1 * one, np.zeros(n, np.int8),
                  np.zeros(n, np.int32), one, eps_c=eps_c, eps_d=np.full(n, np.inf))
    sc = strength_classes(bars, 4)
    assert sc.n_classes == 2 and sc.n_groups == 2
    np.testing.assert_array_equal(sc.eps_c[sc.bar_class], eps_c)
    assert np.all(np.isinf(sc.eps_d))
    plain = strength_classes(replace(bars, eps_c=None, eps_d=None), 4)
    assert plain.n_classes == 1 and np.all(np.isinf(plain.eps_c))
