"""Metrics inside ``shared_index()`` (one index, columns and per-step results per table)
equal the plain calls exactly, on both list layouts, and callers cannot change the memo."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from bench_metrics import bench

from social_affect import metrics as M

AGENTS, STEPS, SIDE = 24, 40, 5


@pytest.fixture(scope="module")
def tables():
    """(traces, relabelled two-condition traces, edges) per list layout."""
    edges = bench.grid_edges(SIDE)
    out = {}
    for layout in ("objects", "arrow"):
        traces = bench.synthetic_traces(AGENTS, STEPS, SIDE, object_lists=layout == "objects")
        out[layout] = traces, bench.two_conditions(traces, AGENTS), edges
    return out


def _calls():
    calls = [(name, metric) for name, metric in M.METRICS.items()]
    return [*calls, ("step_metrics", M.step_metrics)]


def _each(traces, relabelled, edges) -> dict[str, pd.DataFrame]:
    return {
        name: function(relabelled if name in bench.PAIRED else traces, edges=edges)
        for name, function in _calls()
    }


def _same(a: pd.DataFrame, b: pd.DataFrame, name: str) -> None:
    pd.testing.assert_frame_equal(a, b, check_exact=True, obj=name)
    assert a.attrs == b.attrs, name


def test_shared_equals_plain_on_both_layouts(tables):
    plain = _each(*tables["objects"])  # plain calls, lists as numpy arrays per row
    assert len(plain) == len(M.METRICS) + 1
    for layout in ("objects", "arrow"):
        with M.shared_index():
            shared = _each(*tables[layout])
            again = _each(*tables[layout])  # every result now from the memo
        for name in plain:
            _same(shared[name], plain[name], f"{layout}: {name}")
            _same(again[name], plain[name], f"{layout} (memo): {name}")


def test_callers_cannot_change_the_memo(tables):
    traces, _, edges = tables["arrow"]
    with M.shared_index():
        first = M.step_metrics(traces, edges=edges)
        first["synchrony"] = -1.0  # the caller's copy only
        second = M.synchrony(traces)
        lead = M.lead_lag(traces)  # reuses cross_correlation's frame
        cross = M.cross_correlation(traces)
        cross.loc[:, "correlation"] = np.nan
        assert not M.cross_correlation(traces)["correlation"].isna().all()
    pd.testing.assert_series_equal(
        second["synchrony"], M.synchrony(traces)["synchrony"], check_exact=True
    )
    pd.testing.assert_frame_equal(lead, M.lead_lag(traces), check_exact=True)


def test_a_table_changed_after_the_block_is_read_afresh(tables):
    traces, _, _ = tables["arrow"]
    with M.shared_index():
        before = M.centroid(traces)
    moved = traces.assign(valence=traces["valence"] * 0.5)
    with M.shared_index():
        after = M.centroid(moved)
    np.testing.assert_allclose(
        after["centroid_valence"], 0.5 * before["centroid_valence"], rtol=1e-12, atol=1e-15
    )
