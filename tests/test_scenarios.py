"""Tests for social_affect.scenarios: the paper's five scenarios and the model they imply."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from social_affect.scenarios import (
    PAPER_SCENARIOS,
    SearchScenario,
    get_scenario,
    object_prior,
    scenario_model,
    scenario_world,
    search_model,
)
from social_affect.spec import AgentSpec, Prior
from social_affect.worlds import grid_world, paper_world

# docs/design.md, the scenario table: (rows T, object node, absent state, remembered node)
DOCUMENTED_SCENARIOS = {
    "paper_s1": (30, 5, True, None),
    "paper_s2": (30, 5, True, 5),
    "paper_s3": (30, 5, True, 6),
    "paper_s4": (40, None, True, None),
    "paper_s5": (44, None, False, None),
}


@pytest.fixture(scope="module")
def world():
    return paper_world()


# --- the paper's scenarios ----------------------------------------------------------------------


def test_there_are_exactly_five_paper_scenarios():
    assert list(PAPER_SCENARIOS) == list(DOCUMENTED_SCENARIOS)


@pytest.mark.parametrize("name", list(DOCUMENTED_SCENARIOS))
def test_paper_scenarios_have_the_design_values(name):
    num_steps, object_node, absent_state, remembered = DOCUMENTED_SCENARIOS[name]
    s = get_scenario(name)
    assert s.name == name
    assert s.num_steps == num_steps
    assert s.object_node == object_node
    agent = s.agent
    assert agent.prior.absent_state is absent_state
    assert agent.prior.remembered == remembered
    assert agent.prior.kind == ("uniform" if remembered is None else "remembered")
    # shared settings: start at 0, precise prior softmax(5 onehot), p = 0.95, C = [1, 0],
    # horizon 4, gamma = alpha = 16, stochastic selection
    assert s.start_node == 0
    assert agent.prior.precision == 5.0
    assert agent.detection == 0.95
    assert agent.preference == 1.0
    assert agent.horizon == 4
    assert agent.gamma == 16.0
    assert agent.alpha == 16.0
    assert agent.selection == "stochastic"
    assert s.paper_narrative
    assert s.description


@pytest.mark.parametrize(
    ("name", "narrative"),
    [
        ("paper_s1", "Alert ⇒ Calm"),
        ("paper_s2", "Calm ⇒ Calmer"),
        ("paper_s3", "Calm ⇒ Angry ⇒ Decreasingly alert ⇒ Relaxed ⇒ Calm"),
        ("paper_s4", "Alert ⇒ Calm"),
        ("paper_s5", "Alert ⇒ Anger ⇔ Depression"),
    ],
)
def test_paper_narratives_are_table_two(name, narrative):
    assert get_scenario(name).paper_narrative == narrative


def test_get_scenario_rejects_unknown_names():
    with pytest.raises(ValueError, match=r"unknown scenario 'paper_s6'; known: paper_s1, paper_s2"):
        get_scenario("paper_s6")


@pytest.mark.parametrize("name", list(DOCUMENTED_SCENARIOS))
def test_scenario_world_is_the_paper_graph(name):
    world = scenario_world(get_scenario(name))
    assert_array_equal(world.adjacency, paper_world().adjacency)


# --- the scenario value -------------------------------------------------------------------------


def test_scenario_is_frozen():
    s = get_scenario("paper_s1")
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.num_steps = 2
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.agent.horizon = 2


def test_with_horizon_changes_only_the_horizon():
    s = get_scenario("paper_s3")
    t = s.with_horizon(6)
    assert t.agent.horizon == 6
    assert s.agent.horizon == 4  # the original is untouched
    assert dataclasses.replace(t, agent=dataclasses.replace(t.agent, horizon=4)) == s


def test_with_horizon_validates():
    with pytest.raises(ValueError, match=r"horizon must be an integer in 1\.\.100, got 0"):
        get_scenario("paper_s1").with_horizon(0)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"name": ""}, r"scenario name must be non-empty"),
        ({"num_steps": 0}, r"num_steps must be an integer >= 1, got 0"),
        ({"num_steps": 2.5}, r"num_steps must be an integer >= 1, got 2\.5"),
        ({"num_steps": True}, r"num_steps must be an integer >= 1, got True"),
        ({"start_node": -1}, r"start_node must be an integer >= 0, got -1"),
        ({"start_node": True}, r"start_node must be an integer >= 0, got True"),
        ({"start_node": 2.0}, r"start_node must be an integer >= 0, got 2\.0"),
        ({"object_node": "5"}, r"object_node must be an integer >= 0, got '5'"),
        ({"agent": "paper"}, r"agent must be an AgentSpec, got str"),
        (
            {
                "object_node": None,
                "agent": AgentSpec(detection=1.0, prior=Prior(absent_state=False)),
            },
            r"an absent object needs detection < 1 or an 'absent' state",
        ),
    ],
)
def test_scenario_validation(changes, message):
    fields = {"name": "x", "description": "", "num_steps": 3, **changes}
    with pytest.raises(ValueError, match=message):
        SearchScenario(**fields)


# the agent's settings are checked where the scenario now holds them: its AgentSpec and Prior
@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"horizon": -1}, r"horizon must be an integer in 1\.\.100, got -1"),
        ({"detection": 0.5}, r"detection must be a number in \(0\.5, 1\], got 0\.5"),
        ({"detection": 0.3}, r"detection must be a number in \(0\.5, 1\], got 0\.3"),
        ({"detection": 1.01}, r"detection must be a number in \(0\.5, 1\], got 1\.01"),
        ({"detection": float("nan")}, r"detection must be a number in \(0\.5, 1\], got nan"),
        ({"gamma": 0.0}, r"gamma must be a number > 0, got 0\.0"),
        ({"gamma": float("inf")}, r"gamma must be a number > 0, got inf"),
        ({"alpha": -1.0}, r"alpha must be a number > 0, got -1\.0"),
        ({"preference": float("inf")}, r"preference must be a finite number, got inf"),
        (
            {"selection": "greedy"},
            r"selection must be one of 'stochastic', 'deterministic', got 'greedy'",
        ),
    ],
)
def test_scenario_agent_validation(changes, message):
    with pytest.raises(ValueError, match=message):
        AgentSpec(**changes)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"precision": float("nan")}, r"prior precision must be a finite number, got nan"),
        (
            {"kind": "remembered", "remembered": 2.5},
            r"remembered must be a node index >= 0, got 2\.5",
        ),
        ({"absent_state": 1}, r"absent_state must be True or False, got 1"),
    ],
)
def test_scenario_prior_validation(changes, message):
    with pytest.raises(ValueError, match=message):
        Prior(**changes)


def test_scenario_accepts_boundary_values():
    s = SearchScenario(
        name="x",
        description="",
        num_steps=1,
        agent=AgentSpec(
            detection=1.0,
            horizon=1,
            prior=Prior(precision=-2.0),
            preference=0.0,
            selection="deterministic",
        ),
    )
    assert s.agent.detection == 1.0


# --- the object prior ---------------------------------------------------------------------------


def test_uniform_object_prior():
    assert_allclose(object_prior(13, True, None, 5.0), np.full(14, 1 / 14), atol=1e-15)
    assert_allclose(object_prior(13, False, None, 5.0), np.full(13, 1 / 13), atol=1e-15)


def test_precise_object_prior_by_hand():
    # softmax(5 onehot(5)) over 14 states: e^5 / (e^5 + 13) = 0.9194613 at node 5,
    # 1 / (e^5 + 13) = 0.0061953 elsewhere (including "absent")
    d = object_prior(13, True, 5, 5.0)
    z = math.exp(5.0) + 13.0
    expected = np.full(14, 1.0 / z)
    expected[5] = math.exp(5.0) / z
    assert_allclose(d, expected, atol=1e-15)
    assert d[5] == pytest.approx(0.9194613, abs=1e-7)
    assert d.sum() == pytest.approx(1.0, abs=1e-15)


def test_precise_object_prior_without_absent_state():
    # 13 states: e^5 / (e^5 + 12) at node 6
    d = object_prior(13, False, 6, 5.0)
    assert d.shape == (13,)
    assert d[6] == pytest.approx(math.exp(5.0) / (math.exp(5.0) + 12.0), abs=1e-15)
    assert int(np.argmax(d)) == 6


def test_very_precise_prior_does_not_overflow():
    d = object_prior(4, True, 2, 1000.0)
    assert np.isfinite(d).all()
    assert_allclose(d, [0, 0, 1, 0, 0], atol=1e-300)


def test_two_object_states_are_enough():
    assert_allclose(object_prior(1, True, None, 5.0), [0.5, 0.5])


@pytest.mark.parametrize(("num_nodes", "absent"), [(1, False), (0, True), (0, False)])
def test_object_prior_needs_two_states(num_nodes, absent):
    with pytest.raises(ValueError, match=r"object factor needs at least two states"):
        object_prior(num_nodes, absent, None, 5.0)


@pytest.mark.parametrize("node", [-1, 13, 14])
def test_remembered_node_must_be_a_node(node):
    # 13 is the index of the "absent" state, which is not a node
    with pytest.raises(ValueError, match=r"remembered_node must be a node in 0\.\.12"):
        object_prior(13, True, node, 5.0)


# --- the generative model of a scenario ---------------------------------------------------------


@pytest.mark.parametrize("name", list(DOCUMENTED_SCENARIOS))
def test_search_model_structure(world, name):
    s = get_scenario(name)
    m = scenario_model(s, world)
    absent = s.agent.prior.absent_state
    num_object = 14 if absent else 13
    assert m.num_states == (13, num_object)
    assert m.num_controls == (13, 1)
    assert m.num_obs == (13, 2)
    assert m.A_dependencies == ((0,), (0, 1))
    assert m.factor_names == ("location", "object")
    assert m.modality_names == ("location", "visibility")
    assert m.outcome_labels[1] == ("visible", "not visible")
    assert (m.state_labels[1][-1] == "absent") is absent
    # A1 = identity, B2 = identity, D1 = onehot(start), C = ([0] * 13, [1, 0])
    assert_array_equal(m.A[0], np.eye(13))
    assert_array_equal(m.B[1][:, :, 0], np.eye(num_object))
    assert_array_equal(m.D[0], np.eye(13)[0])
    assert_array_equal(m.C[0], np.zeros(13))
    assert_array_equal(m.C[1], [1.0, 0.0])
    assert_allclose(m.D[1], object_prior(13, absent, s.agent.prior.remembered, 5.0))


def test_search_model_visibility_entries(world):
    m = scenario_model(get_scenario("paper_s1"), world)
    a = m.A[1]
    for i in range(13):
        for j in range(14):
            expected = 0.0 if j == 13 else (0.95 if i == j else 0.05)
            assert a[0, i, j] == pytest.approx(expected, abs=1e-15)


def test_search_model_location_transitions(world):
    B = scenario_model(get_scenario("paper_s2"), world).B[0]
    for i in range(13):
        for k in range(13):
            j = k if world.adjacency[i, k] else i
            assert B[j, i, k] == 1.0
            assert B[:, i, k].sum() == 1.0


def test_search_model_uses_the_scenario_parameters():
    s = SearchScenario(
        name="g",
        description="",
        num_steps=5,
        start_node=3,
        object_node=1,
        agent=AgentSpec(
            prior=Prior(kind="remembered", remembered=2, precision=2.0, absent_state=False),
            detection=0.8,
            preference=3.0,
        ),
    )
    m = scenario_model(s, grid_world(2, 2))
    assert m.num_states == (4, 4)
    assert_array_equal(m.D[0], [0, 0, 0, 1])
    z = math.exp(2.0) + 3.0
    assert_allclose(m.D[1], [1 / z, 1 / z, math.exp(2.0) / z, 1 / z], atol=1e-15)
    assert_allclose(m.A[1][0], np.where(np.eye(4, dtype=bool), 0.8, 0.2), atol=1e-15)
    assert_array_equal(m.C[1], [3.0, 0.0])
    same = search_model(grid_world(2, 2), s.agent, start_node=3)
    for a, b in zip(m.A + m.B + m.C + m.D, same.A + same.B + same.C + same.D, strict=True):
        assert_array_equal(a, b)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"start_node": 13}, r"start node 13 is not in the graph \(0\.\.12\)"),
        ({"object_node": 20}, r"object node 20 is not in the graph \(0\.\.12\)"),
        (
            {"agent": AgentSpec(prior=Prior(kind="remembered", remembered=13))},
            r"remembered_node must be a node in 0\.\.12",
        ),
    ],
)
def test_search_model_rejects_nodes_outside_the_graph(world, changes, message):
    s = dataclasses.replace(get_scenario("paper_s1"), **changes)
    with pytest.raises(ValueError, match=message):
        scenario_model(s, world)
    with pytest.raises(ValueError, match=message):
        scenario_world(s)
