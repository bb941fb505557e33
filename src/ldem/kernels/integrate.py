"""Central-difference time update with lumped mass and mass-proportional damping (eq. 3).

With C = alpha M the equation of node i is m (a + alpha v) = f_ext - f_int, and the
central-difference (leapfrog) update over a step dt is::

    v(n+1/2) = [(1 - alpha dt/2) v(n-1/2) + dt (f_ext - f_int) / m] / (1 + alpha dt/2)
    x(n+1)   = x(n) + dt v(n+1/2)

The update of one chunk (ldem.kernels.owned) reads the positions and velocities of its own
nodes from (x, v) and writes them to (x_out, v_out), so that other chunks may still read the
old positions of these nodes in the same parallel region (the compiled driver,
ldem.kernels.driver, runs forces and update of a chunk back to back). The force array f holds
f_int - f_ext at the start of the update (the loads are subtracted from the internal forces:
:func:`subtract_loads`), and is cleared by it.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ldem.kernels.constraints import constrain, keep_forces
from ldem.kernels.owned import clear_ghosts


@nb.njit(cache=True, inline="always")
def subtract_loads(f, fd_node, fd_comp, fd_force, fd_ids, fd_last, lo, hi, values):
    """f -= the nodal force loads at the force DOFs fd_ids[lo:hi]: values (n_forces,) is each
    node's share of each force [N]; a DOF loaded twice keeps its last force (fd_last)."""
    for k in range(lo, hi):
        j = fd_ids[k]
        if fd_last[j]:
            f[fd_node[j], fd_comp[j]] -= values[fd_force[j]]


@nb.njit(cache=True, inline="always")
def _leapfrog(x, x_out, v, v_out, f, i, w, held, c1, dt):
    """The damped leapfrog of node i (module docstring) with w = c2 / m, its DOFs in the bits
    of ``held`` kept at rest; clears f[i]; returns sum_d vm_d^2 of the mean velocity [m2/s2]."""
    p = 0.0
    for d in range(3):
        v_old = v[i, d]
        v_new = 0.0 if (held >> d) & 1 else c1 * v_old - w * f[i, d]
        f[i, d] = 0.0
        v_out[i, d] = v_new
        x_out[i, d] = x[i, d] + dt * v_new
        vm = 0.5 * (v_old + v_new)
        p += vm * vm
    return p


@nb.njit(cache=True)
def update_chunk(c, x, x_out, v, v_out, bufs, nodes, ghosts, cons, loads, values, group_u, dt, alpha, parts):
    """The time update of chunk c: leapfrog of its nodes, its constrained DOFs, the energy
    terms of its nodes into parts[c] (sum m vm^2, power of the
    viscous hourglass forces) and of its DOFs into the per-DOF arrays of ``cons`` and
    ``loads``; clears its forces.

    x, v : (n_rows, 3) positions x(t_n) [m] and velocities v(t_n - dt/2) [m/s] (read);
    x_out, v_out : x(t_n + dt), v(t_n + dt/2) of the chunk's nodes (written; may be x, v);
    bufs = (f, f_hg): f_int - f_ext (n_rows, 3) [N] and the viscous hourglass forces (same
    shape, or (0, 3)), both cleared; nodes = (runs, run_lo, inv_mass, mass, fixed): the own
    nodes of the chunks as runs [first, end) of consecutive ids, each all free or all with a
    DOF held (chunk c: runs run_lo[c]:run_lo[c + 1]; ldem.dynamics.partition.node_runs), inverse masses and
    masses (n_nodes,) [1/kg, kg], fixed (n_nodes,) uint8 bit d set when DOF d is constrained; ghosts =
    (ghost_node, ghost_lo, n_nodes) (ldem.kernels.owned); cons = (X, c_node, c_comp, c_group,
    c_ids, c_lo, c_vel, c_f, c_out) (ldem.kernels.constraints.constrain); loads = (fd_node,
    fd_comp, fd_force, fd_ids, fd_lo, fd_last, fd_w): force DOFs, fd_w (n_fd,) set to the
    load's power at each; values (n_forces,) [N]; group_u (n_groups,) [m]; dt [s]; alpha
    [1/s]; parts (n_chunks, 2).
    """
    f, f_hg = bufs
    runs, run_lo, inv_mass, mass, fixed = nodes
    ghost_node, ghost_lo, n_nodes = ghosts
    X, c_node, c_comp, c_group, c_ids, c_lo, c_vel, c_f, c_out = cons
    fd_node, fd_comp, fd_force, fd_ids, fd_lo, fd_last, fd_w = loads
    c1 = (1.0 - 0.5 * alpha * dt) / (1.0 + 0.5 * alpha * dt)
    c2 = dt / (1.0 + 0.5 * alpha * dt)
    keep_forces(f, c_node, c_comp, c_ids, c_lo[c], c_lo[c + 1], c_f)
    mv2 = 0.0
    for r in range(run_lo[c], run_lo[c + 1]):
        i0, i1 = runs[r, 0], runs[r, 1]
        if fixed[i0] == 0:          # a run of free nodes: the same loop without the held test
            for i in range(i0, i1):
                p = _leapfrog(x, x_out, v, v_out, f, i, c2 * inv_mass[i], 0, c1, dt)
                mv2 += mass[i] * p
        else:
            for i in range(i0, i1):
                p = _leapfrog(x, x_out, v, v_out, f, i, c2 * inv_mass[i], fixed[i], c1, dt)
                mv2 += mass[i] * p
    constrain(x, x_out, v_out, X, mass, c_node, c_comp, c_group, c_ids, c_lo[c], c_lo[c + 1], c_vel, c_f, group_u,
              dt, alpha, c_out)
    hg = 0.0
    if f_hg.shape[0] > 0:
        for r in range(run_lo[c], run_lo[c + 1]):
            for i in range(runs[r, 0], runs[r, 1]):
                p = 0.0
                for d in range(3):
                    p += f_hg[i, d] * 0.5 * (v[i, d] + v_out[i, d])
                    f_hg[i, d] = 0.0
                hg += p
        clear_ghosts(f_hg, ghost_lo, n_nodes, c)
    clear_ghosts(f, ghost_lo, n_nodes, c)
    for k in range(fd_lo[c], fd_lo[c + 1]):
        j = fd_ids[k]
        i, d = fd_node[j], fd_comp[j]
        fd_w[j] = values[fd_force[j]] * 0.5 * (v[i, d] + v_out[i, d])
    parts[c, 0] = mv2
    parts[c, 1] = hg


@nb.njit(cache=True, parallel=True)
def update(x, x_out, v, v_out, bufs, nodes, ghosts, cons, loads, values, group_u, dt, alpha, parts):
    """The time update of every chunk (:func:`update_chunk`), one chunk per thread."""
    for c in nb.prange(parts.shape[0]):
        update_chunk(np.int64(c), x, x_out, v, v_out, bufs, nodes, ghosts, cons, loads, values, group_u, dt, alpha, parts)


@nb.njit(cache=True)
def load_work_sum(fd_last, fd_w):
    """sum of the loads' power over the force DOFs, each DOF once (its last entry) [W]."""
    total = 0.0
    for j in range(fd_w.shape[0]):
        if fd_last[j]:
            total += fd_w[j]
    return total
