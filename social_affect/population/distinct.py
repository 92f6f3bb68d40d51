"""Distinct values without sorting, for the batched tracked reader (:mod:`.tracked`).

``np.unique`` sorts (O(r log r), the largest cost of a step on a crowd); these find the
distinct values of integer keys in a few O(r) passes: small keys through a presence table,
64-bit hashes through an open-addressing table, rows and column tuples by hashing them and
checking every row against its representative (an exact sort where a hash collides).
"""

from __future__ import annotations

import numpy as np

from ..planning import Scratch


def pack_columns(columns: tuple[np.ndarray, ...], size: int) -> tuple[np.ndarray, ...]:
    """Non-negative integer columns (size,) each as one uint64 column, mixed radix (each
    column's largest value + 1), exact, when their product fits in 63 bits; else all of
    them, as uint64."""
    radix = [int(column.max(initial=0)) + 1 for column in columns]
    if np.prod(np.array(radix, dtype=object)) >= 2**63:
        return tuple(column.astype(np.uint64) for column in columns)
    packed = np.zeros(size, dtype=np.int64)
    for column, base in zip(columns, radix, strict=True):
        packed = packed * base + column
    return (packed.astype(np.uint64),)


def mix(x: np.ndarray) -> np.ndarray:
    """splitmix64's finaliser, elementwise on uint64 (a bijection that scatters the bits)."""
    z = x + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def distinct_rows(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One row per distinct row of ``key`` (r, c) uint64 (many columns: D's rows), and
    each row's distinct one: hashed by one product with fixed mixed weights, then as
    :func:`distinct_columns`."""
    weights = mix(np.arange(key.shape[1], dtype=np.uint64))
    hashed = mix(key @ weights)  # wraps mod 2^64
    first, inverse = distinct_hashes(hashed)
    if not (key[first[inverse]] == key).all():
        _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return first, inverse.ravel()


def distinct_columns(columns: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray]:
    """One position per distinct row of the parallel uint64 ``columns`` (r,) each, and each
    position's distinct one (r,).

    Rows are told apart by a 64-bit hash (the columns mixed in turn), then checked column by
    column against their representative; a collision falls back to the exact, slower sort
    of whole rows. (Columns, not an (r, c) array: numpy's loops then run along r.)
    """
    hashed = np.zeros(columns[0].size, dtype=np.uint64)
    for column in columns:
        hashed = mix(hashed ^ column)
    first, inverse = distinct_hashes(hashed)
    representative = first[inverse]
    if not all((column[representative] == column).all() for column in columns):
        key = np.column_stack(columns)
        _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return first, inverse.ravel()


def distinct_hashes(hashed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One position per distinct value of ``hashed`` (r,) uint64, increasing, and each
    position's distinct one, (r,): an open-addressing table (linear probing, at most half
    full) in a few O(r) passes, no sort. Which of equal values represents them is the
    table's choice; every caller computes the same from any of them."""
    r = hashed.size
    size = 1 << max(4, (2 * r).bit_length())
    table = np.full(size, -1, dtype=np.int64)
    slot = (hashed & np.uint64(size - 1)).astype(np.int64)
    owner = np.empty(r, dtype=np.int64)
    pending = np.arange(r)
    while pending.size:
        at = slot[pending]
        free = table[at] < 0
        table[at[free]] = pending[free]  # of several claims on one slot, one wins
        holder = table[at]
        same = hashed[holder] == hashed[pending]
        owner[pending[same]] = holder[same]
        pending = pending[~same]
        slot[pending] = (slot[pending] + 1) & (size - 1)
    first = np.flatnonzero(owner == np.arange(r))
    position = np.empty(r, dtype=np.int64)
    position[first] = np.arange(first.size)
    return first, position[owner]


def distinct_cells(
    key: np.ndarray, num_keys: int, scratch: Scratch, name: str
) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(key, return_inverse=True)`` for ``key`` (r,) in ``0..num_keys - 1``, by a
    presence table (as :func:`.tom._distinct_keys`), no sort; the table only grows, to the
    next power of two, so a step's varying ``num_keys`` reuses it."""
    size = 1 << max(4, int(num_keys).bit_length())
    present = scratch.get(f"tracked_{name}_present", (size,), bool)[:num_keys]
    present[:] = False
    present[key] = True
    cells = np.flatnonzero(present)
    position = scratch.get(f"tracked_{name}_position", (size,), np.int64)
    position[cells] = np.arange(cells.size)
    return cells, position[key]
