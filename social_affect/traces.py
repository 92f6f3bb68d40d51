"""The trace schema and its Parquet / JSON input and output.

One tidy row per (run, agent, t). :data:`CORE_COLUMNS` are every trace's; multi-agent runs
add :data:`MULTI_AGENT_COLUMNS` (the condition, what the agent showed, its own readout before
contagion, and what it saw of others as sparse parallel lists, empty — never null — when it
saw nobody); both end with :data:`TIME_COLUMNS`, emotion over time (the free energy and
its temporal emotion, :mod:`social_affect.temporal`; the mood, :mod:`social_affect.mood`;
``temporal_emotion`` is "none" at t = 0, and the mood equals the felt point at the default
rate 1).

Ranges of the readout columns. ``own_arousal`` and a single agent's ``arousal`` lie in
[-1, 1]; ``valence`` in [-g, g] for a preference gap of g nats ([-1, 1] in the paper). Under
contagion ``valence``, ``arousal`` and ``label`` are the *felt* point, which keeps the
agent's own radius ``r = hypot(V, A)`` while turning towards what it saw, so felt arousal
lies in [-r, r] and can exceed 1 in magnitude (up to about 3.9 at a preference of 5); nothing
clips it. ``angle_deg`` lies in [0, 360). A row with ``radius`` below
:data:`social_affect.emotion.ORIGIN_RADIUS` is at the origin: no direction, ``angle_deg`` 0
and the label "happy" by convention (:data:`social_affect.emotion.ORIGIN_LABEL`), to be read
as neutral.

Precision columns. ``gamma`` is the policy precision the row's move was planned with (the
agent's constant ``gamma`` under ``precision = "fixed"``). ``affective_charge`` is AC_t of
:mod:`social_affect.precision`; it is NaN where it is undefined: under ``"fixed"`` (no
precision belief is updated, so no charge is computed) and under ``"valence"`` (valence, not
AC, drives the update there).

Files are written to a temporary sibling and renamed into place, so a reader
never sees a half-written file and an existing file is only replaced whole.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

CORE_COLUMNS: dict[str, pa.DataType] = {
    "run_id": pa.string(),
    "scenario": pa.string(),
    "seed": pa.int64(),
    "agent": pa.string(),
    "t": pa.int64(),
    "node": pa.int64(),
    "action": pa.int64(),
    "visible": pa.bool_(),
    "found": pa.bool_(),
    "utility": pa.float64(),
    "expected_utility": pa.float64(),
    "valence": pa.float64(),
    "entropy": pa.float64(),
    "arousal": pa.float64(),
    "radius": pa.float64(),
    "angle_deg": pa.float64(),
    "label": pa.string(),
    "q_object": pa.list_(pa.float64()),
}
SCHEMA = pa.schema(list(CORE_COLUMNS.items()))

MULTI_AGENT_COLUMNS: dict[str, pa.DataType] = {
    "condition": pa.string(),
    "display": pa.int64(),  # label index shown with this step's move, -1 for none
    "own_valence": pa.float64(),  # own readout, before contagion
    "own_arousal": pa.float64(),
    "seen_agents": pa.list_(pa.int64()),  # sender agent numbers j, in order
    "seen_labels": pa.list_(pa.int64()),  # the label each sender showed with its last move
    "seen_nodes": pa.list_(pa.int64()),  # the node each label was felt at (sender's, at t-1)
    "seen_label_prob": pa.list_(pa.float64()),  # predicted probability of each; NaN without ToM
    # affective precision (social_affect.precision)
    "gamma": pa.float64(),  # the policy precision this step's move was planned with
    "affective_charge": pa.float64(),  # AC_t; NaN unless precision = "affective_charge"
    # episodes (experiments.episodes)
    "episode": pa.int64(),  # 0-based; t restarts at 0 in each episode
}
"""Columns a multi-agent run adds after the core ones, in this order."""

TIME_COLUMNS: dict[str, pa.DataType] = {
    "free_energy": pa.float64(),  # F_t = -ln P(own outcome | prior), social_affect.temporal
    "temporal_emotion": pa.string(),  # Joffily & Coricelli's emotion of -dF and its change
    "mood_valence": pa.float64(),  # the mood after this step, social_affect.mood
    "mood_arousal": pa.float64(),
    "mood_label": pa.string(),
}
"""Emotion over time: columns every run (single or multi-agent) adds last, in this order."""
MULTI_AGENT_SCHEMA = pa.schema(
    [*CORE_COLUMNS.items(), *MULTI_AGENT_COLUMNS.items(), *TIME_COLUMNS.items()]
)
COLUMN_TYPES: dict[str, pa.DataType] = {**CORE_COLUMNS, **MULTI_AGENT_COLUMNS, **TIME_COLUMNS}
"""Every column with a fixed type; others are kept with types inferred by Arrow."""


def run_id(scenario: str, seed: int, condition: str | None = None) -> str:
    """``<scenario>-seed<seed>``, or ``<scenario>-<condition>-seed<seed>`` for a condition."""
    if condition is None:
        return f"{scenario}-seed{int(seed)}"
    return f"{scenario}-{condition}-seed{int(seed)}"


def traces_table(rows: Iterable[Mapping[str, Any]]) -> pa.Table:
    """Rows (dicts with at least the core columns) as an Arrow table with the trace schema.

    The core columns come first, then the other columns in the first row's order; columns of
    :data:`COLUMN_TYPES` get their fixed type, others a type inferred by Arrow.
    """
    rows = list(rows)
    if not rows:
        return SCHEMA.empty_table()
    missing = [c for c in CORE_COLUMNS if c not in rows[0]]
    if missing:
        raise ValueError(f"trace rows lack the core columns {missing}")
    names = [*CORE_COLUMNS, *(c for c in rows[0] if c not in CORE_COLUMNS)]
    return columns_table({c: [row[c] for row in rows] for c in names})


def columns_table(columns: Mapping[str, Any]) -> pa.Table:
    """Columns (name → sequence of equal length) as an Arrow table, in the mapping's order.

    Columns of :data:`COLUMN_TYPES` get their fixed type; a list column takes a sequence of
    sequences (numpy arrays or lists) or a ready Arrow list array, and may not hold a missing
    entry, so "nothing seen" is an
    empty list, never null. NaN stays NaN (it is not read as missing).

    Raises
    ------
    ValueError
        For columns of unequal length or a missing list entry.
    """
    lengths = {name: len(values) for name, values in columns.items()}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"trace columns have unequal lengths: {lengths}")
    arrays = [
        _typed_array(name, values, COLUMN_TYPES.get(name)) for name, values in columns.items()
    ]
    return pa.Table.from_arrays(arrays, names=list(columns))


def _typed_array(name: str, values: Any, dtype: pa.DataType | None) -> pa.Array:
    if isinstance(values, pa.Array | pa.ChunkedArray):  # built already: check, do not rebuild
        if dtype is not None and values.type != dtype:
            raise ValueError(f"trace column {name!r} has type {values.type}, expected {dtype}")
        if pa.types.is_list(values.type) and values.null_count:
            raise ValueError(
                f"trace column {name!r} has a missing list; use an empty list for nothing"
            )
        return values
    if dtype is None:
        return pa.array([_plain(v) for v in values])
    if pa.types.is_list(dtype):
        return _list_array(name, values, dtype)
    if pa.types.is_string(dtype):
        if not isinstance(values, list | np.ndarray):
            values = list(values)
        return pa.array(values, type=dtype)
    array = np.asarray(values)
    if array.dtype == object:  # mixed Python values: let Arrow check each
        return pa.array([_plain(v) for v in values], type=dtype)
    return pa.array(array, type=dtype)


def _list_array(name: str, values: Any, dtype: pa.ListType) -> pa.Array:
    """A list column from per-row sequences, built from one flat array and its offsets."""
    inner = np.dtype(dtype.value_type.to_pandas_dtype())
    pieces = []
    for row, value in enumerate(values):
        if value is None:
            raise ValueError(
                f"trace column {name!r} has a missing list at row {row}; "
                "use an empty list for nothing"
            )
        pieces.append(np.asarray(value, dtype=inner).reshape(-1))
    lengths = np.fromiter((p.size for p in pieces), dtype=np.int64, count=len(pieces))
    if lengths.sum() > np.iinfo(np.int32).max:
        raise ValueError(f"trace column {name!r} holds too many values for one table")
    offsets = np.zeros(len(pieces) + 1, dtype=np.int32)
    np.cumsum(lengths, out=offsets[1:])
    flat = np.concatenate(pieces) if pieces else np.empty(0, dtype=inner)
    return pa.ListArray.from_arrays(pa.array(offsets), pa.array(flat, type=dtype.value_type))


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def traces_frame(rows: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """Rows as a pandas DataFrame with the schema's dtypes (q_object as lists of floats)."""
    return table_to_frame(traces_table(rows))


def table_to_frame(table: pa.Table) -> pd.DataFrame:
    """Arrow table → DataFrame: numeric/bool columns as numpy dtypes, strings as ``object``."""
    frame = table.to_pandas()
    for column in frame.columns:
        if pa.types.is_string(table.schema.field(column).type):
            frame[column] = frame[column].astype(object)
    return frame


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray | np.generic):
        return _plain(value)
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"Object of type {type(value).__name__} is not JSON serializable")


def atomic_write_bytes(path: Path, write) -> None:
    """Call ``write(tmp_path)`` then rename the temporary file onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual file mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_traces(frame: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Write a traces DataFrame to Parquet atomically; returns the path."""
    path = Path(path)
    missing = [c for c in CORE_COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"traces lack the core columns {missing}")
    names = [*CORE_COLUMNS, *(c for c in frame.columns if c not in CORE_COLUMNS)]
    table = columns_table({c: frame[c].to_numpy() for c in names})
    atomic_write_bytes(path, lambda tmp: pq.write_table(table, tmp))
    return path


class TraceWriter:
    """Append trace tables to one Parquet file, in order, encoding on a background thread.

    Each :meth:`write` is one ``ParquetWriter.write_table`` call (one row group per table,
    the file's schema the first table's), so the file is byte for byte the one a loop of
    ``write_table`` calls makes. The encoding (Arrow's, which releases the GIL) of table k
    runs while the caller builds table k + 1; :meth:`write` first waits for the previous
    table, so at most two tables are held at once. An error on the thread is raised by the
    next :meth:`write` or by :meth:`close`.

    Use it as a context manager; the file is complete when the block ends. Write into a
    staging folder or a temporary name and rename it afterwards, as every output is: a
    failed block leaves a partial file behind.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        from concurrent.futures import ThreadPoolExecutor

        self.path = Path(path)
        self.rows = 0
        self._writer: pq.ParquetWriter | None = None
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="trace-writer")
        self._pending: Any = None

    def _write(self, table: pa.Table) -> None:
        if self._writer is None:
            self._writer = pq.ParquetWriter(self.path, table.schema)
        self._writer.write_table(table)

    def _wait(self) -> None:
        pending, self._pending = self._pending, None
        if pending is not None:
            pending.result()

    def write(self, table: pa.Table) -> None:
        """Queue ``table`` (after the previous one is written)."""
        self._wait()
        self.rows += table.num_rows
        self._pending = self._pool.submit(self._write, table)

    def close(self) -> None:
        """Wait for the last table and close the file (nothing is written for no tables)."""
        try:
            self._wait()
        finally:
            self._pool.shutdown(wait=True)
            if self._writer is not None:
                self._writer.close()
                self._writer = None

    def __enter__(self) -> TraceWriter:
        return self

    def __exit__(self, kind: Any, error: Any, traceback: Any) -> None:
        if error is None:
            self.close()
            return
        with contextlib.suppress(Exception):  # the block's own error is the one to report
            self.close()


def read_traces(path: str | os.PathLike) -> pd.DataFrame:
    """Read traces written by :func:`write_traces`, checking the core columns and types."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no traces file at {path}")
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as error:
        raise ValueError(f"{path} is not a readable Parquet file: {error}") from None
    for column, dtype in COLUMN_TYPES.items():
        if column not in table.schema.names:
            if column in CORE_COLUMNS:
                raise ValueError(f"{path} lacks the trace column {column!r}")
            continue
        if table.schema.field(column).type != dtype:
            raise ValueError(
                f"{path}: column {column!r} has type {table.schema.field(column).type}, "
                f"expected {dtype}"
            )
    return table_to_frame(table)


def write_json(data: Mapping[str, Any], path: str | os.PathLike) -> Path:
    """Write JSON atomically (indented, keys in insertion order)."""
    path = Path(path)
    text = json.dumps(data, indent=2, default=_json_default) + "\n"
    atomic_write_bytes(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return path


def write_text(text: str, path: str | os.PathLike) -> Path:
    """Write a text file atomically."""
    path = Path(path)
    atomic_write_bytes(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return path
