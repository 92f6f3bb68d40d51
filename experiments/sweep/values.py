"""The values a sweep's cells hold, and how they are written: JSON text, trace columns, counts.

Shared by every step of a sweep: 1 and 1.0 as one value (:func:`canonical`), a dotted key
looked up in a resolved experiment (:func:`lookup`), one column kind per swept field
(:func:`column_kind`, :func:`column_value`), JSON that compares as the files do
(:func:`plain_json`) and ``2 cells × 1 condition`` (:func:`count_text`, :func:`shape_text`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


def is_int(value: Any) -> bool:
    """Whether ``value`` is an integer (a Python or numpy one), never a boolean."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def canonical(value: Any) -> str:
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


def lookup(data: Mapping[str, Any], key: str) -> Any:
    """The value at a dotted key of nested tables, or None where any part is missing."""
    value: Any = data
    for part in key.split("."):
        if not isinstance(value, Mapping) or part not in value:
            return None
        value = value[part]
    return value


def column_kind(values: Sequence[Any]) -> str:
    """One Arrow-friendly kind for a swept field's column across the whole sweep."""
    if all(isinstance(v, bool) for v in values):
        return "bool"
    if all(is_int(v) for v in values):
        return "int"
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return "float"
    if all(isinstance(v, str) for v in values):
        return "str"
    return "json"  # lists, tables or mixed kinds: the exact value as JSON text


def column_value(value: Any, kind: str) -> Any:
    """A swept field's value as its column holds it (see :func:`column_kind`)."""
    if kind == "float":
        return float(value)
    if kind == "int":
        return int(value)
    if kind == "json":
        return json.dumps(value, sort_keys=True)
    return value


def plain_json(value: Any) -> Any:
    """A JSON round trip, so two identities compare as their files do."""
    return json.loads(json.dumps(value, default=json_default))


def json_default(value: Any) -> Any:
    """numpy scalars, arrays and tuples as JSON writes them (``json.dumps(default=)``)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray | tuple):
        return list(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def count_text(n: int, word: str) -> str:
    """``1 cell``, ``2 cells``, ``1,000 seeds``."""
    return f"{n:,} {word}{'' if n == 1 else 's'}"


def shape_text(cells: int, conditions: int, seeds: int) -> str:
    """``2 cells × 1 condition × 5 seeds``."""
    counts = ((cells, "cell"), (conditions, "condition"), (seeds, "seed"))
    return " × ".join(count_text(n, word) for n, word in counts)
