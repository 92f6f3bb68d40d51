"""Environment steps per second of ``social_search_v0`` as the number of agents grows.

Every agent takes a uniformly random action each step on a connected 100-node random graph,
with displays off (nobody sees anyone) and on (others seen within graph radius 1). Actions are
drawn and packed into dicts before the clock starts, so the timing covers ``env.step`` alone:
the vectorised world update plus building the per-agent dicts it returns.

Usage::

    python benchmarks/env_step.py                      # 1, 10, 100, 1000 agents
    python benchmarks/env_step.py --agents 1 10 --steps 500 --locations

Prints one row per (agents, displays) with steps/s and agent-steps/s, then the cost of the
engine's sparse view of who sees whom (``envs.social_search.seen_pairs``, the array fast
path's input) at ``--sparse-agents`` agents (1,000) on a 10x10 grid, radius 1, displays and
locations on, agent i starting at node i mod 100, beside the stacked ``observe()`` the
PettingZoo dicts are built from (its dense ``n - 1`` slots per agent filled from that view).
No assertions: this is a measurement, not a test.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from envs import social_search_v0
from envs.social_search import SocialSearchConfig, initial_state, observe, seen_pairs, step_world
from social_affect.emotion import LABELS


def make_env(num_agents: int, displays: bool, nodes: int, steps: int, locations: bool) -> Any:
    """A ``social_search_v0`` parallel env on a random connected graph with ``nodes`` nodes."""
    return social_search_v0.parallel_env(
        graph="random",
        graph_params={"n": nodes, "p": 0.05, "seed": 0},
        num_agents=num_agents,
        start_nodes="spread",  # agent i at node i mod N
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


def _best_seconds(function: Any, calls: int, repeats: int = 5) -> float:
    """Best of ``repeats`` mean times of ``calls`` calls, in seconds per call."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            function()
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def measure_sparse_view(num_agents: int, seed: int, states: int = 20) -> None:
    """Print the cost of ``seen_pairs`` (and of ``observe``) on the 10x10-grid setting."""
    config = SocialSearchConfig(
        graph="grid",
        graph_params={"rows": 10, "cols": 10},
        num_agents=num_agents,
        start_nodes="spread",
        object_nodes=None,
        observe_others="radius",
        radius=1,
        displays=True,
        observe_locations=True,
        max_cycles=states + 1,
    )
    rng = np.random.default_rng(seed)
    state = initial_state(config, rng)
    snapshots = []
    for _ in range(states):  # states after random moves, so agents spread over the grid
        moves = rng.integers(config.num_nodes, size=num_agents)
        state, _ = step_world(config, state, moves, rng.integers(len(LABELS), size=num_agents))
        snapshots.append(state)
    pairs = np.mean([len(seen_pairs(config, s)) for s in snapshots])
    calls = max(1, 2000 // max(num_agents // 100, 1) // states)

    def sweep(function: Any) -> Any:
        return lambda: [function(config, s) for s in snapshots]

    sparse = _best_seconds(sweep(seen_pairs), calls) / states
    dense = _best_seconds(sweep(observe), max(1, calls // 4)) / states
    print()
    print(
        f"sparse view at {num_agents:,} agents, 10x10 grid, radius 1, displays + locations "
        f"({pairs:,.0f} pairs seen per step on average):"
    )
    print(f"  seen_pairs  {sparse * 1e6:>10,.0f} us per step")
    print(f"  observe     {dense * 1e6:>10,.0f} us per step (the stacked dense observations)")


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
    parser.add_argument(
        "--sparse-agents",
        type=int,
        default=1000,
        help="agents for the sparse-view measurement (0 skips it)",
    )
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
    if args.sparse_agents:
        measure_sparse_view(args.sparse_agents, args.seed)


if __name__ == "__main__":
    main()
