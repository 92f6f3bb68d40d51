"""Intervals over seeds: the Student-t distribution and :func:`summarise`.

The one implementation of a mean's Student-t interval in the project; the figures'
bands and error bars use :func:`t_half_width` too.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

import numpy as np
import pandas as pd

from ..emotion import LABELS
from .index import _undefined


@lru_cache(maxsize=256)
def _t_quantile_scalar(p: float, dof: float) -> float:
    if p == 0.5:
        return 0.0
    if p < 0.5:
        return -_t_quantile_scalar(1.0 - p, dof)
    low, high = 0.0, 1.0
    while student_t_cdf(high, dof) < p:
        low, high = high, 2.0 * high
    for _ in range(200):  # bisection: the CDF is monotone, so this cannot fail to converge
        mid = 0.5 * (low + high)
        if student_t_cdf(mid, dof) < p:
            low = mid
        else:
            high = mid
        if high - low <= 1e-14 * high:
            break
    return 0.5 * (low + high)


def _incomplete_beta(x: float, a: float, b: float) -> float:
    """Regularised incomplete beta ``I_x(a, b)`` by its continued fraction (DLMF 8.17.22)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    if x > (a + 1.0) / (a + b + 2.0):  # the fraction converges fast below this point
        return 1.0 - _incomplete_beta(1.0 - x, b, a)
    log_front = (
        a * math.log(x)
        + b * math.log1p(-x)
        - (math.lgamma(a) + math.lgamma(b) - math.lgamma(a + b))
    )
    tiny = 1e-300
    f, c, d = 1.0, 1.0, 0.0  # modified Lentz on 1 + d1/(1 + d2/(1 + ...))
    for j in range(1, 1000):
        m = j // 2
        if j % 2:
            coef = -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1))
        else:
            coef = m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m))
        d = 1.0 + coef * d
        d = tiny if abs(d) < tiny else d
        c = 1.0 + coef / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        f *= c * d
        if abs(c * d - 1.0) < 1e-15:
            break
    return math.exp(log_front) / (a * f)


def student_t_cdf(t: float, dof: float) -> float:
    """Student-t distribution function, ``1 − ½ I_{ν/(ν+t²)}(ν/2, ½)`` for ``t ≥ 0``."""
    if not dof > 0:
        raise ValueError(f"Student-t degrees of freedom must be positive, got {dof}")
    tail = 0.5 * _incomplete_beta(dof / (dof + t * t), dof / 2.0, 0.5)
    return 1.0 - tail if t >= 0 else tail


def student_t_quantile(p: float | np.ndarray, dof: float | np.ndarray) -> np.ndarray:
    """Student-t quantile ``F⁻¹(p; ν)`` (NaN where ``ν < 1``), by bisection of the CDF.

    Exact to about 1e-13 relative; ``ν = 1`` gives ``tan(π(p − ½))``.
    """
    p_arr, dof_arr = np.broadcast_arrays(np.asarray(p, float), np.asarray(dof, float))
    if ((p_arr <= 0) | (p_arr >= 1)).any():
        raise ValueError(f"quantile probabilities must lie in (0, 1), got {p!r}")
    out = np.full(p_arr.shape, np.nan)
    for key in set(zip(p_arr.ravel().tolist(), dof_arr.ravel().tolist(), strict=True)):
        if key[1] >= 1:  # one value per distinct (p, dof): a handful
            out[(p_arr == key[0]) & (dof_arr == key[1])] = _t_quantile_scalar(*key)
    return out if out.ndim else out[()]


def t_half_width(sd: Any, n: Any, level: float = 0.95) -> Any:
    r"""Half-width of the Student-t interval of a mean: ``t_{(1+level)/2, n−1} · sd / sqrt(n)``.

    Parameters
    ----------
    sd : float, array or Series
        Sample standard deviations (divisor ``n − 1``).
    n : int, array or Series, broadcastable with ``sd``
        Sample sizes; the half-width is NaN where ``n < 2``.
    level : float
        Coverage of the interval, in (0, 1).

    Returns
    -------
    float, array or Series
        Shaped as ``sd · n`` (a Series ``sd`` keeps its index).
    """
    n = np.asarray(n, dtype=np.float64)
    return student_t_quantile(np.full(n.shape, (1 + level) / 2), n - 1) * sd / np.sqrt(n)


def _measure_ranges() -> dict[str, tuple[float, float]]:
    shares = ("share", "final")
    ranges = {f"{kind}_{label}": (0.0, 1.0) for kind in shares for label in LABELS}
    for name in ("success_rate", "group_found"):
        ranges[name] = (0.0, 1.0)
    # final_valence and final_arousal have no fixed range: felt points keep the own radius
    # under contagion (felt arousal reaches about 3.9 at preference 5) and valence scales with
    # the preference gap, so clipping their intervals to [-1, 1] would cut true values
    for name in ("time_to_find", "group_time_to_find", "time_to_find_finders"):
        ranges[name] = (0.0, np.inf)  # a step count; the run length T bounds it too
    return ranges


MEASURE_RANGES: dict[str, tuple[float, float]] = _measure_ranges()
"""The values a summarised measure can take: proportions in [0, 1], times to find at least 0.
:func:`summarise` clips its intervals to them. Valence and arousal are not bounded here: a
felt point can pass ±1 under contagion."""


def summarise(
    table: pd.DataFrame,
    columns: Sequence[str],
    by: Sequence[str] = ("condition",),
    level: float = 0.95,
    ranges: Mapping[str, tuple[float, float]] = MEASURE_RANGES,
) -> pd.DataFrame:
    r"""Mean of each column over the rows (runs, i.e. seeds) of each group, with a t interval.

    ``mean ± t_{(1+level)/2, n−1} · sd / sqrt(n)``, ``sd`` with divisor ``n − 1``; NaN values
    are left out and ``n`` counts the rest; with ``n < 2`` the interval bounds are NaN. For a
    measure named in ``ranges`` the interval is clipped to the values it can take (a
    proportion's to [0, 1]), where the t approximation would otherwise pass them.

    Reference: Student 1908, "The probable error of a mean", Biometrika 6:1-25.

    Returns
    -------
    DataFrame: the ``by`` columns, ``measure``, ``n``, ``mean``, ``sd``, ``ci_low``,
    ``ci_high``; groups in order of appearance, measures in the order given.
    """
    if not 0 < level < 1:
        raise ValueError(f"summarise: level must lie in (0, 1), got {level}")
    by = [c for c in by if c in table.columns]
    long = table.melt(id_vars=by, value_vars=list(columns), var_name="measure")
    long["value"] = long["value"].astype(np.float64)
    stats = long.groupby([*by, "measure"], sort=False)["value"].agg(["count", "mean", "std"])
    stats = stats.reset_index().rename(columns={"count": "n", "std": "sd"})
    stats = stats[stats["n"] > 0].reset_index(drop=True)
    n = stats["n"].to_numpy(np.float64)
    half = t_half_width(stats["sd"], n, level)
    low = stats["measure"].map(lambda m: ranges.get(m, (-np.inf, np.inf))[0]).astype(float)
    high = stats["measure"].map(lambda m: ranges.get(m, (-np.inf, np.inf))[1]).astype(float)
    stats["ci_low"] = np.maximum(stats["mean"] - half, low)
    stats["ci_high"] = np.minimum(stats["mean"] + half, high)
    return _undefined(stats, "ci_low", "fewer than 2 seeds (no spread to estimate)")
