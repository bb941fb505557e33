"""A run, from config to results: prepare (validate, build, time step), then execute.

This module is the only one that writes a run's files: ``run_info.json`` and a "running"
``summary.json`` at the start, ``history.csv`` and ``broken_bars.csv`` as the run goes,
``checkpoint.npz`` when due (ldem.run.checkpoint), and at the end the final ``summary.json``
and the scenario's figures. A run can be stopped by SIGINT or SIGTERM at any moment
(ldem.run.signals) and resumed from its last checkpoint; with the same number of Numba threads
the resumed history is identical, byte for byte, to an uninterrupted run (the force buffers
are split per thread and summed in a fixed order, so another thread count changes the
rounding, not the physics). See docs/checkpoints.md.
"""

from __future__ import annotations

import copy
import datetime as _dt
import json
import logging
import signal
import socket
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numba

from ldem import __version__
from ldem.dynamics.solver import RunResult, Watch, run
from ldem.dynamics.state import State
from ldem.dynamics.threads import run_threads
from ldem.dynamics.timestep import TimeStepReport, resolve_time_step
from ldem.errors import InputError, InstabilityError
from ldem.io.atomic import fsync_file, write_bytes, write_json
from ldem.io.config import read_toml
from ldem.io.results import RunWriter, read_history, run_info
from ldem.post.summary import basic_summary, columns
from ldem.run.checkpoint import (CHECKPOINT, FORMAT, Checkpoint, Fingerprint, checkpoint_step, config_hash,
                                 lines_to_keep, load_checkpoint, observer_keys, save_checkpoint)
from ldem.run.folders import check_out_dir, clear_run_files
from ldem.run.signals import RunInterrupted, StopGuard
from ldem.scenarios import from_config

log = logging.getLogger(__name__)


@dataclass
class Prepared:
    """A validated, built run: the resolved config, the built scenario, the time step."""

    data: dict
    scenario: object
    dt: float
    dt_report: TimeStepReport

    @property
    def model(self):
        return self.scenario.model

    @property
    def settings(self):
        return self.scenario.settings

    @property
    def seed(self):
        return self.scenario.seed


def with_overrides(data: dict, seed=None) -> dict:
    """A copy of the config dictionary with the random-field seed replaced."""
    data = copy.deepcopy(data)
    if seed is not None:
        if "scenario" in data:
            data["scenario"]["seed"] = int(seed)
        else:
            data.setdefault("random_field", {})["seed"] = int(seed)
    return data


#: Most steps a run may take (10^9 steps are weeks of stepping: a mistake of units, not a plan).
MAX_STEPS = 10 ** 9


def prepare(data: dict, progress: bool = False) -> Prepared:
    """Validate and build everything before anything is written (raises InputError)."""
    scenario = from_config(data, progress)
    s = scenario.settings
    dt, report = resolve_time_step(scenario.model, s.dt, s.dt_safety)
    problems = []
    if s.dt is not None and s.dt > report.dt_critical:
        problems.append(f"solver.dt = {s.dt:g} s: above the critical time step 2/omega_max = {report.dt_critical:.4g} s "
                        f"of this model (the run would go unstable); remove solver.dt or give at most "
                        f"{report.dt_critical:.4g} s")
    if s.t_end / dt > MAX_STEPS:
        problems.append(f"solver.t_end = {s.t_end:g} s: {s.t_end / dt:.3g} steps of {dt:.3g} s, more than {MAX_STEPS:.0e} "
                        "(check the units of the end time and of the lattice spacing)")
    if problems:
        raise InputError(problems)
    return Prepared(data=data, scenario=scenario, dt=dt, dt_report=report)


def run_file(path, out_dir, seed=None, progress=False, **kwargs) -> dict:
    """Validate, build and run the config file ``path`` into ``out_dir`` (kwargs: :func:`execute`)."""
    return execute(prepare(with_overrides(read_toml(path), seed), progress), out_dir, **kwargs)


# --- checkpoints while running ---------------------------------------------------------------

@dataclass
class Checkpointer:
    """The solver's checkpoint hook: ``due(state)`` every step, ``save(state, watch)`` when due.

    Saves every ``every_steps`` steps and/or every ``every_s`` seconds of wall time, and once
    more when a stop was requested (then raises RunInterrupted).
    """

    path: Path
    fingerprint: Fingerprint
    writer: RunWriter
    every_steps: int | None = None
    every_s: float | None = None
    guard: StopGuard | None = None
    observers: list = field(default_factory=list)
    wall_before_s: float = 0.0
    last_step: int = 0
    n_saved: int = 0
    _t0: float = field(default_factory=time.monotonic)
    _last_t: float = field(default_factory=time.monotonic)

    def due(self, state: State) -> bool:
        if self.guard is not None and self.guard.requested is not None:
            return True
        if self.every_steps and state.step - self.last_step >= self.every_steps:
            return True
        return bool(self.every_s) and time.monotonic() - self._last_t >= self.every_s

    def next_due_step(self) -> int | None:
        """The step at which :meth:`due` becomes true by the step count (None: no step count):
        the solver's compiled stretches of steps end there."""
        return self.last_step + self.every_steps if self.every_steps else None

    def save(self, state: State, watch: Watch) -> None:
        """Write a checkpoint; a failed write (disk full) is logged, the run goes on."""
        stop = self.guard.requested if self.guard is not None else None
        try:
            self.write(state, watch, reason=signal.Signals(stop).name if stop else "periodic")
            saved = state.step
        except OSError as err:
            log.error("checkpoint at step %d not written (%s); the last good one is kept", state.step, err)
            self._last_t, self.last_step, saved = time.monotonic(), state.step, None
        if stop is not None:
            raise RunInterrupted(stop, checkpoint_step=saved)

    def write(self, state: State, watch: Watch, reason: str) -> None:
        out = self.path.parent
        for name in ("history.csv", "broken_bars.csv"):  # rows before the checkpoint are durable
            fsync_file(out / name)
        meta = dict(format=FORMAT, reason=reason, step=int(state.step), time_s=float(state.t),
                    n_history_rows=self.writer.n_history, n_break_rows=self.writer.n_breaks,
                    n_threads=numba.get_num_threads(), wall_time_s=self.wall_before_s + time.monotonic() - self._t0,
                    written_at=now(), **self.fingerprint.__dict__)
        obs = {key: o.checkpoint_state() for key, o in zip(observer_keys(self.observers), self.observers)
               if hasattr(o, "checkpoint_state")}
        save_checkpoint(self.path, state, watch, meta, obs)
        self.last_step, self._last_t, self.n_saved = state.step, time.monotonic(), self.n_saved + 1
        log.info("checkpoint at step %d (%s): %s", state.step, reason, self.path)


def now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def read_json(path) -> dict | None:
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def finished_summary(out_dir, config_sha256: str) -> dict | None:
    """The summary of a run in ``out_dir`` that completed with this resolved config, else None."""
    out = Path(out_dir)
    summary, info = read_json(out / "summary.json"), read_json(out / "run_info.json")
    if not summary or summary.get("completed") is not True or not info or "config" not in info:
        return None
    return summary if config_hash(info["config"]) == config_sha256 else None


# --- the run lifecycle ------------------------------------------------------------------------

@dataclass
class _Session:
    """Where a run (re)starts: state, watch, writer, wall time already spent, resume steps."""

    state: State
    watch: Watch
    writer: RunWriter
    wall_before_s: float = 0.0
    resumed_from: list = field(default_factory=list)


def execute(prep: Prepared, out_dir, observers=(), *, resume=False, force=False, checkpoint_every_steps=None,
            checkpoint_every_s=None, on_mismatch="error", keep_checkpoint=False, summary_extra=None,
            threads=None) -> dict:
    """Integrate a prepared run into ``out_dir``; returns the summary (also written).

    observers : extra observers besides the scenario's; resume : continue from
    ``out_dir/checkpoint.npz`` (a finished run returns its summary; no checkpoint starts from
    step 0); force : replace an earlier run in ``out_dir`` (without it, and without resume, a
    folder holding a run is refused); checkpoint_every_steps, checkpoint_every_s : how often to
    save [steps], [s of wall time] (None: only when stopped by SIGINT/SIGTERM); on_mismatch :
    ``"error"`` (InputError) or ``"restart"`` when the checkpoint or finished run in ``out_dir``
    is of another config or model (force implies "restart"); keep_checkpoint : keep the last
    checkpoint of a finished run; summary_extra : entries added to summary.json; threads :
    Numba threads of the run (None: ldem.dynamics.threads.default_threads, one for a small
    model; the count before is restored after). The run's log goes to ``out_dir/run.log``.
    Raises InstabilityError or RunInterrupted after summary.json is written.
    """
    if on_mismatch not in ("error", "restart"):
        raise ValueError(f"on_mismatch = {on_mismatch!r}: must be 'error' or 'restart'")
    out = check_out_dir(out_dir, resume=resume or on_mismatch == "restart", force=force)
    out.mkdir(parents=True, exist_ok=True)
    fp = Fingerprint.of(prep.data, prep.model, prep.dt)
    with StopGuard() as guard, run_threads(prep.model, threads):
        start = _start_point(out, fp, "restart" if force else on_mismatch) if resume else None
        if isinstance(start, dict):
            return start
        if start is None and force:
            clear_run_files(out)
        with run_log(out, append=start is not None):
            session = _open_session(prep, out, start)
            obs = _observers(prep, out, observers, start)
            ck = Checkpointer(out / CHECKPOINT, fp, session.writer, checkpoint_every_steps, checkpoint_every_s,
                              guard, obs, wall_before_s=session.wall_before_s, last_step=session.state.step)
            return _integrate(prep, out, session, ck, obs, keep_checkpoint, summary_extra or {})


@contextmanager
def run_log(out: Path, append: bool = False):
    """Log what ldem says during the run (INFO and above) to ``out/run.log``."""
    logger = logging.getLogger("ldem")
    handler = logging.FileHandler(out / "run.log", mode="a" if append else "w")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    handler.setLevel(logging.INFO)
    old_level = logger.level
    logger.addHandler(handler)
    if logger.getEffectiveLevel() > logging.INFO:
        logger.setLevel(logging.INFO)
    try:
        log.info("ldem %s: run into %s", __version__, out)
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(old_level)
        handler.close()


def _start_point(out: Path, fp: Fingerprint, on_mismatch: str):
    """What resume continues from: a finished run's summary, a Checkpoint, or None (step 0)."""
    done = finished_summary(out, fp.config_sha256)
    if done is not None:
        log.info("%s: the run has already completed; nothing to resume", out)
        return done
    problems = []
    summary = read_json(out / "summary.json")
    if summary and summary.get("completed") is True:
        problems.append(f"{out}: holds a completed run of another config")
    elif (out / CHECKPOINT).exists():
        ckpt = load_checkpoint(out / CHECKPOINT)
        problems = fp.mismatches(ckpt.meta)
        if not problems:
            return ckpt
    else:
        (log.warning if summary else log.info)("%s: no checkpoint to resume from; starting at step 0", out)
        return None
    if on_mismatch == "restart":
        log.warning("%s: %s; starting again at step 0", out, "; ".join(problems))
        return None
    raise InputError(problems + [f"--resume: choose another --out, or rerun without --resume to "
                                 f"overwrite {out}"])


def _open_session(prep: Prepared, out: Path, start: Checkpoint | None) -> _Session:
    """Write run_info.json and a 'running' summary, open the writers, make the initial state."""
    n_threads = numba.get_num_threads()
    running = dict(completed=False, stop_reason="running", started_at=now())
    if start is None:
        for stale in [out / CHECKPOINT, *out.glob(f".{CHECKPOINT}.*.tmp")]:   # a kill mid-write leaves a .tmp
            stale.unlink(missing_ok=True)
        write_json(out / "summary.json", running)
        write_json(out / "run_info.json", run_info(prep.data, [prep.seed], n_threads, prep.dt, __version__,
                                                   dict(time_step=prep.dt_report.as_dict(),
                                                        n_tied_nodes=prep.model.n_tied_nodes)))
        return _Session(State.initial(prep.model), Watch(), RunWriter(out))
    for name, lines in lines_to_keep(out, start).items():
        write_bytes(out / name, b"".join(lines))
    if start.meta.get("n_threads") != n_threads:
        log.warning("resuming with %d Numba threads, the checkpoint was written with %s: the run continues "
                    "correctly but not bit for bit as an uninterrupted run", n_threads, start.meta.get("n_threads"))
    info = read_json(out / "run_info.json") or {}
    resumes = info.get("resumes", []) + [dict(from_step=start.step, n_threads=n_threads, at=now(),
                                              host=socket.gethostname(),
                                              checkpoint_n_threads=start.meta.get("n_threads"))]
    write_json(out / "run_info.json", {**info, "resumes": resumes})
    write_json(out / "summary.json", {**running, "resumed_from_step": start.step})
    writer = RunWriter(out, append=True, n_history=start.meta["n_history_rows"], n_breaks=start.meta["n_break_rows"])
    return _Session(start.state(), start.watch(), writer, float(start.meta.get("wall_time_s", 0.0)),
                    [r["from_step"] for r in resumes])


def _observers(prep: Prepared, out: Path, observers, start: Checkpoint | None) -> list:
    """The run's observers (given and the scenario's), their states restored on resume.

    An observer that keeps state across output rows carries it over a resume by having
    ``checkpoint_state() -> {name: array}`` and ``restore_state(dict)``; one without them
    starts afresh at the resumed step (its own outputs then cover only the resumed part).
    """
    obs = list(observers) + list(prep.scenario.observers(out))
    if start is None:
        return obs
    for key, o in zip(observer_keys(obs), obs):
        if hasattr(o, "restore_state") and key in start.observers:
            o.restore_state(start.observers[key])
        else:
            log.info("observer %s has no saved state: it restarts at step %d", key, start.step)
    return obs


def _integrate(prep: Prepared, out: Path, session: _Session, ck: Checkpointer, obs: list, keep_checkpoint,
               extra) -> dict:
    """Run the solver and write the summary of how it ended (finished, unstable, stopped, failed)."""
    wall0 = time.perf_counter()
    result = error = stop = None
    try:
        result = run(prep.model, prep.settings, writer=session.writer, observers=obs,
                     dt_report=(prep.dt, prep.dt_report), state=session.state, watch=session.watch, checkpointer=ck)
    except InstabilityError as err:
        error = err
    except RunInterrupted as err:
        stop = err
    except Exception as err:
        write_json(out / "summary.json", {**extra, "completed": False, "stop_reason": "failed", "error": repr(err)})
        raise
    finally:
        session.writer.close()
        for o in obs:
            if hasattr(o, "close"):
                o.close()
    wall = session.wall_before_s + time.perf_counter() - wall0
    if error is not None:
        write_json(out / "summary.json", {**extra, "completed": False, "stop_reason": "unstable",
                                          "error": str(error), "wall_time_s": wall})
        raise error
    if stop is not None:
        write_json(out / "summary.json", _interrupted_summary(prep, out, session, stop, wall, extra))
        raise stop
    summary = _final_summary(prep, out, session, result, obs, extra)
    summary["n_checkpoints"] = ck.n_saved
    write_json(out / "summary.json", summary)
    if not keep_checkpoint:
        (out / CHECKPOINT).unlink(missing_ok=True)
    return summary


def _interrupted_summary(prep: Prepared, out, session, stop: RunInterrupted, wall, extra) -> dict:
    """What a stopped run did: the summary of the rows written, and where it can resume."""
    hist = read_history(out / "history.csv")
    res = RunResult(state=session.state, watch=session.watch, time_step=prep.dt_report, dt=prep.dt, history=[],
                    completed=False, stop_reason="interrupted", wall_time_s=wall)
    summary = basic_summary(prep.model, res, hist) if hist else dict(completed=False, stop_reason="interrupted")
    summary.update(extra)
    summary.update(completed=False, stop_reason="interrupted", wall_time_s=wall, seed=prep.seed,
                   signal=signal.Signals(stop.signum).name, checkpoint_step=checkpoint_step(out / CHECKPOINT),
                   resumable=(out / CHECKPOINT).exists())
    return summary


def _final_summary(prep: Prepared, out, session, result, obs, extra) -> dict:
    """The summary of a finished run (a resumed run's history is read back from history.csv);
    the scenario's figures are drawn here."""
    history = read_history(out / "history.csv") if session.resumed_from else columns(result.history)
    summary = basic_summary(prep.model, result, history)
    summary.update(prep.scenario.summarise(result, history, obs))
    prep.scenario.figures(result, history, obs, out)
    summary["seed"] = prep.seed
    summary["wall_time_s"] = session.wall_before_s + result.wall_time_s
    if session.resumed_from:
        summary["resumed_from_steps"] = session.resumed_from
    summary.update(extra)
    return summary
