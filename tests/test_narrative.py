"""Tests for social_affect.narrative: trajectories told in the words of the paper's Table 2."""

from __future__ import annotations

import dataclasses
import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from social_affect.emotion import LABELS
from social_affect.narrative import ALTERNATION, ARROW, LabelRun, label_runs, narrative


def test_separators():
    assert ARROW == " ⇒ "
    assert ALTERNATION == " ⇔ "


# --- label_runs ---------------------------------------------------------------------------------


def test_label_runs_by_hand():
    labels = ["alert", "alert", "calm", "calm", "calm", "alert"]
    arousal = [0.9, 0.7, 0.2, 0.0, -0.3, 0.5]
    runs = label_runs(labels, arousal)
    assert [(r.label, r.start, r.stop) for r in runs] == [
        ("alert", 0, 2),
        ("calm", 2, 5),
        ("alert", 5, 6),
    ]
    # drop = first arousal of the run - last one
    assert runs[0].arousal_drop == pytest.approx(0.2)
    assert runs[1].arousal_drop == pytest.approx(0.5)
    assert runs[2].arousal_drop == 0.0


def test_label_runs_of_nothing():
    assert label_runs([], []) == []


def test_label_runs_need_matching_lengths():
    with pytest.raises(ValueError, match=r"3 labels but 2 arousal values"):
        label_runs(["calm"] * 3, [0.0, 0.0])
    with pytest.raises(ValueError, match=r"3 labels but 2 arousal values"):
        narrative(["calm"] * 3, [0.0, 0.0])


def test_label_run_is_frozen():
    run = LabelRun("calm", 0, 3, 0.2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        run.label = "happy"


@settings(max_examples=50, deadline=None)
@given(st.lists(st.sampled_from(["calm", "alert", "angry"]), min_size=1, max_size=30))
def test_label_runs_partition_the_sequence(labels):
    arousal = [0.01 * t for t in range(len(labels))]
    runs = label_runs(labels, arousal)
    # the runs tile 0..T, each holds one label, and neighbours differ (maximal)
    assert [r.start for r in runs] == [0] + [r.stop for r in runs[:-1]]
    assert runs[-1].stop == len(labels)
    for run in runs:
        assert set(labels[run.start : run.stop]) == {run.label}
    for a, b in itertools.pairwise(runs):
        assert a.label != b.label
    assert [r.label for r in runs] == [k for k, _ in itertools.groupby(labels)]


# --- narrative: collapsing and capitalisation ---------------------------------------------------


def test_equal_labels_collapse():
    labels = ["alert"] * 4 + ["calm"] * 5
    arousal = [0.5] * 4 + [-0.5] * 5
    assert narrative(labels, arousal) == "Alert ⇒ Calm"


def test_single_point():
    assert narrative(["happy"], [0.3]) == "Happy"


def test_empty_trajectory():
    assert narrative([], []) == ""


def test_a_label_can_return():
    labels = ["calm"] * 4 + ["angry"] * 4 + ["calm"] * 4
    assert narrative(labels, [0.0] * 12) == "Calm ⇒ Angry ⇒ Calm"


# --- narrative: decreasing arousal --------------------------------------------------------------


def test_falling_arousal_reads_decreasingly():
    labels = ["alert"] * 5
    arousal = [0.9, 0.8, 0.7, 0.6, 0.5]  # falls by 0.4 > 0.1
    assert narrative(labels, arousal) == "Decreasingly alert"


def test_falling_calm_reads_calmer():
    assert narrative(["calm"] * 4, [-0.2, -0.4, -0.6, -0.8]) == "Calmer"


def test_rising_arousal_is_not_decreasing():
    assert narrative(["alert"] * 4, [0.1, 0.3, 0.5, 0.7]) == "Alert"


@pytest.mark.parametrize(
    ("arousal", "expected"),
    [
        ([0.1, 0.0], "Alert"),  # 0.1 - 0.0 = 0.1 exactly: not more than the threshold
        ([0.0, -0.1], "Alert"),  # 0.0 - (-0.1) = 0.1 exactly
        ([0.1, -1e-9], "Decreasingly alert"),  # just over
        ([0.5, 0.45], "Alert"),
    ],
)
def test_a_fall_of_exactly_the_threshold_is_not_decreasing(arousal, expected):
    assert narrative(["alert"] * len(arousal), arousal) == expected


@pytest.mark.parametrize(
    ("arousal", "threshold", "expected"),
    [
        ([0.5, 0.25], 0.25, "Sad"),  # fall 0.25 = threshold (exact in binary)
        ([0.5, 0.2499], 0.25, "Decreasingly sad"),
        ([0.5, 0.45], 0.0, "Decreasingly sad"),
        ([0.5, 0.5], 0.0, "Sad"),  # no fall at all is never decreasing
    ],
)
def test_threshold_is_a_parameter(arousal, threshold, expected):
    assert narrative(["sad"] * 2, arousal, threshold=threshold) == expected


def test_decrease_is_measured_first_to_last_within_the_run():
    # up then down to 0.05 below the start: net fall 0.05 (the 0.45 dip from the peak is ignored)
    assert narrative(["alert"] * 3, [0.5, 0.9, 0.45]) == "Alert"
    # down then partly back up: net fall 0.3
    assert narrative(["alert"] * 3, [0.9, 0.2, 0.6]) == "Decreasingly alert"


def test_decrease_is_per_run_not_across_runs():
    # each run is flat; the fall happens at the change of label
    labels = ["alert"] * 4 + ["calm"] * 4
    arousal = [0.9] * 4 + [-0.9] * 4
    assert narrative(labels, arousal) == "Alert ⇒ Calm"


def test_paper_scenario_three_shape():
    # calm (flat), angry at the miss (one point), alert with falling arousal, relaxed, calm
    labels = ["calm"] * 4 + ["angry"] + ["alert"] * 8 + ["relaxed"] + ["calm"] * 6
    arousal = [-0.6] * 4 + [0.4] + [0.9 - 0.05 * k for k in range(8)] + [-0.2] + [-0.5] * 6
    assert narrative(labels, arousal) == "Calm ⇒ Angry ⇒ Decreasingly alert ⇒ Relaxed ⇒ Calm"


def test_paper_scenario_two_shape():
    labels = ["calm"] * 30
    arousal = [-0.65, -0.7, -0.95] + [-0.97] * 27
    assert narrative(labels, arousal) == "Calmer"


# --- narrative: flicker -------------------------------------------------------------------------


def test_three_short_alternating_runs_flicker():
    labels = ["angry", "depressed", "angry"]
    assert narrative(labels, [0.0] * 3) == "Angry ⇔ Depressed"


def test_two_short_runs_are_not_a_flicker():
    assert narrative(["angry", "depressed"], [0.0, 0.0]) == "Angry ⇒ Depressed"


def test_long_flicker_reads_once():
    labels = ["angry", "angry", "depressed", "angry", "depressed", "depressed", "angry"]
    assert narrative(labels, [0.0] * 7) == "Angry ⇔ Depressed"


def test_flicker_after_a_long_run_and_before_another():
    labels = ["alert"] * 6 + ["angry", "depressed", "angry", "depressed"] + ["calm"] * 5
    assert narrative(labels, [0.0] * len(labels)) == "Alert ⇒ Angry ⇔ Depressed ⇒ Calm"


def test_paper_scenario_five_shape():
    labels = ["alert"] * 5 + ["angry", "depressed"] * 3 + ["angry"]
    arousal = [0.9] * 5 + [0.1] * 7
    assert narrative(labels, arousal) == "Alert ⇒ Angry ⇔ Depressed"


def test_a_run_longer_than_flicker_max_breaks_the_alternation():
    # runs: angry(1) depressed(4) angry(1): the middle run is too long to flicker
    labels = ["angry"] + ["depressed"] * 4 + ["angry"]
    assert narrative(labels, [0.0] * 6) == "Angry ⇒ Depressed ⇒ Angry"
    # with flicker_max = 4 it may
    assert narrative(labels, [0.0] * 6, flicker_max=4) == "Angry ⇔ Depressed"


def test_runs_of_exactly_flicker_max_points_may_flicker():
    labels = ["angry"] * 3 + ["sad"] * 3 + ["angry"] * 3
    assert narrative(labels, [0.0] * 9, flicker_max=3) == "Angry ⇔ Sad"
    assert narrative(labels, [0.0] * 9, flicker_max=2) == "Angry ⇒ Sad ⇒ Angry"


def test_three_different_short_labels_are_not_a_flicker():
    assert narrative(["angry", "sad", "depressed"], [0.0] * 3) == "Angry ⇒ Sad ⇒ Depressed"


def test_a_flicker_stops_at_a_third_label():
    # a b a | c a c: two alternations between different pairs
    labels = ["angry", "sad", "angry", "calm", "angry", "calm"]
    assert narrative(labels, [0.0] * 6) == "Angry ⇔ Sad ⇒ Calm ⇔ Angry"


def test_flicker_ignores_arousal_falls():
    labels = ["alert", "alert", "angry", "alert", "alert"]
    arousal = [0.9, 0.1, 0.5, 0.9, 0.1]  # each alert run falls by 0.8
    assert narrative(labels, arousal) == "Alert ⇔ Angry"


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.tuples(st.sampled_from(LABELS), st.integers(4, 8)), min_size=1, max_size=8),
)
def test_long_runs_read_as_their_labels_in_order(spec):
    # with every run longer than flicker_max and flat arousal, the narrative just lists
    # the distinct consecutive labels
    labels = [label for label, n in spec for _ in range(n)]
    arousal = [0.0] * len(labels)
    expected = ARROW.join(k.capitalize() for k, _ in itertools.groupby(labels))
    assert narrative(labels, arousal) == expected


def test_a_long_run_ending_a_flicker_is_not_repeated():
    labels = ["alert"] * 5 + ["angry", "alert", "angry"] + ["alert"] * 5 + ["calm"]
    assert narrative(labels, [0.5] * len(labels)) == "Alert ⇒ Angry ⇔ Alert ⇒ Calm"


def test_a_flicker_takes_in_at_most_one_plain_run():
    labels = ["alert", "angry", "alert"] + ["angry"] * 10 + ["alert"] * 10 + ["calm"]
    assert narrative(labels, [0.5] * len(labels)) == "Alert ⇔ Angry ⇒ Alert ⇒ Calm"
    # a run that says more than its label is kept
    falling = [0.9, 0.9, 0.9] + [0.8 - 0.05 * k for k in range(10)] + [0.0]
    labels = ["alert", "angry", "alert"] + ["angry"] * 10 + ["calm"]
    assert narrative(labels, falling) == "Alert ⇔ Angry ⇒ Decreasingly angry ⇒ Calm"
