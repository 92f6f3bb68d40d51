"""The self-contained HTML report of ``social-affect analyse``: its content and its rendering.

The page is rendered by Jinja2 from ``experiments/templates/report.html.j2``. Every figure,
the animated GIF too, is embedded as a base64 ``data:`` URI, so the one file can be mailed,
archived or opened offline. The builder (:mod:`experiments.analyse.report`) only arranges
what the analysis computed: sections of figures and tables, the sources and their
provenance, what each metric means and which metrics do not apply (with the reason).
"""

from __future__ import annotations

import base64
import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

TEMPLATE = "report.html.j2"


@dataclass(frozen=True)
class Figure:
    """One embedded image.

    Attributes
    ----------
    title : str
    caption : str
        What the figure shows and how it was made.
    data : bytes
        The PNG or GIF file's bytes.
    file : str
        The file's name beside the report.
    wide : bool
        Lay out at full page width (otherwise two to a row on wide screens).
    """

    title: str
    caption: str
    data: bytes
    file: str
    wide: bool = False

    @property
    def mime(self) -> str:
        """``image/gif``, ``image/svg+xml`` or ``image/png``, from the bytes themselves."""
        if self.data[:6] in (b"GIF87a", b"GIF89a"):
            return "image/gif"
        return "image/svg+xml" if self.data.lstrip()[:5] in (b"<?xml", b"<svg ") else "image/png"

    @property
    def data_uri(self) -> str:
        """The image as a ``data:`` URI."""
        return f"data:{self.mime};base64,{base64.b64encode(self.data).decode('ascii')}"


@dataclass(frozen=True)
class Table:
    """One table, already formatted: every cell a string.

    Attributes
    ----------
    title, caption : str
    columns : tuple of str
    rows : tuple of tuple of str
        At most the preview's rows; ``total_rows`` says how many the full table has.
    total_rows : int
    files : tuple of str
        Where the full table is (CSV and Parquet beside the report).
    notes : tuple of str
        Why some cells are undefined (the metric's ``attrs["undefined"]``).
    """

    title: str
    caption: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    total_rows: int
    files: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class Section:
    """A titled part of the report: an introduction, figures and tables."""

    title: str
    intro: str = ""
    figures: tuple[Figure, ...] = ()
    tables: tuple[Table, ...] = ()
    anchor: str = ""


@dataclass(frozen=True)
class SourceInfo:
    """One input of the analysis, as the report describes it (no absolute paths)."""

    name: str
    kind: str
    facts: tuple[tuple[str, str], ...]
    provenance: Mapping[str, Any] | None


@dataclass(frozen=True)
class MetricDoc:
    """What one metric means: the registry's description, formula and reference."""

    name: str
    description: str
    formula: str
    reference: str
    per: str


@dataclass(frozen=True)
class NotApplicable:
    """A metric left out of (part of) the analysis, and why."""

    metric: str
    where: str
    reason: str


@dataclass(frozen=True)
class Report:
    """Everything the page shows."""

    title: str
    summary: tuple[str, ...]
    sources: tuple[SourceInfo, ...]
    sections: tuple[Section, ...]
    not_applicable: tuple[NotApplicable, ...]
    metric_docs: tuple[MetricDoc, ...]
    column_docs: tuple[tuple[str, str], ...] = ()
    files: tuple[str, ...] = field(default_factory=tuple)


# --------------------------------------------------------------------------------------------
# formatting


def format_value(value: Any) -> str:
    """One table cell as text: 4 significant digits, integers whole, NaN as "—"."""
    if value is None:
        return "—"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        value = float(value)
        if math.isnan(value):
            return "—"
        if math.isinf(value):
            return "∞" if value > 0 else "−∞"
        if value == int(value) and abs(value) < 1e15:
            return str(int(value))
        return f"{value:.4g}"
    if isinstance(value, list | tuple | np.ndarray):
        items = [format_value(v) for v in list(value)[:6]]
        return "[" + ", ".join(items) + (", …]" if len(value) > 6 else "]")
    return str(value)


def table_from_frame(
    frame: pd.DataFrame,
    title: str,
    caption: str = "",
    *,
    max_rows: int = 20,
    files: Sequence[str] = (),
) -> Table:
    """A :class:`Table` previewing the first ``max_rows`` rows of ``frame``.

    ``frame.attrs["undefined"]`` (column → why some of its cells are NaN) becomes the notes.
    """
    preview = frame.head(max_rows)
    rows = tuple(
        tuple(format_value(v) for v in record)
        for record in preview.itertuples(index=False, name=None)
    )
    undefined = frame.attrs.get("undefined") or {}
    notes = tuple(f"{column}: {why}" for column, why in undefined.items())
    return Table(
        title=title,
        caption=caption,
        columns=tuple(str(c) for c in frame.columns),
        rows=rows,
        total_rows=len(frame),
        files=tuple(files),
        notes=notes,
    )


def _provenance_text(provenance: Mapping[str, Any] | None) -> str:
    if provenance is None:
        return ""
    return json.dumps(provenance, indent=2, default=str)


# --------------------------------------------------------------------------------------------
# rendering


def _environment():
    import jinja2

    return jinja2.Environment(
        loader=jinja2.PackageLoader("experiments", "templates"),
        autoescape=jinja2.select_autoescape(enabled_extensions=("html", "j2")),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "-", text).strip("-").lower() or "section"


def render(report: Report) -> str:
    """The report as one HTML page (a function of its content only, byte for byte)."""
    sections = [
        section
        if section.anchor
        else Section(**{**section.__dict__, "anchor": _slug(section.title)})
        for section in report.sections
    ]
    template = _environment().get_template(TEMPLATE)
    return template.render(
        report=report,
        sections=sections,
        provenance_text=_provenance_text,
        image_count=sum(len(s.figures) for s in sections),
    )
