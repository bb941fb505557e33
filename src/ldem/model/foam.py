"""Which hexahedra are crushable foam, and their data (ldem.kernels.foam; docs/elements.md).

A hexahedron is crushable when its material has ``sigma_c`` and its formulation is
``one_point``: the foam's stress lives at the element centre, where the one-point element
has its only stress. Tension cut-off sigma_t: the material's tensile strength sigma_p if it
has one, else sigma_c.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class FoamData:
    """The crushable one-point hexahedra (n_f of them), per element.

    ids (n_f,) int64 into the HexSet; nodes (n_f, 8) int64; b (n_f, 8, 3) [1/m] one-point
    gradients; volume (n_f,) [m^3]; elastic (n_f, 4): lambda, mu, E [Pa], nu [-]; strength
    (n_f, 3): sigma_c, sigma_t [Pa], densification volumetric strain eps_D [-] (inf: none).
    """

    ids: np.ndarray
    nodes: np.ndarray
    b: np.ndarray
    volume: np.ndarray
    elastic: np.ndarray
    strength: np.ndarray

    @property
    def n_foam(self) -> int:
        return len(self.ids)

    def kernel_args(self) -> tuple:
        return self.nodes, self.b, self.volume, self.elastic, self.strength


def crushable(material) -> bool:
    return getattr(material, "sigma_c", None) is not None


def foam_data(hexes, materials) -> FoamData | None:
    """The FoamData of the one-point hexahedra of crushable materials; None if there are none."""
    if not hexes.n_hex:
        return None
    mat_ok = np.array([crushable(m) for m in materials], bool)
    ids = np.flatnonzero(hexes.one_point & mat_ok[hexes.material_id])
    if not len(ids):
        return None
    mats = [materials[i] for i in hexes.material_id[ids]]
    E = np.array([m.E for m in mats])
    nu = np.array([m.nu for m in mats])
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    sig_c = np.array([m.sigma_c for m in mats], float)
    sig_t = np.array([m.sigma_p if m.sigma_p is not None else m.sigma_c for m in mats], float)
    eps_d = np.array([np.inf if m.densification_strain is None else m.densification_strain for m in mats])
    t = hexes.type_id[ids]
    p = hexes.point
    return FoamData(ids=ids, nodes=np.ascontiguousarray(hexes.nodes[ids]), b=np.ascontiguousarray(p.b[t]),
                    volume=np.ascontiguousarray(p.volume[t]), elastic=np.column_stack([lam, mu, E, nu]),
                    strength=np.column_stack([sig_c, sig_t, eps_d]))
