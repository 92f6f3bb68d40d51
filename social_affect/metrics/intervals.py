r"""Intervals over seeds: which method fits which measure, and :func:`summarise`.

The run (one seed) is the independent unit: the agents of a run share one object and the
social channel, and the rows of a run follow one another, so every interval here is over the
n per-run values of a group, never over pooled agents or rows. Quantiles are scipy's:
:mod:`scipy.stats`' own numbers through :mod:`.quantiles` (its :mod:`scipy.special` kernels,
without the one to two seconds of importing :mod:`scipy.stats`; the bootstrap imports it);
nothing here inverts a distribution by hand.

The methods (the ``interval`` column of :func:`summarise` names the one used per row)
    ``"wilson"``
        A proportion measure (:data:`PROPORTIONS`) whose per-run values are all 0 or 1
        (``group_found``; ``success_rate`` or ``final_<label>`` of one-agent runs): k
        successes of n Bernoulli trials, the Wilson score interval (Wilson 1927). It never
        has zero width: 10 successes of 10 give [0.722, 1]. Exact as a formula; its coverage
        is a step function of p (only n + 1 outcomes exist), e.g. at n = 10 it is
        P(X ≤ 1) = 0.984 at p = 0.02 and P(2 ≤ X ≤ 8) = 0.979 at p = 0.5. No non-randomised
        interval can cover within [0.93, 0.97] at p = 0.02 (every sum of binomial masses
        there misses it: 0.833 is the nearest below, 0.984 above), nor can any symmetric one
        (the interval for n − k is 1 minus that for k, as for Wilson, Clopper–Pearson and
        Wald) at p = 0.5 (0.912 and 0.979 are nearest); where the band is out of reach
        Wilson takes the value above nominal. Averaged over p Wilson is close to nominal,
        Clopper–Pearson is not (0.98 at n = 10), hence Wilson. A share of rows (a fraction
        per run) that is 0 in every run is taken as 0 of n runs, n the seeds: valid for any
        measure in [0, 1], as P(X = 0) ≤ 1 − E X makes the Bernoulli the most spread one.
    ``"logit t"``
        A measure with a finite range [a, b] (:data:`MEASURE_RANGES`: synchrony, entropy,
        bimodality, assortativity, and a proportion measure with fractional per-run values,
        e.g. a share of (agent, t) rows): the Student-t interval of the mean built on the
        scale ``g(μ) = logit((μ − a)/(b − a))`` by the delta method,
        ``g⁻¹(g(x̄) ± t_{(1+level)/2, n−1} · g'(x̄) · sd/√n)``. Inside (a, b) by
        construction, asymmetric near a bound. Approximate (first order in sd/√n).
    ``"log t"``
        A measure bounded on one side only (spread, times to find: ``[a, ∞)``): the same on
        the scale ``log(μ − a)``.
    ``"t"``
        An unbounded measure (centroids, final valence/arousal, contagion differences):
        ``x̄ ± t_{(1+level)/2, n−1} · sd/√n`` (Student 1908), exact for normal values.
    ``"bootstrap percentile"`` / ``"bootstrap BCa"``
        On request (``method=``), for the bounded measures: :func:`scipy.stats.bootstrap`
        over seeds, seeded, 9,999 resamples.

Why not a bootstrap by default
    Measured at n = 10 seeds with 4,000 samples of a Beta(19, 1) measure (mean 0.95, near its
    bound; nominal 95 %): percentile bootstrap 0.865, BCa 0.883, plain t 0.905, logit t 0.934;
    for Beta(9, 1): 0.880, 0.894, 0.920, 0.939; for Beta(2, 2): 0.912, 0.918, 0.947, 0.957.
    The percentile and BCa intervals are too narrow at ten seeds (their width uses the
    divisor n rather than n − 1 and ignores the t quantile); the transformed t interval is
    the only one of these inside [0.93, 0.97] near the bound, and it needs no resampling.
    A group whose values are all equal (sd = 0, e.g. every run at the bound) gets the point
    itself as its interval (nothing to estimate); a proportion at 0 or 1 is Wilson.

References: Wilson 1927, JASA 22:209-212; Student 1908, Biometrika 6:1-25; Brown, Cai &
DasGupta 2001, Statistical Science 16:101-133 (coverage of binomial intervals); Efron 1987,
JASA 82:171-185 (BCa).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ..emotion import LABELS
from .index import _undefined
from .quantiles import logistic_cdf, norm_ppf, t_ppf

METHODS = ("auto", "percentile", "BCa")
"""``summarise(method=...)``: the rule of the module notes, or a bootstrap for bounded ones."""

RESAMPLES = 9_999
"""Bootstrap resamples of :func:`summarise` with ``method="percentile"`` or ``"BCa"``."""

RANGE_SLACK = 1e-9
"""Rounding a value may carry past its range (e.g. R = 1 + 2e-16); more is an error."""


def _measure_ranges() -> dict[str, tuple[float, float]]:
    ranges = {f"{kind}_{label}": (0.0, 1.0) for kind in ("share", "final") for label in LABELS}
    for name in ("success_rate", "group_found"):
        ranges[name] = (0.0, 1.0)
    # final_valence and final_arousal have no fixed range: felt points keep the own radius
    # under contagion (felt arousal reaches about 3.9 at preference 5) and valence scales with
    # the preference gap; so are the centroids
    for name in ("time_to_find", "group_time_to_find", "time_to_find_finders", "spread"):
        ranges[name] = (0.0, np.inf)  # a step count or a distance; T bounds a time too
    for name in ("synchrony", "synchrony_weighted", "label_entropy", "bimodality"):
        ranges[name] = (0.0, 1.0)
    ranges["assortativity"] = (-1.0, 1.0)  # Newman's r
    return ranges


MEASURE_RANGES: dict[str, tuple[float, float]] = _measure_ranges()
"""The values a summarised measure can take: proportions, R, entropy and bimodality in
[0, 1], assortativity in [-1, 1], spread and times at least 0. :func:`summarise`'s
intervals stay inside them. Valence, arousal and centroids are not bounded here."""

PROPORTIONS: frozenset[str] = frozenset(
    [
        "success_rate",
        "group_found",
        *(f"{k}_{label}" for k in ("share", "final") for label in LABELS),
    ]
)
"""Measures that are a share of a run (a 0/1 outcome or a fraction): Wilson where 0/1."""


def wilson_interval(successes: Any, n: Any, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    r"""Wilson score interval of a binomial proportion, vectorised.

    ``(p̂ + z²/2n ± z √(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n)``, ``z = Φ⁻¹((1+level)/2)``; the same
    numbers as ``scipy.stats.binomtest(k, n).proportion_ci(level, "wilson")``.

    Parameters
    ----------
    successes, n : array_like, broadcastable
        Successes k and trials n (n ≥ 1; NaN bounds where n < 1).
    level : float
        Coverage, in (0, 1).

    Returns
    -------
    (low, high) : ndarrays shaped as the broadcast of ``successes`` and ``n``.
    """
    k, n = np.broadcast_arrays(np.asarray(successes, float), np.asarray(n, float))
    z = norm_ppf((1 + level) / 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        denom = 1 + z * z / n
        centre = (p + z * z / (2 * n)) / denom
        half = z / denom * np.sqrt(np.maximum(p * (1 - p) / n + z * z / (4 * n * n), 0.0))
    bad = ~(n >= 1)
    low = np.where(bad, np.nan, np.clip(centre - half, 0.0, 1.0))
    high = np.where(bad, np.nan, np.clip(centre + half, 0.0, 1.0))
    return low, high


def _scale(lower: float, upper: float):
    """The transform g, its inverse and derivative for a range (identity when unbounded)."""
    if np.isfinite(lower) and np.isfinite(upper):
        width = upper - lower

        def g(m):
            u = (m - lower) / width
            return np.log(u) - np.log1p(-u)

        def g_inv(y):
            return lower + width * logistic_cdf(y)

        def slope(m):
            u = (m - lower) / width
            return 1.0 / (width * u * (1 - u))

        return g, g_inv, slope, "logit t"
    if np.isfinite(lower):
        return (
            (lambda m: np.log(m - lower)),
            (lambda y: lower + np.exp(y)),
            (lambda m: 1.0 / (m - lower)),
            "log t",
        )
    if np.isfinite(upper):
        return (
            (lambda m: np.log(upper - m)),
            (lambda y: upper - np.exp(y)),
            (lambda m: -1.0 / (upper - m)),
            "log t",
        )
    return (lambda m: m), (lambda y: y), (lambda m: np.ones_like(m)), "t"


def mean_interval(
    mean: Any,
    sd: Any,
    n: Any,
    level: float = 0.95,
    lower: float = -np.inf,
    upper: float = np.inf,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Interval of a mean over n values in [lower, upper]: transformed t, vectorised.

    The rule of the module notes for a non-0/1 measure: ``t`` when unbounded, ``log t`` with
    one finite bound, ``logit t`` with two. Where ``sd = 0`` the interval is the mean itself;
    where ``n < 2`` it is NaN. This replaces the former ``t_half_width`` for bands.

    Parameters
    ----------
    mean, sd, n : array_like or Series, broadcastable
        Sample means, standard deviations (divisor n − 1) and sizes.
    level : float
        Coverage, in (0, 1).
    lower, upper : float
        The range the values (and so the mean) can take.

    Returns
    -------
    (low, high) : ndarrays shaped as the broadcast of the inputs, inside [lower, upper].
    """
    if not 0 < level < 1:
        raise ValueError(f"mean_interval: level must lie in (0, 1), got {level}")
    m, s, k = np.broadcast_arrays(*(np.asarray(v, float) for v in (mean, sd, n)))
    g, g_inv, slope, _ = _scale(lower, upper)
    with np.errstate(invalid="ignore", divide="ignore"):
        q = t_ppf((1 + level) / 2, k - 1)
        inside = (m > lower) & (m < upper) & (s > 0)
        centre = g(np.where(inside, m, np.nan))
        half = q * np.abs(slope(np.where(inside, m, np.nan))) * s / np.sqrt(k)
        low, high = g_inv(centre - half), g_inv(centre + half)
    low = np.clip(np.where(inside, low, m), lower, upper)
    high = np.clip(np.where(inside, high, m), lower, upper)
    undefined = ~(k >= 2)
    return np.where(undefined, np.nan, low), np.where(undefined, np.nan, high)


def t_half_width(sd: Any, n: Any, level: float = 0.95) -> Any:
    """Half-width ``t_{(1+level)/2, n−1} · sd/√n`` (NaN where n < 2), via scipy.stats.t.

    Kept for the figures until they move to :func:`mean_interval` (which respects a range).
    """
    n = np.asarray(n, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        q = t_ppf((1 + level) / 2, np.where(n >= 2, n - 1, np.nan))
    return q * sd / np.sqrt(n)


def sample_interval(
    values: Any,
    measure: str,
    level: float = 0.95,
    ranges: Mapping[str, tuple[float, float]] = MEASURE_RANGES,
) -> tuple[float, float, str]:
    """The interval :func:`summarise` gives the mean of one group's per-run ``values``.

    The same rule (module notes): Wilson for a proportion measure whose values are all 0 or
    1, else :func:`mean_interval` within the measure's range; NaN values are left out, and
    with fewer than 2 values the bounds are NaN (except Wilson's). For figures that draw a
    group's interval beside the tables, so the two agree.

    Returns
    -------
    (low, high, method) : the bounds and the ``interval`` name summarise would give.
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    v = v[~np.isnan(v)]
    n = v.size
    if n == 0:
        return np.nan, np.nan, "none"
    lo, hi = ranges.get(measure, (-np.inf, np.inf))
    if measure in PROPORTIONS and np.isin(v, (0.0, 1.0)).all():
        low, high = wilson_interval(v.sum(), n, level)
        return float(low), float(high), "wilson"
    sd = v.std(ddof=1) if n > 1 else np.nan
    low, high = mean_interval(v.mean(), sd, n, level, lo, hi)
    return float(low), float(high), _scale(lo, hi)[3]


def _bootstrap_rows(
    values: np.ndarray, level: float, method: str, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """scipy.stats.bootstrap of the mean of each row of ``values`` (m, n); NaN if n < 2."""
    m, n = values.shape
    if n < 2:
        return np.full(m, np.nan), np.full(m, np.nan)
    low, high = values.mean(axis=1), values.mean(axis=1)
    varied = values.std(axis=1) > 0  # BCa is undefined (0/0) on identical values
    if varied.any():
        from scipy import stats  # here only: importing scipy.stats takes 1-2 s

        res = stats.bootstrap(
            (values[varied],),
            np.mean,
            axis=-1,
            vectorized=True,
            n_resamples=RESAMPLES,
            confidence_level=level,
            method=method,
            random_state=rng,
        )
        low[varied], high[varied] = res.confidence_interval
    return low, high


def _check_ranges(long: pd.DataFrame, ranges: Mapping[str, tuple[float, float]]) -> None:
    measures = long["measure"].unique()
    low = long["measure"].map({m: ranges.get(m, (-np.inf, np.inf))[0] for m in measures})
    high = long["measure"].map({m: ranges.get(m, (-np.inf, np.inf))[1] for m in measures})
    low, high = low.to_numpy(float), high.to_numpy(float)
    value = long["value"].to_numpy()
    outside = (value < low - RANGE_SLACK) | (value > high + RANGE_SLACK)
    if outside.any():
        row = long[outside].iloc[0]
        raise ValueError(
            f"summarise: {row['measure']} = {row['value']} lies outside its range "
            f"{ranges[row['measure']]} (MEASURE_RANGES)"
        )
    long["value"] = np.clip(value, low, high)


def _interval_rows(
    long: pd.DataFrame, keys: list[str], level: float, method: str, seed: int, ranges
) -> pd.DataFrame:
    fractional = long["value"].notna() & ~long["value"].isin((0.0, 1.0))
    grouped = long.assign(_fractional=fractional).groupby(keys, sort=False)
    table = grouped.agg(
        n=("value", "count"),
        mean=("value", "mean"),
        sd=("value", "std"),
        _fractional=("_fractional", "any"),
    ).reset_index()
    table = table[table["n"] > 0].reset_index(drop=True)
    binary = ~table.pop("_fractional").to_numpy(bool)
    measure = table["measure"].to_numpy(object)
    mean, sd, n = (table[c].to_numpy(np.float64) for c in ("mean", "sd", "n"))
    bounds = np.array([ranges.get(m, (-np.inf, np.inf)) for m in measure], float).reshape(-1, 2)
    wilson = binary & np.isin(measure, list(PROPORTIONS))
    low, high = wilson_interval(mean * n, n, level)
    kind = np.full(len(table), "wilson", dtype=object)
    for lo, hi in dict.fromkeys(map(tuple, bounds[~wilson])):  # one call per distinct range
        rows = np.flatnonzero(~wilson & (bounds[:, 0] == lo) & (bounds[:, 1] == hi))
        low[rows], high[rows] = mean_interval(mean[rows], sd[rows], n[rows], level, lo, hi)
        kind[rows] = _scale(lo, hi)[3]
    if method != "auto":
        rng = np.random.default_rng(seed)
        values = dict(iter(grouped["value"]))
        for row in np.flatnonzero(~wilson & (kind != "t")):
            key = tuple(table.loc[row, keys]) if len(keys) > 1 else table.loc[row, keys[0]]
            sample = values[key].dropna().to_numpy()[None, :]
            b_lo, b_hi = _bootstrap_rows(sample, level, method, rng)
            lo, hi = bounds[row]
            low[row], high[row] = np.clip(b_lo[0], lo, hi), np.clip(b_hi[0], lo, hi)
            kind[row] = f"bootstrap {method}"
    return table.assign(ci_low=low, ci_high=high, interval=kind)


def summarise(
    table: pd.DataFrame,
    columns: Sequence[str],
    by: Sequence[str] = ("condition",),
    level: float = 0.95,
    *,
    method: str = "auto",
    seed: int = 0,
    ranges: Mapping[str, tuple[float, float]] = MEASURE_RANGES,
) -> pd.DataFrame:
    r"""Mean of each column over the rows (runs, i.e. seeds) of each group, with an interval.

    The interval's method follows the measure (module notes): ``wilson`` for a proportion
    whose per-run values are 0/1, ``logit t`` / ``log t`` for a bounded measure, ``t`` for
    an unbounded one; with ``method="percentile"`` or ``"BCa"`` the bounded ones use
    :func:`scipy.stats.bootstrap` over seeds instead, seeded from ``seed``. ``sd`` has
    divisor ``n − 1``; NaN values are left out and ``n`` counts the rest; with ``n < 2`` the
    interval bounds are NaN except Wilson's. Intervals never leave ``ranges``.

    Returns
    -------
    DataFrame: the ``by`` columns, ``measure``, ``n``, ``mean``, ``sd``, ``ci_low``,
    ``ci_high``, ``interval``; groups in order of appearance, measures in the order given.
    """
    if not 0 < level < 1:
        raise ValueError(f"summarise: level must lie in (0, 1), got {level}")
    if method not in METHODS:
        raise ValueError(f"summarise: method must be one of {METHODS}, got {method!r}")
    by = [c for c in by if c in table.columns]
    long = table.melt(id_vars=by, value_vars=list(columns), var_name="measure")
    long["value"] = long["value"].astype(np.float64)
    _check_ranges(long, ranges)
    stats_table = _interval_rows(long, [*by, "measure"], level, method, seed, ranges)
    return _undefined(stats_table, "ci_low", "fewer than 2 seeds (no spread to estimate)")
