"""Tests for the engine of the shared search world (``envs.social_search``): pure functions."""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from graph_strategies import graph_and_agents, per_agent
from hypothesis import given, settings
from hypothesis import strategies as st

from envs.social_search import (
    NOT_SEEN,
    SeenView,
    SocialSearchConfig,
    apply_moves,
    initial_state,
    observe,
    off_diagonal,
    others_index,
    seen_by,
    seen_others,
    seen_pairs,
    state_bounds,
    state_layout,
    step_world,
)
from social_affect.seeding import world_rng
from social_affect.worlds import PAPER_EDGES, world_from_networkx

N_PAPER = 13
K = 8


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_vectorised_moves_match_a_per_agent_reference(data):
    graph, n_agents, nodes = graph_and_agents(data, max_agents=6)
    world = world_from_networkx(graph)
    positions = np.array(per_agent(data, nodes, n_agents))
    moves = np.array(per_agent(data, nodes, n_agents))
    acting = np.array(per_agent(data, st.booleans(), n_agents))
    result = apply_moves(world.adjacency, positions, moves, acting)
    for i in range(n_agents):
        expected = (
            moves[i] if acting[i] and graph.has_edge(positions[i], moves[i]) else positions[i]
        )
        assert result[i] == expected


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_seen_others_matches_a_networkx_reference(data):
    graph, n_agents, nodes = graph_and_agents(data, max_agents=5)
    mode = data.draw(st.sampled_from(["none", "everyone", "radius", "colocated"]))
    radius = data.draw(st.integers(0, 3))
    config = SocialSearchConfig(
        graph=graph,
        num_agents=n_agents,
        object_nodes=None,
        observe_others=mode,
        radius=radius,
        displays=True,
    )
    positions = np.array(per_agent(data, nodes, n_agents))
    present = np.array(per_agent(data, st.booleans(), n_agents))
    seen = seen_others(config, positions, present)
    hops = dict(nx.all_pairs_shortest_path_length(graph))
    assert seen.shape == (n_agents, n_agents - 1)
    for i in range(n_agents):
        others = [j for j in range(n_agents) if j != i]
        for slot, j in enumerate(others):
            distance = hops[int(positions[i])][int(positions[j])]
            expected = (
                present[j]
                and {
                    "none": False,
                    "everyone": True,
                    "radius": distance <= radius,
                    "colocated": distance == 0,
                }[mode]
            )
            assert seen[i, slot] == expected, (mode, i, j, distance)


def test_others_index_lists_the_other_agents_in_order():
    assert others_index(3).tolist() == [[1, 2], [0, 2], [0, 1]]
    assert others_index(1).shape == (1, 0)


@pytest.mark.parametrize("n", [1, 2, 3, 7])
def test_off_diagonal_is_the_others_index_gather(n):
    full = np.arange(n * n * 2).reshape(n, n, 2)
    expected = np.take_along_axis(full, others_index(n)[:, :, None], axis=1)
    assert off_diagonal(full).shape == (n, n - 1, 2)
    assert np.array_equal(off_diagonal(full), expected)
    broadcast = np.broadcast_to(np.arange(n), (n, n))  # a row vector seen by everyone
    assert np.array_equal(off_diagonal(broadcast), others_index(n))


def test_step_world_does_not_modify_its_input_state():
    config = SocialSearchConfig(num_agents=2, displays=True)
    state = initial_state(config, world_rng(0))
    before = {k: np.array(getattr(state, k)) for k in ("positions", "found", "active")}
    new, _ = step_world(config, state, np.array([3, 1]), np.array([0, 1]))
    assert new.t == 1 and state.t == 0
    assert new.positions.tolist() == [3, 1]
    for key, value in before.items():
        assert np.array_equal(getattr(state, key), value)
    with pytest.raises(ValueError):
        state.positions[0] = 4  # the snapshot's arrays are read-only


def test_paper_edges_are_what_the_env_moves_along():
    config = SocialSearchConfig()
    graph = nx.Graph(PAPER_EDGES)
    for node in range(N_PAPER):
        for target in range(N_PAPER):
            state = initial_state(config, world_rng(0))
            state = type(state)(**{**state.__dict__, "positions": np.array([node])})
            new, _ = step_world(config, state, np.array([target]))
            moved = int(new.positions[0])
            assert moved == (target if graph.has_edge(node, target) else node)


def test_radius_table_is_built_with_the_configuration():
    config = SocialSearchConfig(
        graph="grid", graph_params={"rows": 4, "cols": 5}, observe_others="radius", radius=2
    )
    assert "within_radius" in vars(config)  # cached at construction, not in the first step
    expected = config.world.distances() <= 2
    np.testing.assert_array_equal(config.within_radius, expected)


# --------------------------------------------------------------------------------------------
# Where a label was felt
# --------------------------------------------------------------------------------------------


def test_a_label_is_read_against_the_node_where_it_was_felt():
    # Paper graph: 0-3 and 0-1 are edges. agent_0 moves 0 -> 1 showing label 2, agent_1
    # moves 3 -> 4 showing label 5: each label was felt before the move, at 0 and at 3.
    config = SocialSearchConfig(
        num_agents=2,
        start_nodes=[0, 3],
        displays=True,
        observe_locations=True,
        observe_others="everyone",
    )
    state = initial_state(config, world_rng(0))
    obs = observe(config, state)
    assert obs["others_labels"].tolist() == [[NOT_SEEN], [NOT_SEEN]]
    assert obs["others_label_nodes"].tolist() == [[N_PAPER], [N_PAPER]]  # nothing felt yet
    assert obs["others_locations"].tolist() == [[3], [0]]
    state, _ = step_world(config, state, np.array([1, 4]), np.array([2, 5]))
    obs = observe(config, state)
    assert obs["others_labels"].tolist() == [[5], [2]]
    assert obs["others_label_nodes"].tolist() == [[3], [0]]
    assert obs["others_locations"].tolist() == [[4], [1]]
    assert state.display_nodes.tolist() == [0, 3]
    state, _ = step_world(config, state, np.array([1, 4]), np.array([0, 0]))  # stay put
    assert observe(config, state)["others_label_nodes"].tolist() == [[4], [1]]


def test_label_nodes_need_both_displays_and_locations():
    for displays, locations in [(True, False), (False, True), (False, False)]:
        config = SocialSearchConfig(
            num_agents=2, displays=displays, observe_locations=locations, observe_others="everyone"
        )
        assert "others_label_nodes" not in observe(config, initial_state(config, world_rng(0)))


def test_display_nodes_are_none_for_agents_that_did_not_act():
    config = SocialSearchConfig(
        num_agents=2,
        objects="per_agent",
        object_nodes=[0, None],  # agent_0 starts on its object and leaves in the first step
        terminate_on_find=True,
        displays=True,
    )
    state = initial_state(config, world_rng(0))
    state, outcome = step_world(config, state, np.array([3, 1]), np.array([4, 6]))
    assert outcome.terminated.tolist() == [True, False]
    assert state.display_nodes.tolist() == [0, 0]  # agent_0 acted in this step
    state, _ = step_world(config, state, np.array([0, 0]), np.array([4, 6]))
    assert state.displayed.tolist() == [NOT_SEEN, 6]
    assert state.display_nodes.tolist() == [N_PAPER, 1]


# --------------------------------------------------------------------------------------------
# The sparse view of who sees whom
# --------------------------------------------------------------------------------------------


def _view_rows(view: SeenView) -> list[tuple[int, ...]]:
    columns = (view.observer, view.sender, view.label, view.label_node, view.sender_node)
    return list(zip(*(c.tolist() for c in columns), strict=True))


def _reference_pairs(config, state, hops) -> list[tuple[int, int]]:
    """Who sees whom, by hand: present observers, present senders, the rule of the mode."""
    if config.observe_others == "none" or not (config.displays or config.observe_locations):
        return []
    present = [i for i in range(config.num_agents) if state.present[i]]
    rule = {
        "everyone": lambda d: True,
        "radius": lambda d: d <= config.radius,
        "colocated": lambda d: d == 0,
    }[config.observe_others]
    positions = state.positions.tolist()
    return [
        (i, j)
        for i in present
        for j in present
        if j != i and rule(hops[positions[i]][positions[j]])
    ]


@settings(max_examples=80, deadline=None)
@given(data=st.data())
def test_seen_pairs_equal_observe_on_random_worlds(data):
    graph, n_agents, nodes = graph_and_agents(data, max_agents=6)
    n_nodes = graph.number_of_nodes()
    config = SocialSearchConfig(
        graph=graph,
        num_agents=n_agents,
        start_nodes=per_agent(data, nodes, n_agents),
        objects="per_agent",  # objects under some agents: finished agents drop out
        object_nodes=per_agent(data, st.one_of(nodes, st.none()), n_agents),
        observe_others=data.draw(st.sampled_from(["none", "everyone", "radius", "colocated"])),
        radius=data.draw(st.integers(0, 3)),
        displays=data.draw(st.booleans()),
        observe_locations=data.draw(st.booleans()),
        terminate_on_find=data.draw(st.booleans()),
        max_cycles=data.draw(st.integers(1, 6)),
    )
    hops = dict(nx.all_pairs_shortest_path_length(graph))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**16)))
    state = initial_state(config, rng)
    while True:
        view = seen_pairs(config, state)
        rows = _view_rows(view)
        assert [(o, s) for o, s, *_ in rows] == _reference_pairs(config, state, hops)
        for array in (view.observer, view.sender, view.label, view.label_node, view.sender_node):
            assert array.dtype == np.int64 and array.shape == (len(view),)
        # Every slot of every observation that is delivered agrees with the view.
        obs = observe(config, state)
        others = others_index(n_agents)
        by_pair = {(o, s): rest for o, s, *rest in rows}
        for i in np.flatnonzero(state.present).tolist():
            for slot, j in enumerate(others[i].tolist()):
                label, label_node, sender_node = by_pair.get((i, j), (K, n_nodes, n_nodes))
                if config.displays:
                    assert obs["others_labels"][i, slot] == label
                if config.observe_locations:
                    assert obs["others_locations"][i, slot] == sender_node
                if config.displays and config.observe_locations:
                    assert obs["others_label_nodes"][i, slot] == label_node
        if not state.active.any():
            break
        moves = rng.integers(n_nodes, size=n_agents)
        labels = rng.integers(K, size=n_agents) if config.displays else None
        state, _ = step_world(config, state, moves, labels)


def test_seen_pairs_on_a_hand_made_world():
    # Agents at nodes 0, 1, 6, 0 of the paper graph (1 is next to 0; 6 is two hops from 0).
    config = SocialSearchConfig(
        num_agents=4,
        start_nodes=[0, 1, 6, 0],
        displays=True,
        observe_locations=True,
        observe_others="radius",
        radius=1,
    )
    state = initial_state(config, world_rng(0))
    state, _ = step_world(config, state, np.array([0, 1, 6, 0]), np.array([1, 2, 3, 4]))
    rows = _view_rows(seen_pairs(config, state))
    assert rows == [
        (0, 1, 2, 1, 1),
        (0, 3, 4, 0, 0),
        (1, 0, 1, 0, 0),
        (1, 3, 4, 0, 0),
        (3, 0, 1, 0, 0),
        (3, 1, 2, 1, 1),
    ]  # agent_2 at node 6 sees nobody and nobody sees it


def test_labelled_keeps_only_pairs_with_a_label():
    config = SocialSearchConfig(
        num_agents=3, displays=True, observe_locations=True, observe_others="everyone"
    )
    state = initial_state(config, world_rng(0))
    view = seen_pairs(config, state)
    assert len(view) == 6  # locations are seen at reset...
    assert len(view.labelled()) == 0  # ...but no label has been shown yet
    state, _ = step_world(config, state, np.array([0, 0, 0]), np.array([1, 2, 3]))
    view = seen_pairs(config, state)
    assert view.labelled() is view
    assert view.label.tolist() == [2, 3, 1, 3, 1, 2]
    with pytest.raises(ValueError):
        view.observer[0] = 1  # read-only


def test_nobody_is_seen_without_displays_or_locations():
    for mode in ("none", "everyone"):
        config = SocialSearchConfig(
            num_agents=3,
            observe_others=mode,
            displays=mode == "none",
            observe_locations=mode == "none",
        )
        assert len(seen_pairs(config, initial_state(config, world_rng(0)))) == 0
    assert len(SeenView.empty()) == 0


def test_seen_pairs_scale_to_a_thousand_agents_like_the_dense_table():
    config = SocialSearchConfig(
        graph="grid",
        graph_params={"rows": 10, "cols": 10},
        num_agents=1000,
        start_nodes="spread",  # agent i at node i mod 100
        object_nodes=None,
        observe_others="radius",
        radius=1,
        displays=True,
        observe_locations=True,
    )
    rng = np.random.default_rng(3)
    state = initial_state(config, rng)
    state, _ = step_world(config, state, rng.integers(100, size=1000), rng.integers(K, size=1000))
    view = seen_pairs(config, state)
    dense = seen_by(config, state.positions, state.present)
    np.fill_diagonal(dense, False)
    observer, sender = np.nonzero(dense)
    assert np.array_equal(view.observer, observer) and np.array_equal(view.sender, sender)
    assert np.array_equal(view.label_node, state.display_nodes[sender])


# --------------------------------------------------------------------------------------------
# Bounds and bad input
# --------------------------------------------------------------------------------------------


def test_state_bounds_are_exact():
    config = SocialSearchConfig(num_agents=2, objects="per_agent", object_nodes=[1, None])
    low, high = state_bounds(config)
    # positions (2) | found (2) | active (2) | objects (2, N = absent)
    assert high.tolist() == [12, 12, 1, 1, 1, 1, 13, 13]
    assert low.tolist() == [0] * 8 and low.dtype == high.dtype == np.int64
    config = SocialSearchConfig(graph="ring", graph_params={"n": 5}, num_agents=3, displays=True)
    low, high = state_bounds(config)
    # positions (3) | found (3) | active (3) | object (1) | displayed (3, K) | felt at (3, N)
    assert high.tolist() == [4] * 3 + [1] * 6 + [5] + [K] * 3 + [5] * 3
    assert low.tolist() == [0] * 16
    assert [name for name, *_ in state_layout(config)] == [
        "positions",
        "found",
        "active",
        "object_nodes",
        "displayed",
        "display_nodes",
    ]


@pytest.mark.parametrize(
    ("moves", "labels", "match"),
    [
        ([0, 13], [0, 0], r"moves must lie in 0\.\.12"),
        ([-1, 0], [0, 0], r"moves must lie in 0\.\.12"),
        ([0, 0], [0, 8], r"labels must lie in 0\.\.7"),
        ([0, 0], [-1, 0], r"labels must lie in 0\.\.7"),
        ([0, 0, 0], [0, 0], r"moves must be an integer array of shape \(2,\)"),
        ([0.0, 1.0], [0, 0], r"moves must be an integer array"),
        ([0, 0], [0], r"labels must be an integer array of shape \(2,\)"),
        ([0, 0], None, "labels are required"),
    ],
)
def test_step_world_rejects_bad_moves_and_labels(moves, labels, match):
    config = SocialSearchConfig(num_agents=2, displays=True)
    state = initial_state(config, world_rng(0))
    with pytest.raises(ValueError, match=match):
        step_world(config, state, np.array(moves), None if labels is None else np.array(labels))


def test_step_world_rejects_labels_when_displays_are_off():
    config = SocialSearchConfig(num_agents=2)
    state = initial_state(config, world_rng(0))
    with pytest.raises(ValueError, match="labels must be None"):
        step_world(config, state, np.array([0, 0]), np.array([0, 0]))
    with pytest.raises(ValueError, match=r"moves must lie in 0\.\.12"):
        step_world(config, state, np.array([0, 13]))


def test_action_mask_rows_are_the_neighbours_and_the_node_itself():
    config = SocialSearchConfig(action_mask=True, num_agents=2, start_nodes=[3, 12])
    obs = observe(config, initial_state(config, world_rng(0)))
    assert obs["action_mask"].dtype == np.int8
    assert np.flatnonzero(obs["action_mask"][0]).tolist() == [0, 3, 4, 5, 6]
    assert np.flatnonzero(obs["action_mask"][1]).tolist() == [9, 12]


def test_the_engine_and_the_shell_import_no_plotting_library():
    import subprocess
    import sys

    code = (
        "import sys\n"
        "import envs.social_search\n"
        "assert 'pettingzoo' not in sys.modules, 'engine imports pettingzoo'\n"
        "from envs import social_search_v0\n"
        "assert 'matplotlib' not in sys.modules, 'matplotlib imported before rendering'\n"
    )
    root = Path(__file__).resolve().parents[1]
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=root, check=False
    )
    assert result.returncode == 0, result.stderr
