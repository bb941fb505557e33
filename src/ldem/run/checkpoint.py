"""The checkpoint format: what a resumable run saves, and what a resume must match.

A checkpoint is taken at the top of a step ``s`` (before its forces are computed) and holds
everything that defines the run from there on:

* the arrays and scalars of the state (``State.ARRAYS``, ``State.SCALARS``: positions,
  velocities, bar history, break steps, velocities of the constrained DOFs, time, step, works)
  and of the solver's watch (``Watch.SCALARS``: peak load, last row's load, breaks recorded);
* the output positions: history.csv holds exactly the rows of steps < s, broken_bars.csv the
  first ``n_break_rows`` rows;
* SHA-256 fingerprints of the resolved config, of the model (geometry, masses, bars, hexes,
  constraints and loads) and of the random-field values of the bars (eps_p, eps_u, G_f), so that
  a resume against a changed model is refused instead of giving a silently different run;
* the states of the observers that have one (``checkpoint_state``).

It is one ``checkpoint.npz`` beside the results, written atomically (ldem.io.atomic).
docs/checkpoints.md describes the format and the resume.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ldem.dynamics.solver import Watch
from ldem.dynamics.state import State
from ldem.errors import InputError
from ldem.io.atomic import atomic_path

CHECKPOINT = "checkpoint.npz"
FORMAT = 4   # 4: the rigid bodies' angles and stick points, the friction work


def canonical_json(data) -> str:
    """JSON with sorted keys: the same text for a config and its copy read back from JSON."""
    return json.dumps(data, sort_keys=True, allow_nan=True, default=_json_default, separators=(",", ":"))


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return str(obj)


def config_hash(data: dict) -> str:
    """SHA-256 of a config dictionary (key order does not matter)."""
    return hashlib.sha256(canonical_json(data).encode()).hexdigest()


def _hash_arrays(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class Fingerprint:
    """What a checkpoint must match to be resumed: config, model and random field hashes, dt [s]."""

    config_sha256: str
    model_sha256: str
    random_field_sha256: str
    dt: float

    @staticmethod
    def of(data: dict, model, dt: float) -> "Fingerprint":
        b, h = model.bars, model.hexes
        conditions = [model.node_sets[c.node_set] for c in (*model.constraints, *model.forces)]
        conditions += [np.array([c.displacement, *c.components], float) for c in model.constraints]
        conditions += [np.array([f.force, f.component], float) for f in model.forces]
        conditions += [a for c in model.contacts
                       for a in (c.node_ids, c.k, c.geometry, np.array([*c.body.position, c.body.angle,
                                                                        c.body.motion.displacement,
                                                                        c.body.motion.component,
                                                                        c.body.penalty.friction], float))]
        arrays = _hash_arrays(model.X, model.mass, b.nodes, b.L0, b.EA, b.kind, b.material_id, np.array([int(b.law)]),
                              h.nodes, h.type_id, h.K, *conditions)
        return Fingerprint(config_hash(data), arrays, _hash_arrays(b.eps_p, b.eps_u, b.Gf), float(dt))

    def mismatches(self, meta: dict) -> list[str]:
        """One line per difference between this run and a checkpoint's metadata."""
        what = dict(config_sha256="the resolved config", model_sha256="the model (geometry, masses, "
                    "bars, hexes, supports, loads)", random_field_sha256="the random-field values of the "
                    "bars (eps_p, eps_u, G_f: seed or random_field settings)", dt="the time step")
        short = (lambda v: f"{v[:12]}..." if isinstance(v, str) else repr(v))
        return [f"checkpoint {k} = {short(meta.get(k))}, this run {short(getattr(self, k))}: {label} changed"
                for k, label in what.items() if meta.get(k) != getattr(self, k)]


@dataclass
class Checkpoint:
    """A loaded checkpoint: metadata, the state's and the watch's arrays and scalars, observers."""

    path: Path
    meta: dict
    arrays: dict
    scalars: dict
    observers: dict = field(default_factory=dict)

    @property
    def step(self) -> int:
        return int(self.scalars["step"])

    def state(self) -> State:
        return State(**{k: v.copy() for k, v in self.arrays.items()}, **{k: self.scalars[k] for k in State.SCALARS})

    def watch(self) -> Watch:
        return Watch(**{k: self.scalars[k] for k in Watch.SCALARS})


def _scalar_value(value):
    return int(value) if isinstance(value, (int, np.integer)) else float(value)


def save_checkpoint(path, state: State, watch: Watch, meta: dict, observers=None) -> None:
    """Write ``state``, ``watch`` and ``meta`` to ``path`` atomically.

    observers : optional {key: {name: array}}, the states of the run's observers.
    """
    payload = {f"array__{k}": getattr(state, k) for k in State.ARRAYS}
    for key, arrays in (observers or {}).items():
        payload.update({f"observer__{key}__{k}": np.asarray(v) for k, v in arrays.items()})
    payload.update({f"scalar__{k}": np.array(_scalar_value(getattr(state, k))) for k in State.SCALARS})
    payload.update({f"scalar__{k}": np.array(_scalar_value(getattr(watch, k))) for k in Watch.SCALARS})
    payload["meta"] = np.array(canonical_json(meta))
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **payload)


def checkpoint_step(path) -> int | None:
    """The step of the checkpoint at ``path`` (its metadata only is read), None if there is none."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return int(json.loads(str(z["meta"]))["step"])
    except (OSError, KeyError, ValueError, EOFError):
        return None


def load_checkpoint(path) -> Checkpoint:
    """Read a checkpoint written by :func:`save_checkpoint` (InputError if unreadable)."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta.get("format") != FORMAT:
                raise InputError([f"checkpoint {str(path)!r}: format = {meta.get('format')!r}, this ldem reads "
                                  f"format {FORMAT}; rerun without --resume"])
            arrays = {k: np.array(z[f"array__{k}"]) for k in State.ARRAYS
                      if k not in State.OPTIONAL_ARRAYS or f"array__{k}" in z.files}
            scalars = {k: z[f"scalar__{k}"].item() for k in (*State.SCALARS, *Watch.SCALARS)}
            observers = {}
            for name in z.files:
                if name.startswith("observer__"):
                    _, key, k = name.split("__", 2)
                    observers.setdefault(key, {})[k] = np.array(z[name])
    except InputError:
        raise
    except Exception as err:   # a truncated or foreign file: zipfile, pickle or format errors
        raise InputError([f"checkpoint {str(path)!r}: unreadable or incomplete ({type(err).__name__}: {err}); "
                          "rerun without --resume"]) from None
    return Checkpoint(path, meta, arrays, scalars, observers)


def observer_keys(observers) -> list[str]:
    """``ClassName.k`` for the k-th observer of each class: how observer states are stored."""
    seen, keys = {}, []
    for o in observers:
        name = type(o).__name__
        keys.append(f"{name}.{seen.get(name, 0)}")
        seen[name] = seen.get(name, 0) + 1
    return keys


# --- the outputs that belong to a checkpoint -------------------------------------------------

def complete_lines(path) -> list[bytes]:
    """The newline-terminated lines of a file, bytes kept as written (a partial last line dropped)."""
    with open(path, "rb") as f:
        data = f.read()
    return [line + b"\n" for line in data.split(b"\n")[:-1]]


def lines_to_keep(out_dir, ckpt: Checkpoint) -> dict:
    """{file name: the lines to keep} of history.csv (the rows of steps < the checkpoint's step)
    and broken_bars.csv (its first n_break_rows rows); InputError when the files do not belong
    to the checkpoint."""
    out = Path(out_dir)
    n_hist, n_brk, step = ckpt.meta["n_history_rows"], ckpt.meta["n_break_rows"], ckpt.step
    keep, problems = {}, []
    for name, n in (("history.csv", n_hist), ("broken_bars.csv", n_brk)):
        path = out / name
        lines = complete_lines(path) if path.exists() else []
        if n == 0 and len(lines) < 1:  # header still in the writer's buffer at the kill: start the file again
            keep[name] = []
            continue
        if len(lines) < 1 + n:
            problems.append(f"{path}: {max(len(lines) - 1, 0)} complete rows, the checkpoint of step {step} "
                            f"expects at least {n}: these files are not the ones the checkpoint was taken with")
            continue
        if name == "history.csv" and not _steps_consistent(lines, n, step):
            problems.append(f"{path}: the rows around row {n} do not end before step {step}: "
                            "the file does not belong to this checkpoint")
            continue
        keep[name] = lines[:1 + n]
    if problems:
        raise InputError(problems + ["rerun without --resume to start again"])
    return keep


def _steps_consistent(lines, n, step) -> bool:
    """Row n-1 (if any) is of a step < ``step`` and row n (if any) of a step >= ``step``."""
    rows = list(csv.reader(io.StringIO(b"".join(lines[:2 + n]).decode())))
    col = rows[0].index("step") if "step" in rows[0] else 0
    ok = n == 0 or int(float(rows[n][col])) < step
    return ok and (len(rows) <= n + 1 or int(float(rows[n + 1][col])) >= step)
