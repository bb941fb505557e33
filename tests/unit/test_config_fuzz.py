"""Fuzzing the config loader (Hypothesis): any input, however mangled, either builds a model or
is refused with InputError (the CLI's exit status 2), never another exception. Mutations of a
small valid config: keys deleted, values replaced by other types or by absurd and non-finite
numbers, unknown keys added. About half a minute."""

from __future__ import annotations

import copy
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ldem.errors import InputError
from ldem.run.execute import prepare

BASE = {
    "materials": {"core": {"preset": "core"}},
    "lattice": {"shape": [4, 2, 2], "spacing": 1e-3, "material": "core"},
    "random_field": {"cv": 0.2, "correlation_lengths": [2e-3, 2e-3, 2e-3], "seed": 1},
    "node_sets": {"left": {"box_max": [0.0, math.inf, math.inf]}, "right": {"box_min": [0.004, -math.inf, -math.inf]}},
    "supports": [{"node_set": "left", "components": ["x", "y", "z"]}],
    "loads": [{"name": "pull", "node_set": "right", "component": "x", "displacement": 1e-4, "duration": 1e-4}],
    "output": {"load": "pull", "interval": 10, "plots": False},
    "solver": {"t_end": 1e-4, "damping_ratio": 0.05, "damping_frequency": 5e3},
}

SPECIAL = [0, -1, 1, 2, 3, 10 ** 9, -(10 ** 9), 0.0, -1.0, 1e-300, 1e300, math.nan, math.inf, -math.inf, 1e-3, 0.5,
           "", "core", "x", "residual", True, False, [], {}, [1, 2], [0.0, 0.0, 0.0], [1e300, 1, 1], None]
values = st.one_of(st.sampled_from(SPECIAL), st.integers(-10, 60), st.floats(allow_nan=True, allow_infinity=True),
                   st.text(max_size=6), st.lists(st.integers(-3, 40), max_size=4))


def paths(data, prefix=()):
    """Every key path of a nested dict/list config."""
    out = []
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for k, v in items:
        out.append(prefix + (k,))
        out += paths(v, prefix + (k,))
    return out


def mutate(data, actions):
    data = copy.deepcopy(data)
    for kind, pick, value in actions:
        value = copy.deepcopy(value)   # a fresh copy: a list put in twice and then changed in place would nest in itself
        ps = paths(data)
        if not ps:
            break
        path = ps[pick % len(ps)]
        node = data
        for k in path[:-1]:
            node = node[k]
        last = path[-1]
        if kind == "delete" and isinstance(node, dict):
            del node[last]
        elif kind == "add" and isinstance(node, dict):
            node[f"unknown_{pick % 3}"] = value
        else:
            node[last] = value
    return data


actions = st.lists(st.tuples(st.sampled_from(["replace", "replace", "delete", "add"]), st.integers(0, 10 ** 6), values),
                   min_size=1, max_size=4)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(actions)
def test_any_mutated_config_builds_or_is_refused(acts):
    data = mutate(BASE, acts)
    try:
        prepare(data)
    except InputError as err:
        assert err.problems and all(isinstance(p, str) and p for p in err.problems)


def test_the_base_config_builds():
    prep = prepare(copy.deepcopy(BASE))
    assert prep.model.bars.n_bars > 0


@pytest.mark.parametrize("junk", [[], 3, "text", {"scenario": 1}, {"scenario": {"type": None}}, {"lattice": []}])
def test_wrong_shapes_of_the_whole_config(junk):
    with pytest.raises(InputError):
        prepare(junk if isinstance(junk, dict) else {"materials": junk})
