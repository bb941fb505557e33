"""The model the solver advances: shared nodes, lattice bars, hexahedra, node sets, constraints.

A Model is a frozen description; builders here turn a Lattice (and its materials and random
field) into bars, and merge lattice and mesh nodes that coincide (the paper's CPINTF tie).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ldem.errors import InputError
from ldem.kernels.bars import RESIDUAL
from ldem.lattice import Lattice
from ldem.materials import DIAGONAL, Material, bar_strains, calibrate


@dataclass(frozen=True, eq=False)
class BarSet:
    """Lattice bars in model node ids (SI units).

    nodes (n_bars, 2) int64; L0 [m], EA [N], eps_p, eps_u [-] each (n_bars,); kind (n_bars,) int8
    (0 normal, 1 diagonal); material_id (n_bars,) int32 (the governing material);
    Gf (n_bars,) [J/m^2] the fracture energy of each bar; law 0 residual, 1 damage.
    """

    nodes: np.ndarray
    L0: np.ndarray
    EA: np.ndarray
    eps_p: np.ndarray
    eps_u: np.ndarray
    kind: np.ndarray
    material_id: np.ndarray
    Gf: np.ndarray
    law: int = RESIDUAL

    @property
    def n_bars(self) -> int:
        return len(self.nodes)

    @staticmethod
    def empty() -> "BarSet":
        z = np.zeros(0)
        return BarSet(np.zeros((0, 2), np.int64), z, z, z, z, np.zeros(0, np.int8), np.zeros(0, np.int32), z)

    def rupture_energy(self) -> np.ndarray:
        """Energy each bar dissipates when taken to rupture, 0.5 EA eps_p eps_u L0 [J] (eq. 6)."""
        return 0.5 * self.EA * self.eps_p * self.eps_u * self.L0


@dataclass(frozen=True, eq=False)
class HexSet:
    """Hexahedra in model node ids: nodes (n_hex, 8) int64 (VTK order), material_id (n_hex,),
    type_id (n_hex,) int32 into K, K1 (n_types, 24, 24) [N/m] and dNdX (n_types, 8, 3) [1/m]."""

    nodes: np.ndarray
    material_id: np.ndarray
    type_id: np.ndarray
    K: np.ndarray
    K1: np.ndarray
    dNdX: np.ndarray

    @property
    def n_hex(self) -> int:
        return len(self.nodes)

    @staticmethod
    def empty() -> "HexSet":
        return HexSet(np.zeros((0, 8), np.int64), np.zeros(0, np.int32), np.zeros(0, np.int32),
                      np.zeros((0, 24, 24)), np.zeros((0, 24, 24)), np.zeros((0, 8, 3)))


@dataclass(frozen=True)
class Ramp:
    """Time history of a prescribed displacement, as a fraction of its amplitude.

    kind "smooth_linear": the velocity rises as a half cosine over ``rise_time`` then stays
    constant, reaching 1 at ``duration`` (a displacement-controlled test at constant rate);
    "smoothstep": 10 t^3 - 15 t^4 + 6 t^5 over ``duration`` (zero rate at both ends);
    "linear": t / duration;
    "kinetic": a rate that grows with the displacement, so that the kinetic energy of a
    quasi-static motion stays a fixed fraction of the elastic energy (see ``kinetic_phases``):
    the velocity rises as a half cosine to ``growth_rate * start_fraction``, the displacement
    then grows as exp(growth_rate t) until the rate reaches 1 / ``duration``, which it keeps;
    ``end_time`` is when it reaches 1.
    After ``end_time`` "smoothstep" holds at 1 and the others go on at their last rate (a
    displacement-controlled machine keeps moving).
    """

    kind: str = "smooth_linear"
    duration: float = 1.0
    rise_time: float = 0.0
    growth_rate: float = 0.0      # [1/s], "kinetic" only
    start_fraction: float = 0.0   # [-], "kinetic" only

    KINDS = ("smooth_linear", "smoothstep", "linear", "kinetic")

    def __post_init__(self):
        if self.kind == "kinetic" and not (self.growth_rate > 0 and 0 < self.start_fraction < 1):
            raise ValueError("a kinetic ramp needs growth_rate > 0 and 0 < start_fraction < 1")

    def kinetic_phases(self) -> tuple:
        """(t1, s1, w1, t2, s2, w0) of a "kinetic" ramp: the half-cosine rise ends at t1 with
        s1 and rate w1 = min(growth_rate s1, w0); the exponential ends at t2 with s2 = w0 /
        growth_rate; w0 = 1 / duration is the final rate [1/s]."""
        lam, s1, w0 = self.growth_rate, self.start_fraction, 1.0 / self.duration
        w1 = min(lam * s1, w0)
        t1 = 2.0 * s1 / w1
        if w1 < w0:
            s2 = w0 / lam
            return t1, s1, w1, t1 + math.log(s2 / s1) / lam, s2, w0
        return t1, s1, w1, t1, s1, w0

    @property
    def end_time(self) -> float:
        """Time [s] at which the ramp reaches 1."""
        if self.kind != "kinetic":
            return self.duration
        t1, s1, _, t2, s2, w0 = self.kinetic_phases()
        if s2 >= 1.0:
            return t1 + math.log(1.0 / s1) / self.growth_rate
        return t2 + (1.0 - s2) / w0

    def knots(self) -> tuple:
        """Times [s] where the ramp changes its formula."""
        if self.kind == "kinetic":
            t1, _, _, t2, _, _ = self.kinetic_phases()
            return (t1, t2, self.end_time)
        return (min(self.rise_time, self.duration), self.duration)

    def __call__(self, t: float) -> float:
        T = self.duration
        if t <= 0.0:
            return 0.0
        if self.kind == "linear":
            return t / T
        if self.kind == "smoothstep":
            if t >= T:
                return 1.0
            s = t / T
            return s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s)
        if self.kind == "kinetic":
            t1, s1, w1, t2, s2, w0 = self.kinetic_phases()
            if t < t1:
                return 0.5 * w1 * (t - t1 / math.pi * math.sin(math.pi * t / t1))
            if t < t2:
                return s1 * math.exp(self.growth_rate * (t - t1))
            return s2 + w0 * (t - t2)
        tr = min(self.rise_time, T)
        rate = 1.0 / (T - 0.5 * tr)
        if t < tr:
            return rate * 0.5 * (t - tr / math.pi * math.sin(math.pi * t / tr))
        return rate * (t - 0.5 * tr)


@dataclass(frozen=True, eq=False)
class Constraint:
    """Displacement boundary condition on the ``components`` (0 x, 1 y, 2 z) of ``node_ids``.

    ``displacement`` [m] is the amplitude reached at the end of ``ramp``; 0 fixes the DOFs.
    """

    name: str
    node_ids: np.ndarray
    components: tuple
    displacement: float = 0.0
    ramp: Ramp | None = None

    def value(self, t: float) -> float:
        return self.displacement * (self.ramp(t) if self.ramp is not None else 1.0)


@dataclass(frozen=True, eq=False)
class Gauge:
    """A displacement output: mean of component ``component`` over ``node_ids`` [m]."""

    name: str
    node_ids: np.ndarray
    component: int
    sign: float = 1.0


@dataclass(frozen=True, eq=False)
class Model:
    """Everything the solver needs (SI units).

    X : (n_nodes, 3) reference positions [m]; mass : (n_nodes,) lumped masses [kg];
    materials : the materials that material_id arrays index; load_constraint : name of the
    constraint whose reaction is "the load"; load_scale multiplies that reaction in outputs
    (e.g. to report a slice for the full width); load_sign turns it to a positive number.
    """

    X: np.ndarray
    mass: np.ndarray
    materials: tuple
    bars: BarSet
    hexes: HexSet
    node_sets: dict
    constraints: tuple
    load_constraint: str | None = None
    load_component: int = 0
    load_scale: float = 1.0
    load_sign: float = 1.0
    gauges: tuple = ()
    info: dict = field(default_factory=dict)

    @property
    def n_nodes(self) -> int:
        return len(self.X)

    def material_names(self) -> list[str]:
        return [m.name for m in self.materials]

    def constraint(self, name: str) -> Constraint:
        for c in self.constraints:
            if c.name == name:
                return c
        raise KeyError(name)


# --- node sets ---------------------------------------------------------------------------

def nodes_in_box(X, lo, hi, tol=1e-9) -> np.ndarray:
    """Ids of nodes with lo - tol <= X <= hi + tol on every axis ([m]; None = unbounded)."""
    lo = np.array([-np.inf if v is None else v for v in lo], float)
    hi = np.array([np.inf if v is None else v for v in hi], float)
    inside = np.all((X >= lo - tol) & (X <= hi + tol), axis=1)
    return np.flatnonzero(inside).astype(np.int64)


# --- lattice part ------------------------------------------------------------------------

def governing_cells(lattice: Lattice, cell_material, weakness) -> np.ndarray:
    """Module that sets the strength of each bar: the weakest of the modules sharing it.

    weakness : (n_materials,) key, larger = weaker (e.g. 1/eps_p). (n_bars,) int64.
    """
    cells = lattice.bar_cells
    valid = cells >= 0
    key = np.where(valid, np.asarray(weakness)[cell_material[np.where(valid, cells, 0)]], -np.inf)
    return cells[np.arange(len(cells)), np.argmax(key, axis=1)]


def lattice_bars(lattice: Lattice, cell_material, materials, gf_of_bar=None,
                 fracture_area="legacy", law=RESIDUAL) -> BarSet:
    """Bars of ``lattice`` with a material per module (indices into ``materials``).

    gf_of_bar : optional callable (material index, midpoints (n, 3)) -> G_f values, e.g. a
    random field per material; by default every bar takes its material's mean G_f.
    """
    cell_material = np.asarray(cell_material, dtype=np.int64)
    cals = {}
    for i in np.unique(cell_material):
        cals[int(i)] = calibrate(materials[i], lattice.spacing, fracture_area=fracture_area, warn=False)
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
    for i, cal in cals.items():
        sel = mat == i
        Gf[sel] = gf_of_bar(i, mid[sel]) if gf_of_bar is not None else materials[i].Gf
        ratio = np.where(diag[sel], cal.area_ratio_diagonal, cal.area_ratio_normal)
        eps_p[sel], eps_u[sel] = bar_strains(Gf[sel], cal.d_eq, materials[i].E, ratio, lattice.rest_length[sel])
    return BarSet(nodes=lattice.bars.copy(), L0=lattice.rest_length.copy(), EA=EA, eps_p=eps_p,
                  eps_u=eps_u, kind=lattice.bar_kind.copy(), material_id=mat.astype(np.int32),
                  Gf=Gf, law=law)


def field_seed(seed: int, material_name: str) -> int:
    """Seed of the G_f field of one material: the run's seed combined with the material's name,
    so that the same seed gives the same field on any model that has that material."""
    return int((int(seed) * 1_000_003 + zlib.crc32(material_name.encode())) % (2 ** 31 - 1))


# --- merging ----------------------------------------------------------------------------

def merge_coincident(X_a, X_b, tol):
    """Merge nodes of B onto coincident nodes of A (within ``tol`` [m]).

    Returns (X (n, 3), map_b (n_b,) int64: new id of each node of B, n_merged). Nodes of A
    keep their ids; unmatched nodes of B are appended in order.
    """
    if len(X_a) == 0 or len(X_b) == 0:
        return np.vstack([X_a, X_b]), len(X_a) + np.arange(len(X_b), dtype=np.int64), 0
    dist, idx = cKDTree(X_a).query(X_b, distance_upper_bound=tol)
    matched = np.isfinite(dist)
    map_b = np.empty(len(X_b), dtype=np.int64)
    map_b[matched] = idx[matched]
    n_new = int((~matched).sum())
    map_b[~matched] = len(X_a) + np.arange(n_new)
    X = np.vstack([X_a, X_b[~matched]])
    return X, map_b, int(matched.sum())


def check_node_sets(node_sets: dict) -> None:
    """Raise InputError naming every empty node set."""
    empty = [f"node_sets.{k}: selects no node (check its box against the model's extent)"
             for k, v in node_sets.items() if len(v) == 0]
    if empty:
        raise InputError(empty)
