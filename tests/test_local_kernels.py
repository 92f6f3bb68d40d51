"""The row-by-row kernels of the local recursion (planning.local_kernels) against the numpy
references they replace: plan, q_pi · G, the per-node EFE on the union, spread and draw."""

from __future__ import annotations

import numpy as np
import pytest
from local_graphs import KERNEL_TABLES

from social_affect.planning import Scratch, local_kernels
from social_affect.planning import local as local_module
from social_affect.planning.local import (
    LocalStep,
    build_layout,
    local_expectation,
    local_expectation_numpy,
    local_plan,
    local_plan_numpy,
)
from social_affect.population.acting import _draw_numpy, local_node_efe, local_node_efe_numpy

_TABLES = KERNEL_TABLES


def _case(name: str, seed: int, count: int = 60, longest: int = 4):
    tables = _TABLES[name]()
    layout = build_layout(tables.successors, tables.successor_counts, longest, tables.num_states)
    rng = np.random.default_rng(seed)
    current = rng.integers(tables.num_states, size=count)
    step = LocalStep(layout, current, tables.successor_counts, tables.log_largest_row_sum)
    g = step.gather(rng.normal(size=(count, tables.num_states)) * 0.7)
    gamma = rng.choice([0.3, 1.0, 4.0, 16.0], size=count)
    horizon = rng.integers(1, longest + 1, size=count)
    horizon[0] = longest
    return tables, step, g, gamma, horizon


def _assert_plans_equal(g, step, gamma, horizon):
    values, failed = local_plan(g, step, gamma, horizon)
    ref_values, ref_failed = local_plan_numpy(g, step, gamma, horizon)
    np.testing.assert_array_equal(failed, ref_failed)
    ok = ~failed
    np.testing.assert_allclose(values[ok], ref_values[ok], rtol=0, atol=1e-12)
    pair = np.stack([g, 1.7 * g + 0.4])
    mean, failed = local_expectation(pair, step, gamma, horizon)
    ref_mean, ref_failed = local_expectation_numpy(pair, step, gamma, horizon)
    np.testing.assert_array_equal(failed, ref_failed)
    ok = ~failed
    np.testing.assert_allclose(mean[ok], ref_mean[ok], rtol=1e-12, atol=1e-12)
    return failed


@pytest.mark.parametrize("name", sorted(_TABLES))
@pytest.mark.parametrize("mode", ["plain", "rescaled", "tracked"])
def test_the_kernels_equal_the_numpy_recursion(monkeypatch, name, mode):
    # rescaled: Z divided by its largest entry at every level; tracked: the underflow test on
    # (no row underflows here, so none may be reported)
    if mode == "rescaled":
        monkeypatch.setattr(local_module, "_SAFE_LOG_SCALE", 0.0)
    if mode == "tracked":
        monkeypatch.setattr(local_module, "_SAFE_LOG_FLOOR", 1.0)
    _, step, g, gamma, horizon = _case(name, seed=len(name) + len(mode))
    failed = _assert_plans_equal(g, step, gamma, horizon)
    assert not failed.any()


@pytest.mark.parametrize("rescale", [600.0, 0.0])
def test_rows_that_underflow_fail_in_both(monkeypatch, rescale):
    monkeypatch.setattr(local_module, "_SAFE_LOG_SCALE", rescale)
    _, step, g, gamma, horizon = _case("grid", seed=5, count=12)
    gamma[[1, 4, 7]] = 1e4  # exp(-gamma (g - min g)) underflows to 0 away from the best node
    g[[1, 4, 7]] *= 100.0
    failed = _assert_plans_equal(g, step, gamma, horizon)
    assert failed[:, [1, 4, 7]].any() and not failed[:, [0, 2, 3]].any()
    _, plan_failed = local_plan(g, step, gamma, horizon)
    assert plan_failed[[1, 4, 7]].any() and not plan_failed[[0, 2, 3]].any()


def test_one_row_and_zero_rows():
    tables, step, g, gamma, horizon = _case("random", seed=2, count=1)
    _assert_plans_equal(g, step, gamma, horizon)
    empty = LocalStep(
        step.layout, np.zeros(0, dtype=np.int64), tables.successor_counts, 0.0
    )  # fmt: skip
    values, failed = local_plan(np.zeros((0, g.shape[1])), empty, gamma[:0], horizon[:0])
    assert values.shape == (0, tables.successors.shape[1]) and failed.shape == (0,)
    mean, failed = local_expectation(np.zeros((2, 0, g.shape[1])), empty, gamma[:0], horizon[:0])
    assert mean.shape == failed.shape == (2, 0)


@pytest.mark.parametrize("p", [0.85, 1.0])
def test_the_node_efe_kernel_equals_numpy(p):
    tables, step, _, _, _ = _case("grid", seed=9, count=30)
    rng = np.random.default_rng(1)
    belief = rng.dirichlet(np.full(tables.num_states + 1, 0.5), size=30)
    belief[3, : tables.num_states] = 0.0  # all mass on "absent": the guarded logs
    belief[3, -1] = 1.0
    log_c = np.array([-0.2, -3.1])
    kernel = local_node_efe(belief, step, p, log_c)
    reference = local_node_efe_numpy(belief, step, p, log_c)
    np.testing.assert_allclose(kernel, reference, rtol=0, atol=1e-12)


def test_spread_and_draw_equal_numpy():
    tables = _TABLES["grid"]()
    rng = np.random.default_rng(3)
    count, width = 200, tables.successors.shape[1]
    current = rng.integers(tables.num_states, size=count)
    values = rng.random((count, width)) + 1e-3
    values[::7, 2] = values[::7, 0]  # ties
    alpha = rng.choice([1.0, 2.0, 0.5, 16.0, 3.3], size=count)
    draws = rng.random(count)
    spread = np.empty((count, tables.next_state.shape[1]))
    local_kernels.spread_rows(values, current, tables.successor_slot, spread)
    np.testing.assert_array_equal(spread, tables.spread_over_controls(values, current))
    action = np.full(count, -1, dtype=np.int64)
    rows = np.flatnonzero(rng.random(count) < 0.8)
    local_kernels.draw_rows(values, current, tables.successor_slot, alpha, draws, rows, action)
    expected = _draw_numpy(
        values[rows], current[rows], tables, alpha[rows], draws[rows], Scratch()
    )  # fmt: skip
    np.testing.assert_array_equal(action[rows], expected)
    assert (np.delete(action, rows) == -1).all()  # rows not listed are left alone
