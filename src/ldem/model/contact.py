"""Rigid bodies in penalty contact with the model: cylinders and pads with rounded edges.

A rigid body is a prism along z whose cross-section is a capsule: the points within ``r`` of
a segment of half-length ``h`` through the body's centre c, along t = (cos theta, sin theta):

* a cylinder of radius R: h = 0, r = R (c is its axis);
* a flat pad of width w with rounded edges of radius r_e: h = w / 2 - r_e, r = r_e (c is the
  centre of the segment joining the axes of the two edge arcs; the flat face lies r_e from c).

The signed gap of a node at p is g = |p - q| - r, q the point of the segment nearest p, and
the normal n = (p - q) / |p - q| points out of the body; while g < 0 the body pushes the node
with f = -k g n, and is otherwise exactly zero (ldem.kernels.contact). With friction a
tangential spring of the same stiffness k, capped at mu |f_n|, holds the node to a stick
point on the body's surface.

The body's centre follows a prescribed displacement (a component, an amplitude and a
:class:`~ldem.model.boundary.Ramp`) or stays fixed; it turns about its axis freely (the angle
that balances the moment of the contact forces, found at every step) or not at all.

The penalty is per node [N/m], given or "auto": a fraction ``factor`` (0.2) of the largest
eigenvalue of the node's own 3 x 3 stiffness block on its free DOFs, lambda_i. Then
k_i / m_i <= factor lambda_i / m_i <= factor omega_max^2 (lambda_i / m_i is a Rayleigh
quotient of M^-1 K), and by Weyl's inequality the contact raises omega_max^2 by at most the
factor 1 + 0.2 = 1.2 < (1 / 0.9)^2: the time step DT_SAFETY x dt_crit of the model without
contact stays stable (docs/contact.md).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ldem.errors import InputError
from ldem.kernels.contact import contact_gaps
from ldem.model.boundary import Ramp, ramped, ramped_values

#: Default fraction of a node's own stiffness taken as its penalty (penalty "auto").
PENALTY_FACTOR = 0.2
ROTATIONS = ("fixed", "free")


@dataclass(frozen=True)
class Cylinder:
    """A rigid cylinder along z of ``radius`` [m]."""

    radius: float

    def __post_init__(self):
        if not self.radius > 0:
            raise InputError([f"cylinder radius = {self.radius} m: must be > 0"])

    @property
    def half_length(self) -> float:
        """Half-length of the capsule's segment [m] (0: a circle)."""
        return 0.0

    @property
    def edge_radius(self) -> float:
        """Radius of the capsule [m]."""
        return self.radius


@dataclass(frozen=True)
class Pad:
    """A flat rigid pad of ``width`` [m] (its face, edges included) with rounded edges of
    ``edge_radius`` [m] (at most width / 2)."""

    width: float
    edge_radius: float

    def __post_init__(self):
        problems = []
        if not self.width > 0:
            problems.append(f"pad width = {self.width} m: must be > 0")
        if not 0 < self.edge_radius <= 0.5 * self.width:
            problems.append(f"pad edge_radius = {self.edge_radius} m: must be > 0 and <= width / 2 = "
                            f"{0.5 * self.width:g} m")
        if problems:
            raise InputError(problems)

    @property
    def half_length(self) -> float:
        return 0.5 * self.width - self.edge_radius


@dataclass(frozen=True)
class RigidMotion:
    """How a rigid body moves: its centre by ``displacement`` [m] along ``component`` (0 x,
    1 y) at the end of ``ramp`` (0: fixed), and its rotation about its axis, "fixed" or
    "free" (the angle at which the contact forces have no moment about the axis)."""

    component: int = 1
    displacement: float = 0.0
    ramp: Ramp | None = None
    rotation: str = "fixed"

    def __post_init__(self):
        problems = []
        if self.component not in (0, 1):
            problems.append(f"rigid body component = {self.component}: must be 0 (x) or 1 (y): the body moves "
                            "in the plane normal to its axis")
        if self.rotation not in ROTATIONS:
            problems.append(f"rigid body rotation = {self.rotation!r}: must be one of {ROTATIONS}")
        if problems:
            raise InputError(problems)

    def value(self, t: float) -> float:
        """Displacement of the centre along ``component`` at time t [s] [m]."""
        return ramped(self.displacement, self.ramp, t)

    def values(self, t) -> np.ndarray:
        """Displacement [m] at each time of the array t [s] (as :meth:`value`)."""
        return ramped_values(self.displacement, self.ramp, t)


@dataclass(frozen=True)
class Penalty:
    """The contact law: ``stiffness`` [N/m] per node (None: "auto", ``factor`` times the largest
    eigenvalue of the node's own stiffness block on its free DOFs) and the Coulomb ``friction``
    coefficient mu (0: frictionless; the tangential spring has the normal stiffness)."""

    stiffness: float | None = None
    factor: float = PENALTY_FACTOR
    friction: float = 0.0

    def __post_init__(self):
        problems = []
        if self.stiffness is not None and not self.stiffness > 0:
            problems.append(f"penalty = {self.stiffness} N/m: must be > 0 (or auto)")
        if not self.factor > 0:
            problems.append(f"penalty_factor = {self.factor}: must be > 0")
        if not self.friction >= 0:
            problems.append(f"friction = {self.friction}: must be >= 0 (Coulomb coefficient)")
        if problems:
            raise InputError(problems)


@dataclass(frozen=True)
class RigidBody:
    """A rigid body along z touching the nodes of ``node_set``.

    name : its name (the load may be its reaction); shape : Cylinder or Pad; position : (x, y)
    of its centre in the reference state [m]; motion : RigidMotion; penalty : Penalty; angle :
    direction of a pad's face in the reference state, theta [rad] (0: the face along x).
    """

    name: str
    shape: Cylinder | Pad
    position: tuple
    node_set: str
    motion: RigidMotion = RigidMotion()
    penalty: Penalty = Penalty()
    angle: float = 0.0

    def value(self, t: float) -> float:
        """Displacement of the centre along motion.component at time t [s] [m]."""
        return self.motion.value(t)

    def values(self, t) -> np.ndarray:
        return self.motion.values(t)

    @property
    def free(self) -> bool:
        """Whether the body turns freely about its axis."""
        return self.motion.rotation == "free"

    @property
    def prescribed(self) -> bool:
        """Whether the body moves (a displacement with a ramp or a non-zero amplitude)."""
        return self.motion.displacement != 0.0

    def centre(self, t: float | None = None) -> np.ndarray:
        """(2,) position of the centre at time t [s] (None: the reference position) [m]."""
        c = np.array(self.position[:2], dtype=np.float64)
        if t is not None:
            c[self.motion.component] += self.value(t)
        return c


@dataclass(frozen=True, eq=False)
class Contact:
    """A rigid body resolved on the model: the ids (n_c,) int64 of the nodes it can touch and
    their penalties k (n_c,) [N/m]."""

    body: RigidBody
    node_ids: np.ndarray
    k: np.ndarray

    @property
    def name(self) -> str:
        return self.body.name

    @property
    def geometry(self) -> np.ndarray:
        """(2,) [half_length, radius] of the body's capsule [m]."""
        return np.array([self.body.shape.half_length, self.body.shape.edge_radius], np.float64)


def gaps(contact: Contact, x, t: float | None = None, theta: float | None = None) -> tuple:
    """(g (n_c,) [m], normals (n_c, 2)) of the contact's nodes at positions x (n_nodes, 3) [m]
    against its body at time t [s] (None: in its reference position) and angle theta [rad]
    (None: its reference angle)."""
    g = np.zeros(len(contact.node_ids))
    normal = np.zeros((len(contact.node_ids), 2))
    th = contact.body.angle if theta is None else theta
    contact_gaps(np.ascontiguousarray(x, np.float64), contact.node_ids, contact.body.centre(t), th, contact.geometry,
                 g, normal)
    return g, normal


def seated(contact: Contact, X, iterations: int = 12) -> Contact:
    """The contact with its body moved along its motion component, towards its nodes at X
    (n_nodes, 3) [m], until the nearest of them touches it (smallest gap >= 0 and within
    1e-12 of the body's size)."""
    body = contact.body
    comp = body.motion.component
    size = body.shape.half_length + body.shape.edge_radius
    for _ in range(iterations):
        g, _ = gaps(Contact(body, contact.node_ids, contact.k), X)
        i = int(np.argmin(g))
        towards = np.sign(X[contact.node_ids[i], comp] - body.position[comp]) or 1.0
        position = list(body.position)
        if abs(g[i]) <= 1e-12 * size:
            if g[i] >= 0.0:
                break
            # rounding left it touching by a hair: step back by the smallest float (no force at rest)
            position[comp] = float(np.nextafter(position[comp], -towards * np.inf))
        else:
            position[comp] += towards * g[i]
        body = replace(body, position=tuple(float(v) for v in position))
    return Contact(body, contact.node_ids, contact.k)


def node_stiffness_blocks(ids, X, bars, hexes) -> np.ndarray:
    """(n, 3, 3) the diagonal blocks K_ii [N/m] of the assembled initial stiffness (bars EA / L0
    along the bar, hexahedra their element stiffness) at the nodes ``ids``."""
    ids = np.asarray(ids, np.int64)
    where = np.full(len(X), -1, np.int64)
    where[ids] = np.arange(len(ids))
    out = np.zeros((len(ids), 3, 3))
    if bars.n_bars:
        d = X[bars.nodes[:, 1]] - X[bars.nodes[:, 0]]
        e = d / np.linalg.norm(d, axis=1)[:, None]
        blk = (bars.EA / bars.L0)[:, None, None] * e[:, :, None] * e[:, None, :]
        for end in (0, 1):
            j = where[bars.nodes[:, end]]
            sel = j >= 0
            np.add.at(out, j[sel], blk[sel])
    if hexes.n_hex:
        for a in range(8):
            j = where[hexes.nodes[:, a]]
            sel = j >= 0
            np.add.at(out, j[sel], hexes.K[hexes.type_id[sel]][:, 3 * a:3 * a + 3, 3 * a:3 * a + 3])
    return out


def auto_penalty(ids, X, bars, hexes, free, factor: float = PENALTY_FACTOR) -> np.ndarray:
    """(n,) penalty [N/m] of the nodes ``ids``: ``factor`` times the largest eigenvalue of each
    node's stiffness block on its free components (``free`` (n_nodes, 3) bool)."""
    blocks = node_stiffness_blocks(ids, X, bars, hexes)
    mask = np.asarray(free, bool)[ids].astype(float)
    blocks = blocks * mask[:, :, None] * mask[:, None, :]
    return factor * np.linalg.eigvalsh(blocks)[:, -1]


def contact_problems(bodies, node_sets: dict, names) -> list[str]:
    """Every reference of the rigid bodies that points nowhere, and names used twice."""
    out = [f"rigid body {b.name!r}: node_set = {b.node_set!r} is not a node set ({sorted(node_sets)})"
           for b in bodies if b.node_set not in node_sets]
    seen = list(names)
    for b in bodies:
        if b.name in seen:
            out.append(f"rigid body {b.name!r}: the name is already a constraint, force or rigid body")
        seen.append(b.name)
    return out


def resolve_contacts(bodies, node_sets: dict, X, bars, hexes, free) -> tuple:
    """The Contacts of ``bodies`` (RigidBody) on the model: node ids and penalties ("auto" from
    the stiffness blocks on the free DOFs, ``free`` (n_nodes, 3) bool)."""
    out = []
    for b in bodies:
        ids = np.asarray(node_sets[b.node_set], np.int64)
        if b.penalty.stiffness is None:
            k = auto_penalty(ids, X, bars, hexes, free, b.penalty.factor)
        else:
            k = np.full(len(ids), float(b.penalty.stiffness))
        out.append(Contact(b, ids, k))
    return tuple(out)
