"""Agent-steps per CPU second of the 1,000-agent engine run, fixed and affective precision.

The same runs as the ``affective`` line of ``benchmarks/agents.py`` (its ``experiment``, tom
off), timed by this process's CPU time instead of the wall clock, so a machine shared with
other work moves the figure less. Each figure is the best of ``--repeats`` 30-step runs
after one warm-up run. To compare two checkouts, run it from each with that checkout first
on the path::

    cd OLD && PYTHONPATH=OLD python benchmarks/precision_cpu.py
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parent))

import agents

from experiments.simulation import SocialPolicy, drive_engine


def cpu_rate(num_agents: int, precision: str, repeats: int) -> float:
    """Best agent-steps per CPU second over ``repeats`` runs of 30 steps."""
    run = agents.experiment(num_agents, "off", precision=precision)
    drive_engine(SocialPolicy(run, 0))  # warm-up: tables, kernels
    best = 0.0
    for seed in range(1, repeats + 1):
        start = time.process_time()
        drive_engine(SocialPolicy(run, seed))
        best = max(best, 30 * num_agents / (time.process_time() - start))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with threadpool_limits(limits=1, user_api="blas"):
        for precision in ("fixed", "affective_charge"):
            rate = cpu_rate(args.agents, precision, args.repeats)
            print(f"{precision} at {args.agents} agents: {rate:,.0f} agent-steps per CPU second")


if __name__ == "__main__":
    main()
