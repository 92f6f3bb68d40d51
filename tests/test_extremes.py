"""The social step at the extremes (issue 13): near-certain stand-ins, many labels, exact ties
between actions and priors beyond the float64 range, batched against the references."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.experiment import experiment_from_dict
from social_affect.agent import agent_step
from social_affect.planning import TIE_TOLERANCE, select_action
from social_affect.population import Seen, build_population, initial_beliefs, population_step
from social_affect.population.acting import select_actions
from social_affect.scenarios import search_model
from social_affect.social import predicted_label, reference_step
from social_affect.spec import AgentSpec, Prior
from social_affect.worlds import grid_world, move_targets, paper_world, ring_world


def assert_log_close(got: np.ndarray, expected: np.ndarray, rtol: float = 1e-9) -> None:
    """The same zeros, and every positive mass within ``rtol`` in ratio (tiny ones too).

    An absolute test cannot see a factor of 73 on a mass of 1e-17.
    """
    got, expected = np.asarray(got, dtype=float), np.asarray(expected, dtype=float)
    np.testing.assert_array_equal(got > 0, expected > 0)
    positive = expected > 0
    np.testing.assert_allclose(np.log(got[positive]), np.log(expected[positive]), rtol=0, atol=rtol)


def certain_of_4(detection: float = 1.0) -> AgentSpec:
    return AgentSpec(
        prior=Prior(kind="remembered", remembered=4, precision=40.0),
        detection=detection,
        tom=True,
        tom_model="like_me",  # these cases are the stand-in's extremes
    )


def everyone_sees_everyone(labels: np.ndarray, nodes: np.ndarray) -> Seen:
    count = labels.size
    observer, sender = np.nonzero(~np.eye(count, dtype=bool))
    return Seen(observer, sender, labels[sender], nodes[sender])


def _step_both(world, agents, priors, beliefs, pop, nodes, visible, seen, draws):
    """The batched step and every agent's reference step on the same inputs."""
    batched = population_step(pop, beliefs, nodes, visible, seen, draws)
    refs = []
    for i, agent in enumerate(agents):
        mine = seen.observer == i
        refs.append(
            reference_step(
                world, agent, priors[i], int(nodes[i]), bool(visible[i]),
                seen.label[mine], seen.node[mine], float(draws[i]),
            )
        )  # fmt: skip
    return batched, refs


def test_a_near_certain_standin_reads_labels_as_the_reference_does():
    # issue 13 item 1: 19 agents at node 4 (where they are all but sure the object is) miss
    # it; agent 19 at node 0 reads their 19 labels. "Not seen at 4" moves a stand-in that is
    # sure of 4 to the other nodes (high arousal); from present - b_4 (= 0 in float64) the
    # batch predicted the certain stand-in's label instead and kept q(4) = 1
    world = paper_world()
    n, count = world.num_nodes, 20
    agents = [certain_of_4()] * count
    pop = build_population(world, agents)
    nodes = np.array([4] * 19 + [0])
    visible = np.zeros(count, dtype=bool)
    draws = np.full(count, 0.5)
    priors = [a.prior.vector(n) for a in agents]
    batched, refs = _step_both(
        world, agents, priors, initial_beliefs(pop), pop, nodes, visible, Seen.empty(), draws
    )
    for i in range(count):
        assert_log_close(batched.q_object(i), refs[i].q_object)
    assert len({r.label for r in refs[:19]}) == 1
    seen = everyone_sees_everyone(batched.label, nodes)
    priors = [r.q_object for r in refs]
    second, refs = _step_both(
        world, agents, priors, batched.beliefs, pop, nodes, visible, seen, draws
    )
    assert refs[19].q_object[4] < 1e-12 and refs[19].arousal > 0.5  # the labels convinced it
    for i in range(count):
        assert_log_close(second.q_object(i), refs[i].q_object)
        np.testing.assert_allclose(second.arousal[i], refs[i].arousal, rtol=0, atol=1e-12)
        mine = seen.observer == i
        np.testing.assert_allclose(
            second.seen_label_prob[mine], refs[i].seen_label_prob, rtol=1e-9, atol=0
        )


@pytest.mark.parametrize("outcome", [0, 1])
@pytest.mark.parametrize("k", [4, 0])
def test_one_label_against_a_near_certain_standin_by_log_ratio(outcome, k):
    # one label moves masses of 1e-17: only their log-ratio shows a misread
    world = paper_world()
    n = world.num_nodes
    agent = certain_of_4()
    D = agent.prior.vector(n)
    assert D[4] == 1.0 and 0 < D[0] < 1e-17  # the complement of b(4) is not 1 - b(4)
    label = predicted_label(agent, D, k, outcome)
    pop = build_population(world, [agent, agent])
    seen = Seen(np.array([0]), np.array([1]), np.array([label]), np.array([k]))
    nodes, visible = np.array([0, 0]), np.zeros(2, dtype=bool)
    step = population_step(pop, initial_beliefs(pop), nodes, visible, seen, np.full(2, 0.5))
    ref = reference_step(world, agent, D, 0, False, [label], [k], 0.5)
    assert_log_close(step.q_object(0), ref.q_object)
    np.testing.assert_allclose(step.seen_label_prob, ref.seen_label_prob, rtol=1e-9, atol=0)


def _many_labels_case(count, detection, noise):
    """Observer 0 at node 1 sees the object; ``count - 1`` others at node 0 missed it, and it
    reads their labels, each pushing "absent" up (which its own sighting rules out)."""
    world = paper_world()
    n = world.num_nodes
    agent = AgentSpec(
        detection=detection, tom=True, tom_noise=noise, tom_standin="prior", tom_model="like_me"
    )
    D = agent.prior.vector(n)
    missed = predicted_label(agent, D, 0, 1)
    observer = np.zeros(count - 1, dtype=np.int64)
    seen = Seen(observer, np.arange(1, count), np.full(count - 1, missed), observer)
    return world, agent, D, seen


@pytest.mark.parametrize(("count", "detection", "noise"), [(1400, 0.55, 0.1), (3000, 0.8, 0.1)])
def test_labels_past_the_rescaling_bound_against_an_own_sighting(count, detection, noise):
    # issue 13 item 4: the shift took the max over every state, "absent" included, which the
    # own sighting had set to 0: every node underflowed and the step raised "zero probability"
    world, agent, D, seen = _many_labels_case(count, detection, noise)
    pop = build_population(world, [agent] * 2)
    seen = Seen(seen.observer, np.ones(seen.size, dtype=np.int64), seen.label, seen.node)
    nodes, visible = np.array([1, 0]), np.array([True, False])
    step = population_step(pop, initial_beliefs(pop), nodes, visible, seen, np.full(2, 0.5))
    ref = reference_step(world, agent, D, 1, True, seen.label, seen.node, 0.5)
    q = step.q_object(0)
    assert q[-1] == 0.0 and q[0] < 1e-100 < q[1]
    np.testing.assert_allclose(q, ref.q_object, rtol=0, atol=1e-12)
    assert_log_close(q[q > 1e-300], ref.q_object[q > 1e-300], rtol=1e-8)


def test_a_state_the_labels_put_past_the_float_range_can_still_be_seen_there_later():
    # the run, two steps: first 1399 labels "missed at 0" put "absent" 821 nats above
    # every node (float64 holds the nodes at 0), then the observer sees the object at node 1;
    # labels never rule a state out, so in exact arithmetic that sighting is possible
    world, agent, D, seen = _many_labels_case(1400, 0.55, 0.1)
    pop = build_population(world, [agent] * 2)
    seen = Seen(seen.observer, np.ones(seen.size, dtype=np.int64), seen.label, seen.node)
    draws = np.full(2, 0.5)
    first = population_step(
        pop, initial_beliefs(pop), np.array([0, 0]), np.zeros(2, bool), seen, draws
    )
    ref = reference_step(world, agent, D, 0, False, seen.label, seen.node, 0.5)
    q = first.q_object(0)
    assert q[-1] == 1.0 and (q[:-1] > 0).all()
    np.testing.assert_array_equal(q, ref.q_object)
    second = population_step(
        pop, first.beliefs, np.array([1, 0]), np.array([True, False]), Seen.empty(), draws
    )
    ref = reference_step(world, agent, ref.q_object, 1, True, [], [], 0.5)
    np.testing.assert_allclose(second.q_object(0), ref.q_object, rtol=0, atol=1e-12)
    assert second.q_object(0)[1] == second.q_object(0).max()


def test_the_reference_multiplies_hundreds_of_tiny_likelihoods_in_log_space():
    # a label that neither outcome explains has likelihood epsilon / K at every state: 250 of
    # them at epsilon 1e-3 (1e-4 each) underflowed the plain product everywhere; they carry
    # no information, so the posterior is the own one
    world, agent, D, seen = _many_labels_case(251, 0.95, 1e-3)
    unexplained = {0, 1, 2, 3, 4, 5, 6, 7} - {predicted_label(agent, D, 0, o) for o in (0, 1)}
    labels = np.full(seen.size, min(unexplained))
    ref = reference_step(world, agent, D, 0, False, labels, seen.node, 0.5)
    alone = reference_step(world, agent, D, 0, False, [], [], 0.5)
    np.testing.assert_allclose(ref.q_object, alone.q_object, rtol=1e-12, atol=0)
    pop = build_population(world, [agent] * 2)
    seen = Seen(seen.observer, np.ones(seen.size, dtype=np.int64), labels, seen.node)
    step = population_step(
        pop, initial_beliefs(pop), np.array([0, 0]), np.zeros(2, bool), seen, np.full(2, 0.5)
    )
    np.testing.assert_allclose(step.q_object(0), ref.q_object, rtol=1e-12, atol=0)


def test_a_tiny_posterior_row_is_multiplied_in_log_space():
    # labels at most 600 nats from 1 do not overflow, but on a row whose largest mass the
    # own sighting left at ~1e-200 (D(1) = exp(-460)) they underflowed every state it allows
    world = paper_world()
    n = world.num_nodes
    agent = AgentSpec(
        prior=Prior(kind="remembered", remembered=6, precision=460.0),
        detection=1.0, tom=True, tom_noise=0.5, tom_model="like_me",
    )  # fmt: skip
    D = agent.prior.vector(n)
    pop = build_population(world, [agent, agent])
    missed = predicted_label(agent, D, 1, 1)
    assert missed != predicted_label(agent, D, 1, 0)
    # 230 labels "missed at 1" put node 1 about 505 nats down: within the bound
    seen = Seen(
        np.zeros(230, dtype=np.int64), np.ones(230, dtype=np.int64),
        np.full(230, missed), np.ones(230, dtype=np.int64),
    )  # fmt: skip
    nodes, visible = np.array([1, 6]), np.array([True, False])
    step = population_step(pop, initial_beliefs(pop), nodes, visible, seen, np.full(2, 0.5))
    ref = reference_step(world, agent, D, 1, True, seen.label, seen.node, 0.5)
    assert_log_close(step.q_object(0), ref.q_object)


# issue 13 item 2: exact ties between actions


def _deterministic(**kwargs) -> AgentSpec:
    return AgentSpec(selection="deterministic", **kwargs)


def test_an_exact_tie_between_two_successors_goes_to_the_lowest_control_on_both_paths():
    # 3x3 grid, uniform prior, H = 2, at node 7 (bottom middle), having missed: going to 4, 6
    # or 8 is worth exactly the same (8 w + w_7 from each) and the two paths' roundings differed
    world = grid_world(3, 3)
    n = world.num_nodes
    agent = _deterministic(horizon=2)
    model = search_model(world, agent)
    one = agent_step(
        model, agent, (np.eye(n)[7], agent.prior.vector(n)), (7, 1), np.random.default_rng(0)
    )
    pop = build_population(world, [agent])
    step = population_step(
        pop, initial_beliefs(pop), np.array([7]), np.zeros(1, bool), Seen.empty(), np.zeros(1)
    )
    ref = reference_step(world, agent, agent.prior.vector(n), 7, False, [], [], 0.0)
    top = one.marginal.max()
    assert np.flatnonzero(one.marginal >= top * (1 - 1e-12)).tolist() == [4, 6, 8]
    assert one.action == step.action[0] == ref.action == 4


def test_best_control_treats_values_within_the_band_as_ties_and_no_others():
    from social_affect.planning import best_control

    top = 0.25
    below = top * (1.0 - 2.0 * TIE_TOLERANCE)
    assert best_control(np.array([0.1, np.nextafter(top, 0), top, 0.2])) == 1
    assert best_control(np.array([0.1, below, top, 0.2])) == 2
    assert best_control(np.array([top, top])) == 0
    rows = np.array([[0.1, np.nextafter(top, 0), top], [0.1, below, top]])
    chosen = select_actions(rows, np.ones(2), np.zeros(2), np.ones(2, dtype=bool))
    assert chosen.tolist() == [1, 2]
    assert select_action(rows[0], 1.0, None, deterministic=True) == 1


def _fuzz_worlds():
    return [grid_world(3, 3), grid_world(4, 4), ring_world(8), paper_world(), grid_world(2, 5)]


def test_fuzzed_deterministic_steps_choose_the_same_control_batched_and_one_by_one():
    # symmetric worlds and priors make exact ties common: by plain argmax 17 of these 480
    # choices disagreed, while the two paths' marginals differ by 5e-14 of their largest
    rng = np.random.default_rng(13)
    checked = ties = 0
    for world in _fuzz_worlds():
        n = world.num_nodes
        targets = move_targets(world.adjacency)
        agents = []
        for i in range(12):
            prior = Prior() if i % 3 else Prior(kind="remembered", remembered=int(i % n))
            agents.append(
                _deterministic(
                    prior=prior,
                    detection=float(rng.choice([0.8, 0.95, 1.0])),
                    horizon=int(rng.integers(1, 4)),
                    gamma=float(rng.choice([1.0, 4.0, 16.0, 40.0])),
                    preference=float(rng.choice([0.0, 1.0])),
                )
            )
        pop = build_population(world, agents)
        models = [search_model(world, a) for a in agents]
        priors = [a.prior.vector(n) for a in agents]
        beliefs = initial_beliefs(pop)
        nodes = rng.integers(0, n, size=len(agents))
        object_node = int(rng.integers(0, n))
        for _ in range(8):
            visible = nodes == object_node
            step = population_step(
                pop, beliefs, nodes, visible, Seen.empty(), np.zeros(len(agents))
            )
            for i, agent in enumerate(agents):
                one = agent_step(
                    models[i], agent, (np.eye(n)[nodes[i]], priors[i]),
                    (int(nodes[i]), 0 if visible[i] else 1), np.random.default_rng(0),
                )  # fmt: skip
                top = one.marginal.max()
                near = one.marginal >= top * (1 - 1e-12)
                ties += int(len(set(targets[nodes[i], near])) > 1)
                gap = np.abs(step.marginal[i] - one.marginal).max()
                assert gap <= 1e-3 * TIE_TOLERANCE * top  # the band is far above rounding
                assert step.action[i] == one.action, (world.name, i, one.marginal)
                checked += 1
                priors[i] = one.qs[1]
            beliefs = step.beliefs
            nodes = targets[nodes, step.action]
    assert checked == 480 and ties > 50


# issue 13 item 5: a prior beyond the float64 range


@pytest.mark.parametrize("precision", [1000.0, -1000.0])
def test_a_remembered_prior_that_underflows_at_detection_one_is_refused(precision):
    # exp(-1000) is 0 in float64: at detection 1 the first outcome could have zero probability
    prior = Prior(kind="remembered", remembered=6, precision=precision)
    with pytest.raises(ValueError, match=r"prior precision must be within ±700 with detection = 1"):
        AgentSpec(prior=prior, detection=1.0)
    assert AgentSpec(prior=prior, detection=0.95).prior_underflows() is False
    with pytest.raises(ValueError, match=r"prior precision must be within ±700") as error:
        experiment_from_dict(
            {
                "world": {"graph": "paper", "object": 0, "start": 0},
                "agents": {
                    "detection": 1.0,
                    "prior": {"remembered": 6, "precision": precision},
                },
            },
            "underflow",
        )
    assert "\n" not in str(error.value)


@pytest.mark.parametrize(
    ("precision", "detection"), [(1000.0, 0.95), (-1000.0, 0.95), (700.0, 1.0), (-700.0, 1.0)]
)
def test_the_same_priors_within_range_or_below_detection_one_run(precision, detection):
    # a sighting or a miss never has zero probability there: the prior is taken as it is
    world = paper_world()
    agent = AgentSpec(
        prior=Prior(kind="remembered", remembered=6, precision=precision), detection=detection
    )
    pop = build_population(world, [agent])
    beliefs = initial_beliefs(pop)
    for node, visible in ((0, True), (6, False), (6, True)):
        step = population_step(
            pop, beliefs, np.array([node]), np.array([visible]), Seen.empty(), np.zeros(1)
        )
        ref = reference_step(world, agent, beliefs.q[0][0], node, visible, [], [], 0.0)
        np.testing.assert_allclose(step.q_object(0), ref.q_object, rtol=0, atol=1e-12)
        assert abs(step.q_object(0).sum() - 1.0) < 1e-12
