"""Tests for experiments.simulation (runs, drivers, seeds, policies) and the `run` command."""

from __future__ import annotations

import io
import json
import sys
import types

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from envs import social_search_v0
from envs.social_search import NUM_LABELS
from experiments import cli
from experiments.experiment import DEFAULT_CONDITION, experiment_from_dict, load_experiment
from experiments.run_command import command, run_measures, summary_table
from experiments.runner import run_scenario
from experiments.simulation import SocialPolicy, run_one, run_table
from social_affect.emotion import LABELS
from social_affect.scenarios import PAPER_SCENARIOS, SearchScenario
from social_affect.seeding import display_rng
from social_affect.traces import CORE_COLUMNS, MULTI_AGENT_COLUMNS, TIME_COLUMNS, read_traces
from social_affect.worlds import grid_world

FLOAT_COLUMNS = ("utility", "expected_utility", "valence", "entropy", "arousal", "radius")


def assert_same_tables(a, b) -> None:
    """Arrow tables equal column by column (NaN equal to NaN, as the traces hold NaN)."""
    assert a.schema.equals(b.schema)
    for name in a.column_names:
        x, y = a.column(name).combine_chunks(), b.column(name).combine_chunks()
        if name == "seen_label_prob":
            assert x.offsets.equals(y.offsets)
            np.testing.assert_array_equal(x.values.to_numpy(), y.values.to_numpy())
        elif name == "affective_charge":  # NaN under fixed precision
            np.testing.assert_array_equal(x.to_numpy(), y.to_numpy())
        else:
            assert x.equals(y), name


def _resolve(data: dict, condition: str = DEFAULT_CONDITION, name: str = "t"):
    return experiment_from_dict(data, name).resolve(condition)


def _small(**agents) -> dict:
    """Three agents on a 3x3 grid, short runs, everyone within one hop seen."""
    return {
        "world": {
            "graph": "grid",
            "graph_params": {"rows": 3, "cols": 3},
            "start": [0, 4, 8],
            "object": "random",
            "radius": 1,
            "steps": 8,
        },
        "agents": {"count": 3, "horizon": 2, **agents},
    }


# ---- one agent, no one seen: the paper's scenarios -------------------------------------------


def _experiment_of(scenario: SearchScenario, display: str) -> dict:
    # the scenario's own agent, written as an experiment file writes it
    return {
        "world": {
            "graph": "paper",
            "start": scenario.start_node,
            "object": "absent" if scenario.object_node is None else scenario.object_node,
            "steps": scenario.num_steps,
        },
        "agents": {"count": 1, **scenario.agent.as_dict(), "display": display},
    }


@pytest.mark.parametrize("name", sorted(PAPER_SCENARIOS))
@pytest.mark.parametrize("display", ["honest", "none"])
def test_one_agent_equals_the_paper_scenario(name, display):
    scenario = PAPER_SCENARIOS[name]
    resolved = _resolve(_experiment_of(scenario, display))
    for seed in (0, 3):
        ours = run_one(resolved, seed)
        paper = pd.DataFrame(run_scenario(scenario, seed))
        assert len(ours) == len(paper) == scenario.num_steps
        exact = ["seed", "agent", "t", "node", "action", "visible", "found", "label"]
        for column in exact:
            assert ours[column].tolist() == paper[column].tolist(), (name, seed, column)
        for column in (*FLOAT_COLUMNS, "angle_deg"):
            np.testing.assert_allclose(ours[column], paper[column], rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            np.stack(ours["q_object"]), np.stack(paper["q_object"]), rtol=0, atol=1e-12
        )
        assert (ours["seen_agents"].map(len) == 0).all()


# ---- drivers, seeds, schema -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "condition"),
    [
        (None, "tom_contagion"),  # the empathy preset, ToM and contagion on
        (_small(display="random", contagion=0.3), DEFAULT_CONDITION),
        (
            {
                **_small(tom=True, each=[{"index": 1, "display": "random"}]),
                "world": {**_small()["world"], "terminate_on_find": True, "object": 4},
            },
            DEFAULT_CONDITION,
        ),
        (_small(display="none"), DEFAULT_CONDITION),
    ],
)
def test_engine_and_pettingzoo_drivers_give_identical_traces(data, condition):
    if data is None:
        resolved = load_experiment("empathy").resolve(condition)
    else:
        resolved = _resolve(data, condition)
    for seed in (0, 1):
        engine = run_table(resolved, seed, driver="engine")
        pettingzoo = run_table(resolved, seed, driver="pettingzoo")
        assert engine.num_rows > 0
        assert_same_tables(engine, pettingzoo)


@st.composite
def small_experiments(draw):
    """Small random experiments: graphs, counts, observation modes, displays, ToM, contagion."""
    graph = draw(st.sampled_from(["ring", "grid", "paper"]))
    params = {"ring": {"n": draw(st.integers(3, 7))}, "grid": {"rows": 2, "cols": 3}}
    count = draw(st.integers(1, 4))
    display = draw(st.sampled_from(["honest", "random", "none"]))
    locations = draw(st.booleans())
    each = []
    if display != "none" and count > 1 and draw(st.booleans()):
        each = [{"index": count - 1, "display": "random" if display == "honest" else "honest"}]
    observe = draw(st.sampled_from(["everyone", "radius", "colocated", "none"]))
    readable = locations and observe != "none" and display != "none"  # ToM has labels to read
    return {
        "world": {
            "graph": graph,
            "graph_params": params.get(graph, {}),
            "start": draw(st.sampled_from([0, "spread"])),
            "object": draw(st.sampled_from([1, "random", "absent"])),
            "observe_others": observe,
            "radius": draw(st.integers(0, 2)),
            "observe_locations": locations,
            "steps": draw(st.integers(1, 6)),
            "terminate_on_find": draw(st.booleans()),
        },
        "agents": {
            "count": count,
            "horizon": draw(st.integers(1, 3)),
            "selection": draw(st.sampled_from(["stochastic", "deterministic"])),
            "display": display,
            "tom": readable and draw(st.booleans()),
            "tom_standin": draw(st.sampled_from(["self", "prior"])),
            "contagion": draw(st.sampled_from([0.0, 0.5, 1.0])),
            "prior": draw(st.sampled_from(["uniform", "uniform_no_absent"])),
            "detection": draw(st.sampled_from([0.8, 0.95])),
            "each": each,
        },
    }


@settings(max_examples=25, deadline=None)
@given(data=small_experiments(), seed=st.integers(0, 2**31))
def test_property_drivers_agree_and_seen_lists_follow_the_senders(data, seed):
    resolved = _resolve(data)
    engine = run_table(resolved, seed, driver="engine")
    assert_same_tables(engine, run_table(resolved, seed, driver="pettingzoo"))
    frame = run_one(resolved, seed)
    assert frame["found"].tolist() == frame.groupby("agent")["visible"].cummax().tolist()
    if resolved.world.terminate_on_find:
        _assert_traces_end_at_the_find(frame, resolved.world.steps)
    rows = frame.set_index(["agent", "t"])
    for row in frame.itertuples(index=False):
        for j, label, node in zip(row.seen_agents, row.seen_labels, row.seen_nodes, strict=True):
            sender = rows.loc[(f"agent_{j}", row.t - 1)]
            assert label == sender["display"]
            assert node == (sender["node"] if resolved.world.observe_locations else -1)
    q = np.concatenate(frame["q_object"].tolist())
    assert np.isfinite(q).all() and (q >= 0).all()


def _assert_traces_end_at_the_find(frame: pd.DataFrame, steps: int) -> None:
    """Every agent's last row is its first sighting, or T - 1 for one that never finds."""
    for _, rows in frame.groupby("agent"):
        sightings = rows.loc[rows["visible"], "t"]
        assert rows["t"].tolist() == list(range(rows["t"].max() + 1))
        assert rows["t"].max() == (sightings.min() if len(sightings) else steps - 1)


@pytest.mark.parametrize("driver", ["engine", "pettingzoo"])
def test_terminated_agents_stop_at_their_find(driver):
    data = _small()
    data["world"].update(terminate_on_find=True, object=4, steps=12)
    frame = run_one(_resolve(data), 0, driver=driver)
    # agent_1 starts on the object: its trace is the one row of its find, as the docs say
    agent_1 = frame[frame["agent"] == "agent_1"]
    assert agent_1["t"].tolist() == [0] and agent_1["visible"].tolist() == [True]
    assert (frame["agent"] != "agent_1").sum() > 2  # the others search on
    _assert_traces_end_at_the_find(frame, 12)
    # its label, shown with the move the env still makes in step 1, is seen at t = 1
    shown = frame.loc[frame["agent"] == "agent_1", "display"].iloc[0]
    at_1 = frame[(frame["t"] == 1) & (frame["agent"] != "agent_1")]
    from_1 = [
        label
        for r in at_1.itertuples()
        for agent, label in zip(r.seen_agents, r.seen_labels, strict=True)
        if agent == 1
    ]
    assert from_1 and all(label == shown for label in from_1)  # seed 0: both neighbours see it


def test_same_seed_identical_traces_different_seed_different():
    resolved = load_experiment("empathy").resolve("tom")
    first = run_table(resolved, 5)
    other = run_table(_resolve(_small()), 0)  # interleave another run: no hidden state
    assert other.num_rows
    assert_same_tables(run_table(resolved, 5), first)
    assert not run_table(resolved, 6).column("action").equals(first.column("action"))


def test_schema_run_id_and_order():
    resolved = load_experiment("empathy").resolve("contagion")
    frame = run_one(resolved, 2)
    assert list(frame.columns) == [*CORE_COLUMNS, *MULTI_AGENT_COLUMNS, *TIME_COLUMNS]
    assert (frame["run_id"] == "empathy-contagion-seed2").all()
    assert (frame["scenario"] == "empathy").all() and (frame["condition"] == "contagion").all()
    assert frame["agent"].tolist() == [f"agent_{i}" for i in range(4) for _ in range(30)]
    assert frame["t"].tolist() == list(range(30)) * 4
    for column in ("seen_agents", "seen_labels", "seen_nodes", "seen_label_prob"):
        assert frame[column].map(lambda v: v is not None).all()
    lengths = frame["seen_agents"].map(len)
    for column in ("seen_labels", "seen_nodes", "seen_label_prob"):
        assert (frame[column].map(len) == lengths).all()
    assert lengths.sum() > 0  # agents start together, so they do see each other
    # ToM is off here: no predicted probabilities
    assert np.isnan(np.concatenate(frame["seen_label_prob"].tolist())).all()


def test_own_readout_and_felt_point():
    resolved = load_experiment("empathy").resolve("contagion")
    frame = run_one(resolved, 1)
    np.testing.assert_allclose(
        frame["own_valence"], frame["utility"] - frame["expected_utility"], rtol=0, atol=1e-12
    )
    felt = np.hypot(frame["valence"], frame["arousal"])
    np.testing.assert_allclose(frame["radius"], felt, rtol=0, atol=1e-12)
    # contagion moves the felt point only where something was seen
    moved = ~np.isclose(frame["valence"], frame["own_valence"], rtol=0, atol=1e-12)
    nothing_seen = frame["seen_agents"].map(len) == 0
    assert moved.any() and not (moved & nothing_seen).any()
    # honest agents display their felt label
    assert (np.asarray(LABELS)[frame["display"]] == frame["label"]).all()
    # with lambda = 0 the felt point is the own point
    base = run_one(load_experiment("empathy").resolve("baseline"), 1)
    np.testing.assert_array_equal(base["valence"], base["own_valence"])
    np.testing.assert_array_equal(base["arousal"], base["own_arousal"])


def test_seen_labels_and_nodes_are_each_senders_previous_display_and_node():
    for resolved in (
        load_experiment("empathy").resolve("tom_contagion"),
        _resolve(_small(display="random")),
    ):
        frame = run_one(resolved, 3)
        by = frame.set_index(["agent", "t"])
        checked = 0
        for row in frame.itertuples(index=False):
            if row.t == 0:
                assert len(row.seen_agents) == 0  # nothing has been displayed yet
            for j, label, node in zip(
                row.seen_agents, row.seen_labels, row.seen_nodes, strict=True
            ):
                sender = by.loc[(f"agent_{j}", row.t - 1)]
                assert label == sender["display"] and node == sender["node"]
                checked += 1
        assert checked > 10


def test_who_is_seen_follows_the_radius():
    resolved = _resolve(_small())
    world = grid_world(3, 3)
    within = world.within_hops(1)
    frame = run_one(resolved, 0)
    node = frame.set_index(["agent", "t"])["node"]
    for row in frame[frame["t"] > 0].itertuples(index=False):
        me = int(row.agent.split("_")[1])
        expected = [
            j for j in range(3) if j != me and within[row.node, node[(f"agent_{j}", row.t)]]
        ]
        assert list(row.seen_agents) == expected


def test_random_displays_come_from_the_display_stream():
    resolved = _resolve(_small(display="random"))
    frame = run_one(resolved, 4)
    for i in range(3):
        shown = frame.loc[frame["agent"] == f"agent_{i}", "display"].to_numpy()
        np.testing.assert_array_equal(shown, display_rng(4, i).integers(NUM_LABELS, size=8))


def test_display_none_shows_and_sees_nothing():
    frame = run_one(_resolve(_small(display="none", contagion=0.5)), 0)
    assert (frame["display"] == -1).all()
    assert (frame["seen_agents"].map(len) == 0).all()
    np.testing.assert_array_equal(frame["valence"], frame["own_valence"])


def test_tom_records_a_predicted_probability_per_seen_label():
    frame = run_one(load_experiment("empathy").resolve("tom"), 0)
    probs = np.concatenate(frame["seen_label_prob"].tolist())
    assert probs.size > 0 and np.isfinite(probs).all()
    assert ((probs > 0) & (probs <= 1)).all()


def test_bad_run_arguments():
    resolved = _resolve(_small())
    with pytest.raises(ValueError, match="driver must be one of"):
        run_one(resolved, 0, driver="fast")
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        run_one(resolved, -1)


# ---- a mixed population -----------------------------------------------------------------------


def test_a_random_policy_beside_active_inference_agents():
    resolved = _resolve(_small(tom=True, contagion=0.2))
    env = social_search_v0.parallel_env(config=resolved.env_config)
    agents = SocialPolicy(resolved, seed=0, agents=[0, 1])
    rng = np.random.default_rng(7)  # the scripted agent's own stream
    shown = []

    def random_agent(obs):
        action = np.array([rng.integers(9), rng.integers(NUM_LABELS)], dtype=np.int64)
        shown.append(int(action[1]))
        return action

    observations, _ = env.reset(seed=0)
    for t in range(resolved.world.steps):
        actions = agents.act(observations)
        assert set(actions) == {"agent_0", "agent_1"}
        actions["agent_2"] = random_agent(observations["agent_2"])
        if t + 1 < resolved.world.steps:
            observations, *_ = env.step(actions)
    frame = agents.traces()
    assert sorted(frame["agent"].unique()) == ["agent_0", "agent_1"]
    assert len(frame) == 2 * resolved.world.steps
    # whatever agent_2 showed reached the others who saw it, one step later
    seen_from_2 = [
        (row.t, label)
        for row in frame.itertuples(index=False)
        for j, label in zip(row.seen_agents, row.seen_labels, strict=True)
        if j == 2
    ]
    assert seen_from_2
    for t, label in seen_from_2:
        assert label == shown[t - 1]


# ---- summaries --------------------------------------------------------------------------------


def _summary_rows(finds: dict, rows_of: dict | None = None, steps: int = 4) -> pd.DataFrame:
    """Hand-made traces of condition c: seed -> {agent: first find}; agent rows per rows_of."""
    rows = []
    for seed, first in finds.items():
        for agent in ("agent_0", "agent_1"):
            for t in range((rows_of or {}).get((seed, agent), steps)):
                rows.append(
                    {
                        "run_id": f"x-c-seed{seed}",
                        "condition": "c",
                        "seed": seed,
                        "agent": agent,
                        "t": t,
                        "found": first.get(agent, steps) <= t,
                        "valence": 0.0,
                        "arousal": 0.0,
                        "label": "calm" if t < 3 else ("alert" if agent == "agent_0" else "sad"),
                    }
                )
    return pd.DataFrame(rows)


def test_run_measures_censor_unfound_agents_at_T():
    # seed 0: agent_0 finds at t = 1, agent_1 never (censored at T = 4); seed 1: neither finds
    frame = _summary_rows({0: {"agent_0": 1}, 1: {}})
    runs = run_measures(frame, {"c": 4}).set_index("seed")
    assert runs.loc[0, "time_to_find"] == (1 + 4) / 2
    assert runs.loc[0, "group_time_to_find"] == 1
    assert runs.loc[1, "time_to_find"] == 4 and runs.loc[1, "group_time_to_find"] == 4
    assert runs.loc[0, "success_rate"] == 0.5 and runs.loc[1, "success_rate"] == 0.0
    assert runs.loc[0, "group_found"] == 1.0 and runs.loc[1, "group_found"] == 0.0
    assert runs.loc[0, "share_calm"] == 0.75 and runs.loc[0, "share_alert"] == 0.125
    assert runs.loc[0, "final_alert"] == 0.5 and runs.loc[0, "final_sad"] == 0.5
    assert runs.loc[0, "final_calm"] == 0.0
    summary = summary_table(runs.reset_index(), ["c"]).set_index("measure")
    # two seeds: mean 2.5, sd 1.5 * sqrt(2), t(0.975, 1) = 12.706...
    row = summary.loc["group_time_to_find"]
    assert row["mean"] == 2.5 and row["n"] == 2
    half = 12.706204736174707 * np.std([1, 4], ddof=1) / np.sqrt(2)
    assert row["interval"] == "log t"
    assert row["ci_high"] == pytest.approx(2.5 * np.exp(half / 2.5), rel=1e-9)
    assert row["ci_low"] == pytest.approx(2.5 * np.exp(-half / 2.5), rel=1e-9)
    assert summary.loc["group_found", "interval"] == "wilson"


def test_run_measures_an_agent_leaving_on_its_find_and_a_wrong_T():
    # terminate-on-find: agent_0 finds at t = 2 and has 3 rows; agent_1 never, all 4 rows
    frame = _summary_rows({0: {"agent_0": 2}}, rows_of={(0, "agent_0"): 3})
    run = run_measures(frame, {"c": 4}).iloc[0]
    assert run["time_to_find"] == (2 + 4) / 2 and run["group_time_to_find"] == 2
    # an unfound agent is censored at its T rows; a T that disagrees is refused
    with pytest.raises(
        ValueError, match=r"agent_1 never found the object but has 4 rows, not T = 5"
    ):
        run_measures(frame, {"c": 5})


# ---- the command ------------------------------------------------------------------------------

TINY = """
name = "tiny"
description = "two agents on a ring"
[world]
graph = "ring"
graph_params = { n = 6 }
start = [0, 3]
object = 2
observe_others = "everyone"
steps = 6
[agents]
count = 2
horizon = 2
contagion = 0.5
[conditions.a]
[conditions.b]
"agents.tom" = true
"agents.tom_noise" = 0.2
"""


def _args(**kwargs) -> types.SimpleNamespace:
    base = {
        "experiment": None,
        "agents": None,
        "seeds": None,
        "conditions": None,
        "out": None,
        "force": False,
    }
    return types.SimpleNamespace(**{**base, **kwargs})


def test_command_writes_traces_provenance_and_summaries(tmp_path, capsys):
    source = tmp_path / "tiny.toml"
    source.write_text(TINY)
    out = tmp_path / "out"
    assert command(_args(experiment=str(source), seeds=3, out=str(out))) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "provenance.json",
        "summary.csv",
        "summary.md",
        "traces.parquet",
    ]
    traces = read_traces(out / "traces.parquet")
    assert len(traces) == 2 * 3 * 2 * 6  # conditions x seeds x agents x T
    assert sorted(traces["run_id"].unique()) == [
        f"tiny-{c}-seed{s}" for c in ("a", "b") for s in range(3)
    ]
    schema = pq.read_schema(out / "traces.parquet")
    for column, dtype in {**CORE_COLUMNS, **MULTI_AGENT_COLUMNS, **TIME_COLUMNS}.items():
        assert schema.field(column).type == dtype
    # the file holds exactly what run_one returns for each (condition, seed)
    experiment = load_experiment(source)
    direct = run_one(experiment.resolve("b"), 2)
    stored = traces[traces["run_id"] == "tiny-b-seed2"].reset_index(drop=True)
    pd.testing.assert_frame_equal(
        stored.drop(columns=["q_object", *[c for c in MULTI_AGENT_COLUMNS if "seen" in c]]),
        direct.drop(columns=["q_object", *[c for c in MULTI_AGENT_COLUMNS if "seen" in c]]),
    )

    provenance = json.loads((out / "provenance.json").read_text())
    assert provenance["package"] == "social-affect" and provenance["command"] == "run"
    assert provenance["version"] and provenance["seeds"] == [0, 1, 2]
    assert provenance["num_nodes"] == 6
    assert sorted(map(tuple, provenance["world"]["edges"])) == [
        (0, 1), (0, 5), (1, 2), (2, 3), (3, 4), (4, 5),
    ]  # fmt: skip
    assert list(provenance["conditions"]) == ["a", "b"]
    b = provenance["conditions"]["b"]["agents"]
    assert b["tom"] is True and b["tom_noise"] == 0.2
    for name in ("detection", "preference", "tom_noise", "contagion"):
        for condition in ("a", "b"):
            value = provenance["conditions"][condition]["agents"][name]
            assert isinstance(value, float), (condition, name)
    assert provenance["conditions"]["a"]["agents"]["tom"] is False

    summary = pd.read_csv(out / "summary.csv")
    assert list(summary.columns) == [
        "condition",
        "measure",
        "n",
        "mean",
        "sd",
        "ci_low",
        "ci_high",
        "interval",
    ]
    assert set(summary["condition"]) == {"a", "b"}
    assert (summary["n"] == 3).all()
    for measure in ("time_to_find", "group_time_to_find", "success_rate", "group_found"):
        assert measure in set(summary["measure"])
    # the same numbers (summary.csv keeps 6 significant digits) as the analyse report's
    # task outcomes of the stored traces
    from social_affect.metrics import task_outcomes

    report = task_outcomes(traces).set_index(["condition", "measure"])
    for name in (
        "time_to_find",
        "group_time_to_find",
        "success_rate",
        "group_found",
        "final_calm",
        "share_alert",
    ):
        for row in summary[summary["measure"] == name].itertuples():
            other = report.loc[(row.condition, name)]
            assert (row.n, row.mean) == (other["n"], pytest.approx(other["mean"], rel=1e-5))
    shares = summary[summary["measure"].str.startswith("share_")]
    assert np.allclose(shares.groupby("condition")["mean"].sum(), 1.0)
    text = (out / "summary.md").read_text()
    assert "| a |" in text and "| b |" in text and "time to find (group)" in text
    printed = capsys.readouterr().out
    assert "wrote 72 trace rows" in printed

    # a second run into the folder it made needs no --force; --conditions picks one
    assert command(_args(experiment=str(source), seeds=1, out=str(out), conditions="b")) == 0
    assert set(read_traces(out / "traces.parquet")["condition"]) == {"b"}


def test_command_agents_override_and_default_out(tmp_path, monkeypatch):
    source = tmp_path / "tiny.toml"
    source.write_text(TINY.replace("start = [0, 3]", "start = 0"))
    monkeypatch.chdir(tmp_path)
    assert command(_args(experiment=str(source), seeds=1, agents=3, conditions="a")) == 0
    traces = read_traces(tmp_path / "outputs" / "tiny" / "traces.parquet")
    assert sorted(traces["agent"].unique()) == ["agent_0", "agent_1", "agent_2"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "nope"], "unknown experiment preset 'nope'"),
        (["run", "empathy", "--seeds", "0"], "--seeds must be an integer >= 1, got 0"),
        (["run", "empathy", "--conditions", "tom,x"], "unknown condition(s) 'x'; empathy has"),
        (["run", "empathy", "--agents", "0"], "--agents must be an integer >= 1"),
        (["run", "BAD"], "agents.contagion = 2 is not allowed: expected a number in [0, 1]"),
    ],
)
def test_cli_errors_are_one_line_and_exit_2(argv, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.toml").write_text("[agents]\ncontagion = 2\n")
    argv = [str(tmp_path / "bad.toml") if a == "BAD" else a for a in argv]
    argv += ["--out", str(tmp_path / "o")]

    def refuse(*args, **kwargs):
        raise AssertionError("a run started despite bad input")

    monkeypatch.setattr("experiments.run_command.run_tables", refuse)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert err.startswith("social-affect run: error: ")
    assert message in err
    assert not (tmp_path / "o").exists()


def test_cli_refuses_a_foreign_folder_before_running(tmp_path, capsys, monkeypatch):
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "notes.txt").write_text("mine")
    monkeypatch.setattr(
        "experiments.run_command.run_tables", lambda *a, **k: pytest.fail("ran before checking")
    )
    assert cli.main(["run", "empathy", "--out", str(tmp_path / "o")]) == 2
    assert "pass --force" in capsys.readouterr().err
    assert (tmp_path / "o" / "notes.txt").read_text() == "mine"


def test_labels_without_locations_feed_contagion_and_record_no_node():
    data = _small(contagion=1.0)
    data["world"]["observe_locations"] = False
    frame = run_one(_resolve(data), 0)
    nodes = np.concatenate(frame["seen_nodes"].tolist())
    assert nodes.size and (nodes == -1).all()
    # lambda = 1 with exactly one seen label: the felt label is the seen one
    one = frame[frame["seen_agents"].map(len) == 1]
    assert len(one)
    assert (one["label"] == one["seen_labels"].map(lambda v: LABELS[v[0]])).all()


def _sender_and_reader(display: str, object_node: int) -> dict:
    """agent_0 shows labels from node 3 (next to node 5); agent_1, a ToM observer starting at
    leaf 1, cannot reach node 5 or node 11 before t = 3, so until then the object's place
    reaches it only through agent_0's labels."""
    return {
        "world": {
            "graph": "paper",
            "start": [3, 1],
            "object": object_node,
            "observe_others": "everyone",
            "observe_locations": True,
            "steps": 3,
        },
        "agents": {"count": 2, "display": display, "tom": True},
    }


def _reader_belief_at_5(display: str, object_node: int, seeds: range) -> np.ndarray:
    resolved = _resolve(_sender_and_reader(display, object_node))
    beliefs = []
    for seed in seeds:
        frame = run_one(resolved, seed)
        row = frame[(frame["agent"] == "agent_1") & (frame["t"] == 2)].iloc[0]
        beliefs.append(row["q_object"][5])
    return np.array(beliefs)


def test_a_random_displayers_labels_say_nothing_about_where_the_object_is():
    seeds = range(40)
    # Honest labels carry the object's place: the reader's belief at node 5 differs with it.
    honest_here = _reader_belief_at_5("honest", 5, seeds)
    honest_away = _reader_belief_at_5("honest", 11, seeds)
    assert honest_here.mean() > honest_away.mean() + 0.05
    # Random labels come from their own stream, whatever the world: the reader's update is the
    # same, seed by seed, whether the object is at node 5 or elsewhere.
    random_here = _reader_belief_at_5("random", 5, seeds)
    random_away = _reader_belief_at_5("random", 11, seeds)
    np.testing.assert_allclose(random_here, random_away, rtol=0, atol=1e-15)
    assert random_here.std() > 0  # the labels did move the belief


def test_summary_says_what_each_condition_changes_against_the_base(tmp_path):
    out = tmp_path / "empathy"
    args = _args(experiment="empathy", seeds=1, conditions="baseline,tom,tom_contagion")
    assert command(types.SimpleNamespace(**{**vars(args), "out": str(out)})) == 0
    text = (out / "summary.md").read_text()
    conditions = text.split("## Conditions")[1].split("## Task")[0]
    rows = {
        line.split(" | ")[0].strip("| "): line.split(" | ")[1].strip("| ")
        for line in conditions.splitlines()
        if line.startswith("| ") and "---" not in line and "changes |" not in line
    }
    assert rows == {
        "baseline": "the base",
        "tom": "agents.tom = true",
        "tom_contagion": "agents.tom = true, agents.contagion = 0.5",
    }
    # the tables agree with the provenance the analyse report reads its differences from
    resolved = json.loads((out / "provenance.json").read_text())["conditions"]
    assert resolved["tom"]["agents"]["tom"] is True
    assert resolved["baseline"]["agents"]["tom"] is False


def test_what_a_condition_changes_is_what_differs_once_resolved():
    data = _small(tom=False)
    data["conditions"] = {
        "same": {"agents.tom": False},  # sets what the base has: no change
        "noisy": {"agents.tom_noise": 0.3, "world.graph_params.rows": 4},
        "spread": {"world.start": "spread"},
    }
    experiment = experiment_from_dict(data, "t")
    assert experiment.changes("same") == {}
    assert experiment.changes("noisy") == {"world.graph_params.rows": 4, "agents.tom_noise": 0.3}
    # --agents applies to every condition, so it is no condition's change ...
    assert experiment.changes("noisy", {"agents.count": 3}) == experiment.changes("noisy")
    # ... unless the base cannot take it (its start list has one node per agent): then the
    # base as written is the reference, and the count is a change against it
    assert experiment.changes("spread", {"agents.count": 5}) == {
        "world.start": "spread",
        "agents.count": 5,
    }
    from experiments.experiment import UNSET, changes_text, setting_changes

    old = {"name": "x", "agents": {"tom": False, "gone": 1}, "world": {"start": [0, 1]}}
    new = {"name": "y", "agents": {"tom": True}, "world": {"start": [0, 2]}}
    assert setting_changes(new, old) == {
        "agents.tom": True,
        "world.start": [0, 2],
        "agents.gone": UNSET,
    }
    assert changes_text(setting_changes(new, old)) == (
        "agents.tom = true, world.start = [0, 2], agents.gone unset"
    )


def test_a_rerun_removes_the_analysis_of_the_old_traces(tmp_path, capsys):
    source = tmp_path / "tiny.toml"
    source.write_text(TINY)
    out = tmp_path / "out"
    assert command(_args(experiment=str(source), seeds=3, out=str(out))) == 0
    assert "removed" not in capsys.readouterr().out  # a fresh folder: nothing to remove
    assert cli.main(["analyse", str(out)]) == 0
    assert (out / "analysis" / "report.html").is_file()
    capsys.readouterr()
    assert command(_args(experiment=str(source), seeds=2, out=str(out))) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("wrote 48 trace rows") and "removed analysis/" in first
    assert not (out / "analysis").exists()
    assert sorted(read_traces(out / "traces.parquet")["seed"].unique()) == [0, 1]
    # a rerun with no analysis to remove says nothing of one
    assert command(_args(experiment=str(source), seeds=1, out=str(out))) == 0
    assert "removed" not in capsys.readouterr().out


def test_time_intervals_stay_within_T_when_T_is_known():
    # seed 0: agent_0 finds at t = 1, agent_1 never (T = 4); seed 1: neither; seed 2: both at 3
    frame = _summary_rows({0: {"agent_0": 1}, 1: {}, 2: {"agent_0": 3, "agent_1": 3}})
    runs = run_measures(frame, {"c": 4}).reset_index(drop=True)
    unbounded = summary_table(runs, ["c"]).set_index("measure")
    bounded = summary_table(runs, ["c"], steps={"c": 4}).set_index("measure")
    for measure in ("time_to_find", "group_time_to_find"):
        assert unbounded.loc[measure, "ci_high"] > 4  # the log scale alone passes T here
        assert 0 <= bounded.loc[measure, "ci_low"] <= bounded.loc[measure, "mean"]
        assert bounded.loc[measure, "mean"] <= bounded.loc[measure, "ci_high"] <= 4
        assert bounded.loc[measure, "interval"] == "logit t"
    assert bounded.loc["success_rate", "ci_high"] == unbounded.loc["success_rate", "ci_high"]


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal."""

    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize("terminal", [True, False])
def test_command_shows_a_bar_over_runs_only_on_a_terminal(tmp_path, monkeypatch, terminal):
    source = tmp_path / "tiny.toml"
    source.write_text(TINY)
    stderr = _Terminal() if terminal else io.StringIO()
    monkeypatch.setattr(sys, "stderr", stderr)
    assert command(_args(experiment=str(source), seeds=2, out=str(tmp_path / "out"))) == 0
    text = stderr.getvalue()
    if terminal:  # two conditions x two seeds, counted as they finish
        assert "tiny runs" in text and "4/4" in text
    else:
        assert text == ""
