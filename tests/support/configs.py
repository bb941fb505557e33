"""The small tension prism the CLI, bad-input and export tests build: a lattice of 4 x 2 x 2
modules of XPS, the left end held, the right end pulled. ``tension_toml(**changes)`` gives its
TOML text with any slot changed (values as TOML text; *_extra slots add lines to a table, tables_extra whole tables at the
end)."""

from __future__ import annotations

TEMPLATE = """
title = "{title}"
[materials.core]
preset = "core"
{material_extra}
[lattice]
shape = {shape}
spacing = {spacing}
material = "core"
{lattice_extra}
[node_sets.left]
box_max = [0.0, inf, inf]
[node_sets.right]
box_min = [0.004, -inf, -inf]
[[supports]]
node_set = "left"
components = ["x", "y", "z"]
[[loads]]
name = "pull"
node_set = "right"
component = "x"
displacement = {displacement}
duration = {duration}
rise_time = {rise_time}
[solver]
t_end = {t_end}
{solver_extra}
{tables_extra}
"""
DEFAULTS = dict(title="tension, 4 x 2 x 2 modules", material_extra="", shape="[4, 2, 2]", spacing="1e-3",
                lattice_extra="", displacement="1e-4", duration="1e-4", rise_time="0.0", t_end="1e-4",
                solver_extra="", tables_extra="")


def tension_toml(**changes) -> str:
    unknown = set(changes) - set(DEFAULTS)
    if unknown:
        raise KeyError(f"no slot {sorted(unknown)} in the tension template")
    return TEMPLATE.format(**{**DEFAULTS, **changes})


def write_tension(tmp_path, name="c.toml", **changes):
    path = tmp_path / name
    path.write_text(tension_toml(**changes))
    return path
