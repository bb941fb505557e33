"""Cost and memory of a LDEM-only step against the size of the lattice: time per bar-step of
the compiled driver (ldem.dynamics.step.advance) on 1 and 2 threads, beside the reference loop
of benchmarks/bench_lattice.py on the same lattice, and the peak memory per bar of a process
that builds the model and steps it (one subprocess per size, so each RSS is its own).

Default sizes: (300, 20, 1), (300, 100, 2) and (300, 100, 10) modules of the core material,
about 10^5, 10^6 and 4.5 x 10^6 bars (issue 13: plan a width-resolved 3D panel).

    python benchmarks/bench_scaling.py [--shapes 300x20x1,300x100x2,300x100x10] [--steps 50]

Results and their reading: docs/performance.md, "Scaling with size".
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def one(shape, steps: int) -> dict:
    """Build, then time ``steps`` driver steps on 1 and 2 threads and the reference loop."""
    sys.path.insert(0, str(HERE))
    import numba

    from bench_lattice import Driver, Reference, build
    from ldem.dynamics.timestep import critical_time_step

    t0 = time.perf_counter()
    model = build(shape)
    dt = 0.9 * critical_time_step(model).dt_critical
    out = {"shape": shape, "bars": int(model.bars.n_bars), "nodes": int(model.n_nodes),
           "build_s": time.perf_counter() - t0}
    alpha = 2 * 0.05 * 2 * 3.141592653589793 * 5e3   # as bench_lattice.py: 5 % at 5 kHz
    for threads in (1, 2):
        numba.set_num_threads(threads)
        drv = Driver(model, dt, alpha)
        best = min(_timed(drv, steps) for _ in range(2))
        out[f"driver_{threads}"] = best / steps / model.bars.n_bars * 1e9
    numba.set_num_threads(1)
    ref = Reference(model, dt, alpha)
    out["reference"] = min(_timed(ref, steps) for _ in range(2)) / steps / model.bars.n_bars * 1e9
    out["rss_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def _timed(fn, n) -> float:
    t0 = time.perf_counter()
    fn(n)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", default="300x20x1,300x100x2,300x100x10")
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--one", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(one(tuple(int(v) for v in args.one.split("x")), args.steps)))
        return 0
    print(f"load average {os.getloadavg()[0]:.2f}, cpus {os.cpu_count()}, {args.steps} steps, best of 2")
    print()
    print("| lattice | bars | nodes | build [s] | driver 1 thread [ns / bar-step] | 2 threads | "
          "reference loop [ns / bar-step] | ratio 1 thread / reference | peak RSS [MB] | RSS per bar [B] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for s in args.shapes.split(","):
        done = subprocess.run([sys.executable, __file__, "--one", s, "--steps", str(args.steps)],
                              capture_output=True, text=True)
        if done.returncode != 0:
            print(f"| {s} | failed: {done.stderr.strip().splitlines()[-1] if done.stderr else done.returncode} |")
            continue
        r = json.loads(done.stdout.strip().splitlines()[-1])
        print(f"| {tuple(r['shape'])} | {r['bars']:,} | {r['nodes']:,} | {r['build_s']:.1f} | {r['driver_1']:.2f} | "
              f"{r['driver_2']:.2f} | {r['reference']:.2f} | {r['driver_1'] / r['reference']:.2f} | "
              f"{r['rss_MB']:.0f} | {r['rss_MB'] * 2**20 / r['bars']:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
