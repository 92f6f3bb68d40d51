"""The tracked reader's kernels against its numpy reference, side by side in one process.

The setting is ``benchmarks/agents.py``'s (1,000 agents on the 10x10 grid, radius 1, T = 30,
``tom_model = "tracked"``). Each round runs the whole engine loop twice, once with the step's
tracked read and visit merge by the kernels (:func:`social_affect.population.tracked.read_tracked`,
:func:`~social_affect.population.visit_merge.record_visits`) and once by their numpy
references (``read_tracked_numpy``, ``record_visits_numpy``), alternating, after a warm-up
run of each. It prints agent-steps per second of wall time and per CPU second (less
sensitive to a loaded machine) for both, and their ratio per round.

Run: ``python benchmarks/tracked_speed.py [--agents 1000] [--rounds 3]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from agents import experiment
    from threadpoolctl import threadpool_limits

    import social_affect.population.step as step
    from experiments.simulation import SocialPolicy, drive_engine
    from social_affect.population import tracked, visit_merge

    paths = {
        "kernels": (tracked.read_tracked, visit_merge.record_visits),
        "numpy": (tracked.read_tracked_numpy, visit_merge.record_visits_numpy),
    }
    resolved = experiment(args.agents, "tracked")
    steps = resolved.world.steps * resolved.num_agents

    def run(path: str, seed: int) -> tuple[float, float]:
        step.read_tracked, step.record_visits = paths[path]
        wall, cpu = time.perf_counter(), time.process_time()
        drive_engine(SocialPolicy(resolved, seed))
        return steps / (time.perf_counter() - wall), steps / (time.process_time() - cpu)

    with threadpool_limits(limits=1, user_api="blas"):
        for path in paths:  # warm-up: numba's start-up and cache, numpy's first calls
            run(path, 0)
        for r in range(args.rounds):
            rates = {path: run(path, r + 1) for path in paths}
            print(
                f"round {r + 1}: kernels {rates['kernels'][0]:,.0f} wall / "
                f"{rates['kernels'][1]:,.0f} CPU agent-steps/s, numpy {rates['numpy'][0]:,.0f} / "
                f"{rates['numpy'][1]:,.0f}; ratio per CPU second "
                f"{rates['kernels'][1] / rates['numpy'][1]:.2f}"
            )


if __name__ == "__main__":
    main()
