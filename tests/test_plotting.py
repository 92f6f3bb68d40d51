"""Tests for social_affect.plotting: trace tables drawn to PNG files with the Agg backend."""

from __future__ import annotations

import matplotlib
import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from social_affect import plotting
from social_affect.traces import traces_frame

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _run(num_steps: int = 6, run_id: str = "paper_s1-seed0", num_states: int = 14) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for t in range(num_steps):
        valence, arousal = float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1))
        rows.append(
            {
                "run_id": run_id, "scenario": run_id.split("-")[0], "seed": 0,
                "agent": "agent_0", "t": t, "node": t % 13, "action": (t + 1) % 13,
                "visible": False, "found": False, "utility": -1.3, "expected_utility": -1.2,
                "valence": valence, "entropy": 1.0, "arousal": arousal,
                "radius": float(np.hypot(valence, arousal)),
                "angle_deg": float(np.degrees(np.arctan2(arousal, valence)) % 360),
                "label": "alert", "q_object": rng.dirichlet(np.ones(num_states)),
            }
        )  # fmt: skip
    return traces_frame(rows)


def _assert_png(path, width: int, height: int) -> np.ndarray:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE
    assert len(data) > 5_000  # a drawn figure, not an empty canvas
    image = mpimg.imread(path)
    assert image.shape[:2] == (height, width)  # figsize (inches) x dpi
    assert image[..., :3].std() > 0.05  # something other than one flat colour
    return image


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def test_backend_is_agg():
    assert matplotlib.get_backend().lower() == "agg"


def test_circumplex_figure_is_a_png(tmp_path):
    path = plotting.circumplex_figure(_run(), tmp_path / "circ.png", title="scenario 1")
    assert path == tmp_path / "circ.png"
    _assert_png(path, width=520, height=520)  # 5.2 x 5.2 in at 100 dpi


def test_circumplex_figure_respects_dpi(tmp_path):
    path = plotting.circumplex_figure(_run(), tmp_path / "circ.png", dpi=50)
    _assert_png(path, width=260, height=260)


def test_beliefs_figure_is_a_png(tmp_path):
    labels = [str(i) for i in range(13)] + ["absent"]
    path = plotting.beliefs_figure(_run(), tmp_path / "b.png", object_node=5, state_labels=labels)
    assert path == tmp_path / "b.png"
    _assert_png(path, width=700, height=360)  # 7.0 x 3.6 in at 100 dpi


def test_beliefs_figure_without_an_object(tmp_path):
    path = plotting.beliefs_figure(_run(num_states=13), tmp_path / "b.png", object_node=None)
    _assert_png(path, width=700, height=360)


def test_figures_are_closed_after_saving(tmp_path):
    before = set(plt.get_fignums())
    plotting.circumplex_figure(_run(), tmp_path / "c.png")
    plotting.beliefs_figure(_run(), tmp_path / "b.png", object_node=5)
    assert set(plt.get_fignums()) == before


def test_figures_are_written_atomically_into_new_directories(tmp_path):
    path = plotting.circumplex_figure(_run(), tmp_path / "figs" / "deep" / "c.png")
    assert path.is_file()
    assert [p.name for p in path.parent.iterdir()] == ["c.png"]  # no temporary left


def test_unsorted_rows_draw_the_same_figure(tmp_path):
    run = _run()
    shuffled = run.sample(frac=1.0, random_state=1)
    assert not shuffled["t"].is_monotonic_increasing
    a = plotting.circumplex_figure(run, tmp_path / "a.png")
    b = plotting.circumplex_figure(shuffled, tmp_path / "b.png")
    np.testing.assert_array_equal(mpimg.imread(a), mpimg.imread(b))


def test_plotting_does_not_mutate_the_table(tmp_path):
    run = _run().iloc[::-1]
    copy = run.copy()
    plotting.circumplex_figure(run, tmp_path / "c.png")
    plotting.beliefs_figure(run, tmp_path / "b.png", object_node=5)
    pd.testing.assert_frame_equal(run, copy)


@pytest.mark.parametrize("draw", ["circumplex", "beliefs"])
def test_an_empty_run_is_rejected(tmp_path, draw):
    empty = _run().iloc[:0]
    target = tmp_path / "x.png"
    with pytest.raises(ValueError, match="cannot plot an empty run"):
        if draw == "circumplex":
            plotting.circumplex_figure(empty, target)
        else:
            plotting.beliefs_figure(empty, target, object_node=5)
    assert not target.exists()


@pytest.mark.parametrize("draw", ["circumplex", "beliefs"])
def test_two_runs_mixed_are_rejected(tmp_path, draw):
    mixed = pd.concat([_run(run_id="paper_s1-seed0"), _run(run_id="paper_s1-seed1")])
    target = tmp_path / "x.png"
    target.write_bytes(b"old figure")
    with pytest.raises(ValueError, match="expected one run, got 2"):
        if draw == "circumplex":
            plotting.circumplex_figure(mixed, target)
        else:
            plotting.beliefs_figure(mixed, target, object_node=5)
    assert target.read_bytes() == b"old figure"  # nothing half-written over it


def test_state_labels_must_match_the_belief_rows(tmp_path):
    with pytest.raises(ValueError, match=r"3 state labels for 14 belief rows"):
        plotting.beliefs_figure(
            _run(), tmp_path / "b.png", object_node=5, state_labels=["a", "b", "c"]
        )
    assert not (tmp_path / "b.png").exists()
