"""Collective-emotion metrics: trace tables in, tidy tables out.

Every metric is a pure function ``f(traces, ...) -> pd.DataFrame`` over the trace schema (one
row per run, agent and step t), grouped by ``condition`` and ``run_id``; a trace without a
``condition`` column (the single-agent paper runs) takes its ``scenario`` as its condition
(:func:`with_condition`). The work is done with ``np.bincount`` / sorting over integer codes
of (run, t) and (run, agent): no Python loop over rows, agents or runs (only over the eight
labels or the lags of a cross-correlation).

Symbols: ``V`` valence, ``A`` arousal, ``r = hypot(V, A)``, ``theta`` the angle in radians,
``K = 8`` labels (:data:`social_affect.emotion.LABELS`), ``n`` agents present at a step.

Applicability and missing values
    A metric that cannot apply to a table raises ``ValueError`` saying why before any work
    (e.g. ``"synchrony needs at least 2 agents per run; ..."``). Where a metric applies but a
    value is mathematically undefined for one group (zero variance, no neighbouring pair, no
    agent that found the object), the cell is NaN and a count column beside it (``agents``,
    ``pairs``, ``n``, ``finders``) shows why; the frame's ``attrs["undefined"]`` says how
    many cells and the rule. :func:`step_metrics` drops the columns that do not apply and
    records the reasons in ``attrs["not_applicable"]``.

The registry :data:`METRICS` maps names to :class:`Metric` reporters (Mesa's DataCollector
style): the function, a description, its formula, a reference and the unit of its rows.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Any

import numpy as np
import pandas as pd

from .emotion import LABELS

K: int = len(LABELS)
CHANCE: float = 1.0 / K
"""Chance probability of one label (``1/K``)."""
MAX_LAG: int = 10
"""Default (and suggested) largest lag, in steps, of the lagged cross-correlation."""
MAX_PAIRS: int = 100
"""Default cap on the number of agent pairs per run in the lagged cross-correlation."""
BASELINE: str = "baseline"

_LABEL_INDEX = pd.Index(LABELS)


class NotApplicable(ValueError):
    """A metric does not apply to this table (too few agents, no graph, a column missing)."""


_AGENT_NAME = re.compile(r"^agent_(\d+)$")


# --------------------------------------------------------------------------------------------
# input checks and the shared index of a trace table


def with_condition(traces: pd.DataFrame) -> pd.DataFrame:
    """The table with a ``condition`` column: ``scenario`` where ``condition`` is absent."""
    if "condition" in traces.columns:
        return traces
    _require(traces, "with_condition", ("scenario",))
    return traces.assign(condition=traces["scenario"])


def _require(traces: pd.DataFrame, metric: str, columns: Sequence[str]) -> None:
    if not isinstance(traces, pd.DataFrame):
        raise ValueError(f"{metric} takes a trace DataFrame, got {type(traces).__name__}")
    missing = [c for c in columns if c not in traces.columns]
    if missing:
        raise NotApplicable(
            f"{metric} needs the trace columns {list(columns)}; missing {missing} "
            f"(columns present: {list(traces.columns)})"
        )
    if len(traces) == 0:
        raise ValueError(f"{metric} needs a non-empty trace table, got 0 rows")


def _compact(key: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``np.unique(key, return_inverse=True, return_counts=True)`` for non-negative keys.

    Counting into a table replaces the sort when the key range is not much larger than the
    number of keys (the usual case: keys are products of small codes).
    """
    top = int(key.max()) + 1 if len(key) else 0
    if top <= 4 * len(key) + 1024:
        counts = np.bincount(key, minlength=top)
        present = np.flatnonzero(counts)
        lookup = np.zeros(top, dtype=np.int64)
        lookup[present] = np.arange(len(present))
        return present, lookup[key], counts[present]
    keys, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    return keys, inverse.astype(np.int64), counts


class _Index:
    """Integer codes shared by every metric: runs, steps (run, t) and agents (run, agent).

    Steps are ordered by run (in order of first appearance) then ``t``; agents by run then
    agent number.
    """

    def __init__(self, traces: pd.DataFrame, metric: str):
        _require(traces, metric, ("run_id", "agent", "t"))
        if "condition" not in traces.columns and "scenario" not in traces.columns:
            raise ValueError(f"{metric} needs a 'condition' or a 'scenario' column")
        self.traces = traces
        self.metric = metric
        self.rows = len(traces)
        run_code, runs = pd.factorize(traces["run_id"], sort=False)
        if (run_code < 0).any():
            raise ValueError(f"{metric}: column 'run_id' holds missing values")
        self.run_code = run_code.astype(np.int64)
        self.run_ids = np.asarray(runs, dtype=object)
        self.num_runs = len(runs)

        t = traces["t"].to_numpy()
        if not np.issubdtype(t.dtype, np.integer) or (t < 0).any():
            raise ValueError(f"{metric}: column 't' must hold non-negative integers")
        self.t = t.astype(np.int64, copy=False)
        self.t_span = int(self.t.max()) + 1

        condition = traces["condition" if "condition" in traces.columns else "scenario"]
        cond_code, conds = pd.factorize(condition, sort=False)
        if (cond_code < 0).any():
            raise ValueError(f"{metric}: the condition column holds missing values")
        first = np.full(self.num_runs, -1, dtype=np.int64)
        first[self.run_code[::-1]] = cond_code[::-1]  # the last write is a run's first row
        if (first[self.run_code] != cond_code).any():
            bad = self.run_ids[np.unique(self.run_code[first[self.run_code] != cond_code])]
            raise ValueError(f"{metric}: runs {list(bad[:5])} have more than one condition")
        self.run_condition = np.asarray(conds, dtype=object)[first]

        agent_code, names = pd.factorize(traces["agent"], sort=False)
        numbers = np.empty(len(names), dtype=np.int64)
        for i, name in enumerate(names):  # one per distinct agent name, not per row
            match = _AGENT_NAME.match(str(name))
            if match is None:
                raise ValueError(
                    f"{metric}: agent name {name!r} is not of the form 'agent_<number>'"
                )
            numbers[i] = int(match.group(1))
        self.agent_number = numbers[agent_code]
        span = int(self.agent_number.max()) + 1
        key = self.run_code * span + self.agent_number
        agent_keys, self.agent_code, _ = _compact(key)
        self.agent_run = agent_keys // span
        self.agent_num = agent_keys % span
        self._agent_span = span
        self._agent_keys = agent_keys
        self.num_agents_total = len(agent_keys)
        self.agents_per_run = np.bincount(self.agent_run, minlength=self.num_runs)

        step_key = self.run_code * self.t_span + self.t
        step_keys, self.step_code, self.agents_per_step = _compact(step_key)
        self.step_run = step_keys // self.t_span
        self.step_t = step_keys % self.t_span
        self.num_steps = len(step_keys)

        cell = self.agent_code * self.t_span + self.t
        cells, _, _ = _compact(cell)
        if len(cells) < self.rows:
            dup = pd.Index(cell).duplicated()
            i = int(np.flatnonzero(dup)[0])
            raise ValueError(
                f"{metric}: more than one row for run {self.run_ids[self.run_code[i]]!r}, "
                f"agent {traces['agent'].iloc[i]!r}, t = {self.t[i]}"
            )

    # ---- columns, read once

    def floats(self, column: str) -> np.ndarray:
        _require(self.traces, self.metric, (column,))
        values = self.traces[column].to_numpy(dtype=np.float64)
        if not np.isfinite(values).all():
            i = int(np.flatnonzero(~np.isfinite(values))[0])
            raise ValueError(
                f"{self.metric}: column {column!r} must be finite, got {values[i]} at row {i}"
            )
        return values

    @cached_property
    def label(self) -> np.ndarray:
        """(rows,) label index into LABELS of the felt label."""
        _require(self.traces, self.metric, ("label",))
        code, names = pd.factorize(self.traces["label"], use_na_sentinel=True)
        codes = np.append(_LABEL_INDEX.get_indexer(names), -1)[code]  # NaN -> -1 -> error
        if (codes < 0).any():
            bad = self.traces["label"].to_numpy()[codes < 0][0]
            raise ValueError(
                f"{self.metric}: column 'label' holds {bad!r}; allowed labels are {list(LABELS)}"
            )
        return codes.astype(np.int64)

    def node(self) -> np.ndarray:
        _require(self.traces, self.metric, ("node",))
        node = self.traces["node"].to_numpy()
        if not np.issubdtype(node.dtype, np.integer) or (node < 0).any():
            raise ValueError(f"{self.metric}: column 'node' must hold non-negative integers")
        return node.astype(np.int64, copy=False)

    def global_agent(self, run: np.ndarray, number: np.ndarray, column: str) -> np.ndarray:
        """Agent codes of (run, agent number) pairs; a number not in the run is an error.

        ``run`` is overwritten (it is a temporary of the caller's).
        """
        inside = (number >= 0) & (number < self._agent_span)
        if not inside.all():
            i = int(np.flatnonzero(~inside)[0])
            raise ValueError(
                f"{self.metric}: column {column!r} names agent {int(number[i])}, which has no "
                f"rows in run {self.run_ids[run[i]]!r}"
            )
        key = run
        key *= self._agent_span
        key += number
        top = self.num_runs * self._agent_span
        if top <= 4 * len(key) + 1024:
            lookup = np.full(top, -1, dtype=np.int64)
            lookup[self._agent_keys] = np.arange(len(self._agent_keys))
            pos = lookup[key]
            ok = pos >= 0
        else:
            pos = np.searchsorted(self._agent_keys, key)
            pos = np.minimum(pos, len(self._agent_keys) - 1)
            ok = self._agent_keys[pos] == key
        if not ok.all():
            i = int(np.flatnonzero(~ok)[0])  # key is run * span + number (run overwritten)
            raise ValueError(
                f"{self.metric}: column {column!r} names agent {int(number[i])}, which has no "
                f"rows in run {self.run_ids[key[i] // self._agent_span]!r}"
            )
        return pos

    # ---- applicability

    def need_agents(self, minimum: int, why: str = "") -> None:
        short = np.flatnonzero(self.agents_per_run < minimum)
        if len(short):
            examples = ", ".join(
                f"{self.run_ids[r]!r} has {self.agents_per_run[r]}" for r in short[:3]
            )
            raise NotApplicable(
                f"{self.metric} needs at least {minimum} agents per run{why}; {examples}"
                + (f" (and {len(short) - 3} more runs)" if len(short) > 3 else "")
            )

    # ---- output frames

    def step_frame(self, **columns: np.ndarray) -> pd.DataFrame:
        frame = pd.DataFrame(
            {
                "condition": self.run_condition[self.step_run],
                "run_id": self.run_ids[self.step_run],
                "t": self.step_t,
            }
        )
        for name, values in columns.items():
            frame[name] = values
        return frame

    def run_frame(self, runs: np.ndarray | None = None, **columns: np.ndarray) -> pd.DataFrame:
        runs = np.arange(self.num_runs) if runs is None else runs
        frame = pd.DataFrame({"condition": self.run_condition[runs], "run_id": self.run_ids[runs]})
        for name, values in columns.items():
            frame[name] = values
        return frame


def _lists(traces: pd.DataFrame, column: str, metric: str, dtype) -> tuple[np.ndarray, np.ndarray]:
    """Flatten a list column: (its length in every row, the elements one after another).

    The elements are a fresh array the caller may overwrite.
    """
    _require(traces, metric, (column,))
    series = traces[column]
    if isinstance(series.dtype, pd.ArrowDtype) and hasattr(series, "list"):
        lengths = series.list.len().to_numpy(dtype=np.int64, na_value=-1)
        if (lengths < 0).any():
            raise ValueError(f"{metric}: column {column!r} must hold a list in every row")
        values = series.list.flatten().to_numpy(dtype=dtype)
        return lengths, values if values.flags.writeable else values.copy()
    cells = series.to_numpy(dtype=object)
    try:
        lengths = np.fromiter(map(len, cells), dtype=np.int64, count=len(cells))
    except TypeError:
        bad = next(c for c in cells if not hasattr(c, "__len__"))
        raise ValueError(
            f"{metric}: column {column!r} must hold a list in every row (empty when nothing "
            f"was seen), got {bad!r}"
        ) from None
    total = int(lengths.sum())
    if total == 0:
        return lengths, np.empty(0, dtype=dtype)
    nonempty = cells[lengths > 0]
    if isinstance(nonempty[0], np.ndarray):
        values = np.concatenate(list(nonempty)).astype(dtype, copy=False)
    else:
        values = np.fromiter(itertools.chain.from_iterable(nonempty), dtype=dtype, count=total)
    return lengths, values


def _undefined(frame: pd.DataFrame, column: str, rule: str) -> pd.DataFrame:
    count = int(frame[column].isna().sum())
    if count:
        frame.attrs.setdefault("undefined", {})[column] = f"{count} of {len(frame)} NaN: {rule}"
    return frame


# --------------------------------------------------------------------------------------------
# per-step metrics


def _group_sum(code: np.ndarray, values: np.ndarray | None, size: int) -> np.ndarray:
    return np.bincount(code, weights=values, minlength=size)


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
    return frame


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
    return ix.step_frame(agents=ix.agents_per_step, label_entropy=_label_entropy(ix))


def _synchrony(ix: _Index) -> dict[str, np.ndarray]:
    ix.need_agents(2)
    theta = np.radians(ix.floats("angle_deg"))
    r = ix.floats("radius")
    if (r < 0).any():
        raise ValueError(f"{ix.metric}: column 'radius' must be non-negative")
    cos, sin = np.cos(theta), np.sin(theta)
    s, n = ix.step_code, ix.num_steps
    unweighted = np.hypot(_group_sum(s, cos, n), _group_sum(s, sin, n)) / ix.agents_per_step
    total_r = _group_sum(s, r, n)
    resultant = np.hypot(_group_sum(s, r * cos, n), _group_sum(s, r * sin, n))
    with np.errstate(invalid="ignore", divide="ignore"):
        weighted = np.where(total_r > 0, resultant / np.where(total_r > 0, total_r, 1), unweighted)
    # rounding may lift a perfect alignment a few ulps above 1
    return {
        "synchrony": np.minimum(unweighted, 1.0),
        "synchrony_weighted": np.minimum(weighted, 1.0),
    }


def synchrony(traces: pd.DataFrame) -> pd.DataFrame:
    r"""Circumplex synchrony: the Kuramoto order parameter of the agents' angles, per step.

    ``R(t) = |(1/n) Σ_j exp(i θ_j(t))|`` (unweighted) and
    ``R_w(t) = |Σ_j r_j(t) exp(i θ_j(t))| / Σ_j r_j(t)`` (radius-weighted: intense feelings
    count more; where every radius is 0 the weights are equal and ``R_w = R``). Both lie in
    [0, 1]: 1 when all agents feel the same direction, 0 for directions spread evenly round
    the circle. Needs at least 2 agents per run (one oscillator is trivially in phase).

    Reference: Kuramoto 1984, "Chemical Oscillations, Waves, and Turbulence", Springer
    (the order parameter); Strogatz 2000, "From Kuramoto to Crawford", Physica D 143:1-20;
    the weighted mean resultant length: Mardia & Jupp 2000, "Directional Statistics", Wiley,
    §2.4.

    Returns
    -------
    DataFrame per (run_id, t): ``condition``, ``run_id``, ``t``, ``agents``, ``synchrony``,
    ``synchrony_weighted``.
    """
    ix = _Index(traces, "synchrony")
    return ix.step_frame(agents=ix.agents_per_step, **_synchrony(ix))


def _bimodality(ix: _Index, column: str = "valence") -> np.ndarray:
    ix.need_agents(4, " (the sample kurtosis needs n > 3)")
    x = ix.floats(column)
    s, m = ix.step_code, ix.num_steps
    n = ix.agents_per_step.astype(np.float64)
    mean = _group_sum(s, x, m) / n
    d = x - mean[s]
    d2 = d * d
    m2 = _group_sum(s, d2, m) / n
    m3 = _group_sum(s, d2 * d, m) / n
    m4 = _group_sum(s, d2 * d2, m) / n
    # identical values leave only rounding in m2: treat as no spread (BC is 0/0 there)
    spread_ok = (m2 > (1e-12 * (1.0 + np.abs(mean))) ** 2) & (n > 3)
    with np.errstate(invalid="ignore", divide="ignore"):
        g1 = m3 / m2**1.5
        g2 = m4 / m2**2 - 3.0
        skew = g1 * np.sqrt(n * (n - 1)) / (n - 2)
        kurt = ((n + 1) * g2 + 6) * (n - 1) / ((n - 2) * (n - 3))
        bc = (skew**2 + 1) / (kurt + 3 * (n - 1) ** 2 / ((n - 2) * (n - 3)))
    return np.where(spread_ok, bc, np.nan)


def bimodality(traces: pd.DataFrame, column: str = "valence") -> pd.DataFrame:
    r"""Valence polarisation: Sarle's bimodality coefficient of the agents' valence per step.

    ``BC = (G1² + 1) / (G2 + 3 (n−1)² / ((n−2)(n−3)))`` with the small-sample (bias-corrected)
    sample skewness ``G1 = sqrt(n(n−1))/(n−2) · m3/m2^{3/2}`` and excess kurtosis
    ``G2 = (n−1)/((n−2)(n−3)) · ((n+1)(m4/m2² − 3) + 6)``, ``m_k = (1/n) Σ (x − x̄)^k``.
    BC lies in (0, 1]; a uniform distribution gives 5/9, a normal one 1/3, two separated
    peaks approach 1: values above 5/9 suggest bimodality. Needs at least 4 agents per run;
    a step where every agent has the same valence (m2 = 0, BC = 0/0) is NaN.

    Reference: SAS Institute 1990, "SAS/STAT User's Guide" (the coefficient, after Sarle);
    Pfister, Schwarz, Janczyk, Dale & Freeman 2013, "Good things peak in pairs: a note on the
    bimodality coefficient", Frontiers in Psychology 4:700 (the 5/9 benchmark).

    Returns
    -------
    DataFrame per (run_id, t): ``condition``, ``run_id``, ``t``, ``agents``, ``bimodality``.
    """
    ix = _Index(traces, "bimodality")
    frame = ix.step_frame(agents=ix.agents_per_step, bimodality=_bimodality(ix, column))
    return _undefined(frame, "bimodality", "every agent has the same valence (m2 = 0)")


def _edge_arrays(edges: Any, num_nodes: int, metric: str) -> tuple[np.ndarray, np.ndarray, int]:
    """Directed adjacency in CSR form (both directions, self-loops dropped)."""
    if edges is None:
        raise NotApplicable(
            f"{metric} needs the graph: pass edges=(E, 2) node pairs (provenance world.edges)"
        )
    arr = np.asarray(edges)
    if arr.size == 0:
        arr = arr.reshape(0, 2)
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{metric}: edges must be an (E, 2) integer array, got shape {arr.shape}")
    if (arr < 0).any():
        raise ValueError(f"{metric}: edges must hold non-negative node indices")
    arr = arr[arr[:, 0] != arr[:, 1]].astype(np.int64)
    size = max(num_nodes, int(arr.max()) + 1 if len(arr) else 0)
    src = np.concatenate([arr[:, 0], arr[:, 1]])
    dst = np.concatenate([arr[:, 1], arr[:, 0]])
    pair = np.unique(src * size + dst)  # duplicate edges count once
    src, dst = pair // size, pair % size
    indptr = np.zeros(size + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=size), out=indptr[1:])
    return indptr, dst, size


def _positions(sorted_keys: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Index of each query in ``sorted_keys`` (unique, ascending), -1 where absent."""
    top = int(sorted_keys[-1]) + 1 if len(sorted_keys) else 0
    if top <= 4 * (len(query) + len(sorted_keys)) + 1024:
        lookup = np.full(top + 1, -1, dtype=np.int64)
        lookup[sorted_keys] = np.arange(len(sorted_keys))
        return lookup[np.minimum(query, top)]  # query >= top -> the -1 sentinel
    pos = np.minimum(np.searchsorted(sorted_keys, query), len(sorted_keys) - 1)
    return np.where(sorted_keys[pos] == query, pos, -1)


def _assortativity(ix: _Index, edges: Any) -> dict[str, np.ndarray]:
    ix.need_agents(2)
    node = ix.node()
    indptr, dst, size = _edge_arrays(edges, int(node.max()) + 1, ix.metric)
    m = ix.num_steps

    # occupied (step, node) cells with their label histograms, (C,) and (C, K)
    cells, cell_of, occupancy = _compact(ix.step_code * size + node)
    num_cells = len(cells)
    hist = np.bincount(cell_of * K + ix.label, minlength=num_cells * K).reshape(num_cells, K)
    by_label = np.ascontiguousarray(hist.T, dtype=np.float64)  # (K, C): contiguous gathers
    cell_step, cell_node = cells // size, cells % size

    # every occupied cell meets the occupied cells on adjacent nodes at the same step
    degree = indptr[cell_node + 1] - indptr[cell_node]
    source = np.repeat(np.arange(num_cells), degree)
    offset = np.arange(len(source)) - np.repeat(np.cumsum(degree) - degree, degree)
    neighbour = dst[np.repeat(indptr[cell_node], degree) + offset]
    target = _positions(cells, cell_step[source] * size + neighbour)
    hit = target >= 0
    source, target = source[hit], target[hit]

    # an agent's pairs: the others on its node plus everyone on adjacent nodes
    near = np.bincount(source, weights=occupancy[target], minlength=num_cells)
    agent_degree = occupancy - 1 + near
    ends = np.bincount(cell_step, weights=occupancy * agent_degree, minlength=m)
    same_label = np.zeros(len(source))
    for a in range(K):  # Σ_a hist[c, a] · hist[c', a] over adjacent occupied cells
        same_label += by_label[a][source] * by_label[a][target]
    diagonal = np.bincount(
        cell_step, weights=(hist * (hist - 1)).sum(axis=1), minlength=m
    ) + np.bincount(cell_step[source], weights=same_label, minlength=m)
    row = np.empty((m, K))
    for a in range(K):  # a_a ∝ Σ over agents of label a of their degree
        row[:, a] = np.bincount(cell_step, weights=by_label[a] * agent_degree, minlength=m)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = row / ends[:, None]
        expected = (share * share).sum(axis=1)
        r = (diagonal / ends - expected) / (1.0 - expected)
    # one label among the pairs' ends (expected = 1) or no pair: r is 0/0
    defined = (ends > 0) & (1.0 - expected > 1e-12)
    return {
        "pairs": (ends / 2).round().astype(np.int64),
        "assortativity": np.where(defined, r, np.nan),
    }


def assortativity(traces: pd.DataFrame, edges: Any = None) -> pd.DataFrame:
    r"""Label assortativity per step: do agents on the same or neighbouring nodes feel alike?

    At each step, agents i ≠ j form a pair when they stand on the same node or on nodes joined
    by an edge. ``e_ab`` is the fraction of (ordered) pair ends with labels (a, b), each pair
    counted both ways, ``a_a = Σ_b e_ab``, and Newman's coefficient is
    ``r = (Σ_a e_aa − Σ_a a_a²) / (1 − Σ_a a_a²)``: 1 when pairs always share a label, 0 when
    labels mix as by chance, negative when neighbours differ. Computed from node × label
    counts without listing the pairs: ``Σ_b e_ab ∝ Σ_{i: label a} deg_i`` and
    ``Σ_a e_aa ∝ Σ_i #{neighbours of i with i's label}``. NaN (with ``pairs`` beside it) at a
    step with no pair or with one label among all pair ends (r = 0/0). Needs at least 2
    agents per run and the graph's ``edges``.

    Reference: Newman 2003, "Mixing patterns in networks", Physical Review E 67:026126, eq. 2
    (networkx's ``attribute_assortativity_coefficient`` computes the same on an explicit graph).

    Parameters
    ----------
    edges : array (E, 2) of int
        The world graph's edges over the trace's node indices (self-loops ignored).

    Returns
    -------
    DataFrame per (run_id, t): ``condition``, ``run_id``, ``t``, ``agents``, ``pairs``
    (unordered), ``assortativity``.
    """
    ix = _Index(traces, "assortativity")
    frame = ix.step_frame(agents=ix.agents_per_step, **_assortativity(ix, edges))
    return _undefined(frame, "assortativity", "no neighbouring pair, or one label among pairs")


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
    return frame


# --------------------------------------------------------------------------------------------
# intervals over seeds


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


def _measure_ranges() -> dict[str, tuple[float, float]]:
    shares = ("share", "final", "last")
    ranges = {f"{kind}_{label}": (0.0, 1.0) for kind in shares for label in LABELS}
    for name in ("success_rate", "group_found", "group_success"):
        ranges[name] = (0.0, 1.0)
    for name in ("final_valence", "final_arousal"):
        ranges[name] = (-1.0, 1.0)
    for name in ("time_to_find", "group_time_to_find", "time_to_find_finders"):
        ranges[name] = (0.0, np.inf)  # a step count; the run length T bounds it too
    return ranges


MEASURE_RANGES: dict[str, tuple[float, float]] = _measure_ranges()
"""The values a summarised measure can take: proportions in [0, 1], valence and arousal in
[−1, 1], times to find at least 0. :func:`summarise` clips its intervals to them."""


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
    half = student_t_quantile(np.full(len(n), (1 + level) / 2), n - 1) * stats["sd"] / np.sqrt(n)
    low = stats["measure"].map(lambda m: ranges.get(m, (-np.inf, np.inf))[0]).astype(float)
    high = stats["measure"].map(lambda m: ranges.get(m, (-np.inf, np.inf))[1]).astype(float)
    stats["ci_low"] = np.maximum(stats["mean"] - half, low)
    stats["ci_high"] = np.minimum(stats["mean"] + half, high)
    return _undefined(stats, "ci_low", "fewer than 2 seeds (no spread to estimate)")


# --------------------------------------------------------------------------------------------
# pairs: lagged cross-correlation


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
    ok = (n >= 3) & (sxx > tol) & (syy > tol)
    return np.where(ok, np.clip(r, -1.0, 1.0), np.nan), n


def _seen_pairs(ix: _Index, max_pairs: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pairs that saw each other, most sightings first, at most ``max_pairs`` per run."""
    lengths, sender = _lists(ix.traces, "seen_agents", ix.metric, np.int64)
    # few large temporaries, reused in place: fresh pages cost more than the arithmetic
    other = ix.global_agent(np.repeat(ix.run_code, lengths), sender, "seen_agents")
    del sender
    observer = np.repeat(ix.agent_code, lengths)
    size = ix.num_agents_total
    low = np.minimum(observer, other)
    np.maximum(observer, other, out=other)
    del observer
    low *= size
    low += other  # the unordered pair's key: min * size + max
    del other
    if size * size <= 4 * len(low) + 1024:
        counts = np.bincount(low, minlength=size * size)
        keys = np.flatnonzero(counts)
        sightings = counts[keys]
    else:
        keys, sightings = np.unique(low, return_counts=True)
    a, b = keys // size, keys % size
    keep = a != b  # an agent listed as seeing itself is no pair
    a, b, sightings = a[keep], b[keep], sightings[keep]
    if len(a) == 0:
        raise NotApplicable(f"{ix.metric} needs agents that saw each other; seen_agents is empty")
    prun = ix.agent_run[a]
    order = np.lexsort((b, a, -sightings, prun))
    a, b, sightings, prun = a[order], b[order], sightings[order], prun[order]
    rank = np.arange(len(a)) - np.searchsorted(prun, prun, side="left")
    keep = rank < max_pairs
    return a[keep], b[keep], sightings[keep]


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
    ``n``) where fewer than 3 steps overlap or a series is constant there.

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


# --------------------------------------------------------------------------------------------
# runs: contagion and empathic accuracy


def _run_keys(ix: _Index) -> pd.DataFrame:
    """Per run: condition, run_id and, where the table has them, scenario, cell and seed."""
    first = np.zeros(ix.num_runs, dtype=np.int64)
    first[ix.run_code[::-1]] = np.arange(ix.rows)[::-1]
    frame = ix.run_frame()
    for column in ("scenario", "cell", "seed"):
        if column in ix.traces.columns:
            frame[column] = ix.traces[column].to_numpy()[first]
    return frame


def _not_applicable_runs(
    frame: pd.DataFrame, ok: np.ndarray, metric: str, why: str
) -> pd.DataFrame:
    if not ok.any():
        raise NotApplicable(f"{metric} needs {why}; no run has any")
    out = frame[ok].reset_index(drop=True)
    skipped = frame.loc[~ok, "run_id"].tolist()
    out.attrs["not_applicable"] = {r: f"{metric} needs {why}" for r in skipped}
    return out


def contagion(traces: pd.DataFrame) -> pd.DataFrame:
    r"""Contagion as excess adoption of a seen label, per run, pooled over labels.

    Agent i adopts ℓ at t when its felt label at t is ℓ and ℓ is among its ``seen_labels``
    at t (the senders' displays from t − 1). Over all (agent, t, ℓ) of a run,
    ``p_seen = P(label = ℓ | ℓ seen)`` and ``p_unseen = P(label = ℓ | ℓ not seen)`` and the
    excess is ``p_seen − p_unseen`` (a label seen by several senders counts once per row;
    rows where nothing was seen add 8 unseen labels). Under "copy one seen label with
    probability s, else a uniform label", with d distinct labels seen in every row, the
    excess is exactly s/d (s when one label is seen). Independent labels give 0 — up to a
    common cause (everyone alert while no one has found anything), which is why
    :func:`contagion_vs_baseline` pairs it with the baseline condition. Runs where no label
    was ever seen are left out (``attrs["not_applicable"]``).

    Reference: excess (relative) adoption over baseline exposure, as in Christakis & Fowler
    2007, "The spread of obesity in a large social network over 32 years", NEJM 357:370-379,
    and Aral, Muchnik & Sundararajan 2009, "Distinguishing influence-based contagion from
    homophily-driven diffusion in dynamic networks", PNAS 106:21544-21549.

    Returns
    -------
    DataFrame per run: ``condition``, ``run_id`` (``scenario``, ``cell``, ``seed`` where
    present), ``rows``, ``seen`` (row-label pairs seen), ``adopted_seen``, ``unseen``,
    ``adopted_unseen``, ``p_seen``, ``p_unseen``, ``excess``.
    """
    ix = _Index(traces, "contagion")
    ix.need_agents(2)
    label = ix.label
    lengths, seen = _lists(traces, "seen_labels", "contagion", np.int64)
    if len(seen) and (seen.min() < 0 or seen.max() >= K):
        bad = seen[(seen < 0) | (seen >= K)][0]
        raise ValueError(f"contagion: seen_labels holds {bad}; label indices are 0..{K - 1}")
    bits = np.zeros(ix.rows, dtype=np.int64)  # bit l set: label l seen in this row
    nonempty = lengths > 0
    if len(seen):
        starts = (np.cumsum(lengths) - lengths)[nonempty]
        np.left_shift(1, seen, out=seen)
        bits[nonempty] = np.bitwise_or.reduceat(seen, starts)
    distinct = np.bitwise_count(bits).astype(np.int64)
    adopted = (np.right_shift(bits, label) & 1).astype(np.int64)
    r, m = ix.run_code, ix.num_runs
    count = np.bincount(r, minlength=m)
    n_seen = np.bincount(r, weights=distinct, minlength=m)
    a_seen = np.bincount(r, weights=adopted, minlength=m)
    n_unseen = K * count - n_seen
    a_unseen = count - a_seen
    frame = _run_keys(ix)
    with np.errstate(invalid="ignore", divide="ignore"):
        p_seen, p_unseen = a_seen / n_seen, a_unseen / n_unseen
    frame = frame.assign(
        rows=count,
        seen=n_seen.astype(np.int64),
        adopted_seen=a_seen.astype(np.int64),
        unseen=n_unseen.astype(np.int64),
        adopted_unseen=a_unseen.astype(np.int64),
        p_seen=p_seen,
        p_unseen=p_unseen,
        excess=p_seen - p_unseen,
    )
    return _not_applicable_runs(frame, n_seen > 0, "contagion", "seen labels (seen_labels)")


def contagion_paired(traces: pd.DataFrame, baseline: str = BASELINE) -> pd.DataFrame:
    r"""Excess adoption of each condition minus the baseline condition's, seed by seed.

    ``Δ_s = excess(condition, s) − excess(baseline, s)`` for every seed s run under both, in
    the same experiment (``scenario``, and ``cell`` in a sweep). Common causes that align
    labels without anyone reading anyone (the baseline sees labels but ignores them) cancel
    in Δ; what remains is contagion.

    Reference: the paired (matched) design of a treatment/control comparison at equal random
    seeds (common random numbers): Law 2015, "Simulation Modeling and Analysis", 5th ed.,
    McGraw-Hill, §11.2.

    Returns
    -------
    DataFrame per (condition, seed): ``condition``, ``baseline``, ``scenario``, [``cell``],
    ``seed``, ``run_id``, ``baseline_run_id``, ``excess``, ``baseline_excess``,
    ``difference``.
    """
    per_run = contagion(traces)
    if "seed" not in per_run.columns:
        raise NotApplicable("contagion_paired needs the 'seed' column to pair runs")
    conditions = per_run["condition"].unique().tolist()
    if baseline not in conditions:
        raise NotApplicable(
            f"contagion_paired needs a {baseline!r} condition; the table has {conditions}"
        )
    keys = [c for c in ("scenario", "cell", "seed") if c in per_run.columns]
    base = per_run[per_run["condition"] == baseline][[*keys, "run_id", "excess"]]
    if base.duplicated(keys).any():
        raise ValueError(f"contagion_paired: more than one {baseline!r} run for some {keys}")
    base = base.rename(columns={"run_id": "baseline_run_id", "excess": "baseline_excess"})
    others = per_run[per_run["condition"] != baseline][["condition", *keys, "run_id", "excess"]]
    if others.empty:
        raise NotApplicable(f"contagion_paired needs a condition besides {baseline!r}")
    paired = others.merge(base, on=keys, how="inner")
    if paired.empty:
        raise NotApplicable(
            f"contagion_paired: no seed was run under both {baseline!r} and another condition"
        )
    paired.insert(1, "baseline", baseline)
    paired["difference"] = paired["excess"] - paired["baseline_excess"]
    unmatched = len(others) - len(paired)
    if unmatched:
        paired.attrs["not_applicable"] = {
            "unpaired runs": f"{unmatched} runs have no {baseline!r} run at the same seed"
        }
    columns = [
        "condition",
        "baseline",
        *keys,
        "run_id",
        "baseline_run_id",
        "excess",
        "baseline_excess",
        "difference",
    ]
    return paired[columns].reset_index(drop=True)


def contagion_vs_baseline(traces: pd.DataFrame, baseline: str = BASELINE) -> pd.DataFrame:
    r"""Contagion beyond a common cause: the mean paired difference with a 95% t interval.

    ``mean_s Δ_s ± t_{0.975, n−1} sd(Δ) / sqrt(n)`` over the n seeds of
    :func:`contagion_paired`; also the conditions' own mean excesses.

    Reference: Student 1908, Biometrika 6:1-25 (paired t interval).

    Returns
    -------
    DataFrame per condition (and cell): ``condition``, ``baseline``, [``cell``], ``measure``
    (``difference``, ``excess``, ``baseline_excess``), ``n``, ``mean``, ``sd``, ``ci_low``,
    ``ci_high``.
    """
    paired = contagion_paired(traces, baseline)
    by = [c for c in ("condition", "baseline", "cell") if c in paired.columns]
    return summarise(paired, ["difference", "excess", "baseline_excess"], by=by)


def empathic_accuracy(traces: pd.DataFrame) -> pd.DataFrame:
    r"""Empathic accuracy of theory-of-mind agents: how well they predicted the labels seen.

    Over every label an agent saw in a run, with ``p`` its predicted probability of that
    label before the update (``seen_label_prob``):
    ``accuracy = mean p`` against chance ``1/K = 1/8`` (``excess_accuracy = accuracy − 1/8``)
    and the mean log score ``mean ln p`` against ``ln(1/8)``. Entries that are NaN (observer
    without ToM) are skipped; runs with none left are not applicable (``attrs``).

    Reference: Ickes 1997, "Empathic Accuracy", Guilford (the construct); the logarithmic
    scoring rule: Good 1952, "Rational decisions", J. Royal Statistical Society B 14:107-114;
    Gneiting & Raftery 2007, "Strictly proper scoring rules, prediction, and estimation",
    JASA 102:359-378.

    Returns
    -------
    DataFrame per run: ``condition``, ``run_id`` (``scenario``, ``cell``, ``seed`` where
    present), ``labels_scored``, ``accuracy``, ``chance``, ``excess_accuracy``,
    ``log_score``, ``chance_log_score``.
    """
    ix = _Index(traces, "empathic_accuracy")
    ix.need_agents(2)
    lengths, prob = _lists(traces, "seen_label_prob", "empathic_accuracy", np.float64)
    scored = np.isfinite(prob)
    everything = bool(scored.all())  # skip the masked copies in the usual all-ToM case
    p = prob if everything else prob[scored]
    if len(p) and (p.min() < 0 or p.max() > 1):
        raise ValueError("empathic_accuracy: seen_label_prob must lie in [0, 1]")
    m = ix.num_runs
    run = np.repeat(ix.run_code, lengths)
    run = run if everything else run[scored]
    n = np.bincount(run, minlength=m)
    with np.errstate(divide="ignore", invalid="ignore"):
        accuracy = np.bincount(run, weights=p, minlength=m) / n
        log_score = np.bincount(run, weights=np.log(p), minlength=m) / n
    frame = _run_keys(ix).assign(
        labels_scored=n,
        accuracy=accuracy,
        chance=CHANCE,
        excess_accuracy=accuracy - CHANCE,
        log_score=log_score,
        chance_log_score=math.log(CHANCE),
    )
    return _not_applicable_runs(
        frame, n > 0, "empathic_accuracy", "theory-of-mind predictions (seen_label_prob)"
    )


# --------------------------------------------------------------------------------------------
# task outcomes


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
    return _agent_outcomes(_Index(traces, "agent_outcomes"))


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
    r"""Task outcomes per condition, each the mean over seeds (runs) with a t interval.

    The measures of :func:`run_outcomes` (``group_found`` as a 0/1 success of the group),
    summarised by :func:`summarise`: ``mean ± t_{0.975, n−1} sd / sqrt(n)`` over the n runs.
    ``time_to_find`` and ``group_time_to_find`` are censored at T, so every run counts;
    ``time_to_find_finders`` averages over the runs where someone found the object (``n``
    says how many) and is absent where no run did.

    Reference: Student 1908, "The probable error of a mean", Biometrika 6:1-25.

    Returns
    -------
    DataFrame: ``condition`` (and ``cell`` in a sweep), ``measure``, ``n``, ``mean``, ``sd``,
    ``ci_low``, ``ci_high``.
    """
    runs = run_outcomes(traces)
    by = [c for c in ("condition", "cell") if c in runs.columns]
    return summarise(runs, OUTCOME_MEASURES, by=by, level=level)


# --------------------------------------------------------------------------------------------
# the registry


@dataclass(frozen=True)
class Metric:
    """A named reporter: ``function(traces, ...) -> DataFrame`` and what it means.

    ``per`` is the unit of the result's rows: ``"step"`` (run, t), ``"agent"``, ``"run"``,
    ``"pair"`` (two agents of a run) or ``"condition"``. ``needs_edges``: the function takes
    the graph as ``edges=``. Calling the Metric passes ``edges`` only to those that take it.
    """

    function: Callable[..., pd.DataFrame]
    description: str
    formula: str
    reference: str
    per: str
    needs_edges: bool = False

    def __post_init__(self) -> None:
        if self.per not in ("step", "agent", "run", "pair", "condition"):
            raise ValueError(f"Metric.per must be step/agent/run/pair/condition, got {self.per!r}")

    def __call__(self, traces: pd.DataFrame, edges: Any = None, **options: Any) -> pd.DataFrame:
        if self.needs_edges:
            return self.function(traces, edges=edges, **options)
        return self.function(traces, **options)


METRICS: dict[str, Metric] = {
    "centroid": Metric(
        centroid,
        "Group centroid of (valence, arousal)",
        "V̄(t) = (1/n) Σ_i V_i(t),  Ā(t) = (1/n) Σ_i A_i(t)",
        "Bachi 1963, Papers of the Regional Science Association 10:83-132",
        "step",
    ),
    "spread": Metric(
        spread,
        "Root-mean-square distance of the agents' points from the centroid",
        "sqrt((1/n) Σ_i [(V_i − V̄)² + (A_i − Ā)²])",
        "Bachi 1963, Papers of the Regional Science Association 10:83-132",
        "step",
    ),
    "label_occupancy": Metric(
        label_occupancy,
        "How many agents feel each label",
        "count_ℓ(t) = #{i : label_i(t) = ℓ},  fraction_ℓ(t) = count_ℓ(t) / n",
        "Russell 1980, J. Personality and Social Psychology 39:1161-1178",
        "step",
    ),
    "label_entropy": Metric(
        label_entropy,
        "Normalised entropy of the label occupancy (0 = one label, 1 = even)",
        "H(t) = −Σ_ℓ p_ℓ ln p_ℓ / ln 8",
        "Shannon 1948, Bell System Technical Journal 27:379-423; Pielou 1966, "
        "J. Theoretical Biology 13:131-144",
        "step",
    ),
    "synchrony": Metric(
        synchrony,
        "Kuramoto order parameter of the agents' circumplex angles",
        "R = |(1/n) Σ_j e^{iθ_j}|,  R_w = |Σ_j r_j e^{iθ_j}| / Σ_j r_j",
        "Kuramoto 1984, Chemical Oscillations, Waves, and Turbulence; Strogatz 2000, "
        "Physica D 143:1-20; Mardia & Jupp 2000, Directional Statistics §2.4",
        "step",
    ),
    "bimodality": Metric(
        bimodality,
        "Sarle's bimodality coefficient of valence (> 5/9 suggests two camps)",
        "BC = (G1² + 1) / (G2 + 3(n−1)²/((n−2)(n−3))), G1, G2 bias-corrected skewness and "
        "excess kurtosis",
        "SAS Institute 1990, SAS/STAT User's Guide; Pfister et al. 2013, Frontiers in "
        "Psychology 4:700",
        "step",
    ),
    "assortativity": Metric(
        assortativity,
        "Newman's label assortativity of agents on the same or adjacent nodes",
        "r = (Σ_a e_aa − Σ_a a_a²) / (1 − Σ_a a_a²)",
        "Newman 2003, Physical Review E 67:026126",
        "step",
        needs_edges=True,
    ),
    "cross_correlation": Metric(
        cross_correlation,
        "Lagged cross-correlation of valence and arousal of pairs that met",
        "ρ_ab(k) = corr_t(x_a(t), x_b(t + k)),  |k| ≤ 10",
        "Box, Jenkins & Reinsel 2008, Time Series Analysis §11.1",
        "pair",
    ),
    "lead_lag": Metric(
        lead_lag,
        "The lag of peak cross-correlation: k > 0 means agent_a leads agent_b",
        "k* = argmax_k ρ_ab(k)",
        "Boker et al. 2002, Psychological Methods 7:338-355",
        "pair",
    ),
    "contagion": Metric(
        contagion,
        "Excess adoption of a seen label, pooled over labels",
        "P(label = ℓ | ℓ seen) − P(label = ℓ | ℓ not seen)",
        "Christakis & Fowler 2007, NEJM 357:370-379; Aral et al. 2009, PNAS 106:21544-21549",
        "run",
    ),
    "contagion_paired": Metric(
        contagion_paired,
        "Excess adoption minus the baseline condition's, seed by seed",
        "Δ_s = excess(condition, s) − excess(baseline, s)",
        "Law 2015, Simulation Modeling and Analysis §11.2 (common random numbers)",
        "run",
    ),
    "contagion_vs_baseline": Metric(
        contagion_vs_baseline,
        "Mean paired excess-adoption difference with a 95% t interval",
        "mean Δ ± t_{0.975,n−1} sd(Δ)/√n",
        "Student 1908, Biometrika 6:1-25",
        "condition",
    ),
    "empathic_accuracy": Metric(
        empathic_accuracy,
        "Mean predicted probability of the labels actually seen (ToM)",
        "mean p vs 1/8;  mean ln p vs ln(1/8)",
        "Ickes 1997, Empathic Accuracy; Gneiting & Raftery 2007, JASA 102:359-378",
        "run",
    ),
    "agent_outcomes": Metric(
        agent_outcomes,
        "Each agent's first find (censored at its T rows) and final feeling",
        "time_to_find = min{t : found(t)}, T if never found",
        "—",
        "agent",
    ),
    "run_outcomes": Metric(
        run_outcomes,
        "Success rate, time to first find (agents, group), final feeling",
        "success = finders / agents;  group time = min_i time_to_find_i (censored at T)",
        "—",
        "run",
    ),
    "task_outcomes": Metric(
        task_outcomes,
        "Task outcomes per condition with 95% t intervals over seeds",
        "mean ± t_{0.975,n−1} sd/√n",
        "Student 1908, Biometrika 6:1-25",
        "condition",
    ),
}
"""Every metric by name (Mesa DataCollector style); call ``METRICS[name](traces, edges)``."""
