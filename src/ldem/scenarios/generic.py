"""A generic config -> its Model: materials, a lattice block, hex blocks, the tie, node sets,
supports, loads, rigid bodies in contact and gauges (docs/config.md, "Generic model")."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from pydantic import ValidationError

from ldem.dynamics.massscaling import mass_scale
from ldem.dynamics.solver import SolverSettings
from ldem.dynamics.timestep import DT_SAFETY
from ldem.errors import InputError
from ldem.io.config import ConfigFile, ElementCfg, MaterialCfg, reference_problems, validate
from ldem.io.vtk import VtkSeries
from ldem.model import (AXES, BarLaw, BoundaryConditions, Box, Constraint, Cylinder, ElementSpec, Force, Gauge,
                        LatticePart, LoadMeasure, Material, Pad, Parts, Penalty, Ramp, RigidBody, RigidMotion, Tie,
                        assemble, cubic_lattice, lattice_bars, preset)
from ldem.model.bars import field_seed
from ldem.model.mesh import graded_count, graded_lines, join_lines, merge_meshes, structured_hex_mesh
from ldem.model.randomfield import RandomField
from ldem.model.size import check_size, lattice_counts
from ldem.post import plots

log = logging.getLogger(__name__)
#: LS-DYNA's rule of thumb: hourglass energy above this share of the internal energy is suspect.
HOURGLASS_WARN_RATIO = 0.1


def material_from_values(name: str, m: MaterialCfg) -> tuple[Material | None, list[str]]:
    """(Material, []) from a validated [materials.<name>] table, or (None, problems)."""
    values = m.model_dump(exclude_none=True)
    base = {}
    if "preset" in values:
        p = preset(values.pop("preset"))
        base = dict(E=p.E, nu=p.nu, rho=p.rho, Gf=p.Gf, sigma_p=p.sigma_p, Re=p.Re)
    base.update(values)
    missing = [k for k in ("E", "nu", "rho") if base.get(k) is None]
    if missing:
        return None, [f"materials.{name}.{k}: missing key (or give a preset)" for k in missing]
    try:
        return Material(name=name, **base), []
    except InputError as err:
        return None, err.problems


def material_problems(data: dict) -> list[str]:
    """The problems of the raw [materials] tables that the schema cannot see (e.g. Gf without
    sigma_p), so that they are reported together with any schema problem."""
    out = []
    mats = data.get("materials", {}) if isinstance(data, dict) else {}
    for name, values in (mats.items() if isinstance(mats, dict) else ()):
        try:
            cfg = MaterialCfg.model_validate(values)
        except ValidationError:
            continue  # reported by the schema
        out += material_from_values(name, cfg)[1]
    return out


def parse_config(data: dict) -> ConfigFile:
    """Validate a generic config dictionary: every problem of the schema, the references and
    the materials at once (InputError)."""
    try:
        cfg = validate(ConfigFile, data)
    except InputError as err:
        raise InputError(err.problems + material_problems(data)) from None
    problems = reference_problems(cfg) + material_problems(data)
    if problems:
        raise InputError(problems)
    return cfg


def build_materials(cfg: ConfigFile) -> dict[str, Material]:
    """Materials by name (the config is valid: parse_config has checked them)."""
    out, problems = {}, []
    for name, m in cfg.materials.items():
        mat, errs = material_from_values(name, m)
        problems += errs
        if mat is not None:
            out[name] = mat
    if problems:
        raise InputError(problems)
    return out


def in_boxes(points, boxes) -> np.ndarray:
    """(n,) bool: points [m] inside any of the boxes (bounds included, within 1e-12 m)."""
    inside = np.zeros(len(points), bool)
    for b in boxes:
        inside |= np.all((points >= np.asarray(b.box_min) - 1e-12) & (points <= np.asarray(b.box_max) + 1e-12), axis=1)
    return inside


def cell_materials(centres, default: int, layers, index_of) -> np.ndarray:
    """Material index of each cell from its centre: ``default``, then each layer box in order."""
    mat = np.full(len(centres), default, dtype=np.int64)
    for layer in layers:
        mat[in_boxes(centres, [layer])] = index_of[layer.material]
    return mat


def gf_sampler(cfg: ConfigFile, materials):
    """G_f at points for material i: its mean, or its random field when random_field.cv > 0."""
    rf = cfg.random_field
    if rf.cv == 0:
        return None

    def sample(i, points):
        m = materials[i]
        field = RandomField(mean=m.Gf, cv=rf.cv, correlation_lengths=tuple(rf.correlation_lengths),
                            seed=field_seed(rf.seed, m.name), model=rf.model)
        return field.evaluate(points)
    return sample


def lattice_part(cfg: ConfigFile, mats: list[Material], index_of) -> LatticePart:
    """The lattice of [lattice]: nodes, bars (random G_f) and nodal masses."""
    lc = cfg.lattice
    lat = cubic_lattice(lc.shape, lc.spacing, lc.origin)
    centres = lat.cell_centre_positions()
    if lc.voids:
        lat = lat.with_voids(in_boxes(centres, lc.voids))
        if not lat.cell_active.any():
            raise InputError(["lattice.voids: remove every module of the lattice"])
    cell_mat = cell_materials(centres, index_of[lc.material], lc.layers, index_of)
    not_fracturing = sorted({mats[i].name for i in np.unique(cell_mat) if not mats[i].fractures})
    if not_fracturing:
        raise InputError([f"lattice: material {n!r} has no Gf; lattice materials must fracture" for n in not_fracturing])
    bars = lattice_bars(lat, cell_mat, mats, gf_sampler(cfg, mats), lc.fracture_area, BarLaw.of(lc.law))
    return LatticePart(lat.X, lat.node_mass(np.array([m.rho for m in mats])[cell_mat]), bars)


def hex_mesh(cfg: ConfigFile, mats, index_of):
    """One structured hex mesh per [[hex_blocks]] entry, merged into one mesh (None: no blocks)."""
    meshes = []
    for blk in cfg.hex_blocks:
        lines = [lines_from_config(getattr(blk, a)) for a in "xyz"]
        cx, cy, cz = (0.5 * (line[1:] + line[:-1]) for line in lines)
        centres = np.stack(np.meshgrid(cx, cy, cz, indexing="ij"), axis=-1).reshape(-1, 3)
        mat = cell_materials(centres, index_of[blk.material], blk.layers, index_of)
        for hole in blk.holes:
            inside = np.all((centres > np.asarray(hole.box_min)) & (centres < np.asarray(hole.box_max)), axis=1)
            mat[inside] = -1
        shape = (len(cx), len(cy), len(cz))
        meshes.append(structured_hex_mesh(*lines, mat.reshape(shape), tuple(m.name for m in mats),
                                          element_spec(blk.element)))
    return merge_meshes(meshes, cfg.tie.tolerance) if meshes else None


def element_spec(e: ElementCfg) -> ElementSpec:
    """The ElementSpec of a validated element table (hex_blocks[].element, scenario.elements.*)."""
    return ElementSpec(e.formulation, e.hourglass_type, e.hourglass_coefficient)


def hourglass_summary(model, history: dict) -> dict:
    """Summary entries of the hourglass energy of the one-point hexahedra ({} without them):
    its largest share of the internal energy, (hourglass_one_point_J + hourglass_damping_J) /
    (elastic_bars_J + elastic_hex_J), over the rows whose internal energy is at least 1 % of
    its largest (at the start both vanish), and a warning (logged once) above 10 %, the usual
    LS-DYNA check. The incompatible-mode element's hourglass_J is bending energy: not counted."""
    if not model.hexes.one_point.any() or "hourglass_one_point_J" not in history:
        return {}
    internal = np.asarray(history["elastic_bars_J"]) + np.asarray(history["elastic_hex_J"])
    hg = np.asarray(history["hourglass_one_point_J"]) + np.asarray(history.get("hourglass_damping_J", 0.0))
    use = internal >= 0.01 * internal.max() if internal.size and internal.max() > 0 else np.zeros(internal.size, bool)
    ratio = float(np.max(hg[use] / internal[use])) if use.any() else 0.0
    warning = None
    if ratio > HOURGLASS_WARN_RATIO:
        warning = (f"the hourglass energy of the one-point hexahedra reached {100 * ratio:.0f} % of the internal "
                   f"energy (more than {100 * HOURGLASS_WARN_RATIO:.0f} %, LS-DYNA's usual limit): their response "
                   "depends on the hourglass control (for type 6 with QM near 1 it is largely real bending energy)")
        log.warning(warning)
    return dict(hourglass_energy_max_ratio=ratio, hourglass_energy_warning=warning)


def lines_from_config(lc) -> np.ndarray:
    """Grid lines [m] of one axis: explicit lines, or graded segments (start, stop, h0, h1)."""
    if lc.lines is not None:
        return np.asarray(lc.lines, dtype=float)
    return join_lines([graded_lines(a, b, h0, h1) for a, b, h0, h1 in lc.segments])


def _box(b) -> Box:
    return Box(tuple(b.box_min), tuple(b.box_max))


def rigid_body(b) -> RigidBody:
    """The RigidBody of a validated [[rigid_bodies]] table."""
    shape = Cylinder(b.radius) if b.shape == "cylinder" else Pad(b.width, b.edge_radius)
    ramp = Ramp(b.ramp, b.duration, b.rise_time) if b.duration is not None else None
    motion = RigidMotion(AXES[b.component], b.displacement, ramp, b.rotation)
    penalty = Penalty(None if b.penalty == "auto" else b.penalty, b.penalty_factor, b.friction)
    return RigidBody(b.name, shape, tuple(b.position), b.node_set, motion, penalty, b.angle)


def boundary_conditions(cfg: ConfigFile) -> BoundaryConditions:
    """Node sets, supports, loads (displacements and forces), rigid bodies, gauges and the load
    measure."""
    cons = [Constraint(f"support{i}_{s.node_set}", s.node_set, tuple(AXES[c] for c in s.components))
            for i, s in enumerate(cfg.supports)]
    forces = []
    for load in cfg.loads:
        ramp = Ramp(load.ramp, load.duration, load.rise_time)
        if load.force is not None:
            forces.append(Force(load.name, load.node_set, AXES[load.component], load.force, ramp))
        else:
            cons.append(Constraint(load.name, load.node_set, (AXES[load.component],), load.displacement, ramp))
    out = cfg.output
    gauges = tuple(Gauge(g.name, g.node_set, AXES[g.component], g.sign) for g in out.gauges)
    moving = [b.name for b in cfg.rigid_bodies if b.displacement != 0]
    name = out.load if out.load is not None else (cfg.loads[0].name if cfg.loads else (moving or [None])[0])
    comp = next((AXES[d.component] for d in (*cfg.loads, *cfg.rigid_bodies) if d.name == name), 0)
    measure = LoadMeasure(name, comp, out.load_scale, out.load_sign) if name is not None else None
    return BoundaryConditions({k: _box(b) for k, b in cfg.node_sets.items()}, tuple(cons), tuple(forces),
                              gauges, measure, tuple(rigid_body(b) for b in cfg.rigid_bodies))


def build_model(cfg: ConfigFile):
    """The Model of a generic config, and the mass-scaling report ({} without mass scaling)."""
    mats = list(build_materials(cfg).values())
    index_of = {m.name: i for i, m in enumerate(mats)}
    lattice = lattice_part(cfg, mats, index_of) if cfg.lattice is not None else None
    tie = Tie(cfg.tie.tolerance, tuple(_box(b) for b in cfg.tie.required))
    model = assemble(Parts(tuple(mats), lattice, hex_mesh(cfg, mats, index_of)), tie, boundary_conditions(cfg))
    s = cfg.solver
    if s.mass_scaling_dt is None:
        return model, {}
    return mass_scale(model, s.mass_scaling_dt / (s.dt_safety if s.dt_safety is not None else DT_SAFETY))


def solver_settings(solver, output, t_end: float, default_omega=None, progress=False,
                    stop_min_time=None) -> SolverSettings:
    """SolverSettings of a [solver] and an [output] table (every config kind maps them here);
    t_end [s] and default_omega [rad/s] (of the damping) are a scenario's when the tables give none."""
    return SolverSettings(t_end=solver.t_end if solver.t_end is not None else t_end, dt=solver.dt,
                          dt_safety=solver.dt_safety, damping_alpha=solver.alpha(default_omega),
                          output_interval=output.interval, stop_load_fraction=solver.stop_load_fraction,
                          stop_min_time=solver.stop_min_time if stop_min_time is None else stop_min_time,
                          energy_tolerance=solver.energy_tolerance, progress=progress)


@dataclass(frozen=True, eq=False)
class GenericScenario:
    """A generic config, built: its Model, solver settings and outputs."""

    cfg: ConfigFile
    model: object
    settings: SolverSettings
    mass_report: dict

    @property
    def seed(self) -> int:
        return self.cfg.random_field.seed

    @property
    def mass_scaling_dt(self) -> float | None:
        return self.cfg.solver.mass_scaling_dt

    def observers(self, out_dir) -> list:
        return [VtkSeries(f"{out_dir}/vtk", every=self.cfg.output.vtk_interval)] if self.cfg.output.vtk_interval else []

    def summarise(self, result, history, observers) -> dict:
        out = dict(mass_scaling=self.mass_report) if self.mass_report else {}
        return {**out, **hourglass_summary(self.model, history)}

    def figures(self, result, history, observers, out_dir) -> list:
        if not self.cfg.output.plots or not history:
            return []
        return [plots.load_displacement(history, f"{out_dir}/load_displacement.png", title=self.cfg.title),
                plots.energies(history, f"{out_dir}/energies.png", title=self.cfg.title)]


def axis_count(lc) -> int:
    """Elements along one axis of a hex block, without building its grid lines."""
    if lc.lines is not None:
        return max(len(lc.lines) - 1, 0)
    return sum(graded_count(a, b, h0, h1) for a, b, h0, h1 in lc.segments if b > a and h0 > 0 and h1 > 0)


def check_config_size(cfg: ConfigFile) -> None:
    """Refuse a config whose model would not fit in memory, before building it."""
    n_bars = lattice_counts(cfg.lattice.shape)[1] if cfg.lattice is not None else 0
    n_hex = sum(axis_count(b.x) * axis_count(b.y) * axis_count(b.z) for b in cfg.hex_blocks)
    check_size(n_bars, n_hex, "model size (lattice.shape, hex_blocks)")


def from_config(data: dict, progress: bool = False) -> GenericScenario:
    """Validate and build a generic config (InputError before anything is built)."""
    cfg = parse_config(data)
    check_config_size(cfg)
    model, report = build_model(cfg)
    return GenericScenario(cfg, model, solver_settings(cfg.solver, cfg.output, cfg.solver.t_end,
                                                       progress=progress), report)
