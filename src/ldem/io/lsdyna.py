"""Export a Model as an LS-DYNA keyword deck: the LDEM inside LS-DYNA (paper Section 3).

The paper builds its hybrid model in LS-DYNA from discrete springs (COMBI165) for the bars,
point masses (MASS166) for the lattice's lumped masses and solids (SOLID164) for the region
without fracture, tied at coincident nodes (CPINTF). The deck written here is that model in
keyword form:

* one ``*NODE`` per model node (id = index + 1); bars and hexahedra share nodes, so the tie
  needs no constraint;
* bars as ``*ELEMENT_DISCRETE`` with ``*MAT_SPRING_GENERAL_NONLINEAR`` (S06). The loading
  curve (:mod:`ldem.io.lsdyna_curves`) is the bar law of ``ldem.kernels.bars`` as force F [N] against deflection d = eps L0
  [m]: F = (EA / L0) d in compression and up to d_p = eps_p L0, linear softening to zero at
  d_u = eps_u L0, flat zero beyond (LS-DYNA extrapolates curves, so the curve ends flat); a
  crushable bar's compression branch has the plateau -EA eps_c from d = -eps_c L0 and, past
  the densification strain, the slope EA / L0 again (CYI just inside the plateau).
  Unloading follows the initial stiffness EA / L0 (the unloading curve, shifted by LS-DYNA
  to the point where unloading starts): the residual law (law 0);
* a discrete material belongs to a part, so the random strengths are binned into strength
  classes (:func:`strength_classes`), one part + material + curve each;
* the lattice's lumped masses as ``*ELEMENT_MASS`` (the hexahedra get theirs from the density
  of ``*MAT_ELASTIC``); hexahedra as ``*ELEMENT_SOLID``, one part per material and element
  formulation (:func:`solid_section`): ELFORM and ``*HOURGLASS`` IHQ, QM as the formulation
  says (the incompatible-mode element as ELFORM = 1 with IHQ = 6, QM = 1, its LS-DYNA analogue);
* rigid bodies in contact as rigid shell parts with a nodes-to-surface contact
  (:mod:`ldem.io.lsdyna_rigid`);
* supports, prescribed displacements, mass-proportional damping, time step, outputs.

SI inside; the deck is in one consistent system of :data:`UNITS`, named in its header.
docs/lsdyna.md says how to run the deck and how its results compare with ldem's.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ldem import __version__
from ldem.dynamics.timestep import DT_SAFETY
from ldem.errors import InputError
from ldem.io import lsdyna_rigid as rigid
from ldem.io.atomic import write_text
from ldem.io.lsdyna_cards import ASCII_DATABASES, MAX_ID_8, card, curve_lines, real, text
from ldem.io.lsdyna_curves import (COMPRESSION, CURVE_TOLERANCE, TAIL, curve_lcint, curve_span, loading_curve,
                                   ramp_points, rediscretisation_errors, unloading_curve, yield_forces)
from ldem.model.materials import BarLaw
from ldem.model.mesh import hex_critical_time_steps, lumped_masses

log = logging.getLogger(__name__)



@dataclass(frozen=True)
class Units:
    """A consistent unit system: the size in SI of one deck unit of length, mass and time."""

    name: str
    length: float
    mass: float
    time: float
    labels: tuple

    @property
    def force(self) -> float:
        return self.mass * self.length / self.time ** 2

    @property
    def stress(self) -> float:
        return self.force / self.length ** 2

    @property
    def density(self) -> float:
        return self.mass / self.length ** 3

    @property
    def energy(self) -> float:
        return self.force * self.length

    def header(self) -> str:
        names = ("length", "mass", "time", "force", "stress", "energy")
        return " | ".join(f"{n} {lab}" for n, lab in zip(names, self.labels))


UNITS = {
    "SI": Units("SI", 1.0, 1.0, 1.0, ("m", "kg", "s", "N", "Pa", "J")),
    "kg-mm-ms": Units("kg-mm-ms", 1e-3, 1.0, 1e-3, ("mm", "kg", "ms", "kN", "GPa", "J (kN mm)")),
    "t-mm-s": Units("t-mm-s", 1e-3, 1e3, 1.0, ("mm", "t", "s", "N", "MPa", "mJ (N mm)")),
}


# --- strength classes ---------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class StrengthClasses:
    """Bars binned into classes that share one loading curve (SI units).

    bar_class : (n_bars,) int64, the class of each bar. Per class (n_classes,): material_id,
    kind, L0 [m], EA [N], eps_p, eps_u, eps_c, eps_d [-] (the compressive yield and
    densification strains, inf: none), n_bars. The classing keeps material, kind, L0, EA,
    eps_u / eps_p, eps_c and eps_d of the bars exactly and bins eps_p; ``errors`` gives its largest relative
    error on eps_p and on the rupture energy G_f A* = EA eps_p eps_u L0 / 2 of a bar, and the
    relative error on the total rupture energy.
    """

    bar_class: np.ndarray
    material_id: np.ndarray
    kind: np.ndarray
    L0: np.ndarray
    EA: np.ndarray
    eps_p: np.ndarray
    eps_u: np.ndarray
    eps_c: np.ndarray
    eps_d: np.ndarray
    n_bars: np.ndarray
    n_groups: int
    errors: dict

    @property
    def n_classes(self) -> int:
        return len(self.eps_p)


def _significant(v, digits=10):
    """v rounded to ``digits`` significant digits (a key for values equal up to round-off)."""
    v = np.asarray(v, float)
    scale = 10.0 ** (np.floor(np.log10(np.abs(v))) - digits + 1)
    return np.round(v / scale) * scale


def _strain_key(eps) -> np.ndarray:
    """A grouping key of strains (n,) that may be inf (none): significant digits, -1 for inf."""
    eps = np.asarray(eps, float)
    finite = np.isfinite(eps)
    return np.where(finite, _significant(np.where(finite, eps, 1.0)), -1.0)


def crushing_strains_of(bars) -> tuple[np.ndarray, np.ndarray]:
    """(eps_c, eps_d) (n_bars,) [-] of a BarSet, inf where a bar does not crush or densify. A
    discrete beam crushes on its own: a crushable module's diagonals get the module's yield
    strain (BarSet.eps_c_uniaxial), which holds where they shorten alike (uniaxial states)."""
    none = np.full(bars.n_bars, np.inf)
    if not bars.crushes:
        return none, none
    return np.asarray(bars.eps_c_uniaxial(), float), (none if bars.eps_d is None else np.asarray(bars.eps_d, float))


def strength_classes(bars, n_per_group: int = 64) -> StrengthClasses:
    """Bin ``bars`` (a BarSet) into strength classes.

    Bars are first grouped by (material, kind, L0, EA, eps_u / eps_p, eps_c, eps_d), which a
    curve must keep exactly (EA differs within a material and kind: surface edge bars have 1/4 or 1/2 of the
    area); within a group, eps_p is binned into ``n_per_group`` bins of equal width in
    log(eps_p), and each class takes 2 a b / (a + b), with a, b the smallest and largest eps_p
    of its bars, which minimises the largest relative error (b - a) / (a + b).
    """
    if bars.n_bars == 0:
        z = np.zeros(0)
        return StrengthClasses(np.zeros(0, np.int64), np.zeros(0, np.int32), np.zeros(0, np.int8), z, z,
                               z, z, z, z, np.zeros(0, np.int64), 0, dict(eps_p_max_rel_error=0.0,
                               energy_max_rel_error=0.0, energy_total_rel_error=0.0))
    ratio = bars.eps_u / bars.eps_p
    eps_c, eps_d = crushing_strains_of(bars)
    keys = np.column_stack([bars.material_id, bars.kind, _significant(bars.L0), _significant(bars.EA),
                            _significant(ratio), _strain_key(eps_c), _strain_key(eps_d)])
    _, group = np.unique(keys, axis=0, return_inverse=True)
    group = group.reshape(-1)
    log_e = np.log(bars.eps_p)
    lo = np.full(group.max() + 1, np.inf)
    hi = np.full(group.max() + 1, -np.inf)
    np.minimum.at(lo, group, log_e)
    np.maximum.at(hi, group, log_e)
    span = (hi - lo)[group]
    frac = np.divide(log_e - lo[group], span, out=np.zeros_like(span), where=span > 1e-12)
    b = np.minimum((n_per_group * np.clip(frac, 0.0, 1.0)).astype(np.int64), n_per_group - 1)
    _, first, cls = np.unique(group * n_per_group + b, return_index=True, return_inverse=True)
    cls = cls.reshape(-1)
    a = np.full(len(first), np.inf)
    z = np.zeros(len(first))
    np.minimum.at(a, cls, bars.eps_p)
    np.maximum.at(z, cls, bars.eps_p)
    eps_p = 2.0 * a * z / (a + z)
    eps_u = eps_p * ratio[first]
    sc = StrengthClasses(bar_class=cls.astype(np.int64), material_id=bars.material_id[first].astype(np.int32),
                         kind=bars.kind[first].astype(np.int8), L0=bars.L0[first].astype(float),
                         EA=bars.EA[first].astype(float), eps_p=eps_p, eps_u=eps_u, eps_c=eps_c[first],
                         eps_d=eps_d[first],
                         n_bars=np.bincount(cls, minlength=len(first)), n_groups=int(group.max() + 1),
                         errors={})
    sc.errors.update(classing_errors(bars, sc))
    return sc


def classing_errors(bars, sc: StrengthClasses) -> dict:
    """Largest relative errors the classing makes on eps_p and on G_f A* of a bar, and on
    the total rupture energy of all bars."""
    c = sc.bar_class
    exact = bars.rupture_energy()
    binned = 0.5 * sc.EA[c] * sc.eps_p[c] * sc.eps_u[c] * sc.L0[c]
    return dict(eps_p_max_rel_error=float(np.max(np.abs(sc.eps_p[c] / bars.eps_p - 1.0))),
                energy_max_rel_error=float(np.max(np.abs(binned / exact - 1.0))),
                energy_total_rel_error=float(binned.sum() / exact.sum() - 1.0))


# --- masses ---------------------------------------------------------------------------------

def lattice_masses(model) -> np.ndarray:
    """The lattice part of the nodal masses (n_nodes,) [kg]: the model's mass less the lumped
    masses rho V / 8 of the hexahedra, which LS-DYNA takes from the density of their material.
    """
    mass = np.asarray(model.mass, float).copy()
    h = model.hexes
    if h.n_hex:
        rho = np.array([m.rho for m in model.materials])[h.material_id]
        mass -= lumped_masses(model.X, h.nodes, rho)
    scale = max(float(np.max(np.abs(model.mass))), 1e-300)
    bad = np.flatnonzero(mass < -1e-9 * scale)
    if len(bad):
        raise InputError([f"nodes {(bad[:10] + 1).tolist()} (deck ids): nodal mass is below the hexahedra's "
                          f"share rho V / 8 (by up to {-mass[bad].min():.4g} kg); the model's masses do not "
                          "include its hexahedra's, so the lattice masses cannot be separated"])
    mass[np.abs(mass) <= 1e-12 * scale] = 0.0
    return np.maximum(mass, 0.0)


# --- checks ---------------------------------------------------------------------------------

def option_problems(units: str, n_classes) -> list[str]:
    """Problems of the export options, one line each."""
    out = []
    if units not in UNITS:
        out.append(f"units = {units!r}: must be one of {sorted(UNITS)} (consistent unit systems)")
    if isinstance(n_classes, bool) or not isinstance(n_classes, (int, np.integer)) or n_classes < 1:
        out.append(f"classes = {n_classes!r}: must be an integer >= 1 (strength classes per group of bars)")
    return out


def export_problems(model, units: str, n_classes) -> list[str]:
    """Everything that keeps ``model`` from being written as a deck, one line each."""
    out = option_problems(units, n_classes)
    b = model.bars
    if b.n_bars and b.law == BarLaw.DAMAGE:
        out.append(f"lattice.law = 'damage' (all {b.n_bars} bars): LS-DYNA's discrete springs cannot unload "
                   "to the origin (S06 shifts one unloading curve to the unloading point; S04 is elastic; "
                   "S08 unloads with a fixed stiffness); export a model with lattice.law = 'residual'")
    for name, bad in (("EA <= 0 N or L0 <= 0 m", (b.EA <= 0) | (b.L0 <= 0)),
                      ("eps_p <= 0", b.eps_p <= 0),
                      ("eps_u <= eps_p (a vertical drop is no force-deflection curve)", b.eps_u <= b.eps_p)):
        ids = np.flatnonzero(bad)
        if len(ids):
            out.append(f"bars {ids[:10].tolist()}{' ...' if len(ids) > 10 else ''} (ldem ids; deck element "
                       f"id = id + 1): {name}")
    if model.forces:
        out.append(f"loads {[f.name for f in model.forces]}: nodal force loads are not written to LS-DYNA decks "
                   "(*LOAD_NODE_SET); export a model with prescribed displacements")
    n_rigid = sum(3 * len(rigid.capsule_outline(c.body.shape.half_length, c.body.shape.edge_radius))
                  for c in model.contacts)                     # two rings of nodes, one of shells
    n_ids = model.n_nodes + b.n_bars + model.hexes.n_hex + model.n_nodes + n_rigid
    if n_ids >= MAX_ID_8:
        out.append(f"model size: {n_ids} node and element ids: the deck's 8-digit id fields hold < {MAX_ID_8} "
                   "(LONG=Y format is not written)")
    return out


# --- the deck -------------------------------------------------------------------------------

def solid_section(spec) -> tuple:
    """(ELFORM, IHQ, QM) of an ElementSpec; IHQ and QM None where no hourglass control applies.

    The incompatible-mode element has no LS-DYNA counterpart: ELFORM = 1 with IHQ = 6 and
    QM = 1.0 (Belytschko-Bindeman assumed strain) is designed to reproduce its bending on
    rectangular elements (docs/elements.md, docs/lsdyna.md). ELFORM = 2 (fully integrated,
    selective reduced) has no hourglass modes.
    """
    if spec.formulation == "incompatible_modes":
        return 1, 6, 1.0
    if spec.formulation == "selective_reduced":
        return 2, None, None
    return 1, spec.hourglass_type, float(spec.hourglass_coefficient)


def hex_parts(hexes) -> tuple[list, np.ndarray]:
    """The solid parts: (material id, ElementSpec) pairs in order of (material, first use), and
    the part index of each hexahedron (n_hex,)."""
    specs = list(dict.fromkeys(hexes.specs))
    spec_of = np.array([specs.index(s) for s in hexes.specs], np.int64)[hexes.spec_id] if hexes.n_hex else \
        np.zeros(0, np.int64)
    keys, part = np.unique(np.column_stack([hexes.material_id.astype(np.int64), spec_of]), axis=0,
                           return_inverse=True)
    return [(int(m), specs[int(k)]) for m, k in keys], part.reshape(-1)


@dataclass(frozen=True)
class _Ids:
    """Id plan of a deck: parts, curves, sets and elements."""

    n_cls: int
    hex_parts: tuple
    n_unload: int
    n_bars: int
    n_hex: int

    def hex_part(self, index) -> int:
        """The part id of solid part ``index`` (into hex_parts)."""
        return self.n_cls + 1 + int(index)

    @property
    def unload_curve0(self) -> int:
        return self.n_cls + 1

    @property
    def motion_curve0(self) -> int:
        return self.n_cls + self.n_unload + 1


def write_deck(model, settings, dt: float, path, units: str = "SI", n_classes: int = 64, title: str = "",
               curve_tolerance: float = CURVE_TOLERANCE, d3plot_states: int = 50, mass_scaling_dt=None) -> dict:
    """Write ``model`` as an LS-DYNA keyword deck at ``path``; returns the export report.

    settings : SolverSettings (t_end, dt_safety, damping_alpha, output_interval); dt : the time
    step ldem uses [s]; units : a key of :data:`UNITS`; n_classes : strength classes per group
    of bars (see :func:`strength_classes`); mass_scaling_dt : the time step [s] ldem's mass
    scaling targeted (written as DT2MS), None without. Raises InputError, before anything is
    written, when the model cannot be expressed; the file appears complete or not at all.
    """
    problems = export_problems(model, units, n_classes)
    if problems:
        raise InputError(problems)
    lines, report = deck_lines(model, settings, dt, UNITS[units], int(n_classes), title,
                               curve_tolerance, d3plot_states, mass_scaling_dt)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_text(path, "\n".join(lines) + "\n")
    report["path"] = str(path)
    log.info("LS-DYNA deck %s: %d nodes, %d bars in %d parts, %d hexahedra", path, model.n_nodes,
             model.bars.n_bars, report["n_bar_parts"], model.hexes.n_hex)
    return report


def deck_lines(model, settings, dt, u: Units, n_classes, title="", curve_tolerance=CURVE_TOLERANCE,
               d3plot_states=50, mass_scaling_dt=None) -> tuple[list, dict]:
    """The lines of the deck and the export report (no I/O)."""
    sc = strength_classes(model.bars, n_classes)
    m_lat = lattice_masses(model)
    pairs, unload_of = _unloading_groups(sc)
    parts, part_of_hex = hex_parts(model.hexes)
    ids = _Ids(sc.n_classes, tuple(parts), len(pairs), model.bars.n_bars, model.hexes.n_hex)
    rig = _rigid_ids(model, ids, m_lat)
    meshes = rigid.rigid_meshes(model.contacts, (float(model.X[:, 2].min()), float(model.X[:, 2].max())))
    span = max((curve_span(class_curve(sc, i)) for i in range(sc.n_classes)), default=COMPRESSION + 1.0 + TAIL)
    lcint = curve_lcint(curve_tolerance, span)
    report = _report(model, settings, dt, u, sc, m_lat, lcint, mass_scaling_dt)
    report["rigid_bodies"] = _rigid_report(model, rig, meshes)
    report["classes_per_group"] = n_classes
    out = ["*KEYWORD", "*TITLE", card("TITLE", text(title or "ldem model", 80))]
    out += _header(model, u, sc, report)
    out += _controls(settings, dt, u, lcint, ids, model, report, mass_scaling_dt)
    out += _outputs(model, settings, dt, u, d3plot_states)
    out += _parts(model, u, sc, ids, unload_of) + rigid.part_lines(model.contacts, rig, u)
    report["hex_parts"] = [dict(part=ids.hex_part(i), material=model.materials[m].name, formulation=spec.label,
                                elform=solid_section(spec)[0], ihq=solid_section(spec)[1], qm=solid_section(spec)[2],
                                n_hex=int(np.count_nonzero(part_of_hex == i))) for i, (m, spec) in enumerate(parts)]
    out += _curves(sc, u, ids, pairs, lcint)
    out += _motion_curves(model, settings, u, ids, rig)
    out += _foam_curves(model, u, ids)
    out += _nodes(model, u, [m[0] for m in meshes])
    out += _elements(model, sc, ids, m_lat, u, part_of_hex) + rigid.element_lines(meshes, rig)
    out += _boundaries(model, u, ids) + rigid.boundary_lines(model.contacts, rig, u)
    out.append("*END")
    return out, report


def _rigid_ids(model, ids, m_lat) -> rigid.RigidIds:
    """Where the rigid bodies' ids start: after the parts, solid sections, curves (motion,
    lctm, foam), sets (constraints, gauges), nodes, elements and prescribed motions."""
    n_sections = len({solid_section(s)[0] for _, s in ids.hex_parts})
    n_foam = sum(is_foam_part(model.materials[m], s) for m, s in ids.hex_parts)
    n_motions = sum(len(c.components) for c in model.constraints if c.displacement != 0.0)
    return rigid.RigidIds(part0=ids.n_cls + len(ids.hex_parts) + 1, section0=2 + n_sections,
                          curve0=foam_curve0(model, ids) + n_foam,
                          set0=len(model.constraints) + len(model.gauges) + 1, node0=model.n_nodes + 1,
                          element0=ids.n_bars + ids.n_hex + int(np.count_nonzero(m_lat > 0)) + 1,
                          motion0=n_motions + 1)


def _rigid_report(model, rig, meshes) -> list:
    """One row per rigid body: its part, shells, contact nodes, MAT_RIGID constraints, sag."""
    return [dict(name=c.name, part=rig.part0 + j, shape=type(c.body.shape).__name__.lower(),
                 n_shells=len(shells), n_contact_nodes=len(c.node_ids),
                 con1_con2=list(rigid.rigid_constraints(c.body)), prescribed=c.body.prescribed,
                 facet_sag_m=rigid.shell_thickness(c.body))
            for j, (c, (_, shells)) in enumerate(zip(model.contacts, meshes))]


def _report(model, settings, dt, u, sc, m_lat, lcint, ms) -> dict:
    red = [rediscretisation_errors(class_curve(sc, i), lcint) for i in range(sc.n_classes)]
    names = model.material_names()
    warnings = []
    if ms is not None and model.hexes.n_hex:
        mats = model.materials
        mid = model.hexes.material_id
        E, nu, rho = (np.array([getattr(m, k) for m in mats])[mid] for k in ("E", "nu", "rho"))
        steps = hex_critical_time_steps(model.X, model.hexes.nodes, E, nu, rho)
        n_low = int(np.count_nonzero(_tssfac(settings) * steps < ms))
        if n_low:
            warnings.append(f"{n_low} hexahedra have a stable step below mass_scaling_dt = {ms:.4g} s from their "
                            "density alone: LS-DYNA's DT2MS adds mass to them on top of the nodal masses written")
    free = [c.name for c in model.contacts if c.body.free]
    if free:
        warnings.append(f"rigid bodies {free} turn freely about z: LS-DYNA turns them with the inertia of their "
                        "shells (MAT_RIGID density); ldem balances their moment at every step, without inertia")
    crush = [m.name for m in model.materials if m.sigma_c is not None]
    if model.bars.crushes and crush:
        n_crush = int(np.count_nonzero(np.isfinite(model.bars.eps_c)))
        warnings.append(f"{n_crush} bars of materials {crush} crush in compression (sigma_c): a crushed bar pulled "
                        "back into tension follows the curve's tension branch from the origin in LS-DYNA (S06 shifts "
                        "only its unloading line), in ldem the whole tension law shifted by its crushed strain")
    if model.bars.n_modules:
        warnings.append(f"{model.bars.n_modules} lattice modules crush by the module criterion (the module's "
                        "principal stresses): a discrete beam crushes on its own, so the deck gives each diagonal "
                        "its strain at sigma_c in uniaxial stress, which holds there and crushes a sheared lattice "
                        "at nu / (1 + nu) sigma_c instead of sigma_c and a confined one before sigma_c "
                        "(docs/calibration.md)")
    if model.foam is not None:
        foam = sorted({model.materials[i].name for i in model.hexes.material_id[model.foam.ids]})
        warnings.append(f"{model.foam.n_foam} one_point hexahedra of materials {foam} are crushable foam (sigma_c): "
                        "written *MAT_CRUSHABLE_FOAM (MAT_063) with DAMP = 0 (ldem has no rate term; LS-DYNA "
                        "recommends 0.05-0.5), its yield curve on 1 - V/V0 where ldem takes -tr(eps) (equal in "
                        "small strain)")
    return dict(
        units=u.name, unit_labels=u.header(), n_nodes=model.n_nodes, n_bars=model.bars.n_bars,
        n_hex=model.hexes.n_hex, n_masses=int(np.count_nonzero(m_lat > 0)),
        n_bar_parts=sc.n_classes, n_bar_groups=sc.n_groups,
        classing=dict(sc.errors), lcint=lcint,
        curve_peak_max_rel_error=max((r[0] for r in red), default=0.0),
        curve_energy_max_rel_error=max((abs(r[1]) for r in red), default=0.0),
        mass_lattice_kg=float(m_lat.sum()), mass_model_kg=float(np.sum(model.mass)),
        damping_valdmp=settings.damping_alpha * u.time, dt_s=float(dt), warnings=warnings,
        classes=[dict(part=i + 1, material=names[sc.material_id[i]], kind="diagonal" if sc.kind[i] else "normal",
                      L0_m=float(sc.L0[i]), EA_N=float(sc.EA[i]), eps_p=float(sc.eps_p[i]),
                      eps_u=float(sc.eps_u[i]), eps_c=_finite_or_none(sc.eps_c[i]),
                      eps_d=_finite_or_none(sc.eps_d[i]), n_bars=int(sc.n_bars[i])) for i in range(sc.n_classes)])


def _finite_or_none(v):
    """float(v), or None for inf (JSON has no inf)."""
    return float(v) if np.isfinite(v) else None


def _tssfac(settings) -> float:
    """LS-DYNA's TSSFAC: ldem's safety factor (a fixed dt is also imposed as the largest step)."""
    return settings.dt_safety if settings.dt is None and settings.dt_safety is not None else DT_SAFETY


def _header(model, u, sc, report) -> list:
    e = sc.errors
    lines = [f"$ written by ldem {__version__} (LDEM bars as discrete springs + hexahedra; docs/lsdyna.md)",
             f"$ units: {u.header()}",
             f"$ {sc.n_classes} bar parts in {sc.n_groups} groups: classing error eps_p <= "
             f"{e['eps_p_max_rel_error']:.3g}; rupture energy per bar <= {e['energy_max_rel_error']:.3g}; "
             f"total {e['energy_total_rel_error']:.3g}",
             f"$ curve rediscretisation LCINT = {report['lcint']}: peak force error <= "
             f"{report['curve_peak_max_rel_error']:.3g}"]
    if model.load is not None:
        source = "RCFORC" if any(c.name == model.load.name for c in model.contacts) else "BNDOUT"
        lines.append(f"$ ldem load_N = {model.load.sign:g} x {model.load.scale:g} x reaction of "
                     f"'{text(model.load.name, 60)}' ({source})")
    lines += [f"$ warning: {text(w, 200)}" for w in report["warnings"]]
    return lines


def _controls(settings, dt, u, lcint, ids, model, report, ms) -> list:
    tssfac = _tssfac(settings)
    dt2ms = -ms / tssfac / u.time if ms is not None else None
    lctm = ids.motion_curve0 + len(model.constraints)
    out = ["*CONTROL_TERMINATION", card("CONTROL_TERMINATION", settings.t_end / u.time),
           "*CONTROL_TIMESTEP", card("CONTROL_TIMESTEP", None, tssfac, 0, None, dt2ms, lctm),
           "*CONTROL_SOLUTION", card("CONTROL_SOLUTION", 0, None, None, lcint),
           "*CONTROL_ENERGY", card("CONTROL_ENERGY", 2, 2, 1, 2),
           "*DEFINE_CURVE_TITLE", card("TITLE", "largest time step: ldem's dt"),
           card("DEFINE_CURVE", lctm, 0, 1.0, 1.0, 0.0, 0.0, 0)]
    out += curve_lines(np.array([[0.0, dt], [1.1 * settings.t_end, dt]]) / u.time)
    if settings.damping_alpha > 0:
        out += ["*DAMPING_GLOBAL", card("DAMPING_GLOBAL", 0, report["damping_valdmp"], *[1.0] * 6)]
    return out


def _outputs(model, settings, dt, u, d3plot_states) -> list:
    dt_hist = settings.output_interval * dt / u.time
    dt_plot = settings.t_end / max(1, d3plot_states) / u.time
    out = ["*DATABASE_BINARY_D3PLOT", card("DATABASE_BINARY_D3PLOT", dt_plot)]
    hist = _history_sets(model)
    skip = {"DATABASE_DEFORC": model.bars.n_bars == 0, "DATABASE_NODOUT": not hist,
            "DATABASE_BNDOUT": not any(c.displacement != 0.0 for c in model.constraints)
            and not any(c.body.prescribed for c in model.contacts),
            "DATABASE_RCFORC": not model.contacts,
            "DATABASE_SPCFORC": not any(c.displacement == 0.0 for c in model.constraints)}
    for kw in ASCII_DATABASES:
        if not skip.get(kw, False):
            out += [f"*{kw}", card("DATABASE_ASCII", dt_plot if kw == "DATABASE_DEFORC" else dt_hist, 3)]
    for i in range(0, len(hist), 8):
        out += ["*DATABASE_HISTORY_NODE_SET", card("DATABASE_HISTORY_NODE_SET", *hist[i:i + 8])]
    return out


def _history_sets(model) -> list:
    """Set ids whose nodal histories go to NODOUT: the load's set and every gauge's."""
    n_c = len(model.constraints)
    names = [c.name for c in model.constraints]
    load = model.load.name if model.load is not None else None
    sets = [names.index(load) + 1] if load in names else []
    return sets + [n_c + 1 + i for i in range(len(model.gauges))]


def _parts(model, u, sc, ids, unload_of) -> list:
    names = model.material_names()
    out = []
    if sc.n_classes:
        out += ["*SECTION_DISCRETE", card("SECTION_DISCRETE", 1, 0, 0.0, 0.0, 0.0, 0.0),
                card("SECTION_DISCRETE_2", 0.0, 0.0)]
    for i in range(sc.n_classes):
        pid = i + 1
        kind = "diagonal" if sc.kind[i] else "normal"
        head = (f"bars {names[sc.material_id[i]]} {kind} EA {sc.EA[i]:.4g} N L0 {sc.L0[i]:.4g} m "
                f"eps_p {sc.eps_p[i]:.4g}" + (f" eps_c {sc.eps_c[i]:.4g}" if np.isfinite(sc.eps_c[i]) else ""))
        tyi, cyi = yield_forces(sc.EA[i], sc.eps_p[i], sc.eps_c[i])
        out += ["*MAT_SPRING_GENERAL_NONLINEAR_TITLE", card("TITLE", text(head, 80)),
                card("MAT_SPRING_GENERAL_NONLINEAR", pid, pid, ids.unload_curve0 + unload_of[i],
                     0.0, tyi / u.force, cyi / u.force),
                "*PART", card("HEADING", text(head, 70)), card("PART", pid, 1, pid, 0, 0)]
    sections = list(dict.fromkeys(solid_section(s)[0] for _, s in ids.hex_parts))        # secid 2, 3, ...
    controls = list(dict.fromkeys(solid_section(s)[1:] for _, s in ids.hex_parts if solid_section(s)[1]))
    for k, elform in enumerate(sections):
        out += ["*SECTION_SOLID", card("SECTION_SOLID", 2 + k, elform)]
    for k, (ihq, qm) in enumerate(controls):                                             # hgid 1, 2, ...
        out += ["*HOURGLASS", card("HOURGLASS", 1 + k, ihq, qm)]
    for i, (m_id, spec) in enumerate(ids.hex_parts):
        m = model.materials[m_id]
        pid = ids.hex_part(i)
        elform, ihq, qm = solid_section(spec)
        name = f"hex {m.name}" + ("" if spec.formulation == "incompatible_modes" else f" {spec.label}")
        hgid = 1 + controls.index((ihq, qm)) if ihq else 0
        if is_foam_part(m, spec):
            lcid = foam_curve0(model, ids) + [k for k, (mk, sk) in enumerate(ids.hex_parts)
                                              if is_foam_part(model.materials[mk], sk)].index(i)
            mat = ["*MAT_CRUSHABLE_FOAM_TITLE", card("TITLE", text(name, 80)),
                   card("MAT_CRUSHABLE_FOAM", pid, m.rho / u.density, m.E / u.stress, m.nu, lcid,
                        foam_tension_cutoff(m) / u.stress, 0.0, 0)]
        else:
            mat = ["*MAT_ELASTIC_TITLE", card("TITLE", text(name, 80)),
                   card("MAT_ELASTIC", pid, m.rho / u.density, m.E / u.stress, m.nu)]
        out += mat + ["*PART", card("HEADING", text(name, 70)),
                      card("PART", pid, 2 + sections.index(elform), pid, 0, hgid)]
    return out


def is_foam_part(material, spec) -> bool:
    """A solid part of crushable foam (ldem.model.foam): sigma_c and the one-point formulation."""
    return material.sigma_c is not None and spec.one_point


def foam_tension_cutoff(m) -> float:
    """sigma_t [Pa] of a crushable-foam material: its sigma_p if set, else sigma_c (ldem.model.foam)."""
    return m.sigma_p if m.sigma_p is not None else m.sigma_c


def foam_curve0(model, ids) -> int:
    """The id of the first yield curve of the foam parts: after the motion curves and lctm."""
    return ids.motion_curve0 + len(model.constraints) + 1


def foam_yield_points(m) -> np.ndarray:
    """(volumetric strain [-], yield stress [Pa]) of a crushable-foam material (n, 2): the plateau
    sigma_c, rising with slope E beyond densification_strain (as ldem.kernels.foam)."""
    if m.densification_strain is None:
        return np.array([[0.0, m.sigma_c], [1.0, m.sigma_c]])
    d = m.densification_strain
    return np.array([[0.0, m.sigma_c], [d, m.sigma_c], [1.0, m.sigma_c + m.E * (1.0 - d)]])


def _foam_curves(model, u, ids) -> list:
    out = []
    foam = [(k, model.materials[mk]) for k, (mk, sk) in enumerate(ids.hex_parts)
            if is_foam_part(model.materials[mk], sk)]
    for j, (k, m) in enumerate(foam):
        out += ["*DEFINE_CURVE_TITLE", card("TITLE", text(f"yield stress of foam part {ids.hex_part(k)}", 80)),
                card("DEFINE_CURVE", foam_curve0(model, ids) + j, 0, 1.0, 1.0, 0.0, 0.0, 0)]
        out += curve_lines(foam_yield_points(m) / np.array([1.0, u.stress]))
    return out


def class_curve(sc: StrengthClasses, i: int) -> np.ndarray:
    """The loading curve (:func:`loading_curve`) of strength class ``i`` [m, N]."""
    return loading_curve(sc.eps_p[i], sc.eps_u[i], sc.EA[i], sc.L0[i], sc.eps_c[i], sc.eps_d[i])


def _unloading_groups(sc) -> tuple[np.ndarray, np.ndarray]:
    """Distinct (EA [N], L0 [m]) of the classes (n_pairs, 2) and the pair of each class: one
    unloading curve (the initial stiffness) serves all classes of a pair."""
    if sc.n_classes == 0:
        return np.zeros((0, 2)), np.zeros(0, np.int64)
    pairs, first, inverse = np.unique(np.column_stack([_significant(sc.EA), _significant(sc.L0)]), axis=0,
                                      return_index=True, return_inverse=True)
    return np.column_stack([sc.EA[first], sc.L0[first]]), inverse.reshape(-1)


def _curves(sc, u, ids, pairs, lcint) -> list:
    scale = np.array([u.length, u.force])
    out = []
    for i in range(sc.n_classes):
        pts = class_curve(sc, i) / scale
        out += ["*DEFINE_CURVE_TITLE", card("TITLE", f"loading curve of bar part {i + 1}"),
                card("DEFINE_CURVE", i + 1, 0, 1.0, 1.0, 0.0, 0.0, 0, lcint)] + curve_lines(pts)
    for j, (EA, L0) in enumerate(pairs):
        out += ["*DEFINE_CURVE_TITLE", card("TITLE", f"unloading EA {EA:.6g} N L0 {L0:.6g} m"),
                card("DEFINE_CURVE", ids.unload_curve0 + j, 0, 1.0, 1.0, 0.0, 0.0, 0)]
        out += curve_lines(unloading_curve(EA, L0) / scale)
    return out


def _motion_curves(model, settings, u, ids, rig) -> list:
    """The ramps of the prescribed displacements and of the moving rigid bodies."""
    moving = [(ids.motion_curve0 + g, c.name, c.ramp) for g, c in enumerate(model.constraints)
              if c.displacement != 0.0]
    moving += [(rig.curve0 + j, c.name, c.body.motion.ramp) for j, c in enumerate(model.contacts)
               if c.body.prescribed]
    out = []
    for lcid, name, ramp in moving:
        pts = ramp_points(ramp, settings.t_end)
        out += ["*DEFINE_CURVE_TITLE", card("TITLE", text(f"ramp of {name}", 80)),
                card("DEFINE_CURVE", lcid, 0, 1.0, 1.0, 0.0, 0.0, 0)]
        out += curve_lines(pts / np.array([u.time, 1.0]))
    return out


def _nodes(model, u, extra=()) -> list:
    """*NODE: the model's nodes, then the rows of ``extra`` (arrays (n, 3) [m]) numbered on."""
    X = np.vstack([model.X, *extra]) if len(extra) else model.X
    X = np.where(np.abs(X) < 1e-90, 0.0, X) / u.length
    return ["*NODE"] + [f"{i + 1:8d}{x:16.8E}{y:16.8E}{z:16.8E}{0:8d}{0:8d}"
                        for i, (x, y, z) in enumerate(X.tolist())]


def _elements(model, sc, ids, m_lat, u, part_of_hex) -> list:
    out = []
    h = model.hexes
    if h.n_hex:
        pid = (ids.n_cls + 1 + part_of_hex).tolist()
        out.append("*ELEMENT_SOLID")
        out += [f"{ids.n_bars + e + 1:8d}{pid[e]:8d}" + "".join(f"{n + 1:8d}" for n in row)
                for e, row in enumerate(h.nodes.tolist())]
    b = model.bars
    if b.n_bars:
        out.append("*ELEMENT_DISCRETE")
        one, zero = real(1.0, 16), real(0.0, 16)
        out += [f"{e + 1:8d}{c + 1:8d}{n1 + 1:8d}{n2 + 1:8d}{0:8d}{one}{0:8d}{zero}"
                for e, (c, (n1, n2)) in enumerate(zip(sc.bar_class.tolist(), b.nodes.tolist()))]
    eid0 = ids.n_bars + ids.n_hex + 1
    for k, i in enumerate(np.flatnonzero(m_lat > 0).tolist()):
        out += ["*ELEMENT_MASS", f"{eid0 + k:8d}{i + 1:8d}{m_lat[i] / u.mass:16.8E}"]
    return out


def _boundaries(model, u, ids) -> list:
    out = []
    sets = [(c.name, model.node_sets[c.node_set]) for c in model.constraints]
    sets += [(g.name, model.node_sets[g.node_set]) for g in model.gauges]
    for sid, (name, nodes) in enumerate(sets, start=1):
        out += ["*SET_NODE_LIST_TITLE", card("TITLE", text(name, 80)),
                card("SET_NODE_LIST", sid, 0.0, 0.0, 0.0, 0.0)]
        nid = (np.asarray(nodes, np.int64) + 1).tolist()
        out += [card("NODE_IDS", *nid[k:k + 8]) for k in range(0, len(nid), 8)]
    n_motion = 0
    for g, c in enumerate(model.constraints):
        if c.displacement == 0.0:
            flags = [1 if k in c.components else 0 for k in range(3)]
            out += ["*BOUNDARY_SPC_SET_ID", card("ID_HEADING", g + 1, text(c.name, 70)),
                    card("BOUNDARY_SPC_SET", g + 1, 0, *flags, 0, 0, 0)]
            continue
        for comp in c.components:
            n_motion += 1
            out += ["*BOUNDARY_PRESCRIBED_MOTION_SET_ID",
                    card("ID_HEADING", n_motion, text(f"{c.name} {'xyz'[comp]}", 70)),
                    card("BOUNDARY_PRESCRIBED_MOTION_SET", g + 1, comp + 1, 2, ids.motion_curve0 + g,
                         c.displacement / u.length, 0, 1.0e28, 0.0)]
    return out
