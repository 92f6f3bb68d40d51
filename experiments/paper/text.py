"""Numbers and seed lists as the report's prose writes them."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def seeds_text(seeds: Sequence[int]) -> str:
    """``seed 3`` or ``seeds 1, 4, 7`` (sorted)."""
    seeds = sorted(seeds)
    return "seed " + str(seeds[0]) if len(seeds) == 1 else "seeds " + ", ".join(map(str, seeds))


def value_range(values: Sequence[float], digits: int = 3) -> str:
    """``low..high``, or one number when both round alike."""
    low, high = min(values), max(values)
    return (
        f"{low:.{digits}f}"
        if round(low, digits) == round(high, digits)
        else (f"{low:.{digits}f}..{high:.{digits}f}")
    )


def stats(values: Sequence[float], digits: int = 3) -> str:
    """``mean ± sd (min..max, n runs)``; the caller handles an empty list."""
    v = np.asarray(values, dtype=float)
    if v.size == 1:
        return f"{v[0]:.{digits}f} (1 run)"
    return (
        f"{v.mean():.{digits}f} ± {v.std(ddof=1):.{digits}f} "
        f"({v.min():.{digits}f}..{v.max():.{digits}f}, {v.size} runs)"
    )
