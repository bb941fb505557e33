"""One thread or two: the wall time per step of lattice models of growing size on 1 and 2
threads, taken in turn (ldem.dynamics.step.advance, the compiled driver), and the size below
which one thread is faster: the threshold of ldem.dynamics.threads (docs/performance.md,
"Threads").

    python benchmarks/bench_threads.py [--steps 400] [--repeats 5]

A step on two threads waits for both at its end (one parallel region per step); a small model's
step is short, so a thread that the machine's other work delays costs more than the second
thread gains. Run it on the machine in its usual state (quiet, and with other jobs running).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_lattice import Driver, build  # noqa: E402

from ldem.dynamics.threads import ONE_THREAD_BELOW, model_size  # noqa: E402
from ldem.dynamics.timestep import critical_time_step  # noqa: E402

SHAPES = [(20, 4, 1), (50, 5, 1), (100, 10, 1), (150, 10, 1), (300, 10, 1), (300, 20, 1), (300, 40, 2)]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}, cpus {os.cpu_count()}; steps {args.steps}, best of {args.repeats}; "
          f"ldem.dynamics.threads.ONE_THREAD_BELOW = {ONE_THREAD_BELOW:,}")
    print()
    print("| lattice | size (bars + hexahedra) | 1 thread us / step | 2 threads us / step | speed-up |")
    print("|---|---|---|---|---|")
    for shape in SHAPES:
        model = build(shape)
        dt = 0.9 * critical_time_step(model).dt_critical
        drivers = {}
        for nt in (1, 2):
            numba.set_num_threads(nt)
            drivers[nt] = Driver(model, dt, 3e3)
        best = {1: np.inf, 2: np.inf}
        for _ in range(args.repeats):
            for nt, drv in drivers.items():
                numba.set_num_threads(nt)
                t0 = time.perf_counter()
                drv(args.steps)
                best[nt] = min(best[nt], (time.perf_counter() - t0) / args.steps)
        print(f"| {shape} | {model_size(model):,} | {best[1] * 1e6:.1f} | {best[2] * 1e6:.1f} | "
              f"{best[1] / best[2]:.2f} |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
