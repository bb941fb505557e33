"""How a model's work is split between threads: node owners and the chunks' element lists.

The nodes are cut into ``n_chunks`` slabs along the model's longest axis, each holding about
the same cost (bars, hexahedra and nodes weighted by their measured cost per step); chunk c
then runs every bar and element touching its nodes and updates its nodes
(ldem.kernels.owned). The slabs meet in one cross-section, so few bars and elements (the halo)
run in two chunks. The split depends on the model and the number of chunks only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ldem.kernels.owned import chunk_layout

#: Relative cost per step of a bar, a hexahedron of the matrix kernel, one of the vector kernel
#: and a node (ns on one thread, docs/performance.md), to balance the chunks.
COST_BAR, COST_MATRIX_HEX, COST_VECTOR_HEX, COST_NODE = 5.0, 130.0, 45.0, 4.0


def node_owners(X, bars, matrix_hexes, vector_hexes, n_chunks: int) -> np.ndarray:
    """(n_nodes,) int32: the chunk of each node, slabs of equal cost along the longest axis.

    X (n_nodes, 3) [m]; bars (n_bars, 2), matrix_hexes and vector_hexes (n, 8): node ids.
    """
    n = len(X)
    if n_chunks == 1 or n == 0:
        return np.zeros(n, np.int32)
    cost = np.full(n, COST_NODE)
    for elements, c in ((bars, COST_BAR), (matrix_hexes, COST_MATRIX_HEX), (vector_hexes, COST_VECTOR_HEX)):
        if len(elements):
            np.add.at(cost, np.asarray(elements).ravel(), c / np.shape(elements)[1])
    axis = int(np.argmax(np.ptp(X, axis=0)))
    order = np.argsort(X[:, axis], kind="stable")
    share = np.cumsum(cost[order]) / cost.sum()
    owner = np.empty(n, np.int32)
    owner[order] = np.minimum((share * n_chunks - 0.5 * cost[order] / cost.sum() * n_chunks).astype(np.int64),
                              n_chunks - 1)
    return owner


@dataclass(frozen=True, eq=False)
class ChunkList:
    """The elements of one kind, chunk by chunk: ids (r,) int64 into the kind's elements,
    nodes (r, k) uint32 extended node ids (ldem.kernels.owned), lo (n_chunks + 1,) int64."""

    ids: np.ndarray
    nodes: np.ndarray
    lo: np.ndarray


@dataclass(frozen=True, eq=False)
class Partition:
    """The chunks of a model: owner (n_nodes,) int32; node_ids (n_nodes,) int32 the nodes of
    each chunk (ascending), node_lo (n_chunks + 1,); ghost_node (n_ghosts,) int64, ghost_lo
    (n_chunks + 1,) the ghost rows of each chunk (ldem.kernels.owned); the bars, the
    matrix-kernel and the vector-kernel hexahedra of each chunk (ChunkList, ids into the bars /
    the kernel's group of ldem.model.elements.HexSet)."""

    n_chunks: int
    owner: np.ndarray
    node_ids: np.ndarray
    node_lo: np.ndarray
    ghost_node: np.ndarray
    ghost_lo: np.ndarray
    bars: ChunkList
    matrix: ChunkList
    vector: ChunkList

    @property
    def n_rows(self) -> int:
        """Rows of the extended node arrays: the nodes and the ghost rows."""
        return len(self.owner) + len(self.ghost_node)

    @staticmethod
    def of(model, n_chunks: int) -> "Partition":
        h = model.hexes
        kinds = (model.bars.nodes, h.matrix_group.nodes, h.vector_group.nodes)
        owner = node_owners(model.X, *kinds, n_chunks)
        order = np.argsort(owner, kind="stable").astype(np.int32)
        node_lo = np.searchsorted(owner[order], np.arange(n_chunks + 1)).astype(np.int64)
        lists, ghost_node, ghost_lo = chunk_layout(owner, n_chunks, kinds)
        return Partition(n_chunks, owner, order, node_lo, ghost_node, ghost_lo, *(ChunkList(*k) for k in lists))

    def dofs(self, node_of_dof) -> tuple:
        """(ids (n,) int32: DOF indices chunk by chunk, ascending; lo (n_chunks + 1,)) of DOFs
        at the nodes ``node_of_dof`` (n,)."""
        own = self.owner[np.asarray(node_of_dof, np.int64)]
        ids = np.argsort(own, kind="stable").astype(np.int32)
        return ids, np.searchsorted(own[ids], np.arange(self.n_chunks + 1)).astype(np.int64)


def node_runs(node_ids, node_lo, fixed) -> tuple:
    """(runs (n_runs, 2) int64 [first, end), run_lo (n_chunks + 1,) int64): each chunk's nodes
    node_ids[node_lo[c]:node_lo[c + 1]] (ascending) as runs of consecutive ids, cut where
    ``fixed`` (n_nodes,) turns from zero to non-zero or back, so that each run is all free or
    all with a DOF held (chunk c: runs run_lo[c]:run_lo[c + 1]). The update loops over a run
    without an index array, and over a free run without the held test."""
    held = np.asarray(fixed) != 0
    runs, run_lo = [], [0]
    for c in range(len(node_lo) - 1):
        ids = np.asarray(node_ids[node_lo[c]:node_lo[c + 1]], np.int64)
        cut = 1 + np.flatnonzero((np.diff(ids) != 1) | (held[ids[1:]] != held[ids[:-1]]))
        starts, ends = np.concatenate([[0], cut]), np.concatenate([cut, [len(ids)]])
        runs.append(np.column_stack([ids[starts], ids[ends - 1] + 1]) if len(ids) else np.zeros((0, 2), np.int64))
        run_lo.append(run_lo[-1] + len(runs[-1]))
    return np.concatenate(runs + [np.zeros((0, 2), np.int64)]).astype(np.int64), np.array(run_lo, np.int64)
