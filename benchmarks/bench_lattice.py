"""Cost of a LDEM-only explicit step in ns per bar-step, beside a minimal reference loop of the
same lattice measured in the same run (targets: <= 7 ns on one thread, goal 4; <= 4 on two).

ldem: ``ldem.dynamics.solver.run`` with one output at the end (its time-step setup excluded):
the steps in compiled stretches (ldem.kernels.driver: per step one parallel region with the bar
forces, the leapfrog with mass-proportional damping, the constrained DOFs and the energy
terms), plus the Python around them; and the driver alone (ldem.dynamics.step.advance).
The reference: a Numba loop written here, linear springs k (l - L0) on the same bars and the
leapfrog on the same nodes with the same supports (one square root and one division per bar,
no history, no energies, one thread): the best that a plain pair-force step does on this
machine. On a shared machine read the ratio of the two, measured back to back.

Lattices of the paper: (300, 10, 1) modules (45,621 bars, Section 5.1.1) and (300, 20, 1)
(90,641 bars, Section 5.2), core material, left end held, right end pulled, 5 % damping.
Results and their discussion: docs/performance.md, "Lattice step".

    python benchmarks/bench_lattice.py [--steps 2000] [--repeats 5] [--threads 1 2] [--shapes 300x10x1,300x20x1]

Wall times are the best of ``--repeats``; "CPU" is the process CPU time of run() (all
threads). About a minute.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time

import numba
import numba as nb
import numpy as np

from ldem.dynamics.solver import SolverSettings, run
from ldem.dynamics.state import State
from ldem.dynamics.step import Workspace, advance
from ldem.dynamics.timestep import critical_time_step

TARGET, GOAL = 7.0, 4.0  # ns per bar-step, one thread
DAMPING_ALPHA = 2 * 0.05 * 2 * np.pi * 5e3   # mass-proportional damping [1/s]: 5 % at 5 kHz


def parse():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--shapes", default="300x10x1,300x20x1")
    return p.parse_args()


def build(shape, L=1e-3, pkg="ldem"):
    """The lattice of ``shape`` modules of size L [m], core material, left end held, right end
    pulled by 1 %, built with package ``pkg`` (benchmarks/bench_commits.py: another commit's)."""
    M = importlib.import_module(pkg + ".model")
    lat = M.cubic_lattice(shape, L)
    core = M.preset("core")
    bars = M.lattice_bars(lat, np.zeros(lat.n_cells, np.int64), (core,))
    ext = shape[0] * L
    sets = dict(left=M.Box((None, None, None), (0.0, None, None)),
                right=M.Box((ext, None, None), (None, None, None)))
    cons = (M.Constraint("fix", "left", (0, 1, 2)),
            M.Constraint("pull", "right", (0,), displacement=0.01 * ext, ramp=M.Ramp("smoothstep", 1.0)))
    load = importlib.import_module(pkg + ".model.boundary").LoadMeasure("pull")
    return M.assemble(M.Parts((core,), M.LatticePart(lat.X, lat.node_mass(core.rho), bars)),
                      bcs=M.BoundaryConditions(sets, cons, load=load))


@nb.njit(cache=True, fastmath={"contract"}, error_model="numpy")
def reference_loop(x, v, f, bars, k, L0, inv_mass, free, dt, c1, n_steps):
    """n_steps of linear springs k (l - L0) on ``bars`` and the damped leapfrog on every node."""
    for _ in range(n_steps):
        for j in range(bars.shape[0]):
            a, b = bars[j, 0], bars[j, 1]
            dx = x[b, 0] - x[a, 0]
            dy = x[b, 1] - x[a, 1]
            dz = x[b, 2] - x[a, 2]
            length = np.sqrt(dx * dx + dy * dy + dz * dz)
            g = k[j] * (length - L0[j]) / length
            f[a, 0] += g * dx
            f[a, 1] += g * dy
            f[a, 2] += g * dz
            f[b, 0] -= g * dx
            f[b, 1] -= g * dy
            f[b, 2] -= g * dz
        for i in range(x.shape[0]):
            w = dt * inv_mass[i]
            for d in range(3):
                v[i, d] = (c1 * v[i, d] + w * f[i, d]) * free[i, d]
                x[i, d] += dt * v[i, d]
                f[i, d] = 0.0


class Reference:
    """:func:`reference_loop` on the model's bars and nodes (stretched 0.1 %: loaded springs)."""

    def __init__(self, model, dt, alpha):
        b = model.bars
        work = Workspace.of(model, 1)
        self.free = np.ones((model.n_nodes, 3))
        for d in range(3):
            self.free[work.fixed & (1 << d) != 0, d] = 0.0
        self.x, self.v, self.f = model.X.copy(), np.zeros((model.n_nodes, 3)), np.zeros((model.n_nodes, 3))
        self.x[:, 0] *= 1.001
        self.bars, self.k, self.L0, self.inv_m = b.nodes.astype(np.uint32), b.EA / b.L0, b.L0, work.inv_mass
        self.dt, self.c1 = dt, (1 - 0.5 * alpha * dt) / (1 + 0.5 * alpha * dt)
        self(2)

    def __call__(self, n):
        reference_loop(self.x, self.v, self.f, self.bars, self.k, self.L0, self.inv_m, self.free, self.dt, self.c1, n)


class Driver:
    """n steps of ldem.dynamics.step.advance (the compiled driver) on the model."""

    def __init__(self, model, dt, alpha):
        self.model, self.dt, self.alpha = model, dt, alpha
        self.work, self.state = Workspace.of(model), State.initial(model)
        self(2)

    def __call__(self, n):
        advance(self.model, self.state, self.dt, n, self.work, alpha=self.alpha)


class Run:
    """run() for n steps and one output at the end (its time-step setup excluded)."""

    def __init__(self, model, dt, alpha, report):
        self.model, self.dt, self.alpha, self.report = model, dt, alpha, report
        self(2)

    def __call__(self, n):
        run(self.model, SolverSettings(t_end=n * self.dt, dt=self.dt, damping_alpha=self.alpha,
                                       output_interval=10 * n), dt_report=(self.dt, self.report))


def best_times(cases: dict, n, repeats) -> dict:
    """{name: (best wall [s], best process CPU [s])} of n steps, the cases taken in turn in each
    repeat (so that a slow spell of the shared machine hits all of them)."""
    best = {k: (np.inf, np.inf) for k in cases}
    for _ in range(repeats):
        for name, fn in cases.items():
            t0, c0 = time.perf_counter(), time.process_time()
            fn(n)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            best[name] = (min(best[name][0], wall), min(best[name][1], cpu))
    return best


def main():
    args = parse()
    shapes = [tuple(int(v) for v in s.split("x")) for s in args.shapes.split(",")]
    print(f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY')}  GOMP_SPINCOUNT={os.environ.get('GOMP_SPINCOUNT')}  "
          f"numba {numba.__version__} ({numba.config.THREADING_LAYER})  cpus {os.cpu_count()}  "
          f"load average {os.getloadavg()[0]:.2f}  steps {args.steps}  best of {args.repeats}")
    print()
    print("| lattice | bars | threads | run() ns / bar-step | CPU ns / bar-step | driver ns / bar-step | "
          "reference loop (1 thread) | ratio run() / reference | target 7 (1 thread), 4 (2) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for shape in shapes:
        model = build(shape)
        report = critical_time_step(model)
        dt = 0.9 * report.dt_critical
        alpha = DAMPING_ALPHA
        nb_, n = model.bars.n_bars, args.steps
        ns = lambda t: t / (n * nb_) * 1e9   # noqa: E731
        for threads in args.threads:
            numba.set_num_threads(threads)
            cases = dict(run=Run(model, dt, alpha, report), driver=Driver(model, dt, alpha),
                         reference=Reference(model, dt, alpha))
            t = best_times(cases, n, args.repeats)
            target = TARGET if threads == 1 else GOAL
            t_run = t["run"][0]
            verdict = "goal" if threads == 1 and ns(t_run) <= GOAL else ("ok" if ns(t_run) <= target else "over")
            print(f"| {shape} | {nb_:,} | {threads} | {ns(t_run):.2f} | {ns(t['run'][1]):.2f} | "
                  f"{ns(t['driver'][0]):.2f} | {ns(t['reference'][0]):.2f} | {t_run / t['reference'][0]:.2f} | "
                  f"{verdict} |", flush=True)

if __name__ == "__main__":
    sys.exit(main())
