"""Figures without pyplot: a new figure on its own Agg canvas, saved only when asked.

No backend is chosen and no global figure list is touched, so importing or calling the
plotting package leaves a notebook's (or any program's) matplotlib state as it was, and a
figure nobody keeps is simply garbage-collected.

Formats (:func:`save_figure`). PNG is written exactly as :func:`save_png` always has (same
call, same bytes). SVG and PDF are made byte-identical from run to run: their date metadata
is dropped (``Date`` for SVG, ``CreationDate`` for PDF, so ``SOURCE_DATE_EPOCH`` is not
needed) and SVG's element ids are hashed with a fixed salt (``svg.hashsalt``, set only for
the one ``savefig`` call) instead of a random one. Text in SVG stays matplotlib's default of
glyph paths, so a file looks the same without the fonts installed; PDF embeds its fonts.
``dpi`` sets a PNG's pixel count and the resolution of anything rasterised inside an SVG or
PDF; their vector parts do not depend on it.
"""

from __future__ import annotations

import numbers
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib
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


FIGURE_FORMATS: tuple[str, ...] = ("png", "svg", "pdf")
"""The file formats :func:`save_figure` writes (``--format`` on ``paper`` and ``analyse``)."""
DPI_RANGE: tuple[int, int] = (20, 1200)
"""Accepted ``dpi`` (inclusive): below it text is unreadable; above it a page-sized figure
passes Agg's limit of 2^16 pixels a side."""
_SVG_SALT = "social-affect"  # any fixed text: SVG ids then depend on the drawing only
_METADATA = {"png": None, "svg": {"Date": None}, "pdf": {"CreationDate": None}}


def parse_formats(text: str | Sequence[str]) -> tuple[str, ...]:
    """``"png,svg"`` (or a sequence of names) → ``("png", "svg")``, checked.

    Names are case-insensitive and may be spaced; a repeat is written once; the order given
    is kept. Raises ``ValueError`` naming the allowed formats for an empty list or an
    unknown name.
    """
    names = text.split(",") if isinstance(text, str) else list(text)
    formats = tuple(dict.fromkeys(str(n).strip().lower() for n in names))
    unknown = [n for n in formats if n not in FIGURE_FORMATS]
    if unknown or not formats:
        got = ", ".join(repr(n) for n in unknown) if unknown else "none"
        raise ValueError(
            f"figure formats must be one or more of {', '.join(FIGURE_FORMATS)} "
            f"(comma-separated); got {got}"
        )
    return formats


def check_dpi(dpi: Any) -> int:
    """``dpi`` as an int, or a ``ValueError`` naming :data:`DPI_RANGE`."""
    low, high = DPI_RANGE
    if isinstance(dpi, bool) or not isinstance(dpi, numbers.Integral):
        raise ValueError(f"dpi must be an integer in {low}..{high}, got {dpi!r}")
    if not low <= int(dpi) <= high:
        raise ValueError(f"dpi must be an integer in {low}..{high}, got {dpi}")
    return int(dpi)


def _figure_stem(path: str | os.PathLike) -> Path:
    """``path`` without its format suffix (``a/fig.png`` → ``a/fig``; ``a/fig.v2`` kept)."""
    path = Path(path)
    return path.with_suffix("") if path.suffix.lower().lstrip(".") in FIGURE_FORMATS else path


def save_figure(
    fig: Figure,
    path: str | os.PathLike,
    formats: str | Sequence[str] = ("png",),
    dpi: int = 100,
) -> list[Path]:
    """Write the figure once per format beside ``path``, atomically; the paths, in order.

    Parameters
    ----------
    fig : Figure
    path : str or path-like
        The file's stem (``out/graph``) or any of its names (``out/graph.png``): a format
        suffix is dropped and each format's own added.
    formats : str or sequence of str
        Any of :data:`FIGURE_FORMATS`, as a sequence or ``"png,svg"``; see
        :func:`parse_formats`.
    dpi : int
        In :data:`DPI_RANGE`.

    Returns
    -------
    list of Path
        One per format, in the order of ``formats``. Bad formats or dpi raise ``ValueError``
        before any file is written.
    """
    formats = parse_formats(formats)
    dpi = check_dpi(dpi)
    stem = _figure_stem(path)
    written = []
    for fmt in formats:
        target = stem.parent / f"{stem.name}.{fmt}"
        if fmt == "png":
            written.append(save_png(fig, target, dpi))  # the same call as ever: same bytes
            continue
        with matplotlib.rc_context({"svg.hashsalt": _SVG_SALT}):
            atomic_write_bytes(
                target,
                lambda tmp, f=fmt: fig.savefig(tmp, format=f, dpi=dpi, metadata=_METADATA[f]),
            )
        written.append(target)
    return written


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
