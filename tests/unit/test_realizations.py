"""`ldem run --realizations N`: one folder per seed, realizations.csv, the statistics (as for
sweeps, ldem.run.statistics) and the console table."""

import csv
import json

import pytest

from ldem.cli import main

from pathlib import Path

TINY = Path(__file__).resolve().parents[1] / "data" / "tension_tiny.toml"


def test_two_realizations_write_one_row_each(tmp_path, capsys):
    out = tmp_path / "real"
    assert main(["run", str(TINY), "--out", str(out), "--realizations", "2", "-q"]) == 0
    rows = list(csv.DictReader(open(out / "realizations.csv")))
    assert [int(r["seed"]) for r in rows] == [1, 2]
    assert all((out / f"seed_{s}" / "summary.json").exists() for s in (1, 2))
    text = capsys.readouterr().out
    assert "mean" in text and "peak load [kN]" in text
    # the two seeds are two different random fields (cv > 0 in the config)
    assert rows[0]["peak_load_kN"] != rows[1]["peak_load_kN"]
    stats = json.loads((out / "statistics.json").read_text())
    assert stats["n_tasks"] == 2 and stats["n_ok"] == 2 and stats["n_failed"] == 0
    (group,) = stats["groups"]
    peaks = [float(r["peak_load_kN"]) for r in rows]
    assert group["peak_load_kN"]["n"] == 2
    assert group["peak_load_kN"]["mean"] == pytest.approx(sum(peaks) / 2, rel=1e-12)
    assert (out / "statistics.md").exists() and (out / "histogram.png").exists()


def test_realizations_resume_seed_by_seed_and_refuse_an_earlier_run(tmp_path, capsys):
    """--resume continues each seed folder (a finished seed is not run again: its summary is
    kept as it was); without --resume or --force a folder holding realisations is refused."""
    out = tmp_path / "real"
    assert main(["run", str(TINY), "--out", str(out), "--realizations", "2", "-q"]) == 0
    before = (out / "seed_2" / "summary.json").read_text()
    (out / "seed_2" / "summary.json").write_text(json.dumps({"completed": False, "stop_reason": "interrupted"}))
    assert main(["run", str(TINY), "--out", str(out), "--realizations", "2", "-q"]) == 2
    assert "holds an earlier run" in capsys.readouterr().err
    seed1 = (out / "seed_1" / "summary.json").read_text()
    assert main(["run", str(TINY), "--out", str(out), "--realizations", "2", "-q", "--resume"]) == 0
    assert (out / "seed_1" / "summary.json").read_text() == seed1          # finished: not run again
    again = json.loads((out / "seed_2" / "summary.json").read_text())     # no checkpoint: run from step 0
    assert again["completed"] and again["peak_load_N"] == json.loads(before)["peak_load_N"]


def test_progress_lines_and_run_log_when_not_on_a_terminal(tmp_path, capsys):
    """Off a terminal (pytest captures stderr) a run says how far it is, and keeps run.log."""
    out = tmp_path / "one"
    assert main(["run", str(TINY), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "ldem.progress" in err and "steps" in err
    log = (out / "run.log").read_text()
    assert "ldem.progress" in log and "run into" in log


def test_progress_time_left_is_the_rate_since_the_line_before(monkeypatch, caplog):
    """The first line gives no time left; later ones the steps left at the rate since the line
    before, so that the compilation at the start (a slow first stretch) does not enter it."""
    from ldem.dynamics import solver

    clock = iter([0.0, 0.0, 0.0, 60.0, 61.0])   # start (twice), step 0, step 100 after 60 s, step 200 after 1 s
    monkeypatch.setattr(solver, "time", type("Clock", (), {"monotonic": staticmethod(lambda: next(clock))}))
    with caplog.at_level("INFO", logger="ldem.progress"):
        p = solver._LogProgress(1000, 0)
        for step in (0, 100, 200):
            p.update(step, 0.0, 0)
    lines = [r.getMessage() for r in caplog.records if r.getMessage().startswith("step")]
    assert len(lines) == 3 and "left" not in lines[0]
    assert lines[1].endswith("about 540 s left")                # 0.6 s per step, 900 steps left
    assert lines[2].endswith("about 8 s left")                  # 0.01 s per step, 800 steps left
