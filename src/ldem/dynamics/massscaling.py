"""Selective mass scaling to a target time step (as LS-DYNA's DT2MS).

Mass is added only at nodes whose local stability estimate is below the target. The local
estimate of node i is the Gershgorin row sum r_i = max over its DOFs of sum_j |K_ij| over m_i,
an upper bound of the model's omega_max^2. Requiring c r_i / m_i <= omega_req^2 with c = 1
would guarantee the step but add too much mass (the bound is loose by about 2.6 for the cubic
lattice); c is therefore lowered by bisection, each trial checked against the true largest
eigenvalue, to the smallest mass that still gives the target step.
"""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np

from ldem.dynamics.statics import free_dofs, stiffness_matrix
from ldem.dynamics.timestep import largest_eigenvalue
from ldem.model.mesh import lumped_masses

log = logging.getLogger(__name__)


def part_masses(model) -> dict[str, np.ndarray]:
    """Nodal mass of each part [kg]: 'lattice' and one per hex material."""
    parts = {}
    h = model.hexes
    hex_total = np.zeros(model.n_nodes)
    for i in np.unique(h.material_id):
        sel = h.material_id == i
        m = lumped_masses(model.X, h.nodes[sel], np.full(int(sel.sum()), model.materials[i].rho))
        m = np.resize(m, model.n_nodes) if len(m) != model.n_nodes else m
        parts[f"hex {model.materials[i].name}"] = m
        hex_total += m
    if model.bars.n_bars:
        parts["lattice"] = np.clip(model.mass - hex_total, 0.0, None)
    return parts


def _row_sums(model, K) -> np.ndarray:
    rows = np.asarray(abs(K).sum(axis=1)).ravel().reshape(-1, 3)
    rows = np.where(free_dofs(model).reshape(-1, 3), rows, 0.0)
    return rows.max(axis=1)


def mass_scale(model, dt_required: float, iterations: int = 5):
    """A model whose critical step is at least ``dt_required`` [s], and a report of the added mass.

    Returns (model, report); report holds the target, the mass added per part and overall
    in kg and per cent, and the critical step reached. The stiffness is assembled once; each
    trial of the bisection starts its Lanczos iteration from the mode of the trial before (the
    trials differ by a scaling of some masses: their highest modes are close), which takes a
    few tens of iterations instead of hundreds; the accepted trial's eigenvalue is the one
    reported.
    """
    lam_req = (2.0 / dt_required) ** 2
    K = stiffness_matrix(model)
    lam0, mode = largest_eigenvalue(model, vector=True, matrix=K)
    if lam0 <= lam_req:
        return model, dict(target_critical_dt_s=dt_required, added_mass_kg=0.0, added_mass_percent=0.0,
                           per_part={}, critical_dt_s=2.0 / np.sqrt(lam0))
    rows = _row_sums(model, K)

    def scaled(c):
        return np.maximum(model.mass, c * rows / lam_req)

    lo, hi = 0.0, 1.0          # c = 1 is safe by Gershgorin's theorem
    m_hi, lam_hi = scaled(hi), None
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        m_mid = scaled(mid)
        lam, mode = largest_eigenvalue(model, m_mid, vector=True, matrix=K, start=mode)
        if lam <= lam_req * 1.0005:
            hi, m_hi, lam_hi = mid, m_mid, lam
        else:
            lo = mid
    new = replace(model, mass=m_hi)
    if lam_hi is None:
        lam_hi = largest_eigenvalue(new, matrix=K, start=mode)
    added = m_hi - model.mass
    per_part = {}
    for name, m in part_masses(model).items():
        share = np.divide(m, model.mass, out=np.zeros_like(m), where=model.mass > 0)
        a = float((added * share).sum())
        per_part[name] = dict(mass_kg=float(m.sum()), added_kg=a, added_percent=100 * a / max(m.sum(), 1e-300))
    total = float(model.mass.sum())
    report = dict(target_critical_dt_s=dt_required, added_mass_kg=float(added.sum()),
                  added_mass_percent=100 * float(added.sum()) / total, per_part=per_part,
                  critical_dt_s=2.0 / np.sqrt(lam_hi), gershgorin_factor=hi)
    log.info("mass scaling to a critical step of %.3g s: +%.1f %% mass", dt_required, report["added_mass_percent"])
    return new, report
