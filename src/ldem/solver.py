"""Explicit central-difference solver of the hybrid model (paper eq. 3).

One loop advances lattice bars and hexahedra on the same nodal arrays: internal forces,
leapfrog update with mass-proportional damping C = alpha M, constrained DOFs, and at every
output step the energy balance

    E_kin + E_el(bars) + E_el(hex) + D_fracture + W_damping = W_external

whose error is checked: a non-finite state or an energy that grows without input stops the
run with :class:`ldem.errors.InstabilityError`, after what was written so far is flushed.
"""

from __future__ import annotations

import logging
import math
import sys
import time
from dataclasses import dataclass, field

import numba
import numpy as np

from ldem.errors import InstabilityError
from ldem.kernels import bars as kb
from ldem.kernels.constraints import apply_constraints
from ldem.kernels.integrate import sum_and_leapfrog, sum_buffers
from ldem.timestep import TimeStepReport, critical_time_step

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SolverSettings:
    """How to integrate (SI units).

    t_end : end time [s]; dt : time step [s] (None: dt_safety x critical step);
    damping_alpha : mass-proportional damping coefficient alpha [1/s];
    output_interval : steps between history rows; stop_load_fraction : stop once bars have
    broken and the load has fallen below this fraction of its peak (None: run to t_end);
    energy_tolerance :
    relative energy-balance error that counts as instability.
    """

    t_end: float
    dt: float | None = None
    dt_safety: float = 0.9
    damping_alpha: float = 0.0
    output_interval: int = 100
    stop_load_fraction: float | None = None
    stop_min_time: float = 0.0
    energy_tolerance: float = 0.5
    progress: bool = False


@dataclass
class State:
    """What the solver advances: positions, velocities, forces, bar history, counters."""

    x: np.ndarray
    v: np.ndarray
    f: np.ndarray
    f_buf: np.ndarray
    hist: np.ndarray
    break_step: np.ndarray
    c_vel: np.ndarray
    t: float = 0.0
    step: int = 0
    work_ext: float = 0.0
    work_damp: float = 0.0
    kinetic: float = 0.0
    peak_load: float = 0.0
    load_prev_row: float = 0.0
    n_recorded_breaks: int = 0
    initial_energy: float = 0.0

    #: Arrays and scalars that define the state (what a checkpoint must hold).
    ARRAYS = ("x", "v", "hist", "break_step", "c_vel")
    SCALARS = ("t", "step", "work_ext", "work_damp", "kinetic", "peak_load", "load_prev_row",
               "n_recorded_breaks", "initial_energy")

    @staticmethod
    def initial(model, n_chunks: int) -> "State":
        n = model.n_nodes
        n_c = sum(len(c.node_ids) * len(c.components) for c in model.constraints)
        return State(x=model.X.copy(), v=np.zeros((n, 3)), f=np.zeros((n, 3)),
                     f_buf=np.zeros((n_chunks, n, 3)), hist=np.zeros(model.bars.n_bars),
                     break_step=np.full(model.bars.n_bars, -1, np.int64), c_vel=np.zeros(n_c))


@dataclass
class _Constrained:
    """Flat arrays of the constrained DOFs of a model."""

    node: np.ndarray
    comp: np.ndarray
    group: np.ndarray
    free: np.ndarray
    names: list = field(default_factory=list)

    @staticmethod
    def of(model) -> "_Constrained":
        nodes, comps, groups = [], [], []
        free = np.ones((model.n_nodes, 3))
        for g, c in enumerate(model.constraints):
            for comp in c.components:
                nodes.append(c.node_ids)
                comps.append(np.full(len(c.node_ids), comp))
                groups.append(np.full(len(c.node_ids), g))
                free[c.node_ids, comp] = 0.0
        cat = (lambda a: np.concatenate(a).astype(np.int64)) if nodes else (lambda a: np.zeros(0, np.int64))
        return _Constrained(cat(nodes), cat(comps), cat(groups), free, [c.name for c in model.constraints])


def internal_forces(model, state: State, sum_now: bool = True) -> None:
    """Internal forces of bars and hexahedra at state.x into state.f_buf (and, with
    ``sum_now``, summed into state.f); advances the bar history."""
    b = model.bars
    if b.n_bars:
        kb.bar_forces(state.x, b.nodes, b.L0, b.EA, b.eps_p, b.eps_u, state.hist, state.break_step,
                      state.step, b.law, state.f_buf)
    if model.hexes.n_hex:
        from ldem.kernels.hex8 import hex_forces_chunked
        h = model.hexes
        hex_forces_chunked(state.x, model.X, h.nodes, h.type_id, h.K, h.dNdX, state.f_buf)
    if sum_now:
        sum_buffers(state.f_buf, state.f)


def _elastic_energies(model, state: State) -> dict:
    """Elastic, hourglass and fracture energies of the current positions [J]."""
    b, h = model.bars, model.hexes
    e_bar, d_frac = (kb.bar_energies(state.x, b.nodes, b.L0, b.EA, b.eps_p, b.eps_u, state.hist, b.law)
                     if b.n_bars else (0.0, 0.0))
    e_hex = e_hg = 0.0
    if h.n_hex:
        from ldem.kernels.hex8 import hex_energies
        e_hex, e_hg = hex_energies(state.x, model.X, h.nodes, h.type_id, h.K, h.K1)
    return dict(elastic_bars_J=e_bar, elastic_hex_J=e_hex, hourglass_J=e_hg, fracture_J=d_frac)


@dataclass
class RunResult:
    """What a run returns: final state, time-step report, history rows, break records."""

    state: State
    time_step: TimeStepReport
    dt: float
    history: list
    completed: bool
    stop_reason: str
    wall_time_s: float


def resolve_time_step(model, settings: SolverSettings) -> tuple[float, TimeStepReport]:
    """(dt used [s], report). dt = dt_safety x critical step unless settings.dt is given."""
    report = critical_time_step(model)
    dt = settings.dt if settings.dt is not None else settings.dt_safety * report.dt_critical
    log.info("critical time step %.4g s (highest mode in: %s); using dt = %.4g s",
             report.dt_critical, report.governing_part, dt)
    return dt, report


def _load_group(model) -> int | None:
    """Index of the constraint whose reaction is the load (None: no load)."""
    if model.load_constraint is None:
        return None
    return [c.name for c in model.constraints].index(model.load_constraint)


def _gauge_values(model, state):
    return {g.name: g.sign * float(np.mean(state.x[g.node_ids, g.component] - model.X[g.node_ids, g.component]))
            for g in model.gauges}


def run(model, settings: SolverSettings, writer=None, observers=(), dt_report=None,
        state=None, checkpointer=None) -> RunResult:
    """Integrate ``model`` from rest (or from ``state``) to settings.t_end or the stop criterion.

    writer : optional results writer with ``history(row)`` and ``breaks(rows)``; observers :
    objects with ``on_output(model, state)`` called at every history row (e.g. VTK output);
    state : a State to continue from (resume), taken at the top of step ``state.step``;
    checkpointer : optional object with ``due(state) -> bool`` and ``save(state)``, asked at
    the top of every step, before the step's forces are computed.
    """
    wall0 = time.perf_counter()
    if dt_report is None:
        dt, report = resolve_time_step(model, settings)
    else:
        dt, report = dt_report
    n_chunks = max(1, numba.get_num_threads())
    if state is None:
        state = State.initial(model, n_chunks)
    else:
        if state.f_buf.shape[0] != n_chunks:
            state.f_buf = np.zeros((n_chunks, model.n_nodes, 3))
        if state.step == 0:   # a given initial state: its energy enters the balance
            e = _elastic_energies(model, state)
            state.initial_energy = (e["elastic_bars_J"] + e["elastic_hex_J"] + e["fracture_J"]
                                    + 0.5 * float(np.sum(model.mass[:, None] * state.v ** 2)))
    con = _Constrained.of(model)
    inv_mass = np.where(model.mass > 0, 1.0 / np.where(model.mass > 0, model.mass, 1.0), 0.0)
    f_ext = np.zeros_like(state.x)
    reaction = np.zeros(max(1, len(model.constraints)))
    load_group = _load_group(model)
    n_steps = int(math.ceil(settings.t_end / dt - 1e-9))
    alpha = settings.damping_alpha
    history = []
    stop_reason = "reached t_end"
    completed = True
    first = state.step
    progress = _Progress(n_steps) if settings.progress and sys.stderr.isatty() else None
    try:
        for step in range(first, n_steps + 1):
            state.step = step
            state.t = step * dt
            if checkpointer is not None and step > first and checkpointer.due(state):
                checkpointer.save(state)
            output = step % settings.output_interval == 0 or step == n_steps
            internal_forces(model, state, sum_now=False)
            if output:
                row = _state_row(model, state)
            power, kinetic = sum_and_leapfrog(state.x, state.v, state.f_buf, state.f, f_ext, inv_mass,
                                              con.free, dt, alpha)
            group_u = np.array([c.value((step + 1) * dt) for c in model.constraints])
            work, dke, dpow = apply_constraints(state.x, state.v, model.X, state.f, f_ext, inv_mass,
                                                con.node, con.comp, con.group, state.c_vel, group_u,
                                                dt, alpha, reaction)
            # Kinetic energy, work and damping now refer to t_step, like row's elastic energies.
            state.kinetic = kinetic + dke
            state.work_ext += work
            state.work_damp += (power + dpow) * dt
            load = 0.0 if load_group is None else model.load_sign * model.load_scale * reaction[load_group]
            state.peak_load = max(state.peak_load, load)
            if not output:
                continue
            # the increments of this step reach t + dt/2: half of them belongs after t
            _complete_row(row, state, load, 0.5 * work, 0.5 * (power + dpow) * dt)
            history.append(row)
            state.n_recorded_breaks = _flush(model, state, writer, row, state.n_recorded_breaks, dt)
            for obs in observers:
                obs.on_output(model, state)
            _check_stability(row, state, settings, model)
            if progress:
                progress.update(step, load, row["broken_bars"])
            if (settings.stop_load_fraction is not None and state.t >= settings.stop_min_time
                    and row["broken_bars"] > 0
                    and state.peak_load > 0 and load < settings.stop_load_fraction * state.peak_load
                    and load < state.load_prev_row):
                stop_reason = f"load fell below {settings.stop_load_fraction:g} x peak"
                break
            state.load_prev_row = load
    except InstabilityError:
        completed = False
        raise
    finally:
        if progress:
            progress.close()
    return RunResult(state=state, time_step=report, dt=dt, history=history, completed=completed,
                     stop_reason=stop_reason, wall_time_s=time.perf_counter() - wall0)


def _state_row(model, state) -> dict:
    """The part of a history row that depends on the positions at t_step (before the update)."""
    row = dict(step=state.step, time_s=state.t)
    lc = model.load_constraint
    row["load_point_displacement_m"] = model.load_sign * (model.constraint(lc).value(state.t) if lc else 0.0)
    row["load_N"] = 0.0
    row.update(_gauge_values(model, state))
    row.update(_elastic_energies(model, state))
    row["broken_bars"] = int(np.count_nonzero(state.break_step >= 0))
    return row


def _complete_row(row, state, load, half_work=0.0, half_damp=0.0) -> None:
    """Add load, kinetic energy, works (at t, without the half step beyond it) and the
    energy-balance error to ``row``."""
    work = state.work_ext - half_work + state.initial_energy
    damp = state.work_damp - half_damp
    row["load_N"] = load
    row["kinetic_J"] = state.kinetic
    row["damping_J"] = damp
    row["external_work_J"] = work - state.initial_energy
    stored = state.kinetic + row["elastic_bars_J"] + row["elastic_hex_J"] + row["fracture_J"]
    scale = max(abs(work), stored, 1e-30)
    row["energy_error"] = (stored + damp - work) / scale


def _flush(model, state, writer, row, n_recorded, dt):
    if writer is None:
        return n_recorded
    writer.history(row)
    broken = np.flatnonzero(state.break_step >= 0)
    if len(broken) > n_recorded:
        order = broken[np.argsort(state.break_step[broken], kind="stable")]
        new = order[n_recorded:]
        writer.breaks(break_records(model, state, new, dt, row["load_N"]))
        return len(broken)
    return n_recorded


def break_records(model, state, bar_ids, dt, load_N) -> list[dict]:
    """One record per broken bar: id, step, time, midpoint, material, kind, load at output."""
    b = model.bars
    mid = 0.5 * (model.X[b.nodes[bar_ids, 0]] + model.X[b.nodes[bar_ids, 1]])
    names = model.material_names()
    return [dict(bar=int(i), step=int(state.break_step[i]), time_s=float(state.break_step[i] * dt),
                 x_m=float(p[0]), y_m=float(p[1]), z_m=float(p[2]), material=names[b.material_id[i]],
                 kind="diagonal" if b.kind[i] == 1 else "normal", load_N_at_output=float(load_N))
            for i, p in zip(bar_ids, mid)]


def inverted_hexes(model, x) -> np.ndarray:
    """Ids of the hexahedra whose deformation gradient at the centre has det F <= 0 at the
    positions ``x`` (n_nodes, 3) [m] (inside out)."""
    h = model.hexes
    if h.n_hex == 0:
        return np.zeros(0, dtype=np.int64)
    F = np.swapaxes(x[h.nodes], 1, 2) @ h.dNdX[h.type_id]     # sum_a x_a g_a^T, (n_hex, 3, 3)
    return np.flatnonzero(np.linalg.det(F) <= 0.0)


def _check_stability(row, state, settings, model=None):
    if not np.all(np.isfinite(state.x)) or not all(np.isfinite(v) for v in row.values()):
        raise InstabilityError(
            f"the state became non-finite (NaN or inf) by step {state.step} (t = {state.t:.6g} s): "
            "the time step is above the stable limit or a bar/element inverted")
    bad = inverted_hexes(model, state.x) if model is not None else ()
    if len(bad):
        e = int(bad[0])
        c = state.x[model.hexes.nodes[e]].mean(axis=0) * 1e3
        name = model.material_names()[model.hexes.material_id[e]]
        raise InstabilityError(
            f"{len(bad)} hexahedra turned inside out (det F <= 0) by step {state.step} (t = {state.t:.6g} s), "
            f"first hexahedron {e} ({name}, centre at x = {c[0]:.1f}, y = {c[1]:.1f}, z = {c[2]:.1f} mm): "
            "the time step is above the stable limit or the mesh is too coarse for the deformation")
    # The first steps are skipped: a velocity jump at t = 0 (a linear ramp) puts an O(1)
    # relative error on a vanishing energy; a real instability grows exponentially anyway.
    if state.step >= 50 and abs(row["energy_error"]) > settings.energy_tolerance and row["kinetic_J"] > 0:
        raise InstabilityError(
            f"energy grows without input at step {state.step} (t = {state.t:.6g} s): energy-balance "
            f"error {row['energy_error']:.3g} exceeds {settings.energy_tolerance:g}; the time step is "
            "above the stable limit")


class _Progress:
    """A rich progress bar on the terminal (load and broken bars shown)."""

    def __init__(self, n_steps):
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
        self._p = Progress(TextColumn("[bold]ldem"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
                           TextColumn("{task.fields[info]}"), TimeRemainingColumn(), transient=False)
        self._p.start()
        self._task = self._p.add_task("run", total=n_steps, info="")

    def update(self, step, load, broken):
        self._p.update(self._task, completed=step, info=f"load {load / 1e3:8.3f} kN  broken {broken}")

    def close(self):
        self._p.stop()
