"""Per-episode outcomes of multi-episode runs, and how soon a search recovers after a change.

A run of E episodes (``world.episodes``) has an ``episode`` column and ``t`` restarting at 0
in each. Per (run, agent, episode):

``time_to_find = min{t : visible(t)}`` (moves taken until the first sighting), censored at
the episode's rows ``T_e`` when the object was not seen (``found`` False), as
:func:`social_affect.metrics.agent_outcomes` does for one episode; ``gamma_mean`` and
``gamma_end`` the policy precision over the episode and at its last row; ``valence_sum`` the
episode's summed felt valence (what valence-modulated learning reads).

:func:`recovery` asks, for a change of context after episode ``change - 1`` (a reversal),
how many episodes after it the time to find first comes back within a tolerance of a
reference level: ``k* = min{k >= 0 : ttf(change + k) <= (1 + tol) * level}``, where level is
the run's mean time to find over the ``window`` episodes before the change (or a given
number, such as the shortest path to the new location). Runs that never come back within the
remaining episodes have ``recovered`` False and ``episodes_to_recover`` NaN.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .quantiles import t_ppf

KEYS = ("condition", "run_id", "seed", "agent", "episode")


def episode_outcomes(traces: pd.DataFrame) -> pd.DataFrame:
    """One row per (run, agent, episode): found, time to find, gamma, summed valence.

    Raises
    ------
    ValueError
        When the traces lack the columns this needs (``episode``, ``visible``, ``t``,
        ``valence``, ``gamma``).
    """
    need = ("episode", "visible", "t", "valence", "gamma", "run_id", "agent")
    missing = [c for c in need if c not in traces.columns]
    if missing:
        raise ValueError(f"episode_outcomes needs the trace columns {missing}")
    frame = traces.copy()
    if "condition" not in frame.columns:
        frame["condition"] = frame["scenario"]
    frame = frame.sort_values([*KEYS, "t"], kind="stable")
    frame["first_seen"] = np.where(frame["visible"].to_numpy(), frame["t"].to_numpy(), np.inf)
    grouped = frame.groupby(list(KEYS), sort=False)
    out = grouped.agg(
        steps=("t", "size"),
        first_seen=("first_seen", "min"),
        gamma_mean=("gamma", "mean"),
        gamma_end=("gamma", "last"),
        valence_sum=("valence", "sum"),
    ).reset_index()
    out["found"] = np.isfinite(out["first_seen"].to_numpy())
    out["time_to_find"] = np.where(out["found"], out["first_seen"], out["steps"]).astype(float)
    return out.drop(columns="first_seen")


def recovery(
    outcomes: pd.DataFrame,
    change: int,
    tolerance: float = 0.2,
    window: int = 16,
    level: float | None = None,
) -> pd.DataFrame:
    """Per (condition, run, agent): episodes after ``change`` until time to find recovers.

    Parameters
    ----------
    outcomes : DataFrame
        :func:`episode_outcomes`.
    change : int
        The first episode of the new context (32 in the ``reversal`` preset).
    tolerance : float
        Back within ``(1 + tolerance)`` of the level.
    window : int
        Episodes before the change whose mean time to find is the level.
    level : float, optional
        A fixed level instead (e.g. the shortest path to the new location).

    Returns
    -------
    DataFrame: ``condition``, ``run_id``, ``seed``, ``agent``, ``level``, ``recovered``,
    ``episodes_to_recover``.
    """
    if level is None and not 1 <= window <= change:
        raise ValueError(f"recovery: window must be in 1..{change}, got {window}")
    rows = []
    for key, run in outcomes.groupby(["condition", "run_id", "seed", "agent"], sort=False):
        ttf = run.set_index("episode")["time_to_find"].sort_index()
        base = ttf.loc[change - window : change - 1].mean() if level is None else float(level)
        after = ttf.loc[change:].to_numpy()
        hits = np.flatnonzero(after <= (1.0 + tolerance) * base)
        rows.append(
            {
                **dict(zip(("condition", "run_id", "seed", "agent"), key, strict=True)),
                "level": float(base),
                "recovered": bool(hits.size),
                "episodes_to_recover": float(hits[0]) if hits.size else np.nan,
            }
        )
    return pd.DataFrame(rows)


def episode_curves(
    outcomes: pd.DataFrame, columns: tuple[str, ...] = ("time_to_find", "gamma_end")
) -> pd.DataFrame:
    """Per (condition, episode, measure): the mean over runs and its 95% t interval.

    Returns
    -------
    DataFrame: ``condition``, ``episode``, ``measure``, ``n``, ``mean``, ``low``, ``high``
    (NaN bounds where n < 2).
    """
    long = outcomes.melt(
        id_vars=["condition", "episode"], value_vars=list(columns), var_name="measure"
    )
    grouped = long.groupby(["condition", "episode", "measure"], sort=False)["value"]
    out = grouped.agg(["mean", "std", "count"]).reset_index()
    n = out["count"].to_numpy()
    quantile = t_ppf(0.975, np.maximum(n - 1, 1))
    half = np.where(n > 1, quantile * out["std"].to_numpy() / np.sqrt(n), np.nan)
    return pd.DataFrame(
        {
            "condition": out["condition"],
            "episode": out["episode"],
            "measure": out["measure"],
            "n": n,
            "mean": out["mean"],
            "low": out["mean"] - half,
            "high": out["mean"] + half,
        }
    )
