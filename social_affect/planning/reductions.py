"""Reductions over a short last axis with numpy's own bits, in fewer, longer passes.

numpy reduces a short last axis (the 13 nodes of the paper's graph, the 5 successors of a
grid node) row by row, paying per row; for many rows, a loop over the columns with one
elementwise call each touches every element once in long contiguous passes. The results
are numpy's bit for bit: a minimum is exact, and numpy sums fewer than 8 terms from left to
right (its pairwise summation starts at 8 terms), as the loop does.
"""

from __future__ import annotations

import numpy as np

_SHORT_AXIS = 32
"""Up to this length a reduction over the last axis runs as a loop over its columns..."""
_MANY_ROWS = 64
"""... when there are at least this many rows (else one call beats one call per column)."""


def last_axis_min(x: np.ndarray) -> np.ndarray:
    """``x.min(axis=-1)``, the same bits (min is exact, NaN propagates), faster on short rows.

    numpy reduces a short last axis row by row; for N <= :data:`_SHORT_AXIS` an elementwise
    ``np.minimum`` over the N columns touches each element once in long contiguous passes.
    """
    if x.shape[-1] > _SHORT_AXIS or x.shape[-1] == 0 or x.size < _MANY_ROWS * x.shape[-1]:
        return x.min(axis=-1)
    out = x[..., 0].copy()
    for j in range(1, x.shape[-1]):
        np.minimum(out, x[..., j], out=out)
    return out


def last_axis_sum(x: np.ndarray) -> np.ndarray:
    """``x.sum(axis=-1)`` for a last axis of at most 7: left to right, as numpy sums fewer
    than 8 terms (its pairwise summation starts at 8), so the same bits; else numpy's."""
    if x.shape[-1] >= 8 or x.shape[-1] == 0 or x.size < _MANY_ROWS * x.shape[-1]:
        return x.sum(axis=-1)
    out = x[..., 0].copy()
    for j in range(1, x.shape[-1]):
        out += x[..., j]
    return out
