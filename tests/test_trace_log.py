"""experiments.trace_log: the columnar trace equals a row-by-row assembly of the same steps.

The reference below builds one dict per (agent, t) row with plain Python loops (who is kept,
which pairs are the row's, in which order) and hands the rows to
:func:`social_affect.traces.traces_table`; the fast path (preallocated (b, T) arrays, a
counting sort of the seen pairs, strings by Arrow ``take``) must give the same table.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pyarrow as pa
import pytest

from experiments.trace_log import TraceLog
from social_affect.emotion import LABELS
from social_affect.population import Seen
from social_affect.temporal import TEMPORAL_EMOTIONS, temporal_codes
from social_affect.traces import MULTI_AGENT_SCHEMA, run_id, traces_table

FLOATS = [
    name for name in MULTI_AGENT_SCHEMA.names if MULTI_AGENT_SCHEMA.field(name).type == pa.float64()
]
IDENTITY = {"scenario": "fuzz", "condition": "c", "seed": 7, "episode": 2}


def _population(sizes: list[int]):
    """Agents in groups of the given numbers of object states (agent i in group i % groups)."""
    b = 3 * len(sizes) + 1
    group_of = np.arange(b) % len(sizes)
    groups = [
        SimpleNamespace(num_states=s, agents=np.flatnonzero(group_of == g))
        for g, s in enumerate(sizes)
    ]
    return SimpleNamespace(groups=groups, num_agents=b, group_of=group_of), b


def _step(rng, population, b: int, t: int):
    """One synthetic step: arrays of the population step's fields, and the pairs seen."""
    m = int(rng.integers(0, 3 * b))
    observer = rng.integers(0, b, size=m)
    if rng.random() < 0.5:
        observer = np.sort(observer)  # the drivers' order; otherwise the log must sort
    seen = Seen(
        observer=observer,
        sender=rng.integers(0, b, size=m),
        label=rng.integers(0, len(LABELS), size=m),
        node=rng.integers(-1, 9, size=m),
    )
    q = [rng.dirichlet(np.ones(g.num_states), size=g.agents.size) for g in population.groups]

    def q_object(i):
        g = population.group_of[i]
        return q[g][np.flatnonzero(population.groups[g].agents == i)[0]].copy()

    result = SimpleNamespace(
        action=rng.integers(0, 9, size=b),
        label=rng.integers(0, len(LABELS), size=b),
        mood_label=rng.integers(0, len(LABELS), size=b),
        seen_label_prob=rng.random(m),
        beliefs=SimpleNamespace(q=q),
        q_object=q_object,
        **{name: rng.normal(size=b) for name in FLOATS},
    )
    return {
        "present": rng.random(b) < 0.85,
        "nodes": rng.integers(0, 9, size=b),
        "visible": rng.random(b) < 0.15,
        "seen": seen,
        "result": result,
        "display": rng.integers(-1, len(LABELS), size=b),
        "q": [q_object(i) for i in range(b)],
    }


def _reference(steps: list[dict], names: list[str], terminate: bool) -> pa.Table:
    """The trace row by row: the plain reading of what the log should hold."""
    rows = []
    for r, name in enumerate(names):
        free_energy = np.array([s["result"].free_energy[r] for s in steps])
        temporal = temporal_codes(free_energy)
        found = False
        for t, s in enumerate(steps):
            found_before, found = found, found or bool(s["visible"][r])
            if not s["present"][r] or (terminate and found_before):
                continue
            mine = [k for k in range(s["seen"].observer.size) if s["seen"].observer[k] == r]
            res = s["result"]
            row = {
                "run_id": run_id("fuzz", 7, "c"),
                "scenario": "fuzz",
                "seed": 7,
                "agent": name,
                "t": t,
                "node": int(s["nodes"][r]),
                "action": int(res.action[r]),
                "visible": bool(s["visible"][r]),
                "found": found,
                "label": LABELS[res.label[r]],
                "q_object": s["q"][r],
                "condition": "c",
                "display": int(s["display"][r]),
                "seen_agents": [int(s["seen"].sender[k]) for k in mine],
                "seen_labels": [int(s["seen"].label[k]) for k in mine],
                "seen_nodes": [int(s["seen"].node[k]) for k in mine],
                "seen_label_prob": [float(res.seen_label_prob[k]) for k in mine],
                "episode": 2,
                "temporal_emotion": TEMPORAL_EMOTIONS[temporal[t]],
                "mood_label": LABELS[res.mood_label[r]],
            }
            row.update({f: float(getattr(res, f)[r]) for f in FLOATS})
            rows.append({c: row[c] for c in MULTI_AGENT_SCHEMA.names})
    return traces_table(rows)


@pytest.mark.parametrize("terminate", [False, True])
@pytest.mark.parametrize("sizes", [[5], [5, 5], [5, 4, 6]], ids=["one", "same-S", "mixed-S"])
def test_the_columnar_log_equals_a_row_by_row_assembly(sizes, terminate):
    rng = np.random.default_rng(18 + len(sizes) + terminate)
    for trial in range(4):
        population, b = _population(sizes)
        names = [f"agent_{i}" for i in range(b)]
        horizon = 9
        recorded = int(rng.integers(1, horizon + 1))  # a run may end before T
        log = TraceLog(population, names, horizon, IDENTITY, terminate)
        steps = [_step(rng, population, b, t) for t in range(recorded)]
        for s in steps:
            log.record(s["present"], s["nodes"], s["visible"], s["seen"], s["result"], s["display"])
        table = log.table()
        assert table.schema == MULTI_AGENT_SCHEMA
        expected = _reference(steps, names, terminate)
        assert table.num_rows == expected.num_rows > 0, trial
        assert table.equals(expected), trial


def test_the_recorded_arrays_are_copies():
    """A step's arrays may be scratch the population step reuses: the log copies them."""
    rng = np.random.default_rng(3)
    population, b = _population([4])
    log = TraceLog(population, [f"agent_{i}" for i in range(b)], 2, IDENTITY, False)
    s = _step(rng, population, b, 0)
    before = s["result"].valence.copy()
    log.record(s["present"] | True, s["nodes"], s["visible"], s["seen"], s["result"], s["display"])
    s["result"].valence[:] = 99.0
    s["result"].beliefs.q[0][:] = 0.0
    table = log.table()
    assert np.array_equal(table.column("valence").to_numpy(), before)
    assert table.column("q_object").combine_chunks().flatten().to_numpy().min() > 0.0


def test_no_step_gives_the_empty_table():
    population, b = _population([4])
    log = TraceLog(population, [f"agent_{i}" for i in range(b)], 3, IDENTITY, False)
    assert log.table().equals(MULTI_AGENT_SCHEMA.empty_table())


def _log_steps(steps, population, b, horizon=None):
    names = [f"agent_{i}" for i in range(b)]
    log = TraceLog(population, names, horizon or len(steps), IDENTITY, False)
    for s in steps:
        log.record(s["present"], s["nodes"], s["visible"], s["seen"], s["result"], s["display"])
    return log.table(), _reference(steps, names, False)


@pytest.mark.parametrize("min_chunk", [1, 7, 4096])
def test_packed_pairs_over_many_chunks_equal_the_row_by_row_assembly(monkeypatch, min_chunk):
    """Small chunks make later, larger steps start new ones: the assembly reads every chunk."""
    import experiments.trace_log as trace_log

    monkeypatch.setattr(trace_log, "_MIN_CHUNK", min_chunk)
    rng = np.random.default_rng(min_chunk)
    population, b = _population([5])
    steps = [_step(rng, population, b, t) for t in range(6)]
    table, expected = _log_steps(steps, population, b)
    assert table.equals(expected)


@pytest.mark.parametrize(
    ("num_nodes", "wide_sender", "wide_node"),
    [(None, 2**31, -(2**31) - 1), (9, 2**15, 2**15), (9, -(2**15) - 1, -(2**15) - 1)],
    ids=["int32", "int16-high", "int16-low"],
)
def test_values_too_wide_to_pack_and_steps_without_tom_are_kept_exactly(
    num_nodes, wide_sender, wide_node
):
    """Senders and nodes beyond their packed dtype (int16 for a run's small agent and node
    numbers, else int32) keep their int64 values; an all-NaN step of probabilities gives NaN
    lists of the right lengths."""
    rng = np.random.default_rng(11)
    population, b = _population([4])
    population.num_nodes = num_nodes
    steps = [_step(rng, population, b, t) for t in range(4)]
    for s in steps:
        s["seen"] = Seen(
            observer=np.sort(s["seen"].observer),
            sender=s["seen"].sender,
            label=s["seen"].label,
            node=s["seen"].node,
        )
    wide = steps[1]["seen"]
    m = wide.size
    assert m > 2
    sender = wide.sender.copy()
    sender[0] = wide_sender  # one past the packed dtype
    node = wide.node.copy()
    node[-1] = wide_node
    steps[1]["seen"] = Seen(wide.observer, sender, wide.label, node)
    steps[2]["result"].seen_label_prob = np.full(steps[2]["seen"].size, np.nan)
    table, expected = _log_steps(steps, population, b)
    prob = "seen_label_prob"
    names = [name for name in MULTI_AGENT_SCHEMA.names if name != prob]
    assert table.select(names).equals(expected.select(names))  # Arrow's NaN != NaN
    got, want = (t.column(prob).combine_chunks() for t in (table, expected))
    assert np.array_equal(got.offsets.to_numpy(), want.offsets.to_numpy())
    got, want = got.flatten().to_numpy(), want.flatten().to_numpy()
    assert np.isnan(got).sum() == np.isnan(want).sum() > 0
    assert np.array_equal(got, want, equal_nan=True)
    agents = table.column("seen_agents").combine_chunks().flatten().to_numpy()
    assert wide_sender in agents
    assert wide_node in table.column("seen_nodes").combine_chunks().flatten().to_numpy()


def test_an_observer_outside_the_agents_is_refused():
    rng = np.random.default_rng(5)
    population, b = _population([4])
    log = TraceLog(population, [f"agent_{i}" for i in range(b)], 2, IDENTITY, False)
    s = _step(rng, population, b, 0)
    bad = Seen(np.array([0, b]), np.array([1, 2]), np.array([0, 1]), np.array([0, 0]))
    s["result"].seen_label_prob = np.full(2, np.nan)
    with pytest.raises(ValueError, match=rf"seen.observer must lie in 0\.\.{b - 1}, got \[0 {b}\]"):
        log.record(s["present"], s["nodes"], s["visible"], bad, s["result"], s["display"])
