"""The engine path at many agents, two checkouts side by side: one run each, in turn.

On a shared machine the speed swings within minutes, so two benchmark processes timed one
after the other see different loads. Here one warmed-up worker per checkout (each with its
checkout first on ``sys.path``, in this interpreter's environment) runs one whole
``drive_engine`` run at a time, the two taking turns (ABBA order), and each run's rate is
reported twice: per wall second and per CPU second of the worker (``time.process_time``,
what the run itself used, whatever else the machine was doing). The last line gives the
after/before ratio of each pair of runs (median and range), the figure that load affects
least::

    python benchmarks/engine_ab.py /tmp/before . --agents 1000 --tom off --rounds 16

The experiment is ``benchmarks/agents.py``'s (10x10 grid, H = 4, radius 1, T = 30).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path


def worker(agents: int, tom: str) -> None:
    """Warm up, print ``ready``, then one run per line read from stdin, its rates printed."""
    sys.path.insert(0, str(Path.cwd() / "benchmarks"))
    import agents as bench
    from threadpoolctl import threadpool_limits

    import social_affect
    from experiments.simulation import SocialPolicy, drive_engine

    with threadpool_limits(limits=1, user_api="blas"):
        resolved = bench.experiment(agents, tom)
        drive_engine(SocialPolicy(resolved, 0))
        print("ready", social_affect.__file__, flush=True)
        steps = resolved.world.steps * resolved.num_agents
        for seed, _ in enumerate(sys.stdin, start=1):
            policy = SocialPolicy(resolved, seed)
            wall, cpu = time.perf_counter(), time.process_time()
            drive_engine(policy)
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            del policy
            print(json.dumps([steps / wall, steps / cpu]), flush=True)


def _spawn(checkout: Path, agents: int, tom: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(checkout))
    command = [sys.executable, __file__, "--worker", "--agents", str(agents), "--tom", tom]
    process = subprocess.Popen(
        command, cwd=checkout, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    ready = process.stdout.readline().split()
    if ready[:1] != ["ready"]:
        raise RuntimeError(f"the worker in {checkout} did not start")
    if not Path(ready[1]).resolve().is_relative_to(checkout):
        raise RuntimeError(f"the worker for {checkout} imported {ready[1]}")
    return process


def _spread(values: list[float], ratio: bool = False) -> str:
    values = sorted(values)
    form = "{:.2f}" if ratio else "{:,.0f}"
    return (
        f"{form.format(statistics.median(values))} "
        f"[{form.format(values[0])}-{form.format(values[-1])}]"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path, nargs="?")
    parser.add_argument("after", type=Path, nargs="?")
    parser.add_argument("--agents", type=int, default=1000)
    parser.add_argument("--tom", choices=("off", "like_me", "tracked"), default="off")
    parser.add_argument("--rounds", type=int, default=16, help="runs per checkout")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.agents, args.tom)
        return
    if args.before is None or args.after is None:
        parser.error("give the two checkouts, before and after")
    if args.rounds < 1:
        parser.error(f"--rounds must be >= 1, got {args.rounds}")
    sides = {"before": args.before.resolve(), "after": args.after.resolve()}
    workers = {name: _spawn(path, args.agents, args.tom) for name, path in sides.items()}
    rates: dict[str, list[list[float]]] = {name: [] for name in sides}
    for k in range(args.rounds):
        order = list(workers) if k % 2 == 0 else list(workers)[::-1]
        for name in order:
            workers[name].stdin.write("run\n")
            workers[name].stdin.flush()
            rates[name].append(json.loads(workers[name].stdout.readline()))
    for process in workers.values():
        process.stdin.close()
        process.wait()
    print(f"{args.agents:,} agents, tom {args.tom}, {args.rounds} runs each, taking turns")
    for name, runs in rates.items():
        wall, cpu = [r[0] for r in runs], [r[1] for r in runs]
        print(
            f"{name:>6}: {_spread(wall)} agent-steps/s wall, {_spread(cpu)} per CPU second "
            f"({sides[name]})"
        )
    pairs = list(zip(rates["after"], rates["before"], strict=True))
    print(
        f"after/before: wall {_spread([a[0] / b[0] for a, b in pairs], True)}, "
        f"per CPU second {_spread([a[1] / b[1] for a, b in pairs], True)}"
    )


if __name__ == "__main__":
    main()
