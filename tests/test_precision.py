"""Affective precision: q_pi · G by the recursion, affective charge, the beta update, settings."""

from __future__ import annotations

import numpy as np
import pytest
from reference_walk import walk_against_reference

from experiments.experiment import experiment_from_dict
from experiments.simulation import run_one
from social_affect.agent import agent_step
from social_affect.planning import (
    enumerate_policies,
    expected_free_energy,
    expected_policy_efe,
    mean_policy_efe,
    node_tables,
    policy_posterior,
)
from social_affect.population import Seen, build_population, initial_beliefs, population_step
from social_affect.precision import next_beta
from social_affect.scenarios import search_model
from social_affect.social import reference_step
from social_affect.spec import AgentSpec, Prior
from social_affect.worlds import move_targets, paper_world, ring_world


def _enumerated(model, qs, horizon, gamma):
    policies = enumerate_policies(model.num_controls, horizon)
    G = expected_free_energy(model, qs, policies)
    return float(policy_posterior(G, gamma) @ G)


@pytest.mark.parametrize("horizon", [1, 2, 3])
def test_q_pi_dot_g_by_the_recursion_equals_the_enumerator(horizon):
    world = paper_world()
    model = search_model(world, AgentSpec())
    tables = node_tables(model)
    rng = np.random.default_rng(horizon)
    # gamma 5000 underflows the probability-space path: those rows take the log-space one
    for gamma in (0.1, 2.0, 16.0, 300.0, 5000.0):
        for node in (0, 5, 11) if horizon < 3 else (5,):
            b = rng.dirichlet(np.full(14, 0.5))
            qs = (np.eye(13)[node], b)
            expected = _enumerated(model, qs, horizon, gamma)
            g = tables.node_efe(b[None])[:, None, :]
            got = expected_policy_efe(g, np.array([node]), tables, gamma, horizon)[0]
            assert abs(got - expected) < 1e-9
            assert abs(mean_policy_efe(model, qs, horizon, gamma) - expected) < 1e-9


def test_q_pi_dot_g_batched_rows_with_their_own_gamma_and_horizon():
    world = ring_world(7)
    model = search_model(world, AgentSpec(detection=0.8, preference=2.0))
    tables = node_tables(model)
    rng = np.random.default_rng(3)
    beliefs = rng.dirichlet(np.ones(8), size=6)
    current = np.array([0, 3, 6, 2, 2, 5])
    gamma = np.array([0.5, 16.0, 4000.0, 1.0, 40.0, 16.0])
    horizon = np.array([1, 2, 3, 3, 2, 1])
    got = expected_policy_efe(tables.node_efe(beliefs)[:, None, :], current, tables, gamma, horizon)
    for k in range(6):
        qs = (np.eye(7)[current[k]], beliefs[k])
        assert abs(got[k] - _enumerated(model, qs, int(horizon[k]), gamma[k])) < 1e-9


def test_affective_charge_is_zero_when_the_outcome_changes_nothing():
    # detection 1 and node 3 already ruled out (D = 0 there): a miss at 3 was certain and
    # leaves the belief as it was, so both plans and their EFE are the same
    world = paper_world()
    D = np.full(14, 1.0 / 13)
    D[3] = 0.0
    agent = AgentSpec(
        prior=Prior.given(D, True), detection=1.0, precision="affective_charge", horizon=3
    )
    step = reference_step(world, agent, D, 3, False, [], [], 0.5)
    np.testing.assert_allclose(step.q_object, D, rtol=0, atol=1e-15)  # renormalised only
    assert abs(step.affective_charge) < 1e-12
    assert abs(step.gamma - agent.gamma) < 1e-9


@pytest.mark.parametrize("precision", ["affective_charge", "valence"])
def test_an_unexpected_find_raises_gamma_and_an_unexpected_miss_lowers_it(precision):
    world = paper_world()
    # a uniform prior: seeing the object at node 5 was unlikely
    find = AgentSpec(precision=precision)
    found = reference_step(world, find, find.prior.vector(13), 5, True, [], [], 0.5)
    # a remembered prior at node 5: not seeing it there was unlikely
    miss = AgentSpec(prior=Prior(kind="remembered", remembered=5), precision=precision)
    missed = reference_step(world, miss, miss.prior.vector(13), 5, False, [], [], 0.5)
    assert found.gamma > 16.0 > missed.gamma
    if precision == "affective_charge":
        assert found.affective_charge > 0.0 > missed.affective_charge
    else:
        assert np.isnan(found.affective_charge) and np.isnan(missed.affective_charge)
        assert found.valence > 0.0 > missed.valence


def test_next_beta_moves_against_the_drive_and_keeps_its_bounds():
    assert next_beta(0.1, 2.0, 0.01, 1.0, 64.0) == pytest.approx(0.08)
    assert next_beta(0.1, -2.0, 0.01, 1.0, 64.0) == pytest.approx(0.12)
    assert next_beta(0.1, 100.0, 1.0, 1.0, 64.0) == 1.0 / 64.0
    assert next_beta(0.1, -100.0, 1.0, 1.0, 64.0) == 1.0
    assert next_beta(0.1, 5.0, 0.0, 1.0, 64.0) == 0.1
    # the anchor: one SPM gradient step (kappa = omega = 1/2) from beta 0.2, prior 0.1, AC 0.04
    # is, by hand, 0.2 - 0.5 * 0.04 + 0.5 * (0.1 - 0.2) = 0.13
    assert next_beta(0.2, 0.04, 0.5, 1.0, 64.0, 0.5, 0.1) == pytest.approx(0.13, abs=1e-15)
    # anchor 0 is the unanchored update bit for bit, whatever the prior
    assert next_beta(0.1, 2.0, 0.01, 1.0, 64.0, 0.0, 0.5) == next_beta(0.1, 2.0, 0.01, 1.0, 64.0)


def test_with_an_anchor_and_no_charge_beta_returns_to_its_prior_geometrically():
    # omega = 0.25, AC = 0 every step: beta_t - beta_0 = 0.75^t (beta_s - beta_0). From
    # beta_s = 0.5 (gamma 2) to beta_0 = 1/16: the gaps by hand are 0.4375 * 0.75^t
    prior, beta = 1.0 / 16.0, 0.5
    gaps = [0.4375, 0.328125, 0.24609375, 0.1845703125, 0.138427734375]
    for expected in gaps[1:]:
        beta = float(next_beta(beta, 0.0, 0.5, 1.0, 64.0, 0.25, prior))
        assert beta - prior == pytest.approx(expected, rel=0, abs=1e-15)
    # omega = 1 lands on the prior in one step; gamma = 1 / beta stays in its bounds
    assert next_beta(0.5, 0.0, 0.5, 1.0, 64.0, 1.0, prior) == prior
    # a constant charge settles at beta_0 - (kappa / omega) AC, clipped to the bounds
    beta = prior
    for _ in range(200):
        beta = float(next_beta(beta, 0.02, 0.5, 1.0, 64.0, 0.5, prior))
    assert beta == pytest.approx(prior - 0.02, abs=1e-12)
    for _ in range(200):
        beta = float(next_beta(beta, 5.0, 0.5, 1.0, 64.0, 0.5, prior))
    assert beta == 1.0 / 64.0


def _mixed_agents():
    return [
        AgentSpec(precision="affective_charge", precision_rate=0.05, horizon=3),
        AgentSpec(
            precision="valence", precision_rate=0.2, precision_anchor=0.3, contagion=0.5, gamma=8.0
        ),
        AgentSpec(precision="fixed", tom=True, tom_model="like_me"),
        AgentSpec(
            prior=Prior(kind="remembered", remembered=9),
            precision="affective_charge",
            precision_rate=0.5,
            precision_anchor=0.5,
            gamma_min=4.0,
            gamma_max=20.0,
            detection=0.8,
        ),
        AgentSpec(precision="valence", precision_rate=1.0, gamma_min=2.0, gamma_max=30.0),
    ]


def test_the_batched_step_carries_beta_and_equals_the_reference():
    agents = _mixed_agents()
    moved = 0
    walk = walk_against_reference(paper_world(), agents, [0] * len(agents), 12, 7, 9)
    for pop, i, batched, ref in walk:
        assert abs(batched.gamma[i] - ref.gamma) < 1e-12
        np.testing.assert_allclose(
            batched.affective_charge[i], ref.affective_charge, rtol=0, atol=1e-12
        )
        assert (
            abs(batched.beliefs.group_beta(pop, pop.group_of[i])[pop.row_of[i]] - ref.beta) < 1e-12
        )
        np.testing.assert_allclose(batched.marginal[i], ref.marginal, rtol=0, atol=1e-12)
        assert batched.action[i] == ref.action
        moved += int(abs(ref.beta - 1.0 / agents[i].gamma) > 1e-6)
    assert moved > 0  # the precisions did move


def test_the_kept_node_efe_gives_the_same_steps_bit_for_bit():
    # Beliefs.node_efe carries the posterior's per-node EFE into the next step's AC; dropping
    # it (so every step recomputes it from q) must change nothing at all
    import dataclasses

    world = paper_world()
    agents = _mixed_agents()
    pop = build_population(world, agents)
    kept = fresh = initial_beliefs(pop)
    count = len(agents)
    rng = np.random.default_rng(11)
    targets = move_targets(world.adjacency)
    nodes = np.zeros(count, dtype=np.int64)
    for t in range(10):
        visible = nodes == 9
        observer = np.repeat(np.arange(count), 2)
        sender = (observer + 1 + np.tile([0, 1], count)) % count
        seen = Seen(observer, sender, rng.integers(0, 8, observer.size), nodes[sender])
        draws = rng.random(count)
        a = population_step(pop, kept, nodes, visible, seen, draws)
        b = population_step(pop, fresh, nodes, visible, seen, draws)
        if t:
            assert kept.node_efe is not None and any(e is not None for e in kept.node_efe)
        for name in ("gamma", "affective_charge", "action", "marginal", "valence", "entropy"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
        kept = a.beliefs
        fresh = dataclasses.replace(b.beliefs, node_efe=None)
        nodes = targets[nodes, a.action]


def test_gamma_stays_within_its_bounds_under_fuzzed_steps():
    # 10^4 agent-steps (40 agents, 250 steps): random nodes, outcomes and seen labels, large
    # rates, bounds that differ per agent
    world = ring_world(9)
    rng = np.random.default_rng(11)
    count = 40
    agents = [
        AgentSpec(
            precision=str(rng.choice(["affective_charge", "valence"])),
            precision_rate=float(rng.choice([0.1, 1.0, 10.0])),
            precision_anchor=float(rng.choice([0.0, 0.5, 1.0])),
            gamma_min=1.0 + i % 5,
            gamma_max=8.0 + 4 * (i % 5),
            gamma=4.0 + i % 5,
            contagion=float(rng.choice([0.0, 0.5, 1.0])),
            horizon=2,
        )
        for i in range(count)
    ]
    pop = build_population(world, agents)
    beliefs = initial_beliefs(pop)
    low = np.array([a.gamma_min for a in agents])
    high = np.array([a.gamma_max for a in agents])
    hit = np.zeros(2, dtype=bool)
    observer = np.arange(count)
    for _ in range(250):
        nodes = rng.integers(0, 9, size=count)
        sender = (observer + 1) % count
        seen = Seen(observer, sender, rng.integers(0, 8, count), nodes[sender])
        visible = rng.random(count) < 0.3
        step = population_step(pop, beliefs, nodes, visible, seen, rng.random(count))
        assert np.isfinite(step.gamma).all()
        assert ((step.gamma >= low) & (step.gamma <= high)).all()
        hit |= [(step.gamma == low).any(), (step.gamma == high).any()]
        beliefs = step.beliefs
        if rng.random() < 0.05:  # beliefs start again (a new episode), the precisions carried
            beliefs = type(beliefs)(q=initial_beliefs(pop).q, beta=beliefs.beta)
    assert hit.all()  # both bounds were reached, so the clip was exercised


def _experiment(agents: dict, conditions: dict | None = None):
    data = {
        "world": {"graph": "paper", "object": 5, "steps": 12, "observe_others": "everyone"},
        "agents": {"count": 3, **agents},
    }
    if conditions:
        data["conditions"] = conditions
    return experiment_from_dict(data, "precision")


def test_fixed_precision_records_gamma_and_no_charge():
    frame = run_one(_experiment({}).resolve("default"), 0)
    assert (frame["gamma"] == 16.0).all()
    assert frame["affective_charge"].isna().all()


def test_with_valence_precision_contagion_changes_what_agents_do():
    conditions = {"alone": {}, "contagion": {"agents.contagion": 0.5}}
    fixed = _experiment({}, conditions)
    moves = [run_one(fixed.resolve(c), 3)["action"].to_numpy() for c in conditions]
    np.testing.assert_array_equal(*moves)  # under fixed precision, only the label moves
    # a low precision, so that a change of gamma shows in the draws
    felt = {"precision": "valence", "precision_rate": 1.0, "gamma": 2.0, "gamma_min": 0.5}
    felt = _experiment({**felt, "alpha": 1.0}, conditions)
    runs = [run_one(felt.resolve(c), 3) for c in conditions]
    assert not np.array_equal(runs[0]["gamma"], runs[1]["gamma"])
    assert not np.array_equal(runs[0]["action"], runs[1]["action"])


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        (
            "precision",
            "affective",
            r'agents\.precision = "affective" is not allowed: expected one of',
        ),
        (
            "precision_rate",
            -0.1,
            r"agents\.precision_rate = -0\.1 is not allowed: expected a number >= 0",
        ),
        (
            "precision_anchor",
            1.5,
            r"agents\.precision_anchor = 1\.5 is not allowed: expected a number in \[0, 1\]",
        ),
        ("gamma_min", 0.0, r"agents\.gamma_min = 0\.0 is not allowed: expected a number > 0"),
        (
            "gamma_max",
            float("inf"),
            r"agents\.gamma_max = inf is not allowed: expected a number > 0",
        ),
    ],
)
def test_bad_precision_settings_are_refused_before_any_run(key, value, message):
    with pytest.raises(ValueError, match=message):
        _experiment({key: value})


def test_inconsistent_precision_bounds_are_refused():
    with pytest.raises(ValueError, match=r"gamma_min must be <= gamma_max"):
        _experiment({"gamma_min": 10.0, "gamma_max": 5.0})
    with pytest.raises(ValueError, match=r"gamma \(the initial precision\) must lie in"):
        _experiment({"precision": "valence", "gamma_max": 8.0})
    _experiment({"gamma_max": 8.0})  # fixed precision never uses the bounds


def test_agent_step_refuses_an_updated_precision():
    world = paper_world()
    agent = AgentSpec(precision="valence")
    model = search_model(world, agent)
    with pytest.raises(ValueError, match="agent_step plans at the fixed precision"):
        agent_step(model, agent, model.D, (0, 1), np.random.default_rng(0))


def test_the_circumplex_colours_by_gamma():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.collections import PathCollection

    from social_affect.plotting import circumplex_figure

    agents = {"precision": "affective_charge", "precision_rate": 0.5, "precision_anchor": 0.5}
    frame = run_one(_experiment(agents).resolve("default"), 0)
    run = frame[frame["agent"] == frame["agent"].iloc[0]]
    assert run["gamma"].nunique() > 1  # gamma did move in this run
    fig = circumplex_figure(run, colour_by="gamma")
    points = [c for c in fig.axes[0].collections if isinstance(c, PathCollection)][-1]
    np.testing.assert_array_equal(np.asarray(points.get_array()), run["gamma"].to_numpy())
    gamma = run["gamma"].to_numpy()
    colours = points.get_facecolors()
    np.testing.assert_allclose(colours, points.cmap(points.norm(gamma)), atol=1e-12)
    assert not np.allclose(colours[gamma.argmin()], colours[gamma.argmax()])
    assert fig.axes[-1].get_ylabel() == "gamma"  # the colourbar
    fixed = run_one(_experiment({}).resolve("default"), 0)
    with pytest.raises(ValueError, match="colour_by = 'affective_charge': the column has no"):
        first = fixed[fixed["agent"] == fixed["agent"].iloc[0]]
        circumplex_figure(first, colour_by="affective_charge")
    with pytest.raises(ValueError, match="colour_by = 'nope': the run has no such column"):
        circumplex_figure(run, colour_by="nope")
