"""The PettingZoo API's overhead: the engine path and the PettingZoo-API driver, interleaved.

Both drivers of :mod:`experiments.simulation` run the same configuration as
``benchmarks/agents.py`` (10x10 grid, radius 1, displays and locations on, H = 4, T = 30,
one BLAS thread), alternately in one process, seed after seed: engine, PettingZoo, engine,
... so a machine whose speed drifts disturbs both alike. Each run is timed from its reset to
its last step (the policy and the env are built outside the timing, as ``benchmarks/agents.py``
times them), in wall time and in process CPU time. It prints each driver's agent-steps/s and
the gap (engine / PettingZoo); the target is a gap below 3.

Run: ``python benchmarks/pettingzoo_gap.py [--agents 1000] [--tom off] [--rounds 5]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

TARGET = 3.0
"""The PettingZoo driver should stay within this factor of the engine path."""


def _timed(run) -> tuple[float, float]:
    start, start_cpu = time.perf_counter(), time.process_time()
    run()
    return time.perf_counter() - start, time.process_time() - start_cpu


def measure(agents: int, tom: str, rounds: int) -> dict[str, list[tuple[float, float]]]:
    """``rounds`` (wall, cpu) agent-steps/s pairs per driver, after one warm-up of each."""
    sys.path.insert(0, str(Path(__file__).parent))
    from agents import experiment  # benchmarks/agents.py: the same configuration
    from threadpoolctl import threadpool_limits

    from envs import social_search_v0
    from experiments.simulation import SocialPolicy, drive_engine, drive_pettingzoo

    resolved = experiment(agents, tom)
    steps = resolved.world.steps * resolved.num_agents
    rates: dict[str, list[tuple[float, float]]] = {"engine": [], "pettingzoo": []}
    with threadpool_limits(limits=1, user_api="blas"):
        for seed in range(rounds + 1):
            policy = SocialPolicy(resolved, seed)
            wall, cpu = _timed(lambda p=policy: drive_engine(p))
            env = social_search_v0.parallel_env(config=resolved.env_config)
            policy = SocialPolicy(resolved, seed)
            pz_wall, pz_cpu = _timed(lambda p=policy, e=env: drive_pettingzoo(p, e))
            if seed:  # seed 0 warms up (kernels loaded, caches filled)
                rates["engine"].append((steps / wall, steps / cpu))
                rates["pettingzoo"].append((steps / pz_wall, steps / pz_cpu))
    return rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, default=1000)
    parser.add_argument("--tom", default="off", choices=("off", "like_me", "tracked"))
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    if args.agents < 2 or args.rounds < 1:
        parser.error("--agents must be >= 2 and --rounds >= 1")
    rates = measure(args.agents, args.tom, args.rounds)
    engine, pz = rates["engine"], rates["pettingzoo"]
    gaps = [e[0] / p[0] for e, p in zip(engine, pz, strict=True)]
    cpu_gaps = [e[1] / p[1] for e, p in zip(engine, pz, strict=True)]
    print(
        f"{args.agents:,} agents, tom {args.tom}, {args.rounds} rounds: engine "
        f"{statistics.median(r[0] for r in engine):,.0f} agent-steps/s, PettingZoo "
        f"{statistics.median(r[0] for r in pz):,.0f}; gap {statistics.median(gaps):.2f}x "
        f"(rounds {min(gaps):.2f}-{max(gaps):.2f}; target < {TARGET:.0f}x)"
    )
    print(
        f"  per CPU second: engine {statistics.median(r[1] for r in engine):,.0f}, PettingZoo "
        f"{statistics.median(r[1] for r in pz):,.0f}; gap {statistics.median(cpu_gaps):.2f}x "
        f"(rounds {min(cpu_gaps):.2f}-{max(cpu_gaps):.2f})"
    )


if __name__ == "__main__":
    main()
