"""Tests for social_affect.traces: the trace schema (docs/design.md, "Traces") and atomic
Parquet/JSON I/O."""

from __future__ import annotations

import json
import threading

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from social_affect import traces

# docs/design.md, "Traces", typed out independently of the library's schema.
DOCUMENTED_TYPES = {
    "run_id": pa.string(),
    "scenario": pa.string(),
    "seed": pa.int64(),
    "agent": pa.string(),
    "t": pa.int64(),
    "node": pa.int64(),
    "action": pa.int64(),
    "visible": pa.bool_(),
    "found": pa.bool_(),
    "utility": pa.float64(),
    "expected_utility": pa.float64(),
    "valence": pa.float64(),
    "entropy": pa.float64(),
    "arousal": pa.float64(),
    "radius": pa.float64(),
    "angle_deg": pa.float64(),
    "label": pa.string(),
    "q_object": pa.list_(pa.float64()),
}


def _rows(num_steps: int = 4, seed: int = 3, agents: int = 1) -> list[dict]:
    rng = np.random.default_rng(seed)
    rows = []
    for a in range(agents):
        for t in range(num_steps):
            q = rng.dirichlet(np.ones(5))
            rows.append(
                {
                    "run_id": traces.run_id("paper_s1", seed),
                    "scenario": "paper_s1",
                    "seed": np.int64(seed),  # numpy scalars are accepted
                    "agent": f"agent_{a}",
                    "t": t,
                    "node": int(rng.integers(13)),
                    "action": np.int64(rng.integers(13)),
                    "visible": bool(t == 2),
                    "found": t >= 2,
                    "utility": float(rng.normal()),
                    "expected_utility": np.float64(rng.normal()),
                    "valence": float(rng.normal()),
                    "entropy": float(rng.random()),
                    "arousal": float(rng.uniform(-1, 1)),
                    "radius": float(rng.random()),
                    "angle_deg": float(rng.uniform(0, 360)),
                    "label": ["alert", "calm", "happy", "calm"][t % 4],
                    "q_object": q,  # a numpy array
                }
            )
    return rows


@pytest.fixture
def frame() -> pd.DataFrame:
    return traces.traces_frame(_rows())


def test_schema_is_design_section_six():
    assert dict(traces.CORE_COLUMNS) == DOCUMENTED_TYPES
    assert list(traces.CORE_COLUMNS) == list(DOCUMENTED_TYPES)  # column order too
    assert traces.SCHEMA.names == list(DOCUMENTED_TYPES)


@pytest.mark.parametrize(
    ("scenario", "seed", "expected"),
    [("paper_s1", 0, "paper_s1-seed0"), ("x", np.int64(12), "x-seed12"), ("a-b", 7, "a-b-seed7")],
)
def test_run_id(scenario, seed, expected):
    assert traces.run_id(scenario, seed) == expected


# --- tables and frames --------------------------------------------------------------------------


def test_traces_table_has_the_core_schema():
    table = traces.traces_table(_rows())
    assert table.num_rows == 4
    for name, dtype in DOCUMENTED_TYPES.items():
        assert table.schema.field(name).type == dtype, name


def test_traces_table_keeps_extra_columns_after_the_core_ones():
    rows = _rows(2)
    for i, row in enumerate(rows):
        row["note"] = ["calm", "alert"][i]
        row["observed"] = [i, i + 1]
    table = traces.traces_table(rows)
    assert table.schema.names == [*DOCUMENTED_TYPES, "note", "observed"]
    assert table.column("note").to_pylist() == ["calm", "alert"]
    assert table.column("observed").to_pylist() == [[0, 1], [1, 2]]


# --- multi-agent columns ------------------------------------------------------------------------

# The multi-agent columns, typed out independently of the library's schema.
MULTI_TYPES = {
    "condition": pa.string(),
    "display": pa.int64(),
    "own_valence": pa.float64(),
    "own_arousal": pa.float64(),
    "seen_agents": pa.list_(pa.int64()),
    "seen_labels": pa.list_(pa.int64()),
    "seen_nodes": pa.list_(pa.int64()),
    "seen_label_prob": pa.list_(pa.float64()),
    "gamma": pa.float64(),
    "affective_charge": pa.float64(),
    "episode": pa.int64(),
}
TIME_TYPES = {  # emotion over time, last in every run's trace (docs/design.md, "Traces")
    "free_energy": pa.float64(),
    "temporal_emotion": pa.string(),
    "mood_valence": pa.float64(),
    "mood_arousal": pa.float64(),
    "mood_label": pa.string(),
}


def _multi_rows() -> list[dict]:
    rows = _rows(num_steps=3, agents=2)
    seen = [([], [], [], []), ([1], [3], [4], [np.nan]), ([0], [7], [0], [0.25])]
    for k, row in enumerate(rows):
        agents, labels, nodes, probs = seen[k % 3]
        row.update(
            condition="tom",
            display=np.int64(k % 8) if k != 2 else -1,
            own_valence=row["valence"],
            own_arousal=row["arousal"],
            seen_agents=np.array(agents, dtype=np.int64),
            seen_labels=labels,  # plain lists are accepted too
            seen_nodes=np.array(nodes, dtype=np.int64),
            seen_label_prob=np.array(probs, dtype=float),
            gamma=16.0,
            affective_charge=np.nan,
            episode=0,
        )
    return rows


def test_multi_agent_schema():
    assert dict(traces.MULTI_AGENT_COLUMNS) == MULTI_TYPES
    assert dict(traces.TIME_COLUMNS) == TIME_TYPES
    assert traces.MULTI_AGENT_SCHEMA.names == [*DOCUMENTED_TYPES, *MULTI_TYPES, *TIME_TYPES]


def test_multi_agent_columns_are_typed_and_lists_never_null(tmp_path):
    frame = traces.traces_frame(_multi_rows())
    path = traces.write_traces(frame, tmp_path / "social.parquet")
    table = pq.read_table(path)
    for name, dtype in MULTI_TYPES.items():
        assert table.schema.field(name).type == dtype, name
        assert table.column(name).null_count == 0, name
    assert table.column("seen_agents").to_pylist()[:3] == [[], [1], [0]]
    probs = table.column("seen_label_prob").combine_chunks()
    assert probs.values.null_count == 0  # NaN is a value here, not a missing entry
    back = traces.read_traces(path)
    assert back["display"].dtype == np.int64 and back["display"].tolist()[:3] == [0, 1, -1]
    assert np.isnan(back["seen_label_prob"].iloc[1][0])
    assert back["seen_label_prob"].iloc[2].tolist() == [0.25]
    assert back["seen_nodes"].iloc[0].size == 0


def test_missing_list_entries_are_rejected():
    rows = _multi_rows()
    rows[1]["seen_labels"] = None
    with pytest.raises(ValueError, match="'seen_labels' has a missing list at row 1"):
        traces.traces_table(rows)


def test_read_rejects_a_wrong_multi_agent_type(tmp_path):
    table = traces.traces_table(_multi_rows())
    index = table.schema.get_field_index("display")
    table = table.set_column(index, "display", pa.array(["calm"] * table.num_rows))
    pq.write_table(table, tmp_path / "bad.parquet")
    with pytest.raises(ValueError, match=r"column 'display' has type string.*expected int64"):
        traces.read_traces(tmp_path / "bad.parquet")


def test_run_id_with_a_condition():
    assert traces.run_id("empathy", 3, "tom") == "empathy-tom-seed3"


def test_empty_rows_give_an_empty_table_with_the_schema():
    table = traces.traces_table([])
    assert table.num_rows == 0
    assert table.schema.equals(traces.SCHEMA)


def test_rows_without_core_columns_are_rejected():
    rows = _rows(1)
    del rows[0]["label"], rows[0]["t"]
    with pytest.raises(ValueError, match=r"lack the core columns \['t', 'label'\]"):
        traces.traces_table(rows)


def test_traces_frame_dtypes(frame):
    for name in ("seed", "t", "node", "action"):
        assert frame[name].dtype == np.int64, name
    for name in ("visible", "found"):
        assert frame[name].dtype == np.bool_, name
    for name in (
        "utility",
        "expected_utility",
        "valence",
        "entropy",
        "arousal",
        "radius",
        "angle_deg",
    ):
        assert frame[name].dtype == np.float64, name
    for name in ("run_id", "scenario", "agent", "label"):
        assert frame[name].dtype == object, name
        assert all(isinstance(x, str) for x in frame[name]), name
    assert frame["run_id"].iloc[0] == "paper_s1-seed3"
    assert_array_equal(frame["found"], [False, False, True, True])


def test_traces_frame_keeps_beliefs_exactly():
    rows = _rows()
    frame = traces.traces_frame(rows)
    for row, q in zip(rows, frame["q_object"], strict=True):
        assert_array_equal(np.asarray(q, dtype=float), row["q_object"])


# --- Parquet round trip -------------------------------------------------------------------------


def test_parquet_round_trip_keeps_values_and_dtypes(tmp_path, frame):
    path = traces.write_traces(frame, tmp_path / "run.parquet")
    assert path == tmp_path / "run.parquet"
    # on disk: exactly the documented types
    schema = pq.read_schema(path)
    for name, dtype in DOCUMENTED_TYPES.items():
        assert schema.field(name).type == dtype, name
    back = traces.read_traces(path)
    assert list(back.columns) == list(frame.columns)
    assert (back.dtypes == frame.dtypes).all()
    scalar_columns = [c for c in frame.columns if c != "q_object"]
    pd.testing.assert_frame_equal(back[scalar_columns], frame[scalar_columns])
    for q_back, q_front in zip(back["q_object"], frame["q_object"], strict=True):
        assert_array_equal(np.asarray(q_back, dtype=float), np.asarray(q_front, dtype=float))


def test_parquet_round_trip_is_idempotent(tmp_path, frame):
    first = traces.read_traces(traces.write_traces(frame, tmp_path / "a.parquet"))
    second = traces.read_traces(traces.write_traces(first, tmp_path / "b.parquet"))
    assert pq.read_table(tmp_path / "a.parquet").equals(pq.read_table(tmp_path / "b.parquet"))
    assert_allclose(np.stack(second["q_object"]), np.stack(frame["q_object"]), rtol=0, atol=0)


def test_parquet_round_trip_of_several_agents_keeps_row_order(tmp_path):
    frame = traces.traces_frame(_rows(num_steps=3, agents=3))
    back = traces.read_traces(traces.write_traces(frame, tmp_path / "multi.parquet"))
    assert back["agent"].tolist() == [f"agent_{a}" for a in range(3) for _ in range(3)]
    assert back["t"].tolist() == [0, 1, 2] * 3


def test_write_creates_missing_parent_directories(tmp_path, frame):
    path = traces.write_traces(frame, tmp_path / "deep" / "er" / "run.parquet")
    assert path.is_file()


def test_write_rejects_frames_without_core_columns_and_keeps_the_old_file(tmp_path, frame):
    path = tmp_path / "run.parquet"
    traces.write_traces(frame, path)
    before = path.read_bytes()
    with pytest.raises(ValueError, match=r"traces lack the core columns \['q_object'\]"):
        traces.write_traces(frame.drop(columns="q_object"), path)
    assert path.read_bytes() == before


def _leftovers(directory, name):
    return [p.name for p in directory.iterdir() if p.name != name]


def test_failed_write_leaves_the_existing_file_and_no_temporary(tmp_path, frame, monkeypatch):
    path = tmp_path / "run.parquet"
    traces.write_traces(frame, path)
    before = path.read_bytes()

    def half_write(table, where, *args, **kwargs):
        with open(where, "wb") as handle:
            handle.write(b"PAR1 half a file")
        raise OSError("disk full")

    monkeypatch.setattr(pq, "write_table", half_write)
    with pytest.raises(OSError, match="disk full"):
        traces.write_traces(frame.iloc[:2], path)
    assert path.read_bytes() == before  # the old file is whole
    assert _leftovers(tmp_path, "run.parquet") == []  # no temporary left behind
    monkeypatch.undo()
    assert len(traces.read_traces(path)) == len(frame)


def test_failed_first_write_leaves_nothing(tmp_path, frame, monkeypatch):
    def fail(table, where, *args, **kwargs):
        with open(where, "wb") as handle:
            handle.write(b"PAR1")
        raise KeyboardInterrupt  # even a BaseException must clean up

    monkeypatch.setattr(pq, "write_table", fail)
    with pytest.raises(KeyboardInterrupt):
        traces.write_traces(frame, tmp_path / "new.parquet")
    assert list(tmp_path.iterdir()) == []


def test_overwrite_replaces_the_whole_file(tmp_path, frame):
    path = tmp_path / "run.parquet"
    traces.write_traces(frame, path)
    traces.write_traces(frame.iloc[:1], path)
    assert len(traces.read_traces(path)) == 1
    assert _leftovers(tmp_path, "run.parquet") == []


# --- reading bad files --------------------------------------------------------------------------


def test_read_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"no traces file at .*nothing\.parquet"):
        traces.read_traces(tmp_path / "nothing.parquet")


def test_read_a_directory(tmp_path):
    with pytest.raises(FileNotFoundError, match="no traces file"):
        traces.read_traces(tmp_path)


@pytest.mark.parametrize("content", [b"", b"not parquet at all\n", b"PAR1\x00\x00PAR1"])
def test_read_a_file_that_is_not_parquet(tmp_path, content):
    path = tmp_path / "bad.parquet"
    path.write_bytes(content)
    with pytest.raises(ValueError, match=r"bad\.parquet is not a readable Parquet file"):
        traces.read_traces(path)


def test_read_a_truncated_parquet_file(tmp_path, frame):
    path = traces.write_traces(frame, tmp_path / "run.parquet")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="not a readable Parquet file"):
        traces.read_traces(path)


def test_read_a_file_missing_a_column(tmp_path, frame):
    table = traces.traces_table(frame.to_dict("records")).drop_columns(["arousal"])
    path = tmp_path / "partial.parquet"
    pq.write_table(table, path)
    with pytest.raises(ValueError, match=r"lacks the trace column 'arousal'"):
        traces.read_traces(path)


@pytest.mark.parametrize(
    ("column", "array", "found"),
    [
        ("seed", pa.array([1, 1, 1, 1], type=pa.int32()), "int32"),
        ("visible", pa.array([0, 0, 1, 0], type=pa.int64()), "int64"),
        ("q_object", pa.array([[0.5, 0.5]] * 4, type=pa.list_(pa.float32())), "list"),
        ("label", pa.array([1, 2, 3, 4], type=pa.int64()), "int64"),
    ],
)
def test_read_a_file_with_a_wrong_column_type(tmp_path, frame, column, array, found):
    table = traces.traces_table(frame.to_dict("records"))
    index = table.schema.get_field_index(column)
    table = table.set_column(index, column, array)
    path = tmp_path / "typed.parquet"
    pq.write_table(table, path)
    with pytest.raises(ValueError, match=rf"column '{column}' has type {found}.*expected"):
        traces.read_traces(path)


# --- JSON and text ------------------------------------------------------------------------------


def test_write_json_round_trip_with_numpy_values(tmp_path):
    data = {
        "version": "0.1.0",
        "seeds": np.arange(3),
        "seed": np.int64(4),
        "p": np.float64(0.5),
        "nested": {"flag": np.bool_(True)},
    }
    path = traces.write_json(data, tmp_path / "provenance.json")
    text = path.read_text(encoding="utf-8")
    assert text.endswith("\n")
    assert json.loads(text) == {
        "version": "0.1.0",
        "seeds": [0, 1, 2],
        "seed": 4,
        "p": 0.5,
        "nested": {"flag": True},
    }
    assert list(json.loads(text)) == ["version", "seeds", "seed", "p", "nested"]  # key order


def test_write_json_failure_keeps_the_old_file(tmp_path):
    path = traces.write_json({"a": 1}, tmp_path / "p.json")
    with pytest.raises(TypeError, match="keys must be"):
        traces.write_json({(1, 2): 1}, path)  # a tuple key cannot be JSON
    assert json.loads(path.read_text()) == {"a": 1}
    assert _leftovers(tmp_path, "p.json") == []


def test_write_text(tmp_path):
    path = traces.write_text("Alert ⇒ Calm\n", tmp_path / "sub" / "report.md")
    assert path.read_text(encoding="utf-8") == "Alert ⇒ Calm\n"
    traces.write_text("second", path)
    assert path.read_text(encoding="utf-8") == "second"
    assert _leftovers(tmp_path / "sub", "report.md") == []


# ---- TraceWriter: run tables appended on a background thread -----------------------------


def _run_tables(count: int = 3) -> list[pa.Table]:
    return [traces.traces_table(_rows(num_steps=3 + k, seed=k, agents=2)) for k in range(count)]


def test_trace_writer_gives_the_bytes_of_a_plain_write_table_loop(tmp_path):
    tables = _run_tables()
    plain = tmp_path / "plain.parquet"
    writer = pq.ParquetWriter(plain, tables[0].schema)
    for table in tables:
        writer.write_table(table)
    writer.close()
    with traces.TraceWriter(tmp_path / "threaded.parquet") as threaded:
        for table in tables:
            threaded.write(table)
    assert (tmp_path / "threaded.parquet").read_bytes() == plain.read_bytes()
    assert threaded.rows == sum(t.num_rows for t in tables)
    assert pq.ParquetFile(tmp_path / "threaded.parquet").metadata.num_row_groups == len(tables)


def test_trace_writer_raises_a_failed_write_and_writes_nothing_for_no_tables(tmp_path):
    tables = _run_tables(2)
    other = tables[1].drop_columns(["label"])  # not the file's schema: the thread fails
    with pytest.raises(ValueError, match="schema"):
        with traces.TraceWriter(tmp_path / "bad.parquet") as writer:
            writer.write(tables[0])
            writer.write(other)
            writer.write(tables[0])  # the failure above surfaces here at the latest
    with traces.TraceWriter(tmp_path / "none.parquet"):
        pass
    assert not (tmp_path / "none.parquet").exists()


def test_trace_writer_keeps_the_blocks_own_error(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with traces.TraceWriter(tmp_path / "cut.parquet") as writer:
            writer.write(_run_tables(1)[0])
            raise KeyboardInterrupt
    alive = [t for t in threading.enumerate() if t.name.startswith("trace-writer")]
    assert not alive  # the writer's thread was stopped, not left running
    assert pq.ParquetFile(tmp_path / "cut.parquet").metadata.num_rows == 6  # closed whole
