"""Compilation time of the kernels a run needs: what a first run on a new machine (or CI, or the
first run after a kernel changes) spends before it steps.

Builds the model of a config and runs ``--steps`` steps with an empty Numba cache (a temporary
NUMBA_CACHE_DIR, so nothing is loaded and nothing installed is touched), and prints per kernel
the compile time of each top-level compilation (with the kernels it compiles for itself) and
the exclusive time of every function compiled (its own lowering and optimisation) with the
number of signatures it was compiled for (more than one: the same code compiled again for
other argument types).

    python benchmarks/bench_compile.py [--config configs/three_point_bending.toml] [--steps 2000]

Results: docs/performance.md, "Compilation".
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections import Counter, defaultdict
from dataclasses import replace
from pathlib import Path

CACHE = tempfile.TemporaryDirectory()
os.environ["NUMBA_CACHE_DIR"] = CACHE.name          # before numba is imported: nothing cached is loaded

from numba.core import event  # noqa: E402

from ldem.dynamics.solver import run  # noqa: E402
from ldem.io.config import read_toml  # noqa: E402
from ldem.run.execute import prepare  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def parse():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--config", default=str(ROOT / "configs" / "three_point_bending.toml"))
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--top", type=int, default=15, help="rows of the exclusive table")
    return p.parse_args()


class Compiles(event.Listener):
    """Listener of Numba's compile events: total and exclusive seconds per function."""

    def __init__(self):
        self.total, self.exclusive, self.count, self.stack = defaultdict(float), defaultdict(float), Counter(), []
        self.signatures = Counter()

    def on_start(self, e):
        self.stack.append([time.perf_counter(), 0.0])

    def on_end(self, e):
        t0, children = self.stack.pop()
        seconds = time.perf_counter() - t0
        f = e.data["dispatcher"].py_func
        name = f"{f.__module__}.{f.__qualname__}"
        self.exclusive[name] += seconds - children
        self.signatures[name] += 1
        if self.stack:
            self.stack[-1][1] += seconds
        else:
            self.total[name] += seconds
            self.count[name] += 1


def main():
    args = parse()
    listener = Compiles()
    event.register("numba:compile", listener)
    t0 = time.perf_counter()
    prep = prepare(read_toml(args.config))
    t1 = time.perf_counter()
    run(prep.model, replace(prep.settings, t_end=args.steps * prep.dt, progress=False),
        dt_report=(prep.dt, prep.dt_report))
    t2 = time.perf_counter()
    total = sum(listener.total.values())
    print(f"{Path(args.config).name}: prepare {t1 - t0:.1f} s, {args.steps} steps {t2 - t1:.1f} s; "
          f"compiling {total:.1f} s in {sum(listener.count.values())} top-level compilations; "
          f"load average {os.getloadavg()[0]:.2f}")
    print()
    print("| kernel (top level) | compile [s] |")
    print("|---|---|")
    for name, s in sorted(listener.total.items(), key=lambda kv: -kv[1]):
        print(f"| {name} | {s:.1f} |")
    print()
    print("| function | exclusive compile [s] | signatures |")
    print("|---|---|---|")
    for name, s in sorted(listener.exclusive.items(), key=lambda kv: -kv[1])[:args.top]:
        print(f"| {name} | {s:.1f} | {listener.signatures[name]} |")


if __name__ == "__main__":
    sys.exit(main())
