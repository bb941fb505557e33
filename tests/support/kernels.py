"""Calls of the owner-computes force and update kernels from plain model-order arrays (tests).

The kernels take the elements of each chunk with extended node ids (ldem.kernels.owned); these
helpers give every chunk a block of consecutive node ids, build the chunk lists and ghost
rows, run the kernel and return the forces in model order (the ghost rows dropped), so that a
test can compare with the NumPy references and across numbers of chunks.
"""

from __future__ import annotations

import numpy as np

from ldem.dynamics.partition import node_runs
from ldem.kernels import bars as kb
from ldem.kernels import hex8, onepoint
from ldem.kernels.integrate import update
from ldem.kernels.owned import chunk_layout, extended


def owners(n_nodes: int, n_chunks: int) -> np.ndarray:
    """Chunk c owns the c-th block of consecutive node ids."""
    return (np.arange(n_nodes) * n_chunks // max(n_nodes, 1)).astype(np.int32)


def layout(elements, n_nodes, n_chunks):
    """((ids, nodes, lo), ghost_node) of one kind of elements."""
    lists, ghost_node, _ = chunk_layout(owners(n_nodes, n_chunks), n_chunks, [elements])
    return lists[0], ghost_node


def bar_forces(x, bars, L0, EA, eps_p, eps_u, hist, brk, step, law, n_chunks=1, crush=None, eps_c=None,
               eps_d=None):
    """Bar forces (n_nodes, 3) [N]; hist and brk (n_bars,) advanced in place; with crushing
    (eps_c, eps_d (n_bars,) [-]) also the compressive plastic strains ``crush`` (n_bars,)."""
    n = len(x)
    (ids, ab, lo), gn = layout(bars, n, n_chunks)
    h, b = hist[ids].copy(), brk[ids].astype(np.int32)
    c = crush[ids].copy() if crush is not None else np.zeros(0)
    f = np.zeros((n + len(gn), 3))
    table, kind, rec = kb.bar_data(L0, EA, eps_p, eps_u, eps_c, eps_d)
    abk = np.column_stack([ab, kind[ids]]).astype(np.uint32)
    kb.bar_forces(extended(np.asarray(x, float), gn), abk, table, rec[ids], h, c, b, lo, step, law, f)
    hist[ids], brk[ids] = h, b           # the copies of a halo bar agree
    if crush is not None:
        crush[ids] = c
    return f[:n]


def hex_forces(x, X, hexes, tid, K, dNdX, n_chunks=1):
    """Matrix-kernel hexahedron forces (n_nodes, 3) [N]."""
    n = len(x)
    (ids, nodes, lo), gn = layout(hexes, n, n_chunks)
    f = np.zeros((n + len(gn), 3))
    hex8.hex_forces(extended(np.asarray(x, float), gn), extended(np.asarray(X, float), gn), nodes, lo,
                    np.asarray(tid, np.int32)[ids], K, dNdX, f)
    return f[:n]


def point_forces(x, v, hexes, tid, args, viscous, n_chunks=1):
    """Vector-kernel forces (f, viscous part), each (n_nodes, 3) [N]; args: OnePointData.kernel_args()."""
    n = len(x)
    (ids, nodes, lo), gn = layout(hexes, n, n_chunks)
    f = np.zeros((n + len(gn), 3))
    hg = np.zeros((n + len(gn) if viscous else 0, 3))
    onepoint.point_forces(extended(np.asarray(x, float), gn), extended(np.asarray(v, float), gn), nodes, lo,
                          np.asarray(tid, np.int32)[ids], *args, f, hg)
    return f[:n], (hg[:n] if viscous else np.zeros((n, 3)))


def leapfrog(x, v, f_int, f_ext, inv_mass, free, dt, alpha, n_chunks=1):
    """The time update of every node with internal forces f_int and loads f_ext; ``free``
    (n_nodes, 3) 0.0 masks a DOF (its velocity set to 0, no prescribed value); x, v updated in
    place; returns (damping power [W], kinetic energy [J]) at t_n."""
    n = len(x)
    own = owners(n, n_chunks)
    node_ids = np.argsort(own, kind="stable").astype(np.int32)
    node_lo = np.searchsorted(own[node_ids], np.arange(n_chunks + 1)).astype(np.int64)
    f = np.asarray(f_int - f_ext, float).copy()
    fixed = ((free == 0.0) * (1 << np.arange(3))).sum(axis=1).astype(np.uint8)
    mass = np.where(inv_mass > 0, 1.0 / np.where(inv_mass > 0, inv_mass, 1.0), 0.0)
    zi, zf = np.zeros(0, np.int64), np.zeros(0)
    lo = np.zeros(n_chunks + 1, np.int64)
    cons = (np.zeros((n, 3)), zi, zi, zi, zi.astype(np.int32), lo, zf, zf, np.zeros((0, 4)))
    loads = (zi, zi, zi, zi.astype(np.int32), lo, zi.astype(np.int8), zf)
    parts = np.zeros((n_chunks, 2))
    x_out, v_out = np.empty_like(x), np.empty_like(v)
    nodes = node_runs(node_ids, node_lo, fixed) + (inv_mass, mass, fixed)
    update(x, x_out, v, v_out, (f, np.zeros((0, 3))), nodes,
           (zi, lo, n), cons, loads, zf, zf, dt, alpha, parts)
    x[:], v[:] = x_out, v_out
    mv2 = parts[:, 0].sum()
    return alpha * mv2, 0.5 * mv2
