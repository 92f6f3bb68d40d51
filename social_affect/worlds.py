"""Graphs turned into arrays: the only place the numpy core meets networkx.

Nodes are always renumbered ``0..N-1`` in sorted order of their original labels, so the
same graph gives the same arrays whatever order networkx stored it in.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import networkx as nx
import numpy as np

from .validation import preview, require_int

PAPER_EDGES: tuple[tuple[int, int], ...] = (
    (0, 1), (0, 2), (0, 3), (3, 4), (3, 5), (3, 6),
    (6, 7), (6, 8), (6, 9), (9, 10), (9, 11), (9, 12),
)  # fmt: skip


@dataclass(frozen=True, eq=False)
class World:
    """A connected graph of locations, as arrays.

    Attributes
    ----------
    adjacency : np.ndarray, shape (N, N), bool
        ``adjacency[i, j]`` is True when nodes i and j share an edge (never on the diagonal).
    node_labels : tuple
        Original node label of each renumbered node ``0..N-1`` (sorted order).
    name : str
        Human-readable description (builder and parameters).
    """

    adjacency: np.ndarray
    node_labels: tuple
    name: str = "graph"

    def __post_init__(self) -> None:
        adjacency = np.array(self.adjacency, dtype=bool)
        if adjacency.ndim != 2 or adjacency.shape[0] != adjacency.shape[1]:
            raise ValueError(f"adjacency must be a square matrix, got shape {adjacency.shape}")
        n = adjacency.shape[0]
        if n < 2:
            raise ValueError(f"a world needs at least two nodes, got {n}")
        if not np.array_equal(adjacency, adjacency.T):
            raise ValueError("adjacency must be symmetric (undirected graph)")
        if adjacency.diagonal().any():
            raise ValueError("adjacency must not contain self-loops")
        if len(self.node_labels) != n:
            raise ValueError(f"node_labels has {len(self.node_labels)} entries for {n} nodes")
        if not _is_connected(adjacency):
            raise ValueError("the graph must be connected (every node reachable from node 0)")
        adjacency.setflags(write=False)
        object.__setattr__(self, "adjacency", adjacency)
        object.__setattr__(self, "node_labels", tuple(self.node_labels))

    @property
    def num_nodes(self) -> int:
        """Number of locations N."""
        return self.adjacency.shape[0]

    @property
    def edges(self) -> np.ndarray:
        """Every edge once, as ``(i, j)`` with ``i <= j``, in row order, shape (E, 2) int64."""
        rows, cols = np.nonzero(np.triu(self.adjacency))
        return np.stack([rows, cols], axis=1).astype(np.int64)

    @cached_property
    def _index_of_label(self) -> dict[Any, int]:
        return {label: i for i, label in enumerate(self.node_labels)}

    def node_index(self, label: Any) -> int:
        """Renumbered index of an original node label; ValueError if it is not in the graph.

        Booleans are never node labels (``True == 1`` would otherwise match node 1).
        """
        try:
            index = None if isinstance(label, bool | np.bool_) else self._index_of_label.get(label)
        except TypeError:  # unhashable, so certainly not a node label
            index = None
        if index is None:
            raise ValueError(
                f"node {label!r} is not in the graph (nodes: {preview(self.node_labels)})"
            )
        return index

    def neighbours(self, node: int) -> np.ndarray:
        """Sorted indices of the nodes adjacent to ``node``."""
        return np.flatnonzero(self.adjacency[node])

    def distances(self) -> np.ndarray:
        """All-pairs shortest-path lengths in hops, shape (N, N), int64."""
        n = self.num_nodes
        dist = np.full((n, n), -1, dtype=np.int64)
        for source in range(n):
            dist[source] = _bfs_distances(self.adjacency, source)
        return dist

    def within_hops(self, radius: int) -> np.ndarray:
        """Which nodes lie at most ``radius`` hops from each node.

        A breadth-first search from every node, cut off at ``radius``: cost about N times the
        size of a ball, so small radii stay cheap on large graphs.

        Returns
        -------
        np.ndarray, shape (N, N), bool
            ``[i, j]`` is True when j is within ``radius`` hops of i (always on the diagonal).
        """
        radius = require_int("radius", radius, 0)
        n = self.num_nodes
        within = np.zeros((n, n), dtype=bool)
        graph = self.to_networkx()
        for source in range(n):
            reached = nx.single_source_shortest_path_length(graph, source, cutoff=radius)
            within[source, list(reached)] = True
        return within

    def to_networkx(self) -> nx.Graph:
        """The graph with renumbered nodes 0..N-1."""
        graph = nx.Graph()
        graph.add_nodes_from(range(self.num_nodes))
        rows, cols = np.nonzero(np.triu(self.adjacency))
        graph.add_edges_from(zip(rows.tolist(), cols.tolist(), strict=True))
        return graph


def _bfs_distances(adjacency: np.ndarray, source: int) -> np.ndarray:
    n = adjacency.shape[0]
    dist = np.full(n, -1, dtype=np.int64)
    dist[source] = 0
    frontier = np.zeros(n, dtype=bool)
    frontier[source] = True
    hops = 0
    while frontier.any():
        hops += 1
        reached = adjacency[frontier].any(axis=0) & (dist < 0)
        dist[reached] = hops
        frontier = reached
    return dist


def _is_connected(adjacency: np.ndarray) -> bool:
    return bool((_bfs_distances(adjacency, 0) >= 0).all())


def world_from_networkx(graph: nx.Graph, name: str = "graph") -> World:
    """Build a :class:`World` from an undirected networkx graph.

    Nodes are renumbered in sorted order of their labels (labels must be mutually orderable).
    Raises ValueError for directed graphs, self-loops, fewer than two nodes or a disconnected
    graph.
    """
    if not isinstance(graph, nx.Graph):
        raise TypeError(f"expected a networkx.Graph, got {type(graph).__name__}")
    if graph.is_directed():
        raise ValueError("the graph must be undirected")
    if graph.is_multigraph():
        raise ValueError("the graph must be simple (a networkx.Graph, not a MultiGraph)")
    if graph.number_of_nodes() < 2:
        raise ValueError(f"a world needs at least two nodes, got {graph.number_of_nodes()}")
    if nx.number_of_selfloops(graph):
        raise ValueError("the graph must not contain self-loops")
    try:
        labels = tuple(sorted(graph.nodes))
    except TypeError:
        raise ValueError(
            "node labels must be mutually sortable (e.g. all ints or all str)"
        ) from None
    index = {label: i for i, label in enumerate(labels)}
    adjacency = np.zeros((len(labels), len(labels)), dtype=bool)
    for u, v in graph.edges:
        adjacency[index[u], index[v]] = adjacency[index[v], index[u]] = True
    return World(adjacency=adjacency, node_labels=labels, name=name)


def paper_world() -> World:
    """The paper's 13-node tree of four hubs (nodes 0, 3, 6, 9)."""
    graph = nx.Graph()
    graph.add_nodes_from(range(13))
    graph.add_edges_from(PAPER_EDGES)
    return world_from_networkx(graph, name="paper")


def grid_world(rows: int, cols: int) -> World:
    """A ``rows x cols`` 4-connected grid; node (r, c) becomes index ``r * cols + c``."""
    require_int("rows", rows, 1)
    require_int("cols", cols, 1)
    if rows * cols < 2:
        raise ValueError(f"a grid needs at least two nodes, got rows={rows}, cols={cols}")
    return world_from_networkx(nx.grid_2d_graph(rows, cols), name=f"grid({rows}x{cols})")


def ring_world(n: int) -> World:
    """A cycle of ``n`` nodes (n = 2 is a single edge)."""
    require_int("n", n, 2)
    graph = nx.path_graph(2) if n == 2 else nx.cycle_graph(n)
    return world_from_networkx(graph, name=f"ring({n})")


def random_world(n: int, p: float, rng: np.random.Generator, max_tries: int = 1000) -> World:
    """A connected Erdős–Rényi G(n, p) graph, drawn with ``rng`` until connected.

    Parameters
    ----------
    n : int
        Number of nodes, at least 2.
    p : float
        Edge probability in (0, 1].
    rng : np.random.Generator
        The only source of randomness.
    max_tries : int
        Draws before giving up with a ValueError (p too small for n to be connected).
    """
    require_int("n", n, 2)
    if not 0.0 < float(p) <= 1.0:
        raise ValueError(f"p must lie in (0, 1], got {p}")
    if not isinstance(rng, np.random.Generator):
        raise TypeError("rng must be a numpy.random.Generator")
    upper = np.triu_indices(n, k=1)
    for _ in range(max_tries):
        adjacency = np.zeros((n, n), dtype=bool)
        adjacency[upper] = rng.random(upper[0].size) < p
        adjacency |= adjacency.T
        if _is_connected(adjacency):
            return World(adjacency=adjacency, node_labels=tuple(range(n)), name=f"gnp({n},{p})")
    raise ValueError(f"no connected G({n}, {p}) graph in {max_tries} draws; raise p")


BUILDERS = {"paper": paper_world, "grid": grid_world, "ring": ring_world, "random": random_world}


def build_world(builder: str, params: Mapping[str, Any] | None = None) -> World:
    """Build a world by builder name: ``paper``, ``grid`` (rows, cols), ``ring`` (n), ``random``
    (n, p, rng)."""
    if builder not in BUILDERS:
        raise ValueError(f"unknown graph builder {builder!r}; choose one of {sorted(BUILDERS)}")
    try:
        return BUILDERS[builder](**dict(params or {}))
    except TypeError as error:
        raise ValueError(f"bad parameters for graph builder {builder!r}: {error}") from None


def move_targets(adjacency: np.ndarray) -> np.ndarray:
    """Where each "go to k" action leads from each node.

    Returns
    -------
    np.ndarray, shape (N, N), int64
        ``next_node[i, k]`` is k when k is adjacent to i, else i (the agent stays).
    """
    n = adjacency.shape[0]
    stay = np.broadcast_to(np.arange(n)[:, None], (n, n))
    targets = np.broadcast_to(np.arange(n)[None, :], (n, n))
    return np.where(adjacency, targets, stay).astype(np.int64)


def location_transitions(adjacency: np.ndarray) -> np.ndarray:
    """B for the location factor: deterministic "go to k" moves along edges.

    Returns
    -------
    np.ndarray, shape (N, N, N)
        ``B[j, i, k] = P(next = j | current = i, action = go to k)``: 1 at j = k when k is
        adjacent to i, else 1 at j = i.
    """
    n = adjacency.shape[0]
    next_node = move_targets(adjacency)
    B = np.zeros((n, n, n))
    current, action = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    B[next_node, current, action] = 1.0
    return B
