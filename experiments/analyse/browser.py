"""A headless Chromium check that a report renders with every image decoded (used by the
tests), and the README screenshot::

    python -m experiments.analyse.browser screenshot OUT/report.html docs/report_screenshot.png
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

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
    """``python -m experiments.analyse.browser screenshot REPORT.html OUT.png [WIDTH HEIGHT]``."""
    words = list(sys.argv[1:] if argv is None else argv)
    if len(words) not in (3, 5) or words[0] != "screenshot":
        print(
            "usage: python -m experiments.analyse.browser screenshot REPORT.html OUT.png "
            "[WIDTH HEIGHT]",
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
