"""How many Numba threads a run uses when none is asked for: one for small models.

A step on several threads is one parallel region that ends when the last thread is done; a
small model's step is a few microseconds, so a thread that the machine's other work delays
costs more than the second thread gains. Below ONE_THREAD_BELOW bars + hexahedra (the size
measured by benchmarks/bench_threads.py, docs/performance.md "Threads") a run takes one
thread, above it every thread Numba has; ``ldem run --threads`` (and the ``threads`` of
ldem.run.execute.execute) overrides it.
"""

from __future__ import annotations

from contextlib import contextmanager

import numba

#: Bars + hexahedra below which one thread was measured faster than two (or as fast).
ONE_THREAD_BELOW = 20_000


def model_size(model) -> int:
    """Bars + hexahedra of a model: what the cost of a step grows with."""
    return int(model.bars.n_bars + model.hexes.n_hex)


def default_threads(model, available: int | None = None) -> int:
    """The threads a run of ``model`` uses by default: 1 below ONE_THREAD_BELOW, else
    ``available`` (default: the threads Numba uses now)."""
    available = numba.get_num_threads() if available is None else available
    return 1 if model_size(model) < ONE_THREAD_BELOW else max(1, available)


@contextmanager
def run_threads(model, threads: int | None = None):
    """Use ``threads`` Numba threads (None: :func:`default_threads`) inside the block; the
    count before is restored after it. Yields the count used."""
    before = numba.get_num_threads()
    n = default_threads(model, before) if threads is None else int(threads)
    numba.set_num_threads(n)
    try:
        yield n
    finally:
        numba.set_num_threads(before)
