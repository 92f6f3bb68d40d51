"""The local planner's kernels by node (``planning.local_lanes``) against its row kernels
(``planning.local_kernels``), alternated in one process on the engine loop.

Both give the same bits, so the runs are the same work: the ratio of their rates is the
kernels' share of the step, measured without a second checkout and under the same load.
1,000 agents, tom off, ``precision`` ``affective_charge`` and ``fixed`` (the loop of
``benchmarks/agents.py``); rates in agent-steps per wall and per CPU second::

    python benchmarks/local_lanes_ab.py --reps 6
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parent))

import agents as bench

from experiments.simulation import SocialPolicy, drive_engine
from social_affect.planning import local
from social_affect.population import acting, precision

KERNELS = {
    "rows": (local.local_plan_rows, local.local_expectation_rows),
    "lanes": (local.local_plan, local.local_expectation),
}


def _use(kind: str) -> None:
    acting.local_plan, precision.local_expectation = KERNELS[kind]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=6)
    parser.add_argument("--agents", type=int, default=1000)
    args = parser.parse_args()
    rates: dict[tuple[str, str], list[tuple[float, float]]] = {}
    with threadpool_limits(limits=1, user_api="blas"):
        runs = {
            p: bench.experiment(args.agents, "off", precision=p)
            for p in ("affective_charge", "fixed")
        }
        for kind in KERNELS:  # warm up: compile or load every kernel
            _use(kind)
            for resolved in runs.values():
                drive_engine(SocialPolicy(resolved, 0))
        for rep in range(args.reps):
            for name, resolved in runs.items():
                for kind in ("rows", "lanes") if rep % 2 == 0 else ("lanes", "rows"):
                    _use(kind)
                    wall, cpu = time.perf_counter(), time.process_time()
                    drive_engine(SocialPolicy(resolved, 1 + rep))
                    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
                    work = resolved.world.steps * args.agents
                    rates.setdefault((name, kind), []).append((work / wall, work / cpu))
    for (name, kind), values in sorted(rates.items()):
        wall, cpu = np.array(values).T
        medians = f"wall median {np.median(wall):,.0f}, cpu median {np.median(cpu):,.0f}"
        print(f"{name:>16} {kind:>5}: {medians}")
    for name in ("affective_charge", "fixed"):
        ratio = [
            b[1] / a[1] for a, b in zip(rates[name, "rows"], rates[name, "lanes"], strict=True)
        ]
        print(f"{name} lanes / rows (cpu, per rep): " + " ".join(f"{r:.2f}" for r in ratio))
    for kind in KERNELS:
        pairs = zip(rates["affective_charge", kind], rates["fixed", kind], strict=True)
        print(
            f"{kind} affective / fixed (cpu, per rep): "
            + " ".join(f"{a[1] / f[1]:.2f}" for a, f in pairs)
        )


if __name__ == "__main__":
    main()
