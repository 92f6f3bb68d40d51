r"""Times to find as survival data: Kaplan–Meier per group, censored at the horizon T.

An agent that never found the object has ``time_to_find = T`` and ``found`` False
(:func:`~social_affect.metrics.agent_outcomes`): right-censored at T, its true time unknown
but later than T. The plain mean of these times (``time_to_find`` of
:func:`~social_affect.metrics.run_outcomes`) is the *mean with T*; it treats T as observed.

Kaplan–Meier (:func:`scipy.stats.ecdf` on :class:`scipy.stats.CensoredData`)
    ``S(t) = Π_{t_j ≤ t} (1 − d_j / n_j)``, ``d_j`` finds at ``t_j`` among the ``n_j``
    agents still searching (ties: the finds at ``t_j`` come before the censorings there).
    The pointwise interval is scipy's ``log-log`` one (Greenwood's variance, kept in
    [0, 1]); it is approximate, like every Greenwood interval.

The median and its interval
    ``median = min{t : S(t) ≤ ½}``; its interval runs from the first t where the band's
    lower curve reaches ½ to the first where its upper curve does (Brookmeyer & Crowley
    1982, the rule of R's ``survival``). NaN where not reached by T: more than half never
    found the object, so the median is only known to exceed T.

The restricted mean time to T
    ``RMST = ∫_0^T S(u) du``, the mean of ``min(time, T)``; exact for the step function S.
    When every censoring is at the common T (the case here: an agent leaves a run only by
    finding the object), RMST equals the mean with T exactly: the plain mean is then a
    valid estimate of ``E[min(time, T)]``, though not of the mean time. The two differ where
    agents are censored at different horizons.

References: Kaplan & Meier 1958, JASA 53:457-481; Brookmeyer & Crowley 1982, Biometrics
38:29-41; Royston & Parmar 2013, BMC Med Res Methodol 13:152 (RMST).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator, Sequence

import numpy as np
import pandas as pd

_NEEDED = ("found", "time_to_find")


def _groups(
    agents: pd.DataFrame, by: Sequence[str], horizon_column: str
) -> Iterator[tuple[dict, np.ndarray, np.ndarray, float]]:
    missing = [c for c in (*_NEEDED, horizon_column, *by) if c not in agents.columns]
    if missing:
        raise ValueError(f"survival: the agent table lacks {missing}; pass agent_outcomes(traces)")
    if agents["found"].dtype != np.bool_:
        raise ValueError(f"survival: column 'found' must be boolean, got {agents['found'].dtype}")
    times = agents["time_to_find"].to_numpy(np.float64)
    if not np.isfinite(times).all() or (times < 0).any():
        raise ValueError("survival: time_to_find must be finite and at least 0")
    keys = list(by)
    parts = agents.groupby(keys, sort=False) if keys else [((), agents)]
    for key, part in parts:
        key = key if isinstance(key, tuple) else (key,)
        found = part["found"].to_numpy()
        time = part["time_to_find"].to_numpy(np.float64)
        yield dict(zip(keys, key, strict=True)), time, found, float(part[horizon_column].max())


def _fit(time: np.ndarray, found: np.ndarray, level: float):
    """Times, S and its band at each distinct time (arrays); all 1 where nothing was found."""
    if not found.any():
        t = np.unique(time)
        ones = np.ones(len(t))
        return t, ones, ones, ones
    from scipy import stats  # here, not at the top: importing scipy.stats takes 1-2 s

    data = stats.CensoredData(uncensored=time[found], right=time[~found])
    sf = stats.ecdf(data).sf
    with warnings.catch_warnings():
        # scipy warns where the log-log band is undefined (S = 1 or 0); handled just below
        warnings.filterwarnings("ignore", "The confidence interval is undefined", RuntimeWarning)
        band = sf.confidence_interval(level, method="log-log")
    # log-log is undefined where S = 1 or 0 (scipy gives NaN); the band is the point there
    low = np.where(np.isnan(band.low.probabilities), sf.probabilities, band.low.probabilities)
    high = np.where(np.isnan(band.high.probabilities), sf.probabilities, band.high.probabilities)
    return sf.quantiles, sf.probabilities, low, high


def _first_at_half(t: np.ndarray, curve: np.ndarray) -> float:
    reached = np.flatnonzero(curve <= 0.5)
    return float(t[reached[0]]) if reached.size else np.nan


def _rmst(t: np.ndarray, s: np.ndarray, horizon: float) -> float:
    """∫_0^horizon of the right-continuous step function equal to s[j] on [t[j], t[j+1])."""
    edges = np.concatenate([[0.0], np.minimum(t, horizon), [horizon]])
    levels = np.concatenate([[1.0], s])
    return float(np.sum(levels * np.diff(edges)))


def survival(
    agents: pd.DataFrame,
    by: Sequence[str] = ("condition",),
    horizon_column: str = "steps",
    level: float = 0.95,
) -> pd.DataFrame:
    r"""Kaplan–Meier summary of the time to find per group, censored at T.

    Parameters
    ----------
    agents : DataFrame
        One row per (run, agent), as :func:`~social_affect.metrics.agent_outcomes` gives:
        ``found`` (bool), ``time_to_find`` (the find's t, or T if censored), the horizon
        column and the ``by`` columns.
    by : sequence of str
        Grouping columns (each group one curve).
    horizon_column : str
        Column holding each agent's horizon T; a group's horizon is its largest.
    level : float
        Coverage of the pointwise band and of the median's interval, in (0, 1).

    Returns
    -------
    DataFrame per group: the ``by`` columns, ``n`` (agents), ``events`` (finds),
    ``median``, ``median_low``, ``median_high`` (NaN where not reached by T), ``rmst``
    (restricted mean time to T), ``horizon`` (T).
    """
    if not 0 < level < 1:
        raise ValueError(f"survival: level must lie in (0, 1), got {level}")
    rows = []
    for key, time, found, horizon in _groups(agents, by, horizon_column):
        t, s, low, high = _fit(time, found, level)
        rows.append(
            {
                **key,
                "n": len(time),
                "events": int(found.sum()),
                "median": _first_at_half(t, s),
                "median_low": _first_at_half(t, low),
                "median_high": _first_at_half(t, high),
                "rmst": _rmst(t, s, horizon),
                "horizon": horizon,
            }
        )
    return pd.DataFrame(rows)


def survival_curve(
    agents: pd.DataFrame,
    by: Sequence[str] = ("condition",),
    horizon_column: str = "steps",
    level: float = 0.95,
) -> pd.DataFrame:
    r"""The Kaplan–Meier curves for a figure: one row per group and step of the curve.

    Each group starts with ``t = 0, survival = 1`` (unless a find at t = 0 already lowers
    it), then one row per distinct time of a find or a censoring, and ends at its horizon.
    Draw as a step function held from each row to the next (``drawstyle="steps-post"``).

    Returns
    -------
    DataFrame: the ``by`` columns, ``t``, ``survival``, ``low``, ``high`` (the pointwise
    log-log band at ``level``).
    """
    if not 0 < level < 1:
        raise ValueError(f"survival_curve: level must lie in (0, 1), got {level}")
    frames = []
    for key, time, found, horizon in _groups(agents, by, horizon_column):
        t, s, low, high = _fit(time, found, level)
        if t[0] > 0:
            t, s, low, high = (np.r_[0.0, t], np.r_[1.0, s], np.r_[1.0, low], np.r_[1.0, high])
        if t[-1] < horizon:
            t, s, low, high = (np.r_[t, horizon], np.r_[s, s[-1]], np.r_[low, low[-1]],
                               np.r_[high, high[-1]])  # fmt: skip
        frames.append(pd.DataFrame({**key, "t": t, "survival": s, "low": low, "high": high}))
    return pd.concat(frames, ignore_index=True)
