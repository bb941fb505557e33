"""The explicit solver loop: steps, history rows, stop rules and the energy balance (eq. 3).

:func:`run` repeats :func:`ldem.dynamics.step.step` to the end time or a stop rule, and at
every output step records a history row with the energy balance

    E_kin + E_el(bars) + E_el(hex) + D_fracture + W_damping (+ D_hourglass)
          (+ E_contact + D_friction) = W_external

whose error is checked: a non-finite state, an element turned inside out or an energy that
grows without input stops the run with :class:`ldem.errors.InstabilityError`, after what was
written so far is flushed.
"""

from __future__ import annotations

import logging
import math
import sys
import time
from dataclasses import dataclass

import numpy as np
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from ldem.dynamics.contact import body_force, stored_energy
from ldem.dynamics.state import State, elastic_energies, kinetic_energy
from ldem.dynamics.step import Workspace, advance, step
from ldem.dynamics.timestep import TimeStepReport, resolve_time_step
from ldem.errors import InstabilityError

log = logging.getLogger(__name__)
progress_log = logging.getLogger("ldem.progress")


@dataclass(frozen=True)
class SolverSettings:
    """How to integrate (SI units).

    t_end : end time [s]; dt : time step [s] (None: dt_safety x critical step, dt_safety None:
    ldem.dynamics.timestep.DT_SAFETY); damping_alpha : mass-proportional damping coefficient
    alpha [1/s]; output_interval : steps between history rows; stop_load_fraction : stop once
    bars have broken and the load has fallen below this fraction of its peak (None: run to
    t_end), not before stop_min_time [s]; energy_tolerance : relative energy-balance error
    that counts as instability; progress : a progress bar on a terminal, progress lines on the
    log (logger ``ldem.progress``) when not on a terminal.
    """

    t_end: float
    dt: float | None = None
    dt_safety: float | None = None
    damping_alpha: float = 0.0
    output_interval: int = 100
    stop_load_fraction: float | None = None
    stop_min_time: float = 0.0
    energy_tolerance: float = 0.5
    progress: bool = False


@dataclass
class Watch:
    """What the loop follows besides the physics: the peak load [N] over every step and the time
    it was reached [s], the load of the last history row [N], the breaks already recorded."""

    peak_load: float = 0.0
    peak_time: float = 0.0
    load_prev_row: float = 0.0
    n_recorded_breaks: int = 0

    SCALARS = ("peak_load", "peak_time", "load_prev_row", "n_recorded_breaks")


@dataclass
class RunResult:
    """What a run returns: final state, time-step report, history rows, how it ended."""

    state: State
    watch: Watch
    time_step: TimeStepReport
    dt: float
    history: list
    completed: bool
    stop_reason: str
    wall_time_s: float


def load_of(model, work: Workspace, t: float) -> float:
    """The load [N] after a step: the reaction of the load's constraint, the force of the
    load's rigid body on the structure along the load's component (at t), or the applied total
    of the load's force at t, times its scale and sign (0 without a load)."""
    m = model.load
    if m is None:
        return 0.0
    for g, c in enumerate(model.constraints):
        if c.name == m.name:
            return m.sign * m.scale * work.reaction[g]
    for b, c in enumerate(model.contacts):
        if c.name == m.name:
            return m.sign * m.scale * body_force(work.contact, b, m.component)
    return m.sign * m.scale * model.force(m.name).value(t)


def run(model, settings: SolverSettings, writer=None, observers=(), dt_report=None,
        state=None, watch=None, checkpointer=None) -> RunResult:
    """Integrate ``model`` from rest (or from ``state``) to settings.t_end or the stop rule.

    writer : optional results writer with ``history(row)`` and ``breaks(rows)``; observers :
    objects with ``on_output(model, state, row)`` called at every history row (e.g. VTK output);
    dt_report : (dt, TimeStepReport), computed here if None; state, watch : where to continue
    from (a resume), at the top of step ``state.step``; checkpointer : optional object with
    ``due(state) -> bool`` and ``save(state, watch)``, asked at the top of every output step, of
    the step after it, and every ~0.25 s of stepping; its optional ``next_due_step() -> int | None``
    (the next step at which ``due`` becomes true by the step count) makes the steps between
    outputs stop there too.

    The steps between outputs run in one compiled call each (ldem.dynamics.step.advance); the
    output steps through ldem.dynamics.step.step, which takes the history row before its update.
    Both compute the same numbers, bit for bit.
    """
    wall0 = time.perf_counter()
    dt, report = dt_report if dt_report is not None else resolve_time_step(model, settings.dt, settings.dt_safety)
    if state is None:
        state = State.initial(model)
    elif state.step == 0:   # a given initial state: its energy enters the balance
        e = elastic_energies(model, state)
        state.initial_energy = (e["elastic_bars_J"] + e["elastic_hex_J"] + e["fracture_J"]
                                + e.get("crushing_J", 0.0) + e.get("hex_crushing_J", 0.0)
                                + kinetic_energy(model, state.v))
    watch = watch if watch is not None else Watch()
    work = Workspace.of(model)
    n_steps = int(math.ceil(settings.t_end / dt - 1e-9))
    history, rows = [], {}
    stop_reason, first = "reached t_end", state.step
    progress = None
    if settings.progress:
        progress = _Progress(n_steps) if sys.stderr.isatty() else _LogProgress(n_steps, first)

    def take_row(st):
        rows["now"] = _state_row(model, st, dt)
        if model.contacts:   # the contact forces at t_n are known (ldem.dynamics.contact)
            rows["now"].update(contact_J=stored_energy(work.contact), friction_J=st.work_friction)

    outputs = _Outputs(settings.output_interval, n_steps)
    cap = _IntervalCap()
    next_due = getattr(checkpointer, "next_due_step", None)
    try:
        while state.step <= n_steps:
            if checkpointer is not None and state.step > first and checkpointer.due(state):
                checkpointer.save(state, watch)
            # the steps before the next output, in one compiled call; it must also end where a
            # checkpoint falls due (at the top of a step) and often enough to act on a signal
            end = min(outputs.next(state.step), state.step + cap.steps)
            due = next_due() if next_due is not None else None
            if due is not None and state.step < due < end:
                end = due
            if end > state.step:
                t0 = time.perf_counter()
                n = end - state.step
                watch.peak_load, watch.peak_time = advance(model, state, dt, n, work, alpha=settings.damping_alpha,
                                                           peak=(watch.peak_load, watch.peak_time))
                cap.measured(n, time.perf_counter() - t0)
                continue
            output = state.step == outputs.next(state.step)
            energy = step(model, state, dt, alpha=settings.damping_alpha, work=work,
                          on_forces=take_row if output else None)
            load = load_of(model, work, state.t - dt)
            if load > watch.peak_load:
                watch.peak_load, watch.peak_time = load, state.t - dt
            if not output:
                continue
            row = rows.pop("now")
            # the increments of this step reach t + dt/2: half of them belongs after t
            _complete_row(row, state, load, energy, model.hexes.has_viscous)
            history.append(row)
            watch.n_recorded_breaks = _flush(model, state, writer, row, watch.n_recorded_breaks, dt)
            for obs in observers:
                obs.on_output(model, state, row)
            _check_stability(row, state, settings, model)
            if progress:
                progress.update(row["step"], load, row["broken_bars"])
            if _load_fell(settings, row, load, watch):
                stop_reason = f"load fell below {settings.stop_load_fraction:g} x peak"
                break
            watch.load_prev_row = load
    finally:
        if progress:
            progress.close()
    return RunResult(state=state, watch=watch, time_step=report, dt=dt, history=history, completed=True,
                     stop_reason=stop_reason, wall_time_s=time.perf_counter() - wall0)


class _Outputs:
    """The output steps: every ``interval`` steps and the last step."""

    def __init__(self, interval: int, last: int):
        self.interval, self.last = interval, last

    def next(self, step: int) -> int:
        """The first output step >= step."""
        return min(-(-step // self.interval) * self.interval, self.last)


class _IntervalCap:
    """The most steps of one compiled call: about ``seconds`` of wall time, measured from the
    calls before (a stop signal is acted on at the next call's end)."""

    def __init__(self, seconds: float = 0.25, first: int = 16, most: int = 20_000):
        self.seconds, self.steps, self.most = seconds, first, most

    def measured(self, n: int, wall: float) -> None:
        per_step = wall / max(n, 1)
        self.steps = int(min(self.most, max(1, min(4 * self.steps, self.seconds / max(per_step, 1e-9)))))


def _load_fell(settings, row, load, watch) -> bool:
    """The stop rule: bars have broken and the load fell below the fraction of its peak."""
    return (settings.stop_load_fraction is not None and row["time_s"] >= settings.stop_min_time
            and row["broken_bars"] > 0 and watch.peak_load > 0
            and load < settings.stop_load_fraction * watch.peak_load and load < watch.load_prev_row)


def _state_row(model, state, dt) -> dict:
    """The part of a history row that depends on the positions at t_n (before the update)."""
    t = state.step * dt
    row = dict(step=state.step, time_s=t)
    m = model.load
    value = 0.0
    if m is not None:
        held = [c for c in (*model.constraints, *(c.body for c in model.contacts)) if c.name == m.name]
        value = held[0].value(t) if held else 0.0
    row["load_point_displacement_m"] = (m.sign if m is not None else 1.0) * value
    row["load_N"] = 0.0
    row.update(_gauge_values(model, state))
    row.update(elastic_energies(model, state))
    row["broken_bars"] = int(np.count_nonzero(state.break_step >= 0))
    return row


def _gauge_values(model, state) -> dict:
    out = {}
    for g in model.gauges:
        ids = model.node_sets[g.node_set]
        out[g.name] = g.sign * float(np.mean(state.x[ids, g.component] - model.X[ids, g.component]))
    return out


def _complete_row(row, state, load, energy, viscous=False) -> None:
    """Add load, kinetic energy, works (at t, without the half step beyond it) and the
    energy-balance error to ``row``; with viscous hourglass control (``viscous``) also the work
    it dissipated, ``hourglass_damping_J``, which enters the balance; with rigid bodies the
    row's ``contact_J`` and ``friction_J`` enter it too."""
    work = state.work_external - 0.5 * energy.work_external + state.initial_energy
    damp = state.work_damping - 0.5 * energy.work_damping
    row["load_N"] = load
    row["kinetic_J"] = energy.kinetic
    row["damping_J"] = damp
    if viscous:
        row["hourglass_damping_J"] = state.work_hourglass_damping - 0.5 * energy.work_hourglass_damping
        damp += row["hourglass_damping_J"]
    row["external_work_J"] = work - state.initial_energy
    stored = (energy.kinetic + row["elastic_bars_J"] + row["elastic_hex_J"] + row["fracture_J"]
              + row.get("crushing_J", 0.0) + row.get("hex_crushing_J", 0.0)
              + row.get("contact_J", 0.0) + row.get("friction_J", 0.0))
    scale = max(abs(work), stored, 1e-30)
    row["energy_error"] = (stored + damp - work) / scale


def _flush(model, state, writer, row, n_recorded, dt):
    if writer is None:
        return n_recorded
    writer.history(row)
    broken = np.flatnonzero(state.break_step >= 0)
    if len(broken) > n_recorded:
        order = broken[np.argsort(state.break_step[broken], kind="stable")]
        writer.breaks(break_records(model, state, order[n_recorded:], dt, row["load_N"]))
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


def _check_stability(row, state, settings, model):
    if not np.all(np.isfinite(state.x)) or not all(np.isfinite(v) for v in row.values()):
        raise InstabilityError(
            f"the state became non-finite (NaN or inf) by step {row['step']} (t = {row['time_s']:.6g} s): "
            "the time step is above the stable limit or a bar/element inverted")
    bad = inverted_hexes(model, state.x)
    if len(bad):
        e = int(bad[0])
        c = state.x[model.hexes.nodes[e]].mean(axis=0) * 1e3
        name = model.material_names()[model.hexes.material_id[e]]
        raise InstabilityError(
            f"{len(bad)} hexahedra turned inside out (det F <= 0) by step {row['step']} (t = {row['time_s']:.6g} s), "
            f"first hexahedron {e} ({name}, centre at x = {c[0]:.1f}, y = {c[1]:.1f}, z = {c[2]:.1f} mm): "
            "the time step is above the stable limit or the mesh is too coarse for the deformation")
    # The first steps are skipped: a velocity jump at t = 0 (a linear ramp) puts an O(1)
    # relative error on a vanishing energy; a real instability grows exponentially anyway.
    if row["step"] >= 50 and abs(row["energy_error"]) > settings.energy_tolerance and row["kinetic_J"] > 0:
        raise InstabilityError(
            f"energy grows without input at step {row['step']} (t = {row['time_s']:.6g} s): energy-balance "
            f"error {row['energy_error']:.3g} exceeds {settings.energy_tolerance:g}; the time step is "
            "above the stable limit")


class _Progress:
    """A rich progress bar on the terminal (load and broken bars shown)."""

    def __init__(self, n_steps):
        self._p = Progress(TextColumn("[bold]ldem"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
                           TextColumn("{task.fields[info]}"), TimeRemainingColumn(), transient=False)
        self._p.start()
        self._task = self._p.add_task("run", total=n_steps, info="")

    def update(self, step, load, broken):
        self._p.update(self._task, completed=step, info=f"load {load / 1e3:8.3f} kN  broken {broken}")

    def close(self):
        self._p.stop()


class _LogProgress:
    """Progress lines on the log when not on a terminal (batch queues, nohup, CI): every 5 % of
    the steps or every minute, whichever comes first. The time left is the steps left at the
    rate since the line before (not since the start, which includes compiling the kernels)."""

    def __init__(self, n_steps, first_step):
        self.n, self.t0, self.last_t, self.last_share = n_steps, time.monotonic(), time.monotonic(), -1.0
        self.last_step = None
        progress_log.info("running %d steps from step %d", n_steps, first_step)

    def update(self, step, load, broken):
        now = time.monotonic()
        share = step / max(self.n, 1)
        if share - self.last_share < 0.05 and now - self.last_t < 60.0:
            return
        left = ""
        if self.last_step is not None and step > self.last_step:
            left = f", about {(now - self.last_t) / (step - self.last_step) * (self.n - step):.0f} s left"
        progress_log.info("step %d of %d (%.1f %%), load %.3f kN, %d broken bars, %.0f s elapsed%s",
                          step, self.n, 100 * share, load / 1e3, broken, now - self.t0, left)
        self.last_t, self.last_share, self.last_step = now, share, step

    def close(self):
        progress_log.info("%.0f s of stepping", time.monotonic() - self.t0)
