"""report.html opened in headless Chromium: it renders, and every image decodes.

Needs Debian's ``chromium`` (``.ci/run`` installs it when absent). Without a browser the
tests are skipped with a loud reason, never passed.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from experiments import analyse
from experiments.analyse import browser as report_browser
from social_affect.emotion import label_of
from social_affect.traces import traces_frame, write_json, write_traces

BROWSER = report_browser.find_browser()
NO_BROWSER = (
    "NO BROWSER: report.html was NOT checked in a browser. Install Debian's chromium "
    "(apt-get install -y chromium) to run this test."
)


@pytest.fixture(scope="module")
def browser():
    if BROWSER is None:
        print(f"\n*** {NO_BROWSER} ***", file=sys.stderr)
        pytest.skip(NO_BROWSER)
    return BROWSER


def _traces():
    rng = np.random.default_rng(7)
    rows = []
    for condition in ("baseline", "contagion"):
        for seed in (0, 1):
            for t in range(6):
                for i in range(3):
                    valence, arousal = rng.uniform(-1, 1, size=2)
                    angle = float(np.degrees(np.arctan2(arousal, valence)) % 360)
                    rows.append(
                        {
                            "run_id": f"demo-{condition}-seed{seed}", "scenario": "demo",
                            "seed": seed, "agent": f"agent_{i}", "t": t,
                            "node": int(rng.integers(0, 4)), "action": 0,
                            "visible": t == 3, "found": t >= 3, "utility": 0.0,
                            "expected_utility": 0.0, "valence": valence, "entropy": 1.0,
                            "arousal": arousal, "radius": float(np.hypot(valence, arousal)),
                            "angle_deg": angle, "label": label_of(angle), "q_object": [1.0],
                            "condition": condition,
                        }
                    )  # fmt: skip
    return traces_frame(rows)


@pytest.fixture(scope="module")
def page(tmp_path_factory, browser):
    root = tmp_path_factory.mktemp("browser")
    run = root / "run"
    run.mkdir()
    write_traces(_traces(), run / "traces.parquet")
    edges = [[0, 1], [1, 2], [2, 3], [0, 3]]
    write_json({"package": "social-affect", "command": "run", "world": {"edges": edges}},
               run / "provenance.json")  # fmt: skip
    out = root / "out"
    out.mkdir()
    analyse.analyse([run], out, progress=False, per_cell=True)  # the GIF too
    return out / "report.html"


def test_every_image_of_the_report_loads_in_chromium(page, browser):
    html = page.read_text(encoding="utf-8")
    expected = html.count("<img ")
    assert expected >= 8  # figures, the graph and the GIF
    loaded, total = report_browser.count_loaded_images(page, browser=browser)
    assert total == expected
    assert loaded == total


def test_a_broken_image_is_noticed(tmp_path, page, browser):
    """The check can fail: corrupt one image's data and it no longer counts as loaded."""
    html = page.read_text(encoding="utf-8")
    start = html.index('src="data:image/png;base64,') + len('src="data:image/png;base64,')
    broken = tmp_path / "broken.html"
    broken.write_text(html[:start] + "AAAA" + html[start + 400 :], encoding="utf-8")
    loaded, total = report_browser.count_loaded_images(broken, browser=browser)
    assert total == html.count("<img ")
    assert loaded == total - 1


def test_the_page_renders_to_a_screenshot(tmp_path, page, browser):
    from PIL import Image

    shot = report_browser.screenshot(
        page, tmp_path / "shot.png", width=1000, height=1400, browser=browser
    )
    with Image.open(shot) as image:
        assert image.size == (1000, 1400)
        pixels = np.asarray(image.convert("L"), dtype=float)
    assert pixels.std() > 10  # text and figures, not a blank page
    assert (pixels < 100).mean() > 0.005  # some dark ink: the heading and tables drew
