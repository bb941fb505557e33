"""Tests of checkpoints, clean stops and resumed runs (ldem.run.checkpoint, ldem.run.execute).

The property tested throughout: a run stopped at any moment (SIGTERM, SIGINT, SIGKILL, a
crash) and resumed from its last checkpoint writes the same history.csv and broken_bars.csv,
byte for byte, as a run that was never stopped, provided both use the same number of Numba
threads (the bar forces are summed per thread chunk, so another count changes the rounding).

In-process tests use tests/data/tension_tiny.toml shortened to 5 ms (8,700 steps, ~0.3 s);
the real-signal tests run tests/data/tension_small.toml (52,000 steps, ~6 s single-threaded)
in subprocesses with NUMBA_NUM_THREADS=1 and take ~20-35 s together on two cores.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ldem.dynamics.solver import Watch
from ldem.dynamics.state import State
from ldem.dynamics.step import Workspace
from ldem.errors import InputError
from ldem.io.config import read_toml
from ldem.run.checkpoint import CHECKPOINT, FORMAT, Fingerprint, lines_to_keep, load_checkpoint, save_checkpoint
from ldem.run.execute import execute, prepare
from ldem.run.signals import RunInterrupted
from ldem.run.sweep_params import apply_overrides

DATA = Path(__file__).parents[1] / "data"
TINY = DATA / "tension_tiny.toml"
SMALL = DATA / "tension_small.toml"
OUTPUTS = ("history.csv", "broken_bars.csv")
SHORT = {"solver.t_end": 5e-3, "loads[0].duration": 5e-3}


def tiny(seed=1):
    """The tiny prism, 5 ms of loading (8,700 steps, ~80 broken bars)."""
    return prepare(apply_overrides(read_toml(TINY), {**SHORT, "seed": seed}))


def fingerprint(prep) -> Fingerprint:
    return Fingerprint.of(prep.data, prep.model, prep.dt)


def same_files(a: Path, b: Path) -> None:
    for name in OUTPUTS:
        assert (a / name).read_bytes() == (b / name).read_bytes(), f"{name} differs between {a} and {b}"


def csv_rows(path: Path) -> list[list[str]]:
    """All rows, checking that every one is whole (as many fields as the header)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows and all(len(r) == len(rows[0]) for r in rows), f"{path} has a partial row"
    return rows


class SignalAt:
    """An observer that sends ``signum`` to this process at its n-th history row."""

    def __init__(self, n, signum=signal.SIGTERM):
        self.n, self.signum, self.seen = n, signum, 0

    def on_output(self, model, state, row):
        self.seen += 1
        if self.seen == self.n:
            os.kill(os.getpid(), self.signum)


class Crash(BaseException):
    """Stands for a kill: nothing after it runs, not even the summary."""


class CrashAt:
    def __init__(self, n):
        self.n, self.seen = n, 0

    def on_output(self, model, state, row):
        self.seen += 1
        if self.seen == self.n:
            raise Crash()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run of the short tiny prism (its summary and folder)."""
    out = tmp_path_factory.mktemp("reference")
    return execute(tiny(), out, checkpoint_every_steps=1000), out


# --- the checkpoint file --------------------------------------------------------------------

def test_checkpoint_holds_every_state_array_and_scalar(tmp_path):
    prep = tiny()
    state = State.initial(prep.model)
    rng = np.random.default_rng(0)
    for name in State.ARRAYS:
        a = getattr(state, name)
        a[...] = rng.integers(-1, 1000, a.shape) if a.dtype.kind == "i" else rng.normal(size=a.shape)
    state.step, state.t = 1234, 1234 * prep.dt
    watch = Watch(peak_load=7.25, load_prev_row=3.5, n_recorded_breaks=17)
    save_checkpoint(tmp_path / CHECKPOINT, state, watch, dict(format=FORMAT, step=1234, note="x"))
    ck = load_checkpoint(tmp_path / CHECKPOINT)
    for name in State.ARRAYS:
        np.testing.assert_array_equal(ck.arrays[name], getattr(state, name))
        assert ck.arrays[name].dtype == getattr(state, name).dtype
    assert {k: ck.scalars[k] for k in State.SCALARS} == {k: getattr(state, k) for k in State.SCALARS}
    assert {k: ck.scalars[k] for k in Watch.SCALARS} == {k: getattr(watch, k) for k in Watch.SCALARS}
    assert type(ck.scalars["step"]) is int and ck.meta["note"] == "x"
    resumed = ck.state()
    for name in State.ARRAYS:
        np.testing.assert_array_equal(getattr(resumed, name), getattr(state, name))
    assert resumed.step == 1234 and ck.watch() == watch
    # the force buffers are not state: a resumed run starts with fresh ones
    work = Workspace.of(prep.model, n_chunks=3)
    assert work.n_chunks == 3 and work.f.shape == (work.part.n_rows, 3) and not work.f.any()


def test_a_failed_save_leaves_the_last_good_checkpoint(tmp_path, monkeypatch):
    prep = tiny()
    state, watch = State.initial(prep.model), Watch()
    state.step = 10
    path = tmp_path / CHECKPOINT
    save_checkpoint(path, state, watch, dict(format=FORMAT))

    def dies_half_way(f, **arrays):
        f.write(b"PK\x03\x04 half a zip file")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", dies_half_way)
    state.step = 20
    with pytest.raises(OSError):
        save_checkpoint(path, state, watch, dict(format=FORMAT))
    assert load_checkpoint(path).step == 10


def test_a_run_goes_on_when_its_checkpoints_cannot_be_written(tmp_path, monkeypatch, reference):
    def disk_full(f, **arrays):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", disk_full)
    summary = execute(tiny(), tmp_path, checkpoint_every_steps=1000)
    assert summary["completed"] is True and not (tmp_path / CHECKPOINT).exists()
    same_files(reference[1], tmp_path)


def test_fingerprint_tells_a_changed_random_field(tmp_path):
    a, b = fingerprint(tiny(1)), fingerprint(tiny(2))
    assert a.model_sha256 == b.model_sha256  # same geometry, masses, supports
    problems = a.mismatches(b.__dict__)
    assert any("random-field" in p for p in problems) and any("config" in p for p in problems)
    assert fingerprint(tiny(1)).mismatches(a.__dict__) == []


# --- stops and resumes in this process --------------------------------------------------------

def test_sigterm_stops_cleanly_and_the_resumed_run_is_identical(tmp_path, reference):
    ref_summary, ref = reference
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(RunInterrupted) as info:
        execute(tiny(), tmp_path, observers=[SignalAt(30)], checkpoint_every_steps=1000)
    assert info.value.signum == signal.SIGTERM
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["completed"] is False and summary["stop_reason"] == "interrupted"
    assert summary["signal"] == "SIGTERM" and summary["resumable"] is True
    step = summary["checkpoint_step"]
    assert load_checkpoint(tmp_path / CHECKPOINT).step == step
    rows = csv_rows(tmp_path / "history.csv")
    assert int(rows[-1][0]) < step <= int(rows[-1][0]) + 100  # stopped at the step after its last row
    csv_rows(tmp_path / "broken_bars.csv")
    assert signal.getsignal(signal.SIGTERM) is before  # handlers restored

    resumed = execute(tiny(), tmp_path, resume=True, checkpoint_every_steps=1000)
    same_files(ref, tmp_path)
    assert resumed["resumed_from_steps"] == [step] and not (tmp_path / CHECKPOINT).exists()
    for key in ("peak_load_N", "n_broken_bars", "energy_balance_error", "n_steps", "end_time_s"):
        assert resumed[key] == ref_summary[key], key
    info = json.loads((tmp_path / "run_info.json").read_text())
    assert info["resumes"][0]["from_step"] == step


def test_sigint_is_handled_like_sigterm(tmp_path):
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(RunInterrupted) as info:
        execute(tiny(), tmp_path, observers=[SignalAt(5, signal.SIGINT)])
    assert info.value.signum == signal.SIGINT
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["signal"] == "SIGINT" and summary["resumable"] is True  # saved on stop
    assert signal.getsignal(signal.SIGINT) is before


def test_resume_after_a_crash_drops_rows_written_after_the_checkpoint(tmp_path, reference):
    _, ref = reference
    with pytest.raises(Crash):
        execute(tiny(), tmp_path, observers=[CrashAt(84)], checkpoint_every_steps=1000)
    ck = load_checkpoint(tmp_path / CHECKPOINT)  # of step 8001, the crash after the row of step 8300
    assert json.loads((tmp_path / "summary.json").read_text())["stop_reason"] == "running"
    assert len(csv_rows(tmp_path / "history.csv")) - 1 > ck.meta["n_history_rows"]
    assert len(csv_rows(tmp_path / "broken_bars.csv")) - 1 > ck.meta["n_break_rows"] > 0
    for name in OUTPUTS:  # a row half written when the process died
        with open(tmp_path / name, "ab") as f:
            f.write(b"4500,0.00258")
    execute(tiny(), tmp_path, resume=True, checkpoint_every_steps=1000)
    same_files(ref, tmp_path)


class RowCounter:
    """An observer with state across rows, carried over a resume by the observer protocol."""

    def __init__(self):
        self.n = 0

    def on_output(self, model, state, row):
        self.n += 1

    def checkpoint_state(self):
        return dict(n=self.n)

    def restore_state(self, arrays):
        self.n = int(arrays["n"])


def test_observer_state_is_carried_over_a_resume(tmp_path, reference):
    _, ref = reference
    n_rows = len(csv_rows(ref / "history.csv")) - 1
    with pytest.raises(RunInterrupted):
        execute(tiny(), tmp_path, observers=[SignalAt(30), RowCounter()])
    counter = RowCounter()
    execute(tiny(), tmp_path, observers=[counter], resume=True)
    assert counter.n == n_rows


def test_resume_refuses_a_changed_model_unless_asked_to_restart(tmp_path):
    with pytest.raises(RunInterrupted):
        execute(tiny(1), tmp_path, observers=[SignalAt(10)])
    with pytest.raises(InputError) as info:
        execute(tiny(2), tmp_path, resume=True)
    assert any("random-field" in p for p in info.value.problems)
    fresh = tmp_path / "fresh"
    execute(tiny(2), fresh)
    summary = execute(tiny(2), tmp_path, resume=True, on_mismatch="restart")
    assert "resumed_from_steps" not in summary
    same_files(fresh, tmp_path)


def test_resume_of_a_finished_run_returns_its_summary(tmp_path, reference):
    ref_summary, ref = reference
    stamp = (ref / "history.csv").stat().st_mtime_ns
    assert execute(tiny(), ref, resume=True) == json.loads((ref / "summary.json").read_text())
    assert (ref / "history.csv").stat().st_mtime_ns == stamp
    assert ref_summary["completed"] is True and not (ref / CHECKPOINT).exists()


def test_resume_without_a_checkpoint_starts_at_step_zero(tmp_path, reference):
    _, ref = reference
    summary = execute(tiny(), tmp_path / "new", resume=True)
    assert summary["completed"] is True
    same_files(ref, tmp_path / "new")


def test_truncation_refuses_files_of_another_run(tmp_path):
    with pytest.raises(RunInterrupted):
        execute(tiny(), tmp_path, observers=[SignalAt(20)])
    ck = load_checkpoint(tmp_path / CHECKPOINT)
    lines = (tmp_path / "history.csv").read_bytes().splitlines(keepends=True)
    (tmp_path / "history.csv").write_bytes(b"".join(lines[:5]))
    with pytest.raises(InputError) as info:
        lines_to_keep(tmp_path, ck)
    assert "history.csv" in info.value.problems[0]


def test_same_config_and_seed_give_the_same_results(tmp_path, reference):
    _, ref = reference
    execute(tiny(), tmp_path)
    same_files(ref, tmp_path)
    info = json.loads((tmp_path / "run_info.json").read_text())
    assert info["seeds"] == [1] and info["n_threads"] >= 1 and "git_hash" in info
    assert info["config"]["random_field"]["seed"] == 1 and info["config"]["solver"]["t_end"] == 5e-3


# --- real signals to a separate process -------------------------------------------------------

DRIVER = """
import sys
from ldem.run.signals import RunInterrupted
from ldem.run.execute import run_file
try:
    run_file(sys.argv[1], sys.argv[2], resume=sys.argv[3] == "resume", checkpoint_every_steps=5000)
except RunInterrupted as err:
    sys.exit(128 + err.signum)
"""
ENV = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_WAIT_POLICY": "PASSIVE"}
TIMEOUT = 300  # [s]: generous, the machine may be shared


def start(out: Path, mode="fresh") -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", DRIVER, str(SMALL), str(out), mode], env=ENV,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def wait_for(predicate, proc, what):
    t0 = time.monotonic()
    while not predicate():
        assert proc.poll() is None, f"the run ended before {what}: {proc.stderr.read().decode()[-2000:]}"
        assert time.monotonic() - t0 < TIMEOUT, f"no {what} after {TIMEOUT} s"
        time.sleep(0.02)


def n_lines(path: Path) -> int:
    return path.read_bytes().count(b"\n") if path.exists() else 0


@pytest.fixture(scope="module")
def small_reference(tmp_path_factory):
    """An uninterrupted single-threaded run of the small prism, started in the background."""
    out = tmp_path_factory.mktemp("small_reference")
    proc = start(out)

    def finished() -> Path:
        assert proc.wait(TIMEOUT) == 0, proc.stderr.read().decode()[-2000:]
        return out
    yield finished
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def test_sigkill_then_resume_gives_the_uninterrupted_history(tmp_path, small_reference):
    proc = start(tmp_path)
    try:
        wait_for(lambda: (tmp_path / CHECKPOINT).exists(), proc, "first checkpoint")
        n_ck = load_checkpoint(tmp_path / CHECKPOINT).meta["n_history_rows"]
        wait_for(lambda: n_lines(tmp_path / "history.csv") > n_ck + 10, proc, "rows after the checkpoint")
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(TIMEOUT) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
    assert json.loads((tmp_path / "summary.json").read_text())["stop_reason"] == "running"
    resume = start(tmp_path, "resume")
    assert resume.wait(TIMEOUT) == 0, resume.stderr.read().decode()[-2000:]
    same_files(small_reference(), tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["completed"] is True and summary["resumed_from_steps"][0] % 5000 == 0


def test_sigterm_to_a_run_leaves_valid_files_and_a_checkpoint(tmp_path):
    proc = start(tmp_path)
    try:
        wait_for(lambda: (tmp_path / CHECKPOINT).exists(), proc, "first checkpoint")
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(TIMEOUT) == 128 + signal.SIGTERM
    finally:
        if proc.poll() is None:
            proc.kill()
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["completed"] is False and summary["stop_reason"] == "interrupted"
    assert summary["signal"] == "SIGTERM" and summary["resumable"] is True
    assert len(csv_rows(tmp_path / "history.csv")) > 1
    csv_rows(tmp_path / "broken_bars.csv")
    json.loads((tmp_path / "run_info.json").read_text())
    assert load_checkpoint(tmp_path / CHECKPOINT).meta["reason"] == "SIGTERM"
    assert load_checkpoint(tmp_path / CHECKPOINT).step == summary["checkpoint_step"]
