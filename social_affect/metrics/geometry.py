"""Where the group is on the circumplex and how far apart: centroid and spread per step."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .index import _group_sum, _Index, per_index


@per_index
def _centroid(ix: _Index) -> dict[str, np.ndarray]:
    v, a = ix.floats("valence"), ix.floats("arousal")
    n = ix.agents_per_step
    return {
        "centroid_valence": _group_sum(ix.step_code, v, ix.num_steps) / n,
        "centroid_arousal": _group_sum(ix.step_code, a, ix.num_steps) / n,
    }


def centroid(traces: pd.DataFrame) -> pd.DataFrame:
    r"""Group centroid of (valence, arousal) per step.

    ``centroid_valence(t) = (1/n) Σ_i V_i(t)``, ``centroid_arousal(t) = (1/n) Σ_i A_i(t)``
    over the ``n`` agents of a run present at t (one agent: its own point).

    Reference: the mean centre of a point pattern (e.g. Bachi 1963, "Standard distance
    measures and related methods for spatial analysis", Papers of the Regional Science
    Association 10:83-132).

    Returns
    -------
    DataFrame, one row per (run_id, t): ``condition``, ``run_id``, ``t``, ``agents``,
    ``centroid_valence``, ``centroid_arousal``.
    """
    ix = _Index(traces, "centroid")
    return ix.step_frame(agents=ix.agents_per_step, **_centroid(ix))


@per_index
def _spread(ix: _Index) -> np.ndarray:
    ix.need_agents(2)
    v, a = ix.floats("valence"), ix.floats("arousal")
    c = _centroid(ix)
    dv = v - c["centroid_valence"][ix.step_code]
    da = a - c["centroid_arousal"][ix.step_code]
    return np.sqrt(_group_sum(ix.step_code, dv * dv + da * da, ix.num_steps) / ix.agents_per_step)


def spread(traces: pd.DataFrame) -> pd.DataFrame:
    r"""Spread of the agents' (valence, arousal) points about their centroid, per step.

    ``spread(t) = sqrt((1/n) Σ_i [(V_i − V̄)² + (A_i − Ā)²])``, the root-mean-square distance
    to the centroid ("standard distance"; divisor n, not n − 1). 0 when all agents feel the
    same point. Needs at least 2 agents per run.

    Reference: Bachi 1963, "Standard distance measures and related methods for spatial
    analysis", Papers of the Regional Science Association 10:83-132.

    Returns
    -------
    DataFrame per (run_id, t): ``condition``, ``run_id``, ``t``, ``agents``, ``spread``.
    """
    ix = _Index(traces, "spread")
    return ix.step_frame(agents=ix.agents_per_step, spread=_spread(ix))
