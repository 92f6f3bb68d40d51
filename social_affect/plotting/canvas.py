"""Figures without pyplot: a new figure on its own Agg canvas, saved only when asked.

No backend is chosen and no global figure list is touched, so importing or calling the
plotting package leaves a notebook's (or any program's) matplotlib state as it was, and a
figure nobody keeps is simply garbage-collected.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

from matplotlib.animation import PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..traces import atomic_write_bytes

if TYPE_CHECKING:
    from matplotlib.animation import Animation


def new_figure(**kwargs: Any) -> Figure:
    """A :class:`~matplotlib.figure.Figure` (``kwargs`` as for it) on an Agg canvas.

    The canvas gives the layout code a renderer to measure text with; the Figure is not
    registered with pyplot.
    """
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def save_png(fig: Figure, path: str | os.PathLike, dpi: int) -> Path:
    """Write the figure as a PNG at ``path`` atomically (creating its folders); the path."""
    path = Path(path)
    atomic_write_bytes(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))
    return path


def finish(fig: Figure, path: str | os.PathLike | None, dpi: int) -> Figure | Path:
    """The end of every ``*_figure`` function: the Figure, or the PNG written at ``path``.

    Returns
    -------
    Figure or Path
        ``fig`` when ``path`` is None (to show in a notebook or save later); otherwise the
        path written, as the callers that pass a path have always received.
    """
    if path is None:
        return fig
    return save_png(fig, path, dpi)


def save_gif(animation: Animation, path: str | os.PathLike, fps: int, dpi: int) -> Path:
    """Write an animation as a GIF at ``path`` atomically, with the Pillow writer; the path.

    The writer wants a file name (it picks the format from the extension), so the frames go
    to a scratch file beside the target first.
    """
    path = Path(path)
    with tempfile.TemporaryDirectory(dir=path.parent if path.parent.exists() else None) as d:
        scratch = Path(d) / "run.gif"
        animation.save(scratch, writer=PillowWriter(fps=fps), dpi=dpi)
        data = scratch.read_bytes()
    atomic_write_bytes(path, lambda tmp: tmp.write_bytes(data))
    return path
