"""The rigid bodies' contact forces in the explicit step (ldem.model.contact, ldem.kernels.contact).

At t_n the body b stands at its prescribed centre c_b(t_n) and turns to its angle (fixed, or
free: the moment balance); the contact forces f_c(t_n) on the nodes join the external forces
of the step. The energy balance of the step counts

* the work of each moving body, F_b(t_n) . (c_b(t_n+1) - c_b(t_n-1)) / 2, F_b the force of
  the body on the structure: external work, with the same mean velocity as the nodes' works
  (a node that moves with the body gives back exactly the body's work);
* the energy stored in the penalty springs at t_n, 0.5 k g^2 and 0.5 |f_t|^2 / k (history
  column ``contact_J``), and the energy dissipated by slip up to t_n (``friction_J``).

The force of the body on the structure, F_b, is what the history reports as the load when
output.load names the body.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ldem.kernels.contact import E_NORMAL, E_TANGENT, FX, N_OUT, PENETRATION, contact_step


@dataclass(frozen=True, eq=False)
class ContactArrays:
    """The rigid bodies of a model as flat kernel arrays (ldem.kernels.contact.contacts_forces):
    ids (n_cn,) int64 the nodes of body b at ids[lo[b]:lo[b + 1]], k (n_cn,) penalties [N/m],
    body (n_bodies, 4) [mu, half-length [m], radius [m], free (1.0) / fixed (0.0)]; buffers fc
    (n_cn, 3) [N], f (n_nodes, 3) the contact forces on the nodes [N], out (n_bodies, N_OUT)
    each body's force on the structure, moment, energies (ldem.kernels.contact.FX, ...)."""

    ids: np.ndarray
    lo: np.ndarray
    k: np.ndarray
    body: np.ndarray
    fc: np.ndarray
    f: np.ndarray
    out: np.ndarray

    @property
    def n_bodies(self) -> int:
        return self.body.shape[0]

    @staticmethod
    def of(model) -> "ContactArrays":
        cs = model.contacts
        ids = np.concatenate([c.node_ids for c in cs]).astype(np.int64) if cs else np.zeros(0, np.int64)
        k = np.concatenate([c.k for c in cs]).astype(np.float64) if cs else np.zeros(0)
        lo = np.concatenate([[0], np.cumsum([len(c.node_ids) for c in cs])]).astype(np.int64)
        body = np.array([[c.body.penalty.friction, *c.geometry, 1.0 if c.body.free else 0.0] for c in cs],
                        np.float64).reshape(-1, 4)
        return ContactArrays(ids=ids, lo=lo, k=k, body=body, fc=np.zeros((len(ids), 3)),
                             f=np.zeros((model.n_nodes, 3)), out=np.zeros((len(cs), N_OUT)))


def centres(model, t: float) -> np.ndarray:
    """(n_bodies, 2) the bodies' centres at time t [s] (t < 0: at t = 0) [m]."""
    t = max(t, 0.0)
    return np.array([c.body.centre(t) for c in model.contacts], np.float64).reshape(-1, 2)


def centre_steps(model, steps, dt: float) -> tuple:
    """(centres at t_n, at t_n-1, at t_n+1), each (len(steps), n_bodies, 2) [m], of the steps
    n in ``steps`` (times before 0 taken at 0; the same numbers as :func:`centres`, bit for bit)."""
    steps = np.asarray(steps, np.int64)
    out = []
    for shift in (0, -1, 1):
        t = np.maximum((steps + shift) * dt, 0.0)
        c = np.zeros((len(steps), len(model.contacts), 2))
        for b, con in enumerate(model.contacts):
            c[:, b, :] = np.asarray(con.body.position[:2], np.float64)
            c[:, b, con.body.motion.component] += con.body.values(t)
        out.append(c)
    return tuple(out)


def contact_forces(model, state, n: int, dt: float, arrays: ContactArrays) -> float:
    """The contact of step n (ldem.kernels.contact.contact_step): arrays.f (n_nodes, 3) set to
    the contact forces [N] at state.x, arrays.out to each body's sums; turns free bodies
    (state.theta), commits the stick points (state.anchor), adds the slip's dissipation to
    state.work_friction [J]; returns the work of the moving bodies in the step [J]."""
    a = arrays
    at, before, after = (c[0] for c in centre_steps(model, [n], dt))
    work, dissipated = contact_step(state.x, a.ids, a.lo, a.k, a.body, at, before, after, state.theta, a.f,
                                    state.anchor, a.fc, a.out)
    state.work_friction += dissipated
    return work


def stored_energy(arrays: ContactArrays) -> float:
    """Energy in the penalty springs at the last contact_forces [J] (normal and tangential)."""
    return float(arrays.out[:, E_NORMAL].sum() + arrays.out[:, E_TANGENT].sum())


def body_force(arrays: ContactArrays, b: int, component: int) -> float:
    """Force of body b on the structure along ``component`` at the last contact_forces [N]."""
    return float(arrays.out[b, FX + component])


def penetration(arrays: ContactArrays) -> float:
    """The largest penetration of any body at the last contact_forces [m]."""
    return float(arrays.out[:, PENETRATION].max()) if arrays.n_bodies else 0.0
