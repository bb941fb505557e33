"""Verification of the elastic sandwich panel in four-point bending (``case =
"elastic_sandwich_4pb"``): the half model of :mod:`ldem.scenarios.sandwich`, elastic (cv = 0),
plane strain, its static mid-span and load-point stiffness for three load introductions against
sandwich beam theory with the skins' and the core's own bending:

* ``line``: the prescribed displacement on the top-skin node line at the load point;
* ``pad``: on every top-skin node of a pad of ``pad_width`` (one displacement for all: the pad
  cannot rotate, it clamps the beam's slope there);
* ``rotating_pad``: the pad's nodes on a rigid line that may turn, u_y = u_0 + theta (x - x_load),
  theta free (a multi-point constraint solved with the linear statics; a rocker pad of the
  ASTM D7249 fixtures);

and, with ``contact`` (issue 12), the rigid bodies of scenario.loading.device in frictionless
penalty contact (the auto penalty), solved statically (ldem.dynamics.statics.solve_contact) at
the displacement that gives ``contact_load`` on the bonded line:

* ``cylinder``: a loading cylinder (device_radius), turning freely;
* ``contact_pad``: a rigid pad of ``pad_width`` with rounded edges, turning freely;
* ``cylinders``: the loading cylinder and a support cylinder (support_radius) under the support.

Their mid-span stiffness is the beam's, as the bonded line's; the load-point stiffness adds the
local indentation of skin and core under the body; the support cylinder adds the indentation
over the support to the mid-span deflection. The largest penetration is reported over the skin
thickness (the auto penalty keeps it below 1 %).

Beam theory (Allen 1969; Zenkert 1995), two loads P/2 at a from the supports, span S:
load point a^2 (3 S - 4 a) / (12 D) + a / (2 S_c), mid-span a (3 S^2 - 4 a^2) / (48 D) + a / (2 S_c),
D with the skins about the centroid, their own bending and the core, skins E / (1 - nu^2).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ldem.dynamics.statics import solve_contact, stiffness_matrix
from ldem.errors import InputError
from ldem.io.config import Strict, fld
from ldem.kernels.contact import FY, PENETRATION
from ldem.model import Ramp
from ldem.scenarios import sandwich
from ldem.scenarios.verification.common import VerificationScenario, case_summary, check, short_settings

INTRODUCTIONS = ("line", "pad", "rotating_pad")
#: The contact introductions: the sandwich's scenario.loading keys of each (the pad's width is pad_width).
DEVICES = dict(cylinder=dict(device="cylinder"), contact_pad=dict(device="pad"),
               cylinders=dict(device="cylinder", support_device="cylinder", support_width=0.0))


class Sandwich4PBParams(Strict):
    type: Literal["verification"] = fld("verification", "", "the scenario")
    case: Literal["elastic_sandwich_4pb"] = fld("elastic_sandwich_4pb", "", "the case")
    sandwich: dict = fld({}, "", "tables of a sandwich_bending scenario over four-point, cv = 0 and plane strain")
    pad_width: float = fld(0.025, "m", "width of the pad of the pad and rotating_pad introductions", gt=0)
    explicit_steps: int = fld(20, "steps", "explicit steps of the line model (so that the usual files are written)",
                              ge=1)
    contact: bool = fld(True, "", "also the rigid cylinder, pad and support cylinders in penalty contact")
    contact_load: float = fld(10e3, "N", "contact: total load of the full width at which they are solved", gt=0)


def four_point_params(p: Sandwich4PBParams, zone_width: float | None, loading: dict | None = None):
    """The sandwich parameters of the case: four-point, cv = 0, plane strain, the given zone
    (None: a contact device, its scenario.loading keys in ``loading``)."""
    data = {k: dict(v) if isinstance(v, dict) else v for k, v in p.sandwich.items()}
    fixed = [f"scenario.sandwich.{k}: set by the case" for k in ("type", "test") if k in data]
    if "zone_width" in data.get("loading", {}):
        fixed.append("scenario.sandwich.loading.zone_width: set by the case (pad_width)")
    if fixed:
        raise InputError(fixed)
    data.update(type="sandwich_bending", test="four_point")
    data["random_field"] = {"cv": 0.0, **data.get("random_field", {})}
    data["geometry"] = {"slice": "plane_strain", **data.get("geometry", {})}
    zone = {"zone_width": zone_width} if zone_width is not None else {}
    data["loading"] = {**data.get("loading", {}), **zone, **(loading or {})}
    try:
        return sandwich.parse_params(data)
    except InputError as err:
        raise InputError([e.replace("scenario.", "scenario.sandwich.", 1) for e in err.problems]) from None


def solve_static(model, rotating: bool = False, x_load: float = 0.0):
    """(u (n_nodes, 3) [m], total load on the pad along y [N] for the modelled slice): the
    linear statics with every constraint at its amplitude; ``rotating``: the load's y-DOFs on a
    rigid line through (x_load, u_0) whose slope theta is free."""
    K = stiffness_matrix(model).tocsr()
    n = K.shape[0]
    u_p = np.zeros(n)
    fixed = np.zeros(n, bool)
    for c in model.constraints:
        for comp in c.components:
            dofs = 3 * model.node_sets[c.node_set] + comp
            fixed[dofs] = True
            u_p[dofs] = c.displacement
    load = model.constraint("load")
    pad = 3 * model.node_sets[load.node_set] + 1
    free = np.flatnonzero(~fixed)
    cols = [sp.csr_matrix((np.ones(len(free)), (free, np.arange(len(free)))), shape=(n, len(free)))]
    if rotating:
        arm = model.X[model.node_sets[load.node_set], 0] - x_load
        cols.append(sp.csr_matrix((arm, (pad, np.zeros(len(pad), int))), shape=(n, 1)))
    T = sp.hstack(cols).tocsr()
    reduced = (T.T @ K @ T).tocsc()
    ut = spla.spsolve(reduced, -(T.T @ (K @ u_p)))
    u = T @ np.atleast_1d(ut) + u_p
    return u.reshape(-1, 3), float((K @ u)[pad].sum())


def stiffnesses(model, p, rotating=False) -> dict:
    """Load-point and mid-span stiffness [N/m] of the full width: total load over the deflection."""
    u, force = solve_static(model, rotating, p.load_x)
    P = -force * model.load.scale
    mid = -float(u[model.node_sets["mid_bottom"], 1].mean())
    d_load = p.loading.max_displacement
    return dict(load_point=P / d_load, mid_span=P / mid)


def contact_stiffnesses(p: Sandwich4PBParams, device: str, displacement: float) -> dict:
    """Load-point and mid-span stiffness [N/m] of the full width with the contact ``device``
    (a key of DEVICES) lowered by ``displacement`` [m], and the largest penetration over the
    skin thickness; the static solution in two load steps (1/30 of it, then all of it)."""
    keys = dict(DEVICES[device], max_displacement=displacement)
    if keys["device"] == "pad":
        keys["device_width"] = p.pad_width
    q = four_point_params(p, None, keys)
    model = sandwich.build(q).model.with_ramp("load", Ramp("linear", 1.0))
    u, _, out = solve_contact(model, 1.0, fractions=(1.0 / 30, 1.0))
    P = -float(out[0, FY]) * model.load.scale
    mid = -float(u[model.node_sets["mid_bottom"], 1].mean())
    return dict(load_point=P / displacement, mid_span=P / mid,
                penetration_over_skin=float(out[:, PENETRATION].max()) / q.geometry.skin_thickness)


def build_sandwich_4pb(p: Sandwich4PBParams) -> VerificationScenario:
    line, pad = four_point_params(p, 0.0), four_point_params(p, p.pad_width)
    model_line = sandwich.build(line).model
    return VerificationScenario(p, model_line, short_settings(model_line, p.explicit_steps),
                                lambda hist, obs: sandwich_4pb_result(line, pad, model_line, p))


def sandwich_4pb_result(line, pad, model_line, p=None) -> dict:
    model_pad = sandwich.build(pad).model
    k = {"line": stiffnesses(model_line, line), "pad": stiffnesses(model_pad, pad),
         "rotating_pad": stiffnesses(model_pad, pad, rotating=True)}
    skin = sandwich.materials_of(line)[0]
    bt = sandwich.beam_theory(line, skin_E=skin.E / (1 - skin.nu ** 2))
    theory = dict(load_point=1.0 / bt["compliance_load_point"], mid_span=1.0 / bt["compliance_mid_span"])
    src = ("sandwich beam, 4PB, two loads P/2 at a: load point a^2 (3 S - 4 a) / (12 D) + a / (2 S_c), mid-span "
           "a (3 S^2 - 4 a^2) / (48 D) + a / (2 S_c) (Allen 1969; Zenkert 1995), skins E / (1 - nu^2), D with the "
           "skins' and the core's own bending")
    mm = 1e-3
    checks = {f"{intro}_{where}": check(k[intro][where] * mm, theory[where] * mm, src)
              for intro in INTRODUCTIONS for where in ("load_point", "mid_span")}
    intros = INTRODUCTIONS
    extra = {}
    if p is not None and p.contact:
        d = p.contact_load / k["line"]["load_point"]
        for device in DEVICES:
            k[device] = contact_stiffnesses(p, device, d)
            checks[f"{device}_mid_span"] = check(k[device]["mid_span"] * mm, theory["mid_span"] * mm, src)
            checks[f"{device}_vs_line_mid_span"] = check(k[device]["mid_span"] * mm, k["line"]["mid_span"] * mm,
                                                         "the bonded load line of this model")
        intros = (*INTRODUCTIONS, *DEVICES)
        extra = dict(contact_load_N=p.contact_load, contact_displacement_m=d,
                     penetration_over_skin={dv: k[dv].pop("penetration_over_skin") for dv in DEVICES})
    return case_summary("elastic_sandwich_4pb", checks, "line_mid_span",
                        quantity="stiffness [N/mm], total load of the full width over the deflection",
                        stiffness_N_per_mm={i: {w: v * mm for w, v in k[i].items()} for i in intros},
                        theory_N_per_mm={w: v * mm for w, v in theory.items()}, pad_width_m=pad.half_zone * 2,
                        **extra)
