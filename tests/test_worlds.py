"""Tests for social_affect.worlds: graphs turned into arrays."""

from __future__ import annotations

import dataclasses
import random

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal

from social_affect.worlds import (
    World,
    build_world,
    grid_world,
    location_transitions,
    move_targets,
    paper_world,
    random_world,
    ring_world,
    world_from_networkx,
)

# docs/design.md, "The search task and the agent's model", typed out independently of the
# library's constant.
DOCUMENTED_EDGES = {
    (0, 1), (0, 2), (0, 3), (3, 4), (3, 5), (3, 6),
    (6, 7), (6, 8), (6, 9), (9, 10), (9, 11), (9, 12),
}  # fmt: skip


def _edges(world: World) -> set[tuple[int, int]]:
    rows, cols = np.nonzero(np.triu(world.adjacency))
    return set(zip(rows.tolist(), cols.tolist(), strict=True))


def _reference_transitions(adjacency: np.ndarray) -> np.ndarray:
    """B[j, i, k] by the rule in words: go to k if adjacent, else stay."""
    n = adjacency.shape[0]
    B = np.zeros((n, n, n))
    for i in range(n):
        for k in range(n):
            B[k if adjacency[i, k] else i, i, k] = 1.0
    return B


# --- the paper graph ----------------------------------------------------------------------------


def test_paper_world_has_exactly_the_design_edges():
    world = paper_world()
    assert world.num_nodes == 13
    assert world.node_labels == tuple(range(13))
    assert _edges(world) == DOCUMENTED_EDGES
    assert world.adjacency.dtype == bool
    assert_array_equal(world.adjacency, world.adjacency.T)
    assert not world.adjacency.diagonal().any()


def test_paper_world_is_a_tree_of_four_hubs():
    world = paper_world()
    degrees = world.adjacency.sum(axis=1)
    # hub 0: {1, 2, 3}; hubs 3, 6, 9: their parent and three children
    assert degrees[0] == 3
    assert degrees[3] == degrees[6] == degrees[9] == 4
    leaves = [1, 2, 4, 5, 7, 8, 10, 11, 12]
    assert_array_equal(degrees[leaves], 1)
    assert degrees.sum() == 2 * 12  # 13 nodes, 12 edges: a tree
    assert_array_equal(world.neighbours(3), [0, 4, 5, 6])


def test_paper_world_distances():
    dist = paper_world().distances()
    assert dist.dtype == np.int64
    assert dist[0, 5] == 2  # 0-3-5: the object seen at t = 2 on the shortest path
    assert dist[0, 12] == 4  # 0-3-6-9-12
    assert dist[1, 12] == 5  # 1-0-3-6-9-12
    assert_array_equal(np.diag(dist), 0)


@pytest.mark.parametrize(
    "world",
    [
        paper_world(),
        grid_world(3, 4),
        ring_world(7),
        random_world(12, 0.3, np.random.default_rng(4)),
    ],
)
def test_distances_match_networkx(world):
    expected = dict(nx.all_pairs_shortest_path_length(world.to_networkx()))
    dist = world.distances()
    for i in range(world.num_nodes):
        for j in range(world.num_nodes):
            assert dist[i, j] == expected[i][j]


def test_to_networkx_round_trip():
    world = paper_world()
    graph = world.to_networkx()
    assert sorted(graph.nodes) == list(range(13))
    assert {tuple(sorted(e)) for e in graph.edges} == DOCUMENTED_EDGES
    assert_array_equal(world_from_networkx(graph).adjacency, world.adjacency)


def test_world_is_frozen_and_read_only():
    world = paper_world()
    with pytest.raises(ValueError, match="read-only"):
        world.adjacency[0, 5] = True
    with pytest.raises(dataclasses.FrozenInstanceError):
        world.name = "other"


# --- transitions --------------------------------------------------------------------------------


def test_paper_transitions_by_hand():
    B = location_transitions(paper_world().adjacency)
    assert B.shape == (13, 13, 13)
    assert B[3, 0, 3] == 1.0  # 0 -> 3 is an edge: go
    assert B[0, 0, 5] == 1.0  # 0 - 5 is not an edge: stay
    assert B[0, 0, 0] == 1.0  # "go to 0" from 0 is a stay
    assert B[6, 3, 6] == 1.0 and B[0, 3, 0] == 1.0
    assert B[12, 0, 12] == 0.0


@pytest.mark.parametrize("world", [paper_world(), grid_world(2, 3), ring_world(2), ring_world(5)])
def test_transitions_follow_the_adjacency_rule(world):
    B = location_transitions(world.adjacency)
    assert_array_equal(B, _reference_transitions(world.adjacency))
    assert_array_equal(B.sum(axis=0), np.ones((world.num_nodes, world.num_nodes)))
    assert set(np.unique(B)) <= {0.0, 1.0}


def test_move_targets_agree_with_transitions():
    world = paper_world()
    targets = move_targets(world.adjacency)
    assert targets.dtype == np.int64
    B = location_transitions(world.adjacency)
    n = world.num_nodes
    for i in range(n):
        for k in range(n):
            assert B[targets[i, k], i, k] == 1.0
            assert targets[i, k] == (k if world.adjacency[i, k] else i)


@settings(max_examples=30, deadline=None)
@given(st.integers(2, 12), st.floats(0.2, 1.0), st.integers(0, 2**32 - 1))
def test_random_world_transitions_are_valid(n, p, seed):
    world = random_world(n, p, np.random.default_rng(seed))
    B = location_transitions(world.adjacency)
    assert_array_equal(B, _reference_transitions(world.adjacency))
    assert_array_equal(B.sum(axis=0), 1.0)


# --- networkx conversion and node order ---------------------------------------------------------


def test_string_labels_are_sorted_whatever_the_insertion_order():
    graph = nx.Graph()
    graph.add_nodes_from(["c", "a", "b"])
    graph.add_edges_from([("b", "c"), ("a", "b")])
    world = world_from_networkx(graph)
    assert world.node_labels == ("a", "b", "c")
    # path a - b - c
    assert_array_equal(world.adjacency, [[0, 1, 0], [1, 0, 1], [0, 1, 0]])
    assert world.node_index("b") == 1


def test_shuffled_integer_labels_give_the_same_arrays():
    edges = [(10, 2), (2, 7), (7, 30), (30, 10), (2, 30)]
    labels = [30, 2, 10, 7]
    worlds = []
    for order in range(5):
        shuffler = random.Random(order)
        nodes, shuffled_edges = labels[:], edges[:]
        shuffler.shuffle(nodes)
        shuffler.shuffle(shuffled_edges)
        graph = nx.Graph()
        graph.add_nodes_from(nodes)
        graph.add_edges_from(shuffled_edges)
        worlds.append(world_from_networkx(graph))
    for world in worlds:
        assert world.node_labels == (2, 7, 10, 30)
        assert_array_equal(world.adjacency, worlds[0].adjacency)
    # index: 2 -> 0, 7 -> 1, 10 -> 2, 30 -> 3
    assert _edges(worlds[0]) == {(0, 2), (0, 1), (1, 3), (2, 3), (0, 3)}


def test_node_index_rejects_unknown_labels():
    world = paper_world()
    assert world.node_index(12) == 12
    with pytest.raises(ValueError, match=r"node 13 is not in the graph"):
        world.node_index(13)


def _graph(nodes, edges, directed=False):
    graph = nx.DiGraph() if directed else nx.Graph()
    graph.add_nodes_from(nodes)
    graph.add_edges_from(edges)
    return graph


@pytest.mark.parametrize(
    ("graph", "message"),
    [
        (_graph([0, 1], [(0, 1)], directed=True), "must be undirected"),
        (_graph([0], []), "at least two nodes, got 1"),
        (_graph([], []), "at least two nodes, got 0"),
        (_graph([0, 1, 2, 3], [(0, 1), (2, 3)]), "must be connected"),
        (_graph([0, 1, 2], [(0, 1)]), "must be connected"),  # an isolated node
        (_graph([0, 1], [(0, 1), (1, 1)]), "self-loops"),
        (_graph([1, "a"], [(1, "a")]), "mutually sortable"),
    ],
)
def test_world_from_networkx_rejects_bad_graphs(graph, message):
    with pytest.raises(ValueError, match=message):
        world_from_networkx(graph)


def test_world_from_networkx_needs_a_graph():
    with pytest.raises(TypeError, match=r"expected a networkx\.Graph"):
        world_from_networkx([(0, 1)])


@pytest.mark.parametrize(
    ("adjacency", "labels", "message"),
    [
        (np.zeros((2, 3), dtype=bool), (0, 1), "square matrix"),
        (np.zeros((1, 1), dtype=bool), (0,), "at least two nodes"),
        (np.array([[0, 1], [0, 0]], dtype=bool), (0, 1), "symmetric"),
        (np.array([[1, 1], [1, 0]], dtype=bool), (0, 1), "self-loops"),
        (np.array([[0, 1], [1, 0]], dtype=bool), (0, 1, 2), "node_labels has 3 entries for 2"),
        (np.zeros((3, 3), dtype=bool), (0, 1, 2), "connected"),
    ],
)
def test_world_validates_its_arrays(adjacency, labels, message):
    with pytest.raises(ValueError, match=message):
        World(adjacency=adjacency, node_labels=labels)


# --- grids and rings ----------------------------------------------------------------------------


@pytest.mark.parametrize(("rows", "cols"), [(1, 2), (2, 2), (2, 3), (4, 5), (1, 6)])
def test_grid_world(rows, cols):
    world = grid_world(rows, cols)
    assert world.num_nodes == rows * cols
    # 4-connected: (r, c) ~ (r', c') iff |r - r'| + |c - c'| = 1, index r * cols + c
    for a in range(rows * cols):
        for b in range(rows * cols):
            (ra, ca), (rb, cb) = divmod(a, cols), divmod(b, cols)
            assert world.adjacency[a, b] == (abs(ra - rb) + abs(ca - cb) == 1)
    assert world.adjacency.sum() // 2 == rows * (cols - 1) + cols * (rows - 1)
    assert world.node_labels == tuple((r, c) for r in range(rows) for c in range(cols))


def test_grid_degrees():
    degrees = grid_world(3, 3).adjacency.sum(axis=1)
    # corners 2, edge midpoints 3, centre 4
    assert_array_equal(degrees, [2, 3, 2, 3, 4, 3, 2, 3, 2])


@pytest.mark.parametrize(
    ("rows", "cols", "message"),
    [
        (1, 1, "at least two nodes"),
        (0, 3, "rows must be an integer >= 1, got 0"),
        (3, -1, "cols must be an integer >= 1, got -1"),
        (2.0, 3, "rows must be an integer >= 1, got 2.0"),
        (True, 3, "rows must be an integer >= 1, got True"),
    ],
)
def test_grid_world_rejects_bad_sizes(rows, cols, message):
    with pytest.raises(ValueError, match=message):
        grid_world(rows, cols)


@pytest.mark.parametrize("n", [3, 4, 9])
def test_ring_world(n):
    world = ring_world(n)
    assert world.num_nodes == n
    assert_array_equal(world.adjacency.sum(axis=1), 2)
    for i in range(n):
        for j in range(n):
            assert world.adjacency[i, j] == ((i - j) % n in (1, n - 1))


def test_ring_of_two_is_one_edge():
    world = ring_world(2)
    assert_array_equal(world.adjacency, [[False, True], [True, False]])


@pytest.mark.parametrize("n", [1, 0, 2.5])
def test_ring_world_rejects_bad_sizes(n):
    with pytest.raises(ValueError, match=r"n must be an integer >= 2"):
        ring_world(n)


# --- random graphs ------------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 25), st.floats(0.15, 1.0), st.integers(0, 2**32 - 1))
def test_random_world_is_reproducible_and_connected(n, p, seed):
    first = random_world(n, p, np.random.default_rng(seed))
    second = random_world(n, p, np.random.default_rng(seed))
    assert_array_equal(first.adjacency, second.adjacency)
    assert first.num_nodes == n
    assert (first.distances() >= 0).all()  # every node reachable
    assert nx.is_connected(first.to_networkx())  # and by networkx's own check
    assert_array_equal(first.adjacency, first.adjacency.T)
    assert not first.adjacency.diagonal().any()


def test_random_world_depends_on_the_generator():
    graphs = {random_world(15, 0.3, np.random.default_rng(s)).adjacency.tobytes() for s in range(8)}
    assert len(graphs) > 1


def test_random_world_with_p_one_is_complete():
    world = random_world(6, 1.0, np.random.default_rng(0))
    assert_array_equal(world.adjacency, ~np.eye(6, dtype=bool))


def test_random_world_draws_only_from_the_given_generator():
    rng = np.random.default_rng(11)
    state = rng.bit_generator.state
    np.random.seed(0)  # noqa: NPY002 (the legacy global state must not matter)
    first = random_world(10, 0.4, rng)
    rng.bit_generator.state = state
    np.random.seed(99)  # noqa: NPY002 (the legacy global state must not matter)
    second = random_world(10, 0.4, rng)
    assert_array_equal(first.adjacency, second.adjacency)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"n": 5, "p": 0.0}, ValueError, r"p must lie in \(0, 1\], got 0\.0"),
        ({"n": 5, "p": 1.5}, ValueError, r"p must lie in \(0, 1\]"),
        ({"n": 5, "p": float("nan")}, ValueError, r"p must lie in \(0, 1\]"),
        ({"n": 1, "p": 0.5}, ValueError, r"n must be an integer >= 2"),
        ({"n": 30, "p": 0.001, "max_tries": 3}, ValueError, r"no connected G\(30, 0\.001\)"),
    ],
)
def test_random_world_rejects_bad_parameters(kwargs, error, message):
    with pytest.raises(error, match=message):
        random_world(rng=np.random.default_rng(0), **kwargs)


def test_random_world_needs_a_generator():
    with pytest.raises(TypeError, match=r"numpy\.random\.Generator"):
        random_world(5, 0.5, rng=0)


# --- build_world --------------------------------------------------------------------------------


def test_build_world_by_name():
    assert _edges(build_world("paper")) == DOCUMENTED_EDGES
    assert build_world("grid", {"rows": 2, "cols": 3}).num_nodes == 6
    assert_array_equal(build_world("ring", {"n": 5}).adjacency, ring_world(5).adjacency)
    built = build_world("random", {"n": 8, "p": 0.5, "rng": np.random.default_rng(3)})
    assert_array_equal(built.adjacency, random_world(8, 0.5, np.random.default_rng(3)).adjacency)


def test_build_world_rejects_unknown_builders():
    with pytest.raises(ValueError, match=r"unknown graph builder 'torus'.*'grid'.*'paper'"):
        build_world("torus")


def test_build_world_rejects_bad_parameters():
    with pytest.raises(ValueError, match=r"bad parameters for graph builder 'grid'"):
        build_world("grid", {"rows": 2, "width": 3})


@pytest.mark.parametrize("radius", [0, 1, 2, 5])
def test_within_hops_matches_networkx_distances(radius):
    world = random_world(12, 0.25, np.random.default_rng(radius))
    lengths = dict(nx.all_pairs_shortest_path_length(world.to_networkx()))
    expected = np.array([[lengths[i][j] <= radius for j in range(12)] for i in range(12)])
    np.testing.assert_array_equal(world.within_hops(radius), expected)
    with pytest.raises(ValueError, match="radius"):
        world.within_hops(-1)


def test_multigraphs_are_rejected():
    with pytest.raises(ValueError, match="MultiGraph"):
        world_from_networkx(nx.MultiGraph([(0, 1), (0, 1)]))
