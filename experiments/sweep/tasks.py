"""The one worker function: one (cell, condition, seed) run and written as one part.

:func:`run_task` runs the runner (:func:`experiments.simulation.run_table`, ``run_one`` as an
Arrow table) on one BLAS thread, sets ``run_id`` to
``<experiment>.<cell>-<condition>-seed<seed>``, adds a ``cell`` column and one column per
swept field (holding the resolved value), and writes
``DIR/parts/<cell>-<condition>-seed<seed>.parquet`` atomically. A part holds no timing or
host columns (those go to ``DIR/log.jsonl``), so its bytes are the same whichever executor
ran it.
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from experiments.experiment import ResolvedExperiment
from experiments.sweep.spec import Task

RunFunction = Callable[[ResolvedExperiment, int], Any]
"""``run(resolved, seed)`` → one run's traces, an Arrow table or a pandas DataFrame."""


def run_task(task: Task, parts_dir: str, run: RunFunction | None = None) -> dict[str, Any]:
    """Run one (cell, condition, seed) and write its part; never raises for a failed run.

    Parameters
    ----------
    task : Task
    parts_dir : str
        The sweep's ``parts`` folder, as an absolute path every worker sees.
    run : callable, optional
        ``run(resolved, seed)`` → the run's traces; default
        ``experiments.simulation.run_table`` (:func:`experiments.simulation.run_one`'s Arrow
        form: the same rows, no pandas round trip).

    Returns
    -------
    dict
        A small record: the part, ``status`` (``ok`` or ``failed``), rows written, and
        where and how long it ran (host, pid, start time, seconds). A failure carries the
        error and the worker's traceback.
    """
    started, clock = time.time(), time.perf_counter()
    head = {
        "part": task.name,
        "cell": task.cell,
        "condition": task.condition,
        "seed": task.seed,
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "started": round(started, 3),
    }
    try:
        from threadpoolctl import threadpool_limits

        folder = Path(parts_dir)
        if not folder.is_dir():
            raise FileNotFoundError(
                f"{folder} is not a folder on host {head['host']}: a sweep's output folder "
                "must be on a filesystem every worker sees at the same path"
            )
        if run is None:
            from experiments.simulation import run_table as run
        with threadpool_limits(limits=1):  # small products: one BLAS thread per task
            table = part_table(run(task.experiment, task.seed), task)
        write_part(table, folder / f"{task.name}.parquet")
    except Exception as error:
        return {
            **head,
            "status": "failed",
            "seconds": round(time.perf_counter() - clock, 6),
            "error": f"{type(error).__name__}: {error}",
            "traceback": traceback.format_exc(),
        }
    return {
        **head,
        "status": "ok",
        "rows": table.num_rows,
        "seconds": round(time.perf_counter() - clock, 6),
    }


def part_table(traces: Any, task: Task) -> Any:
    """A run's traces as the part's Arrow table: sweep ``run_id``, ``cell``, swept fields.

    Column types are the trace schema's and each swept field's kind, never inferred from one
    run's values, so every part of a sweep has the same schema, and the bytes depend on the
    rows alone (no pandas metadata).
    """
    import pyarrow as pa

    from social_affect.traces import CORE_COLUMNS, columns_table

    if not isinstance(traces, pa.Table):  # a DataFrame, as run_one returns
        names = [*CORE_COLUMNS, *(c for c in traces.columns if c not in CORE_COLUMNS)]
        traces = columns_table({c: traces[c].to_numpy() for c in names})
    n = traces.num_rows
    table = traces.set_column(
        traces.schema.get_field_index("run_id"), "run_id", pa.array([task.run_id] * n, pa.string())
    ).replace_schema_metadata(None)
    types = {bool: pa.bool_(), int: pa.int64(), float: pa.float64(), str: pa.string()}
    for name, value in [("cell", task.cell), *task.columns]:
        dtype = types[type(value)]
        table = table.append_column(pa.field(name, dtype), pa.array([value] * n, dtype))
    return table


def write_part(table: Any, path: Path) -> Path:
    """Write a part atomically (temporary file in the same folder, then rename)."""
    import pyarrow.parquet as pq

    from social_affect.traces import atomic_write_bytes

    atomic_write_bytes(path, lambda tmp: pq.write_table(table, tmp))
    return path


def failure(task: Task, error: str, attempts: Mapping[str, int]) -> dict[str, Any]:
    """A failed task's result, as :func:`run_task` reports one, for a failure outside it."""
    return {
        "part": task.name,
        "cell": task.cell,
        "condition": task.condition,
        "seed": task.seed,
        "status": "failed",
        "error": error,
        "attempts": attempts.get(task.name, 0),
        "traceback": "",
    }
