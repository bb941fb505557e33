"""Axial forces of LDEM bars with the bilinear law of the paper's Fig. 1b (Numba kernels).

Per bar, with the engineering strain eps = (l - L0) / L0 from the current node positions
(large displacements) and the force F = EA s:

* envelope in tension: s = eps up to eps_p, then linear softening to zero at eps_u, zero beyond;
* law 0 (residual, the paper's law): unloading and reloading with the initial stiffness EA
  from the residual strain eps_r, s = min(eps - eps_r, envelope(eps)); compression is linear
  elastic from eps_r; a broken bar (eps_r = eps_u) carries no tension and carries compression
  again only once it closes back past its residual length L0 (1 + eps_u);
* law 1 (damage): secant unloading to the origin, s = eps * envelope(kappa) / kappa for eps > 0
  with kappa the largest strain reached; full stiffness in compression.

The history strain ``eps_hist`` holds eps_r (law 0) or kappa (law 1). The laws are written
branch-free: a data-dependent if/else was measured 2.3 times slower.

Crushing (a bar with a compressive yield strain eps_c, docs/calibration.md): in compression the
force is capped at the plateau -EA eps_c, and beyond the densification strain eps_D (total
compressive strain) the cap follows the elastic line again, s >= min(eps + eps_D, 0) - eps_c.
Crushing leaves a compressive plastic strain eps_pc <= 0 (``eps_crush``, never increasing); the
law of tension (either law) acts on the strain measured from it, eps - eps_pc, so that a crushed
bar unloads and reloads with EA from its crushed length, without a jump of force, and a broken
bar stays broken. Without crushing (eps_crush of length 0) the kernel runs the plain law. A
crushable module's diagonals crush by the module's principal stresses (ldem.kernels.modules, run
before this kernel: it lowers their eps_crush); their own eps_c is inf.

The force kernel reads per bar 12 bytes of ids (its nodes, and its row of a small table of the
distinct L0, 1 / L0, EA, eps_c, eps_D) and 16 bytes of its own (eps_u and the softening slope
eps_p / (eps_u - eps_p): :func:`bar_data`) besides its history, and takes one square root and
one division per bar (eps = (l - L0) / L0 as (l - L0) x 1 / L0, exactly 0 at the rest
length; F / l = EA s x 1 / l); NumPy's error model (no zero-division test) keeps the loop
free of branches on the arithmetic. A bar writes its history (and break step) only when the
history grows, and the plain law's loop is compiled once per law, on flat views of its
arrays, four bars at a time (their square roots and divisions issued together, their forces
added in bar order). It runs on the chunks of ldem.kernels.owned.
"""

from __future__ import annotations

import numba as nb
import numpy as np

RESIDUAL, DAMAGE = 0, 1
_TINY = 1e-300
_FM = set()   # no fast-math: the same numbers whatever a kernel is inlined into (the step, the driver)


@nb.njit(cache=True, inline="always")
def _envelope(eps, eps_p, eps_u):
    """Tension envelope of the bilinear law as a strain (force / EA) [-]."""
    soft = eps_p * (eps_u - eps) / (eps_u - eps_p + _TINY)
    return min(eps, max(soft, 0.0))


@nb.njit(cache=True, inline="always")
def _lean_envelope(eps, eps_u, slope):
    """The envelope with the softening slope eps_p / (eps_u - eps_p) precomputed (no division)."""
    return min(eps, max(slope * (eps_u - eps), 0.0))


@nb.njit(cache=True, inline="always")
def _bar_law(eps, h, eps_u, slope, law):
    """(s, candidate history strain t) of one bar; s is force / EA. The new history is
    max(h, min(t, eps_u)) (law 0) or max(h, t) (law 1): :func:`_grow` takes it only when t > h."""
    if law == RESIDUAL:
        # the envelope's min(eps, .) is implied: h >= 0, so eps - h <= eps (also in floating point)
        s = min(eps - h, max(slope * (eps_u - eps), 0.0))
        # t = eps - (eps - eps_r) can round one ulp below eps_r: _grow keeps the larger (the history never decreases)
        return s, eps - s
    kappa = max(h, eps)
    ratio = _lean_envelope(kappa, eps_u, slope) / max(kappa, _TINY)
    ratio = min(ratio, 1.0)
    s = eps * (ratio if eps > 0.0 else 1.0)
    return s, eps


@nb.njit(cache=True, inline="always")
def _crush(s, eps, pc, eps_c, eps_d):
    """(s capped below by the crushing plateau, new compressive plastic strain) of one bar:
    s from the law at eps - pc; the cap min(eps + eps_d, 0) - eps_c; pc <= 0 only decreases."""
    cap = min(eps + eps_d, 0.0) - eps_c
    return max(s, cap), pc + min(s - cap, 0.0)


def bar_data(L0, EA, eps_p, eps_u, eps_c=None, eps_d=None) -> tuple:
    """What the force kernel reads, from the bars' L0 [m], EA [N], eps_p, eps_u [-] and
    optionally their compressive yield and densification strains eps_c, eps_d [-] (n_bars,;
    inf: none): (table (n_kinds, 5) [L0, 1 / L0, EA, eps_c, eps_d] of the distinct rows, kind
    (n_bars,) uint32 each bar's row of the table, rec (n_bars, 2) [eps_u, softening slope
    eps_p / (eps_u - eps_p)]). A lattice has few distinct rows (tens), so a bar streams 16 bytes
    of its own."""
    L0, EA, eps_p, eps_u = (np.asarray(a, np.float64) for a in (L0, EA, eps_p, eps_u))
    rec = np.ascontiguousarray(np.column_stack([eps_u, eps_p / (eps_u - eps_p + _TINY)]).reshape(-1, 2))
    if eps_c is None and eps_d is None:
        key = np.ascontiguousarray(np.column_stack([L0, EA]).reshape(-1, 2)).view(np.complex128).ravel()
        pairs, kind = np.unique(key, return_inverse=True)          # (L0, EA) as one complex number: fast
        inf = np.full(len(pairs), np.inf)
        table = np.ascontiguousarray(np.column_stack([pairs.real, 1.0 / pairs.real, pairs.imag, inf, inf]))
        return table, kind.reshape(-1).astype(np.uint32), rec
    full = lambda a: np.broadcast_to(np.inf if a is None else np.asarray(a, np.float64), L0.shape)  # noqa: E731
    rows, kind = np.unique(np.column_stack([L0, EA, full(eps_c), full(eps_d)]).reshape(-1, 4), axis=0,
                           return_inverse=True)
    table = np.ascontiguousarray(np.column_stack([rows[:, 0], 1.0 / rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3]]))
    return table, kind.reshape(-1).astype(np.uint32), rec


@nb.njit(cache=True, inline="always")
def _grow(hist, brk, j, h0, t, eps_u, step, law):
    """Store bar j's new history strain if it grew from h0 (it never decreases), from the
    candidate t of :func:`_bar_law`, and its break step if it reached eps_u > 0 now: a bar
    at rest or unloading writes nothing (and takes one comparison)."""
    if t > h0:
        h = min(t, eps_u) if law == RESIDUAL else t
        if h > h0:
            hist[j] = h
            if h >= eps_u and brk[j] < 0:
                brk[j] = step


@nb.njit(cache=True, inline="always")
def _span(xf, abf, j):
    """(3 a, 3 b, dx, dy, dz) of bar j: the offsets of its nodes a, b in the flat positions xf
    and the vector from a to b [m]; abf the flat (n, 3) [a, b, row] ids."""
    a, b = 3 * np.intp(abf[3 * j]), 3 * np.intp(abf[3 * j + 1])
    return a, b, xf[b] - xf[a], xf[b + 1] - xf[a + 1], xf[b + 2] - xf[a + 2]


@nb.njit(cache=True, inline="always")
def _tension(length, tf, rf, hist, abf, j, law):
    """(EA s [N], old and candidate history strain, eps_u) of bar j at ``length`` [m], from the
    flat table tf (n_kinds, 5) and records rf (n, 2) (:func:`bar_data`)."""
    k, r = 5 * np.intp(abf[3 * j + 2]), 2 * j
    eps_u, h0 = rf[r], hist[j]
    s, t = _bar_law((length - tf[k]) * tf[k + 1], h0, eps_u, rf[r + 1], law)
    return tf[k + 2] * s, h0, t, eps_u


@nb.njit(cache=True, inline="always")
def _add(ff, a, b, g, dx, dy, dz):
    """Add the force g (dx, dy, dz) of a bar [N] to its nodes at the offsets a (minus) and b
    (plus) of the flat forces ff."""
    ff[a] -= g * dx
    ff[a + 1] -= g * dy
    ff[a + 2] -= g * dz
    ff[b] += g * dx
    ff[b + 1] += g * dy
    ff[b + 2] += g * dz


@nb.njit(cache=True, fastmath=_FM, error_model="numpy")
def _crush_range(xf, abf, table, rec, hist, crush, brk, step, law, lo, hi, ff):
    """:func:`_bar_range` with the compressive cap (module docstring), on the flat positions,
    ids and forces of :func:`_plain_range`: a loop of its own, so that the plain law runs
    without it."""
    for j in range(lo, hi):
        a, b, dx, dy, dz = _span(xf, abf, j)
        k = abf[3 * j + 2]
        length = np.sqrt(dx * dx + dy * dy + dz * dz)
        inv = 1.0 / length
        eps_u = rec[j, 0]
        eps = (length - table[k, 0]) * table[k, 1]
        pc = crush[j]
        h0 = hist[j]
        s, t = _bar_law(eps - pc, h0, eps_u, rec[j, 1], law)
        s, crush[j] = _crush(s, eps, pc, table[k, 3], table[k, 4])
        _grow(hist, brk, j, h0, t, eps_u, step, law)
        _add(ff, a, b, table[k, 2] * s * inv, dx, dy, dz)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _plain_range(xf, abf, tf, rf, hist, brk, step, law, lo, hi, ff):
    """The bars lo:hi under the plain law on flat arrays (positions xf, forces ff (3 n_rows,);
    abf, tf, rf the flat ab, table, rec): inlined with ``law`` a constant, so that the loop
    holds one law and no test of it. Four bars at a time, their square roots and divisions
    issued together; each bar's forces are added in bar order, as one at a time would. (The
    helpers that take arrays are called from this loop only, not from one another: nested in a
    loop, Numba keeps their reference counting in it.)"""
    j = lo
    while j + 4 <= hi:
        a0, b0, x0, y0, z0 = _span(xf, abf, j)
        a1, b1, x1, y1, z1 = _span(xf, abf, j + 1)
        a2, b2, x2, y2, z2 = _span(xf, abf, j + 2)
        a3, b3, x3, y3, z3 = _span(xf, abf, j + 3)
        l0 = np.sqrt(x0 * x0 + y0 * y0 + z0 * z0)
        l1 = np.sqrt(x1 * x1 + y1 * y1 + z1 * z1)
        l2 = np.sqrt(x2 * x2 + y2 * y2 + z2 * z2)
        l3 = np.sqrt(x3 * x3 + y3 * y3 + z3 * z3)
        i0, i1, i2, i3 = 1.0 / l0, 1.0 / l1, 1.0 / l2, 1.0 / l3      # one square root and one division per bar
        F, h0, t, eps_u = _tension(l0, tf, rf, hist, abf, j, law)
        _grow(hist, brk, j, h0, t, eps_u, step, law)
        _add(ff, a0, b0, F * i0, x0, y0, z0)
        F, h0, t, eps_u = _tension(l1, tf, rf, hist, abf, j + 1, law)
        _grow(hist, brk, j + 1, h0, t, eps_u, step, law)
        _add(ff, a1, b1, F * i1, x1, y1, z1)
        F, h0, t, eps_u = _tension(l2, tf, rf, hist, abf, j + 2, law)
        _grow(hist, brk, j + 2, h0, t, eps_u, step, law)
        _add(ff, a2, b2, F * i2, x2, y2, z2)
        F, h0, t, eps_u = _tension(l3, tf, rf, hist, abf, j + 3, law)
        _grow(hist, brk, j + 3, h0, t, eps_u, step, law)
        _add(ff, a3, b3, F * i3, x3, y3, z3)
        j += 4
    for k in range(j, hi):
        a, b, dx, dy, dz = _span(xf, abf, k)
        length = np.sqrt(dx * dx + dy * dy + dz * dz)
        inv = 1.0 / length
        F, h0, t, eps_u = _tension(length, tf, rf, hist, abf, k, law)
        _grow(hist, brk, k, h0, t, eps_u, step, law)
        _add(ff, a, b, F * inv, dx, dy, dz)


@nb.njit(cache=True, fastmath=_FM, error_model="numpy")
def _bar_range(x, ab, table, rec, hist, crush, brk, step, law, lo, hi, f):
    """Bars lo:hi of the lean arrays: ab (n, 3) [node a, node b, row of ``table``]; crush:
    the compressive plastic strains (n,), or (0,) for the plain law."""
    if crush.shape[0] > 0:
        _crush_range(x.reshape(x.size), ab.reshape(ab.size), table, rec, hist, crush, brk, step, law, lo, hi,
                     f.reshape(f.size))
    elif law == RESIDUAL:
        _plain_range(x.reshape(x.size), ab.reshape(ab.size), table.reshape(table.size), rec.reshape(rec.size),
                     hist, brk, step, RESIDUAL, lo, hi, f.reshape(f.size))
    else:
        _plain_range(x.reshape(x.size), ab.reshape(ab.size), table.reshape(table.size), rec.reshape(rec.size),
                     hist, brk, step, DAMAGE, lo, hi, f.reshape(f.size))


@nb.njit(cache=True)
def bar_chunk(x, ab, table, rec, hist, crush, brk, lo, step, law, c, f):
    """Add the forces of chunk c's bars into f and advance their history (ldem.kernels.owned)."""
    _bar_range(x, ab, table, rec, hist, crush, brk, step, law, lo[c], lo[c + 1], f)


@nb.njit(cache=True, parallel=True)
def bar_forces(x, ab, table, rec, hist, crush, brk, lo, step, law, f):
    """Add the internal forces of all bars and advance their history strain.

    x : (n_rows, 3) current positions [m], extended rows (ldem.kernels.owned: nodes, then the
    chunks' ghost rows, filled); ab : (n, 3) uint32 per bar of each chunk its two extended
    node ids and its row of ``table``, lo : (n_chunks + 1,) int64 the chunks' row ranges;
    table, rec : (:func:`bar_data`, rec's rows as ab's); hist : (n,) history strain, eps_r
    (law 0) or kappa (law 1), updated; crush : (n,) compressive plastic strain eps_pc <= 0,
    updated, or (0,) when no bar crushes (the plain law); brk : (n,) int32, set to ``step``
    when a bar breaks, that is when its history grows to eps_u (-1 before; a bar whose history
    is already at eps_u on entry keeps its break step); law : 0 residual, 1 damage; f :
    (n_rows, 3) internal force [N], added to.
    """
    for c in nb.prange(lo.shape[0] - 1):
        bar_chunk(x, ab, table, rec, hist, crush, brk, lo, step, law, np.int64(c), f)


@nb.njit(cache=True, inline="always")
def _strain(x, a, b, L0):
    """Engineering strain (l - L0) / L0 of the bar from node a to node b [-]."""
    dx = x[b, 0] - x[a, 0]
    dy = x[b, 1] - x[a, 1]
    dz = x[b, 2] - x[a, 2]
    return (np.sqrt(dx * dx + dy * dy + dz * dz) - L0) / L0


@nb.njit(cache=True, inline="always")
def _energy(eps, ep, eu, h, law, EA, L0):
    """(s, elastic, dissipated [J]) of one bar at strain eps with history h (bar_energies)."""
    if law == RESIDUAL:
        s = min(eps - h, _envelope(eps, ep, eu))
        r = max(h, 0.0)
        return s, 0.5 * EA * L0 * s * s, 0.5 * EA * L0 * ep * r * (2.0 - r / eu)
    kappa = max(h, 0.0)
    ratio = min(_envelope(kappa, ep, eu) / max(kappa, _TINY), 1.0)
    s = eps * (ratio if eps > 0.0 else 1.0)
    k = min(kappa, eu)
    area = 0.5 * k * k if k <= ep else 0.5 * ep * ep + 0.5 * (k - ep) * (ep + _envelope(k, ep, eu))
    # recoverable energy: along the secant to the origin
    return s, 0.5 * EA * L0 * s * eps, EA * L0 * (area - 0.5 * k * _envelope(k, ep, eu))


@nb.njit(cache=True)
def bar_energies(x, bars, L0, EA, eps_p, eps_u, eps_hist, law):
    """(elastic, dissipated) energy of all bars [J] at the current state (no update).

    Elastic: what unloading recovers, 0.5 EA s^2 L0 (law 0, unloading with EA) or
    0.5 EA s eps L0 (law 1, secant unloading). Dissipated (law 0): the area enclosed by
    loading and unloading, 0.5 EA L0 eps_p eps_r (2 - eps_r / eps_u), which is G_f A* at
    rupture (eq. 6); law 1: the area under the envelope to kappa minus the secant triangle.
    """
    elastic = 0.0
    dissipated = 0.0
    for i in range(bars.shape[0]):
        eps = _strain(x, bars[i, 0], bars[i, 1], L0[i])
        _, e, d = _energy(eps, eps_p[i], eps_u[i], eps_hist[i], law, EA[i], L0[i])
        elastic += e
        dissipated += d
    return elastic, dissipated


@nb.njit(cache=True)
def crushing_energies(x, bars, L0, EA, eps_p, eps_u, eps_hist, law, eps_crush, eps_c, eps_d):
    """(elastic, dissipated by fracture, dissipated by crushing) energy of all bars [J] with
    the compressive cap (module docstring): :func:`bar_energies` at eps - eps_pc, the elastic
    energy of a crushed bar 0.5 EA s^2 L0 (it unloads with EA), and the work of the plateau
    force on the plastic shortening, EA L0 eps_c (-eps_pc) (exact while the bar crushes on the
    plateau, eps > -eps_d). eps_crush, eps_c, eps_d : (n_bars,) [-]."""
    elastic = 0.0
    fracture = 0.0
    crushing = 0.0
    for i in range(bars.shape[0]):
        eps = _strain(x, bars[i, 0], bars[i, 1], L0[i])
        pc = eps_crush[i]
        s, e, d = _energy(eps - pc, eps_p[i], eps_u[i], eps_hist[i], law, EA[i], L0[i])
        s = max(s, min(eps + eps_d[i], 0.0) - eps_c[i])
        if s < 0.0:
            e = 0.5 * EA[i] * L0[i] * s * s   # compression unloads with EA under either law
        elastic += e
        fracture += d
        if pc < 0.0 and eps_c[i] < np.inf:   # (a crushable module's diagonals: its own work)
            crushing += EA[i] * L0[i] * eps_c[i] * (-pc)
    return elastic, fracture, crushing
