"""The runner: the environment-driven baseline equals the direct one, and traces hold together."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from experiments.runner import run_scenario
from social_affect.scenarios import PAPER_SCENARIOS
from social_affect.traces import traces_frame
from social_affect.worlds import move_targets, paper_world


@pytest.fixture(scope="module")
def env_and_direct():
    frames = {}
    for driver in ("env", "direct"):
        rows = [
            row
            for s in PAPER_SCENARIOS.values()
            for seed in range(3)
            for row in run_scenario(s, seed, driver=driver)
        ]
        frames[driver] = traces_frame(rows)
    return frames


def test_baseline_through_the_environment_equals_the_direct_world(env_and_direct):
    pd.testing.assert_frame_equal(env_and_direct["env"], env_and_direct["direct"])


def test_rows_per_run_follow_the_paper(env_and_direct):
    counts = env_and_direct["env"].groupby("scenario")["run_id"].value_counts()
    expected = {"paper_s1": 30, "paper_s2": 30, "paper_s3": 30, "paper_s4": 40, "paper_s5": 44}
    for (scenario, _), count in counts.items():
        assert count == expected[scenario]


def test_moves_follow_the_graph_and_found_accumulates(env_and_direct):
    next_node = move_targets(paper_world().adjacency)
    for _, run in env_and_direct["env"].groupby("run_id"):
        run = run.sort_values("t")
        nodes, actions = run["node"].to_numpy(), run["action"].to_numpy()
        np.testing.assert_array_equal(nodes[1:], next_node[nodes[:-1], actions[:-1]])
        np.testing.assert_array_equal(
            run["found"].to_numpy(), np.logical_or.accumulate(run["visible"].to_numpy())
        )
        scenario = PAPER_SCENARIOS[run["scenario"].iloc[0]]
        expected_visible = nodes == (
            scenario.object_node if scenario.object_node is not None else -1
        )
        np.testing.assert_array_equal(run["visible"].to_numpy(), expected_visible)


def test_same_seed_same_trace_and_seeds_differ():
    s1 = PAPER_SCENARIOS["paper_s1"]
    a, b = traces_frame(run_scenario(s1, 4)), traces_frame(run_scenario(s1, 4))
    pd.testing.assert_frame_equal(a, b)
    others = [traces_frame(run_scenario(s1, seed))["node"].tolist() for seed in range(5)]
    assert len({tuple(nodes) for nodes in others}) > 1  # the uniform prior makes seeds wander


def test_beliefs_stay_normalised_and_readouts_finite(env_and_direct):
    frame = env_and_direct["env"]
    sums = frame["q_object"].map(lambda q: float(np.sum(q)))
    np.testing.assert_allclose(sums, 1.0, atol=1e-12)
    numeric = frame[
        ["utility", "expected_utility", "valence", "entropy", "arousal", "radius", "angle_deg"]
    ].to_numpy()
    assert np.isfinite(numeric).all()
    assert frame["arousal"].between(-1, 1).all()
    assert frame["angle_deg"].between(0, 360, inclusive="left").all()


def test_unknown_driver_is_rejected():
    with pytest.raises(ValueError, match="driver"):
        run_scenario(PAPER_SCENARIOS["paper_s1"], 0, driver="gym")


@settings(max_examples=25, deadline=None)
@given(
    name=st.sampled_from(sorted(PAPER_SCENARIOS)),
    seed=st.integers(0, 2**32 - 1),
    horizon=st.integers(1, 5),
)
def test_same_seed_gives_identical_traces_on_either_driver(name, seed, horizon):
    scenario = PAPER_SCENARIOS[name].with_horizon(horizon)
    first = traces_frame(run_scenario(scenario, seed, driver="env"))
    again = traces_frame(run_scenario(scenario, seed, driver="env"))
    direct = traces_frame(run_scenario(scenario, seed, driver="direct"))
    pd.testing.assert_frame_equal(first, again)
    pd.testing.assert_frame_equal(first, direct)


def test_a_one_row_run_takes_no_step():
    scenario = dataclasses.replace(PAPER_SCENARIOS["paper_s2"], num_steps=1)
    env_rows = run_scenario(scenario, 0, driver="env")
    assert len(env_rows) == 1
    assert env_rows[0]["node"] == 0
    pd.testing.assert_frame_equal(
        traces_frame(env_rows), traces_frame(run_scenario(scenario, 0, driver="direct"))
    )
