"""One agent step: infer → read affect → plan → act, with explicit beliefs and randomness."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from social_affect.agent import agent_step, next_prior, read_affect
from social_affect.emotion import LABELS
from social_affect.inference import exact_posterior, marginals
from social_affect.scenarios import PAPER_SCENARIOS, SearchScenario, scenario_model
from social_affect.spec import AgentSpec, Prior
from social_affect.worlds import move_targets, paper_world, random_world

NOT_VISIBLE = 1


@pytest.fixture(scope="module")
def s3_model():
    return scenario_model(PAPER_SCENARIOS["paper_s3"], paper_world())


def test_step_returns_normalised_beliefs_and_a_valid_action(s3_model):
    step = agent_step(s3_model, AgentSpec(), s3_model.D, (0, NOT_VISIBLE), np.random.default_rng(0))
    for q in step.qs:
        assert q.sum() == pytest.approx(1.0, abs=1e-12)
        assert (q >= 0).all()
    assert step.qs[0][0] == pytest.approx(1.0)  # location is observed exactly
    assert step.marginal.shape == (13,)
    assert step.marginal.sum() == pytest.approx(1.0, abs=1e-12)
    assert 0 <= step.action < 13


def test_step_does_not_touch_its_inputs(s3_model):
    prior = tuple(q.copy() for q in s3_model.D)
    agent_step(s3_model, AgentSpec(), prior, (0, NOT_VISIBLE), np.random.default_rng(0))
    for before, after in zip(s3_model.D, prior, strict=True):
        np.testing.assert_array_equal(before, after)


def test_same_generator_state_gives_the_same_step(s3_model):
    a = agent_step(s3_model, AgentSpec(), s3_model.D, (0, 1), np.random.default_rng(9))
    b = agent_step(s3_model, AgentSpec(), s3_model.D, (0, 1), np.random.default_rng(9))
    assert a.action == b.action
    assert a.readout == b.readout


def test_deterministic_selection_takes_the_most_probable_move(s3_model):
    # With the object remembered at node 6, the best first move from node 0 is towards hub 3.
    step = agent_step(
        s3_model,
        AgentSpec(selection="deterministic"),
        s3_model.D,
        (0, NOT_VISIBLE),
        np.random.default_rng(0),
    )
    assert step.action == int(np.argmax(step.marginal)) == 3


def test_enumerating_and_recursive_planners_agree_inside_a_step(s3_model):
    fast = agent_step(
        s3_model,
        AgentSpec(horizon=2),
        s3_model.D,
        (0, NOT_VISIBLE),
        np.random.default_rng(1),
        planner="recursion",
    )
    slow = agent_step(
        s3_model,
        AgentSpec(horizon=2),
        s3_model.D,
        (0, NOT_VISIBLE),
        np.random.default_rng(1),
        planner="enumerate",
    )
    np.testing.assert_allclose(fast.marginal, slow.marginal, atol=1e-9)
    assert fast.action == slow.action


def test_readout_uses_prior_for_expectation_and_posterior_for_arousal(s3_model):
    # Agent at node 6 (where it remembers the object) and does not see it: a bad surprise.
    prior = (np.eye(13)[6], s3_model.D[1])
    joint, _ = exact_posterior(s3_model, prior, (6, NOT_VISIBLE))
    qs = marginals(joint)
    r = read_affect(s3_model, prior, qs, (6, NOT_VISIBLE))
    q6 = s3_model.D[1][6]
    others = 1.0 - q6 - s3_model.D[1][13]  # the other 12 nodes (absent is never visible)
    p_visible = 0.95 * q6 + 0.05 * others
    log_c = np.log(np.exp([1.0, 0.0]) / np.exp([1.0, 0.0]).sum())
    assert r.expected_utility == pytest.approx(p_visible * log_c[0] + (1 - p_visible) * log_c[1])
    assert r.utility == pytest.approx(log_c[1])
    assert r.valence < -0.8  # much worse than expected
    assert r.arousal > 0.0  # the miss spread the belief out
    assert r.label == "angry"


def test_next_prior_moves_the_location_along_edges(s3_model):
    qs = (np.eye(13)[0], s3_model.D[1])
    moved = next_prior(s3_model, qs, 3)  # 0-3 is an edge
    stayed = next_prior(s3_model, qs, 5)  # 0-5 is not
    assert int(np.argmax(moved[0])) == 3
    assert int(np.argmax(stayed[0])) == 0
    np.testing.assert_array_equal(moved[1], s3_model.D[1])  # the object does not move


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"horizon": 0}, "horizon"),
        ({"gamma": 0.0}, "gamma"),
        ({"alpha": float("nan")}, "alpha"),
        ({"selection": "greedy"}, "selection"),
    ],
)
def test_bad_settings_are_rejected(kwargs, message):
    with pytest.raises(ValueError, match=message):
        AgentSpec(**kwargs)


# planner and readout are arguments of the step now, checked before any work
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"planner": "fast"}, r"planner must be one of \('auto', 'enumerate', 'recursion'\)"),
        ({"readout_modality": -1}, r"readout_modality must be an integer >= 0, got -1"),
        ({"readout_factor": True}, r"readout_factor must be an integer >= 0, got True"),
        (
            {"readout_modality": 2},
            r"readout_modality 2 / readout_factor 1 do not exist in a model with 2 modalities",
        ),
        ({"readout_factor": 2}, r"readout_factor 2 do not exist in a model with .* 2 factors"),
    ],
)
def test_bad_step_arguments_are_rejected(s3_model, kwargs, message):
    with pytest.raises(ValueError, match=message):
        agent_step(
            s3_model,
            AgentSpec(),
            s3_model.D,
            (0, NOT_VISIBLE),
            np.random.default_rng(0),
            **kwargs,
        )


def test_read_affect_refuses_a_negative_readout_index(s3_model):
    qs = marginals(exact_posterior(s3_model, s3_model.D, (0, NOT_VISIBLE))[0])
    with pytest.raises(ValueError, match=r"readout_modality must be an integer >= 0"):
        read_affect(s3_model, s3_model.D, qs, (0, NOT_VISIBLE), readout_modality=-1)


def test_impossible_observation_is_reported(s3_model):
    prior = (np.eye(13)[0], s3_model.D[1])
    with pytest.raises(ValueError, match="zero probability"):
        agent_step(s3_model, AgentSpec(), prior, (4, NOT_VISIBLE), np.random.default_rng(0))


def _prior(remembered: int | None, absent_state: bool) -> Prior:
    if remembered is None:
        return Prior(absent_state=absent_state)
    return Prior(kind="remembered", remembered=remembered, absent_state=absent_state)


@settings(max_examples=30, deadline=None)
@given(
    graph_seed=st.integers(0, 2**16),
    num_nodes=st.integers(2, 8),
    absent_state=st.booleans(),
    object_present=st.booleans(),
    horizon=st.integers(1, 4),
    run_seed=st.integers(0, 2**16),
)
def test_agent_loop_invariants_on_random_graphs(
    graph_seed, num_nodes, absent_state, object_present, horizon, run_seed
):
    rng = np.random.default_rng(graph_seed)
    world = random_world(num_nodes, 0.5, rng)
    object_node = int(rng.integers(num_nodes)) if object_present else None
    start_node = int(rng.integers(num_nodes))
    remembered = int(rng.integers(num_nodes)) if run_seed % 2 else None
    scenario = SearchScenario(
        name="random",
        description="",
        num_steps=12,
        start_node=start_node,
        object_node=object_node,
        agent=AgentSpec(prior=_prior(remembered, absent_state), horizon=horizon),
    )
    model = scenario_model(scenario, world)
    next_node = move_targets(world.adjacency)
    agent_rng = np.random.default_rng(run_seed)
    node, prior = scenario.start_node, model.D
    num_object = model.num_states[1]
    for _ in range(scenario.num_steps):
        visible = node == object_node
        step = agent_step(
            model,
            scenario.agent,
            prior,
            (node, 0 if visible else NOT_VISIBLE),
            agent_rng,
        )
        for q in step.qs:
            assert q.sum() == pytest.approx(1.0, abs=1e-12)
            assert np.all(q >= 0) and np.all(np.isfinite(q))
        r = step.readout
        assert 0.0 <= r.entropy <= np.log(num_object) + 1e-12
        assert -1.0 - 1e-12 <= r.arousal <= 1.0 + 1e-12
        assert -1.0 - 1e-12 <= r.valence <= 1.0 + 1e-12
        assert 0.0 <= r.angle_deg < 360.0 and np.isfinite(r.radius)
        assert r.label in LABELS
        assert step.marginal.sum() == pytest.approx(1.0, abs=1e-9)
        assert 0 <= step.action < num_nodes
        prior = next_prior(model, step.qs, step.action)
        node = int(next_node[node, step.action])


@pytest.mark.parametrize(
    ("scale", "message"),
    [(2.0, "sums to 2"), (0.0, "sums to 0"), (np.nan, "NaN or inf"), (-1.0, "negative")],
)
def test_agent_step_refuses_a_bad_prior_before_any_work(s3_model, scale, message):
    # a prior summing to 2 once gave valence +1.09 instead of -0.11; NaN and all-zero priors
    # blamed the observation
    prior = (s3_model.D[0], s3_model.D[1] * scale)
    with pytest.raises(ValueError, match=rf"prior over factor 1 \('object'\) .*{message}"):
        agent_step(s3_model, AgentSpec(), prior, (0, NOT_VISIBLE), np.random.default_rng(0))


def _reference_readout(model, prior, qs, obs, m=1, f=1):
    """The readout as first written: each formula through the array functions of emotion."""
    from social_affect import emotion

    mixed = [prior[g] if g == f else qs[g] for g in range(len(qs))]
    p_outcome = model.A_full[m]
    for q in reversed(mixed):
        p_outcome = p_outcome @ q
    u = float(emotion.utility(obs[m], model.log_C[m]))
    eu = float(emotion.expected_utility(p_outcome, model.log_C[m]))
    h = float(emotion.entropy(qs[f]))
    a = float(emotion.arousal(h, model.num_states[f]))
    radius, angle = emotion.polar(u - eu, a)
    return (u, eu, u - eu, h, a, float(radius), float(angle), emotion.label_of(angle))


def test_step_equals_the_reference_composition_bit_for_bit_and_the_enumerator(s3_model):
    # the step's one-time layout and scalar readout against exact_posterior, the array
    # readout and the enumerating planner, along a stochastic walk
    from dataclasses import astuple

    from social_affect.planning import action_marginals, select_action

    agent = AgentSpec(horizon=2, gamma=4.0)
    prior, obs = s3_model.D, (0, NOT_VISIBLE)
    rng, replay = np.random.default_rng(9), np.random.default_rng(9)
    for _ in range(6):
        step = agent_step(s3_model, agent, prior, obs, rng)
        joint, _ = exact_posterior(s3_model, prior, obs)
        qs = marginals(joint)
        for got, expected in zip(step.qs, qs, strict=True):
            np.testing.assert_array_equal(got, expected)
        assert astuple(step.readout) == _reference_readout(s3_model, prior, qs, obs)
        slow = action_marginals(s3_model, qs, 2, 4.0, method="enumerate")[0]
        np.testing.assert_allclose(step.marginal, slow, rtol=0, atol=1e-12)
        assert step.action == select_action(step.marginal, agent.alpha, replay)
        prior = next_prior(s3_model, step.qs, step.action)
        node = int(np.argmax(prior[0]))
        obs = (node, NOT_VISIBLE if node != 6 else 0)


def test_readout_index_given_as_a_bool_is_refused_after_a_cached_int(s3_model):
    # the per-model layout is cached by (model, modality, factor): True must not hit 1's entry
    agent_step(s3_model, AgentSpec(), s3_model.D, (0, NOT_VISIBLE), np.random.default_rng(0))
    with pytest.raises(ValueError, match="readout_factor must be an integer"):
        read_affect(s3_model, s3_model.D, s3_model.D, (0, NOT_VISIBLE), readout_factor=True)
