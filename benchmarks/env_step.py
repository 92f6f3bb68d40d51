"""Environment steps per second of ``social_search_v0`` as the number of agents grows.

Every agent takes a uniformly random action each step on a connected 100-node random graph,
with displays off (nobody sees anyone) and on (others seen within graph radius 1). Actions are
drawn and packed into dicts before the clock starts, so the timing covers ``env.step`` alone:
the vectorised world update plus building the per-agent dicts it returns.

Usage::

    python benchmarks/env_step.py                      # 1, 10, 100, 1000 agents
    python benchmarks/env_step.py --agents 1 10 --steps 500 --locations

Prints one row per (agents, displays) with steps/s and agent-steps/s. No assertions: this is
a measurement, not a test.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from envs import social_search_v0
from social_affect.emotion import LABELS


def make_env(num_agents: int, displays: bool, nodes: int, steps: int, locations: bool) -> Any:
    """A ``social_search_v0`` parallel env on a random connected graph with ``nodes`` nodes."""
    return social_search_v0.parallel_env(
        graph="random",
        graph_params={"n": nodes, "p": 0.05, "seed": 0},
        num_agents=num_agents,
        start_nodes=[i % nodes for i in range(num_agents)],
        object_nodes="random",
        observe_others="radius" if displays else "none",
        radius=1,
        displays=displays,
        observe_locations=locations and displays,
        max_cycles=steps + 1,
    )


def random_actions(env: Any, steps: int, rng: np.random.Generator) -> list[dict[str, Any]]:
    """``steps`` action dicts for all agents, drawn in bulk (Python ints / int64 pairs)."""
    n, nodes = len(env.possible_agents), env.world.num_nodes
    moves = rng.integers(nodes, size=(steps, n))
    if not env.config.displays:
        return [dict(zip(env.possible_agents, row.tolist(), strict=True)) for row in moves]
    labels = rng.integers(len(LABELS), size=(steps, n))
    pairs = np.stack([moves, labels], axis=-1)
    return [dict(zip(env.possible_agents, list(row), strict=True)) for row in pairs]


def measure(
    num_agents: int, displays: bool, nodes: int, steps: int, locations: bool, seed: int
) -> tuple[float, float]:
    """Best-of-three steps/s (and agent-steps/s) for one configuration."""
    env = make_env(num_agents, displays, nodes, steps, locations)
    rng = np.random.default_rng(seed)
    best = 0.0
    for repeat in range(3):
        actions = random_actions(env, steps, rng)
        env.reset(seed=seed + repeat)
        env.step(actions[0])  # warm-up: first-use caches (distance table) are built here
        start = time.perf_counter()
        for step_actions in actions[1:]:
            env.step(step_actions)
        elapsed = time.perf_counter() - start
        best = max(best, (steps - 1) / elapsed)
    return best, best * num_agents


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[1, 10, 100, 1000])
    parser.add_argument("--nodes", type=int, default=100)
    parser.add_argument(
        "--steps",
        type=int,
        default=None,
        help="timed steps per repeat (default: fewer for more agents)",
    )
    parser.add_argument(
        "--locations",
        action="store_true",
        help="with displays on, also observe the others' locations",
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    print(
        f"social_search_v0 env.step, random actions, {args.nodes}-node random graph "
        f"(G(n, 0.05), seed 0); displays on = others seen within radius 1"
        f"{' + locations' if args.locations else ''}"
    )
    header = f"{'agents':>7} {'displays':>9} {'steps/s':>12} {'agent-steps/s':>15}"
    print(header)
    print("-" * len(header))
    for num_agents in args.agents:
        steps = args.steps or max(50, min(2000, 200_000 // max(num_agents, 1)))
        for displays in (False, True):
            rate, agent_rate = measure(
                num_agents, displays, args.nodes, steps, args.locations, args.seed
            )
            label = "on" if displays else "off"
            print(f"{num_agents:>7} {label:>9} {rate:>12,.0f} {agent_rate:>15,.0f}")


if __name__ == "__main__":
    main()
