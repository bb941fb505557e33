"""Results of a sandwich-bending run: summary, failure mode in words, figures.

Outputs are in the units the paper uses (kN, mm), with the unit in every key.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ldem.post import initial_stiffness, peak

#: Tests T1-T3 of the paper (Section 4.3): peak load [N] and the displacement d at it [m].
TESTS_3PB = {"T1": (11.56e3, 73.93e-3), "T2": (10.61e3, 67.92e-3), "T3": (10.46e3, 66.94e-3)}
TEST_MEANS_3PB = dict(peak_load_kN=10.88, max_deflection_mm=69.60)
PAPER_NT_MEANS = dict(peak_load_kN=11.46, max_deflection_mm=72.72)
PAPER_NF_A_MEANS = dict(peak_load_kN=13.19, max_deflection_mm=53.51)
PAPER_NF_B_MEANS = dict(peak_load_kN=13.67, max_deflection_mm=53.60)
#: Top-skin waviness counted as wrinkling, as a fraction of the skin thickness.
WRINKLE_FRACTION = 0.1
#: Knot spacing [m] of the smooth shape the waviness is measured from: twice the classical
#: wrinkle wavelength pi t (2 E_f / (3 E_c))^(1/3) ~ 26 mm would smooth wrinkles away, so
#: knots every 50 mm keep the beam's curvature and leave wrinkles in the residual.
SMOOTH_KNOTS = 50e-3


class SkinTracker:
    """Observer: top-skin waviness at every output, and a copy of the state at the peak load."""

    def __init__(self, sm):
        p = sm.params
        m = sm.model
        X = m.X
        sel = m.node_sets["top_skin"]
        self.ids = sel[np.argsort(X[sel, 0])]
        self.t = p.skin_thickness
        self.X0 = X
        self.load_x = p.load_x
        self.half_zone = 0.5 * p.loading_zone_width if p.test == "three_point" else 0.0
        self.amplitude = []
        self.x_at_peak = X.copy()
        self.peak = -np.inf

    def residual(self, x):
        """(x [m], deviation [m]) of the top skin from its smooth shape over the lattice span,
        outside the loading zone: the smooth shape is a least-squares cubic spline with knots
        every SMOOTH_KNOTS (longer than the wrinkle half-wave, about 13 mm here)."""
        from scipy.interpolate import make_lsq_spline

        xs, ys = x[self.ids, 0], x[self.ids, 1]
        keep = np.abs(self.X0[self.ids, 0] - self.load_x) > self.half_zone + 2e-3
        xs, ys = xs[keep], ys[keep]
        order = np.argsort(xs)
        xs, ys = xs[order], ys[order]
        n_knots = max(int(np.ptp(xs) / SMOOTH_KNOTS), 1)
        inner = np.linspace(xs[0], xs[-1], n_knots + 1)[1:-1]
        t = np.r_[[xs[0]] * 4, inner, [xs[-1]] * 4]
        try:
            spline = make_lsq_spline(xs, ys, t, k=3)
        except ValueError:
            return xs, ys - ys.mean()
        return xs, ys - spline(xs)

    def waviness(self, x) -> float:
        """Largest deviation [m] of the top skin from its smooth shape (see :meth:`residual`)."""
        return float(np.max(np.abs(self.residual(x)[1])))

    def checkpoint_state(self):
        """What a resumed run needs to carry on (ldem.checkpoint)."""
        return dict(amplitude=np.array(self.amplitude, float).reshape(-1, 2), peak=np.array(self.peak),
                    x_at_peak=self.x_at_peak)

    def restore_state(self, arrays):
        self.amplitude = [(float(t), float(a)) for t, a in arrays["amplitude"]]
        self.peak = float(arrays["peak"])
        self.x_at_peak = np.array(arrays["x_at_peak"])

    def on_output(self, model, state) -> None:
        self.amplitude.append((state.t, self.waviness(state.x)))
        load = state.peak_load
        if load > self.peak:
            self.peak = load
            self.x_at_peak = state.x.copy()


def zone_of(x, p) -> np.ndarray:
    """Zone of each x [m]: 'under the loading zone', 'edge of the loading zone' (within 10 mm
    of a pad edge, or of the load line in 4PB), 'elsewhere'."""
    half = 0.5 * p.loading_zone_width if p.test == "three_point" else 0.0
    d_edge = np.abs(np.abs(x - p.load_x) - half)
    under = np.abs(x - p.load_x) < half
    return np.where(d_edge <= 10e-3, "edge of the loading zone", np.where(under, "under the loading zone", "elsewhere"))


def summarise(sm, model, result, history, out_dir) -> dict:
    """The scenario's summary (also figures in ``out_dir``)."""
    from ldem import plots

    p = sm.params
    out = Path(out_dir)
    hist = dict(history)
    hist["mid_span_deflection_m"] = np.asarray(hist.get("mid_span_deflection_m", hist["load_point_displacement_m"]))
    P, u_p, ip = peak(hist)
    defl_key = "load_point_displacement_m" if p.test == "three_point" else "mid_span_deflection_m"
    max_defl = float(hist[defl_key][ip]) if len(hist["load_N"]) else 0.0
    internal = hist["elastic_bars_J"] + hist["elastic_hex_J"] + hist["fracture_J"]
    # Up to the peak, once the load exceeds 10 % of it: at the very start both energies vanish
    # and their ratio says nothing about inertia.
    upto = slice(0, ip + 1)
    ratio = hist["kinetic_J"][upto] / np.maximum(internal[upto], 1e-30)
    valid = hist["load_N"][upto] >= 0.1 * P
    b = model.bars
    broken = np.flatnonzero(result.state.break_step >= 0)
    order = broken[np.argsort(result.state.break_step[broken], kind="stable")]
    mid = 0.5 * (model.X[b.nodes[:, 0]] + model.X[b.nodes[:, 1]])
    names = model.material_names()
    tracker = next((o for o in getattr(sm, "_observers", []) if isinstance(o, SkinTracker)), None)
    first = None
    if len(order):
        i = order[0]
        t_break = result.state.break_step[i] * result.dt
        load_at = float(np.interp(t_break, hist["time_s"], hist["load_N"]))
        t_peak = float(hist["time_s"][ip])
        first = dict(load_kN=load_at / 1e3, x_mm=mid[i, 0] * 1e3, y_mm=mid[i, 1] * 1e3,
                     material=names[b.material_id[i]], zone=str(zone_of(mid[i:i + 1, 0], p)[0]),
                     time_s=t_break, after_peak=bool(t_break > t_peak),
                     displacement_mm=float(np.interp(t_break, hist["time_s"], hist["load_point_displacement_m"])) * 1e3)
    zones = zone_of(mid[broken, 0], p)
    by_mat = {n: int(np.count_nonzero(b.material_id[broken] == k)) for k, n in enumerate(names) if n != "skin"}
    by_zone = {z: int(np.count_nonzero(zones == z)) for z in ("under the loading zone", "edge of the loading zone", "elsewhere")}
    amp_peak = tracker.waviness(tracker.x_at_peak) if tracker is not None else float("nan")
    amp_max = max((a for _, a in tracker.amplitude), default=float("nan")) if tracker is not None else float("nan")
    from ldem.scenarios.sandwich import beam_theory
    bt_free = beam_theory(p)
    bt_ps = beam_theory(p, skin_E=model.materials[0].E / (1 - model.materials[0].nu ** 2))
    ck = "compliance_load_point"
    k0 = initial_stiffness(hist)
    indentation = float(hist["load_point_displacement_m"][ip] - hist["mid_span_deflection_m"][ip]) if p.test == "three_point" else float("nan")
    summary = dict(
        scenario=p.test, slice=p.slice, seed=p.seed,
        peak_load_kN=P / 1e3, displacement_at_peak_mm=u_p * 1e3, max_deflection_mm=max_defl * 1e3,
        max_deflection_definition=("load-point displacement d at the peak load (paper Section 4.3)"
                                   if p.test == "three_point" else "mid-span deflection at the peak load"),
        initial_stiffness_N_per_mm=k0 / 1e3,
        beam_theory_stiffness_N_per_mm=dict(skin_E=1e-3 / bt_free[ck], skin_E_plane_strain=1e-3 / bt_ps[ck]),
        first_break=first, broken_bars_by_material=by_mat, broken_bars_by_zone=by_zone,
        n_bars=int(b.n_bars), n_hex=int(model.hexes.n_hex), n_nodes=int(model.n_nodes),
        max_kinetic_to_internal=float(ratio[valid].max()) if valid.any() else float("nan"),
        kinetic_to_internal_at_peak=float(ratio[-1]) if len(ratio) else float("nan"),
        max_kinetic_to_internal_definition="largest E_kin / (E_el + D_fracture) up to the peak, where the load exceeds 10 % of the peak",
        top_skin_waviness_at_peak_mm=amp_peak * 1e3, top_skin_waviness_max_mm=amp_max * 1e3,
        indentation_at_peak_mm=indentation * 1e3, mass_scaling=sm.mass_report,
        loading=model.info.get("loading"),
        load_scale=model.load_scale,
    )
    summary["failure_mode"] = failure_mode(summary, p, order, mid, b, names, zones_all=zone_of(mid[order, 0], p))
    _figures(sm, model, result, hist, out, order, mid, summary, tracker)
    return summary


def failure_mode(s, p, order, mid, bars, names, zones_all) -> str:
    """The failure mode in words, as the paper gives it."""
    words = []
    if s["first_break"] is None:
        words.append("no bar broke")
    else:
        f = s["first_break"]
        when = ("after the peak, as the load fell" if f["after_peak"] else "before the peak")
        words.append(f"first breaks in the {f['material']}, {f['zone']} (x = {f['x_mm']:.0f} mm), {when} "
                     f"(load {f['load_kN']:.2f} kN)")
        n = len(order)
        last = order[int(0.8 * n):]
        mats, counts = np.unique(np.array(names)[bars.material_id[last]], return_counts=True)
        zs, zc = np.unique(zones_all[int(0.8 * n):], return_counts=True)
        words.append(f"final breaks (last 20 %) mainly in the {mats[np.argmax(counts)]}, {zs[np.argmax(zc)]}")
    t = p.skin_thickness
    amp = s["top_skin_waviness_at_peak_mm"] / 1e3
    if np.isfinite(amp):
        state = "wrinkled" if amp > WRINKLE_FRACTION * t else "did not wrinkle"
        words.append(f"top skin {state} (waviness {amp * 1e3:.2f} mm = {amp / t:.2f} t at the peak)")
    if np.isfinite(s["indentation_at_peak_mm"]):
        words.append(f"indentation under the load {s['indentation_at_peak_mm']:.1f} mm at the peak")
    return "; ".join(words)


def _figures(sm, model, result, hist, out, order, mid, summary, tracker):
    from ldem import plots
    from ldem.scenarios import sandwich_plots as sp

    p = sm.params
    markers = [(f"test {k}", d, P) for k, (P, d) in TESTS_3PB.items()] if p.test == "three_point" else []
    x_key = "load_point_displacement_m" if p.test == "three_point" else "mid_span_deflection_m"
    label = "load-point displacement d [mm]" if p.test == "three_point" else "mid-span deflection [mm]"
    bt = sm_theory_line(sm, model, hist, x_key)
    plots.load_displacement(hist, out / "load_deflection.png", x_key=x_key, x_label=label,
                            title=f"{'three' if p.test == 'three_point' else 'four'}-point bending, seed {p.seed}",
                            markers=markers, reference_curves=bt)
    plots.energies(hist, out / "energies.png", title="energy balance")
    x_def = tracker.x_at_peak if tracker is not None else result.state.x
    sp.broken_bar_map(model, result.state, order, out / "broken_bars.png", p)
    sp.deformed_shape(model, x_def, out / "deformed_shape.png", p, tracker)


def sm_theory_line(sm, model, hist, x_key):
    """Sandwich beam theory line (bending + core shear) over the range of the curve."""
    from ldem.scenarios.sandwich import beam_theory

    p = sm.params
    c = beam_theory(p)["compliance_load_point" if x_key == "load_point_displacement_m" else "compliance_mid_span"]
    x = np.linspace(0, 0.6 * float(np.max(hist[x_key])) if len(hist[x_key]) else 0.0, 2)
    return [("beam theory (skins E, core shear)", x, x / c)]
