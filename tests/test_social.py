"""The social channel's per-agent reference: theory of mind, empathic accuracy, contagion."""

from __future__ import annotations

import numpy as np
import pytest

from social_affect.emotion import LABEL_CENTRES_DEG, LABELS, label_index, polar
from social_affect.social import (
    LABEL_UNIT_VECTORS,
    NUM_LABELS,
    contagion_point,
    empathic_accuracy,
    outcome_likelihood,
    predicted_label,
    reference_step,
    tom_label_likelihood,
)
from social_affect.spec import AgentSpec, Prior
from social_affect.worlds import paper_world

N = 13


def uniform(absent=True):
    return np.full(N + absent, 1 / (N + absent))


def spec(D=None, absent_state=True, **kwargs):
    """An agent with D given (uniform over the object states when not); these tests read
    labels with the like-me reader of equation (1) unless told otherwise (the tracked one
    has tests/test_tracked.py)."""
    prior = Prior(absent_state=absent_state) if D is None else Prior.given(D, absent_state)
    return AgentSpec(prior=prior, **{"tom_model": "like_me", **kwargs})


def test_unit_vectors_are_the_label_centres():
    centres = np.radians([c for _, c in LABEL_CENTRES_DEG])
    np.testing.assert_allclose(
        LABEL_UNIT_VECTORS, np.stack([np.cos(centres), np.sin(centres)], axis=1), atol=1e-15
    )
    assert NUM_LABELS == len(LABELS) == 8


@pytest.mark.parametrize("standin", ["uniform", "peaked", "absent-heavy"])
@pytest.mark.parametrize("noise", [0.1, 0.5, 1.0])
def test_label_likelihood_is_a_distribution_over_labels_for_every_state(standin, noise):
    agent = spec(tom=True, tom_noise=noise, detection=0.9)
    b = {
        "uniform": uniform(),
        "peaked": np.r_[np.full(N, 0.01), 1 - 0.01 * N][::-1].copy(),
        "absent-heavy": np.r_[np.full(N, 0.02), 1 - 0.02 * N],
    }[standin]
    for k in (0, 5, 12):
        table = np.stack([tom_label_likelihood(agent, b, label, k) for label in range(8)])
        np.testing.assert_allclose(table.sum(axis=0), 1.0, atol=1e-14)
        assert (table >= noise / 8 - 1e-15).all()
        predicted = [empathic_accuracy(b, table[label]) for label in range(8)]
        assert sum(predicted) == pytest.approx(1.0, abs=1e-14)
        # three values per label: x = k, another node, absent
        for row in table:
            others = np.delete(row[:N], k)
            np.testing.assert_array_equal(others, others[0])


def test_likelihood_marginalises_the_outcome_the_other_saw():
    agent = spec(tom=True, tom_noise=0.2, detection=0.8)
    b, k = uniform(), 4
    seen_label = predicted_label(agent, b, k, 0)
    unseen_label = predicted_label(agent, b, k, 1)
    assert seen_label != unseen_label
    for label in range(8):
        got = tom_label_likelihood(agent, b, label, k)
        m = [(0.8 * (label == shown)) + 0.2 / 8 for shown in (seen_label, unseen_label)]
        expected = np.r_[np.full(N, 0.2 * m[0] + 0.8 * m[1]), m[1]]
        expected[k] = 0.8 * m[0] + 0.2 * m[1]
        np.testing.assert_allclose(got, expected, atol=1e-15)


def test_predicted_label_simulates_the_others_readout():
    # with a uniform stand-in, seeing the object collapses belief (low arousal) and is
    # pleasant (positive valence): relaxed or calm; missing it is mildly unpleasant and
    # leaves entropy high (alert or angry side)
    agent = spec(detection=0.95)
    b = uniform()
    likelihood = outcome_likelihood(agent, N + 1, 3)
    for outcome in (0, 1):
        after = b * likelihood[outcome] / (b @ likelihood[outcome])
        valence = agent.log_c[outcome] - (b @ likelihood.T) @ agent.log_c
        h = -(after[after > 0] * np.log(after[after > 0])).sum()
        arousal = 2 * h / np.log(b.size) - 1
        _, angle = polar(valence, arousal)
        assert predicted_label(agent, b, 3, outcome) == int(label_index(angle))
    assert LABELS[predicted_label(agent, b, 3, 0)] in ("relaxed", "happy", "calm")
    assert LABELS[predicted_label(agent, b, 3, 1)] in ("alert", "angry", "sad")


def _step(agent, prior, labels=(), nodes=(), node=0, visible=False, draw=0.5):
    return reference_step(paper_world(), agent, prior, node, visible, labels, nodes, draw)


def test_tom_direction_a_label_only_seeing_explains_raises_belief_at_its_node():
    agent = spec(tom=True)
    b, k = uniform(), 7
    found = predicted_label(agent, b, k, 0)
    assert found != predicted_label(agent, b, k, 1)  # only seeing the object explains it
    without = _step(spec(tom=False), b, [found], [k]).q_object
    with_tom = _step(agent, b, [found], [k]).q_object
    assert with_tom[k] > without[k] > 0
    assert with_tom[k] > 0.5  # a strong cue: (1 - eps) p against (1 - p) + eps / K
    others = np.delete(np.arange(N), [0, k])
    assert (with_tom[others] < without[others]).all()


def test_tom_with_a_missed_label_lowers_belief_at_its_node():
    agent = spec(tom=True)
    b, k = uniform(), 7
    missed = predicted_label(agent, b, k, 1)
    without = _step(spec(tom=False), b, [missed], [k]).q_object
    assert _step(agent, b, [missed], [k]).q_object[k] < without[k]


def _posterior_at_k(agent, labels, k):
    """Posterior at k after each label (shown at k, observer at node 0 seeing nothing)."""
    by_label = {label: _step(agent, uniform(), [label], [k]).q_object[k] for label in range(8)}
    return np.array([by_label[int(label)] for label in labels])


def test_an_honest_displayers_labels_move_belief_with_where_the_object_is():
    # Labels that follow what the sender saw (detection 0.95, false alarms 0.05) shift the
    # reader's belief at k by where the object is. (The random displayer's case runs through
    # the real display path in tests/test_social_runner.py.)
    agent = spec(tom=True)
    k, draws = 7, 2000
    rng = np.random.default_rng(3)
    seen_label = predicted_label(agent, uniform(), k, 0)
    missed_label = predicted_label(agent, uniform(), k, 1)
    honest_at = np.where(rng.random(draws) < 0.95, seen_label, missed_label)  # detection
    honest_elsewhere = np.where(rng.random(draws) < 0.05, seen_label, missed_label)  # false alarm
    gap = (
        _posterior_at_k(agent, honest_at, k).mean()
        - _posterior_at_k(agent, honest_elsewhere, k).mean()
    )
    assert gap > 0.3


def test_noise_one_makes_tom_change_nothing():
    prior = np.random.default_rng(4).dirichlet(np.ones(N + 1))
    labels, nodes = [0, 3, 6, 6], [2, 5, 7, 12]
    plain = _step(spec(tom=False), prior, labels, nodes, node=5)
    noisy = _step(spec(tom=True, tom_noise=1.0), prior, labels, nodes, node=5)
    np.testing.assert_allclose(noisy.q_object, plain.q_object, rtol=0, atol=1e-15)
    np.testing.assert_allclose(noisy.seen_label_prob, 1 / 8, atol=1e-15)
    assert np.isnan(plain.seen_label_prob).all() and plain.seen_label_prob.size == 4
    assert noisy.own_valence == plain.own_valence and noisy.label == plain.label


def test_tom_leaves_utility_and_own_valence_alone_but_moves_arousal():
    prior = uniform()
    found = predicted_label(spec(), prior, 7, 0)
    plain = _step(spec(tom=False), prior, [found], [7])
    tom = _step(spec(tom=True), prior, [found], [7])
    assert (tom.utility, tom.expected_utility, tom.own_valence) == (
        plain.utility,
        plain.expected_utility,
        plain.own_valence,
    )
    assert tom.entropy < plain.entropy and tom.own_arousal < plain.own_arousal


def test_the_prior_standin_uses_D_not_the_current_belief():
    D = uniform()
    belief = np.r_[np.full(N, 0.5 / N), 0.5]
    agent_self = spec(D=D, tom=True, tom_standin="self")
    agent_prior = spec(D=D, tom=True, tom_standin="prior")
    label, k = predicted_label(agent_self, D, 7, 0), 7
    prior_step = _step(agent_prior, belief, [label], [k])
    expected = belief * outcome_likelihood(agent_prior, N + 1, 0)[1]
    expected = expected * tom_label_likelihood(agent_prior, D, label, k)
    np.testing.assert_allclose(prior_step.q_object, expected / expected.sum(), atol=1e-15)
    assert prior_step.seen_label_prob[0] == pytest.approx(
        empathic_accuracy(D, tom_label_likelihood(agent_prior, D, label, k)), abs=1e-15
    )
    self_step = _step(agent_self, belief, [label], [k])
    assert abs(self_step.seen_label_prob[0] - prior_step.seen_label_prob[0]) > 0.01


def test_same_label_at_two_nodes_reads_against_each_node():
    agent = spec(tom=True)
    prior = uniform()
    found = predicted_label(agent, prior, 4, 0)
    at_4 = _step(agent, prior, [found], [4]).q_object
    at_9 = _step(agent, prior, [found], [9]).q_object
    assert at_4[4] > at_4[9] and at_9[9] > at_9[4]
    np.testing.assert_allclose(at_4[[4, 9]], at_9[[9, 4]], atol=1e-15)  # the same evidence, moved
    # two labels: swapping their nodes changes the update unless the labels are equal
    missed = predicted_label(agent, prior, 4, 1)
    one = _step(agent, prior, [found, missed], [4, 9]).q_object
    other = _step(agent, prior, [found, missed], [9, 4]).q_object
    assert one[4] > other[4] and one[9] < other[9]
    permuted = _step(agent, prior, [missed, found], [9, 4]).q_object  # pairs travel together
    np.testing.assert_allclose(permuted, one, atol=1e-15)


# --- contagion --------------------------------------------------------------------------


def test_lambda_zero_keeps_the_own_point():
    assert contagion_point(0.3, -0.4, [0, 2, 5], 0.0) == (0.3, -0.4)


@pytest.mark.parametrize("label", range(8))
def test_lambda_one_with_one_seen_label_feels_that_label(label):
    valence, arousal = contagion_point(0.2, -0.7, [label], 1.0)
    radius, angle = polar(valence, arousal)
    assert int(label_index(angle)) == label
    assert radius == pytest.approx(np.hypot(0.2, -0.7), abs=1e-15)


@pytest.mark.parametrize(("a", "b"), [(0, 4), (1, 5), (2, 6), (3, 7)])
def test_two_opposite_labels_do_not_pull(a, b):
    assert contagion_point(0.25, 0.5, [a, b], 1.0) == (0.25, 0.5)
    assert contagion_point(0.25, 0.5, [a, b, a, b], 0.7) == (0.25, 0.5)


def test_contagion_mixes_own_and_seen_at_the_own_intensity():
    own = np.array([0.6, 0.0])  # happy, intensity 0.6
    valence, arousal = contagion_point(*own, [2, 2, 1], 0.5)  # alert, alert, excited
    direction = 2 * LABEL_UNIT_VECTORS[2] + LABEL_UNIT_VECTORS[1]
    seen = 0.6 * direction / np.hypot(*direction)
    np.testing.assert_allclose([valence, arousal], 0.5 * own + 0.5 * seen, atol=1e-15)
    assert contagion_point(0.6, 0.0, [], 1.0) == (0.6, 0.0)


def test_contagion_in_the_step_moves_the_felt_point_not_the_beliefs():
    prior = uniform()
    plain = _step(spec(), prior, [2, 2], [3, 4])
    caught = _step(spec(contagion=1.0), prior, [2, 2], [3, 4])
    np.testing.assert_array_equal(caught.q_object, plain.q_object)
    np.testing.assert_array_equal(caught.marginal, plain.marginal)
    assert (caught.own_valence, caught.own_arousal) == (plain.own_valence, plain.own_arousal)
    assert LABELS[caught.label] == "alert"
    assert (plain.valence, plain.arousal) == (plain.own_valence, plain.own_arousal)


# --- validation -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"tom_noise": 0.0}, r"tom_noise must be a number in \(0, 1\] \(epsilon.*got 0\.0"),
        ({"tom_noise": 1.5}, r"tom_noise must be a number in \(0, 1\].*got 1\.5"),
        ({"contagion": -0.1}, r"contagion must be a number in \[0, 1\], got -0\.1"),
        ({"contagion": 1.1}, r"contagion must be a number in \[0, 1\], got 1\.1"),
        ({"contagion": True}, r"contagion must be a number in \[0, 1\], got True"),
        ({"tom_standin": "other"}, r"tom_standin must be one of 'self', 'prior', got 'other'"),
        ({"tom": 1}, r"tom must be True or False, got 1"),
        ({"selection": "greedy"}, r"selection must be one of 'stochastic', 'deterministic'"),
        ({"horizon": 0}, r"horizon must be an integer (>= 1|in 1\.\.\d+), got 0"),
        ({"gamma": 0.0}, r"gamma must be a number > 0, got 0\.0"),
        ({"detection": 0.5}, r"detection must be a number in \(0\.5, 1\], got 0\.5"),
        ({"D": np.full(14, 2 / 14)}, r"D must be finite, non-negative and sum to 1"),
        ({"D": np.r_[np.full(13, 1 / 13), np.nan]}, r"D must be finite"),
        ({"D": np.ones(1)}, r"D must be a vector of at least 2"),
    ],
)
def test_bad_agent_specs_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        spec(**kwargs)


def test_reference_step_refuses_a_prior_that_does_not_fit():
    with pytest.raises(
        ValueError, match="D has 13 states; a 13-node world with absent_state=True needs 14"
    ):
        reference_step(paper_world(), spec(D=uniform(False)), uniform(False), 0, False, [], [], 0.5)
    with pytest.raises(ValueError, match="sums to 2"):
        _step(spec(), 2 * uniform())
