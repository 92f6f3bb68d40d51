"""Regression tests for library bugs found while writing the unit tests.

Each pins a documented contract that an earlier version broke.
"""

from __future__ import annotations

import math
import os

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from social_affect import emotion, plotting, seeding, traces
from social_affect.model import GenerativeModel
from social_affect.scenarios import get_scenario, scenario_model
from social_affect.worlds import paper_world

EDGES = [(22.5, "happy"), (67.5, "excited"), (112.5, "alert"), (157.5, "angry"),
         (202.5, "sad"), (247.5, "depressed"), (292.5, "calm"), (337.5, "relaxed")]  # fmt: skip


@pytest.mark.parametrize(("edge", "label_below"), EDGES)
def test_emotion_label_just_below_an_edge_is_the_lower_sector(edge, label_below):
    # [c - 22.5, c + 22.5) is half-open: the largest double below an edge is still inside
    # the lower sector. label_index adds 22.5 first, and the sum rounds up onto the edge.
    angle = math.nextafter(edge, 0.0)
    assert angle < edge
    assert emotion.label_of(angle) == label_below


def test_emotion_polar_angle_is_below_360():
    # V > 0, A a hair below 0: atan2 gives -5.7e-17 degrees, and mod 360 rounds to 360.0
    _, angle = emotion.polar(0.1, -1e-18)
    assert 0.0 <= angle < 360.0


def test_model_error_reports_a_column_sum_that_exists():
    # column sums 1.2 and 0.5: the worst is 0.5; the message must not invent 1.5
    rng_a = np.array([[0.6, 0.25], [0.6, 0.25]])
    with pytest.raises(ValueError, match=r"sums to 0\.5 "):
        GenerativeModel(
            A=[rng_a], B=[np.eye(2)[:, :, None]], C=[np.zeros(2)], D=[np.array([0.5, 0.5])]
        )


def test_model_log_c_is_read_only():
    model = scenario_model(get_scenario("paper_s1"), paper_world())
    with pytest.raises(ValueError, match="read-only"):
        model.log_C[1][0] = 0.0  # would silently change every later utility


def test_seeding_non_integer_agent_index_gets_a_clear_error():
    with pytest.raises(ValueError, match="agent_index"):
        seeding.agent_rng(0, 1.5)
    with pytest.raises(ValueError, match="agent_index"):
        seeding.agent_rng(0, True)


def test_traces_write_json_names_the_unserialisable_type(tmp_path):
    with pytest.raises(TypeError, match="object"):
        traces.write_json({"a": object()}, tmp_path / "p.json")


def _frame(agents: int = 1, num_states: int = 14) -> pd.DataFrame:
    rows = [
        {"run_id": "r-seed0", "scenario": "r", "seed": 0, "agent": f"agent_{a}", "t": t,
         "node": 0, "action": 0, "visible": False, "found": False, "utility": 0.0,
         "expected_utility": 0.0, "valence": 0.1, "entropy": 1.0, "arousal": 0.2,
         "radius": 0.3, "angle_deg": 60.0, "label": "excited",
         "q_object": np.full(num_states, 1 / num_states)}
        for a in range(agents) for t in range(3)
    ]  # fmt: skip
    return traces.traces_frame(rows)


def test_plotting_bad_state_labels_do_not_leak_a_figure(tmp_path):
    plt.close("all")
    with pytest.raises(ValueError, match="state labels"):
        plotting.beliefs_figure(_frame(), tmp_path / "b.png", object_node=5, state_labels=["a"])
    leaked = plt.get_fignums()
    plt.close("all")
    assert leaked == []


def test_plotting_rejects_two_agents_mixed(tmp_path):
    # one run_id, two agents: the trajectory would zig-zag between agents at each t
    with pytest.raises(ValueError, match="agent"):
        plotting.circumplex_figure(_frame(agents=2), tmp_path / "c.png")
    plt.close("all")


def test_hypothesis_runs_derandomised():
    # a mutant must not survive a run by luck of the draw (tests/conftest.py)
    from hypothesis import settings

    if os.environ.get("HYPOTHESIS_PROFILE", "derandomized") == "derandomized":
        assert settings.default.derandomize is True


# --- agent and planning contracts (social_affect/agent.py, social_affect/planning/) ----------


def test_agent_settings_defaults_are_the_papers():
    import inspect

    from social_affect.agent import agent_step, read_affect
    from social_affect.spec import AgentSpec

    defaults = AgentSpec()
    # horizon 4, policy and action precision 16, sampled actions (docs/design.md, "Planning")
    assert (defaults.horizon, defaults.gamma, defaults.alpha) == (4, 16.0, 16.0)
    step = inspect.signature(agent_step).parameters
    assert defaults.selection == "stochastic" and step["planner"].default == "auto"
    assert (step["readout_modality"].default, step["readout_factor"].default) == (1, 1)
    readout = inspect.signature(read_affect).parameters
    assert (readout["readout_modality"].default, readout["readout_factor"].default) == (1, 1)


def test_agent_step_hands_the_planner_exactly_its_settings(monkeypatch):
    from social_affect import agent
    from social_affect.agent import agent_step
    from social_affect.spec import AgentSpec

    seen = {}
    real_choice, real_draw = agent.recursion_choice, agent.draw_control

    def choice(model, qs, horizon, gamma, mode, alpha, draw):
        # the recursion plans and, in its kernel, selects: it needs all three settings
        seen["horizon"], seen["gamma"], seen["alpha"] = horizon, gamma, alpha
        return real_choice(model, qs, horizon, gamma, mode, alpha, draw)

    def draw(marginal, alpha, *args, **kwargs):
        seen["drawn with"] = alpha
        return real_draw(marginal, alpha, *args, **kwargs)

    monkeypatch.setattr(agent, "recursion_choice", choice)
    monkeypatch.setattr(agent, "draw_control", draw)
    model = scenario_model(get_scenario("paper_s1"), paper_world())
    settings = AgentSpec(horizon=3, gamma=7.5, alpha=2.25)
    agent_step(model, settings, model.D, (0, 1), np.random.default_rng(0))
    assert seen == {"horizon": 3, "gamma": 7.5, "alpha": 2.25}
    seen.clear()  # the enumerator's marginal is drawn from in Python
    agent_step(model, settings, model.D, (0, 1), np.random.default_rng(0), planner="enumerate")
    assert seen == {"drawn with": 2.25}


def test_read_affect_predicts_at_the_observed_location_not_the_location_prior():
    # A location prior split between node 0 and node 5 (the remembered node of paper_s2);
    # the agent observes itself at 0, so EU is that of node 0 (P(visible) = 0.05 + 0.85 / Z),
    # not a mixture with node 5 where it would expect to see the object.
    from social_affect.agent import read_affect
    from social_affect.inference import exact_posterior, marginals

    model = scenario_model(get_scenario("paper_s2"), paper_world())
    location = np.zeros(13)
    location[[0, 5]] = 0.5
    prior = (location, model.D[1])
    obs = (0, 1)
    joint, _ = exact_posterior(model, prior, obs)
    readout = read_affect(model, prior, marginals(joint), obs)
    z = math.exp(5.0) + 13.0
    p_visible = 0.05 + 0.85 / z
    log_c = model.log_C[1]
    assert readout.expected_utility == pytest.approx(
        p_visible * log_c[0] + (1 - p_visible) * log_c[1], abs=1e-12
    )
    assert readout.valence == pytest.approx(-p_visible, abs=1e-12)


@pytest.mark.parametrize("largest", [0.9, 0.99, 1.0 - 1e-6])
def test_recursion_blocker_refuses_a_location_belief_that_is_not_one_hot(largest):
    from social_affect.planning import recursion_blocker

    model = scenario_model(get_scenario("paper_s1"), paper_world())
    location = np.full(13, (1.0 - largest) / 12)
    location[0] = largest
    assert "not one-hot" in recursion_blocker(model, (location, model.D[1]))
    assert recursion_blocker(model, (np.eye(13)[0], model.D[1])) is None


@pytest.mark.parametrize(
    "E",
    [
        np.full(13, -1.0 / 13),
        np.array([np.nan] + [1.0 / 12] * 12),
        np.array([np.inf] + [0.0] * 12),
        np.full(12, 1.0 / 12),
        np.full((13, 1), 1.0 / 13),
    ],
)
def test_action_marginals_rejects_a_bad_policy_prior(E):
    from social_affect.planning import action_marginals

    model = scenario_model(get_scenario("paper_s1"), paper_world())
    with pytest.raises(ValueError, match="E must be"):
        action_marginals(model, (np.eye(13)[0], model.D[1]), 1, 16.0, E=E)
