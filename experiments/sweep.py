"""Sweeps: a grid of experiments run as independent tasks on a local pool or a Dask cluster.

A sweep file (TOML) names a base experiment, the fields to vary and the seeds::

    name = "contagion_sweep"             # optional; default: the file's stem
    description = "..."                  # optional
    experiment = "empathy"               # a preset name or a .toml path (relative to this file)
    conditions = ["contagion", "tom_contagion"]   # optional; default: all of the base's
    seeds = 5                            # 0..4; or a list [0, 3, 7]; or { start = 100, count = 50 }

    [grid]                               # every combination (itertools.product)
    "agents.count" = [2, 4]              # a list: the values to try (a swept field)
    "agents.contagion" = [0, 0.5, 1]
    "world.steps" = 20                   # a scalar: one value for every cell (not swept)

or, instead of ``[grid]``, an explicit table of cells::

    [[cells]]
    "agents.count" = 2
    "agents.contagion" = 0.5

    [[cells]]
    "agents.count" = 8

Keys are the experiment's dotted keys (``agents.<field>``, ``world.<field>``,
``world.graph_params.<key>``), as in its ``[conditions]``; TOML's nested form
(``[grid.agents]``) reads the same. In ``[grid]`` a list always means values to try, so a
setting whose value is itself a list or a table is written inside a list
(``"world.start" = [[0, 1], [2, 3]]``, ``"agents.prior" = [{ remembered = 6 }]``).
Precedence is base experiment < condition < cell.

Every cell × condition is resolved by the experiment before any task runs, so an unknown key,
a wrong type or a value the experiment rejects fails at once, naming the cell and the key.
Sizes are bounded, checked before anything is built: at most :data:`MAX_SEEDS` seeds (each
in ``0..MAX_SEED``), :data:`MAX_CELLS` cells and :data:`MAX_TASKS` tasks; the experiment
bounds ``agents.count`` and ``world.steps`` (:data:`experiments.experiment.MAX_AGENTS`,
:data:`~experiments.experiment.MAX_STEPS`).

A cell's id is a function of its values alone: ``name=value`` for each swept field it sets,
joined by ``_``, each field by the shortest tail of its key no other swept field shares
(``count=2_contagion=0.5``); 1 and 1.0 are one value; a value that is not file-safe as
written gets a hash of the exact values appended.

Tasks
-----
One task is one (cell, condition, seed). The one worker function, :func:`run_task`, runs the
runner (:func:`experiments.social.run_table`, ``run_one`` as an Arrow table) on one BLAS
thread, sets ``run_id`` to ``<experiment>.<cell>-<condition>-seed<seed>``, adds a ``cell``
column and one column per swept field (holding the resolved value), and writes
``DIR/parts/<cell>-<condition>-seed<seed>.parquet`` atomically. A part holds no timing or
host columns (those go to ``DIR/log.jsonl``), so its bytes are the same whichever executor
ran it. The tasks are mapped by one code path onto a :class:`concurrent.futures.Executor`: a
local :class:`~concurrent.futures.ProcessPoolExecutor`, or ``dask.distributed``'s
``Client.get_executor()`` for ``--scheduler``.

A task that raises is reported with its cell, condition, seed and the worker's traceback;
the others carry on, and the command exits 1 listing the failures. A worker process that
dies is replaced and its task run again (Dask's scheduler does this itself; the local pool
pins the death on its task by rerunning the suspects alone, see :func:`map_tasks`). Ctrl-C
(or SIGTERM) cancels what is pending and stops the workers; every part on disk is whole, and
the same command resumes.

The folder
----------
``DIR/sweep.json`` is the sweep's identity: the resolved sweep (every cell × condition's
resolved experiment and the seeds), not how it is run. A rerun of the same sweep skips the
parts already written; a different sweep into the same folder is refused, naming the first
difference. ``provenance.json`` adds versions, the command line and times, and per cell its
overrides, resolved conditions and world (``cells.<cell>.world.edges``). At the end
``summary.csv`` holds, per (cell, condition) and measure, the mean over the seeds done with
a Student-t 95% interval, and ``summary.md`` the main measures as one table.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import math
import multiprocessing
import os
import re
import signal
import socket
import sys
import time
import tomllib
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from experiments import UsageError
from experiments.experiment import Experiment, ResolvedExperiment, load_experiment

SWEEP_SUFFIX = "_sweep"
TOP_LEVEL_KEYS: tuple[str, ...] = (
    "name",
    "description",
    "experiment",
    "conditions",
    "seeds",
    "grid",
    "cells",
)
PARTS = "parts"
SWEEP_JSON = "sweep.json"
LOG = "log.jsonl"
MAX_ATTEMPTS = 3  # a task whose local worker process dies this often is reported as failed
MAX_IN_FLIGHT = 4096  # tasks submitted and not yet reported, at most
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]*$")
_SAFE = re.compile(r"[^A-Za-z0-9._+=-]")
MAX_CELL_ID = 96
MAX_SEEDS = 1_000_000
"""Most seeds a sweep takes (``seeds``), the same in every cell and condition."""
MAX_SEED = 2**63 - 1
"""Largest seed value: what the traces' int64 ``seed`` column holds."""
MAX_CELLS = 100_000
"""Most cells (``[grid]`` combinations or ``[[cells]]`` rows): every cell × condition is
resolved and written to ``sweep.json`` before any task runs (about 0.25 ms each)."""
MAX_TASKS = 10_000_000
"""Most tasks (cells × conditions × seeds) in one sweep: each is a part file, and the folder
is checked for every one when the sweep starts or resumes."""
NOT_COMPARED = ("sweep", "description")  # sweep.json keys a rerun may change


# --------------------------------------------------------------------------------------------
# The sweep as a frozen value
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Cell:
    """One grid cell: overrides on the base experiment (after its condition).

    Attributes
    ----------
    id : str
        Stable, readable and a function of the cell's values: ``count=2_contagion=0.5``.
    overrides : mapping
        Dotted key → value, the swept fields first (file order), then the fixed ones.
    """

    id: str
    overrides: Mapping[str, Any]


@dataclass(frozen=True)
class Task:
    """One (cell, condition, seed): what a worker needs to write one part.

    Attributes
    ----------
    experiment : ResolvedExperiment
        The cell's condition with the cell's overrides applied.
    cell : str
    condition : str
    seed : int
    columns : tuple of (str, object)
        Swept field → the value its column holds in this part.
    """

    experiment: ResolvedExperiment
    cell: str
    condition: str
    seed: int
    columns: tuple[tuple[str, Any], ...]

    @property
    def name(self) -> str:
        """``<cell>-<condition>-seed<seed>``: the part's file stem."""
        return f"{self.cell}-{self.condition}-seed{self.seed}"

    @property
    def run_id(self) -> str:
        """``<experiment>.<cell>-<condition>-seed<seed>``."""
        return f"{self.experiment.name}.{self.name}"


@dataclass(frozen=True, eq=False)
class Sweep:
    """A validated sweep: the base experiment, its cells, conditions and seeds.

    Attributes
    ----------
    name : str
    description : str
    experiment : Experiment
        The base experiment.
    conditions : tuple of str
    seeds : tuple of int
    fields : tuple of str
        The swept dotted keys (one trace column each), in file order.
    cells : tuple of Cell
    resolved : mapping
        ``(cell id, condition)`` → the resolved experiment, for every pair.
    kinds : mapping
        Swept field → its column's kind across the whole sweep (``int``, ``float``,
        ``bool``, ``str`` or ``json`` for lists, tables and mixed kinds), so every part has
        the same schema.
    """

    name: str
    description: str
    experiment: Experiment
    conditions: tuple[str, ...]
    seeds: tuple[int, ...]
    fields: tuple[str, ...]
    cells: tuple[Cell, ...]
    resolved: Mapping[tuple[str, str], ResolvedExperiment] = field(repr=False)
    kinds: Mapping[str, str] = field(repr=False)

    def __len__(self) -> int:
        return len(self.cells) * len(self.conditions) * len(self.seeds)

    def columns(self, cell: str, condition: str) -> tuple[tuple[str, Any], ...]:
        """Swept field → the value its trace column holds for one (cell, condition).

        The resolved value (so a field a ``[[cells]]`` row leaves out shows what the run
        used), as the field's :attr:`kinds` type.
        """
        data = self.resolved[(cell, condition)].as_dict()
        return tuple(
            (key, _column_value(_lookup(data, key), self.kinds[key])) for key in self.fields
        )

    def tasks(self) -> list[Task]:
        """Every task, cell by cell, condition by condition, seed by seed."""
        out = []
        for cell in self.cells:
            for condition in self.conditions:
                resolved = self.resolved[(cell.id, condition)]
                columns = self.columns(cell.id, condition)
                out.extend(Task(resolved, cell.id, condition, seed, columns) for seed in self.seeds)
        return out

    def identity(self) -> dict[str, Any]:
        """What ``sweep.json`` holds: the resolved sweep, and nothing about how it runs.

        Everything that decides a part's rows: the experiment's name (in ``run_id``), the
        conditions, seeds and swept fields, and every cell's overrides and resolved
        experiment per condition. The sweep's name and the descriptions are kept for the
        reader (``sweep``, ``description``) but are not compared (:data:`NOT_COMPARED`).
        """

        def resolved(cell: str, condition: str) -> dict[str, Any]:
            data = self.resolved[(cell, condition)].as_dict()
            data.pop("description", None)
            return data

        return _plain_json(
            {
                "sweep": self.name,
                "description": self.description,
                "experiment": self.experiment.name,
                "conditions": list(self.conditions),
                "seeds": list(self.seeds),
                "fields": list(self.fields),
                "cells": {
                    cell.id: {
                        "overrides": dict(cell.overrides),
                        "conditions": {c: resolved(cell.id, c) for c in self.conditions},
                    }
                    for cell in self.cells
                },
            }
        )


def sweep_preset_names() -> tuple[str, ...]:
    """Names of the sweep presets shipped with the package (``*_sweep.toml``)."""
    folder = resources.files("experiments.presets")
    return tuple(
        sorted(
            entry.name[: -len(".toml")]
            for entry in folder.iterdir()
            if entry.name.endswith(f"{SWEEP_SUFFIX}.toml")
        )
    )


def load_sweep(source: str | os.PathLike) -> Sweep:
    """A sweep from a preset name or a TOML file path.

    A string without a path separator or ``.toml`` suffix that names no file is a preset.

    Raises
    ------
    ValueError
        For an unknown preset, an unreadable file, invalid TOML or a bad sweep (naming the
        key path, the value and what is allowed).
    """
    text_source = os.fspath(source)
    is_file = os.sep in text_source or text_source.endswith(".toml") or Path(text_source).is_file()
    if not is_file:
        if text_source not in sweep_preset_names():
            raise ValueError(
                f"unknown sweep preset {text_source!r}; presets: "
                f"{', '.join(sweep_preset_names())} (or give the path of a .toml file)"
            )
        entry = resources.files("experiments.presets") / f"{text_source}.toml"
        text, where, base_dir = entry.read_text(encoding="utf-8"), f"preset {text_source}", None
        default_name = text_source
    else:
        path = Path(text_source)
        if not path.is_file():
            raise ValueError(f"no sweep file at {path}")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as error:
            raise ValueError(f"cannot read sweep file {path}: {error}") from None
        where, base_dir, default_name = str(path), path.parent, path.stem
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{where} is not valid TOML: {error}") from None
    try:
        return sweep_from_dict(data, default_name, base_dir=base_dir)
    except ValueError as error:
        raise ValueError(f"{where}: {error}") from None


def sweep_from_dict(
    data: Mapping[str, Any],
    name: str,
    *,
    base_dir: str | os.PathLike | None = None,
    experiment: Experiment | None = None,
) -> Sweep:
    """A sweep from the parsed contents of a file; every cell × condition is resolved.

    Parameters
    ----------
    data : mapping
        The file's tables.
    name : str
        The sweep's name unless ``data`` has one.
    base_dir : path, optional
        Folder a relative ``experiment`` path is read from (the sweep file's).
    experiment : Experiment, optional
        The base experiment, instead of ``data["experiment"]``.

    Raises
    ------
    ValueError
        Naming the key path, the value and what is allowed.
    """
    if not isinstance(data, Mapping):
        raise ValueError(f"a sweep must be a table, got {type(data).__name__}")
    unknown = [k for k in data if k not in TOP_LEVEL_KEYS]
    if unknown:
        raise ValueError(
            f"unknown key {unknown[0]!r} in the sweep file; allowed keys: "
            f"{', '.join(TOP_LEVEL_KEYS)}"
        )
    name = data.get("name", name)
    if not isinstance(name, str) or not _NAME.match(name):
        raise _bad("name", name, "a name of letters, digits, '_' and '-' (starting alnum)")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise _bad("description", description, "a string")
    base = experiment if experiment is not None else _base_experiment(data, base_dir)
    conditions = _conditions(data.get("conditions"), base)
    seeds = _seeds(data.get("seeds"))
    if ("grid" in data) == ("cells" in data):
        raise ValueError(
            "a sweep needs exactly one of [grid] (every combination of the values listed) "
            "or [[cells]] (an explicit table of cells)"
        )
    if "grid" in data:
        fields_, rows = _grid(data["grid"])
    else:
        fields_, rows = _cell_rows(data["cells"])
    cells = _cells(rows, fields_)
    tasks = len(cells) * len(conditions) * len(seeds)
    if tasks > MAX_TASKS:
        raise ValueError(
            f"the sweep has {tasks:,} tasks ({_count(len(cells), 'cell')} × "
            f"{_count(len(conditions), 'condition')} × {_count(len(seeds), 'seed')}): at most "
            f"{MAX_TASKS:,} are allowed; split it into several sweeps"
        )
    resolved = {}
    for cell in cells:
        for condition in conditions:
            try:
                resolved[(cell.id, condition)] = base.resolve(condition, cell.overrides)
            except ValueError as error:
                raise ValueError(f"cell {cell.id}, condition {condition}: {error}") from None
    dicts = [r.as_dict() for r in resolved.values()]
    kinds = {key: _column_kind([_lookup(d, key) for d in dicts]) for key in fields_}
    return Sweep(name, description, base, conditions, seeds, fields_, tuple(cells), resolved, kinds)


def _bad(path: str, value: Any, allowed: str) -> ValueError:
    return ValueError(f"{path} = {_show(value)} is not allowed: expected {allowed}")


def _show(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    return json.dumps(value, default=str) if isinstance(value, list | dict) else repr(value)


def _base_experiment(data: Mapping[str, Any], base_dir: str | os.PathLike | None) -> Experiment:
    if "experiment" not in data:
        raise ValueError(
            "missing 'experiment = <preset name or .toml path>': the base experiment to vary"
        )
    source = data["experiment"]
    if not isinstance(source, str) or not source.strip():
        raise _bad("experiment", source, "a preset name or the path of an experiment .toml")
    path = Path(source).expanduser()
    looks_like_file = os.sep in source or "/" in source or source.endswith(".toml")
    if looks_like_file and not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    try:
        return load_experiment(path if looks_like_file else source)
    except ValueError as error:
        raise ValueError(f"experiment = {_show(source)}: {error}") from None


def _conditions(value: Any, base: Experiment) -> tuple[str, ...]:
    if value is None:
        return tuple(base.condition_names)
    allowed = f"a non-empty list of conditions of {base.name}: {', '.join(base.condition_names)}"
    if not isinstance(value, list) or not value:
        raise _bad("conditions", value, allowed)
    for i, condition in enumerate(value):
        if not isinstance(condition, str) or condition not in base.condition_names:
            raise _bad(f"conditions[{i}]", condition, allowed)
    if len(set(value)) != len(value):
        twice = next(c for c in value if value.count(c) > 1)
        raise ValueError(f"conditions lists {twice!r} twice")
    return tuple(value)


def _seeds(value: Any) -> tuple[int, ...]:
    """The sweep's seeds: at most :data:`MAX_SEEDS` of them, each in ``0..MAX_SEED``.

    Both bounds are checked on the numbers before any range is built, so a huge count fails
    at once instead of filling memory.
    """
    allowed = (
        f"a count N in 1..{MAX_SEEDS:,} (seeds 0..N-1), a non-empty list of at most "
        f"{MAX_SEEDS:,} distinct integers in 0..{MAX_SEED}, or {{ start = S, count = N }}"
    )
    if value is None:
        raise ValueError(f"missing 'seeds': expected {allowed}")
    if _is_int(value):
        if not 1 <= value <= MAX_SEEDS:
            raise _bad("seeds", value, allowed)
        return tuple(range(int(value)))
    if isinstance(value, Mapping):
        if set(value) != {"start", "count"}:
            raise _bad("seeds", value, allowed)
        start, count = value["start"], value["count"]
        if not (_is_int(start) and start >= 0 and _is_int(count) and count >= 1):
            raise _bad("seeds", value, allowed)
        if count > MAX_SEEDS:
            raise _bad("seeds.count", count, f"an integer in 1..{MAX_SEEDS:,}")
        if start + count - 1 > MAX_SEED:
            raise _bad("seeds", value, f"seeds in 0..{MAX_SEED}: start + count - 1 <= {MAX_SEED}")
        return tuple(range(int(start), int(start) + int(count)))
    if isinstance(value, list) and value:
        if len(value) > MAX_SEEDS:
            raise ValueError(f"seeds lists {len(value):,} seeds: at most {MAX_SEEDS:,} are allowed")
        for i, seed in enumerate(value):
            if not _is_int(seed) or not 0 <= seed <= MAX_SEED:
                raise _bad(f"seeds[{i}]", seed, f"an integer in 0..{MAX_SEED}")
        seen: set[int] = set()
        for seed in value:  # linear: a long list must not take quadratic time to check
            if seed in seen:
                raise ValueError(f"seeds lists {seed} twice")
            seen.add(seed)
        return tuple(int(s) for s in value)
    raise _bad("seeds", value, allowed)


def _is_int(value: Any) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def _flatten(table: Mapping[str, Any], where: str, *, leaf: Callable[[tuple], bool]) -> dict:
    """Nested tables → ``{"a.b.c": value}``; a Mapping is descended into unless ``leaf``."""
    flat: dict[str, Any] = {}

    def walk(prefix: tuple[str, ...], value: Any) -> None:
        if isinstance(value, Mapping) and not leaf(prefix):
            if not value:
                raise ValueError(f"{where}.{'.'.join(prefix)} is an empty table")
            for key, inner in value.items():
                walk(prefix + tuple(key.split(".")), inner)
            return
        key = ".".join(prefix)
        if key in flat:
            raise ValueError(f"{where}: {key!r} is given twice")
        flat[key] = value

    for key, value in table.items():
        walk(tuple(key.split(".")), value)
    return flat


def _grid(grid: Any) -> tuple[tuple[str, ...], list[dict[str, Any]]]:
    """``[grid]`` → swept keys and the rows of its product (swept keys first, then fixed)."""
    if not isinstance(grid, Mapping):
        raise _bad("grid", grid, 'a table of dotted keys, e.g. "agents.count" = [2, 4]')
    if not grid:
        raise ValueError(
            'grid is empty: give at least one field to vary, e.g. "agents.count" = [2, 4]'
        )
    flat = _flatten(grid, "grid", leaf=lambda prefix: False)
    swept = {k: v for k, v in flat.items() if isinstance(v, list)}
    fixed = {k: v for k, v in flat.items() if not isinstance(v, list)}
    for key, values in swept.items():
        if not values:
            raise ValueError(
                f"grid.{key} is an empty list: give at least one value to try "
                "(or a scalar for one value in every cell)"
            )
        canon: set[str] = set()
        for value in values:
            c = _canonical(value)
            if c in canon:
                raise ValueError(f"grid.{key} lists {_show(value)} twice")
            canon.add(c)
    if not swept:
        raise ValueError(
            "grid has no list of values to try: a scalar sets one value in every cell; "
            'give at least one list, e.g. "agents.count" = [2, 4]'
        )
    keys = tuple(swept)
    combinations = math.prod(len(v) for v in swept.values())
    if combinations > MAX_CELLS:
        sizes = " × ".join(str(len(v)) for v in swept.values())
        raise ValueError(
            f"grid has {combinations:,} cells ({sizes} values of {', '.join(keys)}): "
            f"at most {MAX_CELLS:,} are allowed; sweep fewer values or split the sweep"
        )
    rows = [
        {**dict(zip(keys, combo, strict=True)), **fixed}
        for combo in itertools.product(*swept.values())
    ]
    return keys, rows


def _cell_rows(cells: Any) -> tuple[tuple[str, ...], list[dict[str, Any]]]:
    """``[[cells]]`` → swept keys (every key any row sets, first-seen order) and the rows."""
    allowed = 'an array of tables ([[cells]]), each of dotted keys, e.g. "agents.count" = 2'
    if not isinstance(cells, list):
        raise _bad("cells", cells, allowed)
    if not cells:
        raise ValueError("cells is empty: give at least one [[cells]] table")
    if len(cells) > MAX_CELLS:
        raise ValueError(
            f"cells has {len(cells):,} tables: at most {MAX_CELLS:,} are allowed; split the sweep"
        )
    rows = []
    for i, row in enumerate(cells):
        if not isinstance(row, Mapping):
            raise _bad(f"cells[{i}]", row, allowed)
        # a table value two levels down (agents.prior, world.graph_params) is a setting
        rows.append(_flatten(row, f"cells[{i}]", leaf=lambda prefix: len(prefix) >= 2))
    keys = tuple(dict.fromkeys(k for row in rows for k in row))
    if not keys:
        raise ValueError("cells: every [[cells]] table is empty; give the fields each cell sets")
    return keys, rows


def _cells(rows: list[dict[str, Any]], swept: tuple[str, ...]) -> list[Cell]:
    short = _short_names(swept)
    cells, seen = [], {}
    for i, row in enumerate(rows):
        cell_id = _cell_id([(short[k], row[k]) for k in swept if k in row])
        if cell_id in seen:
            raise ValueError(
                f"cells {seen[cell_id]} and {i} are the same cell ({cell_id}); "
                "every cell must differ in at least one swept field"
            )
        seen[cell_id] = i
        cells.append(Cell(cell_id, row))
    return cells


def _short_names(keys: Sequence[str]) -> dict[str, str]:
    """Each dotted key by its shortest suffix that no other key shares (``count``)."""
    names = {}
    for key in keys:
        parts = key.split(".")
        for n in range(1, len(parts) + 1):
            suffix = parts[-n:]
            if not any(o != key and o.split(".")[-n:] == suffix for o in keys):
                names[key] = "_".join(suffix)
                break
        else:  # pragma: no cover - keys are distinct, so the whole key is always unique
            names[key] = key.replace(".", "_")
    return names


def _cell_id(items: Sequence[tuple[str, Any]]) -> str:
    """``name=value`` joined by ``_``; values in a short, file-safe form.

    A value whose form had to drop characters (or a very long id) gets a hash of the exact
    values appended, so distinct cells never share an id.
    """
    if not items:
        return "base"
    text = "_".join(f"{name}={_slug(value)}" for name, value in items)
    safe = _SAFE.sub("", text)
    if safe != text or len(safe) > MAX_CELL_ID:
        digest = _digest(_canonical([v for _, v in items]))
        safe = f"{safe[: MAX_CELL_ID - 9]}~{digest[:8]}"
    return safe


def _slug(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        value = float(value)
        return str(int(value)) if value.is_integer() and abs(value) < 1e15 else repr(value)
    if isinstance(value, str):
        return value
    if isinstance(value, list | tuple):
        return "+".join(_slug(v) for v in value)
    if isinstance(value, Mapping):
        return "+".join(f"{k}{_slug(v)}" for k, v in value.items())
    return str(value)


def _canonical(value: Any) -> str:
    """An exact text of a value in which 1 and 1.0 are the same (TOML does not care)."""

    def plain(v: Any) -> Any:
        if isinstance(v, float) and v.is_integer():
            return int(v)
        if isinstance(v, list | tuple):
            return [plain(x) for x in v]
        if isinstance(v, Mapping):
            return {k: plain(x) for k, x in v.items()}
        return v

    return json.dumps(plain(value), sort_keys=True)


def _digest(text: str) -> str:
    import hashlib

    return hashlib.sha256(text.encode()).hexdigest()


def _lookup(data: Mapping[str, Any], key: str) -> Any:
    value: Any = data
    for part in key.split("."):
        if not isinstance(value, Mapping) or part not in value:
            return None
        value = value[part]
    return value


def _column_kind(values: Sequence[Any]) -> str:
    """One Arrow-friendly kind for a swept field's column across the whole sweep."""
    if all(isinstance(v, bool) for v in values):
        return "bool"
    if all(_is_int(v) for v in values):
        return "int"
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return "float"
    if all(isinstance(v, str) for v in values):
        return "str"
    return "json"  # lists, tables or mixed kinds: the exact value as JSON text


def _column_value(value: Any, kind: str) -> Any:
    if kind == "float":
        return float(value)
    if kind == "int":
        return int(value)
    if kind == "json":
        return json.dumps(value, sort_keys=True)
    return value


def _plain_json(value: Any) -> Any:
    """A JSON round trip, so two identities compare as their files do."""
    return json.loads(json.dumps(value, default=_json_default))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray | tuple):
        return list(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def first_difference(old: Any, new: Any, path: str = "") -> str | None:
    """The first key path where two JSON values differ, with both values, or None."""
    if isinstance(old, dict) and isinstance(new, dict):
        for key in [*old, *(k for k in new if k not in old)]:
            where = f"{path}.{key}" if path else str(key)
            if key not in new:
                return f"{where} is gone (was {_short(old[key])})"
            if key not in old:
                return f"{where} is new ({_short(new[key])})"
            found = first_difference(old[key], new[key], where)
            if found:
                return found
        return None
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            found = first_difference(a, b, f"{path}[{i}]")
            if found:
                return found
        return None
    if old == new and type(old) is type(new):
        return None
    return f"{path or 'the sweep'}: {_short(old)} → {_short(new)}"


def _short(value: Any) -> str:
    text = json.dumps(value)
    return text if len(text) <= 80 else text[:77] + "..."


# --------------------------------------------------------------------------------------------
# The one worker function
# --------------------------------------------------------------------------------------------

RunFunction = Callable[[ResolvedExperiment, int], Any]
"""``run(resolved, seed)`` → one run's traces, an Arrow table or a pandas DataFrame."""


def run_task(task: Task, parts_dir: str, run: RunFunction | None = None) -> dict[str, Any]:
    """Run one (cell, condition, seed) and write its part; never raises for a failed run.

    Parameters
    ----------
    task : Task
    parts_dir : str
        The sweep's ``parts`` folder, as an absolute path every worker sees.
    run : callable, optional
        ``run(resolved, seed)`` → the run's traces; default ``experiments.social.run_table``
        (:func:`experiments.social.run_one`'s Arrow form: the same rows, no pandas round
        trip).

    Returns
    -------
    dict
        A small summary: the part, ``status`` (``ok`` or ``failed``), rows written, the
        run's measures (:func:`run_summary`), and where and how long it ran (host, pid,
        start time, seconds). A failure carries the error and the worker's traceback.
    """
    started, clock = time.time(), time.perf_counter()
    head = {
        "part": task.name,
        "cell": task.cell,
        "condition": task.condition,
        "seed": task.seed,
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "started": round(started, 3),
    }
    try:
        from threadpoolctl import threadpool_limits

        folder = Path(parts_dir)
        if not folder.is_dir():
            raise FileNotFoundError(
                f"{folder} is not a folder on host {head['host']}: a sweep's output folder "
                "must be on a filesystem every worker sees at the same path"
            )
        if run is None:
            from experiments.social import run_table as run
        with threadpool_limits(limits=1):  # small products: one BLAS thread per task
            table = part_table(run(task.experiment, task.seed), task)
            summary = run_summary(table, task.experiment.world.steps)
        write_part(table, folder / f"{task.name}.parquet")
    except Exception as error:
        return {
            **head,
            "status": "failed",
            "seconds": round(time.perf_counter() - clock, 6),
            "error": f"{type(error).__name__}: {error}",
            "traceback": traceback.format_exc(),
        }
    return {
        **head,
        "status": "ok",
        "rows": table.num_rows,
        "seconds": round(time.perf_counter() - clock, 6),
        "summary": summary,
    }


def part_table(traces: Any, task: Task) -> Any:
    """A run's traces as the part's Arrow table: sweep ``run_id``, ``cell``, swept fields.

    Column types are the trace schema's and each swept field's kind, never inferred from one
    run's values, so every part of a sweep has the same schema, and the bytes depend on the
    rows alone (no pandas metadata).
    """
    import pyarrow as pa

    from social_affect.traces import CORE_COLUMNS, columns_table

    if not isinstance(traces, pa.Table):  # a DataFrame, as run_one returns
        names = [*CORE_COLUMNS, *(c for c in traces.columns if c not in CORE_COLUMNS)]
        traces = columns_table({c: traces[c].to_numpy() for c in names})
    n = traces.num_rows
    table = traces.set_column(
        traces.schema.get_field_index("run_id"), "run_id", pa.array([task.run_id] * n, pa.string())
    ).replace_schema_metadata(None)
    types = {bool: pa.bool_(), int: pa.int64(), float: pa.float64(), str: pa.string()}
    for name, value in [("cell", task.cell), *task.columns]:
        dtype = types[type(value)]
        table = table.append_column(pa.field(name, dtype), pa.array([value] * n, dtype))
    return table


def write_part(table: Any, path: Path) -> Path:
    """Write a part atomically (temporary file in the same folder, then rename)."""
    import pyarrow.parquet as pq

    from social_affect.traces import atomic_write_bytes

    atomic_write_bytes(path, lambda tmp: pq.write_table(table, tmp))
    return path


SUMMARY_COLUMNS = ("agent", "t", "visible", "label")


def run_summary(table: Any, steps: int) -> dict[str, float]:
    """One run's measures, as the ``run`` command's summary defines them, in numpy.

    The measures of :func:`experiments.social.run_measures` for one run (equal to it, by
    test), without its pandas cost, which would exceed a small run's own: per agent, the
    first step it saw the object (T = ``steps`` if never); ``time_to_find`` and
    ``success_rate`` average over agents, ``group_time_to_find`` is the earliest and
    ``group_success`` whether anyone found it; ``share_<label>`` is the share of the run's
    rows felt as each label and ``last_<label>`` the share of agents whose last row is.
    """
    from social_affect.emotion import LABELS

    def column(name: str) -> np.ndarray:
        return table.column(name).to_numpy(zero_copy_only=False)

    names, agent = np.unique(column("agent"), return_inverse=True)
    t, visible = column("t"), column("visible").astype(bool)
    index = {label: k for k, label in enumerate(LABELS)}
    label = np.fromiter((index[x] for x in column("label")), np.int64, count=len(t))
    first = np.full(len(names), float(steps))
    np.minimum.at(first, agent[visible], t[visible].astype(float))
    found = first < steps
    last_t = np.full(len(names), -1)
    np.maximum.at(last_t, agent, t)
    last = label[t == last_t[agent]]
    shares = np.bincount(label, minlength=len(LABELS)) / len(label)
    lasts = np.bincount(last, minlength=len(LABELS)) / len(names)
    return {
        "time_to_find": float(first.mean()),
        "group_time_to_find": float(first.min()),
        "success_rate": float(found.mean()),
        "group_success": float(found.any()),
        **{f"share_{name}": float(shares[k]) for k, name in enumerate(LABELS)},
        **{f"last_{name}": float(lasts[k]) for k, name in enumerate(LABELS)},
    }


def summary_measures() -> list[str]:
    """The run measures a sweep's summary averages, in table order."""
    from social_affect.emotion import LABELS

    return [
        "time_to_find",
        "group_time_to_find",
        "success_rate",
        "group_success",
        *(f"share_{label}" for label in LABELS),
        *(f"last_{label}" for label in LABELS),
    ]


def part_summary(path: Path, steps: int) -> dict[str, float]:
    """:func:`run_summary` of a part already on disk (a run finished earlier)."""
    import pyarrow.parquet as pq

    return run_summary(pq.read_table(path, columns=list(SUMMARY_COLUMNS)), steps)


# --------------------------------------------------------------------------------------------
# Executors: one code path for a local pool and a Dask cluster
# --------------------------------------------------------------------------------------------


@dataclass
class _Round:
    """One executor and how to stop it at once (Ctrl-C)."""

    executor: Executor
    stop_now: Callable[[], None]
    dispatch: int  # how many submitted tasks can be running or queued in workers at once


RoundFactory = Callable[[int | None], _Round]
"""``make(size)``: a fresh executor; ``size = 1`` asks for a single worker (local pool only)."""


def _ignore_sigint() -> None:
    # Ctrl-C reaches the whole process group; only the parent decides what stops.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def local_pool(workers: int) -> RoundFactory:
    """Rounds on a fresh local process pool of ``workers`` processes.

    Workers start from a fork server that has already imported the sweep and the runner, so
    a new pool is ready in milliseconds; each ignores SIGINT (the parent stops them).
    """
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    if context.get_start_method() == "forkserver":
        context.set_forkserver_preload(
            ["experiments.sweep", "experiments.social", "social_affect.traces", "threadpoolctl"]
        )

    def make(size: int | None = None) -> _Round:
        size = size or workers
        pool = ProcessPoolExecutor(size, mp_context=context, initializer=_ignore_sigint)

        def stop_now() -> None:
            for process in list(getattr(pool, "_processes", {}).values()):
                with contextlib.suppress(Exception):
                    process.kill()
            pool.shutdown(wait=False, cancel_futures=True)

        # a pool hands each worker one task plus one queued call (EXTRA_QUEUED_CALLS)
        return _Round(pool, stop_now, size + 1)

    return make


def dask_executor(client: Any) -> RoundFactory:
    """Rounds on a ``dask.distributed`` client's concurrent.futures executor.

    The scheduler itself reruns the tasks of a worker that dies (up to its
    ``distributed.scheduler.allowed-failures``), so a Dask round never breaks.
    """

    def make(size: int | None = None) -> _Round:
        executor = client.get_executor(pure=False)
        return _Round(executor, lambda: executor.shutdown(wait=False), sys.maxsize)

    return make


def map_tasks(
    make_round: RoundFactory,
    tasks: Sequence[Task],
    parts_dir: str,
    on_result: Callable[[Task, dict[str, Any]], None],
    run: RunFunction | None = None,
) -> None:
    """Run every task through :func:`run_task` on the executor, reporting each result.

    A local worker process that dies (killed, out of memory, a crash in native code) breaks
    its pool, and every task not finished then comes back unfinished. The few that can have
    been in a worker at that moment (the pool hands out tasks in submission order) are run
    again one at a time, each alone in a one-worker pool, so a death is pinned on its own
    task: one that kills its worker ``MAX_ATTEMPTS`` times alone is reported as failed. The
    others go back to a fresh pool. On KeyboardInterrupt every pending task is cancelled and
    the workers are stopped at once before it propagates.
    """
    attempts = {task.name: 0 for task in tasks}
    queue = list(tasks)
    while queue:
        current = make_round(None)
        broken = _run_round(current, queue, parts_dir, on_result, run)
        suspects, queue = broken[: current.dispatch], broken[current.dispatch :]
        for task in suspects:
            while _run_round(make_round(1), [task], parts_dir, on_result, run):
                attempts[task.name] += 1
                if attempts[task.name] >= MAX_ATTEMPTS:
                    died = f"its worker process died each of the {MAX_ATTEMPTS} times it ran"
                    on_result(task, _failure(task, died, attempts))
                    break


def _run_round(
    current: _Round,
    tasks: Sequence[Task],
    parts_dir: str,
    on_result: Callable[[Task, dict[str, Any]], None],
    run: RunFunction | None,
) -> list[Task]:
    """Run ``tasks`` on one executor; report results; return those a broken pool lost.

    At most :data:`MAX_IN_FLIGHT` tasks are submitted at a time, topped up as results come
    back, so a sweep of a million runs neither floods the scheduler nor waits for every
    submission before the first result. The lost tasks come back in submission order.
    """
    import queue

    finished: queue.SimpleQueue[Future] = queue.SimpleQueue()
    futures: dict[Future, Task] = {}
    lost: list[Task] = []
    upcoming = iter(tasks)
    broken = False

    def top_up() -> None:
        nonlocal broken
        while not broken and len(futures) < MAX_IN_FLIGHT:
            task = next(upcoming, None)
            if task is None:
                return
            try:
                future = current.executor.submit(run_task, task, parts_dir, run)
            except BrokenProcessPool:  # broke while submitting: the rest were never sent
                broken = True
                lost.append(task)
                return
            futures[future] = task
            future.add_done_callback(finished.put)  # called in the executor's thread

    try:
        top_up()
        while futures:
            try:
                future = finished.get(timeout=0.5)  # a timeout keeps Ctrl-C prompt
            except queue.Empty:
                continue
            task = futures.pop(future)
            try:
                result = future.result()
            except BrokenProcessPool:
                broken = True
                lost.append(task)
                continue
            except Exception as error:  # the executor's own failure (e.g. Dask's KilledWorker)
                result = _failure(task, f"{type(error).__name__}: {error}", {})
                result["traceback"] = "".join(traceback.format_exception(error))
            on_result(task, result)
            top_up()
    except BaseException:
        for future in futures:
            future.cancel()
        current.stop_now()
        raise
    lost.extend(upcoming)  # never submitted: the pool broke first
    current.executor.shutdown(wait=True)
    order = {task.name: k for k, task in enumerate(tasks)}
    return sorted(lost, key=lambda task: order[task.name])


def _failure(task: Task, error: str, attempts: Mapping[str, int]) -> dict[str, Any]:
    return {
        "part": task.name,
        "cell": task.cell,
        "condition": task.condition,
        "seed": task.seed,
        "status": "failed",
        "error": error,
        "attempts": attempts.get(task.name, 0),
        "traceback": "",
    }


@contextlib.contextmanager
def connect(address: str, *, workers: int | None = None) -> Iterator[Any]:
    """A ``dask.distributed`` client of the scheduler at ``address`` (or in a scheduler file).

    ``address`` is ``tcp://HOST:PORT``, or the path of the JSON file that
    ``dask scheduler --scheduler-file PATH`` writes (the usual way on a batch cluster).

    It waits for ``workers`` workers (default 1) to join before yielding. How long it tries
    to reach the scheduler is Dask's ``distributed.comm.timeouts.connect`` (30 s unless
    configured, e.g. ``DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=5s``).

    Raises
    ------
    experiments.UsageError
        When dask.distributed is missing or the scheduler cannot be reached.
    """
    try:
        from distributed import Client
    except ImportError:
        raise UsageError("--scheduler needs dask.distributed: pip install -e '.[dist]'") from None
    # a scheduler file (dask scheduler --scheduler-file) is how batch jobs find the scheduler
    scheduler_file = Path(address).expanduser()
    by_file = address.endswith(".json") or scheduler_file.is_file()
    if by_file and not scheduler_file.is_file():
        raise UsageError(f"--scheduler: no scheduler file at {address}")
    join = f"--scheduler-file {address}" if by_file else address
    try:
        if by_file:
            client = Client(scheduler_file=str(scheduler_file), set_as_default=False)
        else:
            client = Client(address, set_as_default=False)
    except (OSError, TimeoutError, ValueError, KeyError) as error:
        raise UsageError(
            f"--scheduler: cannot reach a Dask scheduler at {address!r}: {error}"
        ) from None
    try:
        need = workers if workers is not None else 1
        if len(client.scheduler_info(n_workers=-1)["workers"]) < need:
            print(
                f"waiting for {need} Dask worker(s) at {address} "
                f"(start them with: dask worker {join} --nthreads 1)",
                flush=True,
            )
            client.wait_for_workers(need)
        yield client
    finally:
        client.close()


# --------------------------------------------------------------------------------------------
# Running a sweep into its folder
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepResult:
    """What a finished (or partly failed) sweep left in its folder.

    Attributes
    ----------
    out : Path
    total, skipped, ran : int
        Tasks in the sweep; parts found from earlier runs; tasks run now (ok or failed).
    failures : tuple of dict
        One per failed task: part, cell, condition, seed, error, traceback.
    summary : pandas.DataFrame
        One row per (cell, condition) over the seeds whose part exists.
    seconds : float
    """

    out: Path
    total: int
    skipped: int
    ran: int
    failures: tuple[dict[str, Any], ...]
    summary: Any
    seconds: float


def part_path(out: Path, task: Task) -> Path:
    """``out/parts/<cell>-<condition>-seed<seed>.parquet``."""
    return out / PARTS / f"{task.name}.parquet"


def prepare_folder(
    sweep: Sweep, out: str | os.PathLike, *, create: bool = True, force: bool = False
) -> Path:
    """Check ``out`` and make it this sweep's folder (``sweep.json``, ``parts/``).

    A folder holding this sweep already is resumed; one holding another sweep is refused,
    and so is one holding anything but an earlier sweep's outputs unless ``force``
    (``--force``: the sweep's files are added beside the others, which are kept). With
    ``create=False`` only the checks run.

    Raises
    ------
    experiments.UsageError
        Naming the folder and what is wrong, before any task runs.
    """
    from experiments.outputs import check_output_dir
    from social_affect.traces import write_json

    folder = check_output_dir(out, force=force, command="sweep")
    identity = sweep.identity()
    marker = folder / SWEEP_JSON
    if marker.is_file():
        try:
            earlier = json.loads(marker.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            raise UsageError(f"--out: cannot read {marker}: {error}") from None
        difference = first_difference(
            {k: v for k, v in earlier.items() if k not in NOT_COMPARED},
            {k: v for k, v in identity.items() if k not in NOT_COMPARED},
        )
        if difference:
            raise UsageError(
                f"--out: {out} holds a different sweep ({earlier.get('sweep')!r}): "
                f"{difference}. A changed sweep needs a new folder: give another --out "
                "(or delete this one to start over)"
            )
    elif (folder / PARTS).is_dir() and any((folder / PARTS).iterdir()):
        raise UsageError(
            f"--out: {out} holds parts but no {SWEEP_JSON}, so they cannot be matched to "
            "this sweep; give another --out"
        )
    if create:
        (folder / PARTS).mkdir(parents=True, exist_ok=True)
        if not marker.is_file():
            write_json(identity, marker)
    return folder


@contextlib.contextmanager
def _exclusive(folder: Path) -> Iterator[None]:
    """Hold a lock on the folder's ``sweep.json`` so two sweeps never write one folder."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    with open(folder / SWEEP_JSON, "rb") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise UsageError(
                f"--out: another sweep is running into {folder}; wait for it or stop it"
            ) from None
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _remove_stale_temporaries(parts: Path) -> int:
    """Temporary files of writes cut short (a worker killed mid-write); never a part."""
    stale = list(parts.glob(".*.tmp"))
    for path in stale:
        path.unlink(missing_ok=True)
    return len(stale)


class _Log:
    """``log.jsonl``: one JSON object per line, appended and flushed line by line."""

    def __init__(self, path: Path) -> None:
        self._handle = open(path, "a", encoding="utf-8")  # closed in close()

    def write(self, event: str, **fields_: Any) -> None:
        record = {"event": event, "time": round(time.time(), 3), **fields_}
        self._handle.write(json.dumps(record, default=_json_default) + "\n")
        self._handle.flush()

    def close(self) -> None:
        self._handle.close()


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """A batch system's SIGTERM stops a sweep as cleanly as Ctrl-C."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run_sweep(
    sweep: Sweep,
    out: str | os.PathLike,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    run: RunFunction | None = None,
    echo: Callable[[str], None] = print,
    force: bool = False,
) -> SweepResult:
    """Run every task of ``sweep`` not yet done into ``out``; write the summary at the end.

    Parameters
    ----------
    sweep : Sweep
    out : path
        The sweep's folder (created; resumed when it holds this sweep).
    scheduler : str, optional
        A ``dask.distributed`` scheduler address; default: a local process pool.
    workers : int, optional
        Local pool size (default: the CPUs this process may use); with ``scheduler``, how
        many Dask workers to wait for before starting (default 1).
    progress : bool, optional
        A tqdm bar (default: when stderr is a terminal).
    run : callable, optional
        ``run(resolved, seed)`` → the run's traces (default
        ``experiments.social.run_table``, :func:`~experiments.social.run_one` as Arrow).
    echo : callable
        Where progress lines go.
    force : bool
        Write into a non-empty folder no earlier sweep made (``--force``); its other files
        are kept.

    Raises
    ------
    experiments.UsageError
        For a bad folder or scheduler, before any task runs.
    KeyboardInterrupt
        After stopping every worker: finished parts are kept, none is half-written.
    """
    from tqdm.auto import tqdm

    clock = time.perf_counter()
    if workers is not None and (not _is_int(workers) or workers < 1):
        raise UsageError(f"--workers must be an integer >= 1, got {workers!r}")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise UsageError(f"--scheduler must be an address like tcp://HOST:8786, got {scheduler!r}")
    prepare_folder(sweep, out, create=False, force=force)  # a bad folder fails before connecting
    tasks = sweep.tasks()
    with contextlib.ExitStack() as stack:
        if scheduler is not None:
            client = stack.enter_context(connect(scheduler, workers=workers))
        folder = prepare_folder(sweep, out, force=force)
        stack.enter_context(_exclusive(folder))
        parts = folder / PARTS
        _remove_stale_temporaries(parts)
        done = [t for t in tasks if part_path(folder, t).is_file()]
        todo = [t for t in tasks if not part_path(folder, t).is_file()]
        if scheduler is not None:
            make_round = dask_executor(client)
            where = f"the Dask cluster at {scheduler}"
            backend = {"executor": "dask", "scheduler": scheduler, "workers": _dask_workers(client)}
        else:
            size = workers or _cpu_count()
            make_round = local_pool(size)
            where = f"a local pool of {size} worker{'s' if size != 1 else ''}"
            backend = {"executor": "pool", "workers": size}
        _write_provenance(folder, sweep, backend, status="running")
        log = _Log(folder / LOG)
        stack.callback(log.close)
        log.write("start", **backend, tasks=len(tasks), done_earlier=len(done), to_run=len(todo))
        shape = " × ".join(
            _count(len(things), word)
            for things, word in ((sweep.cells, "cell"), (sweep.conditions, "condition"))
        )
        shape += f" × {_count(len(sweep.seeds), 'seed')} = {_count(len(tasks), 'run')}"
        echo(
            f"sweep {sweep.name}: {shape}; {len(done)} done earlier, {len(todo)} to run on "
            f"{where} → {folder}"
        )
        results: dict[str, dict[str, Any]] = {}
        failures: list[dict[str, Any]] = []
        bar = stack.enter_context(
            tqdm(
                total=len(tasks),
                initial=len(done),
                unit="run",
                desc=sweep.name,
                disable=None if progress is None else not progress,
            )
        )

        def on_result(task: Task, result: dict[str, Any]) -> None:
            if result["status"] == "ok" and not part_path(folder, task).is_file():
                result = {
                    **result,
                    "status": "failed",
                    "error": (
                        f"the part was written on host {result.get('host')} but is not in "
                        f"{parts}: the output folder must be on a filesystem every worker "
                        "shares, at the same path"
                    ),
                    "traceback": "",
                }
            log.write("task", **{k: v for k, v in result.items() if k != "summary"})
            if result["status"] == "ok":
                results[task.name] = result
            else:
                failures.append(result)
                bar.set_postfix(failed=len(failures))
                echo_failure(result, echo=tqdm.write if bar.disable is False else echo)
            bar.update(1)

        try:
            with _sigterm_as_interrupt():
                map_tasks(make_round, todo, str(parts), on_result, run=run)
        except KeyboardInterrupt:
            _remove_stale_temporaries(parts)
            finished = sum(part_path(folder, t).is_file() for t in tasks)
            log.write("end", status="interrupted", parts=finished, tasks=len(tasks))
            bar.close()
            echo(
                f"stopped: {finished} of {len(tasks)} parts are in {parts}; "
                "run the same command again to finish the rest"
            )
            raise
        _remove_stale_temporaries(parts)
        bar.close()
        summary = summarise(sweep, folder, results)
        write_summary(summary, folder, sweep, failures)
        status = "failures" if failures else "complete"
        _write_provenance(folder, sweep, backend, status=status)
        seconds = time.perf_counter() - clock
        log.write("end", status=status, failures=len(failures), seconds=round(seconds, 3))
    return SweepResult(folder, len(tasks), len(done), len(todo), tuple(failures), summary, seconds)


def echo_failure(result: Mapping[str, Any], echo: Callable[[str], None] = print) -> None:
    """One failed task: its cell, condition, seed, the error and the worker's traceback."""
    echo(
        f"FAILED cell {result['cell']}, condition {result['condition']}, seed {result['seed']}"
        f": {result['error']}"
    )
    if result.get("traceback"):
        echo(result["traceback"].rstrip())


def _count(n: int, word: str) -> str:
    return f"{n:,} {word}{'' if n == 1 else 's'}"


def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _dask_workers(client: Any) -> int:
    return len(client.scheduler_info(n_workers=-1)["workers"])


def world_block(resolved: ResolvedExperiment) -> dict[str, Any]:
    """The graph as the ``run`` command writes it (name, edges), plus ``num_nodes``."""
    from experiments.social import world_block as run_world_block

    return {**run_world_block(resolved), "num_nodes": resolved.num_nodes}


def provenance(sweep: Sweep, backend: Mapping[str, Any], status: str) -> dict[str, Any]:
    """``provenance.json``: versions, command line, how it ran, and every cell's setup."""
    from experiments.outputs import provenance_header

    cells = {}
    for cell in sweep.cells:
        first = sweep.resolved[(cell.id, sweep.conditions[0])]
        cells[cell.id] = {
            "overrides": dict(cell.overrides),
            "conditions": {c: sweep.resolved[(cell.id, c)].as_dict() for c in sweep.conditions},
            "values": {c: dict(sweep.columns(cell.id, c)) for c in sweep.conditions},
            "world": world_block(first),
        }
    cells = _plain_json(cells)
    return {
        **provenance_header("sweep"),
        "status": status,
        "run_with": dict(backend),
        "sweep": sweep.name,
        "description": sweep.description,
        "experiment": sweep.experiment.name,
        "seeds": list(sweep.seeds),
        "conditions": list(sweep.conditions),
        "fields": list(sweep.fields),
        "seed_scheme": "SeedSequence(seed).spawn: world first, then agent_0, agent_1, ...",
        "cells": cells,
    }


def _write_provenance(folder: Path, sweep: Sweep, backend: Mapping[str, Any], status: str) -> None:
    from social_affect.traces import write_json

    write_json(provenance(sweep, backend, status), folder / "provenance.json")


# --------------------------------------------------------------------------------------------
# The per-cell summary
# --------------------------------------------------------------------------------------------

SUMMARY_TABLE_COLUMNS = ("measure", "n", "mean", "sd", "ci_low", "ci_high")


def summarise(
    sweep: Sweep, folder: Path, results: Mapping[str, Mapping[str, Any]] | None = None
) -> Any:
    """One row per (cell, condition, measure) over the seeds whose part exists.

    Each run's measures (:func:`run_summary`) come from its task's result, or, for a part an
    earlier run wrote, from the part itself. Columns: ``cell``, ``condition``, the swept
    fields, ``measure``, ``n`` (seeds), ``mean``, ``sd``, ``ci_low``, ``ci_high`` (a
    Student-t 95% interval over seeds).
    """
    import pandas as pd

    from social_affect.metrics import summarise as mean_with_interval

    results = results or {}
    rows = []
    for task in sweep.tasks():
        if task.name in results:
            numbers = results[task.name]["summary"]
        elif part_path(folder, task).is_file():
            numbers = part_summary(part_path(folder, task), task.experiment.world.steps)
        else:
            continue
        rows.append({"cell": task.cell, "condition": task.condition, **numbers})
    if not rows:
        return pd.DataFrame(columns=["cell", "condition", *sweep.fields, *SUMMARY_TABLE_COLUMNS])
    measures = summary_measures()
    table = mean_with_interval(pd.DataFrame(rows), measures, by=("cell", "condition"))
    values = pd.DataFrame(
        [
            {"cell": cell.id, "condition": c, **dict(sweep.columns(cell.id, c))}
            for cell in sweep.cells
            for c in sweep.conditions
        ]
    )
    table = table.merge(values, on=["cell", "condition"], how="left")
    rank = {
        "cell": {c.id: i for i, c in enumerate(sweep.cells)},
        "condition": {c: i for i, c in enumerate(sweep.conditions)},
        "measure": {m: i for i, m in enumerate(measures)},
    }
    table = table.sort_values(
        ["cell", "condition", "measure"], key=lambda column: column.map(rank[column.name])
    ).reset_index(drop=True)
    return table[["cell", "condition", *sweep.fields, *SUMMARY_TABLE_COLUMNS]]


def summary_markdown(summary: Any, sweep: Sweep, failures: Sequence[Mapping[str, Any]] = ()) -> str:
    """``summary.md``: the per-cell table, one row per (cell, condition)."""
    lines = [f"# Sweep {sweep.name}", ""]
    if sweep.description:
        lines += [sweep.description, ""]
    lines += [
        f"Base experiment `{sweep.experiment.name}`; {_count(len(sweep.cells), 'cell')} × "
        f"{_count(len(sweep.conditions), 'condition')} × {_count(len(sweep.seeds), 'seed')} "
        f"({_seed_text(sweep.seeds)}, the same in every cell and condition); swept: "
        + ", ".join(f"`{f}`" for f in sweep.fields)
        + ".",
        "",
        "Each value is the mean over seeds [Student-t 95% interval]. Times are the step t of "
        "the first sighting, with unfound agents (or groups) censored at T; *agent* averages "
        "over agents, *group* is the first find by anyone. `summary.csv` holds every "
        "measure, including the share of time in each label and of last labels.",
        "",
        _markdown_table(summary_rows(summary)),
        "",
    ]
    if failures:
        lines += [f"## {_count(len(failures), 'failed run')}", ""]
        lines += [
            f"- cell `{f['cell']}`, condition `{f['condition']}`, seed {f['seed']}: {f['error']}"
            for f in failures
        ]
        lines.append("")
    return "\n".join(lines)


SHOWN_MEASURES: tuple[tuple[str, str, bool], ...] = (
    ("time_to_find", "time to find (agent)", False),
    ("group_time_to_find", "time to find (group)", False),
    ("success_rate", "success (agent)", True),
    ("group_success", "success (group)", True),
)


def summary_rows(summary: Any) -> list[dict[str, str]]:
    """The summary's main measures as text, one dict per (cell, condition)."""
    from social_affect.emotion import LABELS

    out: list[dict[str, str]] = []
    if summary is None or not len(summary):
        return out
    for (cell, condition), group in summary.groupby(["cell", "condition"], sort=False):
        by = group.set_index("measure")
        row = {"cell": cell, "condition": condition, "seeds": str(int(by["n"].max()))}
        for measure, title, percent in SHOWN_MEASURES:
            row[title] = _interval_text(by.loc[measure], percent)
        shares = {name: float(by.loc[f"share_{name}", "mean"]) for name in LABELS}
        top = max(shares, key=shares.get)
        row["most felt label"] = f"{top} ({shares[top]:.0%})"
        out.append(row)
    return out


def _interval_text(row: Any, percent: bool = False) -> str:
    scale, unit = (100.0, "%") if percent else (1.0, "")
    mean, low, high = (float(row[k]) * scale for k in ("mean", "ci_low", "ci_high"))
    if math.isnan(low):
        return f"{mean:.1f}{unit}"
    return f"{mean:.1f}{unit} [{low:.1f}, {high:.1f}]"


def _markdown_table(rows: Sequence[Mapping[str, str]]) -> str:
    if not rows:
        return "(no finished runs)"
    header = list(rows[0])
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(r[h]) for h in header) + " |" for r in rows]
    return "\n".join(lines)


def _seed_text(seeds: Sequence[int]) -> str:
    if list(seeds) == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"seeds {seeds[0]}..{seeds[-1]}"
    return "seeds " + ", ".join(str(s) for s in seeds)


def write_summary(
    summary: Any, folder: Path, sweep: Sweep, failures: Sequence[Mapping[str, Any]] = ()
) -> None:
    """``summary.csv`` (tidy: one row per cell, condition and measure) and ``summary.md``."""
    from social_affect.traces import write_text

    write_text(summary.to_csv(index=False, float_format="%.10g"), folder / "summary.csv")
    write_text(summary_markdown(summary, sweep, failures), folder / "summary.md")


# --------------------------------------------------------------------------------------------
# The command
# --------------------------------------------------------------------------------------------


def command(args: Any) -> int:
    """``social-affect sweep SWEEP_FILE_OR_PRESET [--scheduler ADDRESS] [--workers N] [--out DIR]
    [--force]``.

    Returns 0 when every run succeeded, 1 when some failed (listed at the end).
    """
    try:
        sweep = load_sweep(args.sweep)
    except ValueError as error:
        raise UsageError(str(error)) from None
    out = args.out if args.out is not None else os.path.join("outputs", sweep.name)
    result = run_sweep(
        sweep, out, scheduler=args.scheduler, workers=args.workers, force=bool(args.force)
    )
    print(_markdown_table(summary_rows(result.summary)))
    ran = f"{result.ran} run now, {result.skipped} done earlier"
    print(f"{_count(result.total, 'run')} ({ran}) in {result.seconds:.1f} s; wrote {result.out}")
    if result.failures:
        print(f"{len(result.failures)} of {result.total} runs FAILED:", file=sys.stderr)
        for failure in result.failures:
            print(
                f"  cell {failure['cell']}, condition {failure['condition']}, "
                f"seed {failure['seed']}: {failure['error']}",
                file=sys.stderr,
            )
        print(
            f"their tracebacks are in {result.out / LOG}; rerun the same command to retry them",
            file=sys.stderr,
        )
        return 1
    return 0


__all__ = [
    "Cell",
    "Sweep",
    "SweepResult",
    "Task",
    "command",
    "load_sweep",
    "map_tasks",
    "run_sweep",
    "run_task",
    "summarise",
    "sweep_from_dict",
    "sweep_preset_names",
]
