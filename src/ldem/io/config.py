"""TOML config files -> validated tables (every key documented in docs/config.md).

The schemas here describe input only: they import nothing of the model. Every field carries
its unit and a one-line description, which the error messages quote and docs/config.md
lists. Validation reports every problem at once, one line each, naming the key, the value and
what is valid; nothing is built or written before the whole input is valid.
"""

from __future__ import annotations

import math
import types
import typing
from pathlib import Path
from typing import Annotated, Literal

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, field_validator, model_validator

from ldem.errors import InputError

Axis = Literal["x", "y", "z"]
PositiveFloat = Annotated[float, Field(gt=0)]
Vec3 = tuple[float, float, float]
INF3 = (math.inf, math.inf, math.inf)


def fld(default=..., unit: str = "-", description: str = "", **constraints):
    """A config field with its unit and one-line description (for messages and docs)."""
    return Field(default, description=description, json_schema_extra={"unit": unit}, **constraints)


class Strict(BaseModel):
    """A config table: unknown keys and non-finite numbers are errors; values are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# --- materials -------------------------------------------------------------------------------

class MaterialOverride(Strict):
    """Material constants (SI), each optional: they override a preset or a default."""

    E: float | None = fld(None, "Pa", "Young's modulus", gt=0)
    nu: float | None = fld(None, "-", "Poisson's ratio", gt=-1, lt=0.5)
    rho: float | None = fld(None, "kg/m^3", "mass density", gt=0)
    Gf: float | None = fld(None, "J/m^2", "fracture energy (a material with Gf can be a lattice material)", gt=0)
    sigma_p: float | None = fld(None, "Pa", "tensile strength (eq. 15)", gt=0)
    Re: float | None = fld(None, "m", "characteristic size of the structure R_e (eq. 15; sets only s)", gt=0)
    d_eq: float | None = fld(None, "m", "equivalent length, given instead of sigma_p (eq. 11)", gt=0)
    Kc: float | None = fld(None, "Pa m^0.5", "fracture toughness (default sqrt(Gf E))", gt=0)
    sigma_c: float | None = fld(None, "Pa", "crushing stress: the plateau of the lattice bars and of one_point "
                                "hexahedra in compression (default none: linear in compression, as the paper; XPS "
                                "0.3-0.7e6, docs/calibration.md, docs/elements.md)", gt=0)
    densification_strain: float | None = fld(None, "-", "compressive bar strain (hexahedra: volumetric strain) where "
                                             "a crushed bar stiffens again (default none: an endless plateau; needs "
                                             "sigma_c)", gt=0, lt=1)


class MaterialCfg(MaterialOverride):
    preset: Literal["core", "glue", "skin"] | None = fld(None, "", "a material of the paper's Table 1 to start from")


# --- geometry ----------------------------------------------------------------------------------

class BoxCfg(BaseModel):
    """A box of positions [m]; +-inf (or a missing bound) is unbounded."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=True)

    box_min: Vec3 = fld((-math.inf, -math.inf, -math.inf), "m", "lower corner of the box")
    box_max: Vec3 = fld(INF3, "m", "upper corner of the box")


class LayerCfg(BoxCfg):
    material: str = fld(..., "", "material of the modules or elements whose centre lies in the box")


class LatticeCfg(Strict):
    shape: tuple[int, int, int] = fld(..., "modules", "modules along x, y, z")
    spacing: float = fld(..., "m", "module size L (at least 1 um: the lattice is a continuum model)", ge=1e-6)
    origin: Vec3 = fld((0.0, 0.0, 0.0), "m", "corner of module (0, 0, 0)")
    material: str = fld(..., "", "default material of the modules")
    layers: list[LayerCfg] = fld([], "", "boxes of modules of another material, applied in order")
    voids: list[BoxCfg] = fld([], "", "boxes of removed modules (their centre in the box), e.g. a notch")
    fracture_area: Literal["legacy", "text"] | PositiveFloat = fld(
        "legacy", "", 'equivalent fracture area: convention "legacy" or "text" with c_A = 3/22, or c_A itself '
        "(A* = c_A L^2, legacy convention; docs/calibration.md)")
    law: Literal["residual", "damage"] = fld("residual", "", "unloading of the bar law: residual strain "
                                             "(paper Fig. 1b) or secant to the origin")


class RandomFieldCfg(Strict):
    cv: float = fld(0.0, "-", "coefficient of variation of G_f (0: uniform)", ge=0, le=3)
    correlation_lengths: Vec3 = fld((5e-3, 5e-3, 5e-3), "m", "correlation lengths (L_cx, L_cy, L_cz)")
    model: Literal["exponential", "gaussian"] = fld("exponential", "", "covariance of the underlying Gaussian field")
    seed: int = fld(1, "", "seed of the field (one field per material, from seed and material name)",
                    ge=0, le=2 ** 32 - 1)


class LinesCfg(Strict):
    """Grid lines of one axis: explicit ``lines`` or segments of (start, stop, h_start, h_stop)."""

    lines: list[float] | None = fld(None, "m", "explicit grid lines")
    segments: list[tuple[float, float, float, float]] | None = fld(
        None, "m", "graded segments (start, stop, h_start, h_stop)")

    @model_validator(mode="after")
    def _one_of(self):
        if (self.lines is None) == (self.segments is None):
            raise ValueError("give either lines or segments")
        return self


class ElementCfg(Strict):
    """The element formulation of hexahedra (docs/elements.md), as LS-DYNA names them."""

    formulation: Literal["incompatible_modes", "one_point", "selective_reduced"] = fld(
        "incompatible_modes", "", "ldem's corotational incompatible-mode element; LS-DYNA's ELFORM 1 "
        "(one point, needs hourglass control) or ELFORM 2 (2x2x2 deviatoric, 1-point volumetric)")
    hourglass_type: int = fld(1, "", "one_point only: LS-DYNA's IHQ, 1-3 viscous, 4-5 Flanagan-Belytschko "
                              "stiffness, 6 Belytschko-Bindeman assumed strain", ge=1, le=6)
    hourglass_coefficient: float = fld(0.1, "-", "one_point only: LS-DYNA's QM (type 6: 1 is exact in bending "
                                       "of rectangular elements)", gt=0)

    @field_validator("hourglass_type", "hourglass_coefficient")
    @classmethod
    def _one_point_only(cls, value, info: ValidationInfo):
        form = info.data.get("formulation")
        if form is not None and form != "one_point":
            raise ValueError(f"only with formulation = 'one_point' ({form} has no hourglass modes)")
        return value


class HexBlockCfg(Strict):
    x: LinesCfg = fld(..., "m", "grid lines along x")
    y: LinesCfg = fld(..., "m", "grid lines along y")
    z: LinesCfg = fld(..., "m", "grid lines along z")
    material: str = fld(..., "", "default material of the elements")
    layers: list[LayerCfg] = fld([], "", "boxes of elements of another material, applied in order")
    holes: list[BoxCfg] = fld([], "", "boxes with no elements (e.g. where the lattice is)")
    element: ElementCfg = fld(ElementCfg(), "", "element formulation of every element of the block")


class TieCfg(Strict):
    tolerance: float = fld(1e-7, "m", "lattice and mesh nodes closer than this become one node", gt=0)
    required: list[BoxCfg] = fld([], "", "boxes whose lattice nodes must each meet a mesh node")


# --- boundary conditions ---------------------------------------------------------------------

class SupportCfg(Strict):
    node_set: str = fld(..., "", "node set whose DOFs are fixed")
    components: list[Axis] = fld(..., "", "fixed components")


RampKind = Literal["smooth_linear", "smoothstep", "linear"]


class LoadCfg(Strict):
    name: str = fld("load", "", "name of the load (output.load refers to it)")
    node_set: str = fld(..., "", "node set the load acts on")
    component: Axis = fld(..., "", "component of the load")
    displacement: float | None = fld(None, "m", "prescribed displacement reached at `duration`")
    force: float | None = fld(None, "N", "total force reached at `duration`, shared equally by the nodes")
    ramp: RampKind = fld("smooth_linear", "", "time history: constant rate after a half-cosine rise, "
                         "smoothstep, or linear")
    duration: float = fld(..., "s", "time at which the ramp reaches the amplitude", gt=0)
    rise_time: float = fld(0.0, "s", "smooth_linear: duration of the half-cosine rise of the rate", ge=0)

    @model_validator(mode="after")
    def _one_amplitude(self):
        if (self.displacement is None) == (self.force is None):
            raise ValueError("give either displacement [m] or force [N]")
        return self


class RigidBodyCfg(Strict):
    """A rigid body along z in penalty contact with a node set (docs/contact.md)."""

    name: str = fld(..., "", "name of the body (output.load may name it: the load is its force on the model)")
    shape: Literal["cylinder", "pad"] = fld(..., "", "a cylinder, or a flat pad with rounded edges")
    radius: float | None = fld(None, "m", "cylinder: its radius", gt=0)
    width: float | None = fld(None, "m", "pad: width of its face, rounded edges included", gt=0)
    edge_radius: float | None = fld(None, "m", "pad: radius of its rounded edges (at most width / 2)", gt=0)
    position: tuple[float, float] = fld(..., "m", "(x, y) of the cylinder's axis, or of the pad's centre (its "
                                        "faces lie edge_radius from it)")
    angle: float = fld(0.0, "rad", "pad: direction of its face in the xy-plane (0: along x)")
    node_set: str = fld(..., "", "node set the body can touch")
    component: Literal["x", "y"] = fld("y", "", "direction of the prescribed displacement")
    displacement: float = fld(0.0, "m", "prescribed displacement of the body reached at `duration` (0: fixed)")
    ramp: RampKind = fld("smooth_linear", "", "time history of the displacement (as for [[loads]])")
    duration: float | None = fld(None, "s", "time at which the ramp reaches the displacement", gt=0)
    rise_time: float = fld(0.0, "s", "smooth_linear: duration of the half-cosine rise of the rate", ge=0)
    rotation: Literal["fixed", "free"] = fld("fixed", "", "about its axis: fixed, or free (the angle at which "
                                             "the contact forces have no moment)")
    penalty: Literal["auto"] | PositiveFloat = fld("auto", "N/m", "penalty stiffness per node, or auto: "
                                                   "penalty_factor x the node's own stiffness")
    penalty_factor: float = fld(0.2, "-", "auto: fraction of the largest eigenvalue of each node's stiffness "
                                "block (0.2 keeps the time step)", gt=0)
    friction: float = fld(0.0, "-", "Coulomb friction coefficient mu (0: frictionless)", ge=0)

    @model_validator(mode="after")
    def _shape_and_motion(self):
        if self.shape == "cylinder" and (self.radius is None or self.width is not None
                                         or self.edge_radius is not None):
            raise ValueError("a cylinder needs radius [m] (and no width or edge_radius)")
        if self.shape == "pad" and (self.width is None or self.edge_radius is None or self.radius is not None):
            raise ValueError("a pad needs width and edge_radius [m] (and no radius)")
        if self.shape == "pad" and self.edge_radius > 0.5 * self.width:
            raise ValueError(f"edge_radius = {self.edge_radius} m: must be <= width / 2 = {0.5 * self.width:g} m")
        if self.displacement != 0 and self.duration is None:
            raise ValueError("a displacement needs duration [s]")
        return self


class GaugeCfg(Strict):
    name: str = fld(..., "", "history column of the gauge")
    node_set: str = fld(..., "", "node set averaged")
    component: Axis = fld(..., "", "displacement component")
    sign: float = fld(1.0, "-", "factor of the mean displacement")


# --- solver and output (one schema for every kind of config) -------------------------------

class OutputCfg(Strict):
    load: str | None = fld(None, "", "the load (or rigid body) whose reaction (or force) is the history's "
                           "load_N (default: the first load, else the first moving rigid body)")
    load_scale: float = fld(1.0, "-", "factor of the load in outputs (e.g. a slice reported for the full width)")
    load_sign: float = fld(1.0, "-", "-1 reports a compressive load as positive")
    interval: int = fld(100, "steps", "steps between history rows", ge=1)
    vtk_interval: int = fld(0, "rows", "every n-th history row also writes ParaView output (0: none)", ge=0)
    gauges: list[GaugeCfg] = fld([], "", "displacement outputs")
    plots: bool = fld(True, "", "draw the figures at the end")


class SolverCfg(Strict):
    t_end: float | None = fld(None, "s", "end time (scenarios derive it from their loading)", gt=0)
    dt: float | None = fld(None, "s", "a fixed time step instead of dt_safety x the critical step", gt=0)
    dt_safety: float | None = fld(None, "-", "time step over the critical step 2/omega_max (default 0.9)",
                                  gt=0, le=1.0)
    damping_alpha: float | None = fld(None, "1/s", "mass-proportional damping coefficient alpha", ge=0)
    damping_ratio: float = fld(0.0, "-", "damping ratio zeta at damping_frequency: alpha = 2 zeta 2 pi f", ge=0)
    damping_frequency: float | None = fld(None, "Hz", "frequency of damping_ratio (scenarios: the first "
                                          "bending frequency of the model by default)", gt=0)
    stop_load_fraction: float | None = fld(None, "-", "stop once bars broke and the load fell below this "
                                           "fraction of its peak", gt=0, lt=1)
    stop_min_time: float = fld(0.0, "s", "no stop by stop_load_fraction before this time", ge=0)
    energy_tolerance: float = fld(0.5, "-", "relative energy-balance error that counts as instability", gt=0)
    mass_scaling_dt: float | None = fld(None, "s", "add mass where needed for this time step (as DT2MS)", gt=0)

    def alpha(self, default_omega: float | None = None) -> float:
        """Mass-proportional damping alpha [1/s]: given, or 2 zeta omega at damping_frequency,
        or at ``default_omega`` [rad/s] (a scenario's first frequency) when none is given."""
        if self.damping_alpha is not None:
            return self.damping_alpha
        if self.damping_ratio > 0 and self.damping_frequency is not None:
            return 2.0 * self.damping_ratio * 2.0 * math.pi * self.damping_frequency
        if self.damping_ratio > 0 and default_omega is not None:
            return 2.0 * self.damping_ratio * default_omega
        return 0.0


class ConfigFile(Strict):
    title: str = fld("", "", "free text, used in figures")
    materials: dict[str, MaterialCfg] = fld({}, "", "materials by name")
    lattice: LatticeCfg | None = fld(None, "", "one block of cubic modules")
    random_field: RandomFieldCfg = fld(RandomFieldCfg(), "", "Weibull random field of G_f")
    hex_blocks: list[HexBlockCfg] = fld([], "", "structured hexahedral meshes")
    tie: TieCfg = fld(TieCfg(), "", "how lattice and mesh nodes are merged")
    node_sets: dict[str, BoxCfg] = fld({}, "", "boxes of node positions, by name")
    supports: list[SupportCfg] = fld([], "", "fixed DOFs")
    loads: list[LoadCfg] = fld([], "", "prescribed displacements and nodal forces")
    rigid_bodies: list[RigidBodyCfg] = fld([], "", "rigid cylinders and pads in penalty contact")
    output: OutputCfg = fld(OutputCfg(), "", "history rows, the load, gauges, figures")
    solver: SolverCfg = fld(SolverCfg(), "", "time integration")
    scenario: dict | None = fld(None, "", "a scenario builder's table (its type selects the builder)")


# --- reading and messages --------------------------------------------------------------------

def _loc(loc) -> str:
    return ".".join(str(p) if not isinstance(p, int) else f"[{p}]" for p in loc).replace(".[", "[")


def _model_of(annotation):
    """The config table class inside an annotation (X, X | None, list[X], dict[str, X]), or None."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_of(arg)
        if found is not None:
            return found
    return None


def field_doc(schema: type[BaseModel], loc) -> tuple[str, str] | None:
    """(unit, description) of the field at ``loc`` (a key path) of ``schema``, or None."""
    cls, info = schema, None
    for part in loc:
        if isinstance(part, int) or cls is None:
            continue
        if part not in cls.model_fields:
            if info is not None and typing.get_origin(info.annotation) is dict:
                continue     # a dict key (a material or node-set name)
            return None
        info = cls.model_fields[part]
        cls = _model_of(info.annotation)
    if info is None:
        return None
    return (info.json_schema_extra or {}).get("unit", ""), info.description or ""


def format_validation_error(err: ValidationError, schema: type[BaseModel] | None = None,
                            prefix: str = "") -> list[str]:
    """One line per problem: ``key = value unit: what is valid (what the key is)``."""
    out = []
    for e in err.errors():
        loc = tuple(p for p in e["loc"] if not (isinstance(p, str) and p.startswith(("function-", "literal["))))
        key = prefix + _loc(loc)
        doc = field_doc(schema, loc) if schema is not None else None
        unit = f" {doc[0]}" if doc and doc[0] and doc[0] not in ("-",) else ""
        what = f" ({doc[1]})" if doc and doc[1] else ""
        if e["type"] == "extra_forbidden":
            out.append(f"{key}: unknown key (check its spelling against docs/config.md)")
        elif e["type"] == "missing":
            out.append(f"{key}: missing key (required){what}")
        else:
            msg = e["msg"].replace("Value error, ", "")
            out.append(f"{key} = {e.get('input')!r}{unit}: {msg}{what}")
    return out


def read_toml(path) -> dict:
    """Parse a TOML file; errors of access, encoding or syntax become InputError."""
    p = Path(path)
    if not p.is_file():
        raise InputError([f"config = {str(path)!r}: no such file"])
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise InputError([f"config {str(path)!r}: not a text file (TOML must be UTF-8)"]) from None
    except tomllib.TOMLDecodeError as err:
        raise InputError([f"config {str(path)!r}: invalid TOML ({err})"]) from None


def validate(schema: type[BaseModel], data, prefix: str = ""):
    """``schema`` validated from ``data``; InputError with one line per problem."""
    try:
        return schema.model_validate(data)
    except ValidationError as err:
        raise InputError(format_validation_error(err, schema, prefix)) from None


def reference_problems(cfg: ConfigFile) -> list[str]:
    """References of a generic config that point nowhere (materials, node sets, loads)."""
    problems = []
    if cfg.scenario is None:
        if cfg.solver.t_end is None:
            problems.append("solver.t_end: missing key (required: end time [s])")
        if cfg.lattice is None and not cfg.hex_blocks:
            problems.append("lattice: missing section (a model needs a lattice or hex_blocks)")
        if cfg.solver.damping_ratio > 0 and cfg.solver.damping_frequency is None and cfg.solver.damping_alpha is None:
            problems.append(f"solver.damping_ratio = {cfg.solver.damping_ratio}: needs solver.damping_frequency [Hz] "
                            "(or give solver.damping_alpha [1/s])")
    names = set(cfg.materials)
    refs = []
    if cfg.lattice is not None:
        refs.append(("lattice.material", cfg.lattice.material))
        refs += [(f"lattice.layers[{i}].material", layer.material) for i, layer in enumerate(cfg.lattice.layers)]
    for b, blk in enumerate(cfg.hex_blocks):
        refs.append((f"hex_blocks[{b}].material", blk.material))
        refs += [(f"hex_blocks[{b}].layers[{i}].material", layer.material) for i, layer in enumerate(blk.layers)]
    problems += [f"{key} = {name!r}: not a material of [materials] (defined: {sorted(names)})"
                 for key, name in refs if name not in names]
    sets = set(cfg.node_sets)
    for key, name in ([(f"supports[{i}].node_set", s.node_set) for i, s in enumerate(cfg.supports)]
                      + [(f"loads[{i}].node_set", s.node_set) for i, s in enumerate(cfg.loads)]
                      + [(f"rigid_bodies[{i}].node_set", s.node_set) for i, s in enumerate(cfg.rigid_bodies)]
                      + [(f"output.gauges[{i}].node_set", s.node_set) for i, s in enumerate(cfg.output.gauges)]):
        if name not in sets:
            problems.append(f"{key} = {name!r}: not a node set of [node_sets] (defined: {sorted(sets)})")
    load_names = [load.name for load in cfg.loads]
    for i, body in enumerate(cfg.rigid_bodies):
        if body.name in load_names:
            problems.append(f"rigid_bodies[{i}].name = {body.name!r}: already the name of a load or rigid body")
        load_names.append(body.name)
    if cfg.output.load is not None and cfg.output.load not in load_names:
        problems.append(f"output.load = {cfg.output.load!r}: not the name of a [[loads]] or [[rigid_bodies]] "
                        f"entry ({load_names})")
    return problems


# --- the tables of docs/config.md ----------------------------------------------------------

def _type_name(annotation) -> str:
    """A short, readable name of a field's type ("float or none", "one of "a", "b"", ...)."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is Annotated:
        return _type_name(args[0]) + " > 0"
    if origin is Literal:
        return "one of " + ", ".join(f'"{a}"' for a in args)
    if origin in (typing.Union, types.UnionType):
        names = [_type_name(a) for a in args if a is not type(None)]
        return " or ".join(names) + (" or none" if type(None) in args else "")
    if origin is tuple:
        return f"[{', '.join(_type_name(a) for a in args)}]"
    if origin is list:
        return f"list of {_type_name(args[0])}"
    if origin is dict:
        return f"tables by name of {_type_name(args[1])}"
    return getattr(annotation, "__name__", str(annotation))


def _default(info) -> str:
    if info.is_required():
        return "required"
    d = info.default
    if isinstance(d, BaseModel):
        return "(table)"
    if isinstance(d, str):
        return f'"{d}"'
    if isinstance(d, (list, tuple)) and not d:
        return "none"
    return str(d) if not isinstance(d, float) else f"{d:g}"


def schema_rows(schema: type[BaseModel], prefix: str = "") -> list[tuple[str, str, str, str, str]]:
    """(key, type, default, unit, description) of every field of ``schema``, nested tables
    flattened with dotted keys (lists and dicts of tables as key[], key.<name>)."""
    rows = []
    for name, info in schema.model_fields.items():
        key = f"{prefix}{name}"
        sub = _model_of(info.annotation)
        unit = (info.json_schema_extra or {}).get("unit", "")
        if sub is not None and sub is not schema:
            origin = typing.get_origin(info.annotation)
            inner = f"{key}[]." if origin is list else (f"{key}.<name>." if origin is dict else f"{key}.")
            rows.append((key, "table" + (" list" if origin is list else " by name" if origin is dict else ""),
                         "", "", info.description or ""))
            rows += schema_rows(sub, inner)
        else:
            rows.append((key, _type_name(info.annotation), _default(info), unit, info.description or ""))
    return rows


def schema_markdown(schema: type[BaseModel], prefix: str = "") -> str:
    """A markdown table of the fields of ``schema`` (docs/config.md)."""
    lines = ["| key | type | default | unit | meaning |", "|---|---|---|---|---|"]
    lines += [f"| `{k}` | {t} | {d} | {u} | {m} |" for k, t, d, u, m in schema_rows(schema, prefix)]
    return "\n".join(lines)


if __name__ == "__main__":   # python -m ldem.io.config: the generated tables of docs/config.md
    print(schema_markdown(ConfigFile))
