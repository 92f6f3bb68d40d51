"""Trace and metric tables → figures (PNG, and GIF for whole runs).

The only matplotlib user; always the Agg backend. Every function takes the tables the project
writes (traces, per-step metrics), so any figure can be redrawn from a saved file.

Paper figures
    :func:`circumplex_figure` (Figs 1, 4, 5 panels), :func:`circumplex_panels_figure`
    (Fig. 4 S1 | S3, Fig. 5 S4 | S5), :func:`beliefs_figure` (Fig. 3), :func:`graph_figure`
    (Fig. 2).
Collective figures
    :func:`collective_circumplex_figure`, :func:`label_occupancy_figure`,
    :func:`synchrony_figure`, :func:`graph_snapshot_figure`, :func:`run_animation`,
    :func:`condition_bands_figure`, :func:`condition_intervals_figure`.

The circumplex is drawn in Cartesian valence/arousal coordinates, with the eight label sectors
``[c - 22.5°, c + 22.5°)`` bounded by dashed lines at ``22.5° + k·45°`` and named at their
centres, so a point's label can be read off the picture.
"""

from __future__ import annotations

import functools
import os
import tempfile
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize, PowerNorm
from matplotlib.transforms import Bbox

from .emotion import LABEL_CENTRES_DEG, LABELS, SECTOR_UPPER_EDGES_DEG
from .metrics import student_t_quantile
from .traces import atomic_write_bytes

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

LABEL_COLOURS: dict[str, str] = {
    "happy": "#e6ab02",
    "excited": "#f57c00",
    "alert": "#d62728",
    "angry": "#7f1d1d",
    "sad": "#1f5fbf",
    "depressed": "#6a3d9a",
    "calm": "#17a2b8",
    "relaxed": "#2ca02c",
}
"""One colour per label, hues running round the circumplex (warm = aroused, cool = calm)."""

T_CMAP = "viridis"
T_FONTSIZE = 7.0


# --------------------------------------------------------------------------------------------
# saving


def _closes_on_error(draw):
    """Close every figure ``draw`` opened when it raises, so bad input leaks no figure."""

    @functools.wraps(draw)
    def wrapper(*args, **kwargs):
        before = set(plt.get_fignums())
        try:
            return draw(*args, **kwargs)
        except BaseException:
            for number in set(plt.get_fignums()) - before:
                plt.close(number)
            raise

    return wrapper


def _save(fig: Figure, path: str | os.PathLike, dpi: int) -> Path:
    path = Path(path)
    try:
        atomic_write_bytes(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))
    finally:
        plt.close(fig)
    return path


def _wrapped(title: str, fig_width_in: float, fontsize: float) -> str:
    """Wrap a title to the figure width, so it is never clipped at either end."""
    if not title:
        return ""
    chars = max(12, int(fig_width_in * 72.0 / (0.56 * fontsize)))
    return "\n".join(textwrap.fill(line, chars) for line in title.splitlines())


# --------------------------------------------------------------------------------------------
# validating tables


def _require_columns(table: pd.DataFrame, columns: Sequence[str], what: str) -> None:
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise ValueError(f"{what} lacks the columns {missing} (has {list(table.columns)})")


def _one_run(run: pd.DataFrame, *, one_agent: bool = True) -> pd.DataFrame:
    if run.empty:
        raise ValueError("cannot plot an empty run")
    checks = [("run_id", "run")] + ([("agent", "agent")] if one_agent else [])
    for column, what in checks:
        if column in run and run[column].nunique() > 1:
            raise ValueError(f"expected one {what}, got {run[column].nunique()}; select one first")
    keys = ["t", "agent"] if "agent" in run and not one_agent else ["t"]
    return run.sort_values(keys, kind="stable")


def _conditions(table: pd.DataFrame) -> pd.Series:
    """The condition of each row; a trace without ``condition`` takes ``scenario``."""
    if "condition" in table:
        return table["condition"].astype(str)
    if "scenario" in table:
        return table["scenario"].astype(str)
    return pd.Series("all", index=table.index)


# --------------------------------------------------------------------------------------------
# the circumplex background


def circumplex_axes(ax: Axes, rim: float = 1.0, *, names: bool = True) -> None:
    """Draw the circumplex frame on Cartesian axes: rings, sectors, names, axis labels.

    Parameters
    ----------
    ax : matplotlib Axes
        Drawn on in place; the aspect is set equal.
    rim : float
        Radius of the outer circle (at least the largest radius to be plotted).
    names : bool
        Name each of the eight sectors at its centre, just outside the rim.
    """
    edges = np.radians(SECTOR_UPPER_EDGES_DEG)
    for k, (_, centre) in enumerate(LABEL_CENTRES_DEG):
        if k % 2 == 0:  # alternate light fills make the sectors visible as areas
            lo, hi = np.radians(centre - 22.5), np.radians(centre + 22.5)
            arc = np.linspace(lo, hi, 24)
            ax.fill(
                np.r_[0.0, rim * np.cos(arc)],
                np.r_[0.0, rim * np.sin(arc)],
                color="0.93",
                zorder=0,
                linewidth=0,
            )
    for radius in np.arange(0.25, rim + 1e-9, 0.25):
        ax.add_patch(plt.Circle((0, 0), radius, fill=False, color="0.8", linewidth=0.6, zorder=0.5))
    ax.add_patch(plt.Circle((0, 0), rim, fill=False, color="0.45", linewidth=0.9, zorder=0.5))
    for edge in edges:
        ax.plot(
            [0, rim * np.cos(edge)],
            [0, rim * np.sin(edge)],
            linestyle=(0, (4, 3)),
            color="0.55",
            linewidth=0.7,
            zorder=0.6,
            gid="sector boundary",
        )
    ax.axhline(0.0, color="0.7", linewidth=0.5, zorder=0.4)
    ax.axvline(0.0, color="0.7", linewidth=0.5, zorder=0.4)
    if names:
        for name, centre in LABEL_CENTRES_DEG:
            angle = np.radians(centre)
            c, s = np.cos(angle), np.sin(angle)
            ax.text(
                1.06 * rim * c,
                1.06 * rim * s,
                name,
                ha="left" if c > 0.3 else ("right" if c < -0.3 else "center"),
                va="bottom" if s > 0.3 else ("top" if s < -0.3 else "center"),
                fontsize=8.5,
                color=LABEL_COLOURS[name],
                fontweight="bold",
                zorder=1,
            )
    lim = 1.32 * rim
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ticks = [-1.0, -0.5, 0.0, 0.5, 1.0]
    ax.set_xticks(ticks)
    ax.set_yticks(ticks)
    ax.tick_params(labelsize=7)
    ax.set_xlabel("valence V")
    ax.set_ylabel("arousal A")
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)


def _rim(*radii: np.ndarray) -> float:
    largest = max((float(np.max(r)) for r in radii if len(r)), default=1.0)
    return max(1.0, np.ceil(largest * 20.0) / 20.0)


# --------------------------------------------------------------------------------------------
# which t to number, and where


@dataclass(frozen=True)
class TLabel:
    """One number printed beside a circumplex trajectory.

    Attributes
    ----------
    text : str
        ``"t"`` or ``"a–b"`` for consecutive steps at (almost) the same point.
    index : int
        Row (position in time order) the label points at.
    priority : int
        0 for the start, end, find and label changes; 1 for turning points; 2 otherwise.
    """

    text: str
    index: int
    priority: int


def t_labels(
    t: np.ndarray,
    xy: np.ndarray,
    labels: Sequence[str],
    found_t: int | None = None,
    *,
    same_point: float = 0.02,
    turn_deg: float = 50.0,
) -> list[TLabel]:
    """Choose which time steps of a trajectory to number.

    Consecutive steps within ``same_point`` (in valence/arousal units) of the first of them
    form one group, numbered as a range ``a–b``. Every group gets a label: priority 0 for the
    first and last steps, the find and every change of emotion label; 1 for turning points
    (the direction of travel turns by more than ``turn_deg``); 2 for the rest. The caller
    prints the higher priorities first and drops a priority-2 number it cannot place legibly.

    Parameters
    ----------
    t : np.ndarray, shape (T,)
        Time steps in increasing order.
    xy : np.ndarray, shape (T, 2)
        (valence, arousal) at each step.
    labels : sequence of str, length T
        The emotion label at each step.
    found_t : int, optional
        The first t at which the object was seen.
    """
    t = np.asarray(t)
    xy = np.asarray(xy, dtype=float)
    groups: list[list[int]] = []
    for i in range(len(t)):
        if groups and np.hypot(*(xy[i] - xy[groups[-1][0]])) <= same_point:
            groups[-1].append(i)
        else:
            groups.append([i])
    anchors = np.array([g[0] for g in groups])
    centres = xy[anchors]
    result = []
    for k, group in enumerate(groups):
        first, last = group[0], group[-1]
        text = str(t[first]) if first == last else f"{t[first]}–{t[last]}"
        changes = any(i > 0 and labels[i] != labels[i - 1] for i in group)
        found_here = found_t is not None and t[first] <= found_t <= t[last]
        priority = 2
        if k in (0, len(groups) - 1) or changes or found_here:
            priority = 0
        elif 0 < k < len(groups) - 1:
            before, after = centres[k] - centres[k - 1], centres[k + 1] - centres[k]
            norms = np.hypot(*before) * np.hypot(*after)
            if norms > 0:
                cos = float(np.dot(before, after) / norms)
                if np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))) > turn_deg:
                    priority = 1
        result.append(TLabel(text, first, priority))
    return result


_OFFSET_DIRECTIONS = np.radians(np.arange(0, 360, 30) + 45)
_OFFSET_RADII_PT = (5.0, 8.0, 12.0, 17.0, 23.0, 30.0, 38.0)
_GAP_PX = 2.5


def _hits(box: Bbox, points: np.ndarray) -> bool:
    x, y = points[:, 0], points[:, 1]
    return bool(np.any((x >= box.x0) & (x <= box.x1) & (y >= box.y0) & (y <= box.y1)))


def place_t_labels(
    ax: Axes, xy: np.ndarray, chosen: Sequence[TLabel], *, fontsize: float = T_FONTSIZE
) -> list:
    """Print the chosen numbers beside their points so that no two overlap.

    Greedy, in priority order: each number tries offsets around its point (nearest first)
    and takes the first whose box overlaps no number already placed, no marker and no other
    text on the axes, and lies inside the axes. Numbers set further out get a thin leader
    line. A priority-2 number with no free place nearby is dropped; a priority 0 or 1 number
    with no free place at all takes the offset overlapping least.

    Returns
    -------
    list of matplotlib.text.Annotation
        The numbers printed.
    """
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    to_px = fig.dpi / 72.0
    points_px = ax.transData.transform(np.asarray(xy, dtype=float))
    marker_px = 3.0 * to_px
    obstacles = [
        Bbox.from_extents(x - marker_px, y - marker_px, x + marker_px, y + marker_px)
        for x, y in points_px
    ]
    obstacles += [text.get_window_extent(renderer) for text in ax.texts]
    frame = ax.get_window_extent(renderer)
    placed, placed_boxes = [], []
    order = sorted(range(len(chosen)), key=lambda i: (chosen[i].priority, chosen[i].index))
    for i in order:
        label = chosen[i]
        x, y = points_px[label.index]
        probe = ax.annotate(label.text, (0, 0), fontsize=fontsize)
        extent = probe.get_window_extent(renderer)
        probe.remove()
        width, height = extent.width, extent.height
        radii = _OFFSET_RADII_PT[:2] if label.priority == 2 else _OFFSET_RADII_PT
        best, best_cost = None, np.inf
        for radius in radii:
            for direction in _OFFSET_DIRECTIONS:
                dx, dy = radius * np.cos(direction), radius * np.sin(direction)
                cx, cy = x + dx * to_px, y + dy * to_px
                # the box hangs off the offset point on the side facing away from the marker
                x0 = cx if dx >= 0 else cx - width
                y0 = cy if dy >= 0 else cy - height
                box = Bbox.from_extents(x0, y0, x0 + width, y0 + height)
                padded = box.padded(_GAP_PX)  # a gap, so "22" beside "37–38" never reads "2237"
                inside = (
                    box.x0 >= frame.x0
                    and box.x1 <= frame.x1
                    and box.y0 >= frame.y0
                    and box.y1 <= frame.y1
                )
                cost = sum(padded.overlaps(other) for other in obstacles) + (0 if inside else 100)
                if radius > _OFFSET_RADII_PT[1]:  # a leader line must not cut through a number
                    ends = np.linspace(0.15, 0.85, 6)[:, None]
                    along = np.array([x, y]) + ends * (np.array([cx, cy]) - np.array([x, y]))
                    cost += sum(_hits(other, along) for other in placed_boxes)
                if cost < best_cost:
                    best, best_cost = (dx, dy, radius, box), cost
                if cost == 0:
                    break
            if best_cost == 0:
                break
        if best is None or (best_cost > 0 and label.priority == 2):
            continue
        dx, dy, radius, box = best
        note = ax.annotate(
            label.text,
            tuple(np.asarray(xy[label.index], dtype=float)),
            xytext=(dx, dy),
            textcoords="offset points",
            ha="left" if dx >= 0 else "right",
            va="bottom" if dy >= 0 else "top",
            fontsize=fontsize,
            zorder=6,
            bbox={"boxstyle": "square,pad=0.05", "facecolor": "white", "alpha": 0.7, "lw": 0},
            arrowprops=(
                {"arrowstyle": "-", "color": "0.4", "linewidth": 0.5, "shrinkA": 0, "shrinkB": 2}
                if radius > _OFFSET_RADII_PT[1]
                else None
            ),
        )
        obstacles.append(box)
        placed_boxes.append(box)
        placed.append(note)
    return placed


# --------------------------------------------------------------------------------------------
# paper figures: the circumplex


def _first_visible_t(run: pd.DataFrame) -> int | None:
    if "visible" not in run:
        return None
    seen = run.loc[run["visible"].astype(bool), "t"]
    return int(seen.iloc[0]) if len(seen) else None


def draw_circumplex(
    ax: Axes,
    run: pd.DataFrame,
    others: pd.DataFrame | None = None,
    *,
    norm: Normalize | None = None,
    rim: float | None = None,
    number: bool = True,
):
    """Draw one run's trajectory on the circumplex, with other runs faintly behind it.

    Parameters
    ----------
    ax : matplotlib Axes
    run : DataFrame
        One run of one agent: columns ``t``, ``valence``, ``arousal``, ``label``
        (``visible`` optional: marks the find).
    others : DataFrame, optional
        Other runs (any number of ``run_id``) drawn as faint grey paths, e.g. the other seeds.
    norm : Normalize, optional
        Colour scale for t (default: this run's t range).
    rim : float, optional
        Outer circle radius (default: fits every point, at least 1).
    number : bool
        Number the steps (turning points, label changes, ranges for repeated points) after
        the figure's layout is final; see :func:`place_t_labels`.

    Returns
    -------
    matplotlib.collections.PathCollection
        The scatter of the run's points (for a colourbar).
    """
    run = _one_run(run)
    _require_columns(run, ["t", "valence", "arousal", "label"], "the run")
    xy = run[["valence", "arousal"]].to_numpy(dtype=float)
    t = run["t"].to_numpy()
    other_runs = []
    if others is not None and not others.empty:
        _require_columns(others, ["t", "valence", "arousal"], "the other runs")
        key = "run_id" if "run_id" in others else None
        groups = others.groupby(key, sort=True) if key else [(None, others)]
        other_runs = [g.sort_values("t")[["valence", "arousal"]].to_numpy() for _, g in groups]
    if rim is None:
        rim = _rim(np.hypot(xy[:, 0], xy[:, 1]), *(np.hypot(o[:, 0], o[:, 1]) for o in other_runs))
    circumplex_axes(ax, rim)
    for path in other_runs:
        ax.plot(path[:, 0], path[:, 1], color="0.35", alpha=0.22, linewidth=0.8, zorder=1)
        ax.scatter(path[:, 0], path[:, 1], color="0.35", alpha=0.18, s=5, zorder=1, lw=0)
    ax.plot(xy[:, 0], xy[:, 1], color="tab:blue", alpha=0.55, linewidth=1.1, zorder=2)
    norm = norm or Normalize(vmin=float(t.min()), vmax=float(max(t.max(), t.min() + 1)))
    points = ax.scatter(
        xy[:, 0], xy[:, 1], c=t, cmap=T_CMAP, norm=norm, s=26, zorder=3, edgecolors="white",
        linewidths=0.4,
    )  # fmt: skip
    if number:
        ax._t_label_request = (xy, t_labels(t, xy, list(run["label"]), _first_visible_t(run)))
    return points


def number_trajectories(fig: Figure) -> None:
    """Freeze the figure's layout, then number every trajectory drawn by :func:`draw_circumplex`.

    Numbers are placed against their final positions on the page, so this runs after
    everything else (titles, colourbars) is on the figure and just before saving.
    """
    for _ in range(3):  # constrained layout settles over a few passes (equal-aspect axes)
        fig.canvas.draw()
    fig.set_layout_engine("none")
    for ax in fig.axes:
        request = getattr(ax, "_t_label_request", None)
        if request is not None:
            place_t_labels(ax, *request)
            del ax._t_label_request


@_closes_on_error
def circumplex_figure(
    run: pd.DataFrame,
    path: str | os.PathLike,
    title: str = "",
    dpi: int = 100,
    others: pd.DataFrame | None = None,
) -> Path:
    """One run's trajectory on the circumplex (paper Figs 1, 4, 5), as a PNG.

    Valence on x, arousal on y; the eight sectors bounded (dashed, at 22.5° + k·45°) and
    named; each step a dot coloured by t (colourbar) and joined in time order; turning
    points, label changes and the find numbered legibly. ``others`` (e.g. the other seeds of
    the same scenario) are drawn faintly behind.
    """
    fig = plt.figure(figsize=(5.6, 5.2), layout="constrained")
    ax = fig.add_subplot()
    points = draw_circumplex(ax, run, others)
    fig.colorbar(points, ax=ax, label="t", shrink=0.8, pad=0.02)
    ax.set_title(_wrapped(title, 4.6, 10), fontsize=10)
    number_trajectories(fig)
    return _save(fig, path, dpi)


@_closes_on_error
def circumplex_panels_figure(
    panels: Sequence[tuple[pd.DataFrame, pd.DataFrame | None, str]],
    path: str | os.PathLike,
    title: str = "",
    dpi: int = 100,
) -> Path:
    """Several circumplex panels side by side, one colour scale for t (paper Figs 4 and 5).

    Parameters
    ----------
    panels : sequence of (run, others, panel title)
        As for :func:`circumplex_figure`; e.g. Fig. 4 is ``[(s1, s1_others, "Scenario 1"),
        (s3, s3_others, "Scenario 3")]``.
    """
    if not panels:
        raise ValueError("circumplex_panels_figure needs at least one panel")
    t_max = max(float(run["t"].max()) for run, _, _ in panels)
    t_min = min(float(run["t"].min()) for run, _, _ in panels)
    norm = Normalize(vmin=t_min, vmax=max(t_max, t_min + 1))
    width = 4.8 * len(panels) + 0.8
    fig = plt.figure(figsize=(width, 5.0), layout="constrained")
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (run, others, panel_title) in zip(axes, panels, strict=True):
        points = draw_circumplex(ax, run, others, norm=norm)
        ax.set_title(_wrapped(panel_title, 4.4, 10), fontsize=10)
    fig.colorbar(points, ax=list(axes), label="t", shrink=0.8, pad=0.01)
    if title:
        fig.suptitle(_wrapped(title, width - 0.4, 11), fontsize=11)
    number_trajectories(fig)
    return _save(fig, path, dpi)


# --------------------------------------------------------------------------------------------
# paper figures: beliefs


BELIEF_NORM_GAMMA = 0.4
"""Belief shading is ``belief ** 0.4``: a uniform 1/14 ≈ 0.07 prints as 35 % grey, not white."""


@_closes_on_error
def beliefs_figure(
    run: pd.DataFrame,
    path: str | os.PathLike,
    object_node: int | None,
    state_labels: Sequence[str] | None = None,
    title: str = "",
    dpi: int = 100,
) -> Path:
    """Object belief × time with the agent and the true object (paper Fig. 3), as a PNG.

    Grey shows Q(object = row) at each t (black 1, white 0) on a power scale
    (:data:`BELIEF_NORM_GAMMA`) with a colourbar, so small beliefs still show. Blue dots with
    a white rim: the agent's node at each t, drawn above the red crosses of the object's true
    node (none when absent), so the agent stays visible on the object after the find.
    ``state_labels`` name the belief rows (default: their indices); an "absent" state is the
    top row.
    """
    fig, ax = plt.subplots(figsize=(7.6, 3.9), layout="constrained")
    image = draw_beliefs(ax, run, object_node, state_labels)
    bar = fig.colorbar(image, ax=ax, pad=0.01, label="belief Q(object at row)")
    bar.set_ticks([0.0, 0.01, 0.05, 0.1, 0.2, 0.4, 0.7, 1.0])
    bar.ax.tick_params(labelsize=7)
    ax.set_title(_wrapped(title, 4.6, 10), fontsize=10, loc="left")
    return _save(fig, path, dpi)


def draw_beliefs(
    ax: Axes,
    run: pd.DataFrame,
    object_node: int | None,
    state_labels: Sequence[str] | None = None,
):
    """Draw the belief image, the object's crosses and the agent's dots; returns the image."""
    run = _one_run(run)
    beliefs = np.stack(run["q_object"].to_numpy()).T  # (S_object, T)
    if state_labels is None:
        state_labels = [str(i) for i in range(beliefs.shape[0])]
    if len(state_labels) != beliefs.shape[0]:
        raise ValueError(f"{len(state_labels)} state labels for {beliefs.shape[0]} belief rows")
    t = run["t"].to_numpy()
    image = ax.imshow(
        beliefs,
        cmap="Greys",
        norm=PowerNorm(gamma=BELIEF_NORM_GAMMA, vmin=0.0, vmax=1.0),
        aspect="auto",
        origin="lower",
        extent=(t[0] - 0.5, t[-1] + 0.5, -0.5, beliefs.shape[0] - 0.5),
        interpolation="nearest",
    )
    if object_node is not None:
        ax.scatter(
            t,
            np.full(t.shape, object_node),
            marker="x",
            color="red",
            s=46,
            linewidths=1.6,
            label="object (true node)",
            zorder=3,
        )
    ax.scatter(
        t,
        run["node"].to_numpy(),
        color="tab:blue",
        edgecolors="white",
        linewidths=0.9,
        s=24,
        label="agent",
        zorder=4,
    )
    ax.set_xlabel("t")
    ax.set_ylabel("object location")
    ax.set_yticks(range(beliefs.shape[0]))
    ax.set_yticklabels(list(state_labels), fontsize=7)
    ax.legend(
        loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=2, fontsize=7, frameon=False,
        borderaxespad=0.2,
    )  # fmt: skip
    return image


# --------------------------------------------------------------------------------------------
# graphs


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


def _node_size(num_nodes: int) -> float:
    return float(np.clip(6000.0 / num_nodes, 12.0, 420.0))


@_closes_on_error
def graph_figure(
    edges,
    num_nodes: int,
    path: str | os.PathLike,
    *,
    start_node: int | None = None,
    object_node: int | None = None,
    title: str = "",
    dpi: int = 100,
) -> Path:
    """The world graph (paper Fig. 2a): numbered nodes, the agents' start and the object.

    Parameters
    ----------
    edges : array-like, shape (E, 2)
        Renumbered nodes, e.g. ``provenance.json`` → ``world.edges``.
    num_nodes : int
    start_node, object_node : int, optional
        Ringed in blue (where agents start) and marked with a red cross (the object).
    """
    edges = _edge_array(edges, num_nodes)
    positions = graph_layout(edges, num_nodes)
    span = np.ptp(positions, axis=0) + 1.0
    aspect = float(np.clip(span[0] / span[1], 0.6, 2.2))
    fig, ax = plt.subplots(figsize=(4.2 * aspect ** 0.5 + 0.4, 4.2 / aspect ** 0.5 + 0.6),
                           layout="constrained")  # fmt: skip
    size = _node_size(num_nodes)
    _draw_graph(ax, positions, edges, node_size=size, numbers=num_nodes <= 60)
    handles = []
    for node, colour, fill, name in (
        (start_node, "tab:blue", "#dbe9f6", "agent starts"),
        (object_node, "red", "#fde0e0", "object"),
    ):
        if node is None:
            continue
        ax.scatter(*positions[node], s=size, color=fill, edgecolors=colour, linewidths=2.4,
                   zorder=2.5)  # fmt: skip
        handles.append(
            plt.Line2D([], [], marker="o", linestyle="", markersize=9, color=fill,
                       markeredgecolor=colour, markeredgewidth=2.0, label=name)
        )  # fmt: skip
    if handles:
        ax.legend(handles=handles, loc="upper right", fontsize=8, frameon=False)
    ax.set_title(_wrapped(title, 4.0, 10), fontsize=10)
    return _save(fig, path, dpi)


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
) -> None:
    """Draw the graph and every agent at its node at one t, coloured by its label."""
    edges = _edge_array(edges, num_nodes)
    positions = graph_layout(edges, num_nodes) if positions is None else positions
    _draw_graph(ax, positions, edges, node_size=_node_size(num_nodes), numbers=num_nodes <= 30)
    step = step.sort_values("agent", kind="stable") if "agent" in step else step
    nodes = step["node"].to_numpy(dtype=np.int64)
    xy = positions[nodes] + _agent_offsets(nodes, 0.28)
    colours = [LABEL_COLOURS.get(str(label), "0.5") for label in step["label"]]
    ax.scatter(xy[:, 0], xy[:, 1], c=colours, s=max(8.0, _node_size(num_nodes) * 0.35),
               edgecolors="black", linewidths=0.5, zorder=5)  # fmt: skip


def _label_legend(ax: Axes, present: Sequence[str] = LABELS, **kwargs) -> None:
    handles = [
        plt.Line2D([], [], marker="o", linestyle="", color=LABEL_COLOURS[name], label=name,
                   markeredgecolor="black", markeredgewidth=0.4)
        for name in LABELS if name in present
    ]  # fmt: skip
    ax.legend(handles=handles, fontsize=7, frameon=False, **kwargs)


@_closes_on_error
def graph_snapshot_figure(
    run: pd.DataFrame,
    edges,
    num_nodes: int,
    path: str | os.PathLike,
    t: int | None = None,
    title: str = "",
    dpi: int = 100,
) -> Path:
    """The graph at one step of one run, every agent on its node coloured by its label.

    ``t`` defaults to the run's last step. Agents sharing a node sit on a small ring round it;
    a grid world is drawn as a grid (see :func:`graph_layout`).
    """
    run = _one_run(run, one_agent=False)
    _require_columns(run, ["t", "node", "label"], "the run")
    t = int(run["t"].max()) if t is None else int(t)
    step = run[run["t"] == t]
    if step.empty:
        raise ValueError(f"the run has no rows at t = {t} (t runs {run['t'].min()}..)")
    fig, ax = plt.subplots(figsize=(5.4, 4.6), layout="constrained")
    draw_graph_snapshot(ax, step, edges, num_nodes)
    _label_legend(ax, set(step["label"].astype(str)), loc="upper left",
                  bbox_to_anchor=(1.0, 1.0))  # fmt: skip
    ax.set_title(_wrapped(title or f"t = {t}", 4.4, 10), fontsize=10)
    return _save(fig, path, dpi)


# --------------------------------------------------------------------------------------------
# collective figures


def _trail_segments(run: pd.DataFrame, t_now: int, trail: int):
    """Line segments of each agent's last ``trail`` steps up to ``t_now``, fading with age."""
    window = run[(run["t"] <= t_now) & (run["t"] >= t_now - trail)]
    window = window.sort_values(["agent", "t"], kind="stable")
    xy = window[["valence", "arousal"]].to_numpy(dtype=float)
    agent = window["agent"].to_numpy()
    same = agent[1:] == agent[:-1]
    segments = np.stack([xy[:-1], xy[1:]], axis=1)[same]
    age = (t_now - window["t"].to_numpy()[1:])[same]
    labels = window["label"].astype(str).to_numpy()[1:][same]
    rgba = np.array([matplotlib.colors.to_rgba(LABEL_COLOURS.get(x, "0.5")) for x in labels])
    if len(rgba):
        rgba[:, 3] = 0.85 * (1.0 - age / (trail + 1.0)) ** 1.5
    return segments, rgba.reshape(-1, 4)


def draw_collective_circumplex(
    ax: Axes, run: pd.DataFrame, t: int, trail: int = 8, rim: float | None = None
):
    """Every agent's point at ``t`` (coloured by label) with its fading trail of ``trail`` steps.

    Returns the (trail LineCollection, point scatter) pair so an animation can update them.
    """
    if rim is None:
        rim = _rim(np.hypot(run["valence"].to_numpy(), run["arousal"].to_numpy()))
    circumplex_axes(ax, rim)
    segments, rgba = _trail_segments(run, t, trail)
    lines = LineCollection(segments, colors=rgba, linewidths=1.2, zorder=2)
    ax.add_collection(lines)
    now = run[run["t"] == t].sort_values("agent", kind="stable")
    colours = [LABEL_COLOURS.get(str(x), "0.5") for x in now["label"]]
    size = float(np.clip(1500.0 / max(len(now), 1), 6.0, 40.0))
    points = ax.scatter(now["valence"], now["arousal"], c=colours, s=size,
                        edgecolors="black", linewidths=0.4, zorder=3)  # fmt: skip
    return lines, points


@_closes_on_error
def collective_circumplex_figure(
    run: pd.DataFrame,
    path: str | os.PathLike,
    t: int | None = None,
    trail: int = 8,
    title: str = "",
    dpi: int = 100,
) -> Path:
    """Every agent of one run on the circumplex at step ``t`` (default: the last), with trails.

    Each agent's last ``trail`` steps fade with age and take the colour of the label felt at
    the end of each segment; the eight sectors are drawn and named.
    """
    run = _one_run(run, one_agent=False)
    _require_columns(run, ["t", "agent", "valence", "arousal", "label"], "the run")
    t = int(run["t"].max()) if t is None else int(t)
    if not (run["t"] == t).any():
        raise ValueError(f"the run has no rows at t = {t}")
    fig, ax = plt.subplots(figsize=(5.4, 5.2), layout="constrained")
    draw_collective_circumplex(ax, run, t, trail)
    agents = run["agent"].nunique()
    ax.set_title(_wrapped(title or f"{agents} agents at t = {t}", 4.8, 10), fontsize=10)
    return _save(fig, path, dpi)


def label_occupancy(traces: pd.DataFrame) -> pd.DataFrame:
    """Share of agents feeling each label at each t, pooled over the runs of each condition.

    Returns a frame indexed by (condition, t) with one column per label, rows summing to 1.
    """
    _require_columns(traces, ["t", "label"], "the traces")
    frame = pd.DataFrame(
        {"condition": _conditions(traces), "t": traces["t"], "label": traces["label"].astype(str)}
    )
    counts = pd.crosstab([frame["condition"], frame["t"]], frame["label"])
    counts = counts.reindex(columns=list(LABELS), fill_value=0)
    return counts.div(counts.sum(axis=1), axis=0)


@_closes_on_error
def label_occupancy_figure(
    traces: pd.DataFrame, path: str | os.PathLike, title: str = "", dpi: int = 100
) -> Path:
    """Label occupancy as a stacked area over time, one panel per condition."""
    if traces.empty:
        raise ValueError("cannot plot empty traces")
    shares = label_occupancy(traces)
    conditions = list(dict.fromkeys(shares.index.get_level_values("condition")))
    fig, axes = plt.subplots(
        len(conditions), 1, figsize=(7.0, 1.9 * len(conditions) + 0.9), sharex=True,
        squeeze=False, layout="constrained",
    )  # fmt: skip
    for ax, condition in zip(axes[:, 0], conditions, strict=True):
        part = shares.xs(condition, level="condition")
        # labels are per step: draw each step as a block [t, t + 1), not a ramp between steps
        t = np.r_[part.index.to_numpy(), part.index.max() + 1]
        tops = np.cumsum(part.to_numpy(), axis=1)
        tops = np.vstack([tops, tops[-1]])
        bottoms = np.hstack([np.zeros((len(t), 1)), tops[:, :-1]])
        for k, name in enumerate(LABELS):
            ax.fill_between(t, bottoms[:, k], tops[:, k], step="post", color=LABEL_COLOURS[name],
                            label=name, linewidth=0)  # fmt: skip
        ax.set_ylim(0, 1)
        ax.set_xlim(t.min(), t.max())
        ax.set_ylabel("share of agents", fontsize=8)
        ax.set_title(condition, fontsize=9, loc="left")
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel("t")
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside upper center", ncol=8, fontsize=7, frameon=False)
    if title:
        fig.suptitle(_wrapped(title, 6.6, 11), fontsize=11)
    return _save(fig, path, dpi)


def t_quantile_975(dof: np.ndarray) -> np.ndarray:
    """Two-sided 95 % Student-t multiplier for ``dof`` degrees of freedom (NaN for dof < 1)."""
    return student_t_quantile(0.975, np.asarray(dof, dtype=float))


def mean_band(table: pd.DataFrame, column: str, x: str = "t") -> pd.DataFrame:
    """Mean of ``column`` over runs at each (condition, x), with a 95 % Student-t band.

    Columns: ``condition``, ``x``, ``mean``, ``low``, ``high``, ``n`` (runs). With one run the
    band is the line itself (no spread to estimate).
    """
    frame = pd.DataFrame(
        {"condition": _conditions(table), x: table[x], "value": table[column].astype(float)}
    )
    stats = frame.groupby(["condition", x], sort=False)["value"].agg(["mean", "std", "count"])
    half = t_quantile_975(stats["count"] - 1) * stats["std"] / np.sqrt(stats["count"])
    half = half.fillna(0.0)
    out = stats.reset_index().rename(columns={"count": "n"})
    out["low"] = (stats["mean"] - half).to_numpy()
    out["high"] = (stats["mean"] + half).to_numpy()
    return out[["condition", x, "mean", "low", "high", "n"]]


def _condition_colours(conditions: Sequence[str]) -> dict[str, tuple]:
    cmap = plt.get_cmap("tab10")
    return {c: cmap(i % 10) for i, c in enumerate(conditions)}


def _band_panel(ax: Axes, table: pd.DataFrame, column: str, colours, linestyle="-", name=None):
    bands = mean_band(table, column)
    for condition, part in bands.groupby("condition", sort=False):
        part = part.sort_values("t")
        label = f"{condition}" if name is None else f"{condition}: {name}"
        ax.plot(part["t"], part["mean"], color=colours[condition], linestyle=linestyle,
                linewidth=1.3, label=label)  # fmt: skip
        ax.fill_between(part["t"], part["low"], part["high"], color=colours[condition],
                        alpha=0.18, linewidth=0)  # fmt: skip


@_closes_on_error
def condition_bands_figure(
    table: pd.DataFrame,
    columns: Sequence[str],
    path: str | os.PathLike,
    titles: Sequence[str] | None = None,
    title: str = "",
    dpi: int = 100,
) -> Path:
    """Per-condition means over runs with 95 % bands, one panel per metric column, against t.

    Parameters
    ----------
    table : DataFrame
        Per-step metrics, one row per (run_id, t), with ``condition`` (or ``scenario``).
    columns : sequence of str
        The metric columns to draw, one panel each.
    """
    columns = list(columns)
    if not columns:
        raise ValueError("condition_bands_figure needs at least one column")
    _require_columns(table, ["t", *columns], "the metric table")
    if table.empty:
        raise ValueError("cannot plot an empty metric table")
    conditions = list(dict.fromkeys(_conditions(table)))
    colours = _condition_colours(conditions)
    ncols = min(3, len(columns))
    nrows = -(-len(columns) // ncols)
    legend_rows = -(-len(conditions) // 4)
    # fixed margins in inches (a layout engine costs seconds on a 3 x 3 grid)
    top_in = 0.25 + 0.22 * legend_rows + (0.3 if title else 0.0)
    width, height = 3.6 * ncols + 0.4, 2.5 * nrows + top_in + 0.2
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), squeeze=False)
    fig.subplots_adjust(left=0.55 / width, right=1 - 0.15 / width, bottom=0.45 / height,
                        top=1 - (top_in + 0.25) / height, hspace=0.55, wspace=0.25)  # fmt: skip
    for k, column in enumerate(columns):
        ax = axes.flat[k]
        _band_panel(ax, table, column, colours)
        ax.set_title(titles[k] if titles else column, fontsize=9)
        ax.set_xlabel("t", fontsize=8, labelpad=1)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(columns) :]:
        ax.set_axis_off()
    handles, names = axes.flat[0].get_legend_handles_labels()
    below_title = (0.1 + (0.3 if title else 0.0)) / height
    fig.legend(handles, names, loc="upper center", bbox_to_anchor=(0.5, 1 - below_title),
               ncol=min(len(names), 4), fontsize=8, frameon=False)  # fmt: skip
    if title:
        fig.suptitle(_wrapped(title, 3.6 * ncols, 11), fontsize=11, y=1 - 0.05 / height,
                     va="top")  # fmt: skip
    return _save(fig, path, dpi)


SYNCHRONY_PANELS: tuple[tuple[str, str], ...] = (
    ("synchrony", "synchrony R (Kuramoto order parameter)"),
    ("synchrony_weighted", "synchrony R, radius-weighted"),
    ("centroid_valence", "group centroid: valence"),
    ("centroid_arousal", "group centroid: arousal"),
)


@_closes_on_error
def synchrony_figure(
    steps: pd.DataFrame, path: str | os.PathLike, title: str = "", dpi: int = 100
) -> Path:
    """Synchrony (unweighted, radius-weighted) and the group centroid over time, 2 × 2 panels.

    ``steps`` is the per-step metric table (``synchrony``, ``synchrony_weighted``,
    ``centroid_valence``, ``centroid_arousal``); each condition is its mean over runs with a
    95 % Student-t band. Panels whose column is absent are left out.
    """
    if steps.empty:
        raise ValueError("cannot plot an empty metric table")
    _require_columns(steps, ["t"], "the metric table")
    panels = [(c, name) for c, name in SYNCHRONY_PANELS if c in steps]
    if not panels:
        raise ValueError(
            f"synchrony_figure needs at least one of the columns {[c for c, _ in SYNCHRONY_PANELS]}"
        )
    conditions = list(dict.fromkeys(_conditions(steps)))
    colours = _condition_colours(conditions)
    ncols = min(2, len(panels))
    nrows = -(-len(panels) // ncols)
    legend_rows = -(-len(conditions) // 4)
    top_in = 0.3 + 0.22 * legend_rows + (0.3 if title else 0.0)
    width, height = 4.0 * ncols + 0.3, 2.6 * nrows + top_in + 0.25
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), squeeze=False, sharex=True)
    fig.subplots_adjust(left=0.5 / width, right=1 - 0.15 / width, bottom=0.45 / height,
                        top=1 - (top_in + 0.25) / height, hspace=0.35, wspace=0.2)  # fmt: skip
    for ax, (column, name) in zip(axes.flat, panels, strict=False):
        _band_panel(ax, steps, column, colours)
        ax.set_title(name, fontsize=9)
        ax.tick_params(labelsize=7)
        if column.startswith("synchrony"):
            ax.set_ylim(-0.02, 1.02)
        else:
            ax.axhline(0.0, color="0.7", linewidth=0.5)
    for ax in list(axes.flat)[len(panels) :]:
        ax.set_axis_off()
    for ax in axes[-1]:
        ax.set_xlabel("t", fontsize=8, labelpad=1)
    handles, names = axes.flat[0].get_legend_handles_labels()
    below_title = (0.1 + (0.3 if title else 0.0)) / height
    fig.legend(handles, names, loc="upper center", bbox_to_anchor=(0.5, 1 - below_title),
               ncol=min(len(names), 4), fontsize=8, frameon=False)  # fmt: skip
    if title:
        fig.suptitle(_wrapped(title, width - 0.4, 11), fontsize=11, y=1 - 0.05 / height,
                     va="top")  # fmt: skip
    return _save(fig, path, dpi)


@_closes_on_error
def condition_intervals_figure(
    table: pd.DataFrame,
    column: str,
    path: str | os.PathLike,
    ylabel: str | None = None,
    title: str = "",
    dpi: int = 100,
) -> Path:
    """One value per run (e.g. time to find), per condition: runs as dots, mean with 95 % CI."""
    _require_columns(table, [column], "the table")
    values = table[column].astype(float)
    frame = pd.DataFrame({"condition": _conditions(table), "value": values}).dropna()
    if frame.empty:
        raise ValueError(f"no finite values of {column!r} to plot")
    conditions = list(dict.fromkeys(frame["condition"]))
    colours = _condition_colours(conditions)
    fig, ax = plt.subplots(figsize=(max(3.5, 1.1 * len(conditions) + 1.8), 3.4),
                           layout="constrained")  # fmt: skip
    for k, condition in enumerate(conditions):
        v = frame.loc[frame["condition"] == condition, "value"].to_numpy()
        jitter = (np.arange(len(v)) / max(len(v) - 1, 1) - 0.5) * 0.3
        ax.scatter(k + jitter, v, color=colours[condition], alpha=0.45, s=12, lw=0)
        mean = v.mean()
        half = (
            float(t_quantile_975(len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v)))
            if len(v) > 1
            else 0.0
        )
        ax.errorbar(k + 0.3, mean, yerr=half, color="black", capsize=4, marker="o", ms=4)
    ax.set_xticks(range(len(conditions)))
    ax.set_xticklabels(conditions, rotation=20 if len(conditions) > 3 else 0, fontsize=8)
    ax.set_ylabel(ylabel or column, fontsize=8)
    ax.tick_params(labelsize=7)
    ax.set_title(_wrapped(title or f"{column}: runs, mean and 95 % CI", 4.0, 10), fontsize=10)
    return _save(fig, path, dpi)


# --------------------------------------------------------------------------------------------
# animation


@_closes_on_error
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
    fig = plt.figure(figsize=(8.4 if with_graph else 4.6, 4.4))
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
        draw_graph_snapshot(gax, run[run["t"] == frames[0]], edges, num_nodes, positions)
        graph_points = gax.collections[-1]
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
    path = Path(path)
    try:
        with tempfile.TemporaryDirectory(dir=path.parent if path.parent.exists() else None) as d:
            scratch = Path(d) / "run.gif"  # the writer picks the format from the extension
            animation.save(scratch, writer=PillowWriter(fps=fps), dpi=dpi)
            data = scratch.read_bytes()
        atomic_write_bytes(path, lambda tmp: tmp.write_bytes(data))
    finally:
        plt.close(fig)
    return path


@_closes_on_error
def conditions_overview_figure(
    runs: pd.DataFrame,
    traces: pd.DataFrame,
    path: str | os.PathLike,
    measures: Sequence[tuple[str, str]] = (
        ("time_to_find", "agent"),
        ("group_time_to_find", "group (first find)"),
    ),
    title: str = "",
    dpi: int = 110,
) -> Path:
    """Time to find and label occupancy per condition, side by side, as a PNG.

    Left: for each condition and each ``(column, name)`` of ``measures`` (one value per run in
    ``runs``), the mean over runs with its 95 % Student-t interval. Right: the share of all
    rows of ``traces`` (every agent at every t) spent in each label, one stacked bar per
    condition, in the order the conditions first appear in ``runs``.
    """
    _require_columns(runs, [m for m, _ in measures], "the run table")
    _require_columns(traces, ["label"], "the traces")
    run_conditions = _conditions(runs)
    conditions = list(dict.fromkeys(run_conditions))
    if not conditions:
        raise ValueError("the run table is empty")
    trace_conditions = _conditions(traces)
    shares = (
        pd.crosstab(trace_conditions, traces["label"].astype(str), normalize="index")
        .reindex(index=conditions, columns=list(LABELS))
        .fillna(0.0)
    )
    fig, (left, right) = plt.subplots(
        1, 2, figsize=(10.0, 0.5 * len(conditions) + 2.4), layout="constrained"
    )
    rows = np.arange(len(conditions))
    offsets = np.linspace(-0.15, 0.15, len(measures)) if len(measures) > 1 else [0.0]
    markers = ("o", "s", "^", "D")
    for k, ((column, name), offset) in enumerate(zip(measures, offsets, strict=True)):
        values = runs[column].astype(float)
        stats = values.groupby(run_conditions, sort=False).agg(["mean", "std", "count"])
        stats = stats.reindex(conditions)
        half = t_quantile_975(stats["count"] - 1) * stats["std"] / np.sqrt(stats["count"])
        left.errorbar(
            stats["mean"],
            rows + offset,
            xerr=half.fillna(0.0),
            fmt=markers[k % len(markers)],
            capsize=3,
            ms=5,
            label=f"{name}",
        )
    left.set_yticks(rows, conditions, fontsize=8)
    left.invert_yaxis()
    left.set_xlabel("time to find (steps; mean and 95 % CI over runs)", fontsize=8)
    left.tick_params(labelsize=7)
    left.grid(axis="x", lw=0.4, alpha=0.5)
    left.legend(fontsize=7, frameon=False, loc="best")
    cumulative = np.zeros(len(conditions))
    for label in LABELS:
        width = shares[label].to_numpy()
        right.barh(rows, width, left=cumulative, color=LABEL_COLOURS[label], label=label)
        cumulative += width
    right.set_yticks(rows, conditions, fontsize=8)
    right.invert_yaxis()
    right.set_xlim(0.0, 1.0)
    right.set_xlabel("share of agent-steps in each label", fontsize=8)
    right.tick_params(labelsize=7)
    right.legend(fontsize=7, ncol=4, frameon=False, loc="upper center", bbox_to_anchor=(0.5, -0.2))
    if title:
        fig.suptitle(_wrapped(title, 10.0, 11), fontsize=11)
    return _save(fig, path, dpi)
