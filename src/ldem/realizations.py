"""Several realisations of the random field of one config (the paper's NT1-NT3, NF1-NF6).

Each seed runs into DIR/seed_<n>; DIR/realizations.csv holds one row per realisation and the
console shows peak load and maximum deflection per realisation, their mean +- standard
deviation, and the errors against the tests and the paper's simulations.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ldem.runner import execute, prepare, with_overrides

COLUMNS = ["seed", "peak_load_kN", "max_deflection_mm", "displacement_at_peak_mm",
           "initial_stiffness_N_per_mm", "n_broken_bars", "energy_balance_error", "wall_time_s",
           "completed", "failure_mode"]


def references(summary: dict) -> dict:
    """Reference means {name: (peak load kN, max deflection mm)} for this kind of run."""
    from ldem.scenarios import sandwich_post as sp
    kind = summary.get("scenario")
    if kind == "three_point":
        return {"tests T1-T3": tuple(sp.TEST_MEANS_3PB.values()), "paper NT1-NT3": tuple(sp.PAPER_NT_MEANS.values())}
    if kind == "four_point":
        return {"paper NF1-NF3 (model A)": tuple(sp.PAPER_NF_A_MEANS.values()),
                "paper NF4-NF6 (model B)": tuple(sp.PAPER_NF_B_MEANS.values())}
    return {}


def run_realizations(data: dict, out_dir, seeds, progress=False) -> list[dict]:
    """Run ``data`` once per seed; write realizations.csv and print the comparison table."""
    out = Path(out_dir)
    preps = [prepare(with_overrides(data, s), progress) for s in seeds]   # validate all first
    rows = []
    for seed, prep in zip(seeds, preps):
        s = execute(prep, out / f"seed_{seed}")
        rows.append({k: s.get(k) for k in COLUMNS} | {"seed": seed})
        if rows[-1]["peak_load_kN"] is None:
            rows[-1]["peak_load_kN"] = s["peak_load_N"] / 1e3
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "realizations.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    print(table(rows, references(s)))
    print(f"realizations: {out / 'realizations.csv'}")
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
