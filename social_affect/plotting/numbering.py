"""Which steps of a circumplex trajectory to number, and where to print the numbers."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.transforms import Bbox

from .style import T_FONTSIZE

if TYPE_CHECKING:
    from matplotlib.axes import Axes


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
        probe = ax.annotate(label.text, (0, 0), fontsize=fontsize)
        extent = probe.get_window_extent(renderer)
        probe.remove()
        radii = _OFFSET_RADII_PT[:2] if label.priority == 2 else _OFFSET_RADII_PT
        best, best_cost = _best_offset(
            points_px[label.index], (extent.width, extent.height), radii, to_px, frame,
            obstacles, placed_boxes,
        )  # fmt: skip
        if best is None or (best_cost > 0 and label.priority == 2):
            continue
        dx, dy, radius, box = best
        placed.append(_annotate(ax, label.text, xy[label.index], dx, dy, radius, fontsize))
        obstacles.append(box)
        placed_boxes.append(box)
    return placed


def _best_offset(
    point: np.ndarray,
    size: tuple[float, float],
    radii: Sequence[float],
    to_px: float,
    frame: Bbox,
    obstacles: list[Bbox],
    placed_boxes: list[Bbox],
) -> tuple[tuple[float, float, float, Bbox] | None, float]:
    """The first free offset (points) of a number's box around its point, else the least bad.

    Returns ``((dx, dy, radius, box), cost)``; cost 0 is free, each overlap costs 1, lying
    outside the axes 100, and a leader line crossing a placed number 1 more.
    """
    x, y = point
    width, height = size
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
    return best, best_cost


def _annotate(
    ax: Axes, text: str, point: np.ndarray, dx: float, dy: float, radius: float, fontsize: float
):
    """Print one number at offset (dx, dy) points from its point, with a leader if far out."""
    return ax.annotate(
        text,
        tuple(np.asarray(point, dtype=float)),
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
