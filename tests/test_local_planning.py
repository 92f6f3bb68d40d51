"""The recursion on each agent's nodes within H moves (planning.local) against the dense one."""

from __future__ import annotations

import numpy as np
import pytest
from local_graphs import ring_without_stay
from reference_walk import walk_against_reference

from social_affect.planning import (
    enumerate_policies,
    expected_free_energy,
    expected_policy_efe,
    node_tables,
    plan_batch,
    policy_posterior,
)
from social_affect.planning.local import (
    LocalStep,
    build_layout,
    local_expectation,
    local_plan,
)
from social_affect.population import build_population
from social_affect.population.acting import local_step
from social_affect.scenarios import search_model
from social_affect.spec import AgentSpec, Prior
from social_affect.worlds import grid_world, random_world


def _tables():
    grid = node_tables(search_model(grid_world(6, 6), AgentSpec()))
    rand = node_tables(search_model(random_world(15, 0.2, np.random.default_rng(3)), AgentSpec()))
    return {"grid": grid, "random": rand, "ring": ring_without_stay(12)}


def _reachable(counts: np.ndarray, start: int, moves: int) -> set[int]:
    here = {start}
    for _ in range(moves):
        here = {int(j) for i in here for j in np.flatnonzero(counts[i])}
    return here


@pytest.mark.parametrize("name", ["grid", "random", "ring"])
def test_the_layout_holds_every_reachable_set_and_each_successor_count(name):
    tables = _tables()[name]
    horizon, n = 3, tables.num_states
    counts = tables.transition_counts
    layout = build_layout(tables.successors, tables.successor_counts, horizon, n)
    # on a ring that must move, R_2(c) = {c - 2, c, c + 2} is no prefix of the union
    assert any(pos is not None for pos in layout.positions) == (name == "ring")
    for c in range(n):
        levels = [_reachable(counts, c, moves) for moves in range(1, horizon + 1)]
        assert set(layout.union[c].tolist()) == set().union(*levels)
        nodes_at = []
        for level in range(1, horizon + 1):
            pos = layout.positions[level - 1]
            cols = np.arange(layout.sizes[level - 1]) if pos is None else pos[c]
            nodes = layout.union[c][cols][: len(levels[level - 1])]
            assert set(nodes.tolist()) == levels[level - 1]
            nodes_at.append(nodes)
        # sum_d counts[d, c, m] * [successor column] rebuilds T between consecutive levels
        for level in range(1, horizon):
            rebuilt = np.zeros((n, n))
            for d in range(tables.successors.shape[1]):
                for m, i in enumerate(nodes_at[level - 1]):
                    j = nodes_at[level][layout.successors[level - 1][d, c, m]]
                    rebuilt[i, j] += layout.counts[level - 1][d, c, m]
            rows = sorted(levels[level - 1])
            np.testing.assert_array_equal(rebuilt[rows], counts[rows])
        assert set(nodes_at[0][layout.first[c]].tolist()) == levels[0]


def test_a_graph_whose_sets_are_too_large_gets_no_layout(monkeypatch):
    from social_affect.planning import local

    tables = node_tables(search_model(grid_world(4, 4), AgentSpec()))
    assert tables.local_layout(1) is not None  # 5 of 16 nodes
    assert tables.local_layout(2) is None  # 13 of 16 nodes: the dense recursion is cheaper
    args = (tables.successors, tables.successor_counts, 2, 16)
    assert local.build_layout(*args) is not None
    monkeypatch.setattr(local, "_BUILD_LIMIT", 16 * 5 * 5 - 1)  # level 2 needs 16 x 5 x 5
    assert local.build_layout(*args) is None


def _batch(tables, rng, count=40, longest=4):
    g = rng.normal(size=(count, tables.num_states)) * 0.7
    current = rng.integers(tables.num_states, size=count)
    gamma = rng.choice([0.3, 1.0, 4.0, 16.0], size=count)
    horizon = rng.integers(1, longest + 1, size=count)
    horizon[0] = longest
    return g, current, gamma, horizon


@pytest.mark.parametrize("name", ["grid", "random", "ring"])
def test_the_local_plan_and_q_pi_dot_g_equal_the_dense_recursion(name):
    tables = _tables()[name]
    rng = np.random.default_rng(len(name))
    g, current, gamma, horizon = _batch(tables, rng)
    layout = build_layout(tables.successors, tables.successor_counts, 4, tables.num_states)
    step = LocalStep(layout, current, tables.successor_counts, tables.log_largest_row_sum)
    g_local = step.gather(g)
    values, failed = local_plan(g_local, step, gamma, horizon)
    dense, _, dense_failed = plan_batch(g[:, None, :], current, tables, gamma, horizon)
    assert not failed.any() and not dense_failed.any()
    np.testing.assert_allclose(values, dense, rtol=0, atol=1e-12)
    pair = np.stack([g_local, 2.0 * g_local + 1.0])
    mean, failed = local_expectation(pair, step, gamma, horizon)
    assert not failed.any()
    for r, full in enumerate((g, 2.0 * g + 1.0)):
        expected = expected_policy_efe(full[:, None, :], current, tables, gamma, horizon)
        np.testing.assert_allclose(mean[r], expected, rtol=1e-12, atol=0)


def test_local_q_pi_dot_g_equals_the_enumerator():
    world = grid_world(5, 5)
    model = search_model(world, AgentSpec())
    tables = node_tables(model)
    rng = np.random.default_rng(0)
    layout = build_layout(tables.successors, tables.successor_counts, 2, tables.num_states)
    for horizon in (1, 2):
        policies = enumerate_policies(model.num_controls, horizon)
        for node in (0, 7, 12):
            q = rng.dirichlet(np.ones(model.num_states[1]))
            qs = [np.eye(25)[node], q]
            G = expected_free_energy(model, qs, policies)
            g = tables.node_efe(q[None])
            step = LocalStep(
                layout, np.array([node]), tables.successor_counts, tables.log_largest_row_sum
            )
            for gamma in (0.5, 4.0):
                mean, failed = local_expectation(
                    step.gather(g)[None], step, np.array([gamma]), np.array([horizon])
                )
                assert not failed.any()
                assert abs(mean[0, 0] - policy_posterior(G, gamma) @ G) < 1e-9


def test_rows_whose_weights_underflow_are_reported():
    tables = _tables()["grid"]
    rng = np.random.default_rng(4)
    g, current, gamma, horizon = _batch(tables, rng, count=6)
    gamma[[1, 4]] = 1e4  # exp(-gamma (g - min g)) underflows to 0 at every other node
    g[1] *= 100.0
    g[4] *= 100.0
    layout = build_layout(tables.successors, tables.successor_counts, 4, tables.num_states)
    step = LocalStep(layout, current, tables.successor_counts, tables.log_largest_row_sum)
    _, failed = local_plan(step.gather(g), step, gamma, horizon)
    _, dense_failed = plan_batch(g[:, None, :], current, tables, gamma, horizon)[1:]
    np.testing.assert_array_equal(failed, dense_failed)
    assert failed[[1, 4]].any()


def test_the_population_step_on_a_grid_plans_locally_and_equals_the_reference():
    # 8x8 grid: H <= 3 reaches at most 25 of 64 nodes, so the population plans on those;
    # gamma_max 5000 makes some steps underflow there (recomputed on the full EFE)
    world = grid_world(8, 8)
    agents = [
        AgentSpec(precision="affective_charge", precision_rate=0.3, horizon=3),
        AgentSpec(precision="affective_charge", precision_rate=2.0, horizon=2, gamma_max=5000.0),
        AgentSpec(precision="valence", precision_rate=0.5, contagion=0.5, horizon=3),
        AgentSpec(precision="fixed", horizon=1, gamma=3000.0),
        AgentSpec(
            prior=Prior(kind="remembered", remembered=9),
            precision="affective_charge",
            horizon=3,
            selection="deterministic",
        ),
    ]
    pop = build_population(world, agents)
    assert local_step(pop.groups[0], np.zeros(len(agents), dtype=np.int64)) is not None
    charged = 0
    for _, i, batched, ref in walk_against_reference(world, agents, [0, 9, 27, 63, 36], 8, 2, 9):
        assert abs(batched.gamma[i] - ref.gamma) < 1e-12
        np.testing.assert_allclose(
            batched.affective_charge[i], ref.affective_charge, rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(batched.marginal[i], ref.marginal, rtol=0, atol=1e-12)
        assert batched.action[i] == ref.action
        charged += int(abs(ref.affective_charge) > 1e-6)
    assert charged > 5
