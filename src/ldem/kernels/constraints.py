"""Prescribed and fixed displacement DOFs, their reactions and the work they do (Numba).

Every constrained DOF j (node c_node[j], component c_comp[j], group c_group[j]) gets the
displacement group_u[group] at the end of the step. Its reaction is the force the constraint
applies, R = f_int - f_ext + m (a + alpha v), with the central-difference acceleration
a = (v_new - v_old) / dt; the work it does over the step is R dt (v_old + v_new) / 2.

Each chunk (ldem.kernels.owned) imposes the DOFs of its own nodes and stores the terms of
each DOF; :func:`constraint_sums` adds them in DOF order, so reactions and works do not depend
on the number of chunks.
"""

from __future__ import annotations

import numba as nb


@nb.njit(cache=True, inline="always")
def keep_forces(f, c_node, c_comp, c_ids, lo, hi, c_f):
    """c_f[j] = f (f_int - f_ext) at DOF j for the DOFs c_ids[lo:hi] (read before the
    leapfrog clears f)."""
    for k in range(lo, hi):
        j = c_ids[k]
        c_f[j] = f[c_node[j], c_comp[j]]


@nb.njit(cache=True, inline="always")
def constrain(x, x_out, v_out, X, mass, c_node, c_comp, c_group, c_ids, lo, hi, c_vel, c_f, group_u, dt, alpha,
              c_out):
    """Impose the DOFs c_ids[lo:hi] after the leapfrog (which left their v at 0).

    x : (n_rows, 3) positions at t_n [m]; x_out, v_out : positions at t_n + dt and
    velocities at t_n + dt/2, set at these DOFs; X : reference positions [m]; mass :
    (n_nodes,) [kg]; c_node, c_comp, c_group : (n_c,) int64; c_ids : DOF ids, chunk by chunk;
    c_vel : (n_c,) last velocity of each DOF [m/s], updated; c_f : (n_c,) f_int - f_ext at
    each DOF [N] (:func:`keep_forces`); group_u : (n_groups,) displacement at the end of the
    step [m]; c_out : (n_c, 4) per DOF: reaction [N], work [J], kinetic energy and damping
    power corrections [J, W] (the leapfrog saw v_new = 0).
    """
    for k in range(lo, hi):
        j = c_ids[k]
        i, d, g = c_node[j], c_comp[j], c_group[j]
        m = mass[i]
        v_old = c_vel[j]
        x_old = x[i, d]
        x_new = X[i, d] + group_u[g]
        v_new = (x_new - x_old) / dt
        vm = 0.5 * (v_old + v_new)
        r = c_f[j] + m * ((v_new - v_old) / dt + alpha * vm)
        seen = 0.5 * v_old
        c_out[j, 0] = r
        c_out[j, 1] = r * dt * vm
        c_out[j, 2] = 0.5 * m * (vm * vm - seen * seen)
        c_out[j, 3] = alpha * m * (vm * vm - seen * seen)
        x_out[i, d] = x_new
        v_out[i, d] = v_new
        c_vel[j] = v_new


@nb.njit(cache=True)
def constraint_sums(c_group, c_out, reaction):
    """Set reaction (n_groups,) to the summed reaction of each group [N]; returns (work [J],
    kinetic energy correction [J], damping power correction [W]) of all DOFs, in DOF order."""
    for g in range(reaction.shape[0]):
        reaction[g] = 0.0
    work = 0.0
    dke = 0.0
    dpow = 0.0
    j, n = 0, c_out.shape[0]
    while j < n:                  # a run of DOFs of one group summed in a register, in DOF order
        g = c_group[j]
        r = reaction[g]
        while j < n and c_group[j] == g:
            r += c_out[j, 0]
            work += c_out[j, 1]
            dke += c_out[j, 2]
            dpow += c_out[j, 3]
            j += 1
        reaction[g] = r
    return work, dke, dpow
