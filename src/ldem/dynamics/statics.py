"""Linear statics about the reference state: the assembled stiffness and a linear solve.

K is the initial tangent stiffness of bars (EA / L0 along each bar) and hexahedra (their
element stiffness); the time step (Lanczos on M^-1 K), mass scaling and the verification
cases use it. :func:`solve_linear` solves K u = f on the free DOFs with the constrained DOFs at
their displacement amplitude and the nodal forces at their full value; :func:`solve_contact`
adds the rigid bodies in frictionless penalty contact (Newton on the active set).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ldem.dynamics.contact import ContactArrays, centres
from ldem.kernels.contact import contacts_forces


def stiffness_matrix(model) -> sp.csr_matrix:
    """Initial tangent stiffness (3 n_nodes square, node-major DOFs 3 i + c) of bars and
    hexahedra [N/m]."""
    n = 3 * model.n_nodes
    rows, cols, vals = [], [], []
    b = model.bars
    if b.n_bars:
        d = model.X[b.nodes[:, 1]] - model.X[b.nodes[:, 0]]
        e = d / np.linalg.norm(d, axis=1)[:, None]
        k = b.EA / b.L0
        blk = k[:, None, None] * e[:, :, None] * e[:, None, :]           # (n, 3, 3)
        dofs = np.concatenate([3 * b.nodes[:, :1] + np.arange(3), 3 * b.nodes[:, 1:] + np.arange(3)], axis=1)
        kb = np.block([[blk, -blk], [-blk, blk]])                          # (n, 6, 6)
        rows.append(np.repeat(dofs, 6, axis=1).ravel())
        cols.append(np.tile(dofs, (1, 6)).ravel())
        vals.append(kb.ravel())
    h = model.hexes
    if h.n_hex:
        dofs = (3 * h.nodes[:, :, None] + np.arange(3)).reshape(-1, 24)
        rows.append(np.repeat(dofs, 24, axis=1).ravel())
        cols.append(np.tile(dofs, (1, 24)).ravel())
        vals.append(h.K[h.type_id].ravel())
    if not rows:
        return sp.csr_matrix((n, n))
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(n, n)).tocsr()


def damping_matrix(model) -> sp.csr_matrix:
    """The viscous hourglass damping of the one-point hexahedra (3 n_nodes square) [N s/m]:
    f = C v (zero without viscous hourglass control)."""
    n = 3 * model.n_nodes
    h = model.hexes
    if not h.has_viscous:
        return sp.csr_matrix((n, n))
    ids = np.flatnonzero(h.viscous)
    dofs = (3 * h.nodes[ids, :, None] + np.arange(3)).reshape(-1, 24)
    C = h.damping_matrices()[h.type_id[ids]]
    return sp.coo_matrix((C.ravel(), (np.repeat(dofs, 24, axis=1).ravel(), np.tile(dofs, (1, 24)).ravel())),
                         shape=(n, n)).tocsr()


def free_dofs(model) -> np.ndarray:
    """Boolean (3 n_nodes,) mask of DOFs that no constraint holds."""
    free = np.ones((model.n_nodes, 3), bool)
    for c in model.constraints:
        for comp in c.components:
            free[model.node_sets[c.node_set], comp] = False
    return free.ravel()


def nodal_forces(model, scale: float = 1.0) -> np.ndarray:
    """External nodal forces (n_nodes, 3) [N] of the model's force loads at ``scale`` times their
    amplitude (each total shared equally by the nodes of its set)."""
    f = np.zeros((model.n_nodes, 3))
    for load in model.forces:
        ids = model.node_sets[load.node_set]
        f[ids, load.component] += scale * load.force / len(ids)
    return f


def solve_linear(model, scale: float = 1.0):
    """(u (n_nodes, 3) [m], reactions {constraint name: (3,) force [N]}) of the linear model
    with every constraint at ``scale`` times its displacement amplitude and every force load at
    ``scale`` times its force."""
    K = stiffness_matrix(model).tocsr()
    n = K.shape[0]
    u = np.zeros(n)
    fixed = np.zeros(n, bool)
    for c in model.constraints:
        for comp in c.components:
            dofs = 3 * model.node_sets[c.node_set] + comp
            fixed[dofs] = True
            u[dofs] = scale * c.displacement
    free = ~fixed
    rhs = nodal_forces(model, scale).ravel()[free] - K[free][:, fixed] @ u[fixed]
    u[free] = spla.spsolve(K[free][:, free].tocsc(), rhs)
    f = K @ u
    reactions = {}
    for c in model.constraints:
        r = np.zeros(3)
        for comp in c.components:
            r[comp] = f[3 * model.node_sets[c.node_set] + comp].sum()
        reactions[c.name] = r
    return u.reshape(-1, 3), reactions


def solve_contact(model, t: float, fractions=(1.0,), tol: float = 1e-10, max_iterations: int = 100):
    """Static equilibrium of the linear model with its rigid bodies in frictionless penalty
    contact (ldem.model.contact) at time t [s]: the bodies at their centres at t, the
    constraints at their values at t, the force loads at theirs.

    The elastic model is condensed on the in-plane DOFs of the contact nodes, v = u_0 + G (f_c
    + D v) (springs D = k on those DOFs added to K, which makes it regular where only contact
    holds the model, and their force added back; u_0 the response of K + D without contact, G
    its flexibility on those DOFs: one factorisation); Newton's method then solves v and the
    angles of the freely turning pads with the contact forces f_c and moments M of the step's
    kernel (ldem.kernels.contact, at fixed angles) and the Gauss-Newton tangent k J^T J of
    every touching node, J = [n on its DOFs, -(r x n)_z on its body's angle] (r from the body's
    centre; the curvature terms, of the order of the penetration over the body's radius, left
    out). Converged when the largest residual (displacements over the largest contact-DOF
    displacement, moments over the body's size times its force) is below ``tol``, or the
    touching nodes repeat and the residual stops falling below 1000 ``tol`` (round-off).
    ``fractions``: load steps, each a fraction of the motion at t (the bodies' displacements,
    the constraints' values and the loads), each started from the solution of the one before
    scaled up (a body moved by more than its edge radius in one step would pass through the
    nodes it should push). Returns (u (n_nodes, 3) [m], theta (n_bodies,) [rad], out
    (n_bodies, N_OUT) as ldem.kernels.contact.body_forces) of the last. The Newton steps are
    halved while they do not lower the residual (a stiff penalty makes the touching nodes
    flip), and shortened to a quarter of the smallest edge radius. Raises ValueError with
    friction (a static friction state depends on the path) or without convergence.
    """
    if any(c.body.penalty.friction > 0 for c in model.contacts):
        raise ValueError("solve_contact: frictionless contact only (a static friction state depends on the path)")
    c = _Condensed.of(model, t)
    v, th, s_prev = None, c.angles.copy(), None
    for s in fractions:
        v = s * c.u0[c.dofs] if s_prev is None else v * (s / s_prev)
        th = th if s_prev is None else c.angles + (th - c.angles) * (s / s_prev)
        v, th, out = c.newton(s, v, th, tol, max_iterations)
        s_prev = s
    u = c.displacements(s_prev, v, th)
    return u, th, c.arrays.out.copy()


@dataclass
class _Condensed:
    """The linear model condensed on the in-plane DOFs of its contact nodes (solve_contact):
    u0 (3 n_nodes,) the response of K + D to the constraints and loads at t [m], dofs (m,) the
    contact DOFs, D (m,) their springs [N/m], G (m, m) their flexibility [m/N], Xf (n_free, m)
    the response of the free DOFs to unit forces on them, free (n_free,), the kernel arrays,
    the turning pads, the bodies' centres at t and in the reference, their angles."""

    model: object
    u0: np.ndarray
    dofs: np.ndarray
    D: np.ndarray
    G: np.ndarray
    Xf: np.ndarray
    free: np.ndarray
    arrays: ContactArrays
    turning: np.ndarray
    centre: np.ndarray
    reference: np.ndarray
    angles: np.ndarray

    @staticmethod
    def of(model, t):
        K = stiffness_matrix(model).tocsr()
        n = K.shape[0]
        u0 = np.zeros(n)
        fixed = ~free_dofs(model)
        for con in model.constraints:
            for comp in con.components:
                u0[3 * model.node_sets[con.node_set] + comp] = con.value(t)
        f_ext = np.zeros((model.n_nodes, 3))
        for load in model.forces:
            ids = model.node_sets[load.node_set]
            f_ext[ids, load.component] += load.value(t) / len(ids)
        free = np.flatnonzero(~fixed)
        a = ContactArrays.of(model)
        where = np.full(n, -1)
        where[free] = np.arange(len(free))
        dofs, first = np.unique((3 * a.ids[:, None] + np.arange(2)).ravel(), return_index=True)
        D = np.repeat(a.k, 2)[first][where[dofs] >= 0]
        dofs = dofs[where[dofs] >= 0]
        K = (K + sp.coo_matrix((D, (dofs, dofs)), shape=(n, n))).tocsr()
        lu = spla.splu(K[free][:, free].tocsc())
        u0[free] = lu.solve(f_ext.ravel()[free] - K[free][:, np.flatnonzero(fixed)] @ u0[fixed])
        unit = np.zeros((len(free), len(dofs)))
        unit[where[dofs], np.arange(len(dofs))] = 1.0
        Xf = lu.solve(unit) if len(dofs) else unit
        # the angles of the free pads are unknowns (a frictionless cylinder's does not matter)
        turning = np.flatnonzero((a.body[:, 3] > 0) & (a.body[:, 1] > 0))
        a.body[:, 3] = 0.0
        return _Condensed(model, u0, dofs, D, Xf[where[dofs]], Xf, free, a, turning, centres(model, t),
                          np.array([cb.body.centre() for cb in model.contacts]).reshape(-1, 2),
                          np.array([cb.body.angle for cb in model.contacts], np.float64))

    def displacements(self, s, v, th) -> np.ndarray:
        """(n_nodes, 3) [m] at fraction s with the contact DOFs at v and the angles th."""
        u = s * self.u0
        u[self.free] += self.Xf @ (self.forces(s, v, th)[0])
        return u.reshape(-1, 3)

    def forces(self, s, v, th):
        """(f_c + D v on the contact DOFs (m,) [N], positions (n_nodes, 3)) at fraction s."""
        a = self.arrays
        u = s * self.u0
        u[self.dofs] = v
        x = self.model.X + u.reshape(-1, 3)
        a.f[:] = 0.0
        contacts_forces(x, a.ids, a.lo, a.k, a.body, self.reference + s * (self.centre - self.reference), th, a.f,
                        np.zeros((len(a.ids), 4)), a.fc, a.out)
        return a.f.ravel()[self.dofs] + self.D * v, x

    def _residual(self, s, v, th, scale) -> float:
        fv, _ = self.forces(s, v, th)
        r = np.concatenate([v - s * self.u0[self.dofs] - self.G @ fv, self.arrays.out[self.turning, 3]])
        return float(np.abs(r / scale).max(initial=0.0))

    def _line_search(self, s, v, th, d, res, scale):
        """(v, th) moved along the Newton step d, halved until the residual falls (at most 12
        times: the full step when none does); a stiff penalty makes the active set flip."""
        nv = len(self.dofs)
        step = 1.0
        for _ in range(12):
            th_new = th.copy()
            th_new[self.turning] += step * d[nv:]
            if self._residual(s, v + step * d[:nv], th_new, scale) < res:
                return v + step * d[:nv], th_new
            step *= 0.5
        th_new = th.copy()
        th_new[self.turning] += d[nv:]
        return v + d[:nv], th_new

    def newton(self, s, v, th, tol, max_iterations):
        a, G, turning = self.arrays, self.G, self.turning
        nv, m = len(self.dofs), len(self.dofs) + len(turning)
        pos = np.full(3 * self.model.n_nodes, -1)
        pos[self.dofs] = np.arange(nv)
        col_of = np.full(a.n_bodies, -1)
        col_of[turning] = nv + np.arange(len(turning))
        body_of = np.repeat(np.arange(a.n_bodies), np.diff(a.lo))
        size_of = np.array([cb.geometry.sum() for cb in self.model.contacts])
        centre = self.reference + s * (self.centre - self.reference)
        previous, res = None, np.inf
        for _ in range(max_iterations):
            fv, x = self.forces(s, v, th)
            active = np.linalg.norm(a.fc, axis=1) > 0.0
            residual = np.concatenate([v - s * self.u0[self.dofs] - G @ fv, a.out[turning, 3]])
            scale = np.concatenate([np.full(nv, max(float(np.abs(v).max(initial=0.0)), 1e-300)),
                                    size_of[turning] * np.maximum(np.abs(a.out[turning, :3]).sum(axis=1), 1e-300)])
            res = float(np.abs(residual / scale).max(initial=0.0))
            settled = previous is not None and np.array_equal(active, previous[1]) and res >= 0.5 * previous[0]
            if res <= tol or (settled and res <= 1e3 * tol):   # converged, or at the round-off floor
                return v, th, a.out.copy()
            previous = (res, active)
            # the Gauss-Newton Hessian of the contact energy, k J^T J, over (v, angles)
            act = np.flatnonzero(active)
            nrm = a.fc[act, :2] / np.linalg.norm(a.fc[act, :2], axis=1)[:, None]
            arm = x[a.ids[act], :2] - centre[body_of[act]]
            cols = np.column_stack([pos[3 * a.ids[act]], pos[3 * a.ids[act] + 1], col_of[body_of[act]]])
            J = np.where(cols >= 0, np.column_stack([nrm, -(arm[:, 0] * nrm[:, 1] - arm[:, 1] * nrm[:, 0])]), 0.0)
            H = np.zeros((m + 1, m + 1))             # the last row and column collect the held DOFs
            cols = np.where(cols >= 0, cols, m)
            np.add.at(H, (cols[:, :, None], cols[:, None, :]), a.k[act][:, None, None] * J[:, :, None] * J[:, None, :])
            H = H[:m, :m]
            T = np.zeros((m, m))
            T[:nv, :nv] = np.eye(nv) + G @ (H[:nv, :nv] - np.diag(self.D))
            T[:nv, nv:] = G @ H[:nv, nv:]
            T[nv:, :nv] = -H[nv:, :nv]
            # a pad that touches nothing keeps its angle
            T[nv:, nv:] = -H[nv:, nv:] - np.diag(np.where(np.diag(H[nv:, nv:]) > 0, 0.0, 1.0))
            d = np.linalg.solve(T, -residual)
            # no node may jump through a body (past its capsule's axis): at most r / 4 a step
            reach = 0.25 * float(a.body[:, 2].min())
            d *= min(1.0, reach / max(float(np.abs(d[:nv]).max(initial=0.0)), 1e-300))
            v, th = self._line_search(s, v, th, d, res, scale)
        raise ValueError(f"solve_contact: no equilibrium in {max_iterations} iterations (residual {res:.3g})")
