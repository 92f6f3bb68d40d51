"""Pictures of the shared search world: a text view and an RGB image (matplotlib, Agg).

Kept apart from the engine so that the world's dynamics never import a plotting library:
matplotlib is imported here only, and only when an image is first drawn.

The image shows the graph (grey edges, white nodes numbered when there are at most 40), the
objects (gold stars) and the agents, each on a small ring around its node so that agents
sharing a node stay visible. Two styles colour the agents:

* ``"labels"``: by the label each displayed in the last step (the label colours of the
  analysis figures, :data:`social_affect.plotting.LABEL_COLOURS`, with a legend; grey when
  nothing was shown);
* ``"names"``: one distinct colour per agent, with its name beside it (up to
  :data:`MAX_NAMED` agents; beyond that, colours only) and, when displays are on, the label it
  showed.

In both, agents that have found their object get a black ring and finished agents fade.
Layouts: ``"spring"`` (networkx's spring layout with a fixed seed, circular above 300 nodes),
``"circular"``, or ``"grid"`` for graphs whose node labels are (row, column) pairs, as the
``grid`` builder makes them.
"""

from __future__ import annotations

import colorsys
from typing import Any

import numpy as np

from social_affect.emotion import LABELS

from .config import NOT_SEEN, NUM_LABELS, SocialSearchConfig
from .social_search import WorldState

AGENT_STYLES: tuple[str, ...] = ("labels", "names")
"""How agents are coloured in the RGB image: by displayed label, or one colour per agent."""
LAYOUTS: tuple[str, ...] = ("spring", "circular", "grid")
"""Node layouts of the RGB image."""
MAX_NAMED: int = 20
"""Most agents whose names are written in the ``"names"`` style."""
_SPRING_LIMIT = 300  # above this many nodes the spring layout is slow and unreadable


def text_view(config: SocialSearchConfig, state: WorldState) -> str:
    """A plain-text picture of the world: time, objects and one line per agent.

    Nodes are shown as their indices; on a graph whose own labels are not the indices (a
    grid's ``(r, c)``), each node's label is shown too, for display only.
    """
    num_nodes = config.num_nodes
    labels = config.world.node_labels
    show_labels = labels != tuple(range(num_nodes))
    objects = ", ".join(
        "absent" if node == num_nodes else f"{node} {labels[node]}" if show_labels else str(node)
        for node in state.object_nodes.tolist()
    )
    lines = [
        f"social_search_v0  t={state.t}/{config.max_cycles}  world={config.world.name} "
        f"({num_nodes} nodes)  {config.objects} object{'s' if config.num_objects > 1 else ''}"
        f" at: {objects}",
        f"{'agent':<12}{'node':>5}  {'found':<8}{'display':<10}status"
        + ("  label" if show_labels else ""),
    ]
    for i, name in enumerate(config.agent_names):
        node = int(state.positions[i])
        found = f"t={int(state.found_at[i])}" if state.found[i] else "no"
        display = "-" if state.displayed[i] == NOT_SEEN else LABELS[int(state.displayed[i])]
        status = "live" if state.active[i] else "done"
        line = f"{name:<12}{node:>5}  {found:<8}{display:<10}{status}"
        lines.append(f"{line}    {labels[node]}" if show_labels else line)
    return "\n".join(lines)


def is_grid(config: SocialSearchConfig) -> bool:
    """Whether every node label is a (row, column) pair of integers, as on a grid graph."""
    return all(
        isinstance(label, tuple)
        and len(label) == 2
        and all(isinstance(x, int | np.integer) and not isinstance(x, bool) for x in label)
        for label in config.world.node_labels
    )


def check_options(config: SocialSearchConfig, agents: str, layout: str) -> None:
    """Raise ``ValueError`` for an unknown style or layout, or a grid layout off a grid."""
    if agents not in AGENT_STYLES:
        raise ValueError(f"render_agents must be one of {AGENT_STYLES}, got {agents!r}")
    if layout not in LAYOUTS:
        raise ValueError(f"render_layout must be one of {LAYOUTS}, got {layout!r}")
    if layout == "grid" and not is_grid(config):
        raise ValueError(
            "render_layout='grid' needs node labels that are (row, column) integer pairs, "
            f"as the 'grid' builder makes; this graph ({config.world.name}) has others"
        )


def node_positions(config: SocialSearchConfig, layout: str) -> np.ndarray:
    """Drawing coordinates of every node, shape (N, 2), float64.

    The spring layout has its own fixed seed, so drawing never touches the world's generator.
    """
    num_nodes = config.num_nodes
    if layout == "grid":
        rows_cols = np.array(config.world.node_labels, dtype=float)  # sorted (row, col)
        return np.stack([rows_cols[:, 1], -rows_cols[:, 0]], axis=1)
    import networkx as nx

    graph = config.world.to_networkx()
    if layout == "spring" and num_nodes <= _SPRING_LIMIT:
        placed = nx.spring_layout(graph, seed=0)
    else:
        placed = nx.circular_layout(graph)
    return np.array([placed[i] for i in range(num_nodes)], dtype=float)


def label_colours() -> np.ndarray:
    """RGBA per label index 0..K-1, then grey for "nothing shown"; shape (K + 1, 4).

    The project's one palette (:data:`social_affect.plotting.LABEL_COLOURS`), so a label has
    the same colour here as in the analysis figures.
    """
    from matplotlib.colors import to_rgba_array

    from social_affect.plotting.style import LABEL_COLOURS, NOTHING_SHOWN

    return to_rgba_array([LABEL_COLOURS[name] for name in LABELS[:NUM_LABELS]] + [NOTHING_SHOWN])


def agent_colours(num_agents: int) -> np.ndarray:
    """One distinct RGBA colour per agent, shape (n, 4).

    tab10, then tab20, for up to 20 agents; beyond that hues spaced by the golden angle, so
    that neighbouring indices never look alike.
    """
    from matplotlib import colormaps

    if num_agents <= 10:
        return colormaps["tab10"](np.arange(num_agents))
    if num_agents <= 20:
        return colormaps["tab20"](np.arange(num_agents))
    hues = (np.arange(num_agents) * 0.618033988749895) % 1.0
    rgb = [colorsys.hsv_to_rgb(h, 0.75, 0.85) for h in hues.tolist()]
    return np.column_stack([np.array(rgb), np.ones(num_agents)])


class RgbRenderer:
    """Draws states of one configuration as RGB images, reusing one Agg figure.

    Parameters
    ----------
    config : SocialSearchConfig
    agents : {"labels", "names"}
        How agents are coloured (see the module notes).
    layout : {"spring", "circular", "grid"}
    """

    def __init__(self, config: SocialSearchConfig, agents: str, layout: str) -> None:
        check_options(config, agents, layout)
        self.config = config
        self.agents = agents
        self.layout = layout
        self._xy: np.ndarray | None = None
        self._figure: Any = None

    def draw(self, state: WorldState) -> np.ndarray:
        """The picture of ``state``, shape (height, width, 3), uint8."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.collections import LineCollection
        from matplotlib.figure import Figure

        config = self.config
        if self._xy is None:
            self._xy = node_positions(config, self.layout)
        if self._figure is None:
            self._figure = Figure(figsize=(5, 5), dpi=80)
            FigureCanvasAgg(self._figure)
        figure = self._figure
        figure.clear()
        ax = figure.add_axes((0.02, 0.02, 0.96, 0.9))
        ax.set_axis_off()
        xy = self._xy
        rows, cols = np.nonzero(np.triu(config.world.adjacency))
        edges = np.stack([xy[rows], xy[cols]], axis=1)
        ax.add_collection(LineCollection(edges, colors="0.75", linewidths=1.0, zorder=1))
        ax.scatter(xy[:, 0], xy[:, 1], s=120, c="white", edgecolors="0.4", zorder=2)
        if config.num_nodes <= 40:
            for i, (x, y) in enumerate(xy):
                ax.text(x, y, str(i), ha="center", va="center", fontsize=6, zorder=3)
        present = state.object_nodes[state.object_nodes < config.num_nodes]
        if present.size:
            ax.scatter(
                xy[present, 0],
                xy[present, 1],
                s=700,
                marker="*",
                c="gold",
                edgecolors="darkgoldenrod",
                zorder=1.5,
            )
        self._draw_agents(ax, state)
        ax.set_title(
            f"social_search_v0  t={state.t}/{config.max_cycles}  "
            f"found {int(state.found.sum())}/{config.num_agents}",
            fontsize=9,
        )
        ax.autoscale_view()
        ax.margins(0.18 if self.agents == "names" else 0.08)  # room for the names
        canvas = figure.canvas
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def _draw_agents(self, ax: Any, state: WorldState) -> None:
        config = self.config
        n, xy = config.num_agents, self._xy
        assert xy is not None
        # A small ring around each node keeps agents that share it apart.
        angle = 2 * np.pi * np.arange(n) / max(n, 1)
        spread = 0.04 * np.ptp(xy, axis=0).max()
        offsets = spread * np.stack([np.cos(angle), np.sin(angle)], axis=1) * (n > 1)
        agent_xy = xy[state.positions] + offsets
        palette = label_colours()
        if self.agents == "labels":
            colours = palette[state.displayed].copy()
        else:
            colours = agent_colours(n)
        colours[~state.active, 3] = 0.35  # finished agents fade out
        ax.scatter(
            agent_xy[:, 0],
            agent_xy[:, 1],
            s=60,
            c=colours,
            edgecolors="black",
            linewidths=np.where(state.found, 1.8, 0.0),
            zorder=5,
        )
        if self.agents == "labels":
            if config.displays:
                handles = [
                    ax.scatter([], [], s=30, color=palette[k], label=LABELS[k])
                    for k in range(NUM_LABELS)
                ]
                ax.legend(handles=handles, fontsize=6, loc="lower left", ncol=4, frameon=False)
            return
        if n > MAX_NAMED:
            return
        # Each name points outwards along its agent's ring offset, so names sharing a node
        # fan out instead of overprinting.
        cos, sin = np.cos(angle), np.sin(angle)
        for i, name in enumerate(config.agent_names):
            text = name
            if config.displays and state.displayed[i] != NOT_SEEN:
                text = f"{name}: {LABELS[int(state.displayed[i])]}"
            ax.annotate(
                text,
                agent_xy[i],
                xytext=(6 * cos[i], 6 * sin[i]),
                textcoords="offset points",
                ha="left" if cos[i] >= -1e-9 else "right",
                va="bottom" if sin[i] >= -1e-9 else "top",
                fontsize=6,
                color=colours[i],
                zorder=6,
            )

    def close(self) -> None:
        """Drop the cached figure (a later :meth:`draw` makes a new one)."""
        self._figure = None


__all__ = [
    "AGENT_STYLES",
    "LAYOUTS",
    "MAX_NAMED",
    "RgbRenderer",
    "agent_colours",
    "check_options",
    "is_grid",
    "label_colours",
    "node_positions",
    "text_view",
]
