"""The agents.count cap and the run-memory estimate of the per-node who-sees-whom layout."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from envs.social_search import SocialSearchConfig, initial_state, seen_pairs, step_world
from experiments.experiment import MAX_AGENTS, experiment_from_dict
from experiments.sections import MAX_RUN_BYTES, WorldConfig, run_bytes, seen_per_agent


def _grid(count: int, side: int, **world):
    data = {
        "world": {"graph": "grid", "graph_params": {"rows": side, "cols": side}, **world},
        "agents": {"count": count},
    }
    return experiment_from_dict(data, "memory")


def test_the_cap_is_a_million_and_is_checked_first():
    assert MAX_AGENTS == 1_000_000
    with pytest.raises(ValueError, match=r"agents.count = 1000001 is not allowed"):
        _grid(MAX_AGENTS + 1, 10)


def test_a_run_that_would_not_fit_is_refused_with_its_estimate_before_any_agent_is_built():
    tracemalloc.start()
    try:
        with pytest.raises(ValueError) as caught:
            _grid(100_000, 50, start="spread", observe_others="radius", radius=1, steps=10)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    # no agent was built (the world is, to check its parameters)
    assert peak < 2**28, peak
    world = WorldConfig(start="spread", observe_others="radius", radius=1)
    seen = seen_per_agent(world, 100_000, 2_500)
    assert seen == 40 * 9  # forty agents per node, a ball of at most 3 x 3 nodes
    need = sum(run_bytes(2_500, 100_000, 1, 4, True, 0, seen))
    assert need > MAX_RUN_BYTES
    message = str(caught.value)
    assert message.startswith("agents.count = 100000: a run of 100,000 agents on 2,500 nodes")
    assert f"needs about {need / 2**30:,.0f} GiB" in message, message
    assert "each seeing about 360 others' labels" in message, message


def test_the_seen_share_follows_the_start_and_the_mode():
    spread = WorldConfig(start="spread", observe_others="radius", radius=2)
    assert seen_per_agent(spread, 1000, 100) == 10 * 25
    assert seen_per_agent(spread, 50, 100) == 25  # one agent per node at most
    together = WorldConfig(start=0, observe_others="radius", radius=1)
    assert seen_per_agent(together, 1000, 100) == 999  # all on one node: everyone seen
    colocated = WorldConfig(start="spread", observe_others="colocated")
    assert seen_per_agent(colocated, 1000, 100) == 10
    assert seen_per_agent(WorldConfig(observe_others="none"), 1000, 100) == 0

    # the pairs' part: linear in agents at a fixed density (10 per node), quadratic together
    def pairs_part(b: int, world: WorldConfig) -> float:
        n = b // 10
        seen = seen_per_agent(world, b, n)
        return run_bytes(n, b, 1, 4, True, 0, seen)[1] - run_bytes(n, b, 1, 4, False)[1]

    spread1 = WorldConfig(start="spread", observe_others="radius", radius=1)
    assert pairs_part(20_000, spread1) == pytest.approx(2 * pairs_part(10_000, spread1))
    assert pairs_part(20_000, together) > 3.9 * pairs_part(10_000, together)


def test_who_sees_whom_needs_memory_linear_in_agents():
    # 7,200 agents, 2 per node of a 60 x 60 grid: the old (occupied nodes, agents) table
    # alone was 3,600 x 7,200 bools (25 MiB); the per-node lists hold ~ the pairs (~3 MiB)
    config = SocialSearchConfig(
        graph="grid",
        graph_params={"rows": 60, "cols": 60},
        num_agents=7_200,
        start_nodes="spread",
        object_nodes=None,
        observe_others="radius",
        radius=1,
        displays=True,
        observe_locations=True,
    )
    rng = np.random.default_rng(0)
    state = initial_state(config, rng)
    state, _ = step_world(
        config, state, rng.integers(3_600, size=7_200), rng.integers(8, size=7_200)
    )
    tracemalloc.start()
    try:
        view = seen_pairs(config, state)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    # the five output arrays are 40 bytes a pair; everything else is O(agents + pairs)
    assert peak < 40 * len(view) * 4 + 64 * 7_200, (peak, len(view))
    # and the pairs are those of the radius: the grid distance of each pair is at most 1
    rows, cols = np.divmod(state.positions, 60)
    hops = np.abs(rows[view.observer] - rows[view.sender]) + np.abs(
        cols[view.observer] - cols[view.sender]
    )
    assert hops.max() <= 1 and (view.observer != view.sender).all()
    order = view.observer * 7_200 + view.sender
    assert (np.diff(order) > 0).all()  # sorted by observer, then sender, no duplicates
    # every pair within one hop is there: count them per observer from the positions
    at_node = np.bincount(state.positions, minlength=3_600).reshape(60, 60)
    padded = np.pad(at_node, 1)
    ball = (
        padded[1:-1, 1:-1]
        + padded[:-2, 1:-1]
        + padded[2:, 1:-1]
        + padded[1:-1, :-2]
        + padded[1:-1, 2:]
    ).ravel()
    expected = ball[state.positions] - 1
    assert np.array_equal(np.bincount(view.observer, minlength=7_200), expected)
