"""Expected free energy: the enumerator against an obvious implementation and pymdp 0.0.7.1,
and the exact recursion against the enumerator."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from social_affect import planning
from social_affect.emotion import log_softmax
from social_affect.model import GenerativeModel, visibility_likelihood
from social_affect.planning import (
    action_marginals,
    dispatch,
    enumerate_policies,
    expected_free_energy,
    first_action_marginals,
    policy_posterior,
    recursion,
    recursion_blocker,
    select_action,
)
from social_affect.scenarios import PAPER_SCENARIOS, scenario_model
from social_affect.worlds import location_transitions, move_targets, paper_world, random_world

FIXTURES = Path(__file__).parent / "fixtures" / "pymdp_efe.json"


# --- an obvious, slow reference: loops over policies, steps, states and outcomes ---------


def slow_efe(model: GenerativeModel, qs, policy: np.ndarray) -> float:
    """EFE of one policy by the textbook definition, with explicit loops."""
    predicted = [np.asarray(q, dtype=float) for q in qs]
    total = 0.0
    outcome_spaces = [range(o) for o in model.num_obs]
    for step in policy:
        predicted = [model.B[f][:, :, step[f]] @ predicted[f] for f in range(len(predicted))]
        states = list(itertools.product(*[range(s) for s in model.num_states]))
        outcomes = list(itertools.product(*outcome_spaces))

        def p_outcome_given(state, outcome):
            p = 1.0
            for m, a in enumerate(model.A):
                index = (outcome[m], *tuple(state[f] for f in model.A_dependencies[m]))
                p *= a[index]
            return p

        q_state = {s: float(np.prod([predicted[f][s[f]] for f in range(len(s))])) for s in states}
        q_out = {o: sum(q_state[s] * p_outcome_given(s, o) for s in states) for o in outcomes}
        info_gain = 0.0
        for s in states:
            for o in outcomes:
                p = p_outcome_given(s, o)
                if q_state[s] > 0 and p > 0:
                    info_gain += q_state[s] * p * np.log(p / q_out[o])
        utility = 0.0
        for m in range(len(model.A)):
            log_c = log_softmax(model.C[m])
            for o in outcomes:
                utility += q_out[o] * log_c[o[m]]
        total += -info_gain - utility
    return total


def random_model(rng, num_states, num_controls, num_obs, deps=None, floor=0.02):
    def columns(shape):
        x = rng.dirichlet(np.ones(shape[0]), size=shape[1:]).reshape(*shape[1:], shape[0])
        x = np.moveaxis(x, -1, 0)
        return (1 - floor * shape[0]) * x + floor

    deps = deps or [tuple(range(len(num_states)))] * len(num_obs)
    A = [columns((o, *[num_states[f] for f in dep])) for o, dep in zip(num_obs, deps, strict=True)]
    B = [columns((s, s, u)) for s, u in zip(num_states, num_controls, strict=True)]
    C = [rng.normal(size=o) for o in num_obs]
    D = [rng.dirichlet(np.ones(s)) for s in num_states]
    return GenerativeModel(A=A, B=B, C=C, D=D, A_dependencies=deps)


@pytest.mark.parametrize("case_seed", range(6))
def test_enumerator_matches_slow_reference(case_seed):
    rng = np.random.default_rng(case_seed)
    num_states = [3, 2] if case_seed % 2 else [3]
    num_controls = [2, 1] if case_seed % 2 else [3]
    num_obs = [2, 3] if case_seed % 3 else [3]
    model = random_model(rng, num_states, num_controls, num_obs)
    qs = [rng.dirichlet(np.ones(s)) for s in num_states]
    policies = enumerate_policies(model.num_controls, 2)
    G = expected_free_energy(model, qs, policies)
    expected = [slow_efe(model, qs, p) for p in policies]
    np.testing.assert_allclose(G, expected, rtol=0, atol=1e-12)


def test_enumerate_policies_is_the_full_product_in_order():
    policies = enumerate_policies([2, 1, 3], 2)
    assert policies.shape == (36, 2, 3)
    listed = [tuple(map(tuple, p)) for p in policies]
    assert len(set(listed)) == 36
    assert listed[0] == ((0, 0, 0), (0, 0, 0))
    assert listed[1] == ((0, 0, 0), (0, 0, 1))  # the last factor of the last step varies fastest
    assert listed[-1] == ((1, 0, 2), (1, 0, 2))
    with pytest.raises(ValueError, match="horizon"):
        enumerate_policies([2], 0)


# --- pymdp 0.0.7.1 fixtures ---------------------------------------------------------------


def _pymdp_cases():
    data = json.loads(FIXTURES.read_text())
    assert data["pymdp_version"] == "0.0.7.1"
    return data["cases"]


@pytest.mark.parametrize("case", _pymdp_cases(), ids=lambda c: c["name"])
def test_enumerator_agrees_with_pymdp(case):
    A = [np.array(a) for a in case["A"]]
    B = [np.array(b) for b in case["B"]]
    model = GenerativeModel(
        A=A,
        B=B,
        C=[np.array(c) for c in case["C"]],
        D=[np.full(b.shape[0], 1 / b.shape[0]) for b in B],
    )
    qs = [np.array(q) for q in case["qs"]]
    policies = np.array(case["policies"], dtype=np.int64)
    np.testing.assert_array_equal(
        policies, enumerate_policies(model.num_controls, case["policy_len"])
    )
    G = expected_free_energy(model, qs, policies)
    # pymdp returns G as negative EFE. Its exp(-16) inside log(p + exp(-16)) in spm_MDP_G adds
    # about H * prod(O) * exp(-16) to every policy alike (plus 1e-16 terms elsewhere): remove
    # that common shift, bound it, and ask for agreement to 1e-8 policy by policy.
    difference = np.asarray(case["G_pymdp"]) - (-G)
    shift = float(np.mean(difference))
    bound = case["policy_len"] * np.prod(model.num_obs) * np.exp(-16)
    assert 0.0 < shift < 1.05 * bound
    np.testing.assert_allclose(difference, shift, rtol=0, atol=1e-8)
    q_pi = policy_posterior(G, case["gamma"])
    np.testing.assert_allclose(q_pi, case["q_pi"], rtol=0, atol=1e-8)
    for ours, theirs in zip(
        first_action_marginals(q_pi, policies, model.num_controls),
        case["action_marginals"],
        strict=True,
    ):
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-8)


# --- the exact recursion against the enumerator -------------------------------------------


def search_on(world, rng, absent_state=True, object_B=None, extra_modality=False):
    n = world.num_nodes
    num_object = n + int(absent_state)
    A = [np.eye(n), visibility_likelihood(n, rng.uniform(0.6, 1.0), absent_state)]
    deps = [(0,), (0, 1)]
    C = [np.zeros(n), np.array([rng.uniform(0.2, 3.0), 0.0])]
    if extra_modality:  # a noisy cue about the object that does not depend on location
        cue = rng.dirichlet(np.ones(3), size=num_object).T
        A.append(cue)
        deps.append((1,))
        C.append(rng.normal(size=3))
    B_object = np.eye(num_object)[:, :, None] if object_B is None else object_B
    return GenerativeModel(
        A=A,
        B=[location_transitions(world.adjacency), B_object],
        C=C,
        D=[np.eye(n)[0], np.full(num_object, 1 / num_object)],
        A_dependencies=deps,
    )


def _belief(rng, size):
    weights = rng.dirichlet(np.full(size, rng.choice([0.2, 1.0, 5.0])))
    return weights / weights.sum()


@pytest.mark.parametrize("horizon", [1, 2, 3, 4])
@pytest.mark.parametrize("case_seed", range(5))
def test_recursion_matches_enumerator_on_random_graphs(horizon, case_seed):
    rng = np.random.default_rng(100 * horizon + case_seed)
    world = random_world(int(rng.integers(3, 7)), 0.5, rng)
    model = search_on(world, rng, absent_state=bool(case_seed % 2))
    start = np.eye(world.num_nodes)[rng.integers(world.num_nodes)]
    qs = (start, _belief(rng, model.num_states[1]))
    gamma = float(rng.choice([1.0, 4.0, 16.0]))
    assert recursion_blocker(model, qs) is None
    fast = action_marginals(model, qs, horizon, gamma, method="recursion")[0]
    slow = action_marginals(model, qs, horizon, gamma, method="enumerate")[0]
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-9)
    assert fast.sum() == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("horizon", [1, 2, 3])
def test_recursion_handles_drifting_beliefs_and_several_informative_modalities(horizon):
    rng = np.random.default_rng(7 + horizon)
    world = random_world(5, 0.5, rng)
    drift = rng.dirichlet(np.ones(6) * 3, size=6).T[:, :, None]  # action-independent B
    model = search_on(world, rng, absent_state=True, object_B=drift, extra_modality=True)
    qs = (np.eye(5)[2], _belief(rng, 6))
    assert recursion_blocker(model, qs) is None
    fast = action_marginals(model, qs, horizon, 16.0, method="recursion")[0]
    slow = action_marginals(model, qs, horizon, 16.0, method="enumerate")[0]
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", list(PAPER_SCENARIOS))
def test_recursion_matches_enumerator_on_the_paper_model(name):
    model = scenario_model(PAPER_SCENARIOS[name], paper_world())
    rng = np.random.default_rng(3)
    qs = (np.eye(13)[int(rng.integers(13))], _belief(rng, model.num_states[1]))
    fast = action_marginals(model, qs, 3, 16.0, method="recursion")[0]
    slow = action_marginals(model, qs, 3, 16.0, method="enumerate")[0]
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-9)


def test_recursion_survives_extreme_precision():
    rng = np.random.default_rng(11)
    world = random_world(6, 0.4, rng)
    model = search_on(world, rng)
    qs = (np.eye(6)[0], _belief(rng, 7))
    fast = action_marginals(model, qs, 3, 5000.0, method="recursion")[0]
    slow = action_marginals(model, qs, 3, 5000.0, method="enumerate")[0]
    assert np.all(np.isfinite(fast))
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-9)


def _two_controllable(rng):
    return random_model(rng, [2, 2], [2, 2], [2])


def test_blocker_names_each_condition():
    rng = np.random.default_rng(0)
    assert "exactly one" in recursion_blocker(_two_controllable(rng), [np.ones(2) / 2] * 2)
    noisy = random_model(rng, [3, 2], [3, 1], [2])
    assert "deterministic" in recursion_blocker(noisy, [np.eye(3)[0], np.ones(2) / 2])
    paper = scenario_model(PAPER_SCENARIOS["paper_s1"], paper_world())
    unknown = (np.full(13, 1 / 13), paper.D[1])
    assert "not known" in recursion_blocker(paper, unknown)
    E = np.arange(1.0, 13.0 + 1)
    assert "not uniform" in recursion_blocker(paper, paper.D, E)
    with pytest.raises(ValueError, match="does not apply"):
        action_marginals(paper, unknown, 2, 16.0, method="recursion")


def test_auto_uses_the_recursion_exactly_where_it_applies(monkeypatch):
    paper = scenario_model(PAPER_SCENARIOS["paper_s3"], paper_world())
    expected = action_marginals(paper, paper.D, 3, 16.0, method="enumerate")[0]

    def refuse(*args, **kwargs):
        raise AssertionError("the enumerator ran where the recursion applies")

    with monkeypatch.context() as patch:
        patch.setattr(dispatch, "expected_free_energy", refuse)
        got = action_marginals(paper, paper.D, 3, 16.0)[0]
    np.testing.assert_allclose(got, expected, atol=1e-9)

    unknown = (np.full(13, 1 / 13), paper.D[1])

    def refuse_recursion(*args, **kwargs):
        raise AssertionError("the recursion ran where it does not apply")

    monkeypatch.setattr(dispatch, "plan_rows", refuse_recursion)
    got = action_marginals(paper, unknown, 2, 16.0)[0]
    assert got.sum() == pytest.approx(1.0)


def test_policy_posterior_is_softmax_of_negative_gamma_G():
    G = np.array([1.0, 2.0, 0.5])
    q = policy_posterior(G, 2.0)
    expected = np.exp(-2.0 * G) / np.exp(-2.0 * G).sum()
    np.testing.assert_allclose(q, expected, atol=1e-15)
    E = np.array([0.0, 1.0, 1.0])
    q_e = policy_posterior(G, 2.0, E)
    assert q_e[0] == 0.0 and q_e[2] > q_e[1]
    with pytest.raises(ValueError, match="E must"):
        policy_posterior(G, 1.0, np.array([1.0, -1.0, 1.0]))


def test_deterministic_selection_breaks_ties_by_lowest_index():
    assert select_action(np.array([0.2, 0.4, 0.4]), 16.0, None, deterministic=True) == 1
    assert select_action(np.array([0.5, 0.1, 0.4]), 16.0, None, deterministic=True) == 0


def test_stochastic_selection_follows_softmax_of_alpha_log_marginal():
    marginal = np.array([0.5, 0.3, 0.2, 0.0])
    alpha = 2.0
    expected = marginal**alpha / (marginal**alpha).sum()
    rng = np.random.default_rng(0)
    draws = np.array([select_action(marginal, alpha, rng) for _ in range(20000)])
    frequencies = np.bincount(draws, minlength=4) / draws.size
    # binomial standard error at n = 20000 is < 0.0036; allow about 4 of them
    np.testing.assert_allclose(frequencies, expected, atol=0.015)
    assert frequencies[3] == 0.0
    with pytest.raises(TypeError, match="rng"):
        select_action(marginal, alpha, None)


def test_same_rng_state_gives_the_same_action():
    marginal = np.array([0.25, 0.25, 0.5])
    a = [select_action(marginal, 1.0, np.random.default_rng(5)) for _ in range(3)]
    assert len(set(a)) == 1


def test_bad_arguments_are_rejected():
    paper = scenario_model(PAPER_SCENARIOS["paper_s1"], paper_world())
    with pytest.raises(ValueError, match="horizon"):
        action_marginals(paper, paper.D, 0, 16.0)
    with pytest.raises(ValueError, match="method"):
        action_marginals(paper, paper.D, 1, 16.0, method="fast")
    with pytest.raises(ValueError, match="qs must"):
        action_marginals(paper, (paper.D[0],), 1, 16.0)
    with pytest.raises(ValueError, match="policies must"):
        expected_free_energy(paper, paper.D, np.zeros((3, 2), dtype=int))


def test_recursion_with_a_single_factor_and_no_informative_modality():
    # Only the controllable factor exists, so once it is known nothing is left to learn:
    # the recursion must still run and agree with the enumerator (utility alone decides).
    world = random_world(5, 0.6, np.random.default_rng(4))
    rng = np.random.default_rng(5)
    A = rng.dirichlet(np.ones(3), size=5).T
    model = GenerativeModel(
        A=[A],
        B=[location_transitions(world.adjacency)],
        C=[np.array([1.0, 0.0, -1.0])],
        D=[np.eye(5)[0]],
    )
    for horizon in (1, 2, 3):
        fast = action_marginals(model, model.D, horizon, 4.0, method="recursion")[0]
        slow = action_marginals(model, model.D, horizon, 4.0, method="enumerate")[0]
        np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-9)


def test_batched_recursion_equals_one_agent_at_a_time_and_static_g_broadcasts():
    from social_affect.planning import node_tables, recursive_log_marginals

    model = scenario_model(PAPER_SCENARIOS["paper_s1"], paper_world())
    tables = node_tables(model)
    rng = np.random.default_rng(8)
    beliefs = rng.dirichlet(np.ones(14), size=5)
    current = rng.integers(0, 13, size=5)
    g = tables.node_efe(beliefs)[:, None, :]
    batched = recursive_log_marginals(g, current, tables, 16.0, horizon=3)
    repeated = recursive_log_marginals(np.repeat(g, 3, axis=1), current, tables, 16.0)
    np.testing.assert_allclose(batched, repeated, atol=1e-12)
    for k in range(5):
        qs = (np.eye(13)[current[k]], beliefs[k])
        expected = action_marginals(model, qs, 3, 16.0, method="enumerate")[0]
        np.testing.assert_allclose(np.exp(batched[k]), expected, atol=1e-9)
    with pytest.raises(ValueError, match="steps"):
        recursive_log_marginals(np.repeat(g, 2, axis=1), current, tables, 16.0, horizon=3)


def test_probability_space_and_log_space_recursions_agree():
    from social_affect.planning import node_tables
    from social_affect.planning.recursion import _linear_recursion, _log_recursion

    rng = np.random.default_rng(21)
    world = random_world(7, 0.4, rng)
    drift = rng.dirichlet(np.ones(8) * 2, size=8).T[:, :, None]
    model = search_on(world, rng, object_B=drift)
    tables = node_tables(model)
    beliefs = rng.dirichlet(np.ones(8), size=4)
    g = np.stack([tables.node_efe(np.stack([b] * 3)) for b in beliefs])  # (4, 3, N)
    current = rng.integers(0, 7, size=4)
    gamma, horizon = np.full(4, 16.0), np.array([3, 2, 3, 1])
    linear, failed = _linear_recursion(g, current, tables, gamma, horizon)
    assert not failed.any()
    np.testing.assert_allclose(
        np.log(linear), _log_recursion(g, current, tables, gamma, horizon), atol=1e-10
    )
    # at an extreme precision the probability-space weights underflow: the log path takes over
    _, failed = _linear_recursion(g, current, tables, np.full(4, 1e5), np.full(4, 3))
    assert failed.all()
    assert np.isfinite(_log_recursion(g, current, tables, np.full(4, 1e5), np.full(4, 3))).all()


def test_per_agent_gamma_and_horizon_equal_one_call_per_agent_and_the_enumerator():
    from social_affect.planning import node_tables, recursive_log_marginals

    rng = np.random.default_rng(31)
    world = random_world(6, 0.5, rng)
    model = search_on(world, rng)
    tables = node_tables(model)
    k = 6
    beliefs = rng.dirichlet(np.ones(7), size=k)
    current = rng.integers(0, 6, size=k)
    gamma = np.array([1.0, 16.0, 4.0, 16.0, 2.5, 8.0])
    horizon = np.array([1, 3, 2, 4, 3, 2])
    g = tables.node_efe(beliefs)[:, None, :]
    batched = recursive_log_marginals(g, current, tables, gamma, horizon)
    for i in range(k):
        alone = recursive_log_marginals(
            g[i : i + 1], current[i : i + 1], tables, gamma[i], int(horizon[i])
        )
        np.testing.assert_allclose(batched[i], alone[0], rtol=0, atol=1e-14)
        qs = (np.eye(6)[current[i]], beliefs[i])
        slow = action_marginals(model, qs, int(horizon[i]), float(gamma[i]), method="enumerate")[0]
        np.testing.assert_allclose(np.exp(batched[i]), slow, rtol=0, atol=1e-9)
    # a time-varying g has one step per step of the longest horizon
    drifting = np.repeat(g, 4, axis=1)
    np.testing.assert_allclose(
        recursive_log_marginals(drifting, current, tables, gamma, horizon), batched, atol=1e-14
    )
    with pytest.raises(ValueError, match="gamma"):
        recursive_log_marginals(g, current, tables, gamma[:3], horizon)
    with pytest.raises(ValueError, match="gamma"):
        recursive_log_marginals(g, current, tables, np.where(gamma > 2, gamma, -1.0), horizon)
    with pytest.raises(ValueError, match="horizon"):
        recursive_log_marginals(g, current, tables, gamma, horizon - 1)
    with pytest.raises(ValueError, match="horizon"):
        recursive_log_marginals(g, current, tables, gamma, horizon + 0.5)


def test_only_the_rows_that_underflow_fall_back_to_log_space(monkeypatch):
    from social_affect.planning import node_tables, recursive_log_marginals

    model = scenario_model(PAPER_SCENARIOS["paper_s1"], paper_world())
    tables = node_tables(model)
    rng = np.random.default_rng(41)
    beliefs = rng.dirichlet(np.ones(14), size=5)
    current = rng.integers(0, 13, size=5)
    gamma = np.array([16.0, 1e5, 16.0, 4.0, 3e4])
    g = tables.node_efe(beliefs)[:, None, :]
    seen_rows = []
    original = recursion._log_recursion

    def spy(node_efe, current, tables, gamma, horizon):
        seen_rows.append(gamma.copy())
        return original(node_efe, current, tables, gamma, horizon)

    monkeypatch.setattr(recursion, "_log_recursion", spy)
    batched = recursive_log_marginals(g, current, tables, gamma, 3)
    assert len(seen_rows) == 1
    np.testing.assert_array_equal(seen_rows[0], [1e5, 3e4])
    probabilities = planning.recursive_marginals(g, current, tables, gamma, 3)
    np.testing.assert_allclose(probabilities, np.exp(batched), rtol=0, atol=1e-15)
    assert len(seen_rows) == 2
    for i in range(5):
        qs = (np.eye(13)[current[i]], beliefs[i])
        slow = action_marginals(model, qs, 3, float(gamma[i]), method="enumerate")[0]
        np.testing.assert_allclose(np.exp(batched[i]), slow, rtol=0, atol=1e-9)


def _high_precision_marginal(world, q, detection, preference, gamma, start, horizon):
    """The first-action marginal by enumerating paths in 60-digit decimal arithmetic.

    g(j) = -(H[P(o | j)] - E_q H[P(o | j, x)]) - E[ln P(o | C)] for the paper's visibility
    modality (the location modality adds the same constant everywhere and is left out).
    """
    import decimal
    from decimal import Decimal

    context = decimal.Context(prec=60, Emin=decimal.MIN_EMIN, Emax=decimal.MAX_EMAX)
    with decimal.localcontext(context):
        one, p = Decimal(1), Decimal(detection)
        q = [Decimal(float(x)) for x in q]
        absent = q[-1] if len(q) > world.num_nodes else Decimal(0)
        e = Decimal(preference).exp()
        log_c = ((e / (e + 1)).ln(), (one / (e + 1)).ln())

        def h(x):
            return -sum((y * y.ln() for y in (x, one - x) if y > 0), Decimal(0))

        g = []
        for j in range(world.num_nodes):
            visible = (one - p) * (one - absent) + (2 * p - one) * q[j]
            information_gain = h(visible) - h(p) * (one - absent)
            g.append(-information_gain - (visible * log_c[0] + (one - visible) * log_c[1]))
        low = min(g)
        nxt = move_targets(world.adjacency)
        totals = [Decimal(0)] * world.num_nodes
        for policy in itertools.product(range(world.num_nodes), repeat=horizon):
            node, total = start, Decimal(0)
            for u in policy:
                node = int(nxt[node, u])
                total += g[node] - low
            totals[policy[0]] += (-Decimal(gamma) * total).exp()
        z = sum(totals)
        return np.array([float(t / z) for t in totals])


@pytest.mark.parametrize("name", ["paper_s1", "paper_s5"])
@pytest.mark.parametrize("horizon", [2, 3])
def test_log_path_keeps_its_precision_at_huge_gamma_times_G(name, horizon):
    # C = (1e6, 0), gamma = 1e4: gamma * |G| ~ 1e10, far past where exp underflows. Every row
    # falls back to log space; it must agree with a 60-digit evaluation of the same marginal,
    # and with the enumerator wherever no two actions tie exactly (at exact ties the
    # enumerator's own rounding of G ~ 1e6, times gamma, splits them by ~1e-7).
    from dataclasses import replace

    scenario = PAPER_SCENARIOS[name]
    scenario = replace(scenario, agent=replace(scenario.agent, preference=1e6))
    world = paper_world()
    model = scenario_model(scenario, world)
    rng = np.random.default_rng(horizon)
    cases = [model.D] + [
        (np.eye(13)[rng.integers(13)], rng.dirichlet(np.ones(model.num_states[1])))
        for _ in range(8)
    ]
    for case, qs in enumerate(cases):
        fast = action_marginals(model, qs, horizon, 1e4, method="recursion")[0]
        start = int(np.argmax(qs[0]))
        exact = _high_precision_marginal(world, qs[1], 0.95, 1e6, 1e4, start, horizon)
        np.testing.assert_allclose(fast, exact, rtol=0, atol=1e-12)
        if case > 0:  # random beliefs: no exact ties
            slow = action_marginals(model, qs, horizon, 1e4, method="enumerate")[0]
            np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-9)


# --- the fast paths against the reference paths ---------------------------------------------


def _worlds_and_tables():
    from social_affect.planning import node_tables
    from social_affect.worlds import grid_world, ring_world

    rng = np.random.default_rng(5)
    out = [(paper_world(), node_tables(scenario_model(PAPER_SCENARIOS["paper_s3"], paper_world())))]
    for world in (grid_world(5, 5), ring_world(27)):  # path-tree depths 1 and 2
        out.append((world, node_tables(search_on(world, rng))))
    return out


def test_node_efe_equals_the_enumerators_one_step_efe():
    # the enumerator's per-joint-state tables (EfeTables) on e_j (x) q, minus node_efe, is one
    # constant (the location modality's utility, the same at every node)
    from social_affect.planning import efe_tables, node_tables

    rng = np.random.default_rng(3)
    for world in (paper_world(), random_world(6, 0.5, rng)):
        model = search_on(world, rng, extra_modality=True)
        tables = node_tables(model)
        n, x = model.num_states
        q = rng.dirichlet(np.full(x, 0.5), size=7)
        q[0] = np.eye(x)[2]  # a certain belief: 0 ln 0 terms
        joint = (np.eye(n)[None, :, :, None] * q[:, None, None, :]).reshape(7 * n, n * x)
        reference = efe_tables(model).step_efe(joint).reshape(7, n)
        difference = reference - tables.node_efe(q)
        np.testing.assert_allclose(difference, difference[0, 0], rtol=0, atol=1e-12)
        # and bit for bit the formula as first written (the reference step's traces use it)
        from social_affect.emotion import entropy

        qo = np.einsum("ojx,kx->kjo", tables.likelihood, q)
        first = -(entropy(qo) - q @ tables.outcome_entropy.T) - q @ tables.utility.T
        np.testing.assert_array_equal(tables.node_efe(q), first)


@pytest.mark.parametrize("uniform", [False, True])
def test_fast_recursion_equals_the_log_space_reference(uniform):
    # per-agent gamma and H mixes (and one gamma, one H for all), static and per-step g, one
    # row and many: the probability-space recursion against the exact log-sum-exp one
    rng = np.random.default_rng(17 + uniform)
    for _, tables in _worlds_and_tables():
        n, k = tables.num_states, 24
        current = rng.integers(0, n, size=k)
        gamma = np.full(k, 16.0) if uniform else rng.choice([0.5, 4.0, 16.0, 64.0], size=k)
        horizon = np.full(k, 4) if uniform else rng.integers(1, 7, size=k)
        for steps in (1, int(horizon.max())):
            g = rng.normal(size=(k, steps, n))
            _, marginal, failed = planning.plan_batch(g, current, tables, gamma, horizon)
            assert not failed.any()
            reference = np.exp(recursion._log_recursion(g, current, tables, gamma, horizon))
            np.testing.assert_allclose(marginal, reference, rtol=0, atol=1e-12)
            for i in (0, k - 1):  # one agent alone: the single-row path
                alone = recursion.plan_rows(
                    g[i : i + 1],
                    current[i : i + 1],
                    tables,
                    gamma[i : i + 1],
                    horizon[i : i + 1],
                    planning.Scratch(),
                )[1]
                np.testing.assert_allclose(alone[0], reference[i], rtol=0, atol=1e-12)


def test_batch_underflow_check_finds_the_same_rows_as_per_row_minima():
    # the first pass checks the whole batch (or skips the checks where a bound rules underflow
    # out); it must give bit for bit the values, and the failed rows, of per-row tracking
    rng = np.random.default_rng(23)
    for _, tables in _worlds_and_tables():
        n, k = tables.num_states, 16
        current = rng.integers(0, n, size=k)
        horizon = rng.integers(1, 6, size=k)
        g = rng.normal(size=(k, 1, n))
        # gamma 4: the bound holds; 64: it does not, yet nothing underflows; the mix underflows
        for gamma in (np.full(k, 4.0), np.full(k, 64.0), rng.choice([4.0, 300.0, 1e5], size=k)):
            args = (g, current, tables, gamma, horizon, planning.Scratch())
            with np.errstate(invalid="ignore", divide="ignore", under="ignore"):
                values, failed = recursion._linear_recursion_core(*args)
                rows, lowest = recursion._recursion_pass(*args, True)
            np.testing.assert_array_equal(failed, ~(lowest > 0.0))
            np.testing.assert_array_equal(values[~failed], rows[~failed])
        assert failed.any() and not failed.all()  # the mixed gammas exercised both passes


@pytest.mark.parametrize("horizon", [1, 2, 3])
def test_recursion_marginal_equals_the_enumerator(horizon):
    from social_affect.planning.dispatch import recursion_marginal

    rng = np.random.default_rng(31 + horizon)
    model = scenario_model(PAPER_SCENARIOS["paper_s3"], paper_world())
    for gamma in (0.5, 4.0, 16.0, 64.0) if horizon < 3 else (64.0,):  # H = 3: 2,197 policies
        qs = (np.eye(13)[rng.integers(13)], _belief(rng, 14))
        fast = recursion_marginal(model, qs, horizon, gamma)
        slow = action_marginals(model, qs, horizon, gamma, method="enumerate")[0]
        np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12)
    unknown = (np.full(13, 1 / 13), model.D[1])
    assert recursion_marginal(model, unknown, horizon, 16.0) is None


def test_short_axis_reductions_give_numpys_bits():
    # the recursion's column-loop min and sum must be bit for bit numpy's reductions (the
    # population's traces depend on the marginal's last bits through the draw)
    rng = np.random.default_rng(6)
    for shape in [(1000, 5), (7, 3, 4), (100, 1, 13), (50, 25, 5), (3, 7), (10, 1), (4, 40)]:
        x = rng.normal(size=shape) * rng.choice([1e-8, 1.0, 1e8], size=shape)
        np.testing.assert_array_equal(recursion.last_axis_min(x), x.min(axis=-1))
        np.testing.assert_array_equal(recursion.last_axis_sum(x), x.sum(axis=-1))
    x = rng.normal(size=(100, 25, 5))[:, ::2]  # a strided view
    np.testing.assert_array_equal(recursion.last_axis_sum(x), x.sum(axis=-1))
    x[3, 0, 4] = np.nan
    np.testing.assert_array_equal(recursion.last_axis_min(x), x.min(axis=-1))


def test_draw_control_is_cumsum_and_searchsorted():
    # the draw in Python (accumulate, bisect) against the numpy formulation it replaced
    from social_affect.planning.selection import draw_control

    rng = np.random.default_rng(12)
    for _ in range(300):
        marginal = rng.dirichlet(np.full(int(rng.integers(1, 30)), rng.choice([0.1, 1.0])))
        alpha, draw = float(rng.choice([0.5, 1.0, 16.0])), float(rng.random())
        cdf = np.cumsum((marginal / marginal.max()) ** alpha)
        expected = min(np.searchsorted(cdf, draw * cdf[-1], side="right"), cdf.size - 1)
        assert draw_control(marginal, alpha, draw) == expected
    assert draw_control(np.array([0.5, 0.5]), 1.0, 0.5) == 1  # exactly on the step: "right"
