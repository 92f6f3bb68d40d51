"""The metrics' fast readers of a table equal the plain ones: string codes by runs, Arrow
lists from their buffers, the candidate pairs of the cross-correlation, results shared by
tables that hold the same columns."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
from bench_metrics import bench

from social_affect import metrics as M
from social_affect.metrics import correlation
from social_affect.metrics.columns import _factorize
from social_affect.metrics.index import _SHARED, _Index, _lists


@pytest.mark.parametrize(
    "values",
    [
        ["b"] * 40 + ["a"] * 30 + ["b"] * 30,  # runs, a value coming back
        ["x"] * 100,
        [f"agent_{i % 7}" for i in range(100)],  # short runs: hashed row by row
        ["a"] * 50 + [None] + ["a"] * 49,  # a missing value: pd.factorize's -1
        ["only"],
    ],
)
@pytest.mark.parametrize("dtype", ["str", pd.ArrowDtype(pa.string()), object, "category"])
def test_factorize_equals_pandas(values, dtype):
    series = pd.Series(values, dtype=dtype)
    codes, uniques = _factorize(series)
    expected_codes, expected_uniques = pd.factorize(series, sort=False)
    np.testing.assert_array_equal(codes, expected_codes)
    assert list(uniques) == list(expected_uniques)


def _arrow(chunks, typ):
    return pd.Series(pd.arrays.ArrowExtensionArray(pa.chunked_array(chunks, typ)))


@pytest.mark.parametrize(
    "typ", [pa.list_(pa.int64()), pa.large_list(pa.int64()), pa.list_(pa.int32())]
)
def test_arrow_lists_equal_the_list_accessor(typ):
    """Several chunks, a sliced table, other offset and element widths."""
    chunks = [[[1, 5], [], [2]], [[7], [8, 9], []], [[3, 3, 3]]]
    series = _arrow(chunks, typ)
    for frame in (pd.DataFrame({"x": series}), pd.DataFrame({"x": series}).iloc[1:6]):
        lengths, values = _lists(frame, "x", "m", np.int64)
        np.testing.assert_array_equal(lengths, frame["x"].list.len().to_numpy())
        np.testing.assert_array_equal(values, frame["x"].list.flatten().to_numpy())
        assert values.dtype == np.int64 and values.flags.writeable  # fresh: the caller's


def test_arrow_lists_keep_missing_probabilities_and_refuse_missing_lists():
    frame = pd.DataFrame({"x": _arrow([[[0.5, None], [0.25]]], pa.list_(pa.float64()))})
    lengths, values = _lists(frame, "x", "m", np.float64)
    np.testing.assert_array_equal(lengths, [2, 1])
    np.testing.assert_array_equal(values, [0.5, np.nan, 0.25])
    with pytest.raises(ValueError, match="column 'x' holds missing list elements"):
        _lists(pd.DataFrame({"x": _arrow([[[1, None]]], pa.list_(pa.int64()))}), "x", "m", int)
    with pytest.raises(ValueError, match="column 'x' must hold a list in every row"):
        _lists(pd.DataFrame({"x": _arrow([[[1], None]], pa.list_(pa.int64()))}), "x", "m", int)


def _pairs_reference(traces: pd.DataFrame, max_pairs: int) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Unordered pairs with their sightings per run, counted row by row, all sorted: the
    first max_pairs per run, and all of them."""
    counts: dict = {}
    for run, agent, seen in zip(
        traces["run_id"], traces["agent"], traces["seen_agents"], strict=True
    ):
        a = int(agent.split("_")[1])
        for b in seen:
            if int(b) != a:
                key = (run, min(a, int(b)), max(a, int(b)))
                counts[key] = counts.get(key, 0) + 1
    frame = pd.DataFrame([(*k, v) for k, v in counts.items()], columns=["run", "a", "b", "n"])
    runs = {r: i for i, r in enumerate(dict.fromkeys(traces["run_id"]))}
    frame["order"] = frame["run"].map(runs)
    frame = frame.sort_values(["order", "n", "a", "b"], ascending=[True, False, True, True])
    return frame.groupby("order", sort=False).head(max_pairs).reset_index(drop=True), frame


@pytest.mark.parametrize("max_pairs", [1, 3, 1000])
@pytest.mark.parametrize(("agents", "steps", "side"), [(12, 30, 3), (150, 3, 12)])
def test_seen_pairs_equal_a_full_sort(max_pairs, agents, steps, side):
    """Dense and sparse counting, three runs, ties in the sightings at the cut."""
    parts = [
        bench.synthetic_traces(agents - 3 * s, steps, side, seed=s).assign(run_id=f"r{s}")
        for s in range(3)
    ]
    traces = pd.concat(parts, ignore_index=True)
    ix = _Index(traces, "cross_correlation")
    a, b, sightings = correlation._seen_pairs.__wrapped__(ix, max_pairs)
    expected, every = _pairs_reference(traces, max_pairs)
    assert every.duplicated(["order", "n"]).any()  # ties, broken by agent numbers
    np.testing.assert_array_equal(ix.agent_num[a], expected["a"])
    np.testing.assert_array_equal(ix.agent_num[b], expected["b"])
    np.testing.assert_array_equal(sightings, expected["n"])
    np.testing.assert_array_equal(ix.run_ids[ix.agent_run[a]], expected["run"])


def test_tables_share_results_only_for_the_same_columns():
    """A relabelled copy shares contagion's per-row counts; a changed column does not."""
    traces = bench.synthetic_traces(20, 15, 4, seed=3)
    relabelled = bench.two_conditions(traces, 20)
    shifted = traces.assign(label=np.roll(traces["label"].to_numpy(), 1))
    plain = [M.contagion(t) for t in (traces, relabelled, shifted)]
    with M.shared_index():
        shared = [M.contagion(t) for t in (traces, relabelled, shifted)]
        keys = [
            k
            for k in _SHARED.get()
            if isinstance(k, tuple) and k[:2] == ("columns", "contagion_rows")
        ]
    assert len(keys) == 2  # traces and relabelled share one; shifted has its own
    for got, expected in zip(shared, plain, strict=True):
        pd.testing.assert_frame_equal(got, expected, check_exact=True)
    assert not plain[0]["adopted_seen"].equals(plain[2]["adopted_seen"])


def test_one_run_agent_lookup_refuses_a_table_of_several_runs():
    traces = pd.concat(
        [bench.synthetic_traces(4, 3, 2).assign(run_id=r) for r in ("a", "b")], ignore_index=True
    )
    ix = _Index(traces, "m")
    with pytest.raises(ValueError, match="several runs"):
        ix.global_agent(None, np.array([0, 1]), "seen_agents")
