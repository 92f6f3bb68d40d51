"""Sweep throughput with 1 and 2 workers, local pool and Dask side by side, and per-task overhead.

Throughput: a CPU-bound sweep (the ``empathy_grid`` experiment, 4 agents with theory of mind
and contagion on the 10x10 grid, T = 400 steps: about half a second per run) through
:func:`experiments.sweep.run_sweep`, exactly as ``social-affect sweep`` runs it: on a local
process pool of 1 and 2 workers, and on a ``dask.distributed`` ``LocalCluster`` of 1 and 2
single-threaded worker processes. The wall time is the whole call (pool start-up, every part
written, the summary), after one warm-up sweep per executor so that the one-off costs (the
pool's fork server importing the runner, Dask workers importing it) are not counted; those
are printed separately. The speed-up is (runs/s with 2 workers) / (runs/s with 1).

Overhead per task: the same machinery on trivial runs (1 agent, 1 step, horizon 1), one
worker; the extra wall time per extra task, (W(n2) - W(n1)) / (n2 - n1), minus the time the
task itself measured inside the worker (run, part built and written). So it is what one task
costs the executor (submission, pickling, the result's return, the client's bookkeeping),
with fixed costs cancelled.

The machine is shared, so each figure is the best of ``--repeats`` timings, interleaved
across the executors so that a burst of other load hits them alike; the load average is
printed before and after.

Beside the sweeps, in the same interleaving, a control job (independent pure-Python busy
tasks on a plain process pool) measures what this machine gives any trivially parallel work
with 2 processes: the ceiling the executors' speed-up should be read against.

Every run's parts are checked to be byte-identical between the pool and Dask.

Run: ``python benchmarks/sweep.py [--runs 20] [--trivial 100 400] [--repeats 3]``
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import shutil
import tempfile
import time
import warnings
from pathlib import Path

from experiments.sweep import Sweep, run_sweep, sweep_from_dict

CPU_STEPS = 400  # about half a second per run on one core


def cpu_sweep(runs: int) -> Sweep:
    """``runs`` seeds of one CPU-bound cell."""
    return sweep_from_dict(
        {
            "experiment": "empathy_grid",
            "conditions": ["tom_contagion"],
            "seeds": runs,
            "grid": {"agents.count": [4], "world.steps": CPU_STEPS},
        },
        "benchmark_cpu",
    )


def trivial_sweep(runs: int) -> Sweep:
    """``runs`` seeds of a run that does almost nothing (1 agent, 1 step, horizon 1)."""
    return sweep_from_dict(
        {
            "experiment": "empathy",
            "conditions": ["baseline"],
            "seeds": runs,
            "grid": {"agents.count": [1], "agents.horizon": 1, "world.steps": 1},
        },
        "benchmark_trivial",
    )


def timed(sweep: Sweep, folder: Path, **how) -> tuple[float, float]:
    """Wall seconds of one whole sweep into a fresh folder, and the mean in-task seconds."""
    shutil.rmtree(folder, ignore_errors=True)
    start = time.perf_counter()
    result = run_sweep(sweep, folder, progress=False, echo=lambda s: None, **how)
    wall = time.perf_counter() - start
    if result.failures:
        raise RuntimeError(f"benchmark runs failed: {result.failures[0]}")
    records = [json.loads(line) for line in (folder / "log.jsonl").read_text().splitlines()]
    inside = [r["seconds"] for r in records if r["event"] == "task"]
    return wall, sum(inside) / len(inside)


def parts(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((folder / "parts").iterdir())}


@contextlib.contextmanager
def dask_cluster(workers: int):
    """A LocalCluster of ``workers`` single-threaded worker processes; yields its address."""
    from distributed import LocalCluster

    start = time.perf_counter()
    with LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        host="127.0.0.1",
        silence_logs=logging.CRITICAL,  # shutdown chatter is not a result
    ) as cluster:
        print(f"  Dask LocalCluster of {workers}: up in {time.perf_counter() - start:.1f} s")
        yield cluster.scheduler_address


def slope_overhead(small: Sweep, large: Sweep, folder: Path, repeats: int, **how) -> float:
    """Seconds each extra trivial task adds to the wall time, less its own in-worker time."""
    walls = {len(small): [], len(large): []}
    inside = []
    for _ in range(repeats):
        for sweep in (small, large):
            wall, mean_inside = timed(sweep, folder, **how)
            walls[len(sweep)].append(wall)
            inside.append(mean_inside)
    n1, n2 = len(small), len(large)
    per_task = (min(walls[n2]) - min(walls[n1])) / (n2 - n1)
    return per_task - min(inside)


def _burn(steps: int) -> float:
    """Pure-Python busy work (no I/O, no shared state): the control job's one task."""
    total = 0
    for i in range(steps):
        total += i * i
    return float(total)


def control_wall(workers: int, tasks: int, steps: int = 3_000_000) -> float:
    """Wall time of ``tasks`` independent busy tasks on a fresh process pool of ``workers``.

    What this machine gives any trivially parallel job, timed beside the sweeps: on a shared
    virtual machine two busy cores do not always run at the speed of one.
    """
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=workers) as pool:
        list(pool.map(_burn, [steps // 20] * workers))  # workers up before the clock starts
        start = time.perf_counter()
        list(pool.map(_burn, [steps] * tasks))
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=20, help="runs in the CPU-bound sweep")
    parser.add_argument(
        "--trivial", type=int, nargs=2, default=(100, 400), help="trivial sweep sizes n1 n2"
    )
    parser.add_argument("--repeats", type=int, default=3, help="best of this many timings")
    args = parser.parse_args()
    # another cluster on this machine holding Dask's default dashboard port is not a result
    warnings.filterwarnings("ignore", message="Port .* is already in use")
    work = Path(tempfile.mkdtemp(prefix="sweep-bench-"))
    cpu, small, large = cpu_sweep(args.runs), *map(trivial_sweep, args.trivial)
    print(f"CPU count {os.cpu_count()}, load average {os.getloadavg()[0]:.2f} at the start")
    print(
        f"CPU-bound sweep: {len(cpu)} runs of empathy_grid "
        f"(4 agents, ToM + contagion, T = {CPU_STEPS})"
    )
    start = time.perf_counter()
    timed(trivial_sweep(2), work / "warm", workers=1)
    print(f"  local pool: fork server and first pool up in {time.perf_counter() - start:.1f} s")
    with dask_cluster(1) as one, dask_cluster(2) as two:
        executors = {
            ("pool", 1): {"workers": 1},
            ("pool", 2): {"workers": 2},
            ("dask", 1): {"scheduler": one},
            ("dask", 2): {"scheduler": two},
        }
        for how in executors.values():  # the workers import the runner once
            timed(trivial_sweep(4), work / "warm", **how)
        walls: dict[tuple[str, int], list[float]] = {key: [] for key in executors}
        inside: dict[tuple[str, int], list[float]] = {key: [] for key in executors}
        control: dict[int, list[float]] = {1: [], 2: []}
        for _ in range(args.repeats):  # interleaved, so a burst of other load hits all alike
            for (kind, workers), how in executors.items():
                wall, mean_inside = timed(cpu, work / f"{kind}{workers}", **how)
                walls[(kind, workers)].append(wall)
                inside[(kind, workers)].append(mean_inside)
            for workers in control:
                control[workers].append(control_wall(workers, tasks=8))
        overhead = {
            "pool": slope_overhead(small, large, work / "trivial", args.repeats, workers=1),
            "dask": slope_overhead(small, large, work / "trivial", args.repeats, scheduler=one),
        }
    rates = {key: len(cpu) / min(values) for key, values in walls.items()}
    same = all(parts(work / f"pool{k}") == parts(work / f"dask{k}") for k in (1, 2))
    same = same and parts(work / "pool1") == parts(work / "pool2")
    print()
    print(f"best of {args.repeats}:")
    print("| executor | workers | runs/s | mean s per run inside a worker |")
    print("|---|---|---|---|")
    for (kind, workers), rate in rates.items():
        print(f"| {kind} | {workers} | {rate:.2f} | {min(inside[(kind, workers)]):.3f} |")
    print()
    ceiling = min(control[1]) / min(control[2])
    print(
        f"the machine's own ceiling: a trivially parallel control job (8 busy pure-Python "
        f"tasks), timed between the sweeps, ran {ceiling:.2f}× faster on 2 processes than on 1"
    )
    print(f"parts identical on pool and Dask, 1 and 2 workers: {same}")
    print(f"load average {os.getloadavg()[0]:.2f} at the end (2 cores; other work slows this)")
    shutil.rmtree(work, ignore_errors=True)
    speed_pool = rates[("pool", 2)] / rates[("pool", 1)]
    speed_dask = rates[("dask", 2)] / rates[("dask", 1)]
    print(
        f"sweep speed-up with 2 workers: pool {speed_pool:.2f}×, dask {speed_dask:.2f}×; "
        f"overhead per task: pool {overhead['pool'] * 1e3:.1f} ms, "
        f"dask {overhead['dask'] * 1e3:.1f} ms"
    )


if __name__ == "__main__":
    main()
