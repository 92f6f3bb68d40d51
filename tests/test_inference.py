"""Tests for social_affect.inference: exact posteriors, free energy, mean-field fixed point."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from social_affect.inference import (
    LOG_FLOOR,
    exact_posterior,
    fixed_point_posterior,
    free_energy,
    joint_distribution,
    joint_likelihood,
    marginals,
    predict,
    safe_log,
)
from social_affect.model import GenerativeModel
from social_affect.scenarios import get_scenario, scenario_model
from social_affect.worlds import paper_world

SEEDS = st.integers(0, 2**32 - 1)


def _normalised(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Strictly positive, Dirichlet-like columns (normalised over axis 0)."""
    x = rng.gamma(0.7, size=shape) + 1e-3
    return x / x.sum(axis=0, keepdims=True)


def random_model(
    seed: int, num_factors: int, num_modalities: int = 2, separable: bool = False
) -> tuple[GenerativeModel, tuple[np.ndarray, ...], tuple[int, ...]]:
    """A random model with 2-4 states per factor, a random prior and a random observation.

    ``separable``: modality m depends on factor m only (needs num_modalities == num_factors),
    so the exact posterior factorises.
    """
    rng = np.random.default_rng(seed)
    sizes = tuple(int(s) for s in rng.integers(2, 5, size=num_factors))
    deps = []
    for m in range(num_modalities):
        if separable:
            deps.append((m,))
        else:
            chosen = rng.random(num_factors) < 0.7
            chosen[rng.integers(num_factors)] = True
            deps.append(tuple(int(f) for f in np.flatnonzero(chosen)))
    num_obs = [int(o) for o in rng.integers(2, 4, size=num_modalities)]
    A = [
        _normalised(rng, (o, *[sizes[f] for f in dep]))
        for o, dep in zip(num_obs, deps, strict=True)
    ]
    B = [_normalised(rng, (s, s, 2)) for s in sizes]
    C = [rng.normal(size=o) for o in num_obs]
    D = [np.full(s, 1.0 / s) for s in sizes]
    model = GenerativeModel(A=A, B=B, C=C, D=D, A_dependencies=deps)
    prior = tuple(np.maximum(rng.dirichlet(np.ones(s)), 1e-6) for s in sizes)
    prior = tuple(p / p.sum() for p in prior)
    obs = tuple(int(rng.integers(o)) for o in num_obs)
    return model, prior, obs


def _brute_force_posterior(model, prior, obs):
    """Bayes' rule by enumerating every joint state; returns (posterior, ln P(o))."""
    shape = model.num_states
    unnormalised = np.zeros(shape)
    for state in itertools.product(*(range(s) for s in shape)):
        p = 1.0
        for f, s in enumerate(state):
            p *= prior[f][s]
        for m, (a, dep) in enumerate(zip(model.A, model.A_dependencies, strict=True)):
            p *= a[(obs[m], *[state[f] for f in dep])]
        unnormalised[state] = p
    evidence = unnormalised.sum()
    return unnormalised / evidence, math.log(evidence)


def _brute_force_free_energy(model, qs, prior, obs):
    """F = sum_s q(s) [ln q(s) - ln p(s) - ln P(o | s)] over the joint, by enumeration."""
    total = 0.0
    for state in itertools.product(*(range(s) for s in model.num_states)):
        q = math.prod(qs[f][s] for f, s in enumerate(state))
        if q == 0.0:
            continue
        p = math.prod(prior[f][s] for f, s in enumerate(state))
        lik = math.prod(
            a[(obs[m], *[state[f] for f in dep])]
            for m, (a, dep) in enumerate(zip(model.A, model.A_dependencies, strict=True))
        )
        total += q * (math.log(q) - math.log(p) - math.log(lik))
    return total


@pytest.fixture(scope="module")
def paper_s3_model() -> GenerativeModel:
    return scenario_model(get_scenario("paper_s3"), paper_world())


# --- helpers ------------------------------------------------------------------------------------


def test_safe_log():
    assert_allclose(safe_log(np.array([1.0, math.e, 0.5])), [0.0, 1.0, math.log(0.5)])
    result = safe_log(np.array([0.0]))
    assert np.isfinite(result).all()
    assert result[0] == LOG_FLOOR
    assert LOG_FLOOR == pytest.approx(math.log(np.finfo(float).tiny))  # about -708.4
    assert 0.0 * safe_log(0.0) == 0.0  # 0 log 0 stays 0, no NaN


def test_joint_distribution_is_the_outer_product():
    q0, q1, q2 = np.array([0.2, 0.8]), np.array([0.1, 0.3, 0.6]), np.array([0.5, 0.5])
    joint = joint_distribution((q0, q1, q2))
    assert joint.shape == (2, 3, 2)
    for i, j, k in itertools.product(range(2), range(3), range(2)):
        assert joint[i, j, k] == pytest.approx(q0[i] * q1[j] * q2[k], abs=1e-15)
    for got, want in zip(marginals(joint), (q0, q1, q2), strict=True):
        assert_allclose(got, want, atol=1e-15)


def test_marginals_of_a_correlated_joint():
    joint = np.array([[0.5, 0.0], [0.1, 0.4]])
    m0, m1 = marginals(joint)
    assert_allclose(m0, [0.5, 0.5], atol=1e-15)
    assert_allclose(m1, [0.6, 0.4], atol=1e-15)


@settings(max_examples=30, deadline=None)
@given(SEEDS, st.integers(1, 3))
def test_joint_likelihood_matches_enumeration(seed, num_factors):
    model, _, obs = random_model(seed, num_factors)
    likelihood = joint_likelihood(model, obs)
    assert likelihood.shape == model.num_states
    for state in itertools.product(*(range(s) for s in model.num_states)):
        expected = math.prod(
            a[(obs[m], *[state[f] for f in dep])]
            for m, (a, dep) in enumerate(zip(model.A, model.A_dependencies, strict=True))
        )
        assert likelihood[state] == pytest.approx(expected, rel=1e-12)


# --- the exact posterior ------------------------------------------------------------------------


def test_exact_posterior_by_hand():
    # one factor with two states, one binary modality: prior [0.25, 0.75],
    # P(o = 0 | s) = [0.9, 0.2]  ->  P(o = 0) = 0.225 + 0.15 = 0.375,
    # posterior [0.225, 0.15] / 0.375 = [0.6, 0.4]
    model = GenerativeModel(
        A=[np.array([[0.9, 0.2], [0.1, 0.8]])],
        B=[np.eye(2)[:, :, None]],
        C=[np.zeros(2)],
        D=[np.array([0.25, 0.75])],
    )
    posterior, log_evidence = exact_posterior(model, model.D, (0,))
    assert_allclose(posterior, [0.6, 0.4], atol=1e-15)
    assert log_evidence == pytest.approx(math.log(0.375), abs=1e-15)


@settings(max_examples=50, deadline=None)
@given(SEEDS, st.integers(1, 3))
def test_exact_posterior_matches_brute_force_bayes(seed, num_factors):
    model, prior, obs = random_model(seed, num_factors)
    posterior, log_evidence = exact_posterior(model, prior, obs)
    expected, expected_log_evidence = _brute_force_posterior(model, prior, obs)
    assert posterior.shape == model.num_states
    assert np.isfinite(posterior).all()
    assert posterior.sum() == pytest.approx(1.0, abs=1e-12)
    assert_allclose(posterior, expected, rtol=1e-10, atol=1e-15)
    assert log_evidence == pytest.approx(expected_log_evidence, abs=1e-10)


def test_exact_posterior_rejects_an_impossible_observation(paper_s3_model):
    # standing at node 0 while the location sensor reports node 4 has probability 0 (A1 = I)
    with pytest.raises(ValueError, match=r"observation \(4, 1\) has zero probability"):
        exact_posterior(paper_s3_model, paper_s3_model.D, (4, 1))


@pytest.mark.parametrize(
    ("obs", "message"),
    [
        ((0,), r"expected 2 outcomes \(one per modality\), got 1"),
        ((0, 1, 0), r"expected 2 outcomes"),
        ((0, 2), r"outcome of modality 1 must be an integer in 0\.\.1, got 2"),
        ((-1, 0), r"outcome of modality 0 must be an integer in 0\.\.12, got -1"),
        ((13, 0), r"outcome of modality 0 must be an integer in 0\.\.12, got 13"),
    ],
)
def test_observations_are_validated(paper_s3_model, obs, message):
    with pytest.raises(ValueError, match=message):
        exact_posterior(paper_s3_model, paper_s3_model.D, obs)


@pytest.mark.parametrize(
    ("prior", "message"),
    [
        ((np.eye(13)[0],), r"prior needs one marginal per factor \(2\), got 1"),
        ((np.eye(13)[0], np.full(13, 1 / 13)), r"prior\[1\] must have shape \(14,\), got \(13,\)"),
    ],
)
def test_priors_are_validated(paper_s3_model, prior, message):
    with pytest.raises(ValueError, match=message):
        exact_posterior(paper_s3_model, prior, (0, 1))


def _uniform_with(entries):
    q = np.full(14, 1 / 14)
    for index, value in entries.items():
        q[index] = value
    return q


@pytest.mark.parametrize(
    ("object_prior", "message"),
    [
        (np.full(14, 2 / 14), r"factor 1 \('object'\) sums to 2; it must sum to 1"),
        (np.full(14, 1 / 14) + 1e-9, r"factor 1 \('object'\) sums to 1\.000000014"),
        (_uniform_with({0: -0.5, 1: 1 / 14 + 0.5}), r"factor 1 \('object'\) has negative entries"),
        (_uniform_with({3: np.nan}), r"factor 1 \('object'\) contains NaN or inf"),
        (_uniform_with({3: np.inf}), r"factor 1 \('object'\) contains NaN or inf"),
        (np.zeros(14), r"factor 1 \('object'\) sums to 0"),
    ],
)
def test_bad_priors_are_refused_naming_the_factor(paper_s3_model, object_prior, message):
    prior = (np.eye(13)[0], object_prior)
    for call in (
        lambda: exact_posterior(paper_s3_model, prior, (0, 1)),
        lambda: fixed_point_posterior(paper_s3_model, prior, (0, 1)),
        lambda: free_energy(paper_s3_model, paper_s3_model.D, prior, (0, 1)),
    ):
        with pytest.raises(ValueError, match=message) as error:
            call()
        assert "observation" not in str(error.value)  # the prior is to blame, not the outcome


def test_a_prior_within_the_tolerance_is_accepted(paper_s3_model):
    nearly = np.full(14, 1 / 14) * (1 + 5e-10)
    posterior, _ = exact_posterior(paper_s3_model, (np.eye(13)[0], nearly), (0, 1))
    assert np.isfinite(posterior).all()
    with pytest.raises(ValueError, match=r"factor 0 \('location'\) sums to 0\.5"):
        exact_posterior(paper_s3_model, (np.eye(13)[0] / 2, nearly), (0, 1))


# --- free energy --------------------------------------------------------------------------------


@settings(max_examples=50, deadline=None)
@given(SEEDS, st.integers(1, 3), SEEDS)
def test_free_energy_matches_enumeration_and_bounds_surprise(seed, num_factors, q_seed):
    model, prior, obs = random_model(seed, num_factors)
    rng = np.random.default_rng(q_seed)
    qs = tuple(rng.dirichlet(np.ones(s)) for s in model.num_states)
    qs = tuple(np.maximum(q, 1e-12) / np.maximum(q, 1e-12).sum() for q in qs)
    f = free_energy(model, qs, prior, obs)
    assert np.isfinite(f)
    assert f == pytest.approx(_brute_force_free_energy(model, qs, prior, obs), abs=1e-9)
    # F = KL[q || P(s | o)] - ln P(o) >= -ln P(o)
    _, log_evidence = exact_posterior(model, prior, obs)
    assert f >= -log_evidence - 1e-12


def test_free_energy_at_the_exact_posterior_of_one_factor_is_surprise():
    # the by-hand model above: posterior [0.6, 0.4], P(o) = 0.375
    model = GenerativeModel(
        A=[np.array([[0.9, 0.2], [0.1, 0.8]])],
        B=[np.eye(2)[:, :, None]],
        C=[np.zeros(2)],
        D=[np.array([0.25, 0.75])],
    )
    f = free_energy(model, (np.array([0.6, 0.4]),), model.D, (0,))
    assert f == pytest.approx(-math.log(0.375), abs=1e-14)
    # any other belief costs more
    assert free_energy(model, (np.array([0.5, 0.5]),), model.D, (0,)) > f + 1e-3


def test_free_energy_handles_zeros_in_the_belief(paper_s3_model):
    # a one-hot location belief (0 log 0 = 0) gives a finite F
    m = paper_s3_model
    posterior, log_evidence = exact_posterior(m, m.D, (0, 1))
    f = free_energy(m, marginals(posterior), m.D, (0, 1))
    assert np.isfinite(f)
    assert f == pytest.approx(-log_evidence, abs=1e-10)


# --- mean-field fixed point ---------------------------------------------------------------------


@settings(max_examples=50, deadline=None)
@given(SEEDS, st.integers(2, 3))
def test_fixed_point_never_increases_free_energy(seed, num_factors):
    model, prior, obs = random_model(seed, num_factors)
    qs, history = fixed_point_posterior(model, prior, obs, num_iter=16)
    assert 2 <= len(history) <= 17
    assert np.all(np.isfinite(history))
    assert np.all(np.diff(history) <= 1e-12), history
    assert history[0] == pytest.approx(free_energy(model, prior, prior, obs), abs=1e-12)
    assert history[-1] == pytest.approx(free_energy(model, qs, prior, obs), abs=1e-12)
    _, log_evidence = exact_posterior(model, prior, obs)
    assert history[-1] >= -log_evidence - 1e-10  # a mean-field F still bounds surprise
    for q, size in zip(qs, model.num_states, strict=True):
        assert q.shape == (size,)
        assert np.all(q >= 0)
        assert q.sum() == pytest.approx(1.0, abs=1e-12)


@settings(max_examples=50, deadline=None)
@given(SEEDS)
def test_fixed_point_of_one_factor_is_exact_after_one_sweep(seed):
    model, prior, obs = random_model(seed, num_factors=1)
    qs, history = fixed_point_posterior(model, prior, obs, num_iter=1)
    posterior, log_evidence = exact_posterior(model, prior, obs)
    assert len(history) == 2
    assert_allclose(qs[0], posterior, atol=1e-12)
    assert history[-1] == pytest.approx(-log_evidence, abs=1e-10)


@settings(max_examples=50, deadline=None)
@given(SEEDS, st.integers(2, 3))
def test_fixed_point_is_exact_when_the_posterior_factorises(seed, num_factors):
    # modality m sees factor m only: P(s | o) = prod_f P(s_f | o_f)
    model, prior, obs = random_model(seed, num_factors, num_factors, separable=True)
    qs, history = fixed_point_posterior(model, prior, obs)
    posterior, log_evidence = exact_posterior(model, prior, obs)
    for q, exact in zip(qs, marginals(posterior), strict=True):
        assert_allclose(q, exact, atol=1e-10)
    assert_allclose(joint_distribution(qs), posterior, atol=1e-10)
    assert history[-1] == pytest.approx(-log_evidence, abs=1e-9)


@pytest.mark.parametrize(("location", "visibility"), [(0, 1), (0, 0), (6, 1), (5, 0)])
def test_fixed_point_equals_the_exact_posterior_in_the_paper_model(
    paper_s3_model, location, visibility
):
    # the location is observed exactly, so the joint posterior factorises
    m = paper_s3_model
    prior = (np.eye(13)[location], m.D[1])
    obs = (location, visibility)
    qs, history = fixed_point_posterior(m, prior, obs)
    posterior, log_evidence = exact_posterior(m, prior, obs)
    assert_array_equal(qs[0], np.eye(13)[location])
    assert_allclose(qs[1], marginals(posterior)[1], atol=1e-12)
    assert history[-1] == pytest.approx(-log_evidence, abs=1e-10)


def test_fixed_point_stops_early_once_converged():
    model, prior, obs = random_model(7, num_factors=1)
    _, history = fixed_point_posterior(model, prior, obs, num_iter=50)
    # sweep 1 is exact; sweep 2 changes F by less than the tolerance and stops the loop
    assert len(history) == 3


def test_fixed_point_does_not_mutate_the_prior():
    model, prior, obs = random_model(3, num_factors=2)
    saved = [p.copy() for p in prior]
    fixed_point_posterior(model, prior, obs)
    for p, s in zip(prior, saved, strict=True):
        assert_array_equal(p, s)


@pytest.mark.parametrize("num_iter", [0, -1])
def test_fixed_point_needs_at_least_one_sweep(num_iter):
    model, prior, obs = random_model(0, num_factors=2)
    with pytest.raises(ValueError, match=r"num_iter must be >= 1"):
        fixed_point_posterior(model, prior, obs, num_iter=num_iter)


# --- prediction ---------------------------------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(SEEDS, st.integers(1, 3), st.integers(0, 1))
def test_predict_pushes_each_factor_through_b(seed, num_factors, u):
    model, prior, _ = random_model(seed, num_factors)
    actions = [u] * num_factors
    out = predict(model, prior, actions)
    for f, (q_next, b, q) in enumerate(zip(out, model.B, prior, strict=True)):
        s = model.num_states[f]
        expected = [sum(b[j, i, u] * q[i] for i in range(s)) for j in range(s)]
        assert_allclose(q_next, expected, atol=1e-14)
        assert q_next.sum() == pytest.approx(1.0, abs=1e-12)


def test_predict_moves_the_paper_agent_along_an_edge(paper_s3_model):
    m = paper_s3_model
    q_location, q_object = predict(m, (np.eye(13)[0], m.D[1]), (3, 0))  # 0 -> 3 is an edge
    assert_array_equal(q_location, np.eye(13)[3])
    assert_array_equal(q_object, m.D[1])  # B2 = I
    q_location, _ = predict(m, (np.eye(13)[0], m.D[1]), (5, 0))  # 0 - 5 is not an edge
    assert_array_equal(q_location, np.eye(13)[0])


@pytest.mark.parametrize(
    ("actions", "message"),
    [
        ((0,), r"expected one action per factor \(2\), got 1"),
        ((13, 0), r"action for factor 0 must be an integer in 0\.\.12, got 13"),
        ((0, 1), r"action for factor 1 must be an integer in 0\.\.0, got 1"),
        ((-1, 0), r"action for factor 0 must be an integer in 0\.\.12, got -1"),
    ],
)
def test_predict_validates_actions(paper_s3_model, actions, message):
    m = paper_s3_model
    with pytest.raises(ValueError, match=message):
        predict(m, m.D, actions)


def test_joint_likelihood_is_shared_read_only_and_joint_distribution_has_one_product():
    rng = np.random.default_rng(2)
    model, _, obs = random_model(2, 2)
    first, again = joint_likelihood(model, obs), joint_likelihood(model, obs)
    assert first is again and not first.flags.writeable
    expected = np.ones(model.num_states)
    for a_full, o in zip(model.A_full, obs, strict=True):
        expected = expected * a_full[o]
    np.testing.assert_array_equal(first, expected)
    qs = [rng.dirichlet(np.ones(s)) for s in (3, 4)]
    looped = np.multiply.outer(np.multiply.outer(np.ones(()), qs[0]), qs[1])
    np.testing.assert_array_equal(joint_distribution(qs), looped)
