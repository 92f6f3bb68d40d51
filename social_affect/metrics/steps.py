"""Every per-step metric that applies, gathered into one table."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pandas as pd

from .geometry import _centroid, _spread
from .index import NotApplicable, _Index, _origin_note, _undefined
from .mixing import _assortativity
from .occupancy import _label_entropy
from .polarisation import _bimodality
from .sync import _synchrony


def step_metrics(traces: pd.DataFrame, edges: Any = None) -> pd.DataFrame:
    """Every per-step metric that applies, one row per (run_id, t).

    Columns: ``condition``, ``run_id``, ``t``, ``agents``, then those that apply of
    ``synchrony``, ``synchrony_weighted`` (:func:`synchrony`), ``centroid_valence``,
    ``centroid_arousal`` (:func:`centroid`), ``spread`` (:func:`spread`), ``label_entropy``
    (:func:`label_entropy`), ``bimodality`` (:func:`bimodality`), ``pairs``,
    ``assortativity`` (:func:`assortativity`, only with ``edges``). A metric that does not
    apply is left out and ``attrs["not_applicable"]`` maps each of its columns to the reason;
    ``attrs["undefined"]`` notes NaN cells of metrics that apply (see the module docstring).
    """
    ix = _Index(traces, "step_metrics")
    columns: dict[str, np.ndarray] = {"agents": ix.agents_per_step}
    reasons: dict[str, str] = {}
    parts: list[tuple[tuple[str, ...], str, Callable[[], Mapping[str, np.ndarray]]]] = [
        (("synchrony", "synchrony_weighted"), "synchrony", lambda: _synchrony(ix)),
        (("centroid_valence", "centroid_arousal"), "centroid", lambda: _centroid(ix)),
        (("spread",), "spread", lambda: {"spread": _spread(ix)}),
        (("label_entropy",), "label_entropy", lambda: {"label_entropy": _label_entropy(ix)}),
        (("bimodality",), "bimodality", lambda: {"bimodality": _bimodality(ix)}),
        (("pairs", "assortativity"), "assortativity", lambda: _assortativity(ix, edges)),
    ]
    for names, metric, compute in parts:
        ix.metric = metric
        try:
            columns.update(compute())
        except NotApplicable as error:
            for name in names:
                reasons[name] = str(error)
    frame = ix.step_frame(**columns)
    if "bimodality" in frame:
        _undefined(frame, "bimodality", "every agent has the same valence (m2 = 0)")
    if "assortativity" in frame:
        _undefined(frame, "assortativity", "no neighbouring pair, or one label among pairs")
    frame.attrs["not_applicable"] = reasons
    return _origin_note(frame, traces)
