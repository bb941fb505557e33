"""The compiled step driver: many explicit steps in one Numba call (ldem.dynamics.step).

Each step is one parallel region: chunk c (ldem.kernels.owned) fills its ghost rows, computes
the forces of its bars and hexahedra at x(t_n) into the rows of its own nodes, subtracts its
nodal force loads, and updates its nodes and constrained DOFs
(ldem.kernels.integrate.update_chunk). The positions and velocities alternate between two
buffers (a chunk reads the old positions of the halo nodes that another chunk updates in the
same region); the serial part after the region sums the energy terms in a fixed order,
accumulates the works and follows the peak load. A model with crushable-foam hexahedra takes
two regions per step, the forces and the update, with the serial foam kernel between them
(it adds into the rows of any chunk's nodes); one with crushable lattice modules takes a region
for the module criterion first (ldem.kernels.modules: it writes the plastic strains of bar rows
of any chunk). These are the calls of
ldem.dynamics.step.step, in the same order, so that the driver and the step agree bit for bit.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ldem.kernels.bars import bar_chunk
from ldem.kernels.constraints import constraint_sums
from ldem.kernels.contact import contact_step
from ldem.kernels.foam import foam_forces
from ldem.kernels.hex8 import hex_chunk
from ldem.kernels.integrate import load_work_sum, subtract_loads, update_chunk
from ldem.kernels.modules import module_chunk
from ldem.kernels.onepoint import point_chunk
from ldem.kernels.owned import fill_ghosts


@nb.njit(cache=True)
def step_energies(parts, c_group, c_out, reaction, load_work, dt, alpha, loaded, viscous):
    """(kinetic energy at t_n [J], external work, damping work, hourglass damping work of the
    step [J]) from the chunks' energy terms parts (n_chunks, 2) and the constrained DOFs'
    c_out (n_c, 4); sets reaction (n_groups,) [N]. load_work : power of the nodal force loads
    at the mean velocity [W] (counted when ``loaded``); viscous : viscous hourglass forces."""
    mv2 = 0.0
    hg = 0.0
    for c in range(parts.shape[0]):
        mv2 += parts[c, 0]
        hg += parts[c, 1]
    work, dke, dpow = constraint_sums(c_group, c_out, reaction)
    c_work = work
    if loaded:
        c_work += dt * load_work
    damping = (alpha * mv2 + dpow) * dt
    hourglass = dt * hg if viscous else 0.0
    return 0.5 * mv2 + dke, c_work, damping, hourglass


@nb.njit(cache=True)
def _chunk_forces(c, step, xi, vi, f, f_hg, ghosts, bars, mhex, phex, viscous):
    """Chunk c's ghost rows and the forces of its bars and hexahedra at xi (vi) into f (f_hg)."""
    ghost_node, ghost_lo, n_nodes = ghosts
    ab, table, rec, hist, crush, brk, bar_lo, law = bars
    X, m_nodes, m_lo, m_type, K, dNdX = mhex
    p_nodes, p_lo, p_type, pb, pgamma, pbeta, paffine, pvolume, pKq, pcq, pmoduli, pkind, pbox = phex
    fill_ghosts(xi, ghost_node, ghost_lo, n_nodes, c)
    if viscous:
        fill_ghosts(vi, ghost_node, ghost_lo, n_nodes, c)
    bar_chunk(xi, ab, table, rec, hist, crush, brk, bar_lo, step, law, c, f)
    hex_chunk(xi, X, m_nodes, m_lo, m_type, K, dNdX, c, f)
    point_chunk(xi, vi, p_nodes, p_lo, p_type, pb, pgamma, pbeta, paffine, pvolume, pKq, pcq, pmoduli, pkind, pbox,
                c, f, f_hg)


@nb.njit(cache=True)
def _chunk_update(c, xi, xo, vi, vo, bufs, nodes, ghosts, cons, loads, fv, gu, dt, alpha, parts, touching, f_c,
                  cn_node, cn_lo):
    """Chunk c's contact forces and nodal force loads subtracted from its rows of f, and the
    update of its nodes (ldem.kernels.integrate.update_chunk)."""
    f = bufs[0]
    fd_node, fd_comp, fd_force, fd_ids, fd_lo, fd_last, fd_w = loads
    if touching:
        for j in range(cn_lo[c], cn_lo[c + 1]):
            i = cn_node[j]
            f[i, 0] -= f_c[i, 0]
            f[i, 1] -= f_c[i, 1]
            f[i, 2] -= f_c[i, 2]
    subtract_loads(f, fd_node, fd_comp, fd_force, fd_ids, fd_last, fd_lo[c], fd_lo[c + 1], fv)
    update_chunk(c, xi, xo, vi, vo, bufs, nodes, ghosts, cons, loads, fv, gu, dt, alpha, parts)


@nb.njit(cache=True, parallel=True)
def advance_steps(first, n, dt, alpha, xa, xb, va, vb, bufs, nodes, ghosts, bars, mhex, phex, foam, modules, cons, loads,
                  reaction, group_u, f_vals, loaded, measure, contact, acc):
    """Take n steps from step ``first`` on the extended node arrays (ldem.kernels.owned): xa,
    va (n_rows, 3) hold x(t_first) [m], v(t_first - dt/2) [m/s]; returns 0 when the result is
    in (xa, va), 1 when it is in (xb, vb). Chunk indices are passed on as int64 (a prange
    index may be unsigned), so that each chunk kernel compiles once.

    bufs = (f, f_hg), nodes, ghosts, cons, loads : as ldem.kernels.integrate.update_chunk;
    bars = (ab, table, rec, hist, crush, brk, lo, law) (ldem.kernels.bars.bar_forces); mhex = (X, nodes, lo,
    type, K, dNdX) (ldem.kernels.hex8.hex_forces, X extended); phex = (nodes, lo, type, b,
    gamma, beta, affine, volume, Kq, cq, moduli, hg_kind, box) (ldem.kernels.onepoint.point_forces);
    foam = (nodes, b, volume, elastic, strength, eps_p, w_p) of the crushable-foam hexahedra
    (ldem.kernels.foam.foam_forces; none: zero rows), eps_p and w_p advanced; modules : the
    crushable modules' arrays (ldem.kernels.modules.module_chunk; none: zero rows), their
    plastic strains advanced; reaction
    (n_groups,) [N]; group_u (n, n_groups) prescribed displacements at the end of each step [m]; f_vals (n, n_forces) each node's share of each force load at the start of each
    step [N]; loaded : the model has force loads; measure = (group, factor, values): the load
    of a step is factor x the reaction of constraint ``group``, or (group -1) factor x
    values[k] (n,); contact : the rigid bodies' arrays of ldem.kernels.contact.contact_step (the
    centres per step), then cn_node, cn_lo: the contact nodes of each chunk, each node once
    (chunk c: cn_node[cn_lo[c]:cn_lo[c + 1]]), the only rows the contact forces load; acc (6,)
    [work_external, work_damping, work_hourglass_damping, peak load, time of the peak, work of
    the slip] added to / updated.
    """
    f, f_hg = bufs
    fo_nodes, fo_b, fo_volume, fo_elastic, fo_strength, fo_eps_p, fo_w_p = foam
    crushable = fo_nodes.shape[0] > 0
    n_modules = modules[-1][-1]
    fd_last, fd_w = loads[5], loads[6]
    c_group, c_out = cons[3], cons[8]
    group, factor, values, m_body, m_column = measure
    c_ids, c_lo, c_k, c_body, c_at, c_before, c_after, thetas, f_c, anchor, c_fc, c_outs, cn_node, cn_lo = contact
    touching = c_body.shape[0] > 0
    n_chunks = nodes[1].shape[0] - 1
    parts = np.zeros((n_chunks, 2))
    viscous = f_hg.shape[0] > 0
    xi, xo, vi, vo = xa, xb, va, vb
    for k in range(n):
        step = first + k
        gu = group_u[k]
        fv = f_vals[k]
        body_work = 0.0
        if touching:
            body_work, dissipated = contact_step(xi, c_ids, c_lo, c_k, c_body, c_at[k], c_before[k], c_after[k], thetas,
                                                 f_c, anchor, c_fc, c_outs)
            acc[5] += dissipated
        if n_modules > 0:
            for c in nb.prange(n_chunks):
                module_chunk(xi, modules, np.int64(c))
        if crushable:
            for c in nb.prange(n_chunks):
                _chunk_forces(np.int64(c), step, xi, vi, f, f_hg, ghosts, bars, mhex, phex, viscous)
            foam_forces(xi, fo_nodes, fo_b, fo_volume, fo_elastic, fo_strength, fo_eps_p, fo_w_p, f)
            for c in nb.prange(n_chunks):
                _chunk_update(np.int64(c), xi, xo, vi, vo, bufs, nodes, ghosts, cons, loads, fv, gu, dt, alpha, parts,
                              touching, f_c, cn_node, cn_lo)
        else:
            for c in nb.prange(n_chunks):
                _chunk_forces(np.int64(c), step, xi, vi, f, f_hg, ghosts, bars, mhex, phex, viscous)
                _chunk_update(np.int64(c), xi, xo, vi, vo, bufs, nodes, ghosts, cons, loads, fv, gu, dt, alpha, parts,
                              touching, f_c, cn_node, cn_lo)
        kinetic, c_work, damping, hourglass = step_energies(parts, c_group, c_out, reaction,
                                                            load_work_sum(fd_last, fd_w), dt, alpha, loaded, viscous)
        if touching:
            c_work += body_work
        acc[0] += c_work
        acc[1] += damping
        acc[2] += hourglass
        if m_body >= 0:
            load = factor * c_outs[m_body, m_column]
        else:
            load = factor * (reaction[group] if group >= 0 else values[k])
        if load > acc[3]:
            acc[3] = load
            acc[4] = (step + 1) * dt - dt
        xi, xo = xo, xi
        vi, vo = vo, vi
    return n % 2
