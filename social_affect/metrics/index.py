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


def _has_duplicates(key: np.ndarray) -> bool:
    """Whether a non-negative key occurs more than once (counting, or sorting when sparse)."""
    top = int(key.max()) + 1 if len(key) else 0
    if top <= 4 * len(key) + 1024:
        return bool(np.bincount(key, minlength=top).max(initial=0) > 1)
    return len(np.unique(key)) < len(key)


def _factorize(values: pd.Series) -> tuple[np.ndarray, Any]:
    """``pd.factorize(values, sort=False)``: codes in order of first appearance, uniques.

    An Arrow string column without missing values whose equal values stand in runs (a run's
    or an agent's rows one after another) is coded by its runs: one comparison of each row
    with the one before, then only the runs' first values are hashed. The codes and uniques
    are those of ``pd.factorize``, which codes any other column.
    """
    array = values.array
    arrow = hasattr(array, "__arrow_array__") and pd.api.types.is_string_dtype(values.dtype)
    if not arrow or len(values) < 2 or values.isna().any():
        return pd.factorize(values, sort=False)
    changed = np.asarray(array[1:] != array[:-1], dtype=bool)
    starts = np.flatnonzero(changed)
    if len(starts) > len(values) // 8:  # short runs: hashing every row is cheaper
        return pd.factorize(values, sort=False)
    starts = np.r_[0, starts + 1]
    head_codes, uniques = pd.factorize(values.iloc[starts], sort=False)
    runs = np.diff(np.r_[starts, len(values)])
    return np.repeat(head_codes.astype(np.int64, copy=False), runs), uniques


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


def _arrow_lists(
    series: pd.Series, column: str, metric: str, dtype
) -> tuple[np.ndarray, np.ndarray]:
    """An Arrow list column's lengths and elements read from its offsets and child buffers.

    One chunk gives its elements with no copy (read-only); pandas' ``.list`` accessor
    would build a Series with an index entry per element first. ``list`` and
    ``large_list`` chunks both have offsets; others go through that accessor.
    """
    chunks = series.array.__arrow_array__().chunks
    if not all(hasattr(chunk, "offsets") and hasattr(chunk, "flatten") for chunk in chunks):
        lengths = series.list.len().to_numpy(dtype=np.int64, na_value=-1)
        if (lengths < 0).any():
            raise ValueError(f"{metric}: column {column!r} must hold a list in every row")
        return lengths, series.list.flatten().to_numpy(dtype=dtype)
    if any(chunk.null_count for chunk in chunks):
        raise ValueError(f"{metric}: column {column!r} must hold a list in every row")
    lengths = np.concatenate(
        [np.diff(chunk.offsets.to_numpy()) for chunk in chunks] or [np.empty(0, np.int32)]
    ).astype(np.int64)
    parts = []
    for chunk in chunks:
        values = chunk.flatten()  # the elements of this (possibly sliced) chunk only
        if values.null_count and not np.issubdtype(np.dtype(dtype), np.floating):
            raise ValueError(f"{metric}: column {column!r} holds missing list elements")
        parts.append(values.to_numpy(zero_copy_only=False).astype(dtype, copy=False))
    if len(parts) == 1:
        return lengths, parts[0]
    return lengths, np.concatenate(parts or [np.empty(0, dtype=dtype)])


def _content_key(series: pd.Series) -> tuple | None:
    """What identifies a column's content while no one changes it: its buffers' addresses
    and layout (None when they cannot be read)."""
    array = series.array
    arrow = isinstance(series.dtype, pd.ArrowDtype) or (
        getattr(series.dtype, "storage", None) == "pyarrow"  # Arrow-backed strings
    )
    if arrow and hasattr(array, "__arrow_array__"):  # the array's own chunks, not a copy
        chunked = array.__arrow_array__()
        return (
            "arrow",
            str(chunked.type),
            tuple(
                (chunk.offset, len(chunk), tuple(b.address if b else 0 for b in chunk.buffers()))
                for chunk in chunked.chunks
            ),
        )
    if isinstance(series.dtype, np.dtype):
        values = series.to_numpy()
        face = values.__array_interface__
        return ("numpy", face["data"][0], values.shape, values.strides, values.dtype.str)
    return None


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
