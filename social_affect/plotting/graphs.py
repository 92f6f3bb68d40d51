"""The world graph: a deterministic layout, the graph (Fig. 2a), agents on it at one t.

The object's node. Fig. 2a, the snapshots and the animation mark it the same way (a red ring
on a pale red node, :data:`OBJECT_EDGE` / :data:`OBJECT_FILL`). Traces of multi-agent runs do
not store where the object is, so unless the caller names the node(s), they are read from
the run (:func:`seen_object_nodes`): every node where some agent's ``visible`` was true.
The world's visibility is exact (an agent sees its object exactly when on its node), so each
such node is an object's node; an object nobody saw is not marked (pass ``object_nodes``, for
instance ``provenance.json``'s ``world.object`` when it is a fixed node, to mark it anyway).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from matplotlib.collections import LineCollection
from matplotlib.lines import Line2D

from .canvas import finish, new_figure
from .style import LABEL_COLOURS, _label_legend, _wrapped
from .tables import _one_run, _require_columns

if TYPE_CHECKING:
    from collections.abc import Sequence

    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

OBJECT_EDGE = "red"
"""Ring colour of the object's node (no label colour is this pure red)."""
OBJECT_FILL = "#fde0e0"
START_EDGE, START_FILL = "tab:blue", "#dbe9f6"


def _edge_array(edges, num_nodes: int) -> np.ndarray:
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    if num_nodes < 1:
        raise ValueError(f"num_nodes must be >= 1, got {num_nodes}")
    if edges.size and (edges.min() < 0 or edges.max() >= num_nodes):
        raise ValueError(
            f"edges name nodes outside 0..{num_nodes - 1} (found {edges.min()}..{edges.max()})"
        )
    return edges


def _grid_shape(edges: np.ndarray, num_nodes: int) -> tuple[int, int] | None:
    """(rows, cols) if the edges are exactly a 4-connected grid numbered r·cols + c."""
    have = {tuple(sorted(e)) for e in edges.tolist()}
    for cols in range(2, num_nodes):
        if num_nodes % cols:
            continue
        rows = num_nodes // cols
        if rows < 2:
            continue
        index = np.arange(num_nodes).reshape(rows, cols)
        grid = np.concatenate(
            [
                np.stack([index[:, :-1].ravel(), index[:, 1:].ravel()], axis=1),
                np.stack([index[:-1, :].ravel(), index[1:, :].ravel()], axis=1),
            ]
        )
        if len(grid) == len(have) and {tuple(e) for e in grid.tolist()} == have:
            return rows, cols
    return None


def _hops(edges: np.ndarray, num_nodes: int) -> np.ndarray:
    """All-pairs hop distances by repeated frontier expansion (unreachable = max + 1)."""
    adjacency = np.zeros((num_nodes, num_nodes), dtype=bool)
    adjacency[edges[:, 0], edges[:, 1]] = True
    adjacency[edges[:, 1], edges[:, 0]] = True
    dist = np.full((num_nodes, num_nodes), -1, dtype=np.int64)
    np.fill_diagonal(dist, 0)
    reached = np.eye(num_nodes, dtype=bool)
    frontier = reached.copy()
    step = 0
    while frontier.any():
        step += 1
        frontier = (frontier.astype(np.uint8) @ adjacency.astype(np.uint8) > 0) & ~reached
        dist[frontier] = step
        reached |= frontier
    dist[dist < 0] = step + 1
    return dist


def _tree_layout(edges: np.ndarray, num_nodes: int, root: int = 0) -> np.ndarray:
    children: dict[int, list[int]] = {i: [] for i in range(num_nodes)}
    neighbours: dict[int, list[int]] = {i: [] for i in range(num_nodes)}
    for a, b in edges.tolist():
        neighbours[a].append(b)
        neighbours[b].append(a)
    order, parent, depth = [root], {root: -1}, {root: 0}
    for node in order:  # breadth first; the list grows as we go
        for nxt in sorted(neighbours[node]):
            if nxt not in parent:
                parent[nxt], depth[nxt] = node, depth[node] + 1
                children[node].append(nxt)
                order.append(nxt)
    x = np.zeros(num_nodes)
    next_leaf = [0.0]

    def place(node: int) -> float:  # leaves left to right, parents over their children
        if not children[node]:
            x[node] = next_leaf[0]
            next_leaf[0] += 1.0
        else:
            x[node] = np.mean([place(c) for c in children[node]])
        return x[node]

    place(root)
    y = -np.array([depth[i] for i in range(num_nodes)], dtype=float)
    return np.stack([x, y], axis=1)


def graph_layout(edges, num_nodes: int) -> np.ndarray:
    """Node positions for drawing a graph; deterministic, no randomness.

    A 4-connected grid (nodes numbered ``r·cols + c``, as the grid world numbers them) is
    drawn as a grid; a tree as layers from node 0 with parents over their children; any
    other graph by classical multidimensional scaling of its hop distances.

    Parameters
    ----------
    edges : array-like, shape (E, 2)
        Renumbered nodes ``0..N-1``.
    num_nodes : int

    Returns
    -------
    np.ndarray, shape (N, 2)
    """
    edges = _edge_array(edges, num_nodes)
    if num_nodes == 1:
        return np.zeros((1, 2))
    shape = _grid_shape(edges, num_nodes)
    if shape is not None:
        _, cols = shape
        index = np.arange(num_nodes)
        return np.stack([index % cols, -(index // cols)], axis=1).astype(float)
    dist = _hops(edges, num_nodes)
    connected = bool((dist <= num_nodes - 1).all())
    if connected and len({tuple(sorted(e)) for e in edges.tolist()}) == num_nodes - 1:
        return _tree_layout(edges, num_nodes)
    squared = dist.astype(float) ** 2
    centring = np.eye(num_nodes) - 1.0 / num_nodes
    gram = -0.5 * centring @ squared @ centring
    values, vectors = np.linalg.eigh(gram)
    top = np.argsort(values)[::-1][:2]
    positions = vectors[:, top] * np.sqrt(np.maximum(values[top], 1e-12))
    signs = np.sign(positions[np.argmax(np.abs(positions), axis=0), [0, 1]])
    return positions * np.where(signs == 0, 1.0, signs)  # fix the eigenvectors' sign


def _draw_graph(
    ax: Axes, positions: np.ndarray, edges: np.ndarray, *, node_size: float, numbers: bool
) -> None:
    segments = positions[edges] if len(edges) else np.zeros((0, 2, 2))
    ax.add_collection(LineCollection(segments, colors="0.6", linewidths=1.0, zorder=1))
    ax.scatter(
        positions[:, 0], positions[:, 1], s=node_size, color="white", edgecolors="0.35",
        linewidths=1.0, zorder=2,
    )  # fmt: skip
    if numbers:
        for i, (x, y) in enumerate(positions):
            ax.text(x, y, str(i), ha="center", va="center", fontsize=8, zorder=3)
    span = np.ptp(positions, axis=0)
    pad = np.maximum(0.08 * span.max(), 0.5)
    ax.set_xlim(positions[:, 0].min() - pad, positions[:, 0].max() + pad)
    ax.set_ylim(positions[:, 1].min() - pad, positions[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_axis_off()


def _mark_nodes(ax: Axes, xy: np.ndarray, size: float, edge: str, fill: str, name: str) -> Line2D:
    """Ring the nodes at ``xy`` (shape (k, 2)) over the plain ones; their legend handle."""
    ax.scatter(xy[:, 0], xy[:, 1], s=size, color=fill, edgecolors=edge, linewidths=2.4,
               zorder=2.5)  # fmt: skip
    return Line2D([], [], marker="o", linestyle="", markersize=9, color=fill,
                  markeredgecolor=edge, markeredgewidth=2.0, label=name)  # fmt: skip


def seen_object_nodes(run: pd.DataFrame) -> list[int]:
    """The nodes where some agent of ``run`` saw its object (``visible``), sorted.

    See the module notes: an object's node in a world of exact visibility; empty when the
    run has no ``visible`` column or nobody saw anything.
    """
    if "visible" not in run or "node" not in run:
        return []
    return sorted({int(n) for n in run.loc[run["visible"].astype(bool), "node"]})


def _object_nodes(run: pd.DataFrame, object_nodes, num_nodes: int) -> list[int]:
    """``object_nodes`` checked (one node, several, or None: read from the run)."""
    if object_nodes is None:
        return seen_object_nodes(run)
    nodes = np.atleast_1d(np.asarray(object_nodes, dtype=np.int64))
    if nodes.size and (nodes.min() < 0 or nodes.max() >= num_nodes):
        raise ValueError(f"object_nodes must be nodes in 0..{num_nodes - 1}, got {nodes.tolist()}")
    return sorted(set(nodes.tolist()))


def _node_size(num_nodes: int) -> float:
    return float(np.clip(6000.0 / num_nodes, 12.0, 420.0))


def graph_figure(
    edges,
    num_nodes: int,
    path: str | os.PathLike | None = None,
    *,
    start_node: int | None = None,
    object_node: int | None = None,
    title: str = "",
    dpi: int = 100,
) -> Figure | Path:
    """The world graph (paper Fig. 2a): numbered nodes, the agents' start and the object.

    Parameters
    ----------
    edges : array-like, shape (E, 2)
        Renumbered nodes, e.g. ``provenance.json`` → ``world.edges``.
    num_nodes : int
    start_node, object_node : int, optional
        Ringed in blue (where agents start) and marked with a red cross (the object).

    Returns
    -------
    Figure or Path
        The Figure, or with a ``path`` the PNG written there (:func:`.canvas.finish`).
    """
    edges = _edge_array(edges, num_nodes)
    positions = graph_layout(edges, num_nodes)
    span = np.ptp(positions, axis=0) + 1.0
    aspect = float(np.clip(span[0] / span[1], 0.6, 2.2))
    fig = new_figure(figsize=(4.2 * aspect ** 0.5 + 0.4, 4.2 / aspect ** 0.5 + 0.6),
                     layout="constrained")  # fmt: skip
    ax = fig.subplots()
    size = _node_size(num_nodes)
    _draw_graph(ax, positions, edges, node_size=size, numbers=num_nodes <= 60)
    handles = []
    for node, colour, fill, name in (
        (start_node, START_EDGE, START_FILL, "agent starts"),
        (object_node, OBJECT_EDGE, OBJECT_FILL, "object"),
    ):
        if node is None:
            continue
        handles.append(_mark_nodes(ax, positions[[node]], size, colour, fill, name))
    if handles:
        ax.legend(handles=handles, loc="upper right", fontsize=8, frameon=False)
    ax.set_title(_wrapped(title, 4.0, 10), fontsize=10)
    return finish(fig, path, dpi)


def _agent_offsets(nodes: np.ndarray, spacing: float) -> np.ndarray:
    """Spread agents sharing a node on a small ring around it (deterministic, by agent order)."""
    offsets = np.zeros((len(nodes), 2))
    order = np.argsort(nodes, kind="stable")
    sorted_nodes = nodes[order]
    starts = np.r_[0, np.flatnonzero(np.diff(sorted_nodes)) + 1]
    counts = np.diff(np.r_[starts, len(nodes)])
    rank = np.arange(len(nodes)) - np.repeat(starts, counts)
    size = np.repeat(counts, counts)
    angle = 2 * np.pi * rank / np.maximum(size, 1) + np.pi / 2
    radius = np.where(size > 1, spacing * np.minimum(1.0, 0.35 + 0.1 * size), 0.0)
    offsets[order] = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)
    return offsets


def draw_graph_snapshot(
    ax: Axes,
    step: pd.DataFrame,
    edges,
    num_nodes: int,
    positions: np.ndarray | None = None,
    object_nodes: Sequence[int] = (),
) -> Line2D | None:
    """Draw the graph, the object's node(s) ringed, and every agent at its node at one t,
    coloured by its label.

    Returns the object's legend handle (None without ``object_nodes``). The agents are the
    axes' last collection, for an animation to move.
    """
    edges = _edge_array(edges, num_nodes)
    positions = graph_layout(edges, num_nodes) if positions is None else positions
    _draw_graph(ax, positions, edges, node_size=_node_size(num_nodes), numbers=num_nodes <= 30)
    handle = None
    if len(object_nodes):
        xy = positions[np.asarray(object_nodes, dtype=np.int64)]
        handle = _mark_nodes(ax, xy, _node_size(num_nodes), OBJECT_EDGE, OBJECT_FILL, "object")
    step = step.sort_values("agent", kind="stable") if "agent" in step else step
    nodes = step["node"].to_numpy(dtype=np.int64)
    xy = positions[nodes] + _agent_offsets(nodes, 0.28)
    colours = [LABEL_COLOURS.get(str(label), "0.5") for label in step["label"]]
    ax.scatter(xy[:, 0], xy[:, 1], c=colours, s=max(8.0, _node_size(num_nodes) * 0.35),
               edgecolors="black", linewidths=0.5, zorder=5)  # fmt: skip
    return handle


def graph_snapshot_figure(
    run: pd.DataFrame,
    edges,
    num_nodes: int,
    path: str | os.PathLike | None = None,
    t: int | None = None,
    title: str = "",
    dpi: int = 100,
    object_nodes: int | Sequence[int] | None = None,
) -> Figure | Path:
    """The graph at one step of one run, every agent on its node coloured by its label.

    ``t`` defaults to the run's last step. Agents sharing a node sit on a small ring round it;
    a grid world is drawn as a grid (see :func:`graph_layout`). The object's node(s) are
    ringed in red: ``object_nodes`` when given (``()`` for none), else the nodes where an
    agent of the run saw its object (:func:`seen_object_nodes`, see the module notes).
    Returns the Figure, or with a ``path`` the PNG written there.
    """
    run = _one_run(run, one_agent=False)
    _require_columns(run, ["t", "node", "label"], "the run")
    t = int(run["t"].max()) if t is None else int(t)
    step = run[run["t"] == t]
    if step.empty:
        raise ValueError(f"the run has no rows at t = {t} (t runs {run['t'].min()}..)")
    objects = _object_nodes(run, object_nodes, num_nodes)
    fig = new_figure(figsize=(5.4, 4.6), layout="constrained")
    ax = fig.subplots()
    handle = draw_graph_snapshot(ax, step, edges, num_nodes, object_nodes=objects)
    _label_legend(ax, set(step["label"].astype(str)), extra=[handle] if handle else [],
                  loc="upper left", bbox_to_anchor=(1.0, 1.0))  # fmt: skip
    ax.set_title(_wrapped(title or f"t = {t}", 4.4, 10), fontsize=10)
    return finish(fig, path, dpi)
