"""Shared styling: the label colours, the t colour map, titles that wrap, legends.

:data:`LABEL_COLOURS` is the project's one palette of label colours: every figure here and
the environment's ``rgb_array`` image (:func:`envs.rendering.label_colours`) take theirs from
it, so a label has the same colour wherever it is drawn.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from typing import TYPE_CHECKING

import matplotlib
from matplotlib.lines import Line2D

from ..emotion import LABELS

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes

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
NOTHING_SHOWN = "#999999"
"""Grey for an agent that shows no label (the environment's "not seen" display)."""

T_CMAP = "viridis"
T_FONTSIZE = 7.0


def _wrapped(title: str, fig_width_in: float, fontsize: float) -> str:
    """Wrap a title to the figure width, so it is never clipped at either end."""
    if not title:
        return ""
    chars = max(12, int(fig_width_in * 72.0 / (0.56 * fontsize)))
    return "\n".join(textwrap.fill(line, chars) for line in title.splitlines())


def _condition_colours(conditions: Sequence[str]) -> dict[str, tuple]:
    """tab10's colours in order: distinct up to 10, so callers overlay at most
    :data:`.dose.MAX_SERIES` (8) series and facet the rest."""
    cmap = matplotlib.colormaps["tab10"]
    return {c: cmap(i % 10) for i, c in enumerate(conditions)}


def _label_legend(
    ax: Axes, present: Sequence[str] = LABELS, extra: Sequence[Artist] = (), **kwargs
) -> None:
    """A legend of the labels in ``present`` (in :data:`LABELS` order), then ``extra``."""
    handles = [
        Line2D([], [], marker="o", linestyle="", color=LABEL_COLOURS[name], label=name,
                   markeredgecolor="black", markeredgewidth=0.4)
        for name in LABELS if name in present
    ]  # fmt: skip
    ax.legend(handles=[*handles, *extra], fontsize=7, frameon=False, **kwargs)
