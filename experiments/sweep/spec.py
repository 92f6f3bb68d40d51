"""The sweep file as a frozen value: validated, every cell × condition resolved up front.

:func:`load_sweep` reads a preset or a file (:mod:`experiments.toml_source`),
:func:`sweep_from_dict` checks it (top-level keys, base experiment, conditions, seeds, the
cells of :mod:`experiments.sweep.cells`) and resolves every cell × condition, so an unknown
key, a wrong type or a value the experiment rejects fails at once, naming the cell and the
key. :class:`Sweep` then holds the tasks (:class:`Task`) and the identity ``sweep.json``
records.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from experiments.experiment import Experiment, ResolvedExperiment, load_experiment
from experiments.sweep.cells import Cell, cell_rows, grid_rows, make_cells
from experiments.sweep.values import (
    column_kind,
    column_value,
    is_int,
    lookup,
    plain_json,
    shape_text,
)
from experiments.toml_source import bad, name_and_description, preset_names, read_toml, show

TOP_LEVEL_KEYS: tuple[str, ...] = (
    "name",
    "description",
    "experiment",
    "conditions",
    "seeds",
    "grid",
    "cells",
)
MAX_SEEDS = 1_000_000
"""Most seeds a sweep takes (``seeds``), the same in every cell and condition."""
MAX_SEED = 2**63 - 1
"""Largest seed value: what the traces' int64 ``seed`` column holds."""
MAX_TASKS = 10_000_000
"""Most tasks (cells × conditions × seeds) in one sweep: each is a part file, and the folder
is checked for every one when the sweep starts or resumes."""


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

    @property
    def shape(self) -> str:
        """``2 cells × 1 condition × 5 seeds``."""
        return shape_text(len(self.cells), len(self.conditions), len(self.seeds))

    def columns(self, cell: str, condition: str) -> tuple[tuple[str, Any], ...]:
        """Swept field → the value its trace column holds for one (cell, condition).

        The resolved value (so a field a ``[[cells]]`` row leaves out shows what the run
        used), as the field's :attr:`kinds` type.
        """
        data = self.resolved[(cell, condition)].as_dict()
        return tuple((key, column_value(lookup(data, key), self.kinds[key])) for key in self.fields)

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
        reader (``sweep``, ``description``) but are not compared
        (:data:`experiments.sweep.folder.NOT_COMPARED`).
        """

        def resolved(cell: str, condition: str) -> dict[str, Any]:
            data = self.resolved[(cell, condition)].as_dict()
            data.pop("description", None)
            return data

        return plain_json(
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
    return preset_names("sweep")


def load_sweep(source: str | os.PathLike) -> Sweep:
    """A sweep from a preset name or a TOML file path.

    A string without a path separator or ``.toml`` suffix that names no file is a preset
    (:func:`experiments.toml_source.read_toml`). A relative ``experiment`` path in a file is
    read from the file's folder.

    Raises
    ------
    ValueError
        For an unknown preset, an unreadable file, invalid TOML or a bad sweep (naming the
        key path, the value and what is allowed).
    """
    found = read_toml(source, "sweep")
    try:
        return sweep_from_dict(found.data, found.name, base_dir=found.folder)
    except ValueError as error:
        raise ValueError(f"{found.where}: {error}") from None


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
    name, description = _header(data, name)
    base = experiment if experiment is not None else _base_experiment(data, base_dir)
    conditions = _conditions(data.get("conditions"), base)
    seeds = _seeds(data.get("seeds"))
    fields_, cells = _cells(data)
    _check_size(len(cells), len(conditions), len(seeds))
    resolved = _resolve(base, cells, conditions)
    dicts = [r.as_dict() for r in resolved.values()]
    kinds = {key: column_kind([lookup(d, key) for d in dicts]) for key in fields_}
    return Sweep(name, description, base, conditions, seeds, fields_, tuple(cells), resolved, kinds)


def _header(data: Any, name: str) -> tuple[str, str]:
    """The top-level keys checked; the sweep's name and description."""
    if not isinstance(data, Mapping):
        raise ValueError(f"a sweep must be a table, got {type(data).__name__}")
    unknown = [k for k in data if k not in TOP_LEVEL_KEYS]
    if unknown:
        raise ValueError(
            f"unknown key {unknown[0]!r} in the sweep file; allowed keys: "
            f"{', '.join(TOP_LEVEL_KEYS)}"
        )
    return name_and_description(data, name)


def _cells(data: Mapping[str, Any]) -> tuple[tuple[str, ...], list[Cell]]:
    """The swept fields and the cells, from ``[grid]`` or ``[[cells]]`` (exactly one)."""
    if ("grid" in data) == ("cells" in data):
        raise ValueError(
            "a sweep needs exactly one of [grid] (every combination of the values listed) "
            "or [[cells]] (an explicit table of cells)"
        )
    if "grid" in data:
        fields_, rows = grid_rows(data["grid"])
    else:
        fields_, rows = cell_rows(data["cells"])
    return fields_, make_cells(rows, fields_)


def _check_size(cells: int, conditions: int, seeds: int) -> None:
    tasks = cells * conditions * seeds
    if tasks > MAX_TASKS:
        raise ValueError(
            f"the sweep has {tasks:,} tasks ({shape_text(cells, conditions, seeds)}): at most "
            f"{MAX_TASKS:,} are allowed; split it into several sweeps"
        )


def _resolve(
    base: Experiment, cells: Sequence[Cell], conditions: Sequence[str]
) -> dict[tuple[str, str], ResolvedExperiment]:
    """Every (cell, condition) resolved; an error names the cell and the condition."""
    resolved = {}
    for cell in cells:
        for condition in conditions:
            try:
                resolved[(cell.id, condition)] = base.resolve(condition, cell.overrides)
            except ValueError as error:
                raise ValueError(f"cell {cell.id}, condition {condition}: {error}") from None
    return resolved


def _base_experiment(data: Mapping[str, Any], base_dir: str | os.PathLike | None) -> Experiment:
    if "experiment" not in data:
        raise ValueError(
            "missing 'experiment = <preset name or .toml path>': the base experiment to vary"
        )
    source = data["experiment"]
    if not isinstance(source, str) or not source.strip():
        raise bad("experiment", source, "a preset name or the path of an experiment .toml")
    path = Path(source).expanduser()
    looks_like_file = os.sep in source or "/" in source or source.endswith(".toml")
    if looks_like_file and not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    try:
        return load_experiment(path if looks_like_file else source)
    except ValueError as error:
        raise ValueError(f"experiment = {show(source)}: {error}") from None


def _conditions(value: Any, base: Experiment) -> tuple[str, ...]:
    if value is None:
        return tuple(base.condition_names)
    allowed = f"a non-empty list of conditions of {base.name}: {', '.join(base.condition_names)}"
    if not isinstance(value, list) or not value:
        raise bad("conditions", value, allowed)
    for i, condition in enumerate(value):
        if not isinstance(condition, str) or condition not in base.condition_names:
            raise bad(f"conditions[{i}]", condition, allowed)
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
    if is_int(value):
        if not 1 <= value <= MAX_SEEDS:
            raise bad("seeds", value, allowed)
        return tuple(range(int(value)))
    if isinstance(value, Mapping):
        if set(value) != {"start", "count"}:
            raise bad("seeds", value, allowed)
        start, count = value["start"], value["count"]
        if not (is_int(start) and start >= 0 and is_int(count) and count >= 1):
            raise bad("seeds", value, allowed)
        if count > MAX_SEEDS:
            raise bad("seeds.count", count, f"an integer in 1..{MAX_SEEDS:,}")
        if start + count - 1 > MAX_SEED:
            raise bad("seeds", value, f"seeds in 0..{MAX_SEED}: start + count - 1 <= {MAX_SEED}")
        return tuple(range(int(start), int(start) + int(count)))
    if isinstance(value, list) and value:
        if len(value) > MAX_SEEDS:
            raise ValueError(f"seeds lists {len(value):,} seeds: at most {MAX_SEEDS:,} are allowed")
        for i, seed in enumerate(value):
            if not is_int(seed) or not 0 <= seed <= MAX_SEED:
                raise bad(f"seeds[{i}]", seed, f"an integer in 0..{MAX_SEED}")
        seen: set[int] = set()
        for seed in value:  # linear: a long list must not take quadratic time to check
            if seed in seen:
                raise ValueError(f"seeds lists {seed} twice")
            seen.add(seed)
        return tuple(int(s) for s in value)
    raise bad("seeds", value, allowed)
