"""Speed of the hexahedron formulations: ns per hex-step of the force kernels, 1 and 2 threads.

The mesh is the hexahedral part of the paper's three-point-bending model (the default
sandwich scenario: skins, core, the hole of the lattice; ~10,500 elements). Every
formulation runs on the same mesh and deformed state (a bending field of strain ~1e-3 plus
noise, random velocities for the viscous types), the default element (incompatible_modes) on
both kernels: the 24 x 24 matrix kernel ldem.kernels.hex8.hex_forces and the vector kernel
ldem.kernels.onepoint.point_forces with K = K1 + G^T Kq G (what runs on parallelepipeds), in
the same run. Best of ``--repeat`` batches of 20 calls. On a shared machine the 2-thread
figures are noisy.

``--distort f`` moves every node by up to f times the smallest element size (every element its
own type, none a parallelepiped: the one-point kernel's general path instead of its affine one).
The time to find each formulation's element types (deduplication and matrices) is printed first.

    python benchmarks/bench_elements.py [--repeat 30] [--distort 0.1]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402
import numpy as np  # noqa: E402

from ldem.kernels.hex8 import hex_forces  # noqa: E402
from ldem.kernels.onepoint import point_forces  # noqa: E402
from ldem.model.elements import hex_set  # noqa: E402
from ldem.model.formulation import ElementSpec  # noqa: E402
from ldem.scenarios.sandwich.build import panel_mesh  # noqa: E402
from ldem.scenarios.sandwich.params import materials_of, parse_params  # noqa: E402

SPECS = [ElementSpec(), ElementSpec("selective_reduced")] + [ElementSpec("one_point", t) for t in range(1, 7)]


def best_time(fn, repeat, calls=20) -> float:
    fn()
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - t) / calls)
    return best


def kernel(h, x, v, f, hg, matrix):
    """A call of the force kernel of HexSet h (every element has one formulation), one chunk."""
    nodes, lo = h.nodes.astype(np.uint32), np.array([0, h.n_hex])
    if not matrix:
        args = h.point.kernel_args()
        return lambda: point_forces(x, v, nodes, lo, h.type_id, *args, f, hg)
    return lambda: hex_forces(x, X0, nodes, lo, h.type_id, h.K, h.dNdX, f)


def main():
    global X0
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--distort", type=float, default=0.0)
    args = ap.parse_args()
    p = parse_params(dict(type="sandwich_bending"))
    mats = materials_of(p)
    mesh = panel_mesh(p, mats)
    rng = np.random.default_rng(1)
    X0 = mesh.X + args.distort * 1e-3 * rng.uniform(-1.0, 1.0, mesh.X.shape) * np.array([1.0, 1.0, 0.0])
    span = np.ptp(X0, axis=0)
    u = np.zeros_like(X0)
    u[:, 0] = 1e-3 * (X0[:, 0] - X0[:, 0].mean()) * (X0[:, 1] - X0[:, 1].mean()) / span[1]
    x = np.ascontiguousarray(X0 + u + 1e-9 * rng.standard_normal(X0.shape))
    v = np.ascontiguousarray(1e-3 * rng.standard_normal(X0.shape))
    sets, seconds = {}, {}
    for s in SPECS:
        t = time.perf_counter()
        sets[s.label] = hex_set(X0, mesh.hexes, mesh.material_id, mats, np.zeros(mesh.n_hex, np.int32), (s,))
        seconds[s.label] = time.perf_counter() - t
    print("element types (ldem.model.elements.hex_set) [s]: " + ", ".join(f"{k} {t:.3f}" for k, t in seconds.items()))
    affine = {k: int(h.point.affine.sum()) for k, h in sets.items() if h.specs[0].one_point}
    print(f"mesh: {mesh.n_hex} hexahedra, {mesh.n_nodes} nodes, {sets['incompatible_modes'].K.shape[0]} element "
          f"types; affine types of the one-point element: {affine}")
    rows = {}
    f = np.zeros(X0.shape)
    hg = np.zeros(X0.shape)
    for nt in (1, 2):
        numba.set_num_threads(nt)
        for name, h in sets.items():
            kernels = {name: not (h.specs[0].one_point or h.vector.all())}
            if name == "incompatible_modes" and h.vector.all():
                kernels = {name + " (matrix kernel)": True, name + " (vector kernel)": False}
            for label, matrix in kernels.items():
                t = best_time(kernel(h, x, v, f, hg, matrix), args.repeat)
                rows.setdefault(label, []).append(t / h.n_hex * 1e9)
    print(f"{'formulation':<46} {'1 thread':>9} {'2 threads':>10}   ns per hex-step (one chunk)")
    for name, (t1, t2) in rows.items():
        print(f"{name:<46} {t1:>9.1f} {t2:>10.1f}")
    print("incompatible_modes is the default element: on parallelepipeds it runs on the vector kernel "
          "(ldem.kernels.onepoint), on other shapes on the 24 x 24 matrix kernel (ldem.kernels.hex8)")


if __name__ == "__main__":
    main()
