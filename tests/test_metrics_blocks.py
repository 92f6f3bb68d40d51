"""Metrics computed a block of steps at a time equal the one-block computation bit for bit."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from social_affect import metrics as M
from social_affect.metrics import mixing

_SPEC = importlib.util.spec_from_file_location(
    "bench_metrics", Path(__file__).parents[1] / "benchmarks" / "metrics.py"
)
bench = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(bench)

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
