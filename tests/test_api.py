"""The notebook front door: the README's example runs as written, and the functions return
what the commands write."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

import experiments.api as sa
from experiments import cli
from social_affect.traces import read_traces

README = Path(__file__).resolve().parents[1] / "README.md"


def readme_example() -> str:
    text = README.read_text()
    found = re.search(
        r"<!-- notebook:begin -->\n```python\n(.*?)```\n<!-- notebook:end -->", text, re.S
    )
    assert found, "README.md has no notebook example between its markers"
    return found.group(1)


@pytest.fixture(scope="module")
def example() -> dict:
    namespace: dict = {}
    exec(compile(readme_example(), str(README), "exec"), namespace)
    return namespace


def test_the_readme_example_runs_and_returns_values(example):
    tom = example["tom"]
    assert (tom.condition, tom.num_agents) == ("tom", 6)
    traces = example["traces"]
    assert set(traces["condition"]) == {"tom"} and traces["seed"].nunique() == 3
    assert len(traces) == 3 * 6 * tom.world.steps
    assert isinstance(example["figure"], Figure) and example["figure"].axes
    outcomes = example["tables"].frames["run_outcomes"]
    assert len(outcomes) == 3 and outcomes["success_rate"].between(0, 1).all()
    assert sorted(example["paper"]["scenario"].unique()) == [f"paper_s{i}" for i in range(1, 6)]


def test_the_readme_policy_drives_its_agents_beside_user_code(example):
    mixed = example["mixed"]
    steps = example["tom"].world.steps
    assert sorted(mixed["agent"].unique()) == [f"agent_{i}" for i in range(4)]
    assert len(mixed) == 4 * steps
    # the same run with every agent an active-inference agent differs: the user's agents
    # stand still and show "calm", so what agents 0-3 see is not the same
    alone = sa.run_one(example["tom"], 0)
    alone = alone[alone["agent"].isin(mixed["agent"].unique())].reset_index(drop=True)
    assert len(alone) == len(mixed)
    assert not alone["seen_labels"].map(tuple).equals(mixed["seen_labels"].map(tuple))


def test_run_gives_the_rows_the_command_writes(tmp_path):
    out = tmp_path / "empathy"
    status = cli.main(["run", "empathy", "--seeds", "2", "--agents", "3", "--out", str(out)])
    assert status == 0
    written = read_traces(out / "traces.parquet")
    ours = sa.run("empathy", seeds=2, overrides={"agents.count": 3})
    pd.testing.assert_frame_equal(ours, written, check_exact=True)
    # one condition by name, seeds given as a list
    tom = sa.run("empathy", seeds=[1], conditions=["tom"], overrides={"agents.count": 3})
    expected = written[(written["condition"] == "tom") & (written["seed"] == 1)]
    pd.testing.assert_frame_equal(tom, expected.reset_index(drop=True), check_exact=True)


def test_resolve_and_run_refuse_what_they_cannot_do():
    tom = sa.load_experiment("empathy").resolve("tom")
    with pytest.raises(ValueError, match="a resolved condition takes no further"):
        sa.resolve(tom, overrides={"agents.count": 2})
    with pytest.raises(ValueError, match="seeds must be >= 1"):
        sa.run(tom, seeds=0)
    with pytest.raises(ValueError, match="seeds must name at least one seed"):
        sa.run(tom, seeds=[])
    with pytest.raises(ValueError, match="unknown condition 'nope'"):
        sa.resolve("empathy", conditions=["nope"])


def test_metrics_need_the_world_for_graph_measures():
    tom = sa.load_experiment("empathy").resolve("tom", {"agents.count": 3})
    traces = sa.run(tom, seeds=2)
    without = sa.compute_metrics(traces)
    assert "assortativity" not in without.frames["steps"]
    assert any("assortativity" in name for name, _, _ in without.not_applicable)
    with_world = sa.compute_metrics(traces, tom)
    assert with_world.frames["steps"]["assortativity"].notna().any()
    # the same tables with a World as with the condition that holds it
    other = sa.compute_metrics(traces, tom.graph)
    pd.testing.assert_frame_equal(other.frames["steps"], with_world.frames["steps"])


def test_make_env_is_the_world_run_meets():
    tom = sa.load_experiment("empathy").resolve("tom", {"agents.count": 3})
    env = sa.make_env(tom)
    observations, _ = env.reset(seed=5)
    first = sa.run(tom, seeds=[5])
    first = first[first["t"] == 0]
    assert [int(observations[a]["location"]) for a in first["agent"]] == first["node"].tolist()
    assert [bool(observations[a]["visible"]) for a in first["agent"]] == first["visible"].tolist()


def test_the_front_door_picks_no_backend_and_draws_no_pyplot():
    code = (
        "import sys, matplotlib\n"
        "before = matplotlib.get_backend()\n"
        "import experiments.api\n"
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'\n"
        "assert matplotlib.get_backend() == before, matplotlib.get_backend()\n"
    )
    env = {"MPLBACKEND": "svg", "PATH": "", "PYTHONPATH": str(README.parent)}
    result = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_the_agent_spec_is_the_one_the_scenarios_hold():
    s3 = sa.PAPER_SCENARIOS["paper_s3"]
    assert isinstance(s3.agent, sa.AgentSpec)
    assert s3.agent.prior == sa.Prior(kind="remembered", remembered=6)
    assert np.isclose(s3.agent.gamma, 16.0)
