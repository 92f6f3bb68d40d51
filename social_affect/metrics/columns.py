"""Reading a trace table's columns fast: integer codes, flattened lists, content keys.

The layout-aware readers behind :class:`~.index._Index`: counting instead of sorting where
keys are dense, string columns coded by their runs of equal values, Arrow list columns read
from their offsets and child buffers, and a key naming a column's buffers so that tables
sharing a column share what was read from it. Each returns what its plain pandas/numpy
counterpart (named in its docstring) returns.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd


def _compact(key: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``np.unique(key, return_inverse=True, return_counts=True)`` for non-negative keys.

    Counting into a table replaces the sort when the key range is not much larger than the
    number of keys (the usual case: keys are products of small codes).
    """
    top = int(key.max()) + 1 if len(key) else 0
    if top <= 4 * len(key) + 1024:
        counts = np.bincount(key, minlength=top)
        present = np.flatnonzero(counts)
        lookup = np.zeros(top, dtype=np.int64)
        lookup[present] = np.arange(len(present))
        return present, lookup[key], counts[present]
    keys, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    return keys, inverse.astype(np.int64), counts


def _has_duplicates(key: np.ndarray) -> bool:
    """Whether a non-negative key occurs more than once (counting, or sorting when sparse)."""
    top = int(key.max()) + 1 if len(key) else 0
    if top <= 4 * len(key) + 1024:
        return bool(np.bincount(key, minlength=top).max(initial=0) > 1)
    return len(np.unique(key)) < len(key)


def _factorize(values: pd.Series) -> tuple[np.ndarray, Any]:
    """``pd.factorize(values, sort=False)``: codes in order of first appearance, uniques.

    An Arrow string column without missing values whose equal values stand in runs (a run's
    or an agent's rows one after another) is coded by its runs: one comparison of each row
    with the one before, then only the runs' first values are hashed. The codes and uniques
    are those of ``pd.factorize``, which codes any other column.
    """
    array = values.array
    arrow = hasattr(array, "__arrow_array__") and pd.api.types.is_string_dtype(values.dtype)
    if not arrow or len(values) < 2 or values.isna().any():
        return pd.factorize(values, sort=False)
    changed = np.asarray(array[1:] != array[:-1], dtype=bool)
    starts = np.flatnonzero(changed)
    if len(starts) > len(values) // 8:  # short runs: hashing every row is cheaper
        return pd.factorize(values, sort=False)
    starts = np.r_[0, starts + 1]
    head_codes, uniques = pd.factorize(values.iloc[starts], sort=False)
    runs = np.diff(np.r_[starts, len(values)])
    return np.repeat(head_codes.astype(np.int64, copy=False), runs), uniques


def _arrow_lists(
    series: pd.Series, column: str, metric: str, dtype
) -> tuple[np.ndarray, np.ndarray]:
    """An Arrow list column's lengths and elements read from its offsets and child buffers.

    One chunk gives its elements with no copy (read-only); pandas' ``.list`` accessor
    would build a Series with an index entry per element first. ``list`` and
    ``large_list`` chunks both have offsets; others go through that accessor.
    """
    chunks = series.array.__arrow_array__().chunks
    if not all(hasattr(chunk, "offsets") and hasattr(chunk, "flatten") for chunk in chunks):
        lengths = series.list.len().to_numpy(dtype=np.int64, na_value=-1)
        if (lengths < 0).any():
            raise ValueError(f"{metric}: column {column!r} must hold a list in every row")
        return lengths, series.list.flatten().to_numpy(dtype=dtype)
    if any(chunk.null_count for chunk in chunks):
        raise ValueError(f"{metric}: column {column!r} must hold a list in every row")
    lengths = np.concatenate(
        [np.diff(chunk.offsets.to_numpy()) for chunk in chunks] or [np.empty(0, np.int32)]
    ).astype(np.int64)
    parts = []
    for chunk in chunks:
        values = chunk.flatten()  # the elements of this (possibly sliced) chunk only
        if values.null_count and not np.issubdtype(np.dtype(dtype), np.floating):
            raise ValueError(f"{metric}: column {column!r} holds missing list elements")
        parts.append(values.to_numpy(zero_copy_only=False).astype(dtype, copy=False))
    if len(parts) == 1:
        return lengths, parts[0]
    return lengths, np.concatenate(parts or [np.empty(0, dtype=dtype)])


def _content_key(series: pd.Series) -> tuple | None:
    """What identifies a column's content while no one changes it: its buffers' addresses
    and layout (None when they cannot be read)."""
    array = series.array
    arrow = isinstance(series.dtype, pd.ArrowDtype) or (
        getattr(series.dtype, "storage", None) == "pyarrow"  # Arrow-backed strings
    )
    if arrow and hasattr(array, "__arrow_array__"):  # the array's own chunks, not a copy
        chunked = array.__arrow_array__()
        return (
            "arrow",
            str(chunked.type),
            tuple(
                (chunk.offset, len(chunk), tuple(b.address if b else 0 for b in chunk.buffers()))
                for chunk in chunked.chunks
            ),
        )
    if isinstance(series.dtype, np.dtype):
        values = series.to_numpy()
        face = values.__array_interface__
        return ("numpy", face["data"][0], values.shape, values.strides, values.dtype.str)
    return None
