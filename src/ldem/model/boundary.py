"""Boundary conditions: node sets, supports, prescribed displacements, nodal forces, gauges.

Descriptions only. Node sets are boxes of positions (or explicit node ids) that
:func:`ldem.model.assemble.assemble` resolves on the assembled model; every condition names
its node set. A :class:`Ramp` gives the time history of a prescribed displacement or force as a
fraction of its amplitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class Box:
    """The nodes with lo - tol <= X <= hi + tol on every axis: lo, hi (3,) [m], None = unbounded."""

    lo: tuple = (None, None, None)
    hi: tuple = (None, None, None)
    tol: float = 1e-9

    def select(self, X) -> np.ndarray:
        return nodes_in_box(X, self.lo, self.hi, self.tol)


def nodes_in_box(X, lo, hi, tol=1e-9) -> np.ndarray:
    """Ids of nodes with lo - tol <= X <= hi + tol on every axis ([m]; None = unbounded)."""
    lo = np.array([-np.inf if v is None else v for v in lo], float)
    hi = np.array([np.inf if v is None else v for v in hi], float)
    inside = np.all((X >= lo - tol) & (X <= hi + tol), axis=1)
    return np.flatnonzero(inside).astype(np.int64)


@dataclass(frozen=True)
class Ramp:
    """Time history of a prescribed displacement or force, as a fraction of its amplitude.

    kind "smooth_linear": the rate rises as a half cosine over ``rise_time`` then stays
    constant, reaching 1 at ``duration`` (a displacement-controlled test at constant rate);
    "smoothstep": 10 s^3 - 15 s^4 + 6 s^5, s = t / duration (zero rate at both ends);
    "linear": t / duration;
    "kinetic": a rate that grows with the displacement, so that the kinetic energy of a
    quasi-static motion stays a fixed fraction of the elastic energy (see ``kinetic_phases``):
    the rate rises as a half cosine to ``growth_rate * start_fraction``, the value then grows
    as exp(growth_rate t) until the rate reaches 1 / ``duration``, which it keeps;
    ``end_time`` is when it reaches 1.
    After ``end_time`` "smoothstep" holds at 1 and the others go on at their last rate (a
    displacement-controlled machine keeps moving).
    """

    kind: str = "smooth_linear"
    duration: float = 1.0         # [s]
    rise_time: float = 0.0        # [s], "smooth_linear" only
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

    def values(self, t) -> np.ndarray:
        """The ramp at each time of the array t [s]: the same numbers, bit for bit, as calling
        it at each (the same operations in the same order; sin, exp and powers elementwise by
        the math module, whose results numpy's vectorised versions do not always match)."""
        t = np.asarray(t, dtype=np.float64)
        out = np.zeros(t.shape)
        T = self.duration
        pos = t > 0.0
        if self.kind == "linear":
            out[pos] = t[pos] / T
        elif self.kind == "smoothstep":
            out[pos & (t >= T)] = 1.0
            sel = pos & (t < T)
            s = t[sel] / T
            out[sel] = _elementwise(lambda v: v ** 3, s) * (10.0 - 15.0 * s + 6.0 * s * s)
        elif self.kind == "kinetic":
            t1, s1, w1, t2, s2, w0 = self.kinetic_phases()
            a, b = pos & (t < t1), pos & (t >= t1) & (t < t2)
            c = pos & ~a & ~b
            out[a] = 0.5 * w1 * (t[a] - t1 / math.pi * _elementwise(math.sin, math.pi * t[a] / t1))
            out[b] = s1 * _elementwise(math.exp, self.growth_rate * (t[b] - t1))
            out[c] = s2 + w0 * (t[c] - t2)
        else:
            tr = min(self.rise_time, T)
            rate = 1.0 / (T - 0.5 * tr)
            a = pos & (t < tr)
            b = pos & ~a
            out[a] = rate * 0.5 * (t[a] - tr / math.pi * _elementwise(math.sin, math.pi * t[a] / tr))
            out[b] = rate * (t[b] - 0.5 * tr)
        return out


def _elementwise(fn, a) -> np.ndarray:
    return np.array([fn(v) for v in a.tolist()], dtype=np.float64)


@dataclass(frozen=True)
class Constraint:
    """Displacement condition on the ``components`` (0 x, 1 y, 2 z) of the nodes of ``node_set``.

    ``displacement`` [m] is the amplitude reached at the end of ``ramp``; 0 fixes the DOFs (a
    support).
    """

    name: str
    node_set: str
    components: tuple
    displacement: float = 0.0
    ramp: Ramp | None = None

    def value(self, t: float) -> float:
        """Prescribed displacement [m] at time t [s]."""
        return ramped(self.displacement, self.ramp, t)

    def values(self, t) -> np.ndarray:
        """Prescribed displacement [m] at each time of the array t [s] (as :meth:`value`)."""
        return ramped_values(self.displacement, self.ramp, t)


def ramped(amplitude: float, ramp, t: float) -> float:
    """amplitude x ramp(t) at time t [s] (the amplitude itself without a ramp)."""
    return amplitude * (ramp(t) if ramp is not None else 1.0)


def ramped_values(amplitude: float, ramp, t) -> np.ndarray:
    """amplitude x ramp at each time of the array t [s] (as :func:`ramped`, bit for bit)."""
    t = np.asarray(t, dtype=np.float64)
    return amplitude * (ramp.values(t) if ramp is not None else np.ones(t.shape))


@dataclass(frozen=True)
class Force:
    """A nodal force load: the total ``force`` [N] along ``component`` at the end of ``ramp``,
    shared equally by the nodes of ``node_set``."""

    name: str
    node_set: str
    component: int
    force: float
    ramp: Ramp | None = None

    def value(self, t: float) -> float:
        """Total force [N] at time t [s]."""
        return ramped(self.force, self.ramp, t)

    def values(self, t) -> np.ndarray:
        """Total force [N] at each time of the array t [s] (as :meth:`value`)."""
        return ramped_values(self.force, self.ramp, t)


@dataclass(frozen=True)
class Gauge:
    """A displacement output: ``sign`` times the mean of ``component`` over ``node_set`` [m]."""

    name: str
    node_set: str
    component: int
    sign: float = 1.0


@dataclass(frozen=True)
class LoadMeasure:
    """What the history calls "the load": the reaction of the constraint ``name``, the applied
    total of the force ``name`` or the force of the rigid body ``name`` on the structure
    (ldem.model.contact), along ``component``, times ``scale`` (e.g. a slice reported for the
    full width) and ``sign`` (to make it positive)."""

    name: str
    component: int = 0
    scale: float = 1.0
    sign: float = 1.0


@dataclass(frozen=True)
class BoundaryConditions:
    """Node sets (name -> Box or node ids) and the conditions on them, before assembly
    (contacts: the rigid bodies of ldem.model.contact)."""

    node_sets: dict
    constraints: tuple = ()
    forces: tuple = ()
    gauges: tuple = ()
    load: LoadMeasure | None = None
    contacts: tuple = ()
