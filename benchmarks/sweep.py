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
worker; the extra wall time per extra task, (W(n2) - W(n1)) / (n2 - n1), minus the mean time
the task itself measured inside the worker (run, part built and written). So it is what one
task costs the executor (submission, pickling, the result's return, the client's
bookkeeping), with fixed costs cancelled.

Every run's parts are checked to be byte-identical between the pool and Dask.

Run: ``python benchmarks/sweep.py [--runs 20] [--trivial 60 240]``
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import tempfile
import time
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
    from distributed import LocalCluster

    start = time.perf_counter()
    with LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        host="127.0.0.1",
    ) as cluster:
        print(f"  Dask LocalCluster of {workers}: up in {time.perf_counter() - start:.1f} s")
        yield cluster.scheduler_address


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=20, help="runs in the CPU-bound sweep")
    parser.add_argument(
        "--trivial", type=int, nargs=2, default=(60, 240), help="trivial sweep sizes n1 n2"
    )
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="sweep-bench-"))
    cpu, small, large = cpu_sweep(args.runs), *map(trivial_sweep, args.trivial)
    n1, n2 = args.trivial
    print(f"CPU count {os.cpu_count()}, load average {os.getloadavg()[0]:.2f} at the start")
    print(
        f"CPU-bound sweep: {len(cpu)} runs of empathy_grid "
        f"(4 agents, ToM + contagion, T = {CPU_STEPS})"
    )

    rates: dict[tuple[str, int], float] = {}
    overhead: dict[str, float] = {}
    inside_cpu: dict[tuple[str, int], float] = {}

    # local pool: the first pool of a process starts its fork server (one-off)
    start = time.perf_counter()
    timed(trivial_sweep(2), work / "warm", workers=1)
    print(f"  local pool: fork server and first pool up in {time.perf_counter() - start:.1f} s")
    for workers in (1, 2):
        wall, inside = timed(cpu, work / f"pool{workers}", workers=workers)
        rates[("pool", workers)], inside_cpu[("pool", workers)] = len(cpu) / wall, inside
    w1, t1 = timed(small, work / "pool_small", workers=1)
    w2, t2 = timed(large, work / "pool_large", workers=1)
    overhead["pool"] = (w2 - w1) / (n2 - n1) - (t1 * n1 + t2 * n2) / (n1 + n2)

    for workers in (1, 2):
        with dask_cluster(workers) as address:
            timed(trivial_sweep(2 * workers), work / "warm", scheduler=address)
            wall, inside = timed(cpu, work / f"dask{workers}", scheduler=address)
            rates[("dask", workers)], inside_cpu[("dask", workers)] = len(cpu) / wall, inside
            if workers == 1:
                w1, t1 = timed(small, work / "dask_small", scheduler=address)
                w2, t2 = timed(large, work / "dask_large", scheduler=address)
                overhead["dask"] = (w2 - w1) / (n2 - n1) - (t1 * n1 + t2 * n2) / (n1 + n2)

    same = all(parts(work / f"pool{k}") == parts(work / f"dask{k}") for k in (1, 2))
    same = same and parts(work / "pool1") == parts(work / "pool2")
    print()
    print("| executor | workers | runs/s | mean s per run (inside the worker) |")
    print("|---|---|---|---|")
    for (kind, workers), rate in rates.items():
        print(f"| {kind} | {workers} | {rate:.2f} | {inside_cpu[(kind, workers)]:.3f} |")
    print()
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
