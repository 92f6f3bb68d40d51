"""Dirichlet learning of the object prior across episodes, and its valence-modulated rate."""

from __future__ import annotations

import numpy as np
import pytest

from social_affect.learning import counts_prior, episode_rate, update_counts

COUNTS = np.array([0.2, 0.0, 0.5, 0.3])
Q_FINAL = np.array([0.1, 0.0, 0.7, 0.2])


def test_one_update_against_the_hand_computed_case():
    # a <- a + 2 q = [0.2 + 0.2, 0, 0.5 + 1.4, 0.3 + 0.4]; D = a / 3
    counts = update_counts(COUNTS, Q_FINAL, 2.0)
    np.testing.assert_allclose(counts, [0.4, 0.0, 1.9, 0.7], rtol=0, atol=1e-15)
    np.testing.assert_allclose(counts_prior(counts), [0.4 / 3, 0.0, 1.9 / 3, 0.7 / 3], atol=1e-15)
    # with forgetting: 0.5 a + 2 q
    forgot = update_counts(COUNTS, Q_FINAL, 2.0, forget=0.5)
    np.testing.assert_allclose(forgot, [0.3, 0.0, 1.65, 0.55], rtol=0, atol=1e-15)


def test_one_update_equals_pymdp_learn_d():
    pymdp = pytest.importorskip("pymdp")  # pymdp 0.0.7.1, where it is installed
    from pymdp import learning, utils

    assert pymdp.__name__ == "pymdp"
    pD = utils.obj_array(1)
    pD[0] = COUNTS.copy()
    qs = utils.obj_array(1)
    qs[0] = Q_FINAL.copy()
    qD = learning.update_state_prior_dirichlet(pD, qs, lr=2.0)
    np.testing.assert_allclose(update_counts(COUNTS, Q_FINAL, 2.0), qD[0], rtol=0, atol=1e-15)
    D = utils.norm_dist_obj_arr(qD)[0]
    np.testing.assert_allclose(counts_prior(update_counts(COUNTS, Q_FINAL, 2.0)), D, atol=1e-15)


def test_valence_raises_the_rate_when_negative_and_lowers_it_when_positive():
    assert episode_rate(1.5, "fixed", -3.0) == 1.5
    assert episode_rate(1.5, "valence", 0.0) == 1.5
    low, high = episode_rate(1.0, "valence", 2.0), episode_rate(1.0, "valence", -2.0)
    assert 0.0 < low < 1.0 < high < 2.0
    assert low == pytest.approx(1.0 - np.tanh(2.0)) and high == pytest.approx(1.0 + np.tanh(2.0))
    assert episode_rate(0.0, "valence", -5.0) == 0.0


@pytest.mark.parametrize(
    ("counts", "q", "rate", "forget", "message"),
    [
        (COUNTS, Q_FINAL[:3], 1.0, 0.0, "must be vectors of one shape"),
        (COUNTS, Q_FINAL, -1.0, 0.0, "rate must be >= 0"),
        (COUNTS, Q_FINAL, 1.0, 1.0, r"forget in \[0, 1\)"),
    ],
)
def test_bad_update_inputs_are_refused(counts, q, rate, forget, message):
    with pytest.raises(ValueError, match=message):
        update_counts(counts, q, rate, forget)


def test_an_unknown_learning_is_refused():
    with pytest.raises(ValueError, match="learning must be one of"):
        episode_rate(1.0, "dirichlet", 0.0)


def _population():
    """Five agents in two groups (S = 14 with an absent state, S = 13 without), with every
    combination of learning mode, rate and forgetting."""
    from social_affect.population import build_population
    from social_affect.spec import AgentSpec, Prior
    from social_affect.worlds import paper_world

    settings = [
        ("fixed", 1.0, 0.0, True),
        ("valence", 0.7, 0.1, True),
        ("valence", 2.5, 0.0, False),
        ("fixed", 0.0, 0.3, False),
        ("valence", 1.3, 0.5, True),
    ]
    specs = [
        AgentSpec(
            learning=mode,
            learning_rate=rate,
            learning_forget=forget,
            prior=Prior(kind="uniform", absent_state=absent),
        )
        for mode, rate, forget, absent in settings
    ]
    return build_population(paper_world(), specs)


def test_the_batched_update_equals_the_per_agent_reference():
    from social_affect.population.learning import (
        agent_row,
        counts_priors,
        initial_counts,
        update_population_counts,
    )

    pop = _population()
    assert len(pop.groups) == 2  # the two S share no array
    rng = np.random.default_rng(7)
    counts = initial_counts(pop)
    reference = [agent_row(pop, counts, i).copy() for i in range(pop.num_agents)]
    for _ in range(6):  # chained episodes
        q_final = tuple(
            rng.dirichlet(np.ones(g.num_states), size=g.agents.size) for g in pop.groups
        )
        valence = rng.normal(0.0, 2.0, size=pop.num_agents)
        counts = update_population_counts(pop, counts, q_final, valence)
        priors = counts_priors(counts)
        for i, spec in enumerate(pop.agents):
            rate = episode_rate(spec.learning_rate, spec.learning, valence[i])
            q = agent_row(pop, q_final, i)
            reference[i] = update_counts(reference[i], q, rate, spec.learning_forget)
            np.testing.assert_allclose(agent_row(pop, counts, i), reference[i], rtol=0, atol=1e-12)
            np.testing.assert_allclose(
                agent_row(pop, priors, i), counts_prior(reference[i]), rtol=0, atol=1e-12
            )
    # the valence learner's rate moved and the forgetting one's total shrank towards eta/omega
    assert not np.allclose(agent_row(pop, counts, 1), agent_row(pop, counts, 0))
    assert agent_row(pop, counts, 3).sum() == pytest.approx(0.7**6)


def test_bad_batched_inputs_are_refused():
    from social_affect.population.learning import initial_counts, update_population_counts

    pop = _population()
    counts = initial_counts(pop)
    with pytest.raises(ValueError, match=r"valence must have shape \(5,\)"):
        update_population_counts(pop, counts, counts, np.zeros(4))
    with pytest.raises(ValueError, match="one array per group"):
        update_population_counts(pop, counts[:1], counts, np.zeros(5))
    with pytest.raises(ValueError, match=r"group 1: counts .* must be \(2, 13\)"):
        update_population_counts(pop, counts, (counts[0], counts[0]), np.zeros(5))
