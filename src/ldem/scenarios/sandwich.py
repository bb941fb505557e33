"""Sandwich panels in three- and four-point bending (paper Sections 4-5).

The panel (length 2000 mm, GRP skins 1.5 mm, XPS core 100 mm, width 500 mm, support span
1900 mm) is modelled as a slice one module thick. Skins and core are hexahedra, except for a
lattice block under the top skin where cracks are expected: its top row of modules is the
glue, the rest core. Lattice and mesh share coincident nodes (the paper's CPINTF tie).

Three-point bending: load at mid-span by a flat pad on the top skin (the beam's slope is zero
there by symmetry), supports at both ends (vertical), one also horizontal. Four-point bending
(ASTM D7249 standard configuration, loads at the quarter points of the span): half model with
symmetry at mid-span, load on a line of the top skin (a line lets the beam rotate at the load,
where a flat pad would clamp it). Every choice the paper leaves open is a key of
:class:`SandwichParams`, with its default explained in docs/sandwich.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from pydantic import Field, ValidationError

from ldem.build import assemble, join_lines
from ldem.errors import InputError
from ldem.io.config import MaterialOverride, Strict, format_validation_error
from ldem.kernels.bars import DAMAGE, RESIDUAL
from ldem.lattice import cubic_lattice
from ldem.materials import Material, calibrate, preset
from ldem.model import Constraint, Gauge, Model, Ramp, field_seed, lattice_bars, nodes_in_box
from ldem.solver import SolverSettings

mm = 1e-3


class SandwichParams(Strict):
    """Parameters of a sandwich-bending scenario (SI units); docs/sandwich.md gives each reason."""

    type: Literal["sandwich_bending"]
    test: Literal["three_point", "four_point"] = "three_point"
    # geometry (paper Section 4.2)
    length: float = Field(2.0, gt=0)
    span: float = Field(1.9, gt=0)
    width: float = Field(0.5, gt=0)
    skin_thickness: float = Field(1.5 * mm, gt=0)
    core_thickness: float = Field(100 * mm, gt=0)
    loading_span_ratio: float = Field(0.5, gt=0, lt=1)
    # lattice (Sections 5.1.1, 5.2.1)
    lattice_shape: tuple[int, int, int] = (300, 10, 1)
    module_size: float = Field(1 * mm, gt=0)
    use_lattice: bool = True
    lattice_center_x: float | None = None
    glue_rows: int = Field(1, ge=0)
    fracture_area: Literal["legacy", "text"] = "legacy"
    law: Literal["residual", "damage"] = "residual"
    # materials: Table 1 presets, optionally overridden
    core: MaterialOverride = MaterialOverride()
    glue: MaterialOverride = MaterialOverride()
    skin: MaterialOverride = MaterialOverride()
    # random field of G_f
    cv: float = Field(0.2, ge=0)
    correlation_length: float = Field(5 * mm, gt=0)
    field_model: Literal["exponential", "gaussian"] = "exponential"
    seed: int = 1
    # slice, loading and supports
    slice: Literal["free", "plane_strain"] = "free"
    loading_zone_width: float = Field(25 * mm, ge=0)
    support_width: float = Field(0.0, ge=0)
    max_displacement: float = Field(120 * mm, gt=0)
    loading_time: float = Field(0.25, gt=0)
    rise_fraction: float = Field(0.3, ge=0, lt=1)
    ramp: Literal["kinetic", "smooth_linear"] = "kinetic"
    kinetic_ratio: float = Field(0.03, gt=0, lt=1)
    kinetic_from: float = Field(0.05, gt=0, lt=1)
    # initial waviness of the top skin over the lattice span (0: a perfect panel, as the paper)
    skin_imperfection: float = Field(0.0, ge=0)
    imperfection_wavelength: float | None = Field(None, gt=0)
    # mesh outside the lattice
    h_far: float = Field(10 * mm, gt=0)
    h_core_far: float = Field(10 * mm, gt=0)
    growth: float = Field(1.25, gt=1, le=2)
    skin_elements: int = Field(1, ge=1)
    skin_hourglass_fraction: float = Field(1.0, ge=0, le=1)
    # solver
    damping_ratio: float = Field(0.05, ge=0)
    damping_frequency: float | None = Field(None, gt=0)
    mass_scaling_dt: float | None = Field(1.0e-6, gt=0)
    dt_safety: float = Field(0.9, gt=0, le=1)
    stop_load_fraction: float | None = Field(0.7, gt=0, lt=1)
    output_interval: int = Field(500, ge=1)
    vtk_interval: int = Field(0, ge=0)

    @property
    def half_model(self) -> bool:
        return self.test == "four_point"

    @property
    def mid_x(self) -> float:
        return 0.5 * self.length

    @property
    def support_x(self) -> float:
        return 0.5 * (self.length - self.span)

    @property
    def load_x(self) -> float:
        """x of the load (3PB mid-span; 4PB the load line of the modelled half) [m]."""
        if self.test == "three_point":
            return self.mid_x
        return self.mid_x - 0.5 * self.loading_span_ratio * self.span

    @property
    def lattice_x0(self) -> float:
        cx = self.lattice_center_x if self.lattice_center_x is not None else self.load_x
        return _snap(cx - 0.5 * self.lattice_shape[0] * self.module_size, self.module_size)

    @property
    def y_skin_top(self) -> float:
        """Bottom face of the top skin [m] (y = 0 is the bottom of the panel)."""
        return self.skin_thickness + self.core_thickness


@dataclass(frozen=True)
class _Box:
    """A box of node positions [m] (the shape of a config's node-set box)."""

    box_min: tuple
    box_max: tuple


def _snap(v, h):
    return round(v / h) * h


def geometry_problems(p: SandwichParams) -> list[str]:
    """Every inconsistency of the geometry, one line each, naming the scenario key."""
    out = []
    nx, ny, nz = p.lattice_shape
    L = p.module_size
    if p.span >= p.length:
        out.append(f"scenario.span = {p.span} m: must be < scenario.length = {p.length} m")
    if ny * L > p.core_thickness:
        out.append(f"scenario.lattice_shape = {list(p.lattice_shape)}: {ny} modules of {L} m are "
                   f"{ny * L} m high, more than the core ({p.core_thickness} m); the lattice must fit inside the core")
    if nz != 1:
        out.append(f"scenario.lattice_shape[2] = {nz}: the slice is one module thick (must be 1)")
    if p.glue_rows > ny:
        out.append(f"scenario.glue_rows = {p.glue_rows}: more than the lattice's {ny} rows of modules")
    x0 = p.lattice_x0
    x1 = x0 + nx * L
    lo, hi = (0.0, p.mid_x) if p.half_model else (0.0, p.length)
    if x0 < lo - 1e-12 or x1 > hi + 1e-12:
        out.append(f"scenario.lattice_center_x = {p.lattice_center_x}: the lattice spans x = [{x0:.4g}, {x1:.4g}] m, "
                   f"outside the modelled panel [{lo:.4g}, {hi:.4g}] m")
    half_zone = 0.5 * p.loading_zone_width
    if p.test == "three_point" and (p.load_x - half_zone < p.support_x or p.load_x + half_zone > p.length - p.support_x):
        out.append(f"scenario.loading_zone_width = {p.loading_zone_width} m: the loading zone leaves the span")
    if p.test == "three_point" and not (x0 <= p.load_x - half_zone and p.load_x + half_zone <= x1):
        out.append(f"scenario.loading_zone_width = {p.loading_zone_width} m: the loading zone must lie over the lattice "
                   f"(x = [{x0:.4g}, {x1:.4g}] m)")
    if p.support_x - 0.5 * p.support_width < 0:
        out.append(f"scenario.support_width = {p.support_width} m: the support at x = {p.support_x:.4g} m leaves the panel")
    if p.test == "four_point" and not (p.support_x < p.load_x < p.mid_x):
        out.append(f"scenario.loading_span_ratio = {p.loading_span_ratio}: the load line must lie between the support and mid-span")
    if p.h_far < L:
        out.append(f"scenario.h_far = {p.h_far} m: must be >= the module size {L} m")
    return out


def parse_params(data: dict) -> SandwichParams:
    """Validate a [scenario] table: every problem of keys, geometry and calibration at once."""
    try:
        p = SandwichParams.model_validate(data)
    except ValidationError as err:
        raise InputError([f"scenario.{line}" for line in format_validation_error(err)]) from None
    problems = geometry_problems(p)
    try:
        mats = materials_of(p)
    except InputError as err:
        raise InputError(problems + [f"scenario.{m}" for m in err.problems]) from None
    for m in mats[1:]:
        try:
            calibrate(m, p.module_size, fracture_area=p.fracture_area, warn=False)
        except InputError as err:
            problems.append(f"scenario.module_size = {p.module_size} m: {err}")
    if problems:
        raise InputError(problems)
    return p


def materials_of(p: SandwichParams) -> tuple[Material, Material, Material]:
    """(skin, core, glue) from Table 1 with the scenario's overrides."""
    out = []
    for name in ("skin", "core", "glue"):
        base = preset(name)
        over = getattr(p, name).model_dump(exclude_none=True)
        out.append(Material(**{**base.__dict__, **over}))
    return tuple(out)


# --- the mesh ----------------------------------------------------------------------------

def x_lines(p: SandwichParams) -> np.ndarray:
    """Grid lines along the panel: the module size over the lattice, graded to h_far away from
    it, with lines at the supports (the load and mid-span lie on the lattice's lines)."""
    from ldem.fem import uniform_lines

    L = p.module_size
    x0 = p.lattice_x0
    x1 = x0 + p.lattice_shape[0] * L
    end = p.mid_x if p.half_model else p.length
    supports = [p.support_x] + ([] if p.half_model else [p.length - p.support_x])
    points = sorted({0.0, x0, x1, end, *[x for x in supports if not x0 <= x <= x1]})
    parts = []
    for a, b in zip(points[:-1], points[1:]):
        if abs(a - x0) < 1e-12 and abs(b - x1) < 1e-12:
            parts.append(uniform_lines(a, b, L))
        elif abs(b - x0) < 1e-12:
            parts.append(b - graded_from(0.0, b - a, L, p.h_far, p.growth)[::-1])
        elif abs(a - x1) < 1e-12:
            parts.append(graded_from(a, b, L, p.h_far, p.growth))
        else:
            parts.append(uniform_lines(a, b, p.h_far))
    return join_lines(parts)


def graded_from(start, stop, h0, h_max, growth):
    """Grid lines from ``start`` to ``stop`` [m]: spacing h0 growing by ``growth`` per element
    up to h_max, then uniform (no more than h_max), ending exactly at ``stop``."""
    from ldem.fem import uniform_lines

    lines = [start]
    h = h0
    while lines[-1] + h < stop - 1e-12 and h < h_max:
        lines.append(lines[-1] + h)
        h = min(h * growth, h_max)
    rest = uniform_lines(lines[-1], stop, h_max) if stop - lines[-1] > 1e-12 else np.array([stop])
    return np.concatenate([np.array(lines[:-1]), rest])


def y_lines(p: SandwichParams) -> np.ndarray:
    """Grid lines through the thickness: skins, the core graded from h_core_far to the module
    size below the lattice, the lattice rows."""
    from ldem.fem import uniform_lines

    L = p.module_size
    t, c = p.skin_thickness, p.core_thickness
    y_lat0 = p.y_skin_top - p.lattice_shape[1] * L
    parts = [uniform_lines(0.0, t, t / p.skin_elements),
             y_lat0 - graded_from(0.0, y_lat0 - t, L, p.h_core_far, p.growth)[::-1],
             uniform_lines(y_lat0, t + c, L),
             uniform_lines(t + c, 2 * t + c, t / p.skin_elements)]
    return join_lines(parts)


@dataclass(frozen=True, eq=False)
class SandwichModel:
    """A built sandwich scenario: the Model, its solver settings and what its summary needs."""

    params: SandwichParams
    model: Model
    settings: SolverSettings
    mass_report: dict

    def observers(self, out_dir) -> list:
        """Observers of a run: the top-skin tracker and, if asked, ParaView output."""
        from ldem.scenarios.sandwich_post import SkinTracker
        obs = [SkinTracker(self)]
        if self.params.vtk_interval:
            from ldem.io.vtk import VtkSeries
            obs.append(VtkSeries(f"{out_dir}/vtk", every=self.params.vtk_interval))
        object.__setattr__(self, "_observers", obs)
        return obs

    def summarise(self, model, result, history, out_dir) -> dict:
        from ldem.scenarios.sandwich_post import summarise
        return summarise(self, model, result, history, out_dir)


def build(p: SandwichParams) -> SandwichModel:
    """The hybrid model of the scenario ``p``."""
    from ldem import fem

    skin, core, glue = materials_of(p)
    mats = (skin, core, glue)
    L = p.module_size
    nx, ny, nz = p.lattice_shape
    x0 = p.lattice_x0
    y0 = p.y_skin_top - ny * L
    lat = cubic_lattice(p.lattice_shape, L, (x0, y0, 0.0))
    _, j, _ = lat.cell_ijk()
    cell_mat = np.where(j >= ny - p.glue_rows, 2, 1)
    gf = _gf_sampler(p, mats)
    law = RESIDUAL if p.law == "residual" else DAMAGE
    if p.use_lattice:
        bars = lattice_bars(lat, cell_mat, mats, gf, p.fracture_area, law)
        m_lat = lat.node_mass(np.array([m.rho for m in mats])[cell_mat])
        X_lat = lat.coords
    else:  # all-FE model of the same panel: the lattice block meshed with hexes
        from ldem.model import BarSet
        bars, m_lat, X_lat = BarSet.empty(), np.zeros(0), np.zeros((0, 3))

    xl, yl = x_lines(p), y_lines(p)
    zl = np.array([0.0, L])
    cx, cy = 0.5 * (xl[1:] + xl[:-1]), 0.5 * (yl[1:] + yl[:-1])
    t = p.skin_thickness
    mat = np.where((cy < t) | (cy > p.y_skin_top), 0, 1)[None, :].repeat(len(cx), 0)
    in_lat = (cx[:, None] > x0) & (cx[:, None] < x0 + nx * L) & (cy[None, :] > y0) & (cy[None, :] < p.y_skin_top)
    glue_row = cy[None, :] > p.y_skin_top - p.glue_rows * L
    mat = np.where(in_lat, np.where(glue_row, 2, 1) if not p.use_lattice else -1, mat)[:, :, None]
    mesh = fem.structured_hex_mesh(xl, yl, zl, mat, tuple(m.name for m in mats))
    if p.skin_imperfection > 0:
        X_lat = X_lat + imperfection(X_lat, p, mats)
        mesh = fem.HexMesh(mesh.coords + imperfection(mesh.coords, p, mats), mesh.hexes,
                           mesh.material_id, mesh.material_names)
        if bars.n_bars:
            L0 = np.linalg.norm(X_lat[bars.nodes[:, 1]] - X_lat[bars.nodes[:, 0]], axis=1)
            bars = replace(bars, L0=L0)
    rho_hex = np.array([m.rho for m in mats])[mesh.material_id]

    boundary = [_Box((x0, y0, -1), (x0 + nx * L, y0, 1)), _Box((x0, p.y_skin_top, -1), (x0 + nx * L, p.y_skin_top, 1)),
                _Box((x0, y0, -1), (x0, p.y_skin_top, 1)), _Box((x0 + nx * L, y0, -1), (x0 + nx * L, p.y_skin_top, 1))]
    if p.half_model and abs(x0 + nx * L - p.mid_x) < 1e-9:
        boundary = boundary[:3]
    X, mass, bars, hexes, n_merged = assemble(X_lat, bars, m_lat, mesh, rho_hex, mats, 1e-3 * L,
                                              boundary if p.use_lattice else ())
    if p.skin_hourglass_fraction != 1.0:
        hexes = _soften_skin_hourglass(hexes, p.skin_hourglass_fraction)
    model = Model(X=X, mass=mass, materials=mats, bars=bars, hexes=hexes, node_sets={}, constraints=(),
                  info=dict(n_merged_nodes=n_merged, seed=p.seed, scenario=p.test,
                            lattice_box=[x0, y0, x0 + nx * L, p.y_skin_top]))
    model = _with_boundary_conditions(model, p)
    mass_report = {}
    if p.mass_scaling_dt is not None:   # after the constraints: the scaling depends on them
        from ldem.massscaling import mass_scale
        model, mass_report = mass_scale(model, p.mass_scaling_dt / p.dt_safety)
        model.info["mass_scaling_dt"] = p.mass_scaling_dt
    # the slow dynamics (damping, loading rate) follow the mass-scaled model
    omega = rayleigh_frequency(p, model.X, model.mass, model.load_scale)
    ramp = _load_ramp(p, omega)
    model = replace(model, constraints=tuple(replace(c, ramp=ramp) if c.name == "load" else c
                                             for c in model.constraints))
    settings = SolverSettings(t_end=ramp.end_time, dt=None, dt_safety=p.dt_safety,
                              damping_alpha=_damping_alpha(p, omega),
                              output_interval=p.output_interval, stop_load_fraction=p.stop_load_fraction,
                              stop_min_time=0.1 * p.loading_time, energy_tolerance=0.5)
    model.info["loading"] = dict(
        ramp=p.ramp, end_time_s=ramp.end_time, final_rate_m_per_s=p.max_displacement / p.loading_time,
        first_frequency_Hz=omega / (2 * math.pi),
        first_frequency_without_mass_scaling_Hz=rayleigh_frequency(p, X, mass, model.load_scale) / (2 * math.pi),
        damping_alpha_per_s=settings.damping_alpha,
        growth_rate_per_s=ramp.growth_rate, kinetic_ratio_design=p.kinetic_ratio if p.ramp == "kinetic" else None,
        kinetic_from_mm=p.kinetic_from * p.max_displacement * 1e3 if p.ramp == "kinetic" else None)
    return SandwichModel(params=p, model=model, settings=settings, mass_report=mass_report)


def _soften_skin_hourglass(hexes, fraction: float):
    """The skin elements with K = K_1 + fraction (K - K_1): the one-point (constant strain)
    stiffness and a fraction of the rest, which carries the element's bending. fraction = 0
    is a one-point element without static hourglass resistance, as LS-DYNA's ELFORM=1 with
    its default viscous hourglass control is in slow loading (a sensitivity study)."""
    types = np.unique(hexes.type_id[hexes.material_id == 0])
    K = hexes.K.copy()
    K[types] = hexes.K1[types] + fraction * (hexes.K[types] - hexes.K1[types])
    return replace(hexes, K=K)


def _load_ramp(p: SandwichParams, omega: float) -> Ramp:
    """The load's time history. "kinetic": E_kin / E_el = (v / (omega u))^2 for a quasi-static
    motion, so a rate v = sqrt(kinetic_ratio) omega u holds the ratio at kinetic_ratio from
    u = kinetic_from * max_displacement on, until v reaches max_displacement / loading_time."""
    if p.ramp == "kinetic":
        return Ramp("kinetic", p.loading_time, growth_rate=math.sqrt(p.kinetic_ratio) * omega,
                    start_fraction=p.kinetic_from)
    return Ramp("smooth_linear", p.loading_time, p.rise_fraction * p.loading_time)


def wrinkle_wavelength(p: SandwichParams, mats) -> float:
    """Classical wrinkling wavelength [m] of a skin on an elastic half-space core,
    2 x 1.82 t (E_f / E_c)^(1/3) (Allen 1969), used for the imperfection by default."""
    skin, core, _ = mats
    return 2 * 1.82 * p.skin_thickness * (skin.E / core.E) ** (1 / 3)


def imperfection(X, p: SandwichParams, mats) -> np.ndarray:
    """Initial waviness (n, 3) [m]: the top skin displaced by a cos(2 pi (x - x_load) / lambda)
    over the lattice span (tapered to zero over one wavelength at its ends), decaying into the
    core as exp(-pi depth / lambda)."""
    lam = p.imperfection_wavelength or wrinkle_wavelength(p, mats)
    x0 = p.lattice_x0
    x1 = x0 + p.lattice_shape[0] * p.module_size
    x, y = X[:, 0], X[:, 1]
    taper = np.clip(np.minimum(x - x0, x1 - x) / lam, 0.0, 1.0)
    taper = 0.5 - 0.5 * np.cos(np.pi * taper)
    depth = np.clip(p.y_skin_top - y, 0.0, None)
    d = np.zeros_like(X)
    d[:, 1] = p.skin_imperfection * np.cos(2 * np.pi * (x - p.load_x) / lam) * taper * np.exp(-np.pi * depth / lam)
    return d


def _gf_sampler(p: SandwichParams, mats):
    if p.cv == 0:
        return None
    from ldem.randomfield import RandomField
    lc = (p.correlation_length,) * 3

    def sample(i, points):
        m = mats[i]
        return RandomField(mean=m.Gf, cv=p.cv, correlation_lengths=lc, seed=field_seed(p.seed, m.name),
                           model=p.field_model).evaluate(points)
    return sample


def beam_theory(p: SandwichParams, skin_E=None) -> dict:
    """Sandwich beam (bending + core shear) of the full width: D [N m^2], S [N], compliance [m/N].

    D = E_f t d^2 b / 2 + E_f t^3 b / 6 + E_c c^3 b / 12 (skins about the centroid, their own
    bending, the core), S = G_c b d^2 / c (Allen; Zenkert), d = c + t.
    """
    skin, core, _ = materials_of(p)
    Ef = skin.E if skin_E is None else skin_E
    t, c, b = p.skin_thickness, p.core_thickness, p.width
    d = c + t
    D = Ef * t * d * d * b / 2 + Ef * t ** 3 * b / 6 + core.E * c ** 3 * b / 12
    G = core.E / (2 * (1 + core.nu))
    S = G * b * d * d / c
    Sp = p.span
    if p.test == "three_point":
        compliance = Sp ** 3 / (48 * D) + Sp / (4 * S)
        compliance_mid = compliance
    else:
        a = 0.5 * (1 - p.loading_span_ratio) * Sp   # support to load line
        # two loads P/2 at distance a from the supports: load-point and mid-span deflections
        compliance = 0.5 * a * a * (3 * Sp - 4 * a) / (6 * D) + 0.5 * a / S
        compliance_mid = 0.5 * a * (3 * Sp * Sp - 4 * a * a) / (24 * D) + 0.5 * a / S
    return dict(D=D, S=S, compliance_load_point=compliance, compliance_mid_span=compliance_mid)


def static_shape(p: SandwichParams, x) -> np.ndarray:
    """Deflection of the sandwich beam under the scenario's load (bending + core shear, beam
    theory), at positions ``x`` [m], divided by the deflection at the load point [-].

    Three-point: one load at mid-span; four-point: two equal loads at distance a from the
    supports. The overhangs beyond the supports turn rigidly with the end slope.
    """
    bt = beam_theory(p)
    D, Sh, S = bt["D"], bt["S"], p.span
    xi = np.asarray(x, float) - p.support_x
    xi = np.where(xi > 0.5 * S, S - xi, xi)            # symmetric about mid-span
    if p.test == "three_point":
        w_in = lambda z: z * (3 * S * S - 4 * z * z) / (48 * D) + z / (2 * Sh)  # noqa: E731
        slope0 = S * S / (16 * D) + 1 / (2 * Sh)
        w_load = w_in(0.5 * S)
        w = np.where(xi >= 0, w_in(np.clip(xi, 0, 0.5 * S)), slope0 * xi)
    else:
        a = 0.5 * (1 - p.loading_span_ratio) * S
        w_out = lambda z: 0.5 * z * (3 * a * S - 3 * a * a - z * z) / (6 * D) + 0.5 * z / Sh  # noqa: E731
        w_mid = lambda z: 0.5 * a * (3 * S * z - 3 * z * z - a * a) / (6 * D) + 0.5 * a / Sh  # noqa: E731
        slope0 = 0.5 * a * (S - a) / (2 * D) + 0.5 / Sh
        w_load = w_out(a)
        w = np.where(xi < 0, slope0 * xi, np.where(xi <= a, w_out(np.clip(xi, 0, a)), w_mid(np.clip(xi, a, 0.5 * S))))
    return w / w_load


def rayleigh_frequency(p: SandwichParams, X, mass, load_scale: float) -> float:
    """First bending circular frequency [rad/s] of the model with nodal masses ``mass`` [kg]:
    Rayleigh's quotient with the static deflection shape, omega^2 = k / m_eff, k the beam
    theory's load-point stiffness of the full width and m_eff = sum m phi^2 (phi = 1 at the
    load point) of the slice, times ``load_scale``. It is also the ratio that makes the kinetic
    energy of a quasi-static motion at load-point rate v, at load-point displacement u,
    E_kin / E_el = (v / (omega u))^2."""
    phi = static_shape(p, X[:, 0])
    m_eff = load_scale * float(np.sum(mass * phi * phi))
    k = 1.0 / beam_theory(p)["compliance_load_point"]
    return math.sqrt(k / m_eff)


def _damping_alpha(p: SandwichParams, omega: float) -> float:
    """alpha = 2 zeta omega [1/s] at damping_frequency, by default at ``omega`` [rad/s], the
    first bending frequency of the (mass-scaled) model."""
    if p.damping_ratio == 0:
        return 0.0
    if p.damping_frequency is not None:
        omega = 2.0 * math.pi * p.damping_frequency
    return 2.0 * p.damping_ratio * omega


def first_frequency(p: SandwichParams, mats) -> float:
    """First bending frequency [Hz] of the simply supported sandwich beam (Timoshenko-type
    correction 1 / sqrt(1 + pi^2 D / (S L^2)) for core shear)."""
    skin, core, _ = mats
    bt = beam_theory(p)
    mu = p.width * (2 * p.skin_thickness * skin.rho + p.core_thickness * core.rho)
    L = p.span
    w = (math.pi / L) ** 2 * math.sqrt(bt["D"] / mu) / math.sqrt(1 + math.pi ** 2 * bt["D"] / (bt["S"] * L * L))
    return w / (2 * math.pi)


def _with_boundary_conditions(model: Model, p: SandwichParams) -> Model:
    """Supports, load, symmetry, the through-thickness condition and the gauges."""
    X = model.X
    L = p.module_size
    tol = 1e-3 * L
    top = p.y_skin_top + p.skin_thickness
    hw = 0.5 * p.support_width
    sets, cons = {}, []
    sets["support_left"] = nodes_in_box(X, (p.support_x - hw, 0, None), (p.support_x + hw, 0, None), tol)
    if p.half_model:
        sets["symmetry"] = nodes_in_box(X, (p.mid_x, None, None), (p.mid_x, None, None), tol)
        cons.append(Constraint("support_left", sets["support_left"], (1,)))
        cons.append(Constraint("symmetry", sets["symmetry"], (0,)))
    else:
        xr = p.length - p.support_x
        sets["support_right"] = nodes_in_box(X, (xr - hw, 0, None), (xr + hw, 0, None), tol)
        cons.append(Constraint("support_left", sets["support_left"], (0, 1)))
        cons.append(Constraint("support_right", sets["support_right"], (1,)))
    hz = 0.5 * p.loading_zone_width if p.test == "three_point" else 0.0
    top_lo = (None, top - 2 * p.skin_imperfection, None)   # the imperfection moves the top face
    top_hi = (None, top + 2 * p.skin_imperfection, None)
    sets["load"] = nodes_in_box(X, (p.load_x - hz, top_lo[1], None), (p.load_x + hz, top_hi[1], None), tol)
    x0, _, x1, _ = model.info["lattice_box"]
    sets["top_skin"] = nodes_in_box(X, (x0, top_lo[1], 0.0), (x1, top_hi[1], 0.0), tol)
    # its ramp is set by build, once the mass-scaled first frequency is known
    cons.append(Constraint("load", sets["load"], (1,), -p.max_displacement))
    if p.slice == "plane_strain":
        sets["all"] = np.arange(len(X), dtype=np.int64)
        cons.append(Constraint("plane_strain", sets["all"], (2,)))
    else:
        # free to contract through the thickness: the face z = 0 is a plane of symmetry (uz = 0)
        # and the face z = L is free. Holding only a rigid z-motion would let the slice, a plate
        # one module thick, buckle sideways (lateral buckling of a 1 mm wide beam), which the
        # 500 mm wide panel cannot do.
        sets["z_symmetry"] = nodes_in_box(X, (None, None, 0.0), (None, None, 0.0), tol)
        cons.append(Constraint("z_symmetry", sets["z_symmetry"], (2,)))
    sets["mid_bottom"] = nodes_in_box(X, (p.mid_x, 0, None), (p.mid_x, 0, None), tol)
    from ldem.model import check_node_sets
    check_node_sets({f"scenario:{k}": v for k, v in sets.items()})
    gauges = (Gauge("mid_span_deflection_m", sets["mid_bottom"], 1, -1.0),)
    scale = p.width / L * (2.0 if p.half_model else 1.0)
    return Model(X=X, mass=model.mass, materials=model.materials, bars=model.bars, hexes=model.hexes,
                 node_sets=sets, constraints=tuple(cons), load_constraint="load", load_component=1,
                 load_scale=scale, load_sign=-1.0, gauges=gauges, info=model.info)
