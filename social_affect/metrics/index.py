"""The shared index of a trace table: integer codes, input checks, output helpers.

Every metric reads its table through :class:`_Index` (runs, steps (run, t) and agents
(run, agent) as integer codes, built once) and reports with the helpers here, so the
applicability and missing-value rules of :mod:`social_affect.metrics` live in one place.
"""

from __future__ import annotations

import contextlib
import functools
import inspect
import itertools
import re
from collections.abc import Callable, Iterator, Sequence
from contextvars import ContextVar
from typing import Any

import numpy as np
import pandas as pd

from ..emotion import LABELS, ORIGIN_LABEL, ORIGIN_RADIUS
from .columns import _arrow_lists, _compact, _content_key, _factorize, _has_duplicates

K: int = len(LABELS)
CHANCE: float = 1.0 / K
"""Chance probability of one label (``1/K``)."""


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


_SHARED: ContextVar[dict | None] = ContextVar("shared_index", default=None)


@contextlib.contextmanager
def shared_index() -> Iterator[None]:
    """Within this block, metrics called on the same table share one index of it.

    The index (the integer codes of runs, steps and agents, the checked ``t``, label and
    float columns and the flattened ``seen_*`` lists) is then built by the first metric
    called on a table and reused by every later one on that same object, instead of each
    metric factorising the string columns and flattening the lists again. The tables must
    not be modified inside the block (the index would no longer match them); results are
    the same as without the block. Each table is held until the block ends.

    Examples
    --------
    >>> with shared_index():  # doctest: +SKIP
    ...     tables = {name: m.function(traces) for name, m in METRICS.items()}
    """
    token = _SHARED.set({})
    try:
        yield
    finally:
        _SHARED.reset(token)


def _arg_key(value: Any) -> Any:
    """A memo key for an argument: the value if hashable, else its id (kept alive beside)."""
    try:
        hash(value)
    except TypeError:
        return ("id", id(value))
    return value


def _frozen(result: Any) -> Any:
    """Arrays in a memoised result made read-only, so no caller can change the memo."""
    if isinstance(result, np.ndarray):
        result.flags.writeable = False
    elif isinstance(result, dict | tuple):
        for value in result.values() if isinstance(result, dict) else result:
            _frozen(value)
    return result


def _copied(result: Any) -> Any:
    return result.copy(deep=True) if isinstance(result, pd.DataFrame) else result


def reused(function: Callable) -> Callable:
    """A metric whose result, inside :func:`shared_index`, is computed once per table and
    arguments: a repeated call (e.g. :func:`lead_lag` calling :func:`cross_correlation`)
    gets a copy of the first call's frame. The arguments are matched by value after
    binding them to the signature, defaults filled in, so ``f(t)``, ``f(t, 10)`` and
    ``f(t, max_lag=10)`` are one call. Outside the block it is the plain function."""

    signature = inspect.signature(function)

    @functools.wraps(function)
    def wrapper(traces, *args, **kwargs):
        shared = _SHARED.get()
        if shared is None:
            return function(traces, *args, **kwargs)
        try:  # one key however the arguments are passed (positionally, by name, defaults)
            bound = signature.bind(traces, *args, **kwargs)
        except TypeError:  # let the function itself report the bad call
            return function(traces, *args, **kwargs)
        bound.apply_defaults()
        key = (
            function.__qualname__,
            id(traces),
            tuple((k, _arg_key(v)) for k, v in list(bound.arguments.items())[1:]),
        )
        if key not in shared:
            shared[key] = ((traces, args, kwargs), function(traces, *args, **kwargs))
        return _copied(shared[key][1])

    return wrapper


def per_index(function: Callable) -> Callable:
    """A private per-step computation ``f(ix, *args)`` done once per shared index (see
    :func:`shared_index`; e.g. :func:`~.steps.step_metrics` after :func:`~.sync.synchrony`).
    Its arrays are returned read-only."""

    @functools.wraps(function)
    def wrapper(ix: _Index, *args):
        key = (function.__qualname__, tuple(_arg_key(a) for a in args))
        if key not in ix._memo:
            ix._memo[key] = (args, _frozen(function(ix, *args)))
        return _copied(ix._memo[key][1])

    return wrapper


class _Index:
    """Integer codes shared by every metric: runs, steps (run, t) and agents (run, agent).

    Steps are ordered by run (in order of first appearance) then ``t``; agents by run then
    agent number. Inside :func:`shared_index`, one table's index is built once and copied
    (the arrays shared, ``metric`` set per call) for each later metric.
    """

    def __init__(self, traces: pd.DataFrame, metric: str):
        shared = _SHARED.get()
        if shared is not None and id(traces) in shared:
            kept, index = shared[id(traces)]
            if kept is traces:  # the table is held by the memo, so its id is not reused
                self.__dict__.update(index.__dict__)
                self.metric = metric
                return
        self._build(traces, metric)
        self._memo: dict = {}  # columns read once, shared by the copies of this index
        if shared is not None:
            shared[id(traces)] = (traces, self)

    def _build(self, traces: pd.DataFrame, metric: str) -> None:
        _require(traces, metric, ("run_id", "agent", "t"))
        if "condition" not in traces.columns and "scenario" not in traces.columns:
            raise ValueError(f"{metric} needs a 'condition' or a 'scenario' column")
        self.traces = traces
        self.metric = metric
        self.rows = len(traces)
        run_code, runs = _factorize(traces["run_id"])
        if (run_code < 0).any():
            raise ValueError(f"{metric}: column 'run_id' holds missing values")
        self.run_code = run_code.astype(np.int64, copy=False)
        del run_code
        self.run_ids = np.asarray(runs, dtype=object)
        self.num_runs = len(runs)

        t = traces["t"].to_numpy()
        if not np.issubdtype(t.dtype, np.integer) or (t < 0).any():
            raise ValueError(f"{metric}: column 't' must hold non-negative integers")
        self.t = t.astype(np.int64, copy=False)
        self.t_span = int(self.t.max()) + 1

        condition = traces["condition" if "condition" in traces.columns else "scenario"]
        cond_code, conds = _factorize(condition)
        if (cond_code < 0).any():
            raise ValueError(f"{metric}: the condition column holds missing values")
        first = np.full(self.num_runs, -1, dtype=np.int64)
        first[self.run_code[::-1]] = cond_code[::-1]  # the last write is a run's first row
        mixed = first[self.run_code] != cond_code
        del cond_code  # row-sized temporaries go as soon as they are used: the peak is theirs
        if mixed.any():
            bad = self.run_ids[np.unique(self.run_code[mixed])]
            raise ValueError(f"{metric}: runs {list(bad[:5])} have more than one condition")
        del mixed
        self.run_condition = np.asarray(conds, dtype=object)[first]

        agent_code, names = _factorize(traces["agent"])
        numbers = np.empty(len(names), dtype=np.int64)
        for i, name in enumerate(names):  # one per distinct agent name, not per row
            match = _AGENT_NAME.match(str(name))
            if match is None:
                raise ValueError(
                    f"{metric}: agent name {name!r} is not of the form 'agent_<number>'"
                )
            numbers[i] = int(match.group(1))
        number = numbers[agent_code]
        del agent_code
        span = int(number.max()) + 1
        key = self.run_code * span
        key += number
        del number
        agent_keys, self.agent_code, _ = _compact(key)
        del key
        self.agent_run = agent_keys // span
        self.agent_num = agent_keys % span
        self._agent_span = span
        self._agent_keys = agent_keys
        self.num_agents_total = len(agent_keys)
        self.agents_per_run = np.bincount(self.agent_run, minlength=self.num_runs)

        cell = self.agent_code * self.t_span
        cell += self.t
        if _has_duplicates(cell):
            dup = pd.Index(cell).duplicated()
            i = int(np.flatnonzero(dup)[0])
            raise ValueError(
                f"{metric}: more than one row for run {self.run_ids[self.run_code[i]]!r}, "
                f"agent {traces['agent'].iloc[i]!r}, t = {self.t[i]}"
            )

    # ---- steps (run, t), coded on first use: a table read only per run never holds them

    def _steps(self) -> dict[str, Any]:
        if "steps" not in self._memo:
            step_key = self.run_code * self.t_span
            step_key += self.t
            step_keys, step_code, agents_per_step = _compact(step_key)
            del step_key
            self._memo["steps"] = {
                "step_code": step_code,
                "agents_per_step": agents_per_step,
                "step_run": step_keys // self.t_span,
                "step_t": step_keys % self.t_span,
                "num_steps": len(step_keys),
            }
        return self._memo["steps"]

    @property
    def step_code(self) -> np.ndarray:
        """(rows,) each row's step: steps ordered by run (first appearance), then t."""
        return self._steps()["step_code"]

    @property
    def agents_per_step(self) -> np.ndarray:
        """(steps,) rows (agents present) per step."""
        return self._steps()["agents_per_step"]

    @property
    def step_run(self) -> np.ndarray:
        """(steps,) each step's run code."""
        return self._steps()["step_run"]

    @property
    def step_t(self) -> np.ndarray:
        """(steps,) each step's t."""
        return self._steps()["step_t"]

    @property
    def num_steps(self) -> int:
        return self._steps()["num_steps"]

    # ---- columns, read once

    def floats(self, column: str) -> np.ndarray:
        """(rows,) the column as float64, checked finite (read-only: shared between metrics)."""
        key = ("floats", column)
        if key not in self._memo:
            _require(self.traces, self.metric, (column,))
            values = self.traces[column].to_numpy(dtype=np.float64)
            if not np.isfinite(values).all():
                i = int(np.flatnonzero(~np.isfinite(values))[0])
                raise ValueError(
                    f"{self.metric}: column {column!r} must be finite, got {values[i]} at row {i}"
                )
            values = values.view()
            values.flags.writeable = False
            self._memo[key] = values
        return self._memo[key]

    def by_columns(self, what: Any, columns: Sequence[str], compute: Callable[[], Any]) -> Any:
        """``compute()``, once per index and, inside :func:`shared_index`, once per content
        of ``columns``: another table holding the same column buffers (a copy of this one
        with other columns relabelled, as ``DataFrame.assign`` makes) reuses the result.
        Arrays in it are read-only."""
        if what in self._memo:
            return self._memo[what]
        _require(self.traces, self.metric, columns)
        shared = _SHARED.get()
        key = None
        if shared is not None:
            parts = tuple(_content_key(self.traces[c]) for c in columns)
            if all(part is not None for part in parts):
                key = ("columns", what, parts)
        if key is not None and key in shared:
            result = shared[key][1]
        else:
            result = _frozen(compute())
            if key is not None:  # the columns are held, so their buffers are not reused
                shared[key] = ([self.traces[c] for c in columns], result)
        self._memo[what] = result
        return result

    @property
    def label(self) -> np.ndarray:
        """(rows,) label index into LABELS of the felt label (read-only)."""
        return self.by_columns("label", ("label",), self._label)

    def lists(self, column: str, dtype, copy: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """:func:`_lists` of a column of this table, flattened once: (lengths, a fresh copy
        of the elements the caller may overwrite; with ``copy=False`` the shared read-only
        elements, which for an Arrow list column are its buffer, no copy at all)."""
        key = ("lists", column, np.dtype(dtype).str)
        if key not in self._memo:

            def flatten() -> tuple[np.ndarray, np.ndarray]:
                lengths, values = _lists(self.traces, column, self.metric, dtype, fresh=False)
                for other in self._memo.get("lengths", []):  # seen_* lists run in parallel:
                    if other is lengths or np.array_equal(other, lengths):  # hold them once
                        return other, values
                self._memo.setdefault("lengths", []).append(lengths)
                return lengths, values

            self.by_columns(key, (column,), flatten)
        lengths, values = self._memo[key]
        return lengths, values.copy() if copy else values

    def _label(self) -> np.ndarray:
        _require(self.traces, self.metric, ("label",))
        code, names = _factorize(self.traces["label"])
        codes = np.append(_LABEL_INDEX.get_indexer(names), -1)[code]  # NaN -> -1 -> error
        if (codes < 0).any():
            bad = self.traces["label"].to_numpy()[codes < 0][0]
            raise ValueError(
                f"{self.metric}: column 'label' holds {bad!r}; allowed labels are {list(LABELS)}"
            )
        return codes.astype(np.int8)  # K labels fit a byte: the index holds one per row

    def node(self) -> np.ndarray:
        _require(self.traces, self.metric, ("node",))
        node = self.traces["node"].to_numpy()
        if not np.issubdtype(node.dtype, np.integer) or (node < 0).any():
            raise ValueError(f"{self.metric}: column 'node' must hold non-negative integers")
        return node.astype(np.int64, copy=False)

    def global_agent(self, run: np.ndarray | None, number: np.ndarray, column: str) -> np.ndarray:
        """Agent codes of (run, agent number) pairs; a number not in the run is an error.

        ``run`` is overwritten (it is a temporary of the caller's); None when the table has
        one run (every pair is of run 0).
        """
        inside = (number >= 0) & (number < self._agent_span)
        if not inside.all():
            i = int(np.flatnonzero(~inside)[0])
            raise ValueError(
                f"{self.metric}: column {column!r} names agent {int(number[i])}, which has no "
                f"rows in run {self.run_ids[0 if run is None else run[i]]!r}"
            )
        if run is None:
            if self.num_runs != 1:
                raise ValueError("global_agent: run is None but the table has several runs")
            key = number  # run 0: the key is the number itself (read, never written)
        else:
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


def _lists(
    traces: pd.DataFrame, column: str, metric: str, dtype, fresh: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Flatten a list column: (its length in every row, the elements one after another).

    The elements are a fresh array the caller may overwrite (with ``fresh=False``, an
    Arrow list column's elements may instead be a read-only view of its buffer).
    """
    _require(traces, metric, (column,))
    series = traces[column]
    if isinstance(series.dtype, pd.ArrowDtype) and hasattr(series, "list"):
        lengths, values = _arrow_lists(series, column, metric, dtype)
        return lengths, values if values.flags.writeable or not fresh else values.copy()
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


def _entry_blocks(ends: np.ndarray, block: int) -> list[tuple[int, int]]:
    """Row ranges [lo, hi) covering every row, each holding about ``block`` list entries
    (more where one row alone holds more); ``ends`` (rows + 1,) are the entries' offsets."""
    rows = len(ends) - 1
    cuts = np.searchsorted(ends, np.arange(0, int(ends[-1]) + block, block))
    cuts = np.unique(np.clip(np.r_[0, cuts, rows], 0, rows))
    return list(zip(cuts[:-1].tolist(), cuts[1:].tolist(), strict=True))


def _undefined(frame: pd.DataFrame, column: str, rule: str) -> pd.DataFrame:
    count = int(frame[column].isna().sum())
    if count:
        frame.attrs.setdefault("undefined", {})[column] = f"{count} of {len(frame)} NaN: {rule}"
    return frame


def _origin_note(frame: pd.DataFrame, traces: pd.DataFrame) -> pd.DataFrame:
    """Count the rows at the origin in ``attrs["origin"]``: their label is a convention.

    A point with ``radius < ORIGIN_RADIUS`` has no direction; it reads as
    :data:`~social_affect.emotion.ORIGIN_LABEL` (and angle 0) by convention, so a label or
    angle metric that counts it should say how many such rows it counted.
    """
    if "radius" in traces.columns:
        count = int((traces["radius"].to_numpy(dtype=np.float64) < ORIGIN_RADIUS).sum())
        if count:
            frame.attrs["origin"] = (
                f"{count} of {len(traces)} rows at the origin (radius < {ORIGIN_RADIUS:g}): "
                f"no direction, counted as {ORIGIN_LABEL!r} at angle 0 by convention"
            )
    return frame


def _group_sum(code: np.ndarray, values: np.ndarray | None, size: int) -> np.ndarray:
    return np.bincount(code, weights=values, minlength=size)


def _run_keys(ix: _Index) -> pd.DataFrame:
    """Per run: condition, run_id and, where the table has them, scenario, cell and seed."""
    first = np.zeros(ix.num_runs, dtype=np.int64)
    first[ix.run_code[::-1]] = np.arange(ix.rows)[::-1]
    frame = ix.run_frame()
    for column in ("scenario", "cell", "seed"):
        if column in ix.traces.columns:
            frame[column] = ix.traces[column].iloc[first].to_numpy()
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
