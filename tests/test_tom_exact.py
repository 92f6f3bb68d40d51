"""The exact theory-of-mind reference (tests/tom_exact.py) checked by hand, and the readers
against it: the tracked reader equals it where it claims exactness, and is closer than the
like-me reader on average where it does not."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import tom_exact as te

from social_affect.spec import AgentSpec
from social_affect.worlds import ring_world

RELAXED, ANGRY, HAPPY, ALERT = 7, 3, 0, 2


def _two_node_case(label: int) -> te.Case:
    """Two nodes (states 0, 1, absent), p = 0.9, ε = 0.2, uniform D; i misses at 0 then at 1;
    j stays at 0 and its t = 0 label (felt at 0) is read at t = 1."""
    agent = AgentSpec(detection=0.9, preference=1.0, horizon=1, tom=True, tom_noise=0.2)
    return te.Case(
        world=ring_world(2),
        agent=agent,
        start=0,
        num_others=1,
        radius=None,
        own_nodes=(0, 1),
        own_outcomes=(te.MISSED, te.MISSED),
        sightings=((), (te.Sighting(sender=0, node=0, label=label, felt_node=0),)),
    )


def test_readout_by_hand_on_two_nodes():
    # b = (1/3, 1/3, 1/3) at node 0: P(seen) = (0.9 + 0.1) / 3 = 1/3; ln P(o | C) =
    # (-0.3133, -1.3133), EU = -0.98. Seen: V = 0.667, b' = (0.9, 0.1, 0), H = 0.325,
    # A = -0.408, 328.5 degrees: relaxed. Missed: V = -0.333, b' = (0.05, 0.45, 0.5),
    # H = 0.856, A = 0.558, 120.9 degrees: angry.
    case = _two_node_case(RELAXED)
    seen, after_seen = te.readout(case.agent, case.prior, 0, te.SEEN)
    missed, after_missed = te.readout(case.agent, case.prior, 0, te.MISSED)
    assert (seen, missed) == (RELAXED, ANGRY)
    np.testing.assert_allclose(after_seen, [0.9, 0.1, 0.0])
    np.testing.assert_allclose(after_missed, [0.05, 0.45, 0.5])


def test_exact_posterior_by_hand_on_two_nodes():
    # E(x) = P(seen | x, 0) 0.825 + P(missed | x, 0) 0.025 with 0.825 = 0.8 + 0.2 / 8:
    # (0.9 0.825 + 0.1 0.025, 0.1 0.825 + 0.9 0.025, 0.025) = (0.745, 0.105, 0.025).
    # Own misses at 0 then 1: (0.1 0.9, 0.9 0.1, 1) = (0.09, 0.09, 1).
    expected = np.array([0.09 * 0.745, 0.09 * 0.105, 0.025])
    case = _two_node_case(RELAXED)
    for exact in (te.exact_posterior_plain, te.exact_posterior):
        np.testing.assert_allclose(exact(case), expected / expected.sum(), rtol=1e-12)


def test_like_me_reader_by_hand_on_two_nodes():
    # At t = 1 the like-me reader's stand-in is its own belief after missing at 0,
    # (0.05, 0.45, 0.5): it predicts "happy" after a sighting (V = 0.91, A = 0.26) and
    # "alert" after a miss (V = -0.09, A = 0.31), never "relaxed", so the label is ε / K
    # under every x and the posterior is the own misses' alone: (0.09, 0.09, 1) / 1.18.
    case = _two_node_case(RELAXED)
    np.testing.assert_allclose(te.like_me_reader(case), np.array([0.09, 0.09, 1.0]) / 1.18)
    # an "angry" label is what the like-me reader expects of neither... but the exact one
    # reads it as a miss at 0: x = 0 falls below x = 1 relative to the own-only posterior
    exact = te.exact_posterior(_two_node_case(ANGRY))
    assert exact[0] < 0.09 / 1.18 and exact[2] > 1.0 / 1.18


def _random_cases(seed: int, count: int, **options) -> list[te.Generated]:
    rng = np.random.default_rng(seed)
    return [te.random_case(rng, **options) for _ in range(count)]


def test_labels_carry_no_evidence_at_epsilon_one():
    for generated in _random_cases(1, 15, radius=1, max_steps=6):
        case = generated.case
        case = replace(case, agent=replace(case.agent, tom_noise=1.0))
        own = case.prior.copy()
        p = case.agent.detection
        for node, outcome in zip(case.own_nodes, case.own_outcomes, strict=True):
            seen = np.where(np.arange(own.size) == node, p, 1.0 - p)
            seen[-1] = 0.0
            own *= seen if outcome == te.SEEN else 1.0 - seen
        np.testing.assert_allclose(te.exact_posterior(case), own / own.sum(), rtol=1e-10)


@pytest.mark.parametrize("finder_leaves", [None, 0.05])
@pytest.mark.parametrize("radius", [None, 1, 0])
def test_forward_sum_equals_the_plain_enumeration(radius, finder_leaves):
    cases = _random_cases(
        2, 12, radius=radius, max_steps=5, max_nodes=5, finder_leaves=finder_leaves
    )
    for generated in cases:
        plain = te.exact_posterior_plain(generated.case)
        np.testing.assert_allclose(te.exact_posterior(generated.case), plain, atol=1e-12)


def test_move_probability_of_a_finder_who_stays():
    # a ring of 4: node 1 has moves {0, 1, 2}; under x = 1 a sender there stays with
    # 1 - η + η / 3 and leaves to each neighbour with η / 3; under any other x, 1 / 3 each
    case = replace(_two_node_case(RELAXED), world=ring_world(4), finder_leaves=0.1)
    stay, leave = te.move_probability(case, 1, 1), te.move_probability(case, 1, 2)
    np.testing.assert_allclose(stay, [1 / 3, 0.9 + 0.1 / 3, 1 / 3, 1 / 3, 1 / 3])
    np.testing.assert_allclose(leave, [1 / 3, 0.1 / 3, 1 / 3, 1 / 3, 1 / 3])
    assert te.move_probability(replace(case, finder_leaves=None), 1, 1) == 1 / 3


def test_exact_posterior_reads_the_finders_moves_calibrated():
    # With finders who stay, a sender's last node is evidence for "the object is there". For
    # the true posterior, q(y) of any y chosen from what the reader saw (here sender 0's last
    # node) has mean P(x = y): q(y) - 1(truth = y) averages 0. Summing the moves under the
    # uniform model instead (the same cases, finder_leaves dropped) misses that evidence.
    gaps, blind = [], []
    for generated in _random_cases(7, 300, max_steps=5, max_nodes=4, finder_leaves=0.05):
        last = int(generated.paths[0, -1])
        hit = generated.truth == last
        gaps.append(te.exact_posterior(generated.case)[last] - hit)
        blind.append(te.exact_posterior(replace(generated.case, finder_leaves=None))[last] - hit)
    gaps, blind = np.array(gaps), np.array(blind)
    assert abs(gaps.mean()) < 4 * gaps.std() / np.sqrt(gaps.size)
    assert blind.mean() < gaps.mean() - 4 * blind.std() / np.sqrt(blind.size)


def test_exact_posterior_is_calibrated():
    # For the true posterior, E[q(absent)] over draws equals P(absent): the mean of
    # q(absent) - 1(truth = absent) is 0 within sampling error. A reference that misread
    # the labels' timing or likelihood would drift from it.
    gaps = []
    for generated in _random_cases(3, 400, radius=1, max_steps=5, max_nodes=4):
        q = te.exact_posterior(generated.case)
        gaps.append(q[-1] - (generated.truth == q.size - 1))
    gaps = np.array(gaps)
    assert abs(gaps.mean()) < 4 * gaps.std() / np.sqrt(gaps.size)


def test_kl_divergence():
    p = np.array([0.5, 0.5, 0.0])
    assert te.kl_divergence(p, p) == 0.0
    assert te.kl_divergence(p, np.array([0.25, 0.25, 0.5])) == pytest.approx(np.log(2.0))


def test_tracked_reader_is_exact_where_it_claims_to_be():
    # social_affect.tracked claims exactness at detection 1 when j is seen at every step and
    # the finder's action model is off (η = 1: the labels alone, as these senders move)
    worst = 0.0
    for generated in _random_cases(4, 40, radius=None, detection=1.0):
        exact = te.exact_posterior(generated.case)
        tracked = te.tracked_reader(generated.case, finder_leaves=1.0)
        worst = max(worst, float(np.abs(tracked - exact).max()))
    assert worst < 1e-9


def test_the_finders_action_model_is_outside_the_exactness_claim():
    # with the population's η the same cases are not all exact: the claim is restricted to
    # η = 1 because η models senders who stay on what they found, which these do not
    gaps = [
        float(np.abs(te.tracked_reader(g.case) - te.exact_posterior(g.case)).max())
        for g in _random_cases(4, 12, radius=None, detection=1.0)
    ]
    assert max(gaps) > 1e-3


def test_paths_reader_is_exact_with_finders_who_stay():
    # tracked_paths' move model is the finder's of tests/tom_exact.py at the same η: with
    # every step seen at detection 1 it is exact there, as at η = 1 with uniform movers
    worst = 0.0
    for generated in _random_cases(8, 25, radius=None, detection=1.0, finder_leaves=0.05):
        exact = te.exact_posterior(generated.case)
        worst = max(worst, float(np.abs(te.paths_reader(generated.case) - exact).max()))
    assert worst < 1e-9


def test_tracked_reader_is_closer_to_exact_than_like_me_with_finders_who_stay():
    # the population's reader (η = FINDER_LEAVES) against senders who stay on the object, as
    # the population's searchers do, with gaps (radius 1) and the project's world outcomes
    options = {"radius": 1, "detection": (0.8, 0.99), "world_detection": 1.0}
    kl = {name: [] for name in ("like_me", "tracked")}
    for generated in _random_cases(9, 40, finder_leaves=0.05, max_steps=6, **options):
        exact = te.exact_posterior(generated.case)
        for name in kl:
            kl[name].append(te.kl_divergence(exact, te.READERS[name](generated.case)))
    assert np.mean(kl["tracked"]) < np.mean(kl["like_me"])


def test_tracked_reader_with_paths_is_closer_to_exact_than_like_me_with_gaps():
    # the project's world (visible iff on the object), the agents' detection in [0.8, 0.99];
    # the tracked reader with the senders' unseen paths marginalised (tracked_paths)
    cases = _random_cases(5, 40, radius=1, detection=(0.8, 0.99), world_detection=1.0)
    kl = {name: [] for name in ("like_me", "tracked_paths")}
    for generated in cases:
        exact = te.exact_posterior(generated.case)
        for name in kl:
            kl[name].append(te.kl_divergence(exact, te.READERS[name](generated.case)))
    assert np.mean(kl["tracked_paths"]) < np.mean(kl["like_me"])


def test_echo_preset_loads_with_both_readers():
    from experiments.experiment import load_experiment

    experiment = load_experiment("echo")
    assert experiment.condition_names == ("no_tom", "like_me", "tracked")
    readers = {name: experiment.resolve(name).agents for name in experiment.condition_names}
    assert readers["like_me"].tom_model == "like_me" and readers["like_me"].tom
    assert readers["tracked"].tom_model == "tracked" and readers["tracked"].tom
    assert not readers["no_tom"].tom
    absent = experiment.resolve("tracked", {"world.object": "absent"})
    assert absent.env_config.object_nodes == "absent"
