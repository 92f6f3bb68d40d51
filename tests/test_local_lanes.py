"""The local recursion's kernels by current node (planning.local_lanes) against the row
kernels (planning.local_kernels): the same operations per row, so the same bits."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from local_graphs import KERNEL_TABLES

from social_affect.planning import local as local_module
from social_affect.planning.local import (
    LocalStep,
    build_layout,
    local_expectation,
    local_expectation_rows,
    local_plan,
    local_plan_rows,
)

_TABLES = KERNEL_TABLES


def _crowded_case(name: str, seed: int, count: int = 90, longest: int = 4):
    """Rows crowded on a few nodes (groups of one to dozens), each row's g repeating a few
    values (as a belief's do), precisions and horizons mixed."""
    tables = _TABLES[name]()
    layout = build_layout(tables.successors, tables.successor_counts, longest, tables.num_states)
    rng = np.random.default_rng(seed)
    crowded = rng.choice(tables.num_states, size=3, replace=False)
    current = (
        np.where(
            rng.random(count) < 0.7, rng.choice(crowded, size=count), rng.integers(0, 10**6, count)
        )
        % tables.num_states
    )
    step = LocalStep(layout, current, tables.successor_counts, tables.log_largest_row_sum)
    levels = rng.normal(size=(count, 3)) * 0.7
    picks = rng.integers(0, 3, size=(count, tables.num_states))
    g = step.gather(np.take_along_axis(levels, picks, axis=1))
    g[::5] += rng.normal(size=g[::5].shape) * 1e-3  # and some rows of distinct values
    gamma = rng.choice([0.3, 1.0, 4.0, 16.0], size=count)
    horizon = rng.integers(1, longest + 1, size=count)
    horizon[0] = longest
    return step, g, gamma, horizon


def _assert_same_bits(g, step, gamma, horizon):
    for lanes, rows, batch in (
        (local_plan, local_plan_rows, g),
        (local_expectation, local_expectation_rows, np.stack([g, 1.7 * g + 0.4])),
    ):
        got, expected = lanes(batch, step, gamma, horizon), rows(batch, step, gamma, horizon)
        for a, b in zip(got, expected, strict=True):
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name", sorted(_TABLES))
@pytest.mark.parametrize("mode", ["plain", "rescaled", "tracked"])
def test_the_lanes_equal_the_row_kernels_bit_for_bit(monkeypatch, name, mode):
    if mode == "rescaled":
        monkeypatch.setattr(local_module, "_SAFE_LOG_SCALE", 0.0)
    if mode == "tracked":  # the batch is never safe: every row's smallest Z is tested
        monkeypatch.setattr(local_module, "_SAFE_LOG_FLOOR", 1.0)
    step, g, gamma, horizon = _crowded_case(name, seed=len(name) * 7 + len(mode))
    assert np.bincount(step.current).max() >= 10  # some group is wide
    _assert_same_bits(g, step, gamma, horizon)


@pytest.mark.parametrize("rescale", [600.0, 0.0])
def test_underflow_and_nan_rows_fail_as_in_the_row_kernels(monkeypatch, rescale):
    monkeypatch.setattr(local_module, "_SAFE_LOG_SCALE", rescale)
    step, g, gamma, horizon = _crowded_case("grid", seed=11, count=40)
    gamma[[1, 4, 7]] = 1e4  # exp(-gamma (g - min g)) underflows to 0 away from the best node
    g[[1, 4, 7]] *= 100.0
    g[9, 2] = np.nan
    _, plan_failed = local_plan(g, step, gamma, horizon)
    assert plan_failed[[1, 4, 7, 9]].any() and not plan_failed[[0, 2, 3]].any()
    _assert_same_bits(g, step, gamma, horizon)


def test_one_unsafe_row_makes_the_whole_batch_tested():
    # the safe test is over the batch: a row of another node that could underflow turns the
    # underflow test on for every row, as the row kernels (and their numpy references) do
    step, g, gamma, horizon = _crowded_case("random", seed=4, count=30)
    gamma[5] = 60.0
    g[5] *= 20.0
    _assert_same_bits(g, step, gamma, horizon)


def test_groups_are_the_rows_by_current_node():
    step, *_ = _crowded_case("ring", seed=2, count=25)
    order, starts = step.groups
    assert sorted(order) == list(range(25))
    nodes = step.current[order]
    assert (np.diff(nodes) >= 0).all()
    for a, b in itertools.pairwise(starts):
        assert b > a and (nodes[a:b] == nodes[a]).all() and (np.diff(order[a:b]) > 0).all()
    assert starts[-1] == 25 and len(starts) == np.unique(step.current).size + 1
