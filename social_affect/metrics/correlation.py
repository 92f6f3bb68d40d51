"""Pairs that saw each other: lagged cross-correlation and who leads whom."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from .index import NotApplicable, _entry_blocks, _Index, _undefined, per_index, reused

MAX_LAG: int = 10
"""Default (and suggested) largest lag, in steps, of the lagged cross-correlation."""
MAX_PAIRS: int = 100
"""Default cap on the number of agent pairs per run in the lagged cross-correlation."""
MIN_OVERLAP: int = 3
"""Fewest overlapping steps for a defined lagged correlation: on two steps any two distinct
points correlate exactly ±1, which says nothing; below this the correlation is NaN."""


def _pearson(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row-wise Pearson correlation over the columns where both are finite; (r, n)."""
    mask = np.isfinite(x) & np.isfinite(y)
    n = mask.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        xm = np.where(mask, x, 0.0)
        ym = np.where(mask, y, 0.0)
        dx = np.where(mask, x - (xm.sum(axis=1) / n)[:, None], 0.0)
        dy = np.where(mask, y - (ym.sum(axis=1) / n)[:, None], 0.0)
        sxx, syy = (dx * dx).sum(axis=1), (dy * dy).sum(axis=1)
        r = (dx * dy).sum(axis=1) / np.sqrt(sxx * syy)
    tol = 1e-24 * np.maximum(n, 1)
    ok = (n >= MIN_OVERLAP) & (sxx > tol) & (syy > tol)
    return np.where(ok, np.clip(r, -1.0, 1.0), np.nan), n


BLOCK = 1 << 18
"""Seen entries turned into pair keys at once: bounds the temporaries of :func:`_seen_pairs`."""


@per_index
def _seen_pairs(ix: _Index, max_pairs: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pairs that saw each other, most sightings first, at most ``max_pairs`` per run."""
    lengths, sender = ix.lists("seen_agents", np.int64, copy=False)
    size = ix.num_agents_total
    dense = size * size <= 4 * len(sender) + 1024
    # dense: sightings counted per ordered (observer, sender) pair, so that one observer's
    # entries (one agent's rows, usually side by side) land in one row of the counts
    counts = np.zeros(size * size if dense else 0, dtype=np.int64)
    found = []  # sparse: each block's (keys, counts)
    ends = np.zeros(len(lengths) + 1, dtype=np.int64)
    np.cumsum(lengths, out=ends[1:])
    for lo, hi in _entry_blocks(ends, BLOCK):  # rows lo..hi-1; counting is exact in any order
        start, stop = int(ends[lo]), int(ends[hi])
        if start == stop:
            continue
        key = _pair_keys(ix, lengths[lo:hi], sender[start:stop], slice(lo, hi), ordered=dense)
        if dense:
            np.add.at(counts, key, 1)
        else:
            found.append(np.unique(key, return_counts=True))
        del key
    if dense:
        square = counts.reshape(size, size)
        square += square.T.copy()  # the unordered pair's sightings, both ways
        keys = np.flatnonzero(np.triu(square, 1))  # a < b; an agent seeing itself is no pair
        sightings = counts[keys]
    else:
        keys, where = np.unique(np.concatenate([k for k, _ in found] or [[]]), return_inverse=True)
        sightings = np.zeros(len(keys), dtype=np.int64)
        np.add.at(sightings, where, np.concatenate([c for _, c in found] or [[]]).astype(np.int64))
        keys = keys.astype(np.int64)
    del counts
    a, b = keys // size, keys % size
    keep = a != b  # an agent listed as seeing itself is no pair
    a, b, sightings = a[keep], b[keep], sightings[keep]
    if len(a) == 0:
        raise NotApplicable(f"{ix.metric} needs agents that saw each other; seen_agents is empty")
    prun = ix.agent_run[a]
    # only pairs with at least their run's max_pairs-th most sightings can be kept: sort those
    top = int(sightings.max()) + 1
    by_count = np.argsort(prun * top + (top - 1 - sightings))  # run, then most sightings first
    ranked = sightings[by_count]
    first = np.searchsorted(prun[by_count], np.arange(ix.num_runs))
    last = np.minimum(first + max_pairs, np.r_[first[1:], len(a)]) - 1  # rank max_pairs - 1
    floor = np.where(last >= first, ranked[np.maximum(last, 0)], 0)
    del by_count, ranked
    keep = sightings >= floor[prun]
    a, b, sightings, prun = a[keep], b[keep], sightings[keep], prun[keep]
    order = np.lexsort((b, a, -sightings, prun))
    a, b, sightings, prun = a[order], b[order], sightings[order], prun[order]
    rank = np.arange(len(a)) - np.searchsorted(prun, prun, side="left")
    keep = rank < max_pairs
    return a[keep], b[keep], sightings[keep]


def _pair_keys(
    ix: _Index, lengths: np.ndarray, sender: np.ndarray, rows: slice, ordered: bool = False
) -> np.ndarray:
    """``min · size + max`` of (observer, sender) agent codes of some rows' seen entries
    (``ordered``: ``observer · size + sender``)."""
    # few large temporaries, reused in place: fresh pages cost more than the arithmetic
    run = None if ix.num_runs == 1 else np.repeat(ix.run_code[rows], lengths)
    other = ix.global_agent(run, sender, "seen_agents")
    del run
    observer = np.repeat(ix.agent_code[rows], lengths)
    if ordered:
        observer *= ix.num_agents_total
        observer += other
        return observer
    low = np.minimum(observer, other)
    np.maximum(observer, other, out=other)
    del observer
    low *= ix.num_agents_total
    low += other  # the unordered pair's key: min * size + max
    return low


@reused
def cross_correlation(
    traces: pd.DataFrame,
    max_lag: int = MAX_LAG,
    max_pairs: int = MAX_PAIRS,
    variables: Sequence[str] = ("valence", "arousal"),
) -> pd.DataFrame:
    r"""Lagged cross-correlation of valence and of arousal for pairs that saw each other.

    For a pair (a, b) (a the lower agent number) and lag k,
    ``ρ_ab(k) = corr_t(x_a(t), x_b(t + k))``, Pearson's correlation over the steps t where
    both x_a(t) and x_b(t + k) exist, for ``k = −max_lag..max_lag``. Sign convention: a peak
    at k > 0 means b follows a by k steps (a leads); k < 0 means b leads. Pairs: every
    unordered pair with at least one sighting (either saw the other, ``seen_agents``) in the
    run, the ``max_pairs`` with the most sightings per run (ties by agent number). NaN (with
    ``n``) where fewer than :data:`MIN_OVERLAP` = 3 steps overlap (on two steps any two
    distinct points correlate ±1) or a series is constant there (up to rounding).

    Reference: Box, Jenkins & Reinsel 2008, "Time Series Analysis", 4th ed., Wiley, §11.1
    (the cross-correlation function); Boker, Rotondo, Xu & King 2002, "Windowed
    cross-correlation and peak picking for the analysis of variability in the association
    between behavioral time series", Psychological Methods 7:338-355 (peak lag = who leads).

    Returns
    -------
    DataFrame, one row per (run, pair, variable, lag): ``condition``, ``run_id``,
    ``agent_a``, ``agent_b``, ``sightings``, ``variable``, ``lag``, ``n``, ``correlation``.
    """
    ix = _Index(traces, "cross_correlation")
    _check_count("max_lag", max_lag, 0)
    _check_count("max_pairs", max_pairs, 1)
    ix.need_agents(2)
    a, b, sightings = _seen_pairs(ix, max_pairs)
    involved, local = np.unique(np.concatenate([a, b]), return_inverse=True)
    la, lb = local[: len(a)], local[len(a) :]
    where = np.searchsorted(involved, ix.agent_code)
    where = np.minimum(where, len(involved) - 1)
    rows = involved[where] == ix.agent_code
    span = ix.t_span
    lags = np.arange(-max_lag, max_lag + 1)
    parts = []
    for variable in variables:
        values = ix.floats(variable)
        series = np.full((len(involved), span), np.nan)
        series[where[rows], ix.t[rows]] = values[rows]
        corr = np.full((len(a), len(lags)), np.nan)
        count = np.zeros((len(a), len(lags)), dtype=np.int64)
        for j, k in enumerate(lags):  # a handful of lags; everything inside is vectorised
            if abs(k) >= span:
                continue
            if k >= 0:
                x, y = series[la, : span - k], series[lb, k:]
            else:
                x, y = series[la, -k:], series[lb, : span + k]
            corr[:, j], count[:, j] = _pearson(x, y)
        parts.append((variable, corr, count))
    pair_run = ix.agent_run[a]
    names = np.asarray([f"agent_{n}" for n in range(int(ix.agent_num.max()) + 1)], dtype=object)
    frames = []
    for variable, corr, count in parts:
        frames.append(
            pd.DataFrame(
                {
                    "condition": np.repeat(ix.run_condition[pair_run], len(lags)),
                    "run_id": np.repeat(ix.run_ids[pair_run], len(lags)),
                    "agent_a": np.repeat(names[ix.agent_num[a]], len(lags)),
                    "agent_b": np.repeat(names[ix.agent_num[b]], len(lags)),
                    "sightings": np.repeat(sightings, len(lags)),
                    "variable": variable,
                    "lag": np.tile(lags, len(a)),
                    "n": count.ravel(),
                    "correlation": corr.ravel(),
                }
            )
        )
    frame = pd.concat(frames, ignore_index=True)
    return _undefined(frame, "correlation", "fewer than 3 overlapping steps or a constant series")


def lead_lag(
    traces: pd.DataFrame,
    max_lag: int = MAX_LAG,
    max_pairs: int = MAX_PAIRS,
    variables: Sequence[str] = ("valence", "arousal"),
) -> pd.DataFrame:
    r"""Who leads whom: the lag maximising each pair's cross-correlation.

    ``k* = argmax_k ρ_ab(k)`` over the lags of :func:`cross_correlation` (ties: the smallest
    |k|, then the negative one). ``k* > 0``: agent_a leads agent_b by k* steps; ``k* < 0``:
    agent_b leads; 0: neither. Pairs whose correlation is undefined at every lag are left out
    (``attrs["undefined"]`` counts them).

    Reference: Boker, Rotondo, Xu & King 2002, Psychological Methods 7:338-355.

    Returns
    -------
    DataFrame, one row per (run, pair, variable): ``condition``, ``run_id``, ``agent_a``,
    ``agent_b``, ``sightings``, ``variable``, ``lag``, ``correlation`` (at ``lag``),
    ``correlation_at_0``, ``leader``.
    """
    table = cross_correlation(traces, max_lag, max_pairs, variables)
    keys = ["condition", "run_id", "agent_a", "agent_b", "variable"]
    at0 = table.loc[table["lag"] == 0, [*keys, "correlation"]].rename(
        columns={"correlation": "correlation_at_0"}
    )
    defined = table.dropna(subset=["correlation"]).assign(abs_lag=lambda f: f["lag"].abs())
    best = (
        defined.sort_values(
            ["correlation", "abs_lag", "lag"], ascending=[False, True, True], kind="stable"
        )
        .drop_duplicates(keys)
        .drop(columns=["abs_lag", "n"])
    )
    # keep the pairs in cross_correlation's order
    order = table.drop_duplicates(keys)[keys].reset_index(drop=True)
    out = order.merge(best, on=keys, how="inner").merge(at0, on=keys, how="left")
    out["leader"] = np.where(
        out["lag"] > 0, out["agent_a"], np.where(out["lag"] < 0, out["agent_b"], "neither")
    )
    dropped = len(order) - len(out)
    if dropped:
        out.attrs["undefined"] = {
            "lag": f"{dropped} pair-variables left out: correlation undefined at every lag"
        }
    return out[
        [*keys[:4], "sightings", "variable", "lag", "correlation", "correlation_at_0", "leader"]
    ]


def _check_count(name: str, value: Any, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
