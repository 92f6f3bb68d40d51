"""Tests for experiments.experiment: TOML experiments, conditions, overrides and validation."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from experiments import toml_source
from experiments.experiment import (
    AGENT_FIELDS,
    DEFAULT_CONDITION,
    MAX_AGENTS,
    MAX_STEPS,
    Experiment,
    experiment_from_dict,
    load_experiment,
    preset_names,
)

BASE = {
    "world": {"graph": "paper", "object": 5, "steps": 10},
    "agents": {"count": 3},
}


def _experiment(**sections) -> Experiment:
    data = copy.deepcopy(BASE)
    for key, value in sections.items():
        if isinstance(value, dict) and key in data:
            data[key].update(value)
        else:
            data[key] = value
    return experiment_from_dict(data, "test")


# ---- presets ---------------------------------------------------------------------------------


def test_presets_are_listed_without_sweeps():
    names = preset_names()
    assert {"empathy", "empathy_grid", "crowd"} <= set(names)
    assert not any(n.endswith("_sweep") for n in names)


def test_empathy_preset_is_the_issue_setting():
    experiment = load_experiment("empathy")
    assert experiment.condition_names == (
        "baseline",
        "tom",
        "contagion",
        "tom_contagion",
        "tom_like_me",
    )
    expected = {
        "baseline": (False, 0.0, "tracked"),
        "tom": (True, 0.0, "tracked"),
        "contagion": (False, 0.5, "tracked"),
        "tom_contagion": (True, 0.5, "tracked"),
        "tom_like_me": (True, 0.0, "like_me"),
    }
    for condition, (tom, contagion, tom_model) in expected.items():
        r = experiment.resolve(condition)
        assert r.num_nodes == 13 and r.num_agents == 4
        assert r.start_nodes == (0, 0, 0, 0)
        assert r.world.object == 5 and r.world.steps == 30
        assert (r.world.observe_others, r.world.radius) == ("radius", 1)
        assert r.world.observe_locations and r.displays
        for agent in r.agent_specs:
            assert agent.display == "honest" and agent.prior.kind == "uniform"
            assert agent.prior.absent_state
            assert (agent.tom, agent.contagion, agent.tom_model) == (tom, contagion, tom_model)
            assert (agent.tom_noise, agent.tom_standin) == (0.1, "self")
            assert (agent.detection, agent.preference, agent.horizon) == (0.95, 1.0, 4)
            assert (agent.gamma, agent.alpha, agent.selection) == (16.0, 16.0, "stochastic")
        config = r.env_config
        assert config.displays and config.observe_locations and config.max_cycles == 29


def test_empathy_grid_and_crowd_presets():
    grid = load_experiment("empathy_grid")
    assert grid.condition_names[-1] == "tom_like_me"
    assert grid.resolve("tom_like_me").agents.tom_model == "like_me"
    assert grid.condition_names[:4] == ("baseline", "tom", "contagion", "tom_contagion")
    r = grid.resolve("tom")
    assert r.num_nodes == 100 and r.world.object == "random"
    assert r.world.radius == 2 and r.world.steps == 60
    assert r.env_config.object_spec == ("random",)
    crowd = load_experiment("crowd").resolve(DEFAULT_CONDITION)
    assert crowd.num_agents == 1000 and crowd.num_nodes == 100 and crowd.world.steps == 30
    assert crowd.start_nodes == tuple(i % 100 for i in range(1000))
    assert crowd.world.radius == 1
    # renumbered indices are translated into the grid's (row, col) labels for the env
    assert crowd.env_config.start_index == crowd.start_nodes


def test_load_from_a_file_uses_its_stem_as_name(tmp_path):
    path = tmp_path / "my_run.toml"
    path.write_text('[world]\ngraph = "ring"\ngraph_params = { n = 5 }\n[agents]\ncount = 2\n')
    experiment = load_experiment(path)
    assert experiment.name == "my_run"
    assert experiment.condition_names == (DEFAULT_CONDITION,)
    assert experiment.resolve(DEFAULT_CONDITION).num_nodes == 5
    path.write_text('name = "other"\n' + path.read_text())
    assert load_experiment(str(path)).name == "other"


# ---- conditions and overrides ------------------------------------------------------------------


def test_precedence_base_condition_overrides():
    experiment = _experiment(
        agents={"contagion": 0.1, "horizon": 3},
        conditions={"a": {"agents.contagion": 0.4}, "b": {}},
    )
    assert experiment.resolve("b").agents.contagion == 0.1
    assert experiment.resolve("a").agents.contagion == 0.4
    assert experiment.resolve("a").agents.horizon == 3
    r = experiment.resolve("a", {"agents.contagion": 0.9, "world.radius": 2})
    assert (r.agents.contagion, r.world.radius, r.agents.horizon) == (0.9, 2, 3)
    # resolving never changes the experiment itself
    assert experiment.resolve("a").agents.contagion == 0.4


def test_nested_and_quoted_dotted_keys_agree():
    quoted = _experiment(conditions={"c": {"agents.tom": True, "world.radius": 2}})
    nested = _experiment(conditions={"c": {"agents": {"tom": True}, "world": {"radius": 2}}})
    assert quoted.resolve("c").as_dict() == nested.resolve("c").as_dict()


def test_graph_params_subkey_override_merges():
    experiment = _experiment(world={"graph": "grid", "graph_params": {"rows": 3, "cols": 4}})
    r = experiment.resolve(DEFAULT_CONDITION, {"world.graph_params.rows": 5})
    assert dict(r.world.graph_params) == {"rows": 5, "cols": 4}
    assert r.num_nodes == 20


def test_each_overrides_single_agents():
    experiment = _experiment(
        agents={"horizon": 2, "each": [{"index": 1, "horizon": 3, "display": "random"}]}
    )
    agents = experiment.resolve(DEFAULT_CONDITION).agent_specs
    assert [a.horizon for a in agents] == [2, 3, 2]
    assert [a.display for a in agents] == ["honest", "random", "honest"]


def test_remembered_prior_and_start_per_agent():
    experiment = _experiment(
        world={"start": [0, 3, 6]},
        agents={"prior": {"remembered": 6, "precision": 5}},
    )
    r = experiment.resolve(DEFAULT_CONDITION)
    assert r.start_nodes == (0, 3, 6)
    prior = r.agents.prior
    d = prior.vector(13)
    assert d.shape == (14,) and np.isclose(d.sum(), 1.0) and d.argmax() == 6
    assert d[6] / d[0] == pytest.approx(np.exp(5.0))
    assert prior.as_value() == {"remembered": 6, "precision": 5.0, "absent_state": True}


def test_as_dict_round_trips_with_numbers_never_booleans():
    experiment = _experiment(
        agents={"detection": 1, "preference": 2, "contagion": 1, "tom_noise": 1, "tom": True},
        conditions={"x": {"agents.count": 2}},
    )
    r = experiment.resolve("x")
    data = r.as_dict()
    for name in ("detection", "preference", "tom_noise", "contagion", "gamma", "alpha"):
        assert type(data["agents"][name]) is float
    assert data["agents"]["count"] == 2 and data["agents"]["tom"] is True
    again = experiment_from_dict(data, "ignored").resolve(DEFAULT_CONDITION)
    assert again.as_dict() == data
    assert again.agent_specs == r.agent_specs


def test_resolved_experiment_pickles():
    r = load_experiment("empathy").resolve("tom")
    r.env_config  # noqa: B018 -- cached values travel too
    again = pickle.loads(pickle.dumps(r))
    assert again.as_dict() == r.as_dict()
    assert again.env_config.start_index == r.env_config.start_index


def test_display_none_turns_env_displays_off():
    r = _experiment(agents={"display": "none"}).resolve(DEFAULT_CONDITION)
    assert not r.displays and not r.env_config.displays


# ---- bad input ---------------------------------------------------------------------------------

BAD = [
    # (sections, substrings the message must contain)
    ({"agents": {"tomm": True}}, ["agents: unknown key 'tomm'", "allowed keys: count, prior"]),
    ({"world": {"radus": 1}}, ["world: unknown key 'radus'", "observe_others"]),
    ({"seeds": 3}, ["unknown key 'seeds'", "allowed keys: name, description, world"]),
    (
        {"agents": {"each": [{"index": 0, "count": 2}]}},
        ["agents.each[0]: unknown key 'count'", "allowed keys: index, prior"],
    ),
    (
        {"conditions": {"c": {"agents.tomm": True}}},
        ["conditions.c: unknown key 'agents.tomm'", "agents.tom"],
    ),
    ({"agents": {"horizon": "4"}}, ['agents.horizon = "4"', "an integer in 1..100"]),
    ({"agents": {"horizon": 2.0}}, ["agents.horizon = 2.0", "an integer in 1..100"]),
    ({"agents": {"horizon": 10**9}}, ["agents.horizon = 1000000000", "an integer in 1..100"]),
    (
        {"agents": {"each": [{"index": 1, "horizon": 101}]}},
        ["agents.each[0].horizon = 101", "an integer in 1..100"],
    ),
    ({"agents": {"detection": True}}, ["agents.detection = true", "(0.5, 1]"]),
    ({"agents": {"tom": 1}}, ["agents.tom = 1", "true or false"]),
    ({"world": {"observe_locations": "yes"}}, ['world.observe_locations = "yes"', "true or false"]),
    (
        {"agents": {"tom": True}, "world": {"observe_locations": False}},
        ["agents.tom = true needs world.observe_locations = true"],
    ),
    (
        {"world": {"observe_locations": False}, "conditions": {"t": {"agents.tom": True}}},
        ["conditions.t: agents.tom = true needs world.observe_locations = true"],
    ),
    (
        {"agents": {"tom": True}, "world": {"observe_others": "none"}},
        ['agents.tom = true has nothing to read with world.observe_others = "none"'],
    ),
    (
        {"agents": {"display": "none"}, "conditions": {"t": {"agents.tom": True}}},
        ['conditions.t: agents.tom = true has nothing to read with agents.display = "none"'],
    ),
    ({"agents": {"contagion": 1.5}}, ["agents.contagion = 1.5", "[0, 1]"]),
    ({"agents": {"contagion": -0.1}}, ["agents.contagion = -0.1", "[0, 1]"]),
    ({"agents": {"tom_noise": 0}}, ["agents.tom_noise = 0", "(0, 1]"]),
    ({"agents": {"tom_noise": 0.0}}, ["agents.tom_noise = 0.0", "(0, 1]"]),
    (
        {"conditions": {"e": {"agents.tom_noise": 0}}},
        ["conditions.e: agents.tom_noise = 0", "(0, 1]"],
    ),
    (
        {"agents": {"each": [{"index": 2, "display": "none"}]}},
        ['agents.display = "honest"', 'beside agents.each[0].display = "none"'],
    ),
    (
        {"agents": {"display": "none", "each": [{"index": 1, "display": "random"}]}},
        ['agents.each[0].display = "random"', 'beside agents.display = "none"'],
    ),
    ({"agents": {"display": "shy"}}, ['agents.display = "shy"', '"honest", "random", "none"']),
    ({"agents": {"tom_standin": "other"}}, ['agents.tom_standin = "other"', '"self", "prior"']),
    ({"agents": {"prior": "flat"}}, ['agents.prior = "flat"', '"uniform", "uniform_no_absent"']),
    (
        {"agents": {"prior": {"remembered": 13}}},
        ["agents.prior.remembered = 13", "an integer in 0..12"],
    ),
    ({"agents": {"prior": {"node": 3}}}, ["agents.prior: unknown key 'node'", "remembered"]),
    ({"agents": {"count": 0}}, ["agents.count = 0", "an integer in 1..10000"]),
    ({"agents": {"count": 10**8}}, ["agents.count = 100000000", "an integer in 1..10000"]),
    (
        {"agents": {"each": [{"index": 3, "tom": False}]}},
        ["agents.each[0].index = 3", "an integer in 0..2"],
    ),
    (
        {"agents": {"each": [{"index": 1}, {"index": 1}]}},
        ["agents.each[1].index = 1", "already has an entry"],
    ),
    ({"agents": {"each": [{"tom": False}]}}, ["agents.each[0]: missing 'index"]),
    ({"world": {"start": [0, 1]}}, ["world.start = [0, 1] has 2 entries for 3 agents"]),
    ({"world": {"start": 13}}, ["world.start = 13", "an integer in 0..12"]),
    ({"world": {"start": "centre"}}, ['world.start = "centre"', 'a list of nodes or "spread"']),
    ({"world": {"object": 20}}, ["world.object = 20", '"random" or "absent"']),
    # the first index past the graph, and the first below it (N is "absent" in the engine)
    ({"world": {"object": 13}}, ["world.object = 13", "a node in 0..12"]),
    ({"world": {"object": -1}}, ["world.object = -1", "a node in 0..12"]),
    ({"world": {"start": -1}}, ["world.start = -1", "an integer in 0..12"]),
    ({"world": {"start": [0, 13, 1]}}, ["world.start[1] = 13", "an integer in 0..12"]),
    (
        {"world": {"graph": "ring", "graph_params": {"n": 10**6}}},
        ["world.graph_params = { n = 1000000 }: a run on its 1,000,000 nodes needs about"],
    ),
    (
        {"world": {"graph": "grid", "graph_params": {"rows": 1000, "cols": 1000}}},
        ["world.graph_params = { rows = 1000, cols = 1000 }", "the limit is 16 GiB"],
    ),
    (
        {
            "world": {"graph": "ring", "graph_params": {"n": 6}, "object": 5},
            "conditions": {"big": {"world.graph_params.n": 10**6}},
        },
        ["conditions.big: world.graph_params = { n = 1000000 }", "the limit is 16 GiB"],
    ),
    ({"world": {"object": "gone"}}, ['world.object = "gone"', '"random", "absent"']),
    ({"world": {"graph": "torus"}}, ['world.graph = "torus"', '"grid"']),
    (
        {"world": {"graph": "grid", "graph_params": {"rows": 3}}},
        ["world.graph_params = { rows = 3 }", "does not build a 'grid' graph"],
    ),
    ({"world": {"observe_others": "all"}}, ['world.observe_others = "all"', '"everyone"']),
    ({"world": {"steps": 0}}, ["world.steps = 0", "an integer in 1..100000"]),
    ({"world": {"steps": 10**8}}, ["world.steps = 100000000", "an integer in 1..100000"]),
    (
        {"conditions": {"long": {"world.steps": 100_001}}},
        ["conditions.long: world.steps = 100001", "an integer in 1..100000"],
    ),
    ({"world": {"radius": -1}}, ["world.radius = -1", "an integer >= 0"]),
    ({"agents": {"selection": "greedy"}}, ['agents.selection = "greedy"', '"deterministic"']),
    ({"agents": {"gamma": 0}}, ["agents.gamma = 0", "> 0"]),
    ({"conditions": {}}, ["conditions = {}", "a non-empty table"]),
    ({"conditions": {"a b": {}}}, ["conditions.a b: condition names"]),
    ({"name": "bad name"}, ['name = "bad name"']),
    (
        {"world": {"object": "absent"}, "agents": {"detection": 1.0, "prior": "uniform_no_absent"}},
        ["agents.detection = 1.0", "impossible"],
    ),
]


@pytest.mark.parametrize(("sections", "expected"), BAD)
def test_bad_experiments_name_path_value_and_allowed(sections, expected):
    _assert_refused_in_one_line(sections, expected)


def _assert_refused_in_one_line(sections, expected):
    with pytest.raises(ValueError) as caught:
        _experiment(**sections)
    message = str(caught.value)
    assert "\n" not in message
    for part in expected:
        assert part in message, message


def test_bad_overrides_name_their_origin():
    experiment = _experiment()
    with pytest.raises(ValueError, match=r"overrides: agents.count = -2 is not allowed"):
        experiment.resolve(DEFAULT_CONDITION, {"agents.count": -2})
    with pytest.raises(ValueError, match=r"overrides: unknown key 'agents.speed'"):
        experiment.resolve(DEFAULT_CONDITION, {"agents.speed": 2})
    with pytest.raises(ValueError, match=r"unknown condition 'nope'.*conditions: default"):
        experiment.resolve("nope")


def test_display_none_error_names_an_agent_that_has_a_display():
    # agent 0 keeps its own display while a condition turns the rest off: the message must
    # point at agent 0's "random", not at a "none" as if it clashed with itself
    with pytest.raises(ValueError) as caught:
        _experiment(
            agents={"each": [{"index": 0, "display": "random"}]},
            conditions={"x": {"agents.display": "none"}},
        )
    message = str(caught.value)
    assert 'agents.each[0].display = "random" is not allowed beside' in message, message
    assert 'agents.display = "none"' in message, message
    assert '"none" is not allowed' not in message, message


def test_where_a_value_came_from_leads_the_message():
    # observe_locations = false comes from the condition, tom from the base: the condition
    # still prefixes the whole sentence rather than being spliced into its middle
    with pytest.raises(ValueError) as caught:
        _experiment(agents={"tom": True}, conditions={"x": {"world.observe_locations": False}})
    message = str(caught.value)
    assert message.startswith(
        "conditions.x: agents.tom = true needs world.observe_locations = true: "
    ), message
    assert message.count("conditions.x") == 1, message
    # a prefix from both a condition and the overrides names both, once, in front
    experiment = _experiment(conditions={"x": {"agents.tom": True}})
    with pytest.raises(ValueError) as caught:
        experiment.resolve("x", {"world.observe_locations": False})
    assert str(caught.value).startswith(
        "conditions.x and overrides: agents.tom = true needs world.observe_locations = true"
    ), str(caught.value)


def test_the_largest_count_and_steps_are_accepted():
    # the bounds are inclusive; one more is refused (in BAD above)
    # (a million agents fit when they see nobody; parsing builds none of them one by one)
    _experiment(agents={"count": MAX_AGENTS}, world={"steps": MAX_STEPS, "observe_others": "none"})
    r = _experiment(world={"steps": MAX_STEPS}).resolve(DEFAULT_CONDITION)
    assert r.world.steps == MAX_STEPS
    with pytest.raises(ValueError, match=rf"agents.count = {MAX_AGENTS + 1} is not allowed"):
        _experiment(agents={"count": MAX_AGENTS + 1})


def test_the_horizon_bound_is_paper_horizons():
    # one bound for every way of giving a horizon: the paper command's and the files'
    from experiments.paper import MAX_HORIZON as PAPER_MAX_HORIZON
    from social_affect.spec import MAX_HORIZON

    assert MAX_HORIZON == PAPER_MAX_HORIZON
    r = _experiment(agents={"horizon": MAX_HORIZON}).resolve(DEFAULT_CONDITION)
    assert r.agents.horizon == MAX_HORIZON
    with pytest.raises(ValueError, match=rf"agents.horizon = {MAX_HORIZON + 1} is not allowed"):
        _experiment(agents={"horizon": MAX_HORIZON + 1})


def test_a_huge_graph_is_refused_with_its_estimate_before_anything_is_built():
    import tracemalloc

    from experiments.sections import MAX_RUN_BYTES, run_bytes

    tracemalloc.start()
    try:
        with pytest.raises(ValueError) as caught:
            _experiment(world={"graph": "ring", "graph_params": {"n": 10**6}})
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 50 * 2**20, peak  # the 931 GiB adjacency was never asked for
    need = sum(run_bytes(10**6, 0, 1, 0, False))
    assert need > MAX_RUN_BYTES
    assert f"needs about {need / 2**40:,.0f} TiB" in str(caught.value), str(caught.value)


def test_the_memory_estimate_counts_each_planning_group_and_the_agents():
    from experiments.sections import MAX_RUN_BYTES, planning_groups, run_bytes
    from social_affect.population import build_population

    # one group for 5,000 nodes fits; twelve groups (each their own detection) do not
    ring = {"graph": "ring", "graph_params": {"n": 5000}, "object": 0, "start": 0}
    assert (
        sum(run_bytes(5000, 12, 1, 4, True)) < MAX_RUN_BYTES < sum(run_bytes(5000, 12, 12, 4, True))
    )
    each = [{"index": i, "detection": 0.95 - 0.03 * i} for i in range(12)]
    with pytest.raises(ValueError, match=r"world.graph_params = \{ n = 5000 \}.*12 groups"):
        _experiment(world=ring, agents={"count": 12, "each": each})
    # the agents' part: 10,000 agents that all see each other on 5,000 nodes
    with pytest.raises(ValueError, match=r"^agents.count = 10000: a run of 10,000 agents on 5,000"):
        _experiment(world={**ring, "observe_others": "everyone"}, agents={"count": 10_000})
    # the group count is the population's own
    small = _experiment(
        agents={
            "count": 4,
            "each": [
                {"index": 1, "detection": 0.9},
                {"index": 2, "preference": 2.0},
                {"index": 3, "prior": "uniform_no_absent", "horizon": 2},
            ],
        }
    ).resolve(DEFAULT_CONDITION)
    population = build_population(small.graph, small.agent_specs)
    assert planning_groups(small.agents) == len(population.groups) == 4


@pytest.mark.parametrize(("model", "trackers"), [("tracked", 40), ("like_me", 0)])
def test_the_memory_estimate_bounds_a_measured_run(model, trackers):
    # tracemalloc's peak of a small run lies under the estimate, and within a factor of 2
    import tracemalloc

    from experiments.sections import run_bytes
    from experiments.simulation import run_table

    each = [{"index": 1, "detection": 0.8}]
    resolved = _experiment(
        world={"graph": "ring", "graph_params": {"n": 600}, "observe_others": "everyone"},
        agents={"count": 40, "each": each, "tom": True, "tom_model": model},
    ).resolve(DEFAULT_CONDITION, {"world.steps": 2})
    # once before measuring: the first run in a process loads (or compiles) the numba kernels,
    # a one-off cost of the process that tracemalloc sees and the estimate does not count
    run_table(resolved, 1)
    tracemalloc.start()
    try:
        run_table(resolved, 0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    estimate = sum(run_bytes(600, 40, 2, 4, True, tom_agents=trackers))
    assert peak <= estimate <= 2 * peak, (peak, estimate)


def test_every_agent_field_is_a_key():
    # each [agents] field can be set from a file and comes back under its own name
    experiment = _experiment()
    data = experiment.resolve(DEFAULT_CONDITION).as_dict()["agents"]
    assert set(AGENT_FIELDS) | {"count", "each"} == set(data)


def test_bad_files(tmp_path):
    with pytest.raises(ValueError, match=r"unknown experiment preset 'nope'; presets: .*empathy"):
        load_experiment("nope")
    with pytest.raises(ValueError, match="no experiment file at"):
        load_experiment(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[world\n")
    with pytest.raises(ValueError, match="is not valid TOML"):
        load_experiment(bad)


# ---- the TOML source both experiments and sweeps are read from ------------------------------


def test_presets_are_listed_by_kind():
    assert preset_names() == toml_source.preset_names("experiment")
    assert toml_source.preset_names("sweep") == ("contagion_sweep",)
    assert set(preset_names()).isdisjoint(toml_source.preset_names("sweep"))
    with pytest.raises(ValueError, match="unknown preset kind 'run'"):
        toml_source.preset_names("run")


def test_read_toml_names_the_kind_in_its_messages(tmp_path):
    with pytest.raises(ValueError, match=r"unknown sweep preset 'empathy'; presets: contagion"):
        toml_source.read_toml("empathy", "sweep")
    with pytest.raises(ValueError, match="no sweep file at"):
        toml_source.read_toml(tmp_path / "missing.toml", "sweep")
    path = tmp_path / "mine.toml"
    path.write_text('name = "x"\n')
    found = toml_source.read_toml(path, "experiment")
    assert (found.data, found.name, found.where, found.folder) == (
        {"name": "x"},
        "mine",
        str(path),
        tmp_path,
    )
    preset = toml_source.read_toml("empathy", "experiment")
    assert (preset.name, preset.where, preset.folder) == ("empathy", "preset empathy", None)


def test_show_writes_values_as_toml():
    assert toml_source.show({"start": -1, "on": True}) == "{ start = -1, on = true }"
    assert toml_source.show('say "hi"') == '"say \\"hi\\""'
    assert toml_source.show(list(range(8))) == "[0, 1, 2, 3, 4, 5, ...]"
    assert toml_source.show(np.bool_(False)) == "false"


def test_flatten_reads_nested_and_dotted_keys_alike():
    def never(prefix, table):
        return False

    table = {"agents": {"count": 2, "prior.remembered": 3}, "world.steps": 4}
    flat = toml_source.flatten(table, "grid", leaf=never)
    assert flat == {"agents.count": 2, "agents.prior.remembered": 3, "world.steps": 4}
    twice = {"agents.count": 2, "agents": {"count": 3}}
    assert toml_source.flatten(twice, "x", leaf=never) == {"agents.count": 3}  # the last wins
    with pytest.raises(ValueError, match=r"x: 'agents\.count' is given twice"):
        toml_source.flatten(twice, "x", leaf=never, strict=True)
    with pytest.raises(ValueError, match=r"x\.agents is an empty table"):
        toml_source.flatten({"agents": {}}, "x", leaf=never, strict=True)
    with pytest.raises(ValueError, match="x: keys must be strings, got 1"):
        toml_source.flatten({"agents": {1: 2}}, "x", leaf=never)
    with pytest.raises(ValueError, match="x = 3 is not allowed: expected a table of dotted"):
        toml_source.flatten(3, "x", leaf=never)


def test_check_dotted_matches_parts_and_any_key():
    allowed = ["world.steps", f"world.graph_params.{toml_source.ANY_KEY}"]
    toml_source.check_dotted("world.steps", "here", allowed)
    toml_source.check_dotted("world.graph_params.rows", "here", allowed)
    with pytest.raises(ValueError, match=r"here: unknown key 'world.graph_params'; allowed"):
        toml_source.check_dotted("world.graph_params", "here", allowed)


def test_an_empty_graph_params_override_sets_an_empty_table():
    experiment = _experiment(world={"graph": "ring", "graph_params": {"n": 13}})
    with pytest.raises(ValueError, match=r"world.graph_params = \{\} does not build a 'ring'"):
        experiment.resolve(DEFAULT_CONDITION, {"world": {"graph_params": {}}})
    resolved = experiment.resolve(DEFAULT_CONDITION, {"world": {"graph_params": {"n": 7}}})
    assert resolved.num_nodes == 7


# ---- cases a planted off-by-one or skipped check would pass without (issue 13) ---------------


@pytest.mark.parametrize(
    ("sections", "expected"),
    [
        ({"world": {"start": [0, 1, 2, 3]}}, ["world.start = [0, 1, 2, 3] has 4 entries for 3"]),
        ({"agents": {"prior": [1 / 12] * 12}}, ["agents.prior = [", "a list of 13 or 14"]),
        ({"agents": {"prior": [1 / 15] * 15}}, ["agents.prior = [", "a list of 13 or 14"]),
        ({"description": 3}, ["description = 3 is not allowed: expected a string"]),
        ({"name": "_x"}, ['name = "_x" is not allowed']),
        ({"name": "-x"}, ['name = "-x" is not allowed']),
        ({"conditions": {"-c": {}}}, ["conditions.-c: condition names are letters"]),
        ({"world": {"graph_params": 3}}, ["world.graph_params = 3 is not allowed: expected a"]),
        ({"agents": {"each": {"index": 0}}}, ["agents.each = { index = 0 } is not allowed"]),
        ({"agents": {"each": [3]}}, ["agents.each[0] = 3 is not allowed: expected a table"]),
        (
            {"agents": {"prior": {"remembered": 4, "precision": "high"}}},
            ['agents.prior.precision = "high" is not allowed: expected a finite number'],
        ),
        ({"conditions": {"c": {"foo.steps": 3}}}, ["conditions.c: unknown key 'foo.steps'"]),
        ({"conditions": {"c": {"agents.steps": 3}}}, ["conditions.c: unknown key 'agents.steps'"]),
    ],
)
def test_more_bad_experiments(sections, expected):
    _assert_refused_in_one_line(sections, expected)


def test_a_base_error_is_one_even_where_every_condition_overrides_it():
    with pytest.raises(ValueError, match=r"^agents\.count = 0 is not allowed"):
        _experiment(agents={"count": 0}, conditions={"a": {"agents.count": 2}})


def test_a_list_prior_has_the_absent_state_exactly_when_it_has_n_plus_one_values():
    for length, absent in ((13, False), (14, True)):
        r = _experiment(agents={"prior": [1 / length] * length}).resolve(DEFAULT_CONDITION)
        assert r.agent_specs[0].prior.absent_state is absent
        assert r.agent_specs[0].prior.num_states(13) == length


def test_a_condition_may_set_a_table_valued_setting_in_nested_form():
    # agents.prior = { remembered = 4 } is one value, not the keys agents.prior.remembered
    experiment = _experiment(conditions={"c": {"agents": {"prior": {"remembered": 4}}}})
    prior = experiment.resolve("c").agent_specs[0].prior
    assert (prior.kind, prior.remembered) == ("remembered", 4)


def test_a_relative_toml_name_is_a_file_not_a_preset(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match=r"^no experiment file at missing\.toml$"):
        load_experiment("missing.toml")


@pytest.mark.parametrize(
    ("stem", "name"),
    [
        ("my experiment", "my_experiment"),
        ("my experiment (2)", "my_experiment_2"),
        ("-x-", "x"),
        ("_x_", "x"),
        ("a.b", "a_b"),
        ("ok-name_1", "ok-name_1"),
        ("été", "t"),
        ("---", ""),
    ],
)
def test_a_file_stem_is_made_a_name(stem, name):
    made = toml_source.name_from_stem(stem)
    assert made == name
    assert made == "" or toml_source.NAME.match(made)


def test_a_file_named_with_a_space_goes_by_a_valid_name(tmp_path):
    path = tmp_path / "my experiment.toml"
    path.write_text("[world]\nsteps = 3\n")
    assert load_experiment(path).name == "my_experiment"
    path.write_text('name = "given"\n[world]\nsteps = 3\n')
    assert load_experiment(path).name == "given"  # a name in the file wins
    nameless = tmp_path / "---.toml"
    nameless.write_text("[world]\nsteps = 3\n")
    with pytest.raises(ValueError, match=r"the file name '---' has no letter or digit"):
        load_experiment(nameless)
    nameless.write_text('name = "fine"\n[world]\nsteps = 3\n')
    assert load_experiment(nameless).name == "fine"


@pytest.mark.parametrize("text", ["", "\n# a comment\n", 'name = "x"\ndescription = "y"\n'])
def test_an_empty_experiment_file_is_refused(tmp_path, text):
    path = tmp_path / "empty.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=r"sets none of \[world\], \[agents\] and \[conditions\]"):
        load_experiment(path)
    for table in ("[world]\n", "[agents]\n", "[conditions.a]\n"):
        path.write_text(text + table)  # any one of them says what to run
        assert load_experiment(path).condition_names
