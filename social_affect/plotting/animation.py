"""A whole run as an animated GIF: the collective circumplex (and the graph)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.animation import FuncAnimation

from .canvas import new_figure, save_gif
from .circumplex import _rim
from .collective import _trail_segments, draw_collective_circumplex
from .graphs import (
    _agent_offsets,
    _edge_array,
    _object_nodes,
    draw_graph_snapshot,
    graph_layout,
)
from .style import LABEL_COLOURS, _wrapped
from .tables import _one_run, _require_columns


def run_animation(
    run: pd.DataFrame,
    path: str | os.PathLike,
    edges=None,
    num_nodes: int | None = None,
    *,
    trail: int = 6,
    fps: int = 4,
    max_frames: int = 60,
    dpi: int = 70,
    title: str = "",
    object_nodes: int | Sequence[int] | None = None,
) -> Path:
    """An animated GIF of one run: the collective circumplex (and the graph when given).

    Written with matplotlib's Pillow writer (no ffmpeg). Runs longer than ``max_frames``
    steps show every k-th step (and always the last), which keeps the file small.

    Parameters
    ----------
    run : DataFrame
        One run, any number of agents: ``t``, ``agent``, ``valence``, ``arousal``, ``label``
        (and ``node`` when drawing the graph).
    edges, num_nodes : optional
        The world graph; adds a panel with every agent on its node.
    object_nodes : int or sequence of int, optional
        Ringed in red on the graph panel; by default the nodes where an agent of the run saw
        its object (:func:`.graphs.seen_object_nodes`: exact in these worlds, but an object
        nobody saw is not marked); ``()`` for none.
    """
    run = _one_run(run, one_agent=False)
    _require_columns(run, ["t", "agent", "valence", "arousal", "label"], "the run")
    if max_frames < 1:
        raise ValueError(f"max_frames must be >= 1, got {max_frames}")
    steps = np.unique(run["t"].to_numpy())
    stride = int(np.ceil(len(steps) / max_frames))
    frames = list(steps[::stride])
    if frames[-1] != steps[-1]:
        frames.append(steps[-1])
    with_graph = edges is not None and num_nodes is not None
    fig = new_figure(figsize=(8.4 if with_graph else 4.6, 4.4))
    grid = fig.add_gridspec(1, 2 if with_graph else 1, left=0.08, right=0.98, bottom=0.1,
                            top=0.86, wspace=0.12)  # fmt: skip
    circ = fig.add_subplot(grid[0, 0])
    rim = _rim(np.hypot(run["valence"].to_numpy(), run["arousal"].to_numpy()))
    lines, points = draw_collective_circumplex(circ, run, int(frames[0]), trail, rim)
    graph_points = None
    if with_graph:
        gax = fig.add_subplot(grid[0, 1])
        edges = _edge_array(edges, num_nodes)
        positions = graph_layout(edges, num_nodes)
        objects = _object_nodes(run, object_nodes, num_nodes)
        handle = draw_graph_snapshot(
            gax, run[run["t"] == frames[0]], edges, num_nodes, positions, object_nodes=objects
        )
        graph_points = gax.collections[-1]
        if handle is not None:
            gax.legend(handles=[handle], loc="lower right", fontsize=7, frameon=False)
    heading = fig.suptitle("", fontsize=10)
    by_t = {t: part.sort_values("agent", kind="stable") for t, part in run.groupby("t")}

    def update(t):
        now = by_t[t]
        segments, rgba = _trail_segments(run, int(t), trail)
        lines.set_segments(segments)
        lines.set_color(rgba)
        colours = [LABEL_COLOURS.get(str(x), "0.5") for x in now["label"]]
        points.set_offsets(now[["valence", "arousal"]].to_numpy(dtype=float))
        points.set_facecolors(colours)
        if graph_points is not None:
            nodes = now["node"].to_numpy(dtype=np.int64)
            graph_points.set_offsets(positions[nodes] + _agent_offsets(nodes, 0.28))
            graph_points.set_facecolors(colours)
        heading.set_text(_wrapped(f"{title}  t = {t}".strip(), 7.5, 10))
        return lines, points

    animation = FuncAnimation(fig, update, frames=frames, blit=False, cache_frame_data=False)
    return save_gif(animation, path, fps, dpi)
