"""Tests for social_affect.emotion: the circumplex readout (docs/design.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from social_affect import emotion
from social_affect.agent import read_affect
from social_affect.inference import exact_posterior, marginals
from social_affect.scenarios import get_scenario, scenario_model
from social_affect.worlds import paper_world

# ln(1 + e): the normaliser of softmax([1, 0]); log P(o | C) = [1 - L, -L].
LN_1_PLUS_E = math.log(1.0 + math.e)  # 1.3132616875...
PAPER_LOG_C = np.array([1.0 - LN_1_PLUS_E, -LN_1_PLUS_E])  # [-0.313262, -1.313262]
VISIBLE, NOT_VISIBLE = 0, 1


def _slow_label(angle_deg: float) -> str:
    """Half-open sectors [c - 22.5, c + 22.5) by direct comparison, written independently."""
    a = math.fmod(angle_deg, 360.0)
    if a < 0:
        a += 360.0
    if a >= 337.5:  # the happy sector wraps around 0
        return "happy"
    names = ["happy", "excited", "alert", "angry", "sad", "depressed", "calm", "relaxed"]
    for k, name in enumerate(names):
        centre = 45.0 * k
        if centre - 22.5 <= a < centre + 22.5:
            return name
    raise AssertionError(f"no sector for {angle_deg}")


# --- label table --------------------------------------------------------------------------------


def test_labels_are_the_paper_ticks_counter_clockwise_from_positive_valence():
    assert emotion.LABEL_CENTRES_DEG == (
        ("happy", 0.0),
        ("excited", 45.0),
        ("alert", 90.0),
        ("angry", 135.0),
        ("sad", 180.0),
        ("depressed", 225.0),
        ("calm", 270.0),
        ("relaxed", 315.0),
    )
    assert emotion.LABELS == (
        "happy",
        "excited",
        "alert",
        "angry",
        "sad",
        "depressed",
        "calm",
        "relaxed",
    )
    assert emotion.SECTOR_WIDTH_DEG == 45.0


# --- log_softmax, utility, expected utility -----------------------------------------------------


def test_log_softmax_of_the_paper_preferences():
    # log softmax([1, 0]) = [1 - ln(1 + e), -ln(1 + e)]: a gap of exactly 1 nat.
    result = emotion.log_softmax(np.array([1.0, 0.0]))
    assert_allclose(result, PAPER_LOG_C, rtol=0, atol=1e-15)
    assert_allclose(result[0] - result[1], 1.0, rtol=0, atol=1e-15)


def test_log_softmax_is_stable_for_huge_logits():
    # exp(1000) overflows; the stable form gives [0, -1000] (softmax is one-hot up to e^-1000).
    result = emotion.log_softmax(np.array([1000.0, 0.0]))
    assert np.all(np.isfinite(result))
    assert_allclose(result, [0.0, -1000.0], atol=1e-12)


def test_log_softmax_works_along_the_last_axis():
    x = np.array([[0.0, 0.0], [np.log(3.0), 0.0]])
    # row 0: log(1/2) twice; row 1: softmax = [3/4, 1/4]
    expected = np.log([[0.5, 0.5], [0.75, 0.25]])
    assert_allclose(emotion.log_softmax(x), expected, atol=1e-15)


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-50, 50, allow_nan=False), min_size=2, max_size=8),
    st.floats(-100, 100, allow_nan=False),
)
def test_log_softmax_normalises_and_ignores_shifts(logits, shift):
    x = np.array(logits)
    result = emotion.log_softmax(x)
    assert_allclose(np.exp(result).sum(), 1.0, atol=1e-12)
    assert np.all(result <= 1e-12)
    assert_allclose(emotion.log_softmax(x + shift), result, atol=1e-9)
    # independent formula: x - log(sum(exp(x))) is safe for |x| <= 50
    assert_allclose(result, x - np.log(np.exp(x).sum()), atol=1e-9)


def test_utility_indexes_the_log_preferences():
    assert emotion.utility(VISIBLE, PAPER_LOG_C) == pytest.approx(1.0 - LN_1_PLUS_E, abs=1e-15)
    assert emotion.utility(NOT_VISIBLE, PAPER_LOG_C) == pytest.approx(-LN_1_PLUS_E, abs=1e-15)
    assert_array_equal(emotion.utility(np.array([1, 0, 1]), PAPER_LOG_C), PAPER_LOG_C[[1, 0, 1]])


def test_expected_utility_by_hand():
    # EU = 0.25 (1 - L) + 0.75 (-L) = 0.25 - L
    eu = emotion.expected_utility(np.array([0.25, 0.75]), PAPER_LOG_C)
    assert eu == pytest.approx(0.25 - LN_1_PLUS_E, abs=1e-14)


def test_expected_utility_broadcasts_over_leading_axes():
    p = np.array([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5]])
    expected = [PAPER_LOG_C[0], PAPER_LOG_C[1], PAPER_LOG_C.mean()]
    assert_allclose(emotion.expected_utility(p, PAPER_LOG_C), expected, atol=1e-15)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 1.0))
def test_valence_lies_in_minus_one_one_with_a_one_nat_gap(p_visible):
    # With C = [1, 0] the two log preferences differ by 1, so U - EU is in [-1, 1]:
    # seen: V = 1 - p_visible, unseen: V = -p_visible.
    p = np.array([p_visible, 1.0 - p_visible])
    assert emotion.valence(VISIBLE, p, PAPER_LOG_C) == pytest.approx(1.0 - p_visible, abs=1e-12)
    assert emotion.valence(NOT_VISIBLE, p, PAPER_LOG_C) == pytest.approx(-p_visible, abs=1e-12)


def test_valence_by_hand_with_another_preference_gap():
    # C = [3, 0]: log C = [3 - ln(1 + e^3), -ln(1 + e^3)]; the gap is 3, so V = 3 (1 - p) seen
    log_c = emotion.log_softmax(np.array([3.0, 0.0]))
    assert emotion.valence(0, np.array([0.2, 0.8]), log_c) == pytest.approx(2.4, abs=1e-12)
    assert emotion.valence(1, np.array([0.2, 0.8]), log_c) == pytest.approx(-0.6, abs=1e-12)


def test_valence_broadcasts_over_outcomes_and_predictions():
    p = np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]])
    assert_allclose(emotion.valence(np.array([1, 0, 0]), p, PAPER_LOG_C), [-1.0, 0.5, 1.0])


@pytest.mark.parametrize("outcome", [True, False, np.bool_(True), np.array([True, False])])
def test_utility_rejects_booleans(outcome):
    # a bool would index as a mask (or as 0/1 silently): an observation is an index
    with pytest.raises(ValueError, match="integer index"):
        emotion.utility(outcome, PAPER_LOG_C)
    with pytest.raises(ValueError, match="integer index"):
        emotion.valence(outcome, np.array([0.5, 0.5]), PAPER_LOG_C)


@pytest.mark.parametrize("outcome", [0.0, 1.5, "0"])
def test_utility_rejects_non_integers(outcome):
    with pytest.raises(ValueError, match="integer index"):
        emotion.utility(outcome, PAPER_LOG_C)


# --- entropy and arousal ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("q", "expected"),
    [
        ([1.0, 0.0, 0.0], 0.0),
        ([0.5, 0.5], math.log(2.0)),
        ([0.5, 0.5, 0.0, 0.0], math.log(2.0)),  # zeros contribute 0 log 0 = 0
        ([0.25] * 4, math.log(4.0)),
        # -(0.5 ln 0.5 + 2 * 0.25 ln 0.25) = 0.5 ln 2 + ln 2 = 1.5 ln 2
        ([0.5, 0.25, 0.25], 1.5 * math.log(2.0)),
    ],
)
def test_entropy_by_hand(q, expected):
    assert emotion.entropy(np.array(q)) == pytest.approx(expected, abs=1e-15)


def test_entropy_works_along_the_last_axis():
    q = np.array([[1.0, 0.0], [0.5, 0.5]])
    assert_allclose(emotion.entropy(q), [0.0, math.log(2.0)], atol=1e-15)


def test_entropy_of_a_one_hot_has_no_nan():
    result = emotion.entropy(np.eye(5))
    assert np.all(np.isfinite(result))
    assert_array_equal(result, np.zeros(5))


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=2, max_size=20).filter(lambda w: sum(w) > 1e-6))
def test_entropy_and_arousal_bounds(weights):
    q = np.array(weights) / np.sum(weights)
    h = float(emotion.entropy(q))
    s = q.size
    assert np.isfinite(h)
    assert -1e-12 <= h <= math.log(s) + 1e-12
    a = float(emotion.arousal(h, s))
    assert -1.0 - 1e-12 <= a <= 1.0 + 1e-12


@pytest.mark.parametrize("num_states", [2, 13, 14])
def test_arousal_endpoints_and_midpoint(num_states):
    ln_s = math.log(num_states)
    # certain -> -1, uniform -> +1, half the maximal entropy -> 0
    assert emotion.arousal(0.0, num_states) == pytest.approx(-1.0, abs=1e-15)
    assert emotion.arousal(ln_s, num_states) == pytest.approx(1.0, abs=1e-15)
    assert emotion.arousal(ln_s / 2.0, num_states) == pytest.approx(0.0, abs=1e-15)
    assert_allclose(emotion.arousal(np.array([0.0, ln_s]), num_states), [-1.0, 1.0], atol=1e-15)


def test_arousal_of_a_uniform_belief_is_one():
    q = np.full(14, 1.0 / 14)
    assert emotion.arousal(emotion.entropy(q), 14) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("num_states", [1, 0, -3])
def test_arousal_needs_two_states(num_states):
    with pytest.raises(ValueError, match="at least two object states"):
        emotion.arousal(0.0, num_states)


# --- polar form ---------------------------------------------------------------------------------


def test_polar_three_four_five():
    radius, angle = emotion.polar(3.0, 4.0)
    assert radius == pytest.approx(5.0, abs=1e-15)
    assert angle == pytest.approx(math.degrees(math.atan(4.0 / 3.0)), abs=1e-12)  # 53.13°


@pytest.mark.parametrize(
    ("valence", "arousal", "angle", "label"),
    [
        (1.0, 0.0, 0.0, "happy"),
        (1.0, 1.0, 45.0, "excited"),
        (0.0, 1.0, 90.0, "alert"),
        (-1.0, 1.0, 135.0, "angry"),
        (-1.0, 0.0, 180.0, "sad"),
        (-1.0, -1.0, 225.0, "depressed"),
        (0.0, -1.0, 270.0, "calm"),
        (1.0, -1.0, 315.0, "relaxed"),
    ],
)
def test_polar_quadrants(valence, arousal, angle, label):
    radius, theta = emotion.polar(valence, arousal)
    assert radius == pytest.approx(math.hypot(valence, arousal), abs=1e-15)
    assert theta == pytest.approx(angle, abs=1e-12)
    assert emotion.label_of(float(theta)) == label


def test_polar_keeps_the_quadrant_that_tan_inverse_loses():
    # The paper writes theta = tan^-1(A / V). For V < 0, A > 0 that gives -45° (relaxed side);
    # the four-quadrant angle is 135°: negative valence with high arousal is anger.
    valence, arousal = -0.5, 0.5
    paper_angle = math.degrees(math.atan(arousal / valence)) % 360.0
    assert paper_angle == pytest.approx(315.0)
    _, angle = emotion.polar(valence, arousal)
    assert angle == pytest.approx(135.0, abs=1e-12)
    assert emotion.label_of(float(angle)) == "angry"
    # and the opposite point (V > 0, A < 0) has the same ratio A/V but is relaxed
    _, opposite = emotion.polar(-valence, -arousal)
    assert emotion.label_of(float(opposite)) == "relaxed"


def test_polar_angle_is_nonnegative_below_the_axis():
    # atan2 gives -90° for (V=0, A<0); the readout reports it mod 360 as 270°.
    _, angle = emotion.polar(0.0, -0.3)
    assert angle == pytest.approx(270.0, abs=1e-12)


def test_polar_broadcasts_arrays():
    radius, angle = emotion.polar(np.array([1.0, 0.0, -2.0]), np.array([0.0, 2.0, 0.0]))
    assert_allclose(radius, [1.0, 2.0, 2.0], atol=1e-15)
    assert_allclose(angle, [0.0, 90.0, 180.0], atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.floats(-1, 1), st.floats(-1, 1))
def test_polar_round_trips_to_cartesian(valence, arousal):
    radius, angle = emotion.polar(valence, arousal)
    assert radius >= 0.0
    # the strict upper bound < 360 is pinned by the exact cases below
    assert 0.0 <= angle <= 360.0
    theta = math.radians(float(angle))
    assert radius * math.cos(theta) == pytest.approx(valence, abs=1e-12)
    assert radius * math.sin(theta) == pytest.approx(arousal, abs=1e-12)


# --- the origin -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("valence", "arousal"),
    [
        (0.0, 0.0),
        (-0.0, 0.0),  # atan2(0, -0) is 180°: "sad"
        (-0.0, -0.0),  # atan2(-0, -0) is -180°: "sad"
        (0.0, -0.0),
        (-2.7755575615628914e-17, -2.7755575615628914e-17),  # 225°: "depressed" by rounding
        (3e-13, -4e-13),
    ],
)
def test_the_origin_has_one_documented_label_whatever_its_zeros_or_rounding(valence, arousal):
    radius, angle = emotion.polar(valence, arousal)
    assert radius < emotion.ORIGIN_RADIUS
    assert angle == 0.0
    assert emotion.label_of(float(angle)) == emotion.ORIGIN_LABEL == "happy"


def test_contagion_towards_the_opposite_label_lands_on_the_origin_label():
    # own point at 45° (excited), one sender seen "depressed" (225°), λ = 0.5: the felt point
    # cancels to a rounding residue of ~3e-17 whose atan2 angle is 225°
    from social_affect.social import contagion_point

    felt = contagion_point(0.3, 0.3, [emotion.LABELS.index("depressed")], 0.5)
    assert 0.0 < math.hypot(*felt) < emotion.ORIGIN_RADIUS
    _, angle = emotion.polar(*felt)
    assert emotion.label_of(float(angle)) == emotion.ORIGIN_LABEL
    # detection 1 on a revisit (V = 0, A > 0) while seeing "calm": exactly the origin
    felt = contagion_point(0.0, 0.6, [emotion.LABELS.index("calm")], 0.5)
    assert felt == (0.0, 0.0)
    assert emotion.label_of(float(emotion.polar(*felt)[1])) == emotion.ORIGIN_LABEL


def test_label_index_takes_the_radius_for_angles_not_from_polar():
    angles = np.array([225.0, 225.0, 180.0])
    radii = np.array([0.0, 0.5, 1e-13])
    assert_array_equal(emotion.label_index(angles, radii), [0, 5, 0])
    assert emotion.label_of(225.0, 0.0) == emotion.ORIGIN_LABEL
    assert emotion.label_of(225.0, emotion.ORIGIN_RADIUS) == "depressed"  # the bound is open
    with pytest.raises(ValueError, match="radii must be non-negative"):
        emotion.label_index(10.0, -1.0)
    with pytest.raises(ValueError, match="radii must be non-negative"):
        emotion.label_index(10.0, float("nan"))


# --- labels -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("angle", "label"),
    [
        (0.0, "happy"),
        (22.4999, "happy"),
        (22.5, "excited"),  # the lower edge belongs to the sector
        (45.0, "excited"),
        (67.4999, "excited"),
        (67.5, "alert"),
        (112.4999, "alert"),
        (112.5, "angry"),
        (157.5, "sad"),
        (202.5, "depressed"),
        (247.4999, "depressed"),
        (247.5, "calm"),
        (292.4999, "calm"),
        (292.5, "relaxed"),
        (337.4999, "relaxed"),
        (337.5, "happy"),  # happy wraps around 0°
        (359.9999, "happy"),
        (360.0, "happy"),
        (-0.0001, "happy"),
        (-22.5, "happy"),  # -22.5 = 337.5 (mod 360), the happy sector's lower edge
        (-22.5001, "relaxed"),
        (-90.0, "calm"),
        (-135.0, "depressed"),
        (405.0, "excited"),
        (765.0, "excited"),
        (-315.0, "excited"),
    ],
)
def test_label_sectors_are_half_open(angle, label):
    assert emotion.label_of(angle) == label
    assert _slow_label(angle) == label  # the reference agrees with the table


@pytest.mark.parametrize("angle", [math.nan, math.inf, -math.inf])
def test_label_of_rejects_non_finite_angles(angle):
    # NaN would otherwise fall into the first sector and read "happy"
    with pytest.raises(ValueError, match="finite"):
        emotion.label_of(angle)
    with pytest.raises(ValueError, match="finite"):
        emotion.label_index(np.array([10.0, angle]))


def test_label_index_on_arrays_matches_labels():
    angles = np.array([0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0])
    index = emotion.label_index(angles)
    assert index.dtype == np.int64
    assert_array_equal(index, np.arange(8))


@settings(max_examples=50, deadline=None)
@given(st.floats(-720.0, 720.0, allow_nan=False).map(lambda a: round(a, 6)))
def test_label_matches_an_independent_sector_lookup(angle):
    # angles on a 1e-6 grid: away from the 1-ulp neighbourhood of the edges
    assert emotion.label_of(angle) == _slow_label(angle)


@pytest.mark.parametrize(("name", "centre"), emotion.LABEL_CENTRES_DEG)
def test_sector_centres_and_just_inside_edges(name, centre):
    assert emotion.label_of(centre) == name
    assert emotion.label_of(centre - 22.5) == name
    assert emotion.label_of(centre + 22.4999) == name
    assert emotion.label_of(centre + 22.5) != name


# --- end to end, by hand: t = 0 of the paper's scenarios 1 and 2 --------------------------------


def _paper_readout(scenario_name: str):
    scenario = get_scenario(scenario_name)
    model = scenario_model(scenario, paper_world())
    obs = (0, NOT_VISIBLE)  # at node 0 (the start); the object is at node 5, so not visible
    joint, _ = exact_posterior(model, model.D, obs)
    qs = marginals(joint)
    return read_affect(model, model.D, qs, obs), qs


def test_paper_s2_first_step_by_hand():
    # Prior over 14 object states: softmax(5 onehot(5)); Z = e^5 + 13 = 161.4132.
    z = math.exp(5.0) + 13.0
    q_other, q5 = 1.0 / z, math.exp(5.0) / z  # 0.0061953, 0.9194613
    # P(visible | at 0) = 0.95 q_0 + 0.05 (q_1 + ... + q_12) + 0 q_absent
    #                   = (0.95 + 0.05 (11 + e^5)) / Z = 0.05 + 0.85 / Z = 0.0552660
    p_vis = 0.95 * q_other + 0.05 * (11 * q_other + q5)
    assert p_vis == pytest.approx(0.05 + 0.85 / z, abs=1e-15)
    eu = p_vis * (1.0 - LN_1_PLUS_E) + (1.0 - p_vis) * (-LN_1_PLUS_E)  # -L + p_vis = -1.2579957
    u = -LN_1_PLUS_E  # not visible: -1.3132617
    v = u - eu  # = -p_vis = -0.0552660
    # posterior after "not visible" at node 0: q_j P(not visible | 0, j), normalised by 1 - p_vis
    w = np.array([0.05 * q_other] + [0.95 * q_other] * 12 + [1.0 * q_other])
    w[5] = 0.95 * q5
    w /= 1.0 - p_vis  # [0.000328, 0.005891 x 11, 0.924586 at node 5, 0.006558 absent]
    h = -float(np.sum(w * np.log(w)))  # 0.4561055 nats
    a = 2.0 * h / math.log(14.0) - 1.0  # -0.6543421
    angle = math.degrees(math.atan2(a, v)) % 360.0  # 265.17°: calm (247.5..292.5)

    readout, qs = _paper_readout("paper_s2")
    assert_allclose(qs[1], w, atol=1e-12)
    assert readout.utility == pytest.approx(u, abs=1e-12)
    assert readout.expected_utility == pytest.approx(eu, abs=1e-12)
    assert readout.valence == pytest.approx(v, abs=1e-12)
    assert readout.valence == pytest.approx(-0.0552660, abs=1e-7)
    assert readout.entropy == pytest.approx(h, abs=1e-12)
    assert readout.entropy == pytest.approx(0.4561055, abs=1e-7)
    assert readout.arousal == pytest.approx(a, abs=1e-12)
    assert readout.arousal == pytest.approx(-0.6543421, abs=1e-7)
    assert readout.radius == pytest.approx(math.hypot(v, a), abs=1e-12)
    assert readout.angle_deg == pytest.approx(angle, abs=1e-9)
    assert readout.angle_deg == pytest.approx(265.172, abs=1e-3)
    assert readout.label == "calm"


def test_paper_s1_first_step_by_hand():
    # Uniform prior over 14 states (13 nodes + absent).
    # P(visible | at 0) = (0.95 + 12 * 0.05) / 14 = 1.55 / 14 = 0.1107143
    p_vis = 1.55 / 14.0
    eu = -LN_1_PLUS_E + p_vis  # -1.2025474
    v = -p_vis  # U - EU with U = -L
    # posterior weights ∝ [0.05, 0.95 x 12, 1] with normaliser 12.45 = 14 (1 - p_vis)
    w = np.array([0.05] + [0.95] * 12 + [1.0]) / 12.45
    h = -float(np.sum(w * np.log(w)))  # 2.5807190 nats (ln 14 = 2.6390573)
    a = 2.0 * h / math.log(14.0) - 1.0  # 0.9557885
    angle = math.degrees(math.atan2(a, v)) % 360.0  # 96.61°: alert (67.5..112.5)

    readout, qs = _paper_readout("paper_s1")
    assert_allclose(qs[1], w, atol=1e-12)
    assert readout.expected_utility == pytest.approx(eu, abs=1e-12)
    assert readout.valence == pytest.approx(v, abs=1e-12)
    assert readout.valence == pytest.approx(-0.1107143, abs=1e-7)
    assert readout.entropy == pytest.approx(h, abs=1e-12)
    assert readout.arousal == pytest.approx(a, abs=1e-12)
    assert readout.arousal == pytest.approx(0.9557885, abs=1e-7)
    assert readout.angle_deg == pytest.approx(angle, abs=1e-9)
    assert readout.angle_deg == pytest.approx(96.607, abs=1e-3)
    assert readout.label == "alert"


def test_seeing_the_object_is_better_than_expected():
    # paper_s2 from node 5 (the remembered node), object seen: V = 1 - P(visible) > 0.
    scenario = get_scenario("paper_s2")
    model = scenario_model(scenario, paper_world())
    prior = (np.eye(13)[5], model.D[1])
    obs = (5, VISIBLE)
    joint, _ = exact_posterior(model, prior, obs)
    readout = read_affect(model, prior, marginals(joint), obs)
    z = math.exp(5.0) + 13.0
    # P(visible | at 5) = 0.95 q_5 + 0.05 (12 other nodes) + 0 q_absent = 0.9198 (V = 0.0802)
    p_vis = (0.95 * math.exp(5.0) + 12 * 0.05) / z
    assert readout.valence == pytest.approx(1.0 - p_vis, abs=1e-12)
    assert readout.valence > 0


def test_polar_label_is_polar_and_label_of_bit_for_bit():
    from social_affect.emotion import SECTOR_UPPER_EDGES_DEG, polar_label

    rng = np.random.default_rng(4)
    edges = np.radians(SECTOR_UPPER_EDGES_DEG)
    points = [(0.0, 0.0), (-0.0, 0.0), (-1.0, -0.0), (1e-13, -1e-13), (-1.0, 0.0), (0.0, -2.0)]
    points += [(np.cos(e), np.sin(e)) for e in edges]  # on (or one rounding off) the edges
    points += [tuple(p) for p in rng.normal(size=(200, 2)) * rng.choice([1e-3, 1.0, 5.0])]
    for v, a in points:
        radius, angle = emotion.polar(v, a)
        expected = (float(radius), float(angle), emotion.label_of(float(angle)))
        assert polar_label(v, a) == expected
