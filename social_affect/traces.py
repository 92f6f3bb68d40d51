"""The trace schema (DESIGN §6) and its Parquet / JSON input and output.

One tidy row per (run, agent, t). Files are written to a temporary sibling and renamed into
place, so a reader never sees a half-written file and an existing file is only replaced
whole.
"""

from __future__ import annotations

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


def run_id(scenario: str, seed: int) -> str:
    """``<scenario>-seed<seed>``."""
    return f"{scenario}-seed{int(seed)}"


def traces_table(rows: Iterable[Mapping[str, Any]]) -> pa.Table:
    """Rows (dicts with at least the core columns) as an Arrow table with the core schema.

    Extra columns are kept after the core ones, with types inferred by Arrow.
    """
    rows = list(rows)
    if not rows:
        return SCHEMA.empty_table()
    missing = [c for c in CORE_COLUMNS if c not in rows[0]]
    if missing:
        raise ValueError(f"trace rows lack the core columns {missing}")
    extra = [c for c in rows[0] if c not in CORE_COLUMNS]
    arrays = [pa.array([_plain(row[c]) for row in rows], type=t) for c, t in CORE_COLUMNS.items()]
    arrays += [pa.array([_plain(row[c]) for row in rows]) for c in extra]
    return pa.Table.from_arrays(arrays, names=[*CORE_COLUMNS, *extra])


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
    table = traces_table(frame.to_dict("records"))
    atomic_write_bytes(path, lambda tmp: pq.write_table(table, tmp))
    return path


def read_traces(path: str | os.PathLike) -> pd.DataFrame:
    """Read traces written by :func:`write_traces`, checking the core columns and types."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no traces file at {path}")
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as error:
        raise ValueError(f"{path} is not a readable Parquet file: {error}") from None
    for column, dtype in CORE_COLUMNS.items():
        if column not in table.schema.names:
            raise ValueError(f"{path} lacks the trace column {column!r}")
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
