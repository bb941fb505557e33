"""One explicit step of the hybrid model (paper eq. 3): central differences with lumped mass.

From t_n to t_n+1 = t_n + dt, with C = alpha M::

    f_int(t_n)      bars (bilinear law, history advanced; a crushable lattice's module criterion
                    first, ldem.kernels.modules) and hexahedra at x(t_n) (viscous
                    hourglass forces of one-point elements with v(n-1/2))
    f_ext(t_n)      nodal force loads at their ramp value, plus any extra force terms, plus
                    the rigid bodies' contact forces (ldem.dynamics.contact)
    v(n+1/2)        = [(1 - alpha dt/2) v(n-1/2) + dt (f_ext - f_int) / m] / (1 + alpha dt/2)
    x(n+1)          = x(n) + dt v(n+1/2)
    constrained DOFs set to their prescribed value at t_n+1; reactions and their work

Energy increments of the step refer to t_n, with the mean velocity (v(n-1/2) + v(n+1/2)) / 2:
the kinetic energy at t_n, and the works of the step, which reach t_n + dt/2 (the work of the
viscous hourglass forces, dissipated, among them).

:func:`step` is the readable form: one kernel call per part. The solver runs the steps between
two outputs in one compiled call (ldem.kernels.driver, through :func:`advance`), which calls
the same per-chunk kernels in the same order (the rigid bodies' contact serially before the
chunks): the two agree bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ldem.dynamics.contact import ContactArrays, centre_steps, contact_forces
from ldem.dynamics.partition import Partition, node_runs
from ldem.dynamics.state import State
from ldem.kernels.owned import extended
from ldem.kernels.bars import bar_forces
from ldem.kernels.contact import FX
from ldem.kernels.driver import advance_steps, step_energies
from ldem.kernels.foam import foam_forces
from ldem.kernels.hex8 import hex_forces
from ldem.kernels.integrate import load_work_sum, update
from ldem.kernels.modules import module_range
from ldem.kernels.onepoint import point_forces


@dataclass(frozen=True, eq=False)
class Workspace:
    """What a step needs besides the state, made once per model and number of chunks (threads).

    part : the Partition (node owners, ghost rows, the chunks' bars and elements); the lean bar
    data of the kernels (ldem.kernels.bars, one row per bar and chunk that runs it): ab (r, 3)
    uint32 extended node ids and row of bar_table (n_kinds, 5) [L0, 1 / L0, EA, eps_c, eps_d],
    rec (r, 2) [eps_u, softening slope], hist (r,) history strain, crush (r,) compressive
    plastic strain ((0,) when no bar crushes), brk (r,) int32 break step, bar_home (n_bars,)
    the row that holds each bar's history for the state;
    the extended node arrays (n_rows, 3) of ldem.kernels.owned: X_ext, the two buffers of
    positions xa, xb and of velocities va, vb, the forces f and the viscous hourglass forces
    f_hg [N] ((0, 3) without viscous elements); f_ext (n_nodes, 3) [N] (the readable step);
    inv_mass, mass (n_nodes,) [1/kg, kg], fixed (n_nodes,) uint8 (bit d: DOF d constrained);
    node_runs : the chunks' nodes as runs, each all free or all held
    (ldem.dynamics.partition.node_runs); the constrained DOFs c_node, c_comp, c_group (n_c,) (node-set order within each
    constraint) with their chunk lists c_ids, c_lo and per-DOF terms c_f (n_c,), c_out
    (n_c, 4); c_moving (n_m,) the DOFs the compiled driver imposes (those of constraints that
    prescribe a motion or measure the load; a DOF held at rest at its reference position needs
    nothing beyond the leapfrog's hold) with their chunk lists c_moving_ids, c_moving_lo;
    the reaction of each constraint (n_constraints,) [N]; the force DOFs fd_node,
    fd_comp, fd_force (n_fd,), fd_ids, fd_lo, fd_last (the last entry of each DOF), fd_w;
    force_dofs ((ids, component) per force); parts (n_chunks, 2); contact : the rigid bodies'
    ContactArrays (ldem.dynamics.contact); cn_node, cn_lo : the contact nodes chunk by chunk,
    each node once (chunk c: cn_node[cn_lo[c]:cn_lo[c + 1]]); module_rows : the crushable
    modules' static arrays of ldem.kernels.modules (dnodes, dref, drow, copy_lo, copies, nnodes,
    nref, nrow, ncoef, inv_volume, sigma_c, eps_dm, m_lo: the modules of each chunk), zero rows
    without them.
    """

    part: Partition
    ab: np.ndarray
    bar_table: np.ndarray
    rec: np.ndarray
    hist: np.ndarray
    crush: np.ndarray
    brk: np.ndarray
    bar_home: np.ndarray
    X_ext: np.ndarray
    xa: np.ndarray
    xb: np.ndarray
    va: np.ndarray
    vb: np.ndarray
    f: np.ndarray
    f_hg: np.ndarray
    f_ext: np.ndarray
    inv_mass: np.ndarray
    mass: np.ndarray
    fixed: np.ndarray
    c_node: np.ndarray
    c_comp: np.ndarray
    c_group: np.ndarray
    c_ids: np.ndarray
    c_lo: np.ndarray
    c_f: np.ndarray
    c_out: np.ndarray
    c_moving: np.ndarray
    c_moving_ids: np.ndarray
    c_moving_lo: np.ndarray
    reaction: np.ndarray
    fd_node: np.ndarray
    fd_comp: np.ndarray
    fd_force: np.ndarray
    fd_ids: np.ndarray
    fd_lo: np.ndarray
    fd_last: np.ndarray
    fd_w: np.ndarray
    force_dofs: tuple
    parts: np.ndarray
    contact: ContactArrays
    cn_node: np.ndarray
    cn_lo: np.ndarray
    module_rows: tuple
    node_runs: tuple

    @property
    def n_chunks(self) -> int:
        return self.part.n_chunks

    @staticmethod
    def of(model, n_chunks: int | None = None) -> "Workspace":
        n = model.n_nodes
        n_chunks = max(1, numba.get_num_threads()) if n_chunks is None else n_chunks
        part = Partition.of(model, n_chunks)
        nodes, comps, groups = [], [], []
        fixed = np.zeros(n, np.uint8)
        for g, c in enumerate(model.constraints):
            ids = model.node_sets[c.node_set]
            for comp in c.components:
                nodes.append(ids)
                comps.append(np.full(len(ids), comp))
                groups.append(np.full(len(ids), g))
                fixed[ids] |= np.uint8(1 << comp)
        c_node, c_comp, c_group = (_cat(a) for a in (nodes, comps, groups))
        fd = [(ids, np.full(len(ids), f.component), np.full(len(ids), k))
              for k, f in enumerate(model.forces) for ids in [model.node_sets[f.node_set]]]
        fd_node, fd_comp, fd_force = (_cat([d[i] for d in fd]) for i in range(3))
        dof = 3 * fd_node + fd_comp
        fd_last = np.zeros(len(dof), np.int8)      # the last entry of each DOF (the force it keeps)
        fd_last[len(dof) - 1 - np.unique(dof[::-1], return_index=True)[1]] = 1
        mass = np.asarray(model.mass, np.float64)
        inv_mass = np.where(mass > 0, 1.0 / np.where(mass > 0, mass, 1.0), 0.0)
        bars = part.bars
        # each bar's history is read back from its row in the chunk of its first node
        home = np.flatnonzero(part.owner[model.bars.nodes[bars.ids, 0]] == np.repeat(
            np.arange(n_chunks), np.diff(bars.lo)))
        bar_home = np.empty(model.bars.n_bars, np.int64)
        bar_home[bars.ids[home]] = home
        c_ids, c_lo = part.dofs(c_node)
        measured = model.load.name if model.load is not None else None
        moves = np.array([c.displacement != 0.0 or c.name == measured for c in model.constraints], bool)
        c_moving = np.flatnonzero(moves[c_group]) if len(c_group) else np.zeros(0, np.int64)
        c_moving_ids, c_moving_lo = part.dofs(c_node[c_moving])
        fd_ids, fd_lo = part.dofs(fd_node)
        contact = ContactArrays.of(model)
        touched = np.unique(contact.ids)
        cn_ids, cn_lo = part.dofs(touched)
        table, kind, rec = model.bars.kernel_data()
        rows = part.n_rows
        viscous = model.hexes.has_viscous
        return Workspace(
            part=part, ab=np.ascontiguousarray(np.column_stack([bars.nodes, kind[bars.ids]]).astype(np.uint32)),
            bar_table=table, rec=rec[bars.ids], hist=np.zeros(len(bars.ids)),
            crush=np.zeros(len(bars.ids) if model.bars.crushes else 0), brk=np.full(len(bars.ids), -1, np.int32),
            bar_home=bar_home, X_ext=extended(model.X, part.ghost_node),
            xa=np.zeros((rows, 3)), xb=np.zeros((rows, 3)), va=np.zeros((rows, 3)), vb=np.zeros((rows, 3)),
            f=np.zeros((rows, 3)), f_hg=np.zeros((rows if viscous else 0, 3)), f_ext=np.zeros((n, 3)),
            inv_mass=inv_mass, mass=mass, fixed=fixed,
            c_node=c_node, c_comp=c_comp, c_group=c_group, c_ids=c_ids, c_lo=c_lo, c_f=np.zeros(len(c_node)),
            c_out=np.zeros((len(c_node), 4)), c_moving=c_moving, c_moving_ids=c_moving_ids, c_moving_lo=c_moving_lo,
            reaction=np.zeros(max(1, len(model.constraints))),
            fd_node=fd_node, fd_comp=fd_comp, fd_force=fd_force, fd_ids=fd_ids, fd_lo=fd_lo, fd_last=fd_last,
            fd_w=np.zeros(len(fd_node)), force_dofs=tuple((model.node_sets[f.node_set], f.component)
                                                          for f in model.forces),
            parts=np.zeros((n_chunks, 2)), contact=contact, cn_node=touched[cn_ids], cn_lo=cn_lo,
            module_rows=_module_rows(model.bars, model.X, bars.ids, bar_home, n_chunks),
            node_runs=node_runs(part.node_ids, part.node_lo, fixed))

    # --- the kernels' argument groups ----------------------------------------------------

    @property
    def bufs(self) -> tuple:
        return self.f, self.f_hg

    @property
    def nodes(self) -> tuple:
        return self.node_runs + (self.inv_mass, self.mass, self.fixed)

    @property
    def ghosts(self) -> tuple:
        return self.part.ghost_node, self.part.ghost_lo, len(self.mass)

    def cons(self, state) -> tuple:
        return (self.X_ext, self.c_node, self.c_comp, self.c_group, self.c_ids, self.c_lo, state.c_vel, self.c_f,
                self.c_out)

    def held_at_rest(self, state) -> bool:
        """Whether every constrained DOF outside c_moving is at rest at its reference position
        (then the driver may leave it to the leapfrog's hold: the constraint would set the same
        position and velocity, with no work)."""
        held = np.ones(len(self.c_node), bool)
        held[self.c_moving] = False
        i, d = self.c_node[held], self.c_comp[held]
        return bool(np.all(state.c_vel[held] == 0.0) and np.array_equal(state.x[i, d], self.X_ext[i, d]))

    def moving_cons(self, state) -> tuple:
        """:meth:`cons` of the DOFs c_moving alone (copies; :meth:`save_moving` writes them back)."""
        k = self.c_moving
        return (self.X_ext, self.c_node[k], self.c_comp[k], self.c_group[k], self.c_moving_ids, self.c_moving_lo,
                state.c_vel[k], self.c_f[k], self.c_out[k])

    def save_moving(self, state, cons) -> None:
        """Write the per-DOF arrays of :meth:`moving_cons` back; the held DOFs' terms are zero
        (their reactions are not summed: the driver reads only the load's)."""
        k = self.c_moving
        state.c_vel[k], self.c_f[k] = cons[6], cons[7]
        self.c_out[:] = 0.0
        self.c_out[k] = cons[8]

    @property
    def loads(self) -> tuple:
        return self.fd_node, self.fd_comp, self.fd_force, self.fd_ids, self.fd_lo, self.fd_last, self.fd_w

    def bars(self, model) -> tuple:
        return (self.ab, self.bar_table, self.rec, self.hist, self.crush, self.brk, self.part.bars.lo,
                int(model.bars.law))

    def modules(self, model, state: State) -> tuple:
        """The arguments of ldem.kernels.modules.module_chunk: the crushable modules' arrays, the
        bar rows and the modules' state (state.module_state: advanced in place)."""
        dnodes, dref, drow, copy_lo, copies, nnodes, nref, nrow, ncoef, inv_volume, sigma_c, eps_dm, m_lo = \
            self.module_rows
        W = state.module_state(model)
        return (dnodes, dref, drow, copy_lo, copies, nnodes, nref, nrow, ncoef, inv_volume, self.ab, self.bar_table,
                self.rec, self.hist, self.crush, int(model.bars.law), sigma_c, eps_dm, W, m_lo)

    def matrix_hexes(self, model) -> tuple:
        h, m = model.hexes, self.part.matrix
        return self.X_ext, m.nodes, m.lo, h.matrix_group.type_id[m.ids], h.K, h.dNdX

    def vector_hexes(self, model) -> tuple:
        h, p = model.hexes, self.part.vector
        return (p.nodes, p.lo, h.vector_group.type_id[p.ids]) + h.point.kernel_args()

    def foam(self, model, state: State) -> tuple:
        """The crushable-foam hexahedra's arrays and state (ldem.kernels.foam.foam_forces); zero
        rows without them."""
        if model.foam is not None:
            return model.foam.kernel_args() + state.foam_state(model)
        return _NO_FOAM

    # --- the state's arrays <-> the kernels' rows ----------------------------------------

    def load(self, state: State) -> None:
        """Copy positions, velocities, bar history and break steps of the state into the
        kernels' arrays (xa, va; the lean bar rows, every copy)."""
        n = len(self.mass)
        self.xa[:n] = state.x
        self.va[:n] = state.v
        self.hist[:] = state.eps_hist[self.part.bars.ids]
        if len(self.crush):
            self.crush[:] = state.eps_crush[self.part.bars.ids]
        self.brk[:] = state.break_step[self.part.bars.ids]

    def save_history(self, state: State) -> None:
        """Copy the lean rows' bar history and break steps back into the state."""
        state.eps_hist[:] = self.hist[self.bar_home]
        if len(self.crush):
            state.eps_crush[:] = self.crush[self.bar_home]
        state.break_step[:] = self.brk[self.bar_home]

    def save_motion(self, state: State, in_b: bool) -> None:
        """Copy positions and velocities back into the state, from (xb, vb) or (xa, va)."""
        n = len(self.mass)
        state.x[:] = (self.xb if in_b else self.xa)[:n]
        state.v[:] = (self.vb if in_b else self.va)[:n]


#: foam_forces' arguments of a model without crushable-foam hexahedra
_NO_FOAM = (np.zeros((0, 8), np.int64), np.zeros((0, 8, 3)), np.zeros(0), np.zeros((0, 4)), np.zeros((0, 3)),
            np.zeros((0, 6)), np.zeros(0))


def _module_rows(bars, X, row_bar, bar_home, n_chunks: int) -> tuple:
    """The static arrays of the crushable modules (Workspace.module_rows) from the BarSet, the
    reference positions X (n_nodes, 3) [m], the bar of each row (r,) and the home row of each
    bar (n_bars,)."""
    cm = bars.modules
    if cm is None:
        z = np.zeros(0)
        return (np.zeros((0, 8, 2), np.int64), np.zeros((0, 8, 3)), np.zeros((0, 8), np.int64), np.zeros(1, np.int64),
                np.zeros(0, np.int64), np.zeros((0, 18, 2), np.int64), np.zeros((0, 18, 3)), np.zeros((0, 18), np.int64),
                np.zeros((0, 18)), z, z, z, np.zeros(n_chunks + 1, np.int64))
    diag = cm.diagonals
    n_mod = len(diag)
    flat = diag.reshape(-1)
    order = np.argsort(row_bar, kind="stable")
    first = np.searchsorted(row_bar[order], flat)
    count = np.bincount(row_bar, minlength=bars.n_bars)[flat]
    copy_lo = np.concatenate([[0], np.cumsum(count)]).astype(np.int64)
    copies = order[np.repeat(first, count) + np.arange(copy_lo[-1]) - np.repeat(copy_lo[:-1], count)]
    has = cm.normals >= 0
    safe = np.where(has, cm.normals, 0)
    nrow = np.where(has, bar_home[safe], -1).astype(np.int64)
    ncoef = np.where(has, cm.share, 0.0) / cm.volume[:, None]
    m_lo = np.linspace(0, n_mod, n_chunks + 1).round().astype(np.int64)
    ref = X[bars.nodes[:, 1]] - X[bars.nodes[:, 0]]
    return (np.ascontiguousarray(bars.nodes[diag]).astype(np.int64), np.ascontiguousarray(ref[diag]),
            bar_home[diag].astype(np.int64), copy_lo, copies.astype(np.int64),
            np.ascontiguousarray(bars.nodes[safe]).astype(np.int64), np.ascontiguousarray(ref[safe]), nrow,
            np.ascontiguousarray(ncoef), 1.0 / cm.volume, np.asarray(cm.sigma_c, np.float64),
            np.ascontiguousarray(bars.eps_d[diag[:, 0]], np.float64), m_lo)


def _cat(arrays) -> np.ndarray:
    return np.concatenate(arrays).astype(np.int64) if arrays else np.zeros(0, np.int64)


@dataclass(frozen=True)
class StepEnergy:
    """Energy of one step [J]: kinetic energy at t_n, and the external work, the work of
    damping and the work of the viscous hourglass forces of the step (t_n - dt/2 to
    t_n + dt/2)."""

    kinetic: float
    work_external: float
    work_damping: float
    work_hourglass_damping: float = 0.0


def internal_forces(model, state: State, work: Workspace) -> None:
    """Internal forces of bars and hexahedra at state.x (the viscous hourglass forces with
    state.v), added into work.f (and work.f_hg) at the nodes' rows [N] (the update clears
    them); advances the bar history (state.eps_hist) and records breaks at state.step."""
    w = work
    w.load(state)
    gn = w.part.ghost_node
    n = len(w.mass)
    w.xa[n:] = w.xa[gn]                    # the ghost rows (ldem.kernels.owned)
    w.va[n:] = w.va[gn]
    modules = w.modules(model, state)
    n_modules = modules[-1][-1]     # m_lo[-1]
    if n_modules:                   # the module criterion, before the bars (ldem.kernels.modules)
        module_range(w.xa, *modules[:-1], 0, n_modules)
    ab, table, rec, hist, crush, brk, lo, law = w.bars(model)
    bar_forces(w.xa, ab, table, rec, hist, crush, brk, lo, state.step, law, w.f)
    hex_forces(w.xa, *w.matrix_hexes(model), w.f)
    point_forces(w.xa, w.va, *w.vector_hexes(model), w.f, w.f_hg)
    if model.foam is not None:   # serial, into the nodes' own rows, after the elastic one-point forces
        foam_forces(w.xa, *w.foam(model, state), w.f)
    w.save_history(state)


def external_forces(model, t: float, f_ext, work: Workspace) -> None:
    """Set f_ext (n_nodes, 3) [N] to the nodal force loads at time t [s]."""
    for f, (ids, comp) in zip(model.forces, work.force_dofs):
        f_ext[ids, comp] = f.value(t) / len(ids)


def step(model, state: State, dt: float, *, alpha: float = 0.0, forces=(), work: Workspace | None = None,
         on_forces=None) -> StepEnergy:
    """Advance ``state`` by one explicit step from t_n = state.step dt to t_n + dt.

    model : the Model; dt : time step [s]; alpha : mass-proportional damping [1/s]; forces :
    extra force terms, each with ``add(model, state, f_ext)`` adding its forces at t_n [N] and
    returning nothing (their work enters through the nodes they load); work : the Workspace
    (made here if None); on_forces : optional callable(state) called once the forces at t_n
    are known, before the update (where a history row is taken). The rigid bodies' contact
    forces at t_n join the external forces; their work is that of the moving bodies
    (ldem.dynamics.contact). Updates state in place and returns the step's energies.
    """
    w = work if work is not None else Workspace.of(model)
    n = state.step
    internal_forces(model, state, w)
    touching = w.contact.n_bodies > 0
    if touching:
        body_work = contact_forces(model, state, n, dt, w.contact)
        w.f[:len(w.mass)] -= w.contact.f
    loaded = bool(model.forces) or bool(forces)
    values = np.array([f.value(n * dt) / len(ids) for f, (ids, _) in zip(model.forces, w.force_dofs)], np.float64)
    if loaded:
        w.f_ext[:] = 0.0
        external_forces(model, n * dt, w.f_ext, w)
        for term in forces:
            term.add(model, state, w.f_ext)
        w.f[:len(w.mass)] -= w.f_ext       # the update takes f_int - f_ext
    if on_forces is not None:
        on_forces(state)
    group_u = np.array([c.value((n + 1) * dt) for c in model.constraints], dtype=np.float64)
    update(w.xa, w.xb, w.va, w.vb, w.bufs, w.nodes, w.ghosts, w.cons(state), w.loads, values, group_u, dt, alpha,
           w.parts)
    if forces:   # extra terms load any DOF: the work of all of f_ext, with the mean velocity
        load_work = float(np.sum(w.f_ext * 0.5 * (state.v + w.vb[:len(w.mass)])))
    else:
        load_work = load_work_sum(w.fd_last, w.fd_w)
    kinetic, c_work, damping, hourglass = step_energies(w.parts, w.c_group, w.c_out, w.reaction, load_work, dt,
                                                        alpha, loaded, w.f_hg.shape[0] > 0)
    if touching:
        c_work += body_work
    w.save_motion(state, in_b=True)
    state.work_external += c_work
    state.work_damping += damping
    state.work_hourglass_damping += hourglass
    state.step = n + 1
    state.t = state.step * dt
    return StepEnergy(kinetic=kinetic, work_external=c_work, work_damping=damping, work_hourglass_damping=hourglass)


def load_measure(model, work: Workspace, first: int, n: int, dt: float) -> tuple:
    """(group, factor, values (n,), body, column) of the load over steps first..first+n-1 as the
    driver takes it (ldem.kernels.driver.advance_steps): factor x the reaction of constraint
    ``group``, or (body >= 0) factor x column ``column`` of the rigid body's contact sums (its
    force on the structure along the load's component), or factor x values, the applied total
    of the load's force at t_n; (-1, 0, zeros, -1, 0) without a load. The same numbers as
    ldem.dynamics.solver.load_of."""
    m = model.load
    if m is None:
        return -1, 0.0, np.zeros(n), -1, 0
    for g, c in enumerate(model.constraints):
        if c.name == m.name:
            return g, m.sign * m.scale, np.zeros(n), -1, 0
    for b, c in enumerate(model.contacts):
        if c.name == m.name:
            return -1, m.sign * m.scale, np.zeros(n), b, FX + m.component
    steps = np.arange(first, first + n)
    return -1, m.sign * m.scale, model.force(m.name).values((steps + 1) * dt - dt), -1, 0


def advance(model, state: State, dt: float, n: int, work: Workspace, *, alpha: float = 0.0,
            peak: tuple = (0.0, 0.0)) -> tuple:
    """Take ``n`` steps, what n calls of :func:`step` do, in one compiled call
    (ldem.kernels.driver.advance_steps); returns (peak load [N], its time [s]): ``peak``
    updated by the load after each step. The prescribed displacements and force loads of the
    n steps are evaluated here, as arrays (Constraint.values, Force.values)."""
    w = work
    if n <= 0:
        return peak
    steps = np.arange(state.step, state.step + n)
    group_u = np.empty((n, len(model.constraints)))
    for g, c in enumerate(model.constraints):
        group_u[:, g] = c.values((steps + 1) * dt)
    f_vals = np.empty((n, len(model.forces)))
    for k, (f, (ids, _)) in enumerate(zip(model.forces, w.force_dofs)):
        f_vals[:, k] = f.values(steps * dt) / len(ids)
    acc = np.array([state.work_external, state.work_damping, state.work_hourglass_damping, peak[0], peak[1],
                    state.work_friction])
    a = w.contact
    contact = (a.ids, a.lo, a.k, a.body, *centre_steps(model, steps, dt), state.theta, a.f, state.anchor, a.fc, a.out,
               w.cn_node, w.cn_lo)
    w.load(state)
    moving = len(w.c_moving) < len(w.c_node) and w.held_at_rest(state)
    cons = w.moving_cons(state) if moving else w.cons(state)
    in_b = advance_steps(state.step, n, dt, alpha, w.xa, w.xb, w.va, w.vb, w.bufs, w.nodes, w.ghosts, w.bars(model),
                         w.matrix_hexes(model), w.vector_hexes(model), w.foam(model, state),
                         w.modules(model, state), cons, w.loads,
                         w.reaction, group_u,
                         f_vals, bool(model.forces), load_measure(model, w, state.step, n, dt), contact, acc)
    if moving:
        w.save_moving(state, cons)
    w.save_history(state)
    w.save_motion(state, in_b=bool(in_b))
    state.work_external, state.work_damping, state.work_hourglass_damping = (float(v) for v in acc[:3])
    state.work_friction = float(acc[5])
    state.step += n
    state.t = state.step * dt
    return float(acc[3]), float(acc[4])
