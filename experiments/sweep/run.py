"""Running a sweep into its folder: resume, run what is left, report failures, summarise.

A task that raises is reported with its cell, condition, seed and the worker's traceback;
the others carry on, and the command exits 1 listing the failures. Ctrl-C (or SIGTERM)
cancels what is pending and stops the workers; every part on disk is whole, and the same
command resumes.
"""

from __future__ import annotations

import contextlib
import os
import signal
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from experiments import UsageError
from experiments.sweep.executors import (
    RoundFactory,
    connect,
    cpu_count,
    dask_executor,
    dask_workers,
    local_pool,
    map_tasks,
)
from experiments.sweep.folder import (
    LOG,
    PARTS,
    Log,
    exclusive,
    part_path,
    prepare_folder,
    remove_stale_temporaries,
    write_provenance,
)
from experiments.sweep.spec import Sweep, Task
from experiments.sweep.summary import summarise, write_summary
from experiments.sweep.tasks import RunFunction
from experiments.sweep.values import count_text, is_int


@dataclass(frozen=True)
class SweepResult:
    """What a finished (or partly failed) sweep left in its folder.

    Attributes
    ----------
    out : Path
    total, skipped, ran : int
        Tasks in the sweep; parts found from earlier runs; tasks run now (ok or failed).
    failures : tuple of dict
        One per failed task: part, cell, condition, seed, error, traceback.
    summary : pandas.DataFrame
        One row per (cell, condition) over the seeds whose part exists.
    seconds : float
    """

    out: Path
    total: int
    skipped: int
    ran: int
    failures: tuple[dict[str, Any], ...]
    summary: Any
    seconds: float


@dataclass(frozen=True)
class _Backend:
    """Where the tasks run: rounds of executors, and how to name them."""

    make_round: RoundFactory
    where: str  # for the start line: "a local pool of 2 workers"
    record: dict[str, Any]  # provenance's run_with and the log's start event


@dataclass(eq=False)
class _Results:
    """Each task's result as it comes back: logged, counted on the bar, a failure echoed."""

    folder: Path
    log: Log
    bar: Any
    echo: Callable[[str], None]
    failures: list[dict[str, Any]] = field(default_factory=list)

    def __call__(self, task: Task, result: dict[str, Any]) -> None:
        from tqdm.auto import tqdm

        result = _check_part(result, self.folder, task)
        self.log.write("task", **result)
        if result["status"] != "ok":
            self.failures.append(result)
            self.bar.set_postfix(failed=len(self.failures))
            echo_failure(result, echo=tqdm.write if self.bar.disable is False else self.echo)
        self.bar.update(1)


def run_sweep(
    sweep: Sweep,
    out: str | os.PathLike,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    run: RunFunction | None = None,
    echo: Callable[[str], None] = print,
    force: bool = False,
) -> SweepResult:
    """Run every task of ``sweep`` not yet done into ``out``; write the summary at the end.

    Parameters
    ----------
    sweep : Sweep
    out : path
        The sweep's folder (created; resumed when it holds this sweep).
    scheduler : str, optional
        A ``dask.distributed`` scheduler address; default: a local process pool.
    workers : int, optional
        Local pool size (default: the CPUs this process may use); with ``scheduler``, how
        many Dask workers to wait for before starting (default 1).
    progress : bool, optional
        A tqdm bar (default: when stderr is a terminal).
    run : callable, optional
        ``run(resolved, seed)`` → the run's traces (default
        ``experiments.simulation.run_table``, :func:`~experiments.simulation.run_one` as
        Arrow).
    echo : callable
        Where progress lines go.
    force : bool
        Write into a non-empty folder no earlier sweep made (``--force``); its other files
        are kept.

    Raises
    ------
    experiments.UsageError
        For a bad folder or scheduler, before any task runs.
    KeyboardInterrupt
        After stopping every worker: finished parts are kept, none is half-written.
    """
    clock = time.perf_counter()
    _check_how(scheduler, workers)
    prepare_folder(sweep, out, create=False, force=force)  # a bad folder fails before connecting
    tasks = sweep.tasks()
    with contextlib.ExitStack() as stack:
        client = (
            None if scheduler is None else stack.enter_context(connect(scheduler, workers=workers))
        )
        folder = prepare_folder(sweep, out, force=force)
        stack.enter_context(exclusive(folder))
        remove_stale_temporaries(folder / PARTS)
        todo = [t for t in tasks if not part_path(folder, t).is_file()]
        backend = _backend(client, scheduler, workers)
        write_provenance(folder, sweep, backend.record, status="running")
        log = Log(folder / LOG)
        stack.callback(log.close)
        skipped = len(tasks) - len(todo)
        log.write(
            "start", **backend.record, tasks=len(tasks), done_earlier=skipped, to_run=len(todo)
        )
        echo(
            f"sweep {sweep.name}: {sweep.shape} = {count_text(len(sweep), 'run')}; {skipped} "
            f"done earlier, {len(todo)} to run on {backend.where} → {folder}"
        )
        bar = stack.enter_context(_progress_bar(sweep, len(tasks), skipped, progress))
        results = _Results(folder, log, bar, echo)
        _run_todo(backend, todo, tasks, results, run)
        summary = summarise(sweep, folder)
        write_summary(summary, folder, sweep, results.failures)
        status = "failures" if results.failures else "complete"
        write_provenance(folder, sweep, backend.record, status=status)
        seconds = time.perf_counter() - clock
        log.write("end", status=status, failures=len(results.failures), seconds=round(seconds, 3))
    failures = tuple(results.failures)
    return SweepResult(folder, len(tasks), skipped, len(todo), failures, summary, seconds)


def _check_how(scheduler: Any, workers: Any) -> None:
    if workers is not None and (not is_int(workers) or workers < 1):
        raise UsageError(f"--workers must be an integer >= 1, got {workers!r}")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise UsageError(f"--scheduler must be an address like tcp://HOST:8786, got {scheduler!r}")


def _backend(client: Any, scheduler: str | None, workers: int | None) -> _Backend:
    if client is not None:
        record = {"executor": "dask", "scheduler": scheduler, "workers": dask_workers(client)}
        return _Backend(dask_executor(client), f"the Dask cluster at {scheduler}", record)
    size = workers or cpu_count()
    where = f"a local pool of {size} worker{'s' if size != 1 else ''}"
    return _Backend(local_pool(size), where, {"executor": "pool", "workers": size})


def _progress_bar(sweep: Sweep, total: int, done: int, progress: bool | None) -> Any:
    from tqdm.auto import tqdm

    return tqdm(
        total=total,
        initial=done,
        unit="run",
        desc=sweep.name,
        disable=None if progress is None else not progress,
    )


def _check_part(result: dict[str, Any], folder: Path, task: Task) -> dict[str, Any]:
    """A result that says ok but whose part this host cannot see, as the failure it is."""
    if result["status"] != "ok" or part_path(folder, task).is_file():
        return result
    return {
        **result,
        "status": "failed",
        "error": (
            f"the part was written on host {result.get('host')} but is not in "
            f"{folder / PARTS}: the output folder must be on a filesystem every worker "
            "shares, at the same path"
        ),
        "traceback": "",
    }


def _run_todo(
    backend: _Backend,
    todo: Sequence[Task],
    tasks: Sequence[Task],
    results: _Results,
    run: RunFunction | None,
) -> None:
    """Map ``todo`` onto the backend; on an interrupt, say what is kept and re-raise."""
    folder = results.folder
    parts = folder / PARTS
    try:
        with _sigterm_as_interrupt():
            map_tasks(backend.make_round, todo, str(parts), results, run=run)
    except KeyboardInterrupt:
        remove_stale_temporaries(parts)
        finished = sum(part_path(folder, t).is_file() for t in tasks)
        results.log.write("end", status="interrupted", parts=finished, tasks=len(tasks))
        results.bar.close()
        results.echo(
            f"stopped: {finished} of {len(tasks)} parts are in {parts}; "
            "run the same command again to finish the rest"
        )
        raise
    remove_stale_temporaries(parts)
    results.bar.close()


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """A batch system's SIGTERM stops a sweep as cleanly as Ctrl-C."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def echo_failure(result: Mapping[str, Any], echo: Callable[[str], None] = print) -> None:
    """One failed task: its cell, condition, seed, the error and the worker's traceback."""
    echo(
        f"FAILED cell {result['cell']}, condition {result['condition']}, seed {result['seed']}"
        f": {result['error']}"
    )
    if result.get("traceback"):
        echo(result["traceback"].rstrip())
