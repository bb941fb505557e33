"""``ldem demo``: the README's main job.

A reduced three-point-bending run of the paper's sandwich panel (modules of 2 mm, a lattice of
100 x 5 x 1 modules, a coarser mesh; configs/demo_three_point_bending.toml) that finishes in
about two minutes on 2 cores, and prints where its curve, broken-bar map and summary went.
"""

from __future__ import annotations

from pathlib import Path

from ldem.errors import InputError
from ldem.run.execute import run_file
from ldem.scenarios.sandwich.references import reference_means

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
DEMO = "demo_three_point_bending.toml"


def demo_config() -> Path:
    """Path of the demo's config in the source tree."""
    path = CONFIGS / DEMO
    if not path.is_file():
        raise InputError([f"demo config {path}: not found (ldem demo runs from a source checkout, "
                          "installed with `pip install -e .`)"])
    return path


def run_demo(out_dir, quiet=False, threads=None) -> dict:
    """Run the demo into ``out_dir`` and print where the results are (threads: Numba threads,
    None: ldem.dynamics.threads.default_threads)."""
    out = Path(out_dir)
    s = run_file(demo_config(), out, progress=not quiet, force=True, threads=threads)   # replaces the last demo
    P, d = reference_means("three_point")["tests T1-T3"]
    print(f"demo: three-point bending of a sandwich panel (reduced), {s['n_bars']} bars, {s['n_hex']} hexes")
    print(f"  peak load {s['peak_load_kN']:.2f} kN at d = {s['max_deflection_mm']:.1f} mm "
          f"(tests T1-T3: {P:.2f} kN at {d:.2f} mm), {s['n_broken_bars']} broken bars, "
          f"wall time {s['wall_time_s']:.0f} s")
    print(f"  failure mode: {s['failure_mode']}")
    print(f"  the peak is {100 * (s['peak_load_kN'] / P - 1):+.0f} % of the tests': this is the perfect panel of the "
          "paper's inputs, with skins exact in bending and a bonded pad; docs/validation.md measures why it "
          "carries more than the tests (and the paper's LS-DYNA model)")
    for name in ("load_deflection.png", "broken_bars.png", "deformed_shape.png", "summary.json", "history.csv"):
        print(f"  {name:<22s} {out / name}")
    return s
