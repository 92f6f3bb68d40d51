"""Task outcomes: per agent, per run (THE run outcomes of the project), per condition."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..emotion import LABELS
from .index import (
    _LABEL_INDEX,
    K,
    _Index,
    _origin_note,
    _require,
    _run_keys,
    _undefined,
    per_index,
    reused,
)
from .intervals import summarise


def agent_outcomes(traces: pd.DataFrame) -> pd.DataFrame:
    r"""Per agent: did it find the object, when first, and what it felt at the end.

    Time to find is censored at the agent's horizon: ``T_i`` = ``steps``, the number of the
    run's rows for agent i (t = 0 … T_i − 1), and

    ``time_to_find_i = min{t : found_i(t)}`` if the agent found the object, else ``T_i``

    (``found`` False marks the censored ones). An agent leaves a run early only by finding
    the object, so every unfound agent of a run has the run's full ``T`` rows and is censored
    at ``T``. ``final_*`` are the agent's valence, arousal and label at its last step.

    Returns
    -------
    DataFrame per (run, agent): ``condition``, ``run_id``, ``agent``, ``steps``, ``found``,
    ``time_to_find``, ``final_label``, ``final_valence``, ``final_arousal``.
    """
    return _origin_note(_agent_outcomes(_Index(traces, "agent_outcomes")), traces)


@per_index
def _agent_outcomes(ix: _Index) -> pd.DataFrame:
    traces = ix.traces
    _require(traces, ix.metric, ("found", "valence", "arousal", "label"))
    found = traces["found"].to_numpy()
    if found.dtype != np.bool_:
        raise ValueError(f"{ix.metric}: column 'found' must be boolean, got {found.dtype}")
    g, size = ix.agent_code, ix.num_agents_total
    steps = np.bincount(g, minlength=size)
    first = steps.copy()  # censored at T_i where the agent never found the object
    np.minimum.at(first, g[found], ix.t[found])
    last = np.full(size, -1, dtype=np.int64)
    np.maximum.at(last, g, ix.t)
    final_rows = np.flatnonzero(ix.t == last[g])
    final = np.empty(size, dtype=np.int64)
    final[g[final_rows]] = final_rows
    valence, arousal = ix.floats("valence"), ix.floats("arousal")
    ever = np.zeros(size, dtype=bool)
    ever[g[found]] = True
    names = np.asarray([f"agent_{n}" for n in range(int(ix.agent_num.max()) + 1)], dtype=object)
    frame = ix.run_frame(ix.agent_run)
    return frame.assign(
        agent=names[ix.agent_num],
        steps=steps,
        found=ever,
        time_to_find=first.astype(np.float64),
        final_label=np.asarray(LABELS, dtype=object)[ix.label[final]],
        final_valence=valence[final],
        final_arousal=arousal[final],
    )


@reused
def run_outcomes(traces: pd.DataFrame) -> pd.DataFrame:
    r"""Per run: success rates, times to find of its agents and of the group, feelings.

    With ``time_to_find_i`` censored at the agent's ``T_i`` (:func:`agent_outcomes`):
    ``time_to_find`` = the mean over all agents of ``time_to_find_i``;
    ``group_time_to_find = min_i time_to_find_i`` (the first find by anyone, ``T`` if nobody
    found the object); ``time_to_find_finders`` = the mean over the finders only, uncensored
    (NaN, with ``finders`` = 0, if none); ``success_rate = finders / agents``;
    ``group_found`` = any agent found; ``final_valence`` / ``final_arousal`` = the mean over
    agents of their last step's values; ``final_<label>`` = the fraction of agents whose last
    label is ``<label>``; ``share_<label>`` = the fraction of the run's (agent, t) rows felt
    as ``<label>``.

    Returns
    -------
    DataFrame per run: ``condition``, ``run_id`` (``scenario``, ``cell``, ``seed`` where
    present), ``agents``, ``finders``, ``success_rate``, ``group_found``,
    ``group_time_to_find``, ``time_to_find``, ``time_to_find_finders``, ``final_valence``,
    ``final_arousal``, ``final_happy`` … ``final_relaxed``, ``share_happy`` …
    ``share_relaxed``.
    """
    ix = _Index(traces, "run_outcomes")
    agents = _agent_outcomes(ix)
    r = ix.agent_run
    m = ix.num_runs
    found = agents["found"].to_numpy()
    ttf = agents["time_to_find"].to_numpy()
    finders = np.bincount(r, weights=found, minlength=m)
    count = np.bincount(r, minlength=m)
    group_first = np.full(m, np.inf)
    np.minimum.at(group_first, r, ttf)
    with np.errstate(invalid="ignore", divide="ignore"):
        finders_ttf = np.bincount(r[found], weights=ttf[found], minlength=m) / finders
    final_code = _LABEL_INDEX.get_indexer(agents["final_label"])
    fractions = np.bincount(r * K + final_code, minlength=m * K).reshape(m, K) / count[:, None]
    rows = np.bincount(ix.run_code, minlength=m)
    shares = np.bincount(ix.run_code * K + ix.label, minlength=m * K).reshape(m, K)
    shares = shares / rows[:, None]
    frame = _run_keys(ix).assign(
        agents=count,
        finders=finders.astype(np.int64),
        success_rate=finders / count,
        group_found=finders > 0,
        group_time_to_find=group_first,
        time_to_find=np.bincount(r, weights=ttf, minlength=m) / count,
        time_to_find_finders=finders_ttf,
        final_valence=np.bincount(r, weights=agents["final_valence"], minlength=m) / count,
        final_arousal=np.bincount(r, weights=agents["final_arousal"], minlength=m) / count,
    )
    for k, name in enumerate(LABELS):
        frame[f"final_{name}"] = fractions[:, k]
    for k, name in enumerate(LABELS):
        frame[f"share_{name}"] = shares[:, k]
    _origin_note(frame, traces)
    return _undefined(
        frame, "time_to_find_finders", "no agent of the run found the object (finders 0)"
    )


OUTCOME_MEASURES: tuple[str, ...] = (
    "success_rate",
    "group_found",
    "time_to_find",
    "group_time_to_find",
    "time_to_find_finders",
    "final_valence",
    "final_arousal",
    *(f"final_{name}" for name in LABELS),
    *(f"share_{name}" for name in LABELS),
)
"""The per-run measures :func:`task_outcomes` summarises, in table order."""


def task_outcomes(traces: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    r"""Task outcomes per condition, each the mean over seeds (runs) with an interval.

    The measures of :func:`run_outcomes` (``group_found`` as a 0/1 success of the group),
    summarised by :func:`summarise` over the n runs; its ``interval`` column names the
    method per row (Wilson for 0/1 shares, transformed t for bounded measures, t otherwise).
    ``time_to_find`` and ``group_time_to_find`` are censored at T, so every run counts;
    ``time_to_find_finders`` averages over the runs where someone found the object (``n``
    says how many) and is absent where no run did.

    Returns
    -------
    DataFrame: ``condition`` (and ``cell`` in a sweep), ``measure``, ``n``, ``mean``, ``sd``,
    ``ci_low``, ``ci_high``, ``interval``.
    """
    runs = run_outcomes(traces)
    by = [c for c in ("condition", "cell") if c in runs.columns]
    return summarise(runs, OUTCOME_MEASURES, by=by, level=level)
