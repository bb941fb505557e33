"""Post-processing of a run's history: peak load, initial stiffness, summaries."""

from __future__ import annotations

import numpy as np


def peak(history: dict, x_key="load_point_displacement_m"):
    """(peak load [N], displacement at peak [m], index) of a history (columns as arrays)."""
    load = np.asarray(history["load_N"])
    if len(load) == 0:
        return 0.0, 0.0, 0
    i = int(np.argmax(load))
    return float(load[i]), float(np.asarray(history[x_key])[i]), i


def initial_stiffness(history: dict, x_key="load_point_displacement_m", fraction=(0.1, 0.4)) -> float:
    """Slope [N/m] of a least-squares line through the points with load between
    fraction[0] and fraction[1] of the peak, before the peak (the initial linear part)."""
    load = np.asarray(history["load_N"])
    u = np.asarray(history[x_key])
    if len(load) < 3:
        return float("nan")
    p, _, ip = peak(history, x_key)
    sel = np.arange(len(load)) <= ip
    sel &= (load >= fraction[0] * p) & (load <= fraction[1] * p)
    if sel.sum() < 2:
        sel = (np.arange(len(load)) <= ip) & (load > 0)
    if sel.sum() < 2:
        return float("nan")
    return float(np.polyfit(u[sel], load[sel], 1)[0])


def columns(rows: list[dict]) -> dict[str, np.ndarray]:
    """History rows (dicts) -> columns (arrays)."""
    if not rows:
        return {}
    return {k: np.array([r[k] for r in rows], dtype=float) for k in rows[0]}


def load_point_displacement(model, t: float) -> float:
    """The load's prescribed displacement (of its constraint or rigid body) at time t [s], times
    its sign [m] (0 for a force load)."""
    m = model.load
    held = [c for c in (*model.constraints, *(c.body for c in model.contacts)) if m is not None and c.name == m.name]
    return m.sign * held[0].value(t) if held else 0.0


def basic_summary(model, result, history: dict) -> dict:
    """The summary every run writes (SI units). The peak load is the largest load of any step
    (not only of the history rows), with the load-point displacement at that step."""
    p_rows, _, _ = peak(history)
    p = result.watch.peak_load if result.watch is not None else p_rows
    u_p = load_point_displacement(model, result.watch.peak_time) if result.watch is not None else 0.0
    last = {k: float(v[-1]) for k, v in history.items()} if history else {}
    err = np.asarray(history.get("energy_error", [np.nan]))
    scale = np.maximum(np.abs(history.get("external_work_J", [0.0])), 1e-30)
    big = scale >= 0.05 * scale.max()
    b = model.bars
    return dict(
        completed=result.completed, stop_reason=result.stop_reason,
        peak_load_N=p, displacement_at_peak_m=u_p,
        peak_time_s=result.watch.peak_time if result.watch is not None else float("nan"),
        peak_load_of_rows_N=p_rows,
        n_broken_bars=int(np.count_nonzero(result.state.break_step >= 0)),
        n_bars=int(b.n_bars), n_hex=int(model.hexes.n_hex), n_nodes=int(model.n_nodes),
        time_step_s=result.dt, critical_time_step_s=result.time_step.dt_critical,
        time_step_estimates_s=result.time_step.parts, time_step_governing=result.time_step.governing_part,
        time_step_mode_shares=result.time_step.mode_shares,
        n_steps=int(result.state.step), end_time_s=float(result.state.t),
        wall_time_s=result.wall_time_s,
        energy_balance_error=float(last.get("energy_error", np.nan)),
        max_energy_balance_error=float(np.max(np.abs(err[big]))) if big.any() else float("nan"),
        fracture_energy_J=last.get("fracture_J", 0.0),
        external_work_J=last.get("external_work_J", 0.0),
        rupture_energy_of_broken_bars_J=float(b.rupture_energy()[result.state.break_step >= 0].sum()) if b.n_bars else 0.0,
    )
