"""Lattice bars in model node ids, and the bar law of each bar from its material (Section 2).

A bar takes the material of the weakest module that shares it (the largest 1 / eps_p), the
axial stiffness EA of its modules (edges in parallel, centre links in series, eqs. 1-2) and
the strains eps_p, eps_u of eqs. 12-13 from its own G_f (a random field, or the mean), and,
when its material has a crushing stress sigma_c, the compressive yield strain eps_c of its kind
(ldem.model.materials.crushing_strains) and the densification strain of its material. A
crushable module's diagonals also crush by the module's principal stresses (the module criterion,
docs/calibration.md; the modules are described by :class:`CrushableModules`).
"""

from __future__ import annotations

import logging
import zlib
from dataclasses import dataclass

import numpy as np

from ldem.kernels.bars import bar_data
from ldem.model.lattice import DIAG, EDGE, Lattice
from ldem.model.materials import DIAGONAL, NU_RANGE, BarLaw, bar_strains, calibrate, crushing_strains, normal_area

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class CrushableModules:
    """The crushable modules of a lattice, for the module criterion (ldem.kernels.modules;
    docs/calibration.md, "The module criterion"). SI units; n modules.

    diagonals (n, 8) int64: the bar ids of each module's diagonals; normals (n, 18) int64: the
    bar ids of its 12 edges and 6 centre links (-1 where the body's face has no link); share
    (n, 18) [-]: the module's share of each normal bar's force (an edge E A_n / 4 over the
    bar's EA, a link 1/2: half of its length); volume (n,) [m^3]; sigma_c (n,) [Pa]: the
    crushing stress, the cap of each principal stress; eps_c (n,) [-]: the diagonals' strain
    at sigma_c in uniaxial stress along a lattice axis (eps_c,d, what the LS-DYNA export writes).
    """

    diagonals: np.ndarray
    normals: np.ndarray
    share: np.ndarray
    volume: np.ndarray
    sigma_c: np.ndarray
    eps_c: np.ndarray

    @property
    def n_modules(self) -> int:
        return len(self.sigma_c)


@dataclass(frozen=True, eq=False)
class BarSet:
    """Lattice bars (SI units).

    nodes (n_bars, 2) int64 node ids; L0 [m], EA [N], eps_p, eps_u [-] each (n_bars,);
    kind (n_bars,) int8 (0 normal, 1 diagonal); material_id (n_bars,) int32 (the governing
    material); Gf (n_bars,) [J/m^2] the fracture energy of each bar; law: the bar law;
    eps_c, eps_d (n_bars,) [-] the compressive yield and densification strains of each bar
    on its own (inf: none), or None when no bar crushes (the law is linear in compression);
    modules: the crushable modules of the module criterion, or None.
    """

    nodes: np.ndarray
    L0: np.ndarray
    EA: np.ndarray
    eps_p: np.ndarray
    eps_u: np.ndarray
    kind: np.ndarray
    material_id: np.ndarray
    Gf: np.ndarray
    law: BarLaw = BarLaw.RESIDUAL
    eps_c: np.ndarray | None = None
    eps_d: np.ndarray | None = None
    modules: CrushableModules | None = None

    @property
    def n_bars(self) -> int:
        return len(self.nodes)

    @property
    def n_modules(self) -> int:
        """The number of crushable modules (the module criterion)."""
        return 0 if self.modules is None else self.modules.n_modules

    def eps_c_uniaxial(self) -> np.ndarray | None:
        """(n_bars,) [-] each bar's yield strain of uniaxial stress along a lattice axis, where
        all diagonals of a module shorten alike: eps_c, and for a crushable module's diagonals
        the module's eps_c,d; None when no bar crushes."""
        if self.eps_c is None:
            return None
        out = np.array(self.eps_c, float)
        if self.n_modules:
            out[self.modules.diagonals] = self.modules.eps_c[:, None]
        return out

    @property
    def crushes(self) -> bool:
        """True when some bar has a compressive plateau (the kernel then keeps eps_crush)."""
        return self.eps_c is not None

    @staticmethod
    def empty() -> "BarSet":
        z = np.zeros(0)
        return BarSet(np.zeros((0, 2), np.int64), z, z, z, z, np.zeros(0, np.int8), np.zeros(0, np.int32), z)

    def kernel_data(self) -> tuple:
        """What the force kernel reads (ldem.kernels.bars.bar_data): (table (n_kinds, 5),
        kind (n_bars,) uint32, rec (n_bars, 2))."""
        return bar_data(self.L0, self.EA, self.eps_p, self.eps_u, self.eps_c, self.eps_d)

    def rupture_energy(self) -> np.ndarray:
        """Energy each bar dissipates when taken to rupture, 0.5 EA eps_p eps_u L0 [J] (eq. 6)."""
        return 0.5 * self.EA * self.eps_p * self.eps_u * self.L0


def governing_cells(lattice: Lattice, cell_material, weakness) -> np.ndarray:
    """Module that sets the strength of each bar: the weakest of the modules sharing it.

    weakness : (n_materials,) key, larger = weaker (e.g. 1/eps_p). (n_bars,) int64.
    """
    cells = lattice.bar_cells
    valid = cells >= 0
    key = np.where(valid, np.asarray(weakness)[cell_material[np.where(valid, cells, 0)]], -np.inf)
    return cells[np.arange(len(cells)), np.argmax(key, axis=1)]


def lattice_bars(lattice: Lattice, cell_material, materials, gf_of_bar=None,
                 fracture_area="legacy", law=BarLaw.RESIDUAL) -> BarSet:
    """Bars of ``lattice`` with a material per module (indices into ``materials``).

    gf_of_bar : optional callable (material index, midpoints (n, 3) [m]) -> G_f [J/m^2], e.g. a
    random field per material; by default every bar takes its material's mean G_f.
    fracture_area : the convention of A*_i ("legacy", "text") or the coefficient c_A of
    A* = c_A L^2 (a number) (ldem.model.materials.fracture_areas).
    """
    cell_material = np.asarray(cell_material, dtype=np.int64)
    cals = {}
    for i in np.unique(cell_material):
        cals[int(i)] = calibrate(materials[i], lattice.spacing, fracture_area=fracture_area, warn=False)
        if not NU_RANGE[0] <= materials[i].nu <= NU_RANGE[1]:
            log.warning("lattice material %r: nu = %g is outside [%g, %g], where the cubic lattice is no longer "
                        "equivalent to the isotropic solid in shear (paper, after eq. 2)", materials[i].name,
                        materials[i].nu, *NU_RANGE)
    weakness = np.zeros(len(materials))
    for i, c in cals.items():
        weakness[i] = 1.0 / c.eps_p
    gov = governing_cells(lattice, cell_material, weakness)
    mat = cell_material[gov]
    E_cell = np.array([m.E for m in materials])[cell_material]
    nu_cell = np.array([m.nu for m in materials])[cell_material]
    EA = lattice.axial_stiffness(E_cell, nu_cell)
    Gf = np.empty(lattice.n_bars)
    eps_p = np.empty(lattice.n_bars)
    eps_u = np.empty(lattice.n_bars)
    mid = lattice.midpoints()
    diag = lattice.bar_kind == DIAGONAL
    crushes = any(materials[i].sigma_c is not None for i in cals)
    eps_c = np.full(lattice.n_bars, np.inf) if crushes else None
    eps_d = np.full(lattice.n_bars, np.inf) if crushes else None
    for i, cal in cals.items():
        sel = mat == i
        Gf[sel] = gf_of_bar(i, mid[sel]) if gf_of_bar is not None else materials[i].Gf
        ratio = np.where(diag[sel], cal.area_ratio_diagonal, cal.area_ratio_normal)
        eps_p[sel], eps_u[sel] = bar_strains(Gf[sel], cal.d_eq, materials[i].E, ratio, lattice.rest_length[sel])
        if crushes and materials[i].sigma_c is not None:
            strains = crushing_strains(materials[i])
            eps_c[sel] = np.where(diag[sel], np.inf, strains.normal)     # diagonals: the module criterion
            if materials[i].densification_strain is not None:
                eps_d[sel] = materials[i].densification_strain
    modules = crushable_modules(lattice, cell_material, materials, EA) if crushes else None
    return BarSet(nodes=lattice.bars.copy(), L0=lattice.rest_length.copy(), EA=EA, eps_p=eps_p,
                  eps_u=eps_u, kind=lattice.bar_kind.copy(), material_id=mat.astype(np.int32),
                  Gf=Gf, law=BarLaw(law), eps_c=eps_c, eps_d=eps_d, modules=modules)


def crushable_modules(lattice: Lattice, cell_material, materials, EA) -> CrushableModules | None:
    """The modules of ``lattice`` whose material has a crushing stress, with their bars and
    shares (:class:`CrushableModules`); EA (n_bars,) [N] the bars' axial stiffness. None when
    no module crushes."""
    sigma = np.array([np.nan if m.sigma_c is None else m.sigma_c for m in materials])[cell_material]
    cells = np.flatnonzero(np.isfinite(sigma))
    if not len(cells):
        return None
    index = np.full(lattice.n_cells, -1, np.int64)
    index[cells] = np.arange(len(cells))
    diag = lattice.bar_type == DIAG
    d_ids = np.flatnonzero(diag)
    d_mod = index[lattice.bar_cells[d_ids, 0]]
    on = d_mod >= 0
    diagonals = d_ids[on][np.argsort(d_mod[on], kind="stable")].reshape(-1, 8)
    n_ids = np.flatnonzero(~diag)
    rows, cols = np.nonzero(lattice.bar_cells[n_ids] >= 0)
    bar, cell = n_ids[rows], lattice.bar_cells[n_ids[rows], cols]
    mod = index[cell]
    keep = mod >= 0
    bar, cell, mod = bar[keep], cell[keep], mod[keep]
    order = np.lexsort((bar, mod))
    bar, cell, mod = bar[order], cell[order], mod[order]
    slot = np.arange(len(mod)) - np.searchsorted(mod, mod)
    normals = np.full((len(cells), 18), -1, np.int64)
    share = np.zeros((len(cells), 18))
    normals[mod, slot] = bar
    E = np.array([m.E for m in materials])[cell_material[cell]]
    nu = np.array([m.nu for m in materials])[cell_material[cell]]
    share[mod, slot] = np.where(lattice.bar_type[bar] == EDGE, E * normal_area(nu, lattice.spacing) / 4.0 / EA[bar],
                                0.5)
    strains = [crushing_strains(m).diagonal if m.sigma_c is not None else np.inf for m in materials]
    return CrushableModules(diagonals=diagonals, normals=normals, share=share,
                            volume=np.full(len(cells), lattice.spacing ** 3), sigma_c=sigma[cells],
                            eps_c=np.asarray(strains, float)[cell_material[cells]])


def field_seed(seed: int, material_name: str) -> int:
    """Seed of the G_f field of one material: the run's seed combined with the material's name,
    so that the same seed gives the same field on any model that has that material."""
    return int((int(seed) * 1_000_003 + zlib.crc32(material_name.encode())) % (2 ** 31 - 1))
