"""The self-contained HTML report of ``social-affect analyse``, and a headless-browser check.

The page is rendered by Jinja2 from ``experiments/templates/report.html.j2``. Every figure,
the animated GIF too, is embedded as a base64 ``data:`` URI, so the one file can be mailed,
archived or opened offline. The builder only arranges what the analysis computed: sections of
figures and tables, the sources and their provenance, what each metric means and which
metrics do not apply (with the reason).

:func:`find_browser`, :func:`screenshot` and :func:`count_loaded_images` drive a headless
Chromium to check that a report renders with every image decoded (used by the tests and to
regenerate the README screenshot)::

    python -m experiments.report screenshot OUT/report.html docs/report_screenshot.png
"""

from __future__ import annotations

import base64
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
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
        """``image/gif`` or ``image/png``, from the bytes themselves."""
        return "image/gif" if self.data[:6] in (b"GIF87a", b"GIF89a") else "image/png"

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


# --------------------------------------------------------------------------------------------
# a headless browser: does the page render with every image loaded?

BROWSER_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
BROWSER_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
)
_COUNT_SCRIPT = """<script>
window.addEventListener('load', function () {
  var images = Array.prototype.slice.call(document.images);
  var loaded = images.filter(function (i) { return i.complete && i.naturalWidth > 0; });
  var mark = document.createElement('div');
  mark.id = 'image-check';
  mark.textContent = 'images loaded ' + loaded.length + ' of ' + images.length;
  document.body.appendChild(mark);
});
</script>"""
_COUNT_PATTERN = re.compile(r'<div id="image-check">images loaded (\d+) of (\d+)</div>')


def find_browser() -> str | None:
    """A Chromium-family browser on this machine (``/usr/bin/chromium`` first), or None."""
    if os.access("/usr/bin/chromium", os.X_OK):
        return "/usr/bin/chromium"
    for name in BROWSER_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


def _run_browser(browser: str, arguments: Sequence[str], timeout: float) -> str:
    with tempfile.TemporaryDirectory(prefix="social-affect-browser-") as profile:
        completed = subprocess.run(
            [browser, *BROWSER_FLAGS, f"--user-data-dir={profile}", *arguments],
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )
    if completed.returncode != 0:
        raise RuntimeError(
            f"{browser} exited with status {completed.returncode}: {completed.stderr[-2000:]}"
        )
    return completed.stdout


def count_loaded_images(
    html_path: str | os.PathLike, browser: str | None = None, timeout: float = 90.0
) -> tuple[int, int]:
    """Open a copy of the page in headless Chromium; (images decoded, images on the page).

    The copy gets a small script that, on the page's ``load`` event, writes the count of
    complete images with ``naturalWidth > 0`` into the DOM, which ``--dump-dom`` prints.
    """
    browser = browser or find_browser()
    if browser is None:
        raise FileNotFoundError("no Chromium-family browser found (install Debian's chromium)")
    html = Path(html_path).read_text(encoding="utf-8")
    probe_html = html.replace("</body>", _COUNT_SCRIPT + "</body>", 1)
    with tempfile.TemporaryDirectory(prefix="social-affect-probe-") as folder:
        probe = Path(folder) / "probe.html"
        probe.write_text(probe_html, encoding="utf-8")
        dom = _run_browser(
            browser,
            ["--virtual-time-budget=10000", "--dump-dom", probe.as_uri()],
            timeout,
        )
    match = _COUNT_PATTERN.search(dom)
    if match is None:
        raise RuntimeError("the page never reported its images (the load event did not fire)")
    return int(match.group(1)), int(match.group(2))


def screenshot(
    html_path: str | os.PathLike,
    png_path: str | os.PathLike,
    *,
    width: int = 1200,
    height: int = 1500,
    browser: str | None = None,
    timeout: float = 90.0,
) -> Path:
    """Render the page in headless Chromium and save a ``width × height`` PNG screenshot."""
    browser = browser or find_browser()
    if browser is None:
        raise FileNotFoundError("no Chromium-family browser found (install Debian's chromium)")
    png_path = Path(png_path).resolve()
    png_path.parent.mkdir(parents=True, exist_ok=True)
    _run_browser(
        browser,
        [
            f"--window-size={width},{height}",
            "--virtual-time-budget=10000",
            f"--screenshot={png_path}",
            Path(html_path).resolve().as_uri(),
        ],
        timeout,
    )
    if not png_path.is_file():
        raise RuntimeError(f"{browser} wrote no screenshot at {png_path}")
    return png_path


def _shrink_png(path: Path, max_bytes: int) -> None:
    """Re-encode a screenshot with an adaptive palette until it fits ``max_bytes``."""
    from PIL import Image

    with Image.open(path) as image:
        rgb = image.convert("RGB")
    for colours in (256, 128, 64):
        quantised = rgb.quantize(colors=colours, method=Image.Quantize.MEDIANCUT)
        quantised.save(path, format="PNG", optimize=True)
        if path.stat().st_size <= max_bytes:
            return


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m experiments.report screenshot REPORT.html OUT.png [WIDTH HEIGHT]``."""
    words = list(sys.argv[1:] if argv is None else argv)
    if len(words) not in (3, 5) or words[0] != "screenshot":
        print(
            "usage: python -m experiments.report screenshot REPORT.html OUT.png [WIDTH HEIGHT]",
            file=sys.stderr,
        )
        return 2
    width, height = (int(words[3]), int(words[4])) if len(words) == 5 else (1200, 1500)
    path = screenshot(words[1], words[2], width=width, height=height)
    _shrink_png(path, 300_000)
    print(f"wrote {path} ({path.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
