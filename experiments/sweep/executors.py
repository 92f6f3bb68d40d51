"""Executors: one code path maps the tasks onto a local process pool or a Dask cluster.

The tasks are mapped onto a :class:`concurrent.futures.Executor`: a local
:class:`~concurrent.futures.ProcessPoolExecutor` (:func:`local_pool`), or
``dask.distributed``'s ``Client.get_executor()`` (:func:`dask_executor`, reached with
:func:`connect`). A worker process that dies is replaced and its task run again (Dask's
scheduler does this itself; the local pool pins the death on its task by rerunning the
suspects alone, see :func:`map_tasks`).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from experiments import UsageError
from experiments.sweep.spec import Task
from experiments.sweep.tasks import RunFunction, failure, run_task

MAX_ATTEMPTS = 3  # a task whose local worker process dies this often is reported as failed
MAX_IN_FLIGHT = 4096  # tasks submitted and not yet reported, at most


@dataclass
class _Round:
    """One executor and how to stop it at once (Ctrl-C)."""

    executor: Executor
    stop_now: Callable[[], None]
    dispatch: int  # how many submitted tasks can be running or queued in workers at once


RoundFactory = Callable[[int | None], _Round]
"""``make(size)``: a fresh executor; ``size = 1`` asks for a single worker (local pool only)."""


def _ignore_sigint() -> None:
    # Ctrl-C reaches the whole process group; only the parent decides what stops.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def local_pool(workers: int) -> RoundFactory:
    """Rounds on a fresh local process pool of ``workers`` processes.

    Workers start from a fork server that has already imported the sweep and the runner, so
    a new pool is ready in milliseconds; each ignores SIGINT (the parent stops them).
    """
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    if context.get_start_method() == "forkserver":
        context.set_forkserver_preload(
            ["experiments.sweep", "experiments.simulation", "social_affect.traces", "threadpoolctl"]
        )

    def make(size: int | None = None) -> _Round:
        size = size or workers
        pool = ProcessPoolExecutor(size, mp_context=context, initializer=_ignore_sigint)

        def stop_now() -> None:
            for process in list(getattr(pool, "_processes", {}).values()):
                with contextlib.suppress(Exception):
                    process.kill()
            pool.shutdown(wait=False, cancel_futures=True)

        # a pool hands each worker one task plus one queued call (EXTRA_QUEUED_CALLS)
        return _Round(pool, stop_now, size + 1)

    return make


def dask_executor(client: Any) -> RoundFactory:
    """Rounds on a ``dask.distributed`` client's concurrent.futures executor.

    The scheduler itself reruns the tasks of a worker that dies (up to its
    ``distributed.scheduler.allowed-failures``), so a Dask round never breaks.
    """

    def make(size: int | None = None) -> _Round:
        executor = client.get_executor(pure=False)
        return _Round(executor, lambda: executor.shutdown(wait=False), sys.maxsize)

    return make


def map_tasks(
    make_round: RoundFactory,
    tasks: Sequence[Task],
    parts_dir: str,
    on_result: Callable[[Task, dict[str, Any]], None],
    run: RunFunction | None = None,
) -> None:
    """Run every task through :func:`run_task` on the executor, reporting each result.

    A local worker process that dies (killed, out of memory, a crash in native code) breaks
    its pool, and every task not finished then comes back unfinished. The few that can have
    been in a worker at that moment (the pool hands out tasks in submission order) are run
    again one at a time, each alone in a one-worker pool, so a death is pinned on its own
    task: one that kills its worker ``MAX_ATTEMPTS`` times alone is reported as failed. The
    others go back to a fresh pool. On KeyboardInterrupt every pending task is cancelled and
    the workers are stopped at once before it propagates.
    """
    attempts = {task.name: 0 for task in tasks}
    queue = list(tasks)
    while queue:
        current = make_round(None)
        broken = _run_round(current, queue, parts_dir, on_result, run)
        suspects, queue = broken[: current.dispatch], broken[current.dispatch :]
        for task in suspects:
            while _run_round(make_round(1), [task], parts_dir, on_result, run):
                attempts[task.name] += 1
                if attempts[task.name] >= MAX_ATTEMPTS:
                    died = f"its worker process died each of the {MAX_ATTEMPTS} times it ran"
                    on_result(task, failure(task, died, attempts))
                    break


def _run_round(
    current: _Round,
    tasks: Sequence[Task],
    parts_dir: str,
    on_result: Callable[[Task, dict[str, Any]], None],
    run: RunFunction | None,
) -> list[Task]:
    """Run ``tasks`` on one executor; report results; return those a broken pool lost.

    At most :data:`MAX_IN_FLIGHT` tasks are submitted at a time, topped up as results come
    back, so a sweep of a million runs neither floods the scheduler nor waits for every
    submission before the first result. The lost tasks come back in submission order.
    """
    import queue

    finished: queue.SimpleQueue[Future] = queue.SimpleQueue()
    futures: dict[Future, Task] = {}
    lost: list[Task] = []
    upcoming = iter(tasks)
    broken = False

    def top_up() -> None:
        nonlocal broken
        while not broken and len(futures) < MAX_IN_FLIGHT:
            task = next(upcoming, None)
            if task is None:
                return
            try:
                future = current.executor.submit(run_task, task, parts_dir, run)
            except BrokenProcessPool:  # broke while submitting: the rest were never sent
                broken = True
                lost.append(task)
                return
            futures[future] = task
            future.add_done_callback(finished.put)  # called in the executor's thread

    try:
        top_up()
        while futures:
            try:
                future = finished.get(timeout=0.5)  # a timeout keeps Ctrl-C prompt
            except queue.Empty:
                continue
            task = futures.pop(future)
            try:
                result = future.result()
            except BrokenProcessPool:
                broken = True
                lost.append(task)
                continue
            except Exception as error:  # the executor's own failure (e.g. Dask's KilledWorker)
                result = failure(task, f"{type(error).__name__}: {error}", {})
                result["traceback"] = "".join(traceback.format_exception(error))
            on_result(task, result)
            top_up()
    except BaseException:
        for future in futures:
            future.cancel()
        current.stop_now()
        raise
    lost.extend(upcoming)  # never submitted: the pool broke first
    current.executor.shutdown(wait=True)
    order = {task.name: k for k, task in enumerate(tasks)}
    return sorted(lost, key=lambda task: order[task.name])


@contextlib.contextmanager
def connect(address: str, *, workers: int | None = None) -> Iterator[Any]:
    """A ``dask.distributed`` client of the scheduler at ``address`` (or in a scheduler file).

    ``address`` is ``tcp://HOST:PORT``, or the path of the JSON file that
    ``dask scheduler --scheduler-file PATH`` writes (the usual way on a batch cluster).

    It waits for ``workers`` workers (default 1) to join before yielding. How long it tries
    to reach the scheduler is Dask's ``distributed.comm.timeouts.connect`` (30 s unless
    configured, e.g. ``DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=5s``).

    Raises
    ------
    experiments.UsageError
        When dask.distributed is missing or the scheduler cannot be reached.
    """
    try:
        from distributed import Client
    except ImportError:
        raise UsageError("--scheduler needs dask.distributed: pip install -e '.[dist]'") from None
    # a scheduler file (dask scheduler --scheduler-file) is how batch jobs find the scheduler
    scheduler_file = Path(address).expanduser()
    by_file = address.endswith(".json") or scheduler_file.is_file()
    if by_file and not scheduler_file.is_file():
        raise UsageError(f"--scheduler: no scheduler file at {address}")
    join = f"--scheduler-file {address}" if by_file else address
    target = _address_in_file(scheduler_file, address) if by_file else address
    # A Client whose constructor fails keeps the process alive in its finaliser for up to
    # twice the connect timeout, so every failure Dask can meet connecting is met first
    # without one: the address parsed, then one plain connection opened and closed.
    _check_address(target, address)
    _probe(target, address)
    try:
        client = Client(target, set_as_default=False)
    except (OSError, TimeoutError, ValueError, KeyError, TypeError) as error:
        raise UsageError(
            f"--scheduler: cannot reach a Dask scheduler at {address!r}: {error}"
        ) from None
    try:
        need = workers if workers is not None else 1
        if len(client.scheduler_info(n_workers=-1)["workers"]) < need:
            print(
                f"waiting for {need} Dask worker(s) at {address} "
                f"(start them with: dask worker {join} --nthreads 1)",
                flush=True,
            )
            client.wait_for_workers(need)
        yield client
    finally:
        client.close()


def _address_in_file(path: Path, given: str) -> str:
    """The address in a scheduler file (``{"address": "tcp://..."}``, as ``dask scheduler
    --scheduler-file`` writes it), read a few times in case the scheduler is still writing."""
    import json
    import time

    for _ in range(10):
        try:
            found = json.loads(path.read_text(encoding="utf-8"))
            if isinstance(found, dict) and isinstance(found.get("address"), str):
                return found["address"]
        except (OSError, UnicodeDecodeError, ValueError):
            pass
        time.sleep(0.05)
    raise UsageError(
        f"--scheduler: {given} is not a scheduler file: expected JSON with an "
        '"address", as dask scheduler --scheduler-file writes'
    )


def _check_address(address: str, given: str) -> None:
    """Refuse an address Dask cannot parse (scheme, then host and port), with Dask's own
    functions, so that no client is made for it.

    Raises
    ------
    experiments.UsageError
        ``--scheduler 'x' is not a scheduler address: <why>; expected tcp://HOST:PORT or ...``.
    """
    from distributed.comm import get_address_host_port, parse_address
    from distributed.comm.registry import get_backend

    try:
        scheme, _ = parse_address(address)
        get_backend(scheme)
        get_address_host_port(address)
    except (ValueError, TypeError, ImportError) as error:
        shown = repr(given) if address == given else f"{given!r} (address {address!r})"
        raise UsageError(
            f"--scheduler {shown} is not a scheduler address: {error}; expected "
            "tcp://HOST:PORT or the JSON file of dask scheduler --scheduler-file"
        ) from None


def _probe(address: str, given: str) -> None:
    """Open one connection to ``address`` and close it, as a client would (its security
    settings, the connect timeout), without making a client.

    Raises
    ------
    experiments.UsageError
        ``--scheduler: cannot reach a Dask scheduler at '<given>': <why>``.
    """
    import asyncio

    import dask.config
    from dask.utils import parse_timedelta
    from distributed.comm import connect as open_comm
    from distributed.security import Security

    timeout = parse_timedelta(dask.config.get("distributed.comm.timeouts.connect"), "s")
    arguments = Security().get_connection_args("client")

    async def once() -> None:
        comm = await open_comm(address, timeout=timeout, **arguments)
        await comm.close()

    try:
        asyncio.run(once())
    except (OSError, TimeoutError, ValueError, TypeError) as error:
        raise UsageError(
            f"--scheduler: cannot reach a Dask scheduler at {given!r}: {error}"
        ) from None


def cpu_count() -> int:
    """The CPUs this process may run on (its affinity), the local pool's default size."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def dask_workers(client: Any) -> int:
    """How many workers the client's scheduler has now."""
    return len(client.scheduler_info(n_workers=-1)["workers"])
