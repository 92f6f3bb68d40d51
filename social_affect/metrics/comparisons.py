r"""Every condition against a reference, paired by seed, with Holm-adjusted p-values.

For a condition c, a measure and the seeds s run in both c and the reference r (pairs with a
NaN on either side are left out), ``d_s = x_{c,s} − x_{r,s}``, ``n_pairs`` of them:

``difference``
    ``mean_s d_s``. Its interval is a percentile bootstrap of the paired differences
    (:func:`scipy.stats.bootstrap`, seeded, 9,999 resamples) at the *expanded* level
    ``1 − 2Φ(−√(n/(n−1)) · t_{(1+level)/2, n−1})`` (Hesterberg 2015): the plain percentile
    interval is too narrow at ten seeds (coverage about 0.91 for normal differences); the
    expansion brings it to the t interval's width while keeping the bootstrap's shape.
    Approximate (Monte Carlo and first-order). All ``d_s`` equal: the interval is the point.
    The rows of a table with the same ``n_pairs`` are resampled in one vectorised call,
    sharing the resampled seed indices: each row's interval is distributed as from its own
    call (only the dependence between rows' Monte Carlo errors changes).
``effect``
    ``d_z = mean(d) / sd(d)`` (paired Cohen's d, divisor n − 1; NaN where sd = 0) for a
    continuous measure; for a proportion (:data:`~social_affect.metrics.PROPORTIONS`) the
    risk difference, the difference of the mean shares itself.
``p_value``
    The paired sign-flip permutation test of ``mean(d)`` (two-sided): under "no effect"
    each ``d_s`` is as likely as ``−d_s``. :func:`scipy.stats.permutation_test`, exact over
    all ``2^n`` sign patterns when ``2^n ≤ permutations``, else a seeded Monte Carlo of
    ``permutations`` patterns. With every ``d_s = 0`` it is 1.
``p_holm``
    Holm's step-down adjustment across the whole table (every condition and measure):
    controls the family-wise error rate under any dependence. Exact.

References: Cohen 1988, "Statistical power analysis" (d_z); Holm 1979, Scand. J. Statist.
6:65-70; Hesterberg 2015, The American Statistician 69:371-386 (expanded percentile).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from .intervals import PROPORTIONS, RESAMPLES

COLUMNS = (
    "condition",
    "reference",
    "measure",
    "kind",
    "n_pairs",
    "reference_mean",
    "mean",
    "difference",
    "ci_low",
    "ci_high",
    "effect",
    "effect_kind",
    "p_value",
    "p_holm",
)
"""The columns of :func:`compare_conditions`, in order."""


def holm(p_values: Any) -> np.ndarray:
    r"""Holm's step-down adjusted p-values, in the input order.

    With the m finite p-values sorted, ``p_(1) ≤ … ≤ p_(m)``:
    ``p̃_(i) = max_{j ≤ i} min(1, (m − j + 1) p_(j))``. NaN entries stay NaN and do not
    count in m.

    Parameters
    ----------
    p_values : array_like, shape (k,)
        Raw p-values in [0, 1] (NaN allowed).

    Returns
    -------
    ndarray, shape (k,)
    """
    p = np.asarray(p_values, dtype=np.float64).ravel()
    finite = ~np.isnan(p)
    if ((p[finite] < 0) | (p[finite] > 1)).any():
        raise ValueError(f"holm: p-values must lie in [0, 1], got {p[finite].tolist()}")
    out = np.full(p.shape, np.nan)
    order = np.argsort(p[finite], kind="stable")
    m = order.size
    scaled = np.minimum(1.0, (m - np.arange(m)) * p[finite][order])
    adjusted = np.empty(m)
    adjusted[order] = np.maximum.accumulate(scaled)
    out[finite] = adjusted
    return out


def _expanded_level(n: int, level: float) -> float:
    from scipy import stats  # here, not at the top: importing scipy.stats takes 1-2 s

    return float(
        1 - 2 * stats.norm.cdf(-np.sqrt(n / (n - 1)) * stats.t.ppf((1 + level) / 2, n - 1))
    )


def _mean(x: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(x, axis=axis)


BATCH = 1_024
"""Resamples (sign patterns) scipy evaluates at once: bounds the memory of one batch call."""


def _batch_stats(
    d: np.ndarray, level: float, rng: np.random.Generator, permutations: int
) -> dict[str, np.ndarray]:
    """:func:`_paired_stats` of every row of ``d`` (m, n), n ≥ 2, in one scipy call each.

    The rows share the resampled indices and sign patterns (scipy resamples along the last
    axis for the whole batch), so each row's interval and p-value is distributed as from a
    call of its own; the exact sign-flip enumeration does not depend on the generator.
    """
    from scipy import stats  # here, not at the top: importing scipy.stats takes 1-2 s

    n = d.shape[1]
    difference = d.mean(axis=1)
    sd = d.std(axis=1, ddof=1)
    test = stats.permutation_test(
        (d,), _mean, permutation_type="samples", vectorized=True, axis=-1,
        n_resamples=permutations, batch=BATCH, alternative="two-sided", random_state=rng,
    )  # fmt: skip
    low, high = difference.copy(), difference.copy()  # identical d: the interval is the point
    varied = sd > 1e-12 * (1.0 + np.abs(difference))  # beyond rounding: something to resample
    if varied.any():
        boot = stats.bootstrap(
            (d[varied],), _mean, vectorized=True, axis=-1, n_resamples=RESAMPLES,
            batch=BATCH, method="percentile", confidence_level=_expanded_level(n, level),
            random_state=rng,
        )  # fmt: skip
        low[varied], high[varied] = boot.confidence_interval
    with np.errstate(divide="ignore", invalid="ignore"):
        d_z = np.where(varied, difference / np.where(varied, sd, 1.0), np.nan)
    return {
        "difference": difference,
        "ci_low": low,
        "ci_high": high,
        "d_z": d_z,
        "p_value": np.minimum(1.0, np.atleast_1d(test.pvalue)),
    }


def _paired_stats(
    d: np.ndarray, level: float, rng: np.random.Generator, permutations: int
) -> dict[str, float]:
    """Difference, its interval, d_z and the sign-flip p of one vector of paired ``d``."""
    if d.size < 2:
        out = {"difference": float(d.mean()) if d.size else np.nan}
        return {**out, "ci_low": np.nan, "ci_high": np.nan, "d_z": np.nan, "p_value": np.nan}
    return {k: float(v[0]) for k, v in _batch_stats(d[None, :], level, rng, permutations).items()}


def _sides(runs: pd.DataFrame, measures: Sequence[str], by: str, pair: str):
    """Condition → its measures indexed by ``pair`` (float), one groupby for the table."""
    sides = {}
    for name, part in runs.groupby(by, sort=False):
        if part[pair].duplicated().any():
            raise ValueError(
                f"compare_conditions: condition {name!r} has several rows per {pair!r}; "
                f"pass one row per (condition, {pair}) (e.g. one sweep cell at a time)"
            )
        sides[name] = part.set_index(pair)[list(measures)].astype(np.float64)
    return sides


def _differences(ref: pd.DataFrame, cond: pd.DataFrame):
    """Per measure: (reference values, condition values) on the pairs both have, finite,
    in the reference's order."""
    common = ref.index[ref.index.isin(cond.index)]
    r, c = ref.loc[common].to_numpy(), cond.loc[common].to_numpy()
    ok = np.isfinite(r) & np.isfinite(c)
    return [(r[ok[:, j], j], c[ok[:, j], j]) for j in range(r.shape[1])]


def compare_conditions(
    runs: pd.DataFrame,
    measures: Sequence[str],
    reference: Any,
    *,
    by: str = "condition",
    pair: str = "seed",
    level: float = 0.95,
    seed: int = 0,
    permutations: int = 10_000,
) -> pd.DataFrame:
    r"""Each condition against ``reference``, paired by ``pair``, per measure.

    Parameters
    ----------
    runs : DataFrame
        One row per run: the ``by`` and ``pair`` columns and the measures.
    measures : sequence of str
        Columns to compare (numeric).
    reference : value of ``by``
        The condition every other is compared with.
    by, pair : str
        The condition column and the column pairing runs (the seed).
    level : float
        Coverage of the difference's interval, in (0, 1).
    seed : int
        Seeds the bootstrap and any Monte Carlo permutations (one generator for the table).
    permutations : int
        Sign patterns of the permutation test; exact enumeration when ``2^n`` is at most this.

    Returns
    -------
    DataFrame with :data:`COLUMNS`: one row per (condition ≠ reference, measure), conditions
    in order of appearance, then measures in the order given.
    """
    missing = [c for c in (by, pair, *measures) if c not in runs.columns]
    if missing:
        raise ValueError(f"compare_conditions: the run table lacks columns {missing}")
    if not 0 < level < 1:
        raise ValueError(f"compare_conditions: level must lie in (0, 1), got {level}")
    if permutations < 1:
        raise ValueError(f"compare_conditions: permutations must be at least 1, got {permutations}")
    conditions = list(dict.fromkeys(runs[by]))
    if reference not in conditions:
        raise ValueError(
            f"compare_conditions: reference {reference!r} is not a condition; have {conditions}"
        )
    rng = np.random.default_rng(seed)
    sides = _sides(runs, measures, by, pair)
    rows, vectors = [], []
    for condition in (c for c in conditions if c != reference):
        pairs = _differences(sides[reference], sides[condition])
        for measure, (ref, cond) in zip(measures, pairs, strict=True):
            proportion = measure in PROPORTIONS
            vectors.append(cond - ref)
            rows.append(
                {
                    "condition": condition,
                    "reference": reference,
                    "measure": measure,
                    "kind": "proportion" if proportion else "continuous",
                    "n_pairs": ref.size,
                    "reference_mean": float(ref.mean()) if ref.size else np.nan,
                    "mean": float(cond.mean()) if cond.size else np.nan,
                    "effect_kind": "risk difference" if proportion else "d_z",
                }
            )
    found = _all_stats(vectors, level, rng, permutations)
    for row, result in zip(rows, found, strict=True):
        row.update({k: result[k] for k in ("difference", "ci_low", "ci_high", "p_value")})
        row["effect"] = result["difference"] if row["kind"] == "proportion" else result["d_z"]
    table = pd.DataFrame(rows, columns=list(COLUMNS[:-1]))
    table["p_holm"] = holm(table["p_value"].to_numpy())
    return table


def _all_stats(
    vectors: Sequence[np.ndarray], level: float, rng: np.random.Generator, permutations: int
) -> list[dict[str, float]]:
    """:func:`_paired_stats` of each vector of differences, batched by length (one scipy
    bootstrap and one permutation test per length, in order of first appearance)."""
    out: list[dict[str, float]] = [
        _paired_stats(v, level, rng, permutations) if v.size < 2 else {} for v in vectors
    ]
    lengths = list(dict.fromkeys(v.size for v in vectors if v.size >= 2))
    for n in lengths:
        where = [i for i, v in enumerate(vectors) if v.size == n]
        batch = _batch_stats(np.stack([vectors[i] for i in where]), level, rng, permutations)
        for k, i in enumerate(where):
            out[i] = {key: float(value[k]) for key, value in batch.items()}
    return out
