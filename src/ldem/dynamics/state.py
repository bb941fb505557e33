"""The state the explicit scheme advances, and its energies.

At the top of step n (time t_n = n dt) the state holds the positions x(t_n), the velocities
v(t_n - dt/2) of the leapfrog, the history strain of every bar, the step each bar broke at,
the velocities of the constrained DOFs, the rigid bodies' angles and friction stick points
(ldem.model.contact), and the works done so far.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ldem.kernels.bars import bar_energies, crushing_energies
from ldem.kernels.foam import foam_energy_correction
from ldem.kernels.hex8 import hex_energies
from ldem.kernels.onepoint import point_energies


@dataclass
class State:
    """Physics arrays and accounting of a run (SI units).

    x, v : (n_nodes, 3) positions x(t_n) [m] and velocities v(t_n - dt/2) [m/s];
    eps_hist : (n_bars,) history strain of each bar [-]: its residual strain eps_r (residual
    law) or the largest strain reached kappa (damage law); eps_crush : (n_bars,) compressive
    plastic strain of each bar [-] (<= 0; 0 unless the bar crushed); break_step : (n_bars,) int64, the
    step at which each bar broke (-1: intact); c_vel : (n_c,) velocity of each constrained DOF
    at t_n - dt/2 [m/s]; theta : (n_bodies,) angle of each rigid body [rad]; anchor : (n_cn, 4)
    the friction stick points of the contact nodes, body after body (ldem.kernels.contact:
    [xi_x, xi_y] in the body's frame [m], z [m], 1.0 if set); hex_eps_p : (n_foam, 6) plastic
    strain of each crushable-foam hexahedron (ldem.model.foam; tensor shear, corotational frame)
    [-]; hex_w_p : (n_foam,) its plastic (crushing) work [J]; module_work : (n_modules,) the work that the
    module criterion of crushing dissipated in each crushable module [J] (ldem.kernels.modules;
    it crushes their diagonals); step : n; t : t_n [s];
    work_external, work_damping, work_hourglass_damping : work of the constraints, loads and
    moving rigid bodies, dissipated by damping, and dissipated by viscous hourglass control, up
    to t_n - dt/2 + dt [J]; work_friction : dissipated by friction up to t_n [J];
    initial_energy : energy of a given initial state (it enters the balance) [J].
    """

    x: np.ndarray
    v: np.ndarray
    eps_hist: np.ndarray
    break_step: np.ndarray
    c_vel: np.ndarray
    theta: np.ndarray = field(default_factory=lambda: np.zeros(0))
    anchor: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    eps_crush: np.ndarray | None = None
    hex_eps_p: np.ndarray | None = None
    hex_w_p: np.ndarray | None = None
    module_work: np.ndarray | None = None
    step: int = 0
    t: float = 0.0
    work_external: float = 0.0
    work_damping: float = 0.0
    initial_energy: float = 0.0
    work_hourglass_damping: float = 0.0
    work_friction: float = 0.0

    #: What defines the state (what a checkpoint must hold).
    ARRAYS = ("x", "v", "eps_hist", "break_step", "c_vel", "theta", "anchor", "eps_crush", "hex_eps_p", "hex_w_p",
              "module_work")
    #: Arrays a checkpoint may lack (written before they existed): their default is taken.
    OPTIONAL_ARRAYS = ("eps_crush", "hex_eps_p", "hex_w_p", "module_work")
    SCALARS = ("step", "t", "work_external", "work_damping", "initial_energy", "work_hourglass_damping",
               "work_friction")

    @staticmethod
    def initial(model) -> "State":
        """The model at rest in its reference configuration, every bar intact."""
        n = model.n_nodes
        n_c = sum(len(model.node_sets[c.node_set]) * len(c.components) for c in model.constraints)
        contacts = model.contacts
        n_cn = sum(len(c.node_ids) for c in contacts)
        return State(x=model.X.copy(), v=np.zeros((n, 3)), eps_hist=np.zeros(model.bars.n_bars),
                     break_step=np.full(model.bars.n_bars, -1, np.int64), c_vel=np.zeros(n_c),
                     theta=np.array([c.body.angle for c in contacts], np.float64), anchor=np.zeros((n_cn, 4)),
                     eps_crush=np.zeros(model.bars.n_bars), hex_eps_p=np.zeros((n_foam(model), 6)),
                     hex_w_p=np.zeros(n_foam(model)), module_work=np.zeros(model.bars.n_modules))

    def __post_init__(self):
        if self.eps_crush is None:   # a state from before crushing existed: no bar crushed
            self.eps_crush = np.zeros(len(self.eps_hist))
        if self.hex_eps_p is None:   # before crushable hexahedra existed: see foam_state
            self.hex_eps_p = np.zeros((0, 6))
        if self.hex_w_p is None:
            self.hex_w_p = np.zeros(len(self.hex_eps_p))
        if self.module_work is None:   # before the module criterion on principal stresses: see module_state
            self.module_work = np.zeros(0)

    def module_state(self, model) -> np.ndarray:
        """module_work sized for the model's crushable modules. A state from before the module
        criterion on principal stresses (a checkpoint without module_work) starts its modules
        virgin if no bar had crushed, and is refused if one had (it crushed under another law)."""
        n = model.bars.n_modules
        if n and not len(self.module_work):
            if np.any(self.eps_crush < 0.0):
                raise ValueError("this state's bars crushed under an earlier crushing law (before the module "
                                 "criterion on principal stresses, ldem.kernels.modules); start the run again")
            self.module_work = np.zeros(n)
        if self.module_work.shape != (n,):   # the kernel does not check bounds
            raise ValueError(f"state holds module_work {self.module_work.shape} for a model with {n} crushable "
                             "modules: not this model's state")
        return self.module_work

    def foam_state(self, model) -> tuple:
        """(hex_eps_p, hex_w_p) sized for the model's crushable hexahedra: a state from before
        they existed (a checkpoint without them, in which they were linear) starts them virgin."""
        n = n_foam(model)
        if len(self.hex_eps_p) != n and not len(self.hex_eps_p):
            self.hex_eps_p, self.hex_w_p = np.zeros((n, 6)), np.zeros(n)
        if self.hex_eps_p.shape != (n, 6) or self.hex_w_p.shape != (n,):   # the kernel does not check bounds
            raise ValueError(f"state holds hex_eps_p {self.hex_eps_p.shape} and hex_w_p {self.hex_w_p.shape} for "
                             f"a model with {n} crushable-foam hexahedra: not this model's state")
        return self.hex_eps_p, self.hex_w_p


def n_foam(model) -> int:
    """The number of crushable-foam hexahedra of the model (ldem.model.foam)."""
    foam = getattr(model, "foam", None)
    return foam.n_foam if foam is not None else 0


def elastic_energies(model, state: State) -> dict:
    """Elastic energies of bars and hexahedra, the hourglass part of the latter (0.5 u.(K - K1) u),
    and the energy dissipated by fracture, at the current positions and bar history [J]; with
    one-point hexahedra also their own hourglass energy ``hourglass_one_point_J``."""
    b, h = model.bars, model.hexes
    e_bar, d_frac = (bar_energies(state.x, b.nodes, b.L0, b.EA, b.eps_p, b.eps_u, state.eps_hist, int(b.law))
                     if b.n_bars and not b.crushes else (0.0, 0.0))
    if b.n_bars and b.crushes:
        e_bar, d_frac, d_crush = crushing_energies(state.x, b.nodes, b.L0, b.EA, b.eps_p, b.eps_u, state.eps_hist,
                                                   int(b.law), state.eps_crush, b.eps_c, b.eps_d)
        if b.n_modules:   # the diagonals of crushable modules crush by the module criterion: its work
            d_crush += float(np.sum(state.module_state(model)))
    e_hex = e_hg = 0.0
    m, p, q = h.matrix_group, h.point_group, h.modes_group
    if m.n_hex:
        e_hex, e_hg = hex_energies(state.x, model.X, m.nodes, m.type_id, h.K, h.K1)
    if q.n_hex:   # incompatible-mode elements of the vector kernel: 0.5 u.K u and 0.5 q.Kq q = 0.5 u.(K - K1) u
        e_q, hg_q = point_energies(state.x, q.nodes, q.type_id, *h.point.energy_args())
        e_hex, e_hg = e_hex + e_q, e_hg + hg_q
    out = dict(elastic_bars_J=e_bar, elastic_hex_J=e_hex, hourglass_J=e_hg, fracture_J=d_frac)
    if b.n_bars and b.crushes:
        out["crushing_J"] = d_crush
    if p.n_hex:
        e_point, hg_point = point_energies(state.x, p.nodes, p.type_id, *h.point.energy_args())
        out.update(elastic_hex_J=e_hex + e_point, hourglass_J=e_hg + hg_point, hourglass_one_point_J=hg_point)
    foam = getattr(model, "foam", None)
    if foam is not None:
        eps_p, w_p = state.foam_state(model)
        fd = foam.kernel_args()
        out["elastic_hex_J"] += foam_energy_correction(state.x, fd[0], fd[1], fd[2], fd[3], eps_p)
        out["hex_crushing_J"] = float(np.sum(w_p))
    return out


def kinetic_energy(model, v) -> float:
    """0.5 sum m v^2 [J] of velocities v (n_nodes, 3) [m/s]."""
    return 0.5 * float(np.sum(model.mass[:, None] * v ** 2))
