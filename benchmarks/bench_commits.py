"""The compiled step of two commits side by side: ldem as installed (the working tree) against
the package of another commit, run in turns in one process (this machine's speed drifts by up
to 1.5x between minutes, so two figures taken minutes apart cannot show a change of a few %).

The other commit's ``src/ldem`` is taken with ``git archive`` into a temporary directory under
the name ``ldem_other`` (its imports renamed), so that both are imported at once. Each case is
``ldem.dynamics.step.advance`` (the compiled driver) continuing its own state; both start from
rest and take the same steps, so their states are compared bit for bit at the end.

    python benchmarks/bench_commits.py b37b33d --model lattice --shape 300x20x1 --threads 1
    python benchmarks/bench_commits.py b37b33d --model 3pb --threads 2
    python benchmarks/bench_commits.py HEAD --model 3pb --config configs/paper/three_point_bending.toml

Prints the best time per step of each (ns per bar-step for a lattice, ms per step for the
3PB model), the ratio of the bests and the median of the ratios taken in each round.
"""

from __future__ import annotations

import argparse
import importlib
import io
import os
import re
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_lattice import DAMPING_ALPHA, build  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OTHER = "ldem_other"


def parse():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("commit", help="the other commit (any git ref)")
    p.add_argument("--model", choices=("lattice", "3pb"), default="lattice")
    p.add_argument("--shape", default="300x20x1", help="lattice modules nx x ny x nz")
    p.add_argument("--config", default=str(ROOT / "configs" / "three_point_bending.toml"),
                   help="the model of --model 3pb (any ldem config)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--steps", type=int, default=0, help="steps per timing (default 2000 lattice, 400 3pb)")
    p.add_argument("--rounds", type=int, default=7)
    return p.parse_args()


def export(commit: str, into: Path) -> None:
    """src/ldem of ``commit`` as package ``ldem_other`` under ``into``."""
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "src/ldem"], check=True,
                         capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(tar)) as t:
        t.extractall(into, filter="data")
    (into / "src" / "ldem").rename(into / OTHER)
    for f in (into / OTHER).rglob("*.py"):
        text = re.sub(r"\bldem\.", OTHER + ".", f.read_text())
        text = re.sub(r"\bfrom ldem import\b", f"from {OTHER} import", text)
        f.write_text(re.sub(r"^import ldem$", f"import {OTHER}", text, flags=re.M))


def lattice(pkg: str, shape):
    """The lattice of benchmarks/bench_lattice.py built with ``pkg``, its time step and damping."""
    model = build(shape, pkg=pkg)
    dt = 0.9 * importlib.import_module(pkg + ".dynamics.timestep").critical_time_step(model).dt_critical
    return model, dt, DAMPING_ALPHA


def three_point_bending(pkg: str, path):
    """The model of config ``path`` (default the paper's 3PB) as `ldem run` builds it."""
    config = importlib.import_module(pkg + ".io.config").read_toml(path)
    prep = importlib.import_module(pkg + ".run.execute").prepare(config)
    return prep.model, prep.dt, prep.settings.damping_alpha


class Case:
    """n steps of the package's compiled driver, continuing its own state."""

    def __init__(self, pkg: str, args):
        self.model, self.dt, self.alpha = (lattice(pkg, tuple(int(v) for v in args.shape.split("x")))
                                           if args.model == "lattice" else three_point_bending(pkg, args.config))
        step = importlib.import_module(pkg + ".dynamics.step")
        self.advance = step.advance
        self.work = step.Workspace.of(self.model, args.threads)
        self.state = importlib.import_module(pkg + ".dynamics.state").State.initial(self.model)

    def __call__(self, n: int) -> float:
        t0 = time.perf_counter()
        self.advance(self.model, self.state, self.dt, n, self.work, alpha=self.alpha)
        return time.perf_counter() - t0


def main():
    args = parse()
    numba.set_num_threads(args.threads)
    steps = args.steps or (2000 if args.model == "lattice" else 400)
    with tempfile.TemporaryDirectory() as tmp:
        export(args.commit, Path(tmp))
        sys.path.insert(0, tmp)
        cases = {args.commit: Case(OTHER, args), "working tree": Case("ldem", args)}
        for c in cases.values():   # compile (or load) and leave the first steps of rest
            c(steps)
        times = {k: [] for k in cases}
        for _ in range(args.rounds):
            for k, c in cases.items():
                times[k].append(c(steps) / steps)
    first, second = (np.array(t) for t in times.values())
    per, unit = ((1e9 / cases["working tree"].model.bars.n_bars, "ns per bar-step") if args.model == "lattice"
                 else (1e3, "ms per step"))
    a, b = cases.values()
    same = all(np.array_equal(getattr(a.state, k), getattr(b.state, k)) for k in ("x", "v", "eps_hist", "break_step"))
    print(f"{args.model} {args.shape if args.model == 'lattice' else ''} {args.threads} thread(s), {steps} steps x "
          f"{args.rounds} rounds, load average {os.getloadavg()[0]:.2f}")
    print(f"| {args.commit} [{unit}] | working tree [{unit}] | ratio of the bests | median ratio per round | "
          f"same state after {a.state.step} steps |")
    print("|---|---|---|---|---|")
    print(f"| {first.min() * per:.3f} | {second.min() * per:.3f} | {second.min() / first.min():.3f} | "
          f"{np.median(second / first):.3f} | {'bit for bit' if same else 'NO'} |")


if __name__ == "__main__":
    sys.exit(main())
