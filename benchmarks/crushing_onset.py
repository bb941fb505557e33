"""Where and at which load the bars of a sandwich panel's crushable lattice first reach their
crushing strains, from the linear elastic solution (bonded load, ldem.dynamics.statics):
normal and diagonal bars apart: a normal bar at its own strain, a diagonal at its module's
criterion (the module's smallest principal stress at -sigma_c; docs/calibration.md, "The module
criterion") (docs/validation.md, "The prediction").

Linear statics scales with the load, so a bar's onset load is P_full eps_c / (-eps), P_full the
load at the config's full displacement and eps the bar's strain there, and a module's
P_full sigma_c / (-sigma_3).

    python benchmarks/crushing_onset.py [CONFIG] [--loads 3 4 5 6 8 10]    (loads in kN)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ldem.dynamics.statics import solve_linear
from ldem.io.config import read_toml
from ldem.kernels.reference import module_stress_ref
from ldem.scenarios.sandwich import parse_params
from ldem.scenarios.sandwich.build import bonded_model, panel_parts

ROOT = Path(__file__).resolve().parents[1]


def onset_loads(config: Path):
    """(params, model, onset load [N] of each bar (inf: never), bar centres (n, 3) [m])."""
    p = parse_params(read_toml(config)["scenario"])
    m = bonded_model(p, panel_parts(p))
    u, R = solve_linear(m)
    P = -R["load"][1] * m.load.scale
    b = m.bars
    x = m.X + u
    eps = np.linalg.norm(x[b.nodes[:, 1]] - x[b.nodes[:, 0]], axis=1) / b.L0 - 1.0
    onset = np.full(len(eps), np.inf)
    ok = np.isfinite(b.eps_c) & (eps < 0)
    onset[ok] = P * b.eps_c[ok] / (-eps[ok])
    if b.n_modules:   # the module criterion: a module's diagonals crush when a principal stress reaches -sigma_c
        cm = b.modules
        s3 = np.linalg.eigvalsh(module_stress_ref(x, m.X, b, np.zeros(b.n_bars), np.zeros(b.n_bars)))[:, 0]
        module = np.where(s3 < 0, P * cm.sigma_c / np.where(s3 < 0, -s3, 1.0), np.inf)
        onset[cm.diagonals] = np.minimum(onset[cm.diagonals], module[:, None])
    return p, m, onset, 0.5 * (m.X[b.nodes[:, 0]] + m.X[b.nodes[:, 1]])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("config", nargs="?", default=str(ROOT / "configs" / "prediction" / "three_point_bending.toml"))
    ap.add_argument("--loads", nargs="+", type=float, default=[3, 4, 5, 6, 8, 10], help="[kN]")
    args = ap.parse_args()
    p, m, onset, c = onset_loads(Path(args.config))
    if m.bars.eps_c is None:
        print("no crushable bars in this model")
        return 0
    print("| bars | first onset [kN] | at x [mm] | depth below the skin [mm] | "
          + " | ".join(f"crushed by {v:g} kN" for v in args.loads) + " |")
    print("|---|---|---|---|" + "---|" * len(args.loads))
    for kind, name in ((0, "normal"), (1, "diagonal")):
        s = (m.bars.kind == kind) & np.isfinite(onset)
        if not s.any():
            continue
        i = int(np.argmin(np.where(s, onset, np.inf)))
        cells = []
        for v in args.loads:
            sel = s & (onset <= v * 1e3)
            cells.append(f"{sel.sum()} (x {c[sel, 0].min() * 1e3:.0f}-{c[sel, 0].max() * 1e3:.0f} mm)" if sel.any()
                         else "0")
        print(f"| {name} | {onset[i] / 1e3:.2f} | {c[i, 0] * 1e3:.1f} | {(p.y_skin_top - c[i, 1]) * 1e3:.2f} | "
              + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
