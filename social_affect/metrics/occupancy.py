"""How many agents feel each label per step, and the entropy of that occupancy."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..emotion import LABELS
from .index import K, _Index, _origin_note, per_index


@per_index
def _occupancy_counts(ix: _Index) -> np.ndarray:
    counts = np.bincount(ix.step_code * K + ix.label, minlength=ix.num_steps * K)
    return counts.reshape(ix.num_steps, K)


def label_occupancy(traces: pd.DataFrame) -> pd.DataFrame:
    r"""Label occupancy per step: how many agents feel each of the K = 8 labels.

    ``count_ℓ(t) = #{i : label_i(t) = ℓ}``, ``fraction_ℓ(t) = count_ℓ(t) / n``; every label
    appears in every step (zero counts included), in :data:`LABELS` order, so the fractions
    sum to 1 and stack into an area plot.

    Reference: the eight sectors of Russell's circumplex (Russell 1980, "A circumplex model of
    affect", J. Personality and Social Psychology 39:1161-1178) as labelled in Pattisapu et
    al. 2024, "Free Energy in a Circumplex Model of Emotion", IWAI.

    Returns
    -------
    DataFrame, one row per (run_id, t, label): ``condition``, ``run_id``, ``t``, ``label``,
    ``count``, ``fraction``.
    """
    ix = _Index(traces, "label_occupancy")
    counts = _occupancy_counts(ix)
    steps = np.repeat(np.arange(ix.num_steps), K)
    frame = pd.DataFrame(
        {
            "condition": ix.run_condition[ix.step_run[steps]],
            "run_id": ix.run_ids[ix.step_run[steps]],
            "t": ix.step_t[steps],
            "label": np.tile(np.asarray(LABELS, dtype=object), ix.num_steps),
            "count": counts.ravel(),
            "fraction": (counts / ix.agents_per_step[:, None]).ravel(),
        }
    )
    return _origin_note(frame, traces)


@per_index
def _label_entropy(ix: _Index) -> np.ndarray:
    ix.need_agents(2)
    p = _occupancy_counts(ix) / ix.agents_per_step[:, None]
    logp = np.log(p, out=np.zeros_like(p), where=p > 0)
    return -(p * logp).sum(axis=1) / np.log(K)


def label_entropy(traces: pd.DataFrame) -> pd.DataFrame:
    r"""Normalised entropy of the label occupancy per step.

    ``H(t) = −Σ_ℓ p_ℓ(t) ln p_ℓ(t) / ln K`` with ``p_ℓ(t)`` the fraction of agents feeling
    label ℓ (``0 ln 0 = 0``): 0 when everyone feels one label, 1 when the labels are equally
    occupied. Needs at least 2 agents per run.

    Reference: Shannon 1948, "A mathematical theory of communication", Bell System Technical
    Journal 27:379-423 (normalised by its maximum ln K, Pielou's evenness: Pielou 1966,
    J. Theoretical Biology 13:131-144).

    Returns
    -------
    DataFrame per (run_id, t): ``condition``, ``run_id``, ``t``, ``agents``, ``label_entropy``.
    """
    ix = _Index(traces, "label_entropy")
    frame = ix.step_frame(agents=ix.agents_per_step, label_entropy=_label_entropy(ix))
    return _origin_note(frame, traces)
