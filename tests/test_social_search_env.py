"""Tests for the PettingZoo shell of the shared search world (``envs.social_search_v0``)."""

from __future__ import annotations

import functools
import json
import math
import warnings

import matplotlib
import networkx as nx
import numpy as np
import pytest
from graph_strategies import graph_and_agents, per_agent
from gymnasium import spaces
from hypothesis import given, settings
from hypothesis import strategies as st
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    seed_test,
    state_test,
)

from envs import social_search_v0
from envs.social_search import (
    NOT_SEEN,
    SocialSearchConfig,
    seen_pairs,
)
from social_affect.emotion import LABELS
from social_affect.seeding import world_rng
from social_affect.worlds import PAPER_EDGES, paper_world

matplotlib.use("Agg")  # nothing above imports pyplot, so this still takes effect

N_PAPER = 13
K = len(LABELS)

# Small configurations for PettingZoo's own test utilities (they can be slow with many agents).
CONFORMANCE_CONFIGS = {
    "paper_default": {},
    "three_radius_displays": {
        "num_agents": 3,
        "displays": True,
        "observe_others": "radius",
        "observe_locations": True,
        "start_nodes": [0, 3, 6],
    },
    "per_agent_terminating": {
        # agent_0 starts on its object and leaves in the first step; the others search on.
        "num_agents": 4,
        "objects": "per_agent",
        "object_nodes": [0, "random", None, 12],
        "terminate_on_find": True,
        "displays": True,
        "observe_others": "everyone",
    },
    "single_with_displays": {
        "displays": True,
        "observe_locations": True,
        "observe_others": "colocated",
    },
    "masked": {"num_agents": 2, "action_mask": True, "info_object_node": True},
    "masked_displays": {
        "num_agents": 3,
        "displays": True,
        "observe_others": "radius",
        "observe_locations": True,
        "action_mask": True,
    },
    "flat_masked_displays": {
        "num_agents": 3,
        "displays": True,
        "observe_others": "everyone",
        "observe_locations": True,
        "action_mask": True,
        "flat_observation": True,
    },
    "flat_grid": {
        "graph": "grid",
        "graph_params": {"rows": 3, "cols": 3},
        "num_agents": 2,
        "flat_observation": True,
        "terminate_on_find": True,
    },
}


# --------------------------------------------------------------------------------------------
# Module functions and defaults
# --------------------------------------------------------------------------------------------


def test_module_functions_return_the_three_forms():
    assert issubclass(social_search_v0.raw_env, ParallelEnv)
    assert isinstance(social_search_v0.parallel_env(), social_search_v0.raw_env)
    aec = social_search_v0.env()
    assert isinstance(aec, AECEnv)
    assert isinstance(aec.unwrapped, social_search_v0.raw_env)


def test_defaults_are_the_paper_scenario_one_with_one_agent():
    env = social_search_v0.parallel_env(info_object_node=True)
    assert env.possible_agents == ["agent_0"]
    assert env.max_cycles == 29
    assert np.array_equal(env.world.adjacency, paper_world().adjacency)
    assert env.action_space("agent_0") == spaces.Discrete(N_PAPER)
    assert list(env.observation_space("agent_0").keys()) == ["location", "visible"]
    obs, infos = env.reset(seed=0)
    assert int(obs["agent_0"]["location"]) == 0
    assert int(obs["agent_0"]["visible"]) == 0
    assert infos["agent_0"]["object_node"] == 5
    assert infos["agent_0"]["found"] is False


def test_runner_contract_walk_to_the_object_and_truncate_after_29_steps():
    env = social_search_v0.parallel_env()
    obs, _ = env.reset(seed=11)
    path = [3, 5] + [5] * 27  # 0 -> 3 -> 5, then stay on the object
    locations, visible, rewards, truncated, terminated = [], [], [], [], []
    for move in path:
        obs, rew, term, trunc, _ = env.step({"agent_0": move})
        locations.append(int(obs["agent_0"]["location"]))
        visible.append(int(obs["agent_0"]["visible"]))
        rewards.append(rew["agent_0"])
        truncated.append(trunc["agent_0"])
        terminated.append(term["agent_0"])
    assert locations == [3] + [5] * 28
    assert visible == [0] + [1] * 28
    assert rewards == [0.0, 1.0] + [0.0] * 27  # paid once, in the step of the first sighting
    assert truncated == [False] * 28 + [True]
    assert not any(terminated)  # the paper's agent searches on after finding
    assert env.agents == []


def test_parallel_env_returns_python_types_and_obs_in_space():
    env = social_search_v0.parallel_env(
        **CONFORMANCE_CONFIGS["three_radius_displays"], info_object_node=True
    )
    rng = np.random.default_rng(0)
    obs, infos = env.reset(seed=2)
    for _ in range(10):
        for agent, ob in obs.items():
            assert env.observation_space(agent).contains(ob)
            assert all(np.asarray(v).dtype == np.int64 for v in ob.values())
        for info in infos.values():
            assert {"node", "found", "found_at", "object_node", "t", "display"} <= set(info)
            assert all(type(v) in (int, bool) for v in info.values())
        obs, rew, term, trunc, infos = env.step(
            {a: np.array([rng.integers(N_PAPER), rng.integers(K)]) for a in env.agents}
        )
        assert all(type(r) is float and math.isfinite(r) for r in rew.values())
        assert all(type(v) is bool for v in (*term.values(), *trunc.values()))


# --------------------------------------------------------------------------------------------
# Dynamics
# --------------------------------------------------------------------------------------------


def test_move_to_a_non_adjacent_node_leaves_the_agent_in_place():
    env = social_search_v0.parallel_env()
    env.reset(seed=0)
    moves_and_nodes = [(5, 0), (12, 0), (0, 0), (1, 1), (3, 1), (0, 0), (3, 3), (6, 6)]
    for move, expected in moves_and_nodes:
        obs, *_, infos = env.step({"agent_0": move})
        assert int(obs["agent_0"]["location"]) == expected == infos["agent_0"]["node"]


@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_random_configurations_keep_the_api_invariants(data):
    graph, n_agents, nodes = graph_and_agents(data, max_nodes=7, max_agents=4)
    node_or_special = st.one_of(nodes, st.just("random"), st.none())
    objects = data.draw(st.sampled_from(["shared", "per_agent"]))
    n_objects = 1 if objects == "shared" else n_agents
    env = social_search_v0.parallel_env(
        graph=graph,
        num_agents=n_agents,
        start_nodes=per_agent(data, nodes, n_agents),
        objects=objects,
        object_nodes=per_agent(data, node_or_special, n_objects),
        observe_others=data.draw(st.sampled_from(["none", "everyone", "radius", "colocated"])),
        radius=data.draw(st.integers(0, 2)),
        displays=data.draw(st.booleans()),
        observe_locations=data.draw(st.booleans()),
        terminate_on_find=data.draw(st.booleans()),
        max_cycles=data.draw(st.integers(1, 12)),
        action_mask=data.draw(st.booleans()),
        info_object_node=data.draw(st.booleans()),
    )
    seed = data.draw(st.integers(0, 2**16))
    for i, agent in enumerate(env.possible_agents):
        env.action_space(agent).seed(seed + i)  # reproducible examples for hypothesis
    obs, infos = env.reset(seed=seed)
    steps = 0
    while True:
        assert set(obs) == set(infos)
        for agent, ob in obs.items():
            assert env.observation_space(agent).contains(ob)
            info = infos[agent]
            assert info["node"] == int(ob["location"])
            assert info["t"] == steps
            assert ("object_node" in info) == env.config.info_object_node
            if env.config.info_object_node:
                assert int(ob["visible"]) == int(info["node"] == info["object_node"])
            assert ("action_mask" in ob) == env.config.action_mask
            assert info["found"] == (info["found_at"] >= 0)
        if not env.agents:
            break
        before = list(env.agents)
        actions = {a: env.action_space(a).sample() for a in env.agents}
        obs, rew, term, trunc, infos = env.step(actions)
        steps += 1
        assert set(obs) == set(rew) == set(term) == set(trunc) == set(before)
        assert env.agents == [a for a in before if not (term[a] or trunc[a])]
        assert all(not (term[a] and trunc[a]) for a in before)
    assert steps <= env.max_cycles


def test_visibility_is_exact_and_per_agent_objects_are_private():
    env = social_search_v0.parallel_env(
        num_agents=3, objects="per_agent", object_nodes=[3, 1, 3], start_nodes=[0, 0, 0]
    )
    env.reset(seed=0)
    obs, rew, *_ = env.step({"agent_0": 3, "agent_1": 3, "agent_2": 2})
    # agent_0 stands on its object; agent_1 stands on agent_0's object, not its own.
    assert [int(obs[a]["visible"]) for a in env.possible_agents] == [1, 0, 0]
    assert rew == {"agent_0": 1.0, "agent_1": 0.0, "agent_2": 0.0}
    obs, rew, *_ = env.step({"agent_0": 0, "agent_1": 0, "agent_2": 0})
    obs, rew, *_ = env.step({"agent_0": 3, "agent_1": 1, "agent_2": 3})
    assert [int(obs[a]["visible"]) for a in env.possible_agents] == [1, 1, 1]
    # agent_0 sees its object again but is not paid twice.
    assert rew == {"agent_0": 0.0, "agent_1": 1.0, "agent_2": 1.0}


def test_shared_object_is_found_by_each_agent_separately():
    env = social_search_v0.parallel_env(num_agents=2, object_nodes=1)
    env.reset(seed=0)
    _, rew, *_ = env.step({"agent_0": 1, "agent_1": 2})
    assert rew == {"agent_0": 1.0, "agent_1": 0.0}
    _, rew, _, _, infos = env.step({"agent_0": 0, "agent_1": 0})
    _, rew, _, _, infos = env.step({"agent_0": 0, "agent_1": 1})
    assert rew == {"agent_0": 0.0, "agent_1": 1.0}
    assert infos["agent_0"]["found_at"] == 1 and infos["agent_1"]["found_at"] == 3


def test_an_agent_starting_on_its_object_is_paid_with_the_first_step():
    env = social_search_v0.parallel_env(start_nodes=5, find_reward=2.5)
    obs, infos = env.reset(seed=0)
    assert int(obs["agent_0"]["visible"]) == 1
    assert infos["agent_0"]["found"] is True and infos["agent_0"]["found_at"] == 0
    _, rew, term, *_ = env.step({"agent_0": 3})  # walks away: the reset find is still paid
    assert rew == {"agent_0": 2.5}
    assert term == {"agent_0": False}
    _, rew, *_ = env.step({"agent_0": 5})
    assert rew == {"agent_0": 0.0}


def test_terminate_on_find_removes_the_agent_in_that_step():
    env = social_search_v0.parallel_env(num_agents=2, terminate_on_find=True, start_nodes=[5, 0])
    env.reset(seed=0)
    _, rew, term, trunc, _ = env.step({"agent_0": 5, "agent_1": 3})
    assert term == {"agent_0": True, "agent_1": False}
    assert trunc == {"agent_0": False, "agent_1": False}
    assert rew["agent_0"] == 1.0
    assert env.agents == ["agent_1"]
    obs, rew, term, trunc, _ = env.step({"agent_1": 5})
    assert set(obs) == {"agent_1"} and term == {"agent_1": True}
    assert env.agents == []
    assert env.step({}) == ({}, {}, {}, {}, {})


def test_termination_in_the_last_step_is_not_also_a_truncation():
    env = social_search_v0.parallel_env(terminate_on_find=True, max_cycles=2)
    env.reset(seed=0)
    env.step({"agent_0": 3})
    _, _, term, trunc, _ = env.step({"agent_0": 5})
    assert term == {"agent_0": True} and trunc == {"agent_0": False}


def test_absent_object_is_never_visible_nor_rewarded():
    env = social_search_v0.parallel_env(
        num_agents=3, object_nodes=None, max_cycles=60, info_object_node=True
    )
    obs, infos = env.reset(seed=4)
    assert all(info["object_node"] == -1 for info in infos.values())
    rng = np.random.default_rng(1)
    total = 0.0
    while env.agents:
        obs, rew, _, _, infos = env.step({a: int(rng.integers(N_PAPER)) for a in env.agents})
        assert all(int(o["visible"]) == 0 for o in obs.values())
        assert all(info["found"] is False and info["object_node"] == -1 for info in infos.values())
        total += sum(rew.values())
    assert total == 0.0


# --------------------------------------------------------------------------------------------
# Seeing others: displays and locations
# --------------------------------------------------------------------------------------------


def test_a_label_displayed_in_a_step_is_seen_in_that_steps_observations():
    env = social_search_v0.parallel_env(num_agents=3, displays=True, observe_others="everyone")
    obs, _ = env.reset(seed=0)
    assert all(o["others_labels"].tolist() == [NOT_SEEN, NOT_SEEN] for o in obs.values())
    obs, _, _, _, infos = env.step(
        {"agent_0": np.array([0, 1]), "agent_1": np.array([0, 2]), "agent_2": np.array([0, 3])}
    )
    assert obs["agent_0"]["others_labels"].tolist() == [2, 3]
    assert obs["agent_1"]["others_labels"].tolist() == [1, 3]
    assert obs["agent_2"]["others_labels"].tolist() == [1, 2]
    assert [infos[a]["display"] for a in env.possible_agents] == [1, 2, 3]
    obs, *_ = env.step({a: np.array([0, 7]) for a in env.agents})
    assert obs["agent_1"]["others_labels"].tolist() == [7, 7]


@pytest.mark.parametrize(
    ("mode", "radius", "expected_labels", "expected_locations"),
    [
        # Agents at nodes 0, 1, 6, 0 display labels 1, 2, 3, 4. Node 1 and 0 are adjacent,
        # node 6 is two hops from 0 and three from 1.
        ("none", 1, [8, 8, 8], [13, 13, 13]),
        ("everyone", 1, [2, 3, 4], [1, 6, 0]),
        ("radius", 1, [2, 8, 4], [1, 13, 0]),
        ("radius", 2, [2, 3, 4], [1, 6, 0]),
        ("radius", 0, [8, 8, 4], [13, 13, 0]),
        ("colocated", 5, [8, 8, 4], [13, 13, 0]),
    ],
)
def test_what_agent_0_sees_of_the_others(mode, radius, expected_labels, expected_locations):
    env = social_search_v0.parallel_env(
        num_agents=4,
        start_nodes=[0, 1, 6, 0],
        displays=True,
        observe_locations=True,
        observe_others=mode,
        radius=radius,
    )
    env.reset(seed=0)
    nodes = [0, 1, 6, 0]
    obs, *_ = env.step({f"agent_{i}": np.array([nodes[i], i + 1]) for i in range(4)})
    assert obs["agent_0"]["others_labels"].tolist() == expected_labels
    assert obs["agent_0"]["others_locations"].tolist() == expected_locations


def test_locations_are_seen_at_reset_but_labels_are_not():
    env = social_search_v0.parallel_env(
        num_agents=2,
        start_nodes=[0, 3],
        displays=True,
        observe_locations=True,
        observe_others="everyone",
    )
    obs, _ = env.reset(seed=0)
    assert obs["agent_0"]["others_labels"].tolist() == [NOT_SEEN]
    assert obs["agent_0"]["others_locations"].tolist() == [3]
    assert obs["agent_1"]["others_locations"].tolist() == [0]


def test_locations_without_displays_have_no_label_slots():
    env = social_search_v0.parallel_env(
        num_agents=2, observe_locations=True, observe_others="everyone"
    )
    obs, _ = env.reset(seed=0)
    assert list(obs["agent_0"]) == ["location", "visible", "others_locations"]
    assert env.action_space("agent_0") == spaces.Discrete(N_PAPER)


@pytest.mark.parametrize(
    ("mode", "radius"), [("everyone", 1), ("radius", 1), ("radius", 0), ("colocated", 1)]
)
def test_finished_agents_are_not_seen_after_the_step_they_finish_in(mode, radius):
    env = social_search_v0.parallel_env(
        num_agents=3,
        objects="per_agent",
        object_nodes=[None, 0, None],  # agent_1 starts on its object
        terminate_on_find=True,
        displays=True,
        observe_locations=True,
        observe_others=mode,
        radius=radius,
    )
    env.reset(seed=0)  # everyone at node 0, so every mode sees everyone while they are there
    obs, _, term, *_ = env.step({a: np.array([0, i + 1]) for i, a in enumerate(env.agents)})
    assert term["agent_1"] is True
    # agent_1 acted in this step, so its display and location are still seen...
    assert obs["agent_0"]["others_labels"].tolist() == [2, 3]
    assert obs["agent_0"]["others_locations"].tolist() == [0, 0]
    assert obs["agent_0"]["others_label_nodes"].tolist() == [0, 0]
    assert env.state()[-6:].tolist() == [1, 2, 3, 0, 0, 0]  # displayed | where it was felt
    obs, *_ = env.step({a: np.array([0, 5]) for a in env.agents})
    # ...but not once it has left, although it still stands on node 0.
    assert env.world_state.positions[1] == 0
    assert obs["agent_0"]["others_labels"].tolist() == [NOT_SEEN, 5]
    assert obs["agent_0"]["others_locations"].tolist() == [N_PAPER, 0]
    assert obs["agent_0"]["others_label_nodes"].tolist() == [N_PAPER, 0]
    assert obs["agent_2"]["others_labels"].tolist() == [5, NOT_SEEN]
    # The global state shows "none" for the finished agent's display and where it was felt.
    assert env.state()[-6:].tolist() == [5, NOT_SEEN, 5, 0, N_PAPER, 0]
    with pytest.raises(ValueError, match=r"agent_1.*terminated"):
        env.step(
            {"agent_0": np.array([0, 0]), "agent_1": np.array([0, 0]), "agent_2": np.array([0, 0])}
        )


def test_text_view_shows_none_for_a_finished_agents_display():
    env = social_search_v0.parallel_env(
        num_agents=2, terminate_on_find=True, start_nodes=[5, 0], displays=True, render_mode="ansi"
    )
    env.reset(seed=0)
    env.step({"agent_0": np.array([5, 1]), "agent_1": np.array([3, 2])})
    env.step({"agent_1": np.array([0, 6])})
    rows = {line.split()[0]: line.split() for line in env.render().splitlines()[2:]}
    assert rows["agent_0"][1:] == ["5", "t=0", "-", "done"]
    assert rows["agent_1"][1:] == ["0", "no", "calm", "live"]


def test_single_agent_has_empty_other_slots_and_a_display_action():
    env = social_search_v0.parallel_env(displays=True, observe_locations=True)
    space = env.observation_space("agent_0")
    assert space["others_labels"].shape == (0,)
    assert space["others_locations"].shape == (0,)
    assert env.action_space("agent_0") == spaces.MultiDiscrete([N_PAPER, K])
    obs, _ = env.reset(seed=0)
    assert obs["agent_0"]["others_labels"].shape == (0,)
    assert obs["agent_0"]["others_labels"].dtype == np.int64
    assert space.contains(obs["agent_0"])
    obs, *_ = env.step({"agent_0": np.array([3, 2])})
    assert int(obs["agent_0"]["location"]) == 3
    assert space.contains(obs["agent_0"])


# --------------------------------------------------------------------------------------------
# Seeding and determinism
# --------------------------------------------------------------------------------------------


def test_reset_seed_uses_the_world_stream_of_the_run_seed():
    env = social_search_v0.parallel_env(
        num_agents=3, objects="per_agent", object_nodes="random", info_object_node=True
    )
    _, infos = env.reset(seed=123)
    _, infos_next = env.reset()  # seed=None continues the stream
    reference = world_rng(123)
    first = reference.integers(N_PAPER, size=3).tolist()
    second = reference.integers(N_PAPER, size=3).tolist()
    assert [infos[a]["object_node"] for a in env.possible_agents] == first
    assert [infos_next[a]["object_node"] for a in env.possible_agents] == second
    _, infos_again = env.reset(seed=123)
    assert infos_again == infos


def test_first_unseeded_reset_draws_fresh_entropy():
    def placement() -> list[int]:
        env = social_search_v0.parallel_env(
            num_agents=20, objects="per_agent", object_nodes="random", info_object_node=True
        )
        _, infos = env.reset()
        return [info["object_node"] for info in infos.values()]

    first, second = placement(), placement()
    assert all(0 <= node < N_PAPER for node in first)
    assert first != second  # equal with probability 13**-20


def test_bad_seed_is_rejected():
    env = social_search_v0.parallel_env()
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)


@pytest.mark.parametrize("object_nodes", [None, "random"])
def test_200_steps_are_deterministic_with_several_agents_and_displays(object_nodes):
    config = {
        "num_agents": 5,
        "objects": "per_agent",
        "object_nodes": object_nodes,
        "displays": True,
        "observe_others": "radius",
        "observe_locations": True,
        "max_cycles": 200,
    }
    traces = []
    for _ in range(2):
        env = social_search_v0.parallel_env(**config)
        rng = np.random.default_rng(99)
        trace = [env.reset(seed=7)]
        for _ in range(200):
            actions = {a: np.array([rng.integers(N_PAPER), rng.integers(K)]) for a in env.agents}
            trace.append(env.step(actions))
            trace.append(env.state())
        assert env.agents == []
        traces.append(trace)
    assert _plain(traces[0]) == _plain(traces[1])
    # The trace really moves: agents visit several nodes.
    assert len({tuple(s.tolist()[:5]) for s in traces[0][2::2]}) > 50


def _plain(value):
    """Nested results as plain Python values, for exact comparison."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray | np.generic):
        return (value.dtype.str, value.tolist())
    return value


# --------------------------------------------------------------------------------------------
# Spaces, fresh dicts, state
# --------------------------------------------------------------------------------------------


def test_spaces_are_built_once():
    env = social_search_v0.parallel_env(num_agents=2, displays=True)
    before = (env.observation_space("agent_1"), env.action_space("agent_1"))
    env.reset(seed=0)
    env.step({a: np.array([1, 1]) for a in env.agents})
    assert env.observation_space("agent_1") is before[0]
    assert env.action_space("agent_1") is before[1]
    assert env.action_space("agent_0") is not env.action_space("agent_1")  # seeded separately
    with pytest.raises(ValueError, match="agent_7"):
        env.action_space("agent_7")


def test_step_returns_fresh_dicts_and_arrays():
    env = social_search_v0.parallel_env(num_agents=2, displays=True, observe_others="everyone")
    env.reset(seed=0)
    first = env.step({a: np.array([0, 1]) for a in env.agents})
    first[0]["agent_0"]["others_labels"][:] = 0  # a caller scribbling on its observation...
    first[4]["agent_0"]["node"] = 99
    second = env.step({a: np.array([0, 1]) for a in env.agents})
    for a, b in zip(first, second, strict=True):
        assert a is not b
    assert second[0]["agent_0"] is not first[0]["agent_0"]
    assert second[0]["agent_0"]["others_labels"].tolist() == [1]  # ...changes nothing inside
    assert second[4]["agent_0"]["node"] == 0


def test_state_is_a_global_int_vector_inside_its_space():
    env = social_search_v0.parallel_env(
        num_agents=2, displays=True, start_nodes=[0, 3], object_nodes=None
    )
    with pytest.raises(RuntimeError, match="reset"):
        env.state()
    env.reset(seed=0)
    env.step({"agent_0": np.array([1, 4]), "agent_1": np.array([5, 6])})
    state = env.state()
    assert state.dtype == np.int64
    assert env.state_space.contains(state)
    # positions | found | active | object (N = absent) | displayed | where it was felt
    assert state.tolist() == [1, 5, 0, 0, 1, 1, N_PAPER, 4, 6, 0, 3]


def test_max_cycles_is_assignable_and_validated():
    env = social_search_v0.parallel_env()
    world = env.world
    env.max_cycles = 3
    assert env.config.max_cycles == 3
    assert env.world is world
    env.reset(seed=0)
    truncations = [env.step({"agent_0": 0})[3]["agent_0"] for _ in range(3)]
    assert truncations == [False, False, True]
    with pytest.raises(ValueError, match="max_cycles"):
        env.max_cycles = 0


def test_reset_accepts_options():
    env = social_search_v0.parallel_env()
    obs, infos = env.reset(seed=0, options={"anything": 1})
    assert set(obs) == set(infos) == {"agent_0"}


# --------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "action", [13, -1, 2.0, np.float64(1.0), True, np.bool_(False), "3", None, [1], np.array([1])]
)
def test_bad_discrete_action_names_the_agent_and_the_range(action):
    env = social_search_v0.parallel_env(num_agents=2)
    env.reset(seed=0)
    before = env.state()
    with pytest.raises(ValueError, match=r"agent_1.*0\.\.12"):
        env.step({"agent_0": 1, "agent_1": action})
    assert np.array_equal(env.state(), before)
    assert env.world_state.t == 0


@pytest.mark.parametrize("action", [3, np.int64(3), np.int32(3), np.uint8(3), np.array(3)])
def test_python_and_numpy_integer_actions_are_equivalent(action):
    env = social_search_v0.parallel_env()
    env.reset(seed=0)
    obs, *_ = env.step({"agent_0": action})
    assert int(obs["agent_0"]["location"]) == 3


@pytest.mark.parametrize(
    "action",
    [
        np.array([13, 0]),
        np.array([0, 8]),
        np.array([-1, 0]),
        np.array([1.0, 2.0]),
        np.array([True, False]),
        np.array([1, 2, 3]),
        [1, 2.0],
        (1,),
        5,
        None,
    ],
)
def test_bad_display_action_names_the_agent_and_the_ranges(action):
    env = social_search_v0.parallel_env(num_agents=2, displays=True)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"agent_0.*0\.\.12.*0\.\.7"):
        env.step({"agent_0": action, "agent_1": np.array([0, 0])})


@pytest.mark.parametrize("action", [np.array([3, 2]), [3, 2], (3, 2), np.array([3, 2], np.int8)])
def test_display_actions_may_be_arrays_lists_or_tuples(action):
    env = social_search_v0.parallel_env(num_agents=2, displays=True, observe_others="everyone")
    env.reset(seed=0)
    obs, *_ = env.step({"agent_0": action, "agent_1": np.array([0, 0])})
    assert int(obs["agent_0"]["location"]) == 3
    assert obs["agent_1"]["others_labels"].tolist() == [2]


def test_unknown_missing_and_non_dict_actions_are_rejected():
    env = social_search_v0.parallel_env(num_agents=2)
    with pytest.raises(RuntimeError, match="reset"):
        env.step({"agent_0": 0, "agent_1": 0})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="agent_9"):
        env.step({"agent_0": 0, "agent_1": 0, "agent_9": 0})
    with pytest.raises(ValueError, match=r"missing action for live agent 'agent_1'.*0\.\.12"):
        env.step({"agent_0": 0})
    with pytest.raises(ValueError, match="dict"):
        env.step([0, 0])


def test_bad_action_through_the_aec_form_is_a_value_error():
    aec = social_search_v0.env(num_agents=2)
    aec.reset(seed=0)
    aec.step(1)
    with pytest.raises(ValueError, match=r"agent_1.*0\.\.12"):
        aec.step(99)


def test_the_aec_form_rejects_a_bad_action_when_it_is_given_and_stays_usable():
    aec = social_search_v0.env(num_agents=2)
    aec.reset(seed=0)
    with pytest.raises(ValueError, match=r"'agent_0'.*0\.\.12"):
        aec.step(99)  # the plain conversion would only fail on agent_1's turn
    assert aec.agent_selection == "agent_0"
    aec.step(3)
    aec.step(1)
    assert aec.agent_selection == "agent_0"
    assert int(aec.observe("agent_0")["location"]) == 3


@pytest.mark.parametrize(
    ("config", "field"),
    [
        ({"start_nodes": 99}, "start_nodes"),
        (
            {"start_nodes": N_PAPER},
            r"start_nodes = 13 is not allowed: expected a node index in 0\.\.12",
        ),
        ({"start_nodes": -1}, r"start_nodes = -1 is not allowed"),
        (
            {"object_nodes": N_PAPER},
            r"object_nodes = 13 is not allowed: expected a node index in 0\.\.12",
        ),
        ({"object_nodes": -1}, r"object_nodes = -1 is not allowed"),
        ({"graph": "ring", "graph_params": {"n": 10**6}}, r"1,000,000 nodes.*the limit is 16 GiB"),
        ({"graph": "grid", "graph_params": {"rows": 10**3, "cols": 10**3}}, r"limit is 16 GiB"),
        ({"graph": nx.empty_graph(50_000)}, r"^graph builds a world of 50,000 nodes"),
        ({"num_agents": 2, "start_nodes": [0, 1, 2]}, "start_nodes"),
        ({"num_agents": 0}, "num_agents"),
        ({"num_agents": 2.0}, "num_agents"),
        ({"radius": -1}, "radius"),
        ({"graph": "hexagon"}, "hexagon"),
        ({"graph": nx.Graph([(0, 1), (2, 3)])}, "connected"),
        ({"graph": nx.DiGraph([(0, 1)])}, "undirected"),
        ({"graph": nx.empty_graph(1)}, "two nodes"),
        ({"graph": 13}, "graph"),
        ({"graph": "grid", "graph_params": {"rows": 0, "cols": 3}}, "rows"),
        ({"graph": "ring", "graph_params": {"size": 4}}, "ring"),
        ({"graph": "random", "graph_params": {"n": 10, "p": 0.5}}, "seed"),
        ({"graph": paper_world(), "graph_params": {"n": 3}}, "graph_params"),
        ({"objects": "both"}, "objects"),
        ({"object_nodes": "elsewhere"}, "object_nodes"),
        ({"objects": "per_agent", "num_agents": 2, "object_nodes": [1]}, "object_nodes"),
        ({"observe_others": "some"}, "observe_others"),
        ({"max_cycles": 0}, "max_cycles"),
        ({"find_reward": float("nan")}, "find_reward"),
        ({"displays": "yes"}, "displays"),
        ({"terminate_on_find": 1}, "terminate_on_find"),
        ({"num_agent": 2}, "num_agents"),  # a typo: the message lists the allowed keywords
        ({"render_mode": "video"}, "render_mode"),
    ],
)
def test_bad_configuration_raises_before_anything_runs(config, field):
    with pytest.raises(ValueError, match=field):
        social_search_v0.parallel_env(**config)


# --------------------------------------------------------------------------------------------
# Graphs and node labels
# --------------------------------------------------------------------------------------------


def test_nodes_are_indices_on_every_graph_and_labels_are_refused_by_name():
    grid = {"graph": "grid", "graph_params": {"rows": 2, "cols": 3}}
    env = social_search_v0.parallel_env(
        **grid, num_agents=2, start_nodes=(1, 5), object_nodes=5, info_object_node=True
    )
    obs, infos = env.reset(seed=0)
    assert [int(o["location"]) for o in obs.values()] == [1, 5]  # a tuple is one per agent
    assert infos["agent_0"]["object_node"] == 5
    assert env.world.node_labels[infos["agent_1"]["node"]] == (1, 2)  # the label: display only
    with pytest.raises(ValueError, match=r"start_nodes.*0\.\.5.*\(0, 1\) is the label of node 1"):
        social_search_v0.parallel_env(**grid, start_nodes=(0, 1))
    with pytest.raises(ValueError, match=r"start_nodes\[0\] = \[0, 0\].*label of node 0"):
        social_search_v0.parallel_env(**grid, num_agents=2, start_nodes=[[0, 0], [1, 2]])
    with pytest.raises(ValueError, match=r"object_nodes has 2.*'absent'.*\(1, 1\).*of node 4"):
        social_search_v0.parallel_env(**grid, object_nodes=(1, 1))

    words = nx.Graph([("c", "b"), ("b", "a")])  # a path a - b - c, given out of order
    env = social_search_v0.parallel_env(
        graph=words, start_nodes=2, object_nodes=0, info_object_node=True
    )
    obs, infos = env.reset(seed=0)
    assert int(obs["agent_0"]["location"]) == 2 and infos["agent_0"]["object_node"] == 0
    assert env.world.node_labels[2] == "c"
    obs, *_ = env.step({"agent_0": 1})
    assert int(obs["agent_0"]["location"]) == 1
    with pytest.raises(ValueError, match="'c' is the label of node 2"):
        social_search_v0.parallel_env(graph=words, start_nodes="c")
    sparse = nx.Graph([(2, 7), (7, 30)])  # integer labels that are not 0..N-1: indices still
    assert social_search_v0.parallel_env(graph=sparse, start_nodes=2).config.start_index == (2,)
    with pytest.raises(ValueError, match="30 is the label of node 2"):
        social_search_v0.parallel_env(graph=sparse, start_nodes=30)


def test_start_spread_and_object_absent_are_the_experiment_files_words():
    config = SocialSearchConfig(
        graph="ring", graph_params={"n": 4}, num_agents=6, start_nodes="spread"
    )
    assert config.start_nodes == "spread"
    assert config.start_index == (0, 1, 2, 3, 0, 1)  # agent i at node i mod N
    assert SocialSearchConfig(object_nodes="absent").object_spec == (None,)
    mixed = SocialSearchConfig(
        num_agents=3, objects="per_agent", object_nodes=["absent", None, "random"]
    )
    assert mixed.object_spec == (None, None, "random")
    assert SocialSearchConfig(start_nodes=np.int64(3)).start_nodes == 3
    assert SocialSearchConfig(num_agents=2, start_nodes=np.array([1, 2])).start_nodes == (1, 2)
    with pytest.raises(ValueError, match=r"start_nodes = 'centre'.*or 'spread'"):
        SocialSearchConfig(start_nodes="centre")
    with pytest.raises(ValueError, match=r"start_nodes\[0\] = 'spread'"):
        SocialSearchConfig(num_agents=2, start_nodes=["spread", 0])  # a word for all, not each


def test_the_text_view_shows_a_grids_labels_beside_the_indices():
    env = social_search_v0.parallel_env(
        graph="grid",
        graph_params={"rows": 2, "cols": 3},
        num_agents=2,
        start_nodes=[0, 5],
        object_nodes=4,
        render_mode="ansi",
    )
    env.reset(seed=0)
    lines = env.render().splitlines()
    assert lines[0].endswith("at: 4 (1, 1)") and lines[1].split()[-1] == "label"
    assert lines[3].split()[:2] == ["agent_1", "5"] and lines[3].endswith("(1, 2)")


def test_config_is_frozen_and_describes_itself_as_json():
    config = SocialSearchConfig(num_agents=2, start_nodes=[0, 3], object_nodes="random")
    with pytest.raises(AttributeError):
        config.num_agents = 3
    assert config.start_nodes == (0, 3)
    described = json.loads(json.dumps(config.as_dict()))
    assert described["start_nodes"] == [0, 3]
    assert described["object_nodes"] == ["random"]
    assert described["num_nodes"] == N_PAPER
    env = social_search_v0.raw_env(config)
    assert env.config is config
    with pytest.raises(ValueError, match="not both"):
        social_search_v0.raw_env(config, num_agents=2)


def test_random_builder_takes_a_seed_and_is_reproducible():
    params = {"n": 30, "p": 0.15, "seed": 5}
    a = social_search_v0.parallel_env(graph="random", graph_params=params)
    b = social_search_v0.parallel_env(graph="random", graph_params=dict(params))
    c = social_search_v0.parallel_env(graph="random", graph_params={**params, "seed": 6})
    assert np.array_equal(a.world.adjacency, b.world.adjacency)
    assert not np.array_equal(a.world.adjacency, c.world.adjacency)
    assert a.action_space("agent_0") == spaces.Discrete(30)


# --------------------------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------------------------


def test_render_modes():
    assert social_search_v0.raw_env.metadata["render_modes"] == ["human", "ansi", "rgb_array"]
    env = social_search_v0.parallel_env(num_agents=2, displays=True, render_mode="ansi")
    env.reset(seed=0)
    env.step({"agent_0": np.array([3, 2]), "agent_1": np.array([1, 0])})
    text = env.render()
    assert isinstance(text, str)
    lines = {line.split()[0]: line.split() for line in text.splitlines()[2:]}
    assert lines["agent_0"][1:4] == ["3", "no", "alert"]
    assert lines["agent_1"][1:4] == ["1", "no", "happy"]

    env = social_search_v0.parallel_env(num_agents=2, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    env.step({"agent_0": 3, "agent_1": 1})
    second = env.render()
    assert first.ndim == 3 and first.shape[2] == 3 and first.dtype == np.uint8
    assert first.shape == second.shape and not np.array_equal(first, second)
    env.close()


def test_human_mode_prints_the_text_view(capsys):
    env = social_search_v0.parallel_env(render_mode="human")
    env.reset(seed=0)
    capsys.readouterr()
    assert env.render() is None
    assert "agent_0" in capsys.readouterr().out


def test_render_without_a_mode_warns_and_returns_none():
    env = social_search_v0.parallel_env()
    env.reset(seed=0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert env.render() is None
    assert any("render_mode" in str(w.message) for w in caught)


# --------------------------------------------------------------------------------------------
# PettingZoo's own conformance tests
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(CONFORMANCE_CONFIGS))
def test_pettingzoo_parallel_api(name):
    parallel_api_test(social_search_v0.parallel_env(**CONFORMANCE_CONFIGS[name]), num_cycles=300)


@pytest.mark.parametrize("name", list(CONFORMANCE_CONFIGS))
def test_pettingzoo_parallel_seed(name):
    parallel_seed_test(
        functools.partial(social_search_v0.parallel_env, **CONFORMANCE_CONFIGS[name])
    )


# PettingZoo advises Discrete/Box action spaces; with displays on the issue asks for
# MultiDiscrete([N, K]) (move target, displayed label), so that advisory is expected.
@pytest.mark.filterwarnings("ignore:Action space for each agent probably should be")
# With displays the mask is Gymnasium's MultiDiscrete form, a tuple of arrays, which
# PettingZoo's advisory check expects to be one array; an agent on node 0 of a grid that sees
# nothing has the flat observation [0, 0], which it flags as "all zeros".
@pytest.mark.filterwarnings("ignore:Action mask is not a NumPy array")
@pytest.mark.filterwarnings("ignore:Observation numpy array is all zeros")
@pytest.mark.parametrize("name", list(CONFORMANCE_CONFIGS))
def test_pettingzoo_aec_api_and_seed(name):
    config = CONFORMANCE_CONFIGS[name]
    api_test(social_search_v0.env(**config), num_cycles=300)
    seed_test(functools.partial(social_search_v0.env, **config))


def test_pettingzoo_max_cycles():
    max_cycles_test(social_search_v0)


@pytest.mark.parametrize(
    ("name", "options"),
    [
        ("paper_default", {}),
        ("three_radius_displays", {}),
        ("flat_grid", {"render_agents": "names", "render_layout": "grid"}),
    ],
)
def test_pettingzoo_render(name, options):
    render_test(functools.partial(social_search_v0.env, **CONFORMANCE_CONFIGS[name], **options))


@pytest.mark.parametrize("name", list(CONFORMANCE_CONFIGS))
def test_pettingzoo_state(name):
    config = CONFORMANCE_CONFIGS[name]
    state_test(social_search_v0.env(**config), social_search_v0.parallel_env(**config))


@pytest.mark.parametrize(
    ("graph", "params"),
    [
        ("paper", None),
        ("ring", {"n": 4}),
        ("grid", {"rows": 2, "cols": 3}),
        ("random", {"n": 8, "p": 0.5, "seed": 3}),
    ],
)
def test_envs_pickle_and_deep_copy_for_every_builder(graph, params):
    import copy
    import pickle

    original = social_search_v0.parallel_env(graph=graph, graph_params=params, num_agents=2)
    original.reset(seed=4)
    for clone in (copy.deepcopy(original), pickle.loads(pickle.dumps(original))):
        actions = {a: 1 for a in original.agents}
        assert clone.step(actions)[4] == copy.deepcopy(original).step(actions)[4]


def test_defaults_fit_any_graph():
    ring = social_search_v0.parallel_env(graph="ring", graph_params={"n": 5})
    assert ring.config.start_nodes == 0 and ring.config.object_nodes == "random"
    grid = social_search_v0.parallel_env(
        graph="grid", graph_params={"rows": 2, "cols": 2}, info_object_node=True
    )
    assert grid.config.start_nodes == 0 and grid.config.start_index == (0,)
    _, infos = grid.reset(seed=0)
    assert 0 <= infos["agent_0"]["object_node"] < 4
    paper = social_search_v0.parallel_env(graph=nx.Graph(list(PAPER_EDGES)))
    assert (paper.config.start_nodes, paper.config.object_nodes) == (0, 5)


def test_random_is_never_a_node_since_nodes_are_indices():
    graph = nx.Graph([("random", "x"), ("x", "y")])  # "random" is a label, not a node value
    config = SocialSearchConfig(graph=graph, start_nodes=1, object_nodes="random")
    assert config.object_spec == ("random",)


def test_max_cycles_set_on_the_aec_form_reaches_the_world():
    aec = social_search_v0.env()
    aec.max_cycles = 3
    assert aec.unwrapped.max_cycles == 3
    aec.reset(seed=0)
    for _ in range(3):
        aec.step(0)
    assert aec.truncations["agent_0"] is True


# --------------------------------------------------------------------------------------------
# Where a label was felt, and the engine's sparse view against the dicts
# --------------------------------------------------------------------------------------------


def test_others_label_nodes_give_where_each_seen_label_was_felt():
    env = social_search_v0.parallel_env(
        num_agents=3,
        start_nodes=[0, 3, 12],
        displays=True,
        observe_locations=True,
        observe_others="radius",
        radius=1,
    )
    space = env.observation_space("agent_0")
    assert list(space) == [
        "location",
        "visible",
        "others_labels",
        "others_locations",
        "others_label_nodes",
    ]
    assert space["others_label_nodes"] == spaces.MultiDiscrete([N_PAPER + 1] * 2)
    obs, _ = env.reset(seed=0)
    assert obs["agent_0"]["others_label_nodes"].tolist() == [N_PAPER, N_PAPER]
    # agent_0 goes 0 -> 1 (label 1), agent_1 goes 3 -> 0 (label 2), agent_2 stays at 12.
    obs, *_ = env.step(
        {"agent_0": np.array([1, 1]), "agent_1": np.array([0, 2]), "agent_2": np.array([12, 3])}
    )
    assert obs["agent_0"]["others_labels"].tolist() == [2, NOT_SEEN]
    assert obs["agent_0"]["others_locations"].tolist() == [0, N_PAPER]
    assert obs["agent_0"]["others_label_nodes"].tolist() == [3, N_PAPER]  # felt at 3, now at 0
    assert obs["agent_1"]["others_label_nodes"].tolist() == [0, N_PAPER]
    assert obs["agent_2"]["others_label_nodes"].tolist() == [N_PAPER, N_PAPER]


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_seen_pairs_equal_the_pettingzoo_observations(data):
    graph, n_agents, nodes = graph_and_agents(data, max_nodes=7, max_agents=5)
    n_nodes = graph.number_of_nodes()
    env = social_search_v0.parallel_env(
        graph=graph,
        num_agents=n_agents,
        start_nodes=per_agent(data, nodes, n_agents),
        objects="per_agent",
        object_nodes=per_agent(data, st.one_of(nodes, st.none()), n_agents),
        observe_others=data.draw(st.sampled_from(["everyone", "radius", "colocated"])),
        radius=data.draw(st.integers(0, 2)),
        displays=True,
        observe_locations=True,
        terminate_on_find=data.draw(st.booleans()),
        max_cycles=data.draw(st.integers(1, 8)),
    )
    seed = data.draw(st.integers(0, 2**16))
    for i, agent in enumerate(env.possible_agents):
        env.action_space(agent).seed(seed + i)
    obs, _ = env.reset(seed=seed)
    while True:
        expected = []  # (observer, sender, label, label node, sender node) read off the dicts
        for agent, ob in obs.items():
            i = int(agent.split("_")[1])
            others = [j for j in range(n_agents) if j != i]
            for slot, j in enumerate(others):
                if ob["others_locations"][slot] != n_nodes:
                    expected.append(
                        (
                            i,
                            j,
                            int(ob["others_labels"][slot]),
                            int(ob["others_label_nodes"][slot]),
                            int(ob["others_locations"][slot]),
                        )
                    )
                else:  # not seen: no label either
                    assert ob["others_labels"][slot] == NOT_SEEN
                    assert ob["others_label_nodes"][slot] == n_nodes
        view = seen_pairs(env.config, env.world_state)
        got = list(
            zip(
                *(
                    a.tolist()
                    for a in (
                        view.observer,
                        view.sender,
                        view.label,
                        view.label_node,
                        view.sender_node,
                    )
                ),
                strict=True,
            )
        )
        assert got == sorted(expected)
        if not env.agents:
            break
        obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})


# --------------------------------------------------------------------------------------------
# Options for RL users: action mask, flat observations, ground truth in infos
# --------------------------------------------------------------------------------------------


def test_object_node_is_in_infos_only_when_asked_for():
    _, infos = social_search_v0.parallel_env().reset(seed=0)
    assert "object_node" not in infos["agent_0"]
    _, infos = social_search_v0.parallel_env(info_object_node=True).reset(seed=0)
    assert infos["agent_0"]["object_node"] == 5


def test_action_mask_marks_the_neighbours_and_staying():
    env = social_search_v0.parallel_env(num_agents=2, start_nodes=[0, 6], action_mask=True)
    space = env.observation_space("agent_0")["action_mask"]
    assert space == spaces.Box(0, 1, (N_PAPER,), np.int8)
    obs, _ = env.reset(seed=0)
    graph = nx.Graph(PAPER_EDGES)
    for _ in range(6):
        for agent, ob in obs.items():
            node = int(ob["location"])
            expected = [int(k == node or graph.has_edge(node, k)) for k in range(N_PAPER)]
            assert ob["action_mask"].dtype == np.int8
            assert ob["action_mask"].tolist() == expected, (agent, node)
        obs, *_ = env.step({a: int(np.flatnonzero(o["action_mask"])[-1]) for a, o in obs.items()})
    assert [int(o["location"]) for o in obs.values()] != [0, 6]  # the agents did move


def test_masked_samples_always_move_or_stay_on_purpose():
    env = social_search_v0.parallel_env(
        num_agents=3, displays=True, observe_others="everyone", action_mask=True, max_cycles=40
    )
    space = env.observation_space("agent_0")["action_mask"]
    assert isinstance(space, spaces.Tuple)
    for i, agent in enumerate(env.possible_agents):
        env.action_space(agent).seed(i)
    obs, _ = env.reset(seed=0)
    graph = nx.Graph(PAPER_EDGES)
    moved = 0
    for _ in range(40):
        actions = {}
        for agent, ob in obs.items():
            _, labels = ob["action_mask"]
            assert labels.tolist() == [1] * K and space.contains(ob["action_mask"])
            action = env.action_space(agent).sample(mask=ob["action_mask"])
            node, target = int(ob["location"]), int(action[0])
            assert target == node or graph.has_edge(node, target)
            actions[agent] = action
        before = {a: int(o["location"]) for a, o in obs.items()}
        obs, *_ = env.step(actions)
        moved += sum(int(obs[a]["location"]) != before[a] for a in obs)
    assert moved > 60  # of 120 agent-steps; unmasked, most random targets are no-ops


@pytest.mark.parametrize("name", ["flat_masked_displays", "flat_grid"])
def test_flat_observations_are_the_dict_laid_end_to_end(name):
    config = CONFORMANCE_CONFIGS[name]
    flat = social_search_v0.parallel_env(**config)
    plain = social_search_v0.parallel_env(**{**config, "flat_observation": False})
    space = flat.observation_space("agent_0")
    assert isinstance(space, spaces.Box) and space.dtype == np.int64
    keys = [k for k in plain.observation_space("agent_0") if k != "action_mask"]
    sizes = [int(np.prod(plain.observation_space("agent_0")[k].shape)) for k in keys]
    assert space.shape == (sum(sizes),)
    highs = [
        plain.observation_space("agent_0")[k].n - 1
        if isinstance(plain.observation_space("agent_0")[k], spaces.Discrete)
        else plain.observation_space("agent_0")[k].nvec - 1
        for k in keys
    ]
    assert space.high.tolist() == np.concatenate([np.ravel(h) for h in highs]).tolist()
    assert space.low.tolist() == [0] * sum(sizes)
    rng = np.random.default_rng(5)
    (obs_f, info_f), (obs_p, _) = flat.reset(seed=3), plain.reset(seed=3)
    while True:
        for agent in obs_p:
            assert space.contains(obs_f[agent])
            expected = np.concatenate([np.ravel(obs_p[agent][k]) for k in keys])
            assert obs_f[agent].tolist() == expected.tolist()
            if "action_mask" in obs_p[agent]:
                # Not in the Box: where PettingZoo looks for it with non-dict observations.
                got, want = info_f[agent]["action_mask"], obs_p[agent]["action_mask"]
                assert len(got) == len(want) == 2
                assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))
            else:
                assert "action_mask" not in info_f[agent]
        if not plain.agents:
            break
        actions = {}
        for agent in plain.agents:
            move = int(rng.integers(plain.world.num_nodes))
            actions[agent] = np.array([move, rng.integers(K)]) if "displays" in config else move
        obs_f, *_, info_f = flat.step(actions)
        obs_p, *_ = plain.step(actions)
    assert flat.agents == []


def test_flat_observation_of_a_single_agent():
    env = social_search_v0.parallel_env(flat_observation=True, displays=True)
    assert env.observation_space("agent_0") == spaces.Box(
        np.array([0, 0]), np.array([N_PAPER - 1, 1]), dtype=np.int64
    )
    obs, _ = env.reset(seed=0)
    assert obs["agent_0"].tolist() == [0, 0]
    obs, *_ = env.step({"agent_0": np.array([3, 1])})
    obs, *_ = env.step({"agent_0": np.array([5, 1])})
    assert obs["agent_0"].tolist() == [5, 1]


def test_parse_action_is_the_check_both_forms_use():
    from envs.social_search_env import parse_action

    config = SocialSearchConfig(displays=True)
    assert parse_action(config, "agent_0", [3, 2]) == (3, 2)
    assert parse_action(config, "agent_0", np.array([12, 7])) == (12, 7)
    with pytest.raises(ValueError, match=r"'agent_4'.*0\.\.12.*0\.\.7"):
        parse_action(config, "agent_4", [13, 0])
    assert parse_action(SocialSearchConfig(), "agent_0", np.int8(4)) == 4
    with pytest.raises(ValueError, match="agent_0"):
        parse_action(SocialSearchConfig(), "agent_0", True)


# --------------------------------------------------------------------------------------------
# Rendering options
# --------------------------------------------------------------------------------------------


def test_agents_get_distinct_colours_at_any_count():
    from envs.rendering import agent_colours

    for n in (1, 7, 15, 60):
        colours = agent_colours(n)
        assert colours.shape == (n, 4)
        assert len({tuple(np.round(c, 6)) for c in colours.tolist()}) == n


def test_grid_layout_places_nodes_on_their_rows_and_columns():
    from envs.rendering import is_grid, node_positions

    config = SocialSearchConfig(graph="grid", graph_params={"rows": 2, "cols": 3})
    assert is_grid(config) and not is_grid(SocialSearchConfig())
    xy = node_positions(config, "grid")
    # Nodes are the labels (r, c) in sorted order: x is the column, y runs down the rows.
    assert xy.tolist() == [[0, 0], [1, 0], [2, 0], [0, -1], [1, -1], [2, -1]]


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"render_layout": "grid"}, "grid"),
        ({"render_layout": "hex"}, "render_layout"),
        ({"render_agents": "faces"}, "render_agents"),
    ],
)
def test_bad_render_options_are_rejected_up_front(options, match):
    with pytest.raises(ValueError, match=match):
        social_search_v0.parallel_env(render_mode="rgb_array", **options)


def test_names_style_and_grid_layout_draw_a_different_picture():
    grid = {"graph": "grid", "graph_params": {"rows": 3, "cols": 3}, "num_agents": 3}
    actions = {"agent_0": np.array([1, 2]), "agent_1": np.array([3, 4]), "agent_2": [0, 6]}
    images = {}
    for style, layout in [("labels", "spring"), ("names", "spring"), ("names", "grid")]:
        env = social_search_v0.parallel_env(
            **grid,
            displays=True,
            render_mode="rgb_array",
            render_agents=style,
            render_layout=layout,
        )
        env.reset(seed=0)
        env.step(actions)
        images[style, layout] = env.render()
        env.close()
    shapes = {image.shape for image in images.values()}
    assert len(shapes) == 1 and next(iter(shapes))[2] == 3
    pictures = list(images.values())
    for i in range(3):
        for j in range(i):
            assert not np.array_equal(pictures[i], pictures[j])
