"""The fused single-agent recursion (social_affect.planning.fused) against the numpy ones."""

from __future__ import annotations

import numpy as np
import pytest

from social_affect.emotion import log_softmax
from social_affect.model import GenerativeModel, visibility_likelihood
from social_affect.planning import Scratch, node_tables
from social_affect.planning.dispatch import recursion_marginal
from social_affect.planning.fused import FUSED_MAX_NODES, fused_tables
from social_affect.planning.recursion import _log_recursion, plan_rows
from social_affect.scenarios import PAPER_SCENARIOS, scenario_model
from social_affect.worlds import grid_world, location_transitions, paper_world, ring_world


def _search_model(world, detection=0.8, object_B=None, extra_modality=False):
    n = world.num_nodes
    A = [np.eye(n), visibility_likelihood(n, detection, True)]
    deps = [(0,), (0, 1)]
    C = [np.zeros(n), np.array([1.5, 0.0])]
    if extra_modality:  # a noisy cue about the object: three outcomes, no location
        A.append(np.random.default_rng(0).dirichlet(np.ones(3), size=n + 1).T)
        deps.append((1,))
        C.append(np.array([0.3, -0.2, 0.0]))
    return GenerativeModel(
        A=A,
        B=[
            location_transitions(world.adjacency),
            np.eye(n + 1)[:, :, None] if object_B is None else object_B,
        ],
        C=[log_softmax(c) for c in C],
        D=[np.eye(n)[0], np.full(n + 1, 1 / (n + 1))],
        A_dependencies=deps,
    )


MODELS = {
    "paper": lambda: scenario_model(PAPER_SCENARIOS["paper_s3"], paper_world()),
    "grid3x3": lambda: _search_model(grid_world(3, 3), 0.9),
    "ring8": lambda: _search_model(ring_world(8), 0.7, extra_modality=True),
    "grid10x10": lambda: _search_model(grid_world(10, 10), 0.8),  # past the old 64-node limit
}


def _beliefs(rng, size):
    """Object beliefs from spread to nearly certain, with exact zeros among them."""
    yield np.full(size, 1 / size)
    for concentration in (0.05, 1.0, 20.0):
        yield rng.dirichlet(np.full(size, concentration))
    nearly = np.full(size, 1e-13)
    nearly[rng.integers(size)] = 1.0 - (size - 1) * 1e-13
    yield nearly
    yield np.eye(size)[rng.integers(size)]  # certain: zeros in Q(o | j)


def _numpy_marginal(model, q_other, current, gamma, horizon):
    tables = node_tables(model)
    g = tables.node_efe(q_other[None])[:, None, :]
    rows = plan_rows(
        g, np.array([current]), tables, np.array([float(gamma)]), np.array([horizon]), Scratch()
    )
    return rows[1][0], g


@pytest.mark.parametrize("name", sorted(MODELS))
def test_fused_recursion_equals_the_numpy_and_log_space_recursions(name):
    model = MODELS[name]()
    fused, tables = fused_tables(model), node_tables(model)
    assert fused is not None
    rng = np.random.default_rng(len(name))
    n, fused_runs = tables.num_states, 0
    for horizon in (1, 2, 3, 4):
        for q in _beliefs(rng, model.num_states[1]):
            current = int(rng.integers(n))
            for gamma in (0.25, 1.0, 4.0, 16.0, 64.0):
                got = fused.marginal(q, current, gamma, horizon)
                if got is None:  # only where the probability space could underflow
                    continue
                fused_runs += 1
                want, g = _numpy_marginal(model, q, current, gamma, horizon)
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
                exact = np.exp(
                    _log_recursion(
                        g, np.array([current]), tables, np.array([gamma]), np.array([horizon])
                    )[0]
                )
                np.testing.assert_allclose(got, exact, rtol=1e-12, atol=0)
                assert sum(got) == pytest.approx(1.0, abs=1e-14)
    assert fused_runs >= 100  # the fused path ran, not only its fallback


@pytest.mark.parametrize("name", sorted(MODELS))
def test_fused_node_efe_equals_the_tables(name):
    model = MODELS[name]()
    fused, tables = fused_tables(model), node_tables(model)
    for q in _beliefs(np.random.default_rng(3), model.num_states[1]):
        want = tables.node_efe(q[None])[0]
        np.testing.assert_allclose(fused.node_efe(q), want, rtol=1e-13, atol=1e-14)


def test_fused_recursion_falls_back_where_it_could_underflow():
    model = MODELS["paper"]()
    fused, tables = fused_tables(model), node_tables(model)
    q = np.random.default_rng(5).dirichlet(np.ones(14))
    g = np.array(fused.node_efe(q))
    spread = g.max() - g.min()
    for horizon in (1, 4):
        edge = 700.0 / (horizon * spread)  # the bound of the fused path's weights
        for gamma, taken in ((0.99 * edge, True), (1.01 * edge, False), (1e6, False)):
            got = fused.marginal(q, 0, gamma, horizon)
            assert (got is not None) == taken
            exact = np.exp(
                _log_recursion(
                    g[None, None], np.array([0]), tables, np.array([gamma]), np.array([horizon])
                )[0]
            )
            qs = (np.eye(13)[0], q)  # the dispatcher: fused where safe, else numpy or log space
            np.testing.assert_allclose(
                recursion_marginal(model, qs, horizon, gamma), exact, rtol=1e-11, atol=1e-300
            )
            if taken:
                np.testing.assert_allclose(got, exact, rtol=1e-11, atol=0)


def test_the_single_agent_step_plans_with_the_fused_path():
    model = MODELS["paper"]()
    q = np.random.default_rng(8).dirichlet(np.ones(14))
    fused = fused_tables(model).marginal(q, 3, 16.0, 4)
    np.testing.assert_array_equal(recursion_marginal(model, (np.eye(13)[3], q), 4, 16.0), fused)


def test_fused_tables_only_for_small_models_with_static_others(monkeypatch):
    from social_affect.planning import fused as fused_module

    assert FUSED_MAX_NODES >= 100  # the 10 x 10 grid plans by the kernel
    assert fused_tables(_search_model(grid_world(10, 10))) is not None
    monkeypatch.setattr(fused_module, "FUSED_MAX_NODES", 8)
    assert fused_tables(_search_model(grid_world(3, 3))) is None  # 9 > 8 nodes
    assert fused_tables(_search_model(grid_world(2, 4))) is not None
    n = 8
    drifting = np.full((n + 1, n + 1, 1), 0.1 / n)
    for i in range(n + 1):
        drifting[i, i, 0] = 0.9
    drifting /= drifting.sum(axis=0, keepdims=True)
    assert fused_tables(_search_model(ring_world(n), object_B=drifting)) is None
    assert fused_tables(_search_model(ring_world(n))) is not None
