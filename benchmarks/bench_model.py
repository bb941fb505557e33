"""Speed of the paper's three-point-bending model (45,621 bars + 10,552 hexahedra), beside a
minimal reference loop of its lattice measured in the same run.

Prints, for 1 and 2 Numba threads: ms per whole step through ldem.dynamics.solver.run with
history output at its default interval (every 500 steps) and with none, the compiled driver
alone (ldem.dynamics.step.advance), the force kernels alone (bars, hexahedra of the vector
and the matrix kernel, and for a crushable lattice the module criterion, ldem.kernels.modules,
on a state where no module crushes), and the reference loop of the same lattice (linear springs and the
leapfrog on the model's nodes, one thread, written in benchmarks/bench_lattice.py); the cost
of the output; the build time of the model (mesh, element types, mass scaling, Lanczos time
step) and the peak memory of the process. Targets (issue 13): <= 1.2 ms per step on one
thread (goal 0.8); peak RSS of a 3PB run below 700 MB (``--memory`` measures a run of
``--memory-steps`` steps in a subprocess: model, time step, Numba's code and the run).

    python benchmarks/bench_model.py [--steps 2000] [--repeats 3] [--config configs/three_point_bending.toml]
    python benchmarks/bench_model.py --memory [--config configs/four_point_bending_B.toml]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np

from ldem.dynamics.solver import SolverSettings, run
from ldem.dynamics.state import State
from ldem.dynamics.step import Workspace, advance, internal_forces
from ldem.io.config import read_toml
from ldem.kernels.bars import bar_forces
from ldem.kernels.hex8 import hex_forces
from ldem.kernels.modules import module_range
from ldem.kernels.onepoint import point_forces
from ldem.run.execute import prepare

sys.path.insert(0, str(Path(__file__).parent))
from bench_lattice import Reference, best_times  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


class Solver:
    """run() of n steps from the model at rest, history every ``interval`` steps (no writer)."""

    def __init__(self, prep, interval):
        self.prep, self.interval = prep, interval
        self(2)

    def __call__(self, n):
        p = self.prep
        s = SolverSettings(t_end=n * p.dt, dt=p.dt, damping_alpha=p.settings.damping_alpha,
                           output_interval=self.interval)
        run(p.model, s, dt_report=(p.dt, p.dt_report))


class Driver:
    def __init__(self, prep):
        self.prep, self.work, self.state = prep, Workspace.of(prep.model), State.initial(prep.model)
        self(2)

    def __call__(self, n):
        p = self.prep
        advance(p.model, self.state, p.dt, n, self.work, alpha=p.settings.damping_alpha)


class Kernel:
    """n calls of one force kernel on the workspace of a strained state."""

    def __init__(self, prep, part):
        m = prep.model
        self.w, st = Workspace.of(m), State.initial(m)
        st.x[:] = m.X * (1 + 1e-4)
        internal_forces(m, st, self.w)
        w = self.w
        ab, table, rec, hist, crush, brk, lo, law = w.bars(m)
        modules = w.modules(m, st)
        calls = dict(bars=lambda: bar_forces(w.xa, ab, table, rec, hist, crush, brk, lo, 0, law, w.f),
                     matrix=lambda: hex_forces(w.xa, *w.matrix_hexes(m), w.f),
                     vector=lambda: point_forces(w.xa, w.va, *w.vector_hexes(m), w.f, w.f_hg),
                     modules=lambda: module_range(w.xa, *modules[:-1], 0, modules[-1][-1]))
        self.call = calls[part]
        self(1)

    def __call__(self, n):
        for _ in range(n):
            self.call()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--config", default=str(ROOT / "configs" / "three_point_bending.toml"))
    ap.add_argument("--memory", action="store_true", help="peak RSS of a short run in a subprocess")
    ap.add_argument("--memory-steps", type=int, default=5000)
    args = ap.parse_args()
    if args.memory:
        return memory(args)
    t0 = time.perf_counter()
    prep = prepare(read_toml(args.config))
    build = time.perf_counter() - t0
    m = prep.model
    b, h = m.bars, m.hexes
    print(f"{Path(args.config).name}: {b.n_bars:,} bars, {h.n_hex:,} hexahedra ({h.K.shape[0]} element types; "
          f"{h.vector_group.n_hex:,} on the vector kernel, {h.matrix_group.n_hex:,} on the matrix kernel), "
          f"{m.n_nodes:,} nodes; dt = {prep.dt:.4g} s; built in {build:.1f} s (mesh, element types, mass "
          f"scaling, time step); load average {os.getloadavg()[0]:.2f}")
    print()
    print(f"{b.n_modules:,} crushable modules (the module criterion)")
    print()
    print("| threads | run() ms / step | CPU ms / step | run(), no output | driver | bars | module criterion (1 "
          "thread) | vector hexes | matrix hexes | reference loop of the lattice (1 thread) | output cost |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    n = args.steps
    for nt in args.threads:
        numba.set_num_threads(nt)
        cases = dict(out=Solver(prep, 500), quiet=Solver(prep, 10 ** 9), driver=Driver(prep),
                     reference=Reference(m, prep.dt, prep.settings.damping_alpha))
        t = best_times(cases, n, args.repeats)
        k = best_times({p: Kernel(prep, p) for p in ("bars", "vector", "matrix", "modules")}, 100, args.repeats)
        ms = lambda s, steps=n: 1e3 * s / steps  # noqa: E731
        print(f"| {nt} | {ms(t['out'][0]):.3f} | {ms(t['out'][1]):.3f} | {ms(t['quiet'][0]):.3f} | "
              f"{ms(t['driver'][0]):.3f} | "
              f"{ms(k['bars'][0], 100):.3f} | {ms(k['modules'][0], 100):.3f} | "
              f"{ms(k['vector'][0], 100):.3f} | {ms(k['matrix'][0], 100):.3f} | "
              f"{ms(t['reference'][0]):.3f} | {100 * (t['out'][0] / t['quiet'][0] - 1):.1f} % |", flush=True)
    print()
    print(f"targets: <= 1.2 ms per step on one thread (goal 0.8); peak memory (max RSS) of this process "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


MEMORY_RUN = """
import resource, sys, time
from ldem.io.config import read_toml
from ldem.run.execute import prepare
from ldem.dynamics.solver import run
from dataclasses import replace
t0 = time.perf_counter()
prep = prepare(read_toml(sys.argv[1]))
t1 = time.perf_counter()
s = replace(prep.settings, t_end=int(sys.argv[2]) * prep.dt, progress=False)
run(prep.model, s, dt_report=(prep.dt, prep.dt_report))
print(f"build {t1 - t0:.1f} s, {sys.argv[2]} steps {time.perf_counter() - t1:.1f} s, "
      f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
"""


def memory(args) -> int:
    """Peak RSS of prepare() and a run of ``--memory-steps`` steps, in a fresh process."""
    out = subprocess.run([sys.executable, "-c", MEMORY_RUN, args.config, str(args.memory_steps)], check=True,
                         capture_output=True, text=True)
    print(f"{Path(args.config).name}: {out.stdout.strip()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
