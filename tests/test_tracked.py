"""The tracked reader (tom_model = "tracked"): hand cases, the batch against the reference."""

from __future__ import annotations

import numpy as np
import pytest

from social_affect.emotion import LABELS
from social_affect.population import Seen, build_population, initial_beliefs, population_step
from social_affect.social import NUM_LABELS, predicted_label, reference_step
from social_affect.spec import AgentSpec, Prior
from social_affect.tracked import record_visits, tracked_belief, unknown_visits, unseen_steps
from social_affect.worlds import paper_world, ring_world

CALM = LABELS.index("calm")


def test_five_senders_who_missed_at_one_node_count_as_one_miss():
    # five senders at node 4 in one step, all showing the label of a miss from D: the
    # tracked reader sums their one shared outcome; the like-me reader multiplies five
    world, agent = paper_world(), AgentSpec(tom=True)
    D = agent.prior.vector(13)
    missed = predicted_label(agent, D, 4, 1)
    assert missed != predicted_label(agent, D, 4, 0)
    p, eps = agent.detection, agent.tom_noise
    match, miss = 1 - eps + eps / NUM_LABELS, eps / NUM_LABELS

    def ratio(model, senders):
        step = reference_step(
            world, AgentSpec(tom=True, tom_model=model), D, 0, False, [missed] * senders,
            [4] * senders, 0.5, seen_senders=list(range(1, senders + 1)),
        )  # fmt: skip
        return step.q_object[4] / step.q_object[6]  # 6: another node, never visited

    one = (p * miss + (1 - p) * match) / ((1 - p) * miss + p * match)
    assert ratio("like_me", 1) == pytest.approx(one, rel=1e-12)
    assert ratio("tracked", 1) == pytest.approx(one, rel=1e-12)
    assert ratio("like_me", 5) == pytest.approx(one**5, rel=1e-9)
    shared = (p * miss**5 + (1 - p) * match**5) / ((1 - p) * miss**5 + p * match**5)
    assert ratio("tracked", 5) == pytest.approx(shared, rel=1e-12)
    assert shared > one / 1.3  # five agreeing senders: about one miss, (1 - p) / p


@pytest.mark.parametrize("unseen", [1, 3, 10])
def test_finders_calm_at_the_object_raises_belief_there(unseen):
    # the case: the observer, at node 3 with q(5) = 0.161 and q(absent) = 0.638,
    # sees agents 1 and 2 calm at node 5, where they have been out of its sight for a while
    world = paper_world()
    prior = np.full(14, (1 - 0.161 - 0.638) / 12)
    prior[5], prior[13] = 0.161, 0.638
    seen_before = {0: 2, 1: 1, 3: 1}  # the visits it saw: together from node 0, via 1 and 3
    visits = {1: dict(seen_before), 2: dict(seen_before)}

    def step(model):
        return reference_step(
            world, AgentSpec(tom=True, tom_model=model), prior, 3, False, [CALM, CALM], [5, 5],
            0.5, seen_senders=[1, 2], visits=visits, unseen={1: unseen, 2: unseen},
        ).q_object  # fmt: skip

    tracked, like_me = step("tracked"), step("like_me")
    assert tracked[5] > 0.5 > prior[5] and tracked[13] < 0.01
    assert like_me[5] < prior[5]
    # under x = 5 a sender that sat there is calm: the tracked belief is sure of node 5
    agent = AgentSpec(tom=True)
    finder = tracked_belief(agent, agent.prior.vector(13), {**seen_before, 5: unseen}, 5)
    assert predicted_label(agent, finder, 5, 0) == CALM


def test_seed_8_of_empathy_locks_nobody_out():
    import experiments.api as sa

    frame = sa.run("empathy", [8], conditions=["tom"], overrides={"agents.tom_model": "tracked"})
    q_absent = np.stack(frame.q_object.to_numpy())[:, -1]
    assert q_absent.max() < 0.99  # the object is at node 5 throughout
    like_me = sa.run("empathy", [8], conditions=["tom"], overrides={"agents.tom_model": "like_me"})
    assert np.stack(like_me.q_object.to_numpy())[:, -1].max() > 0.99  # the lock-out


def _run_both(world, agents, steps, rng, senders_at=None):
    """Step the batch and the reference side by side on random labels; the largest gap."""
    n, count = world.num_nodes, len(agents)
    pop = build_population(world, agents)
    beliefs = initial_beliefs(pop)
    priors = [a.prior.vector(n) for a in agents]
    visits, last = [{} for _ in agents], [{} for _ in agents]
    worst = 0.0
    for t in range(steps):
        chosen = [
            (o, s) for o in range(count) for s in range(count) if o != s and rng.random() < 0.5
        ]
        observer, sender = np.array(chosen, dtype=np.int64).reshape(-1, 2).T
        nodes_of = rng.integers(0, n, size=count) if senders_at is None else senders_at(t)
        seen = Seen(observer, sender, rng.integers(0, 8, size=observer.size), nodes_of[sender])
        own = rng.integers(0, n, size=count)
        visible = own == 2  # the object is at node 2 (possible at detection 1 too)
        draws = rng.random(count)
        step = population_step(pop, beliefs, own, visible, seen, draws)
        for i, agent in enumerate(agents):
            mine = seen.observer == i
            ref = reference_step(
                world, agent, priors[i], int(own[i]), bool(visible[i]), seen.label[mine],
                seen.node[mine], float(draws[i]), seen_senders=seen.sender[mine],
                visits=visits[i], unseen=unseen_steps(last[i], seen.sender[mine], t),
                unknown=unknown_visits(visits[i], seen.sender[mine], t),
            )  # fmt: skip
            worst = max(worst, float(np.abs(step.q_object(i) - ref.q_object).max()))
            probs = step.seen_label_prob[mine] - ref.seen_label_prob
            worst = max(worst, float(np.abs(np.nan_to_num(probs)).max(initial=0.0)))
            priors[i] = ref.q_object
            readings = list(zip(seen.sender[mine], seen.node[mine], seen.label[mine], strict=True))
            visits[i] = record_visits(visits[i], readings)
            last[i].update({int(j): t for j in seen.sender[mine]})
        beliefs = step.beliefs
    return worst, beliefs


@pytest.mark.parametrize("detection", [0.95, 0.7, 1.0])
@pytest.mark.parametrize("absent_state", [True, False])
def test_batched_tracked_reader_equals_the_reference(detection, absent_state):
    # few nodes, so senders share nodes (one outcome per key) and revisit them (records)
    world = ring_world(5)
    rng = np.random.default_rng(int(detection * 100) + absent_state)
    agents = []
    for i in range(5):
        D = rng.dirichlet(np.full(5 + absent_state, float(rng.choice([0.5, 5.0]))))
        if detection == 1.0:
            D = 0.5 * D + 0.5 / D.size  # no state near float64's 0
        agents.append(
            AgentSpec(
                prior=Prior.given(D, absent_state), detection=detection, tom=i != 4,
                tom_noise=float(rng.choice([0.05, 0.3])), contagion=0.5 * (i % 2),
                tom_model="like_me" if i == 3 else "tracked",  # both readers in one group
            )
        )  # fmt: skip
    worst, _ = _run_both(world, agents, 8, rng)
    assert worst < 1e-12


def test_records_hold_only_the_pairs_seen_by_tracked_readers():
    world = ring_world(6)
    agents = [
        AgentSpec(tom=True, tom_model="tracked"),
        AgentSpec(tom=True, tom_model="like_me"),
        AgentSpec(),
    ]
    pop = build_population(world, agents)
    seen = Seen(
        np.array([0, 0, 1, 2]), np.array([1, 2, 0, 0]), np.zeros(4, int), np.array([3, 3, 1, 4])
    )
    nodes, visible, draws = np.zeros(3, int), np.zeros(3, bool), np.full(3, 0.5)
    step = population_step(pop, initial_beliefs(pop), nodes, visible, seen, draws)
    again = population_step(pop, step.beliefs, nodes, visible, seen, draws)
    visits = again.beliefs.visits
    assert visits.key.size == 2  # agent 0's two pairs, one node each: not agents squared
    assert visits.record(0, 1, 6) == {3: 2} and visits.record(0, 2, 6) == {3: 2}
    assert visits.record(1, 0, 6) == {} and again.beliefs.t == 2


def test_the_model_changes_nothing_without_tom():
    world = ring_world(6)
    seen = Seen(np.array([0, 1]), np.array([1, 0]), np.array([2, 6]), np.array([3, 1]))
    out = []
    for model in ("tracked", "like_me"):
        pop = build_population(world, [AgentSpec(tom_model=model, contagion=0.5)] * 2)
        step = population_step(pop, initial_beliefs(pop), np.zeros(2, int), np.zeros(2, bool),
                               seen, np.full(2, 0.5))  # fmt: skip
        out.append((step.q_object(0), step.label, step.action, step.beliefs.visits.key.size))
    np.testing.assert_array_equal(out[0][0], out[1][0])
    assert (out[0][1] == out[1][1]).all() and (out[0][2] == out[1][2]).all()
    assert out[0][3] == out[1][3] == 0


def test_records_that_collide_in_the_hash_are_told_apart_exactly(monkeypatch):
    # every record hashed to 0: the check against each representative must catch it and
    # fall back to the exact sort, so the batch still equals the reference
    import social_affect.population.tracked as batched

    monkeypatch.setattr(batched, "_mix", lambda x: np.zeros_like(x))
    rng = np.random.default_rng(3)
    agents = [AgentSpec(detection=0.9, tom=True, tom_model="tracked") for _ in range(4)]
    worst, _ = _run_both(ring_world(5), agents, 6, rng)
    assert worst < 1e-12


def test_unseen_visits_are_misses_at_an_unknown_node_by_hand():
    # 3 nodes and "absent", uniform D, p = 0.9: a miss at a node drawn uniformly has
    # likelihood (0.1 + 0.9 + 0.9) / 3 = 19/30 at each present state and 1 at "absent"
    agent = AgentSpec(detection=0.9, tom=True, tom_model="tracked")
    D = np.full(4, 0.25)
    mu = 19 / 30
    two_unknown = tracked_belief(agent, D, {}, 3, unknown=2)
    np.testing.assert_allclose(two_unknown, np.array([mu**2] * 3 + [1.0]) / (3 * mu**2 + 1))
    # under x = a node j visited, j saw it there: no "absent" left, so u changes nothing
    seen_at_1 = tracked_belief(agent, D, {1: 1, 2: 1}, 1, unknown=2)
    np.testing.assert_allclose(seen_at_1, tracked_belief(agent, D, {1: 1, 2: 1}, 1))
    # u = t - 1 - (visits seen): at t = 5 a sender seen twice felt 2 outcomes unseen
    assert unknown_visits({7: {1: 1, 2: 1}}, [7, 8], 5) == {7: 2, 8: 4}
    assert unknown_visits({}, [7], 0) == {7: 0}
