"""Owner-computes chunks: how the force kernels split the work between threads without buffers.

Every node belongs to one chunk (its owner). Chunk c runs every bar and element that touches
one of its nodes, and adds forces only into rows that no other chunk writes: the rows of its
own nodes, and one ghost row per node of another chunk that its elements touch (the halo, a
thin layer where the chunks meet). So all chunks add into one force array f and nothing is
summed afterwards; an element of the halo runs in each chunk it touches, and each keeps the
forces of its own nodes.

The kernels work on extended node arrays of n_nodes + n_ghosts rows: the model's nodes, then
the ghost rows of chunk 0, chunk 1, ... At the start of a step each chunk copies the
positions (and velocities) of its ghosts' nodes into its ghost rows (:func:`fill_ghosts`);
the forces added to ghost rows are dropped (:func:`clear_ghosts`). The element lists of the
chunks are stored one after the other, chunk c at rows ``lo[c]:lo[c + 1]``, with node ids
(uint32: no sign test when indexing) into the extended rows. Within a chunk the elements keep
their global order, so every node receives its contributions in the same order whatever the
number of chunks: forces and motion are the same, bit for bit, on any number of threads.
"""

from __future__ import annotations

import numba as nb
import numpy as np


def chunk_layout(owner, n_chunks: int, kinds) -> tuple:
    """The chunk lists of several kinds of elements under the node owners ``owner``
    (n_nodes,) int in [0, n_chunks).

    kinds : sequence of (n_k, m_k) node-id arrays (bars, hexahedra, ...). Returns (lists,
    ghost_node, ghost_lo): per kind (ids (r,) int64 the element of each row, nodes (r, m_k)
    uint32 extended node ids, lo (n_chunks + 1,) int64); ghost_node (n_ghosts,) int64 the node
    of each ghost row (row n_nodes + k), ghost_lo (n_chunks + 1,) int64 (chunk c: ghosts
    ghost_lo[c]:ghost_lo[c + 1]).
    """
    owner = np.asarray(owner)
    n = len(owner)
    kinds = [np.asarray(e, dtype=np.int64) for e in kinds]
    rows = [dict(ids=[], nodes=[], lo=[0]) for _ in kinds]
    ghost_node, ghost_lo = [], [0]
    for c in range(n_chunks):
        sel = [np.flatnonzero((owner[e] == c).any(axis=1)) if len(e) else np.zeros(0, np.int64) for e in kinds]
        touched = np.unique(np.concatenate([e[s].ravel() for e, s in zip(kinds, sel)] + [np.zeros(0, np.int64)]))
        ghosts = touched[owner[touched] != c]
        row_of = np.arange(n, dtype=np.int64)
        row_of[ghosts] = n + ghost_lo[-1] + np.arange(len(ghosts))
        ghost_node.append(ghosts)
        ghost_lo.append(ghost_lo[-1] + len(ghosts))
        for r, e, s in zip(rows, kinds, sel):
            r["ids"].append(s)
            r["nodes"].append(row_of[e[s]])
            r["lo"].append(r["lo"][-1] + len(s))
    lists = [(np.concatenate(r["ids"]).astype(np.int64),
              np.concatenate(r["nodes"]).reshape(-1, e.shape[1]).astype(np.uint32), np.array(r["lo"], np.int64))
             for r, e in zip(rows, kinds)]
    return lists, np.concatenate(ghost_node).astype(np.int64), np.array(ghost_lo, np.int64)


def extended(a, ghost_node) -> np.ndarray:
    """The rows of a (n_nodes, ...) and then those of its ghost rows, as a new array."""
    return np.ascontiguousarray(np.concatenate([a, a[ghost_node]]))


@nb.njit(cache=True, inline="always")
def fill_ghosts(x, ghost_node, ghost_lo, n_nodes, c):
    """Copy into chunk c's ghost rows of x (n_nodes + n_ghosts, 3) the rows of their nodes."""
    for k in range(ghost_lo[c], ghost_lo[c + 1]):
        i = ghost_node[k]
        for d in range(3):
            x[n_nodes + k, d] = x[i, d]


@nb.njit(cache=True, inline="always")
def clear_ghosts(f, ghost_lo, n_nodes, c):
    """Zero chunk c's ghost rows of f (n_nodes + n_ghosts, 3) (forces of other chunks' nodes)."""
    for k in range(ghost_lo[c], ghost_lo[c + 1]):
        for d in range(3):
            f[n_nodes + k, d] = 0.0
