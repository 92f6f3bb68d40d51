"""Metrics computed a block of steps at a time equal the one-block computation bit for bit."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from bench_metrics import bench

from social_affect import metrics as M
from social_affect.metrics import correlation, influence, mixing

AGENTS, STEPS, SIDE = 30, 25, 4


@pytest.fixture(scope="module")
def world():
    return bench.synthetic_traces(AGENTS, STEPS, SIDE), bench.grid_edges(SIDE)


@pytest.mark.parametrize("chunk", [1, 7, 40, 113])
def test_assortativity_in_blocks_equals_one_block(world, monkeypatch, chunk):
    traces, edges = world
    monkeypatch.setattr(mixing, "CHUNK", 10**9)
    whole = M.assortativity(traces, edges=edges)
    monkeypatch.setattr(mixing, "CHUNK", chunk)  # blocks of one step up to a few steps
    blocks = M.assortativity(traces, edges=edges)
    pd.testing.assert_frame_equal(blocks, whole, check_exact=True)
    assert blocks.attrs == whole.attrs
    assert np.isfinite(whole["assortativity"]).sum() > STEPS // 2  # not a table of NaN


def test_blocks_cover_two_runs_of_unequal_length(monkeypatch):
    """Steps of several runs (each its own block boundary) and a step of a lone agent."""
    traces, edges = bench.synthetic_traces(12, 9, 3, seed=3), bench.grid_edges(3)
    other = bench.synthetic_traces(5, 4, 3, seed=4).assign(run_id="bench-contagion-seed1")
    both = pd.concat([traces, other], ignore_index=True)
    monkeypatch.setattr(mixing, "CHUNK", 10**9)
    whole = M.assortativity(both, edges=edges)
    monkeypatch.setattr(mixing, "CHUNK", 3)
    pd.testing.assert_frame_equal(M.assortativity(both, edges=edges), whole, check_exact=True)
    assert len(whole) == 9 + 4


@pytest.mark.parametrize(("agents", "steps", "side"), [(30, 25, 4), (150, 3, 12)])
def test_seen_pairs_in_blocks_equal_one_block(monkeypatch, agents, steps, side):
    """Dense counts (many entries per pair) and sparse keys (few entries, many agents)."""
    traces = bench.synthetic_traces(agents, steps, side, seed=1)
    lengths = traces["seen_agents"].list.len().to_numpy()
    assert lengths.sum() > 20
    monkeypatch.setattr(correlation, "BLOCK", 10**9)
    whole = M.cross_correlation(traces, max_lag=2, max_pairs=1000)
    monkeypatch.setattr(correlation, "BLOCK", 7)  # blocks of a row or two
    blocks = M.cross_correlation(traces, max_lag=2, max_pairs=1000)
    pd.testing.assert_frame_equal(blocks, whole, check_exact=True)
    assert whole["sightings"].sum() > 0


def test_reused_metrics_share_one_result_however_called(world, monkeypatch):
    """Positional, by name or by default: one computation inside shared_index."""
    traces, _ = world
    calls = []
    original = correlation._pearson

    def counting(x, y):
        calls.append(1)
        return original(x, y)

    monkeypatch.setattr(correlation, "_pearson", counting)
    with M.shared_index():
        first = M.cross_correlation(traces)
        again = M.cross_correlation(traces, M.MAX_LAG, max_pairs=M.MAX_PAIRS)
        M.lead_lag(traces)  # calls cross_correlation(traces, max_lag, max_pairs, variables)
        other = M.cross_correlation(traces, max_lag=2)
    lags = 2 * M.MAX_LAG + 1
    assert len(calls) == 2 * lags + 2 * 5  # valence and arousal: all lags once, then 5 lags
    pd.testing.assert_frame_equal(first, again, check_exact=True)
    assert set(other["lag"]) == {-2, -1, 0, 1, 2}


@pytest.mark.parametrize("unscored", [0.0, 0.3])
def test_run_sums_in_blocks_equal_one_bincount(monkeypatch, unscored):
    """empathic_accuracy a block at a time: runs interleaved, some entries without ToM."""
    traces = bench.two_conditions(bench.synthetic_traces(40, 20, 4, seed=2), 40)
    traces = traces.sample(frac=1.0, random_state=5).reset_index(drop=True)  # runs mixed
    flat = traces["seen_label_prob"].list.flatten().to_numpy().copy()
    rng = np.random.default_rng(0)
    flat[rng.random(len(flat)) < unscored] = np.nan
    lengths = traces["seen_label_prob"].list.len().to_numpy()
    traces["seen_label_prob"] = bench._arrow_lists(flat, lengths)
    monkeypatch.setattr(influence, "BLOCK", 10**9)
    whole = M.empathic_accuracy(traces)
    monkeypatch.setattr(influence, "BLOCK", 3)
    blocks = M.empathic_accuracy(traces)
    pd.testing.assert_frame_equal(blocks, whole, check_exact=True)
    scored = np.isfinite(flat)
    assert whole["labels_scored"].sum() == scored.sum()
    # the plain reference: one bincount over every scored entry
    run = pd.factorize(traces["run_id"])[0]
    codes = np.repeat(run, lengths)[scored]
    plain = np.bincount(codes, weights=np.log(flat[scored])) / np.bincount(codes)
    order = pd.factorize(traces["run_id"])[1]
    got = whole.set_index("run_id").loc[list(order), "log_score"].to_numpy()
    np.testing.assert_array_equal(got, plain)
