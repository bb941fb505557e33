"""Several realisations of the random field of one config (the paper's NT1-NT3, NF1-NF6).

Each seed runs into DIR/seed_<n>; DIR/realizations.csv holds one row per realisation,
DIR/statistics.{json,md} and histogram.png their statistics (the table of ldem.run.statistics
that sweeps write too), and the console shows peak load and maximum deflection per
realisation, their mean +- standard deviation, and the errors against the paper's results.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from ldem.io.atomic import write_text
from ldem.run.execute import execute, prepare, with_overrides
from ldem.run.folders import check_out_dir, clear_run_files
from ldem.run.statistics import write_statistics
from ldem.scenarios.sandwich.references import reference_means

COLUMNS = ["seed", "peak_load_kN", "max_deflection_mm", "displacement_at_peak_mm",
           "initial_stiffness_N_per_mm", "n_broken_bars", "energy_balance_error", "wall_time_s",
           "completed", "failure_mode"]


def run_realizations(data: dict, out_dir, seeds, progress=False, resume=False, force=False,
                     checkpoint_every_steps=None, checkpoint_every_s=None, threads=None) -> list[dict]:
    """Run ``data`` once per seed into ``out_dir/seed_<n>``; write realizations.csv and the
    statistics, print the table. resume : each seed folder continues from its checkpoint (a
    finished seed is not run again); force : replace earlier runs; the checkpoint options are
    those of :func:`ldem.run.execute.execute`, for every seed, and so is threads."""
    out = check_out_dir(out_dir, resume, force)
    for seed in seeds:
        check_out_dir(out / f"seed_{seed}", resume, force, key=f"--out (seed {seed})")
    preps = [prepare(with_overrides(data, s), progress) for s in seeds]   # validate all first
    if force and not resume:
        clear_run_files(out)
    rows, kind = [], None
    for seed, prep in zip(seeds, preps):
        s = execute(prep, out / f"seed_{seed}", resume=resume, force=force,
                    checkpoint_every_steps=checkpoint_every_steps, checkpoint_every_s=checkpoint_every_s,
                    threads=threads)
        row = {k: s.get(k) for k in COLUMNS} | {"seed": seed}
        if row["peak_load_kN"] is None:
            row["peak_load_kN"] = s["peak_load_N"] / 1e3
        if row["displacement_at_peak_mm"] is None:
            row["displacement_at_peak_mm"] = s["displacement_at_peak_m"] * 1e3
        rows.append(row)
        kind = s.get("scenario")
    text = io.StringIO()
    w = csv.DictWriter(text, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    write_text(out / "realizations.csv", text.getvalue())
    quantities = [q for q in ("peak_load_kN", "max_deflection_mm", "displacement_at_peak_mm")
                  if any(r.get(q) is not None for r in rows)]
    write_statistics(out, rows, quantities, title="Realisations")
    print(table(rows, reference_means(kind)))
    print(f"realizations: {out / 'realizations.csv'}  statistics: {out / 'statistics.md'}")
    return rows


def table(rows, refs) -> str:
    """Console table: per realisation, mean +- std, and errors vs the reference means."""
    P = np.array([r["peak_load_kN"] for r in rows], float)
    D = np.array([r["max_deflection_mm"] if r["max_deflection_mm"] is not None else np.nan for r in rows], float)
    lines = [f"{'seed':>6} {'peak load [kN]':>15} {'max deflection [mm]':>20}"]
    lines += [f"{r['seed']:>6} {p:>15.3f} {d:>20.2f}" for r, p, d in zip(rows, P, D)]
    sd = (lambda a: np.std(a, ddof=1) if len(a) > 1 else 0.0)
    D_mean = float(np.mean(D[np.isfinite(D)])) if np.isfinite(D).any() else float("nan")   # none: no gauge
    lines.append(f"{'mean':>6} {P.mean():>9.3f} +- {sd(P):.3f} {D_mean:>13.2f} +- {sd(D):.2f}")
    for name, (p_ref, d_ref) in refs.items():
        lines.append(f"  vs {name} ({p_ref:.2f} kN, {d_ref:.2f} mm): "
                     f"{100 * (P.mean() / p_ref - 1):+.1f} % peak load, {100 * (D_mean / d_ref - 1):+.1f} % deflection")
    return "\n".join(lines)
