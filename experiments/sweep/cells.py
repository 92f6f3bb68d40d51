"""A sweep's cells: the ``[grid]`` product or the ``[[cells]]`` rows, and each cell's id.

A cell's id is a function of its values alone: ``name=value`` for each swept field it sets,
joined by ``_``, each field by the shortest tail of its key no other swept field shares
(``count=2_contagion=0.5``); 1 and 1.0 are one value; a value that is not file-safe as
written gets a hash of the exact values appended.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from experiments.sweep.values import canonical
from experiments.toml_source import bad, flatten, show

_SAFE = re.compile(r"[^A-Za-z0-9._+=-]")
MAX_CELL_ID = 96
MAX_CELLS = 100_000
"""Most cells (``[grid]`` combinations or ``[[cells]]`` rows): every cell × condition is
resolved and written to ``sweep.json`` before any task runs (about 0.25 ms each)."""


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


def grid_rows(grid: Any) -> tuple[tuple[str, ...], list[dict[str, Any]]]:
    """``[grid]`` → swept keys and the rows of its product (swept keys first, then fixed)."""
    if not isinstance(grid, Mapping):
        raise bad("grid", grid, 'a table of dotted keys, e.g. "agents.count" = [2, 4]')
    if not grid:
        raise ValueError(
            'grid is empty: give at least one field to vary, e.g. "agents.count" = [2, 4]'
        )
    flat = flatten(grid, "grid", leaf=_no_table_is_a_value, strict=True)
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
            c = canonical(value)
            if c in canon:
                raise ValueError(f"grid.{key} lists {show(value)} twice")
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


def cell_rows(cells: Any) -> tuple[tuple[str, ...], list[dict[str, Any]]]:
    """``[[cells]]`` → swept keys (every key any row sets, first-seen order) and the rows."""
    allowed = 'an array of tables ([[cells]]), each of dotted keys, e.g. "agents.count" = 2'
    if not isinstance(cells, list):
        raise bad("cells", cells, allowed)
    if not cells:
        raise ValueError("cells is empty: give at least one [[cells]] table")
    if len(cells) > MAX_CELLS:
        raise ValueError(
            f"cells has {len(cells):,} tables: at most {MAX_CELLS:,} are allowed; split the sweep"
        )
    rows = []
    for i, row in enumerate(cells):
        if not isinstance(row, Mapping):
            raise bad(f"cells[{i}]", row, allowed)
        rows.append(flatten(row, f"cells[{i}]", leaf=_below_a_section, strict=True))
    keys = tuple(dict.fromkeys(k for row in rows for k in row))
    if not keys:
        raise ValueError("cells: every [[cells]] table is empty; give the fields each cell sets")
    return keys, rows


def _no_table_is_a_value(prefix: tuple[str, ...], table: Mapping[str, Any]) -> bool:
    """In ``[grid]`` a table is always more keys: a table value is written inside a list."""
    return False


def _below_a_section(prefix: tuple[str, ...], table: Mapping[str, Any]) -> bool:
    """In a ``[[cells]]`` row a table two levels down (agents.prior, world.graph_params) is a
    setting."""
    return len(prefix) >= 2


def make_cells(rows: list[dict[str, Any]], swept: tuple[str, ...]) -> list[Cell]:
    """The rows as cells, each with its id; two rows with one id are refused."""
    short = short_names(swept)
    cells, seen = [], {}
    for i, row in enumerate(rows):
        id_ = cell_id([(short[k], row[k]) for k in swept if k in row])
        if id_ in seen:
            raise ValueError(
                f"cells {seen[id_]} and {i} are the same cell ({id_}); "
                "every cell must differ in at least one swept field"
            )
        seen[id_] = i
        cells.append(Cell(id_, row))
    return cells


def short_names(keys: Sequence[str]) -> dict[str, str]:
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


def cell_id(items: Sequence[tuple[str, Any]]) -> str:
    """``name=value`` joined by ``_``; values in a short, file-safe form.

    A value whose form had to drop characters (or a very long id) gets a hash of the exact
    values appended, so distinct cells never share an id.
    """
    if not items:
        return "base"
    text = "_".join(f"{name}={_slug(value)}" for name, value in items)
    safe = _SAFE.sub("", text)
    if safe != text or len(safe) > MAX_CELL_ID:
        digest = _digest(canonical([v for _, v in items]))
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


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()
