"""The ``[world]`` and ``[agents]`` tables of an experiment file → frozen, checked values.

:func:`parse_sections` turns the two tables (after a condition's and the caller's overrides
are applied, :mod:`experiments.experiment`) into a :class:`WorldConfig` and an
:class:`AgentsConfig`: each key against its rule, nodes against the graph the table builds,
then the rules that tie fields together. The agent settings' own rules are the core's
(:data:`social_affect.spec.SETTINGS`): this module only words a broken rule with the file's
key path (``conditions.tom: agents.tom_noise = 0 is not allowed: expected ...``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

from envs.config import OBSERVE_MODES, SocialSearchConfig, builder_num_nodes
from experiments.toml_source import bad as _bad
from experiments.toml_source import show
from social_affect.spec import FIELDS, SETTINGS, AgentSpec, Prior, plain_value
from social_affect.validation import is_finite_number, is_integer
from social_affect.worlds import BUILDERS

from .run_memory import (  # noqa: F401 -- re-exported: the estimate belongs to parsing
    MAX_RUN_BYTES,
    _check_graph_bytes,
    _check_run_bytes,
    _distinct_agents,
    planning_groups,
    run_bytes,
    seen_per_agent,
)

PRIOR_WORDS: tuple[str, ...] = ("uniform", "uniform_no_absent")
OBJECT_WORDS: tuple[str, ...] = ("random", "absent")
START_WORDS: tuple[str, ...] = ("spread",)
PRIOR_KEYS: tuple[str, ...] = ("remembered", "precision", "absent_state")
TABLE_FIELDS = ("graph_params",)  # world fields whose sub-keys a dotted key may set

MAX_AGENTS = 1_000_000
"""Most agents one experiment takes (``agents.count``). Who sees whom is kept per node and
per seen pair, so memory grows with agents times the agents each one sees; a count below
this can still be refused, with its estimate, when the run would need more than
:data:`MAX_RUN_BYTES` (:func:`run_bytes`)."""
MAX_STEPS = 100_000
"""Most rows per run (``world.steps``): over 3,000 times the presets' 30; a run's time and
trace rows grow linearly with it."""
MAX_EPISODES = 10_000
"""Most episodes per run (``world.episodes``); a run's time grows linearly with it."""
AGENT_FIELDS: tuple[str, ...] = FIELDS


@dataclass(frozen=True)
class AgentOverride:
    """One ``[[agents.each]]`` entry: agent ``index`` with some fields replaced."""

    index: int
    values: Mapping[str, Any]

    def as_dict(self) -> dict[str, Any]:
        probe = replace(AgentSpec(), **self.values)
        return {"index": self.index, **{k: plain_value(probe, k) for k in self.values}}


@dataclass(frozen=True)
class AgentsConfig(AgentSpec):
    """The ``[agents]`` table: settings for every agent, their number and single overrides."""

    count: int = 1
    each: tuple[AgentOverride, ...] = ()

    def agent(self, index: int) -> AgentSpec:
        """Agent ``index``'s settings: the table's, with its ``[[agents.each]]`` entries."""
        base = {name: getattr(self, name) for name in AGENT_FIELDS}
        for override in self.each:
            if override.index == index:
                base.update(override.values)
        return AgentSpec(**base)

    def agents(self) -> tuple[AgentSpec, ...]:
        """Every agent's settings, in index order."""
        return tuple(self.agent(i) for i in range(self.count))

    def as_dict(self) -> dict[str, Any]:
        return {
            "count": self.count,
            **AgentSpec.as_dict(self),
            "each": [o.as_dict() for o in self.each],
        }


@dataclass(frozen=True)
class WorldConfig:
    """The ``[world]`` table: the graph, the truth and what agents see of each other.

    Attributes
    ----------
    graph : str
        Builder name (``paper``, ``grid``, ``ring``, ``random``).
    graph_params : mapping
        The builder's parameters (``grid``: rows, cols; ``ring``: n; ``random``: n, p, seed).
    start : int, tuple of int or "spread"
        Start node of every agent, one per agent, or agent i at node ``i mod N``.
    object : int, "random" or "absent"
        Where the object is (``random``: uniform over the nodes from the world's stream).
    observe_others : {"none", "everyone", "radius", "colocated"}
    radius : int
        Hops for ``observe_others = "radius"``.
    observe_locations : bool
        Whether agents see where the others they see are (and where their labels were felt).
    steps : int
        Rows per run T (T - 1 moves), at most :data:`MAX_STEPS`.
    terminate_on_find : bool
        Whether an agent stops once it has seen the object (its trace then ends there).
    episodes : int
        Episodes per run E (default 1): each restarts the world and the agents' positions;
        beliefs start from each agent's D, learned from the episodes before
        (:mod:`experiments.episodes`).
    object_schedule : tuple of (node, count)
        Where the object is in each episode, in order: ``count`` episodes at ``node``, the
        counts adding up to ``episodes``; empty (the default) keeps ``object`` throughout.
        Files write it as ``[{ node = 5, episodes = 32 }, { node = 11, episodes = 32 }]``.
    """

    graph: str = "paper"
    graph_params: Mapping[str, Any] = field(default_factory=dict)
    start: int | tuple[int, ...] | str = 0
    object: int | str = "random"
    observe_others: str = "radius"
    radius: int = 1
    observe_locations: bool = True
    steps: int = 30
    terminate_on_find: bool = False
    # episodes (experiments.episodes)
    episodes: int = 1
    object_schedule: tuple[tuple[int, int], ...] = ()

    def episode_object(self, episode: int) -> int | str:
        """Where the object is in episode ``episode`` (0-based)."""
        done = 0
        for node, count in self.object_schedule:
            done += count
            if episode < done:
                return node
        return self.object

    def as_dict(self) -> dict[str, Any]:
        data = {f.name: getattr(self, f.name) for f in fields(WorldConfig)}
        data["graph_params"] = dict(self.graph_params)
        data["object_schedule"] = [
            {"node": node, "episodes": count} for node, count in self.object_schedule
        ]
        if isinstance(self.start, tuple):
            data["start"] = list(self.start)
        return data


# --------------------------------------------------------------------------------------------
# Parsing and validation
# --------------------------------------------------------------------------------------------


def check_keys(path: str, table: Mapping[str, Any], allowed: tuple[str, ...] | list[str]) -> None:
    """Refuse a key of ``table`` that is not ``allowed``, listing the allowed ones."""
    for key in table:
        if key not in allowed:
            raise ValueError(f"{path}: unknown key {key!r}; allowed keys: {', '.join(allowed)}")


def _int(path: str, value: Any, minimum: int = 0, maximum: int | None = None) -> int:
    allowed = (
        f"an integer in {minimum}..{maximum}" if maximum is not None else f"an integer >= {minimum}"
    )
    if not is_integer(value) or value < minimum or (maximum is not None and value > maximum):
        raise _bad(path, value, allowed)
    return int(value)


def _number(path: str, value: Any, check: Callable[[float], bool], allowed: str) -> float:
    if not is_finite_number(value) or not check(float(value)):
        raise _bad(path, value, allowed)
    return float(value)


def _bool(path: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise _bad(path, value, "true or false")
    return value


def _choice(path: str, value: Any, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise _bad(path, value, "one of " + ", ".join(show(c) for c in choices))
    return value


def _parse_prior(path: str, value: Any, num_nodes: int) -> Prior:
    """``agents.prior``: a uniform form by name, a remembered node, or D's values."""
    allowed = (
        '"uniform", "uniform_no_absent", a table { remembered = k, precision = 5 } or a list '
        f"of {num_nodes} or {num_nodes + 1} probabilities (the last one is then 'absent')"
    )
    if isinstance(value, str) and value in PRIOR_WORDS:
        return Prior(kind="uniform", absent_state=value == "uniform")
    if isinstance(value, list | tuple):
        if len(value) not in (num_nodes, num_nodes + 1) or not all(map(is_finite_number, value)):
            raise _bad(path, value, allowed)
        try:
            return Prior.given(value, absent_state=len(value) == num_nodes + 1)
        except ValueError as error:
            raise ValueError(f"{path} = {show(value)}: {error}") from None
    if not isinstance(value, Mapping):
        raise _bad(path, value, allowed)
    check_keys(path, value, PRIOR_KEYS)
    if "remembered" not in value:
        raise ValueError(f"{path} = {show(value)}: a table prior needs 'remembered = <node>'")
    remembered = _int(f"{path}.remembered", value["remembered"], 0, num_nodes - 1)
    precision = _number(
        f"{path}.precision", value.get("precision", 5.0), lambda x: True, "a finite number"
    )
    absent = _bool(f"{path}.absent_state", value.get("absent_state", True))
    return Prior(kind="remembered", remembered=remembered, precision=precision, absent_state=absent)


def _agent_setting(name: str) -> Callable[[str, Any, int], Any]:
    """The check of a setting whose rule is the core's (:data:`social_affect.spec.SETTINGS`)."""
    rule = SETTINGS[name]

    def check(path: str, value: Any, num_nodes: int) -> Any:
        if not rule.accepts(value):
            raise _bad(path, value, rule.describe(show))
        return rule.convert(value)

    return check


AGENT_CHECKS: dict[str, Callable[[str, Any, int], Any]] = {
    "prior": _parse_prior,
    **{name: _agent_setting(name) for name in SETTINGS},
}
assert set(AGENT_CHECKS) == set(AGENT_FIELDS)


def parse_sections(
    data: Mapping[str, Any], origins: Mapping[str, str]
) -> tuple[WorldConfig, AgentsConfig]:
    """The ``world`` and ``agents`` tables of ``data`` as checked, frozen values.

    Parameters
    ----------
    data : mapping
        ``{"world": {...}, "agents": {...}}`` with every override applied.
    origins : mapping
        ``"section.field"`` → where its value came from (``conditions.<name>`` or
        ``overrides``); a message about that field leads with it.

    Raises
    ------
    ValueError
        Naming the key path, the value and what is allowed.
    """
    where = _where(origins)
    world_table = data.get("world", {})
    agents_table = data.get("agents", {})
    for section, table in (("world", world_table), ("agents", agents_table)):
        if not isinstance(table, Mapping):
            raise _bad(section, table, "a table")
    check_keys("world", world_table, [f.name for f in fields(WorldConfig)])
    check_keys("agents", agents_table, ["count", *AGENT_FIELDS, "each"])
    w = {f.name: f.default for f in fields(WorldConfig) if f.name != "graph_params"}
    w.update(world_table)
    graph, params, num_nodes = _parse_graph(w, where)  # first: nodes are checked against it
    count = _int(where("agents.count"), agents_table.get("count", 1), 1, MAX_AGENTS)
    world = WorldConfig(
        graph=graph,
        graph_params=params,
        start=_parse_start(where("world.start"), w["start"], num_nodes, count),
        object=_parse_object(where("world.object"), w["object"], num_nodes),
        observe_others=_choice(where("world.observe_others"), w["observe_others"], OBSERVE_MODES),
        radius=_int(where("world.radius"), w["radius"], 0),
        observe_locations=_bool(where("world.observe_locations"), w["observe_locations"]),
        steps=_int(where("world.steps"), w["steps"], 1, MAX_STEPS),
        terminate_on_find=_bool(where("world.terminate_on_find"), w["terminate_on_find"]),
        **_parse_episodes(w, num_nodes, where),
    )
    base = _agent_values(lambda name: where(f"agents.{name}"), agents_table, num_nodes)
    each = _parse_each(where("agents.each"), agents_table.get("each", []), count, num_nodes)
    agents = AgentsConfig(**base, count=count, each=each)
    _check_run_bytes(world, agents, num_nodes, where)  # first: it builds no agent
    _check_agents(world, agents, origins)
    return world, agents


def _where(origins: Mapping[str, str]) -> Callable[[str], str]:
    """A path, led by where its ``section.field`` came from when that was not the base."""

    def where(path: str) -> str:
        origin = origins.get(".".join(path.split(".")[:2]))
        return f"{origin}: {path}" if origin else path

    return where


def _parse_graph(
    w: Mapping[str, Any], where: Callable[[str], str]
) -> tuple[str, dict[str, Any], int]:
    """The builder's name, its parameters and the number of nodes they build."""
    graph = _choice(where("world.graph"), w["graph"], tuple(sorted(BUILDERS)))
    params = w.get("graph_params", {})
    if not isinstance(params, Mapping):
        raise _bad(where("world.graph_params"), params, "a table of the builder's parameters")
    nodes = builder_num_nodes(graph, params)
    if nodes is not None:  # before the world is built: it is dense in N itself
        _check_graph_bytes(where("world.graph_params"), params, nodes, groups=1, agent_part=0.0)
    try:
        # (seeing nobody: the within-radius tables are not needed to count nodes)
        config = SocialSearchConfig(graph=graph, graph_params=dict(params), observe_others="none")
        num_nodes = config.num_nodes
    except ValueError as error:
        raise ValueError(
            f"{where('world.graph_params')} = {show(dict(params))} does not build a "
            f"{graph!r} graph: {error}"
        ) from None
    return graph, dict(params), num_nodes


def _parse_start(path: str, start: Any, num_nodes: int, count: int) -> int | tuple[int, ...] | str:
    """``world.start``: one node for all, one node per agent, or ``"spread"``."""
    last = num_nodes - 1
    allowed = f'a node in 0..{last}, a list of nodes or "spread"'
    if isinstance(start, str):
        if start not in START_WORDS:
            raise _bad(path, start, allowed)
        return start
    if isinstance(start, list | tuple):
        if len(start) != count:
            raise ValueError(
                f"{path} = {show(start)} has {len(start)} entries for {count} agents "
                '(agents.count); give one node per agent, one node for all, or "spread"'
            )
        return tuple(_int(f"{path}[{i}]", s, 0, last) for i, s in enumerate(start))
    if not is_integer(start):
        raise _bad(path, start, allowed)
    return _int(path, start, 0, last)


def _parse_episodes(
    w: Mapping[str, Any], num_nodes: int, where: Callable[[str], str]
) -> dict[str, Any]:
    """``world.episodes`` and ``world.object_schedule``, checked together."""
    episodes = _int(where("world.episodes"), w["episodes"], 1, MAX_EPISODES)
    path = where("world.object_schedule")
    entries = w["object_schedule"]
    allowed = "a list of { node = k, episodes = n } tables"
    if not isinstance(entries, list | tuple):
        raise _bad(path, entries, allowed)
    schedule = []
    for k, entry in enumerate(entries):
        if not isinstance(entry, Mapping) or set(entry) != {"node", "episodes"}:
            raise _bad(f"{path}[{k}]", entry, "a table { node = k, episodes = n }")
        node = _int(f"{path}[{k}].node", entry["node"], 0, num_nodes - 1)
        schedule.append((node, _int(f"{path}[{k}].episodes", entry["episodes"], 1)))
    total = sum(count for _, count in schedule)
    if schedule and total != episodes:
        raise ValueError(
            f"{path} covers {total} episodes but world.episodes = {episodes}: its counts must "
            "add up to the number of episodes"
        )
    return {"episodes": episodes, "object_schedule": tuple(schedule)}


def _parse_object(path: str, obj: Any, num_nodes: int) -> int | str:
    """``world.object``: a node, ``"random"`` or ``"absent"``."""
    if isinstance(obj, str):
        return _choice(path, obj, OBJECT_WORDS)
    if not is_integer(obj) or not 0 <= obj < num_nodes:
        raise _bad(path, obj, f'a node in 0..{num_nodes - 1}, "random" or "absent"')
    return int(obj)


def _agent_values(
    path_of: Callable[[str], str], table: Mapping[str, Any], num_nodes: int
) -> dict[str, Any]:
    """The agent settings a table sets, each checked against its rule (``path_of(name)``
    names the key in messages)."""
    return {
        name: AGENT_CHECKS[name](path_of(name), table[name], num_nodes)
        for name in AGENT_FIELDS
        if name in table
    }


def _parse_each(path: str, entries: Any, count: int, num_nodes: int) -> tuple[AgentOverride, ...]:
    """``[[agents.each]]``: per-agent overrides, one entry per agent at most."""
    if not isinstance(entries, list | tuple):
        raise _bad(path, entries, "an array of tables ([[agents.each]])")
    overrides = []
    seen_index: set[int] = set()
    for k, entry in enumerate(entries):
        entry_path = f"{path}[{k}]"
        if not isinstance(entry, Mapping):
            raise _bad(entry_path, entry, "a table with index = i and fields of [agents]")
        check_keys(entry_path, entry, ["index", *AGENT_FIELDS])
        if "index" not in entry:
            raise ValueError(f"{entry_path}: missing 'index = <agent number in 0..{count - 1}>'")
        index = _int(f"{entry_path}.index", entry["index"], 0, count - 1)
        if index in seen_index:
            raise ValueError(f"{entry_path}.index = {index}: agent {index} already has an entry")
        seen_index.add(index)
        values = _agent_values(lambda name, p=entry_path: f"{p}.{name}", entry, num_nodes)
        overrides.append(AgentOverride(index, values))
    return tuple(overrides)


def _check_agents(world: WorldConfig, agents: AgentsConfig, origins: Mapping[str, str]) -> None:
    """Rules that tie fields together, checked on every agent's merged settings.

    A message names each field by its bare path; where any of them came from (a condition,
    overrides) leads the message, so the sentence stays readable.
    """

    def path_of(index: int, name: str) -> str:
        for k, override in enumerate(agents.each):
            if override.index == index and name in override.values:
                return f"agents.each[{k}].{name}"
        return f"agents.{name}"

    def fail(message: str, *paths: str) -> ValueError:
        keys = (".".join(p.split("[")[0].split(".")[:2]) for p in paths)
        found = dict.fromkeys(origins[k] for k in keys if k in origins)
        return ValueError(f"{' and '.join(found)}: {message}" if found else message)

    # one entry per distinct setting, with its first agent (the lowest index having it)
    distinct = _distinct_agents(agents)
    displays = {a.display for a, *_ in distinct}
    if "none" in displays and len(displays) > 1:
        # name an agent that does have a display, beside one that has none
        shown_agent = next((a, i) for a, _, i in distinct if a.display != "none")
        silent = next(i for a, _, i in distinct if a.display == "none")
        shown, hidden = path_of(shown_agent[1], "display"), path_of(silent, "display")
        raise fail(
            f"{shown} = {show(shown_agent[0].display)} is not allowed beside {hidden} = "
            '"none": "none" turns the world\'s displays off for everyone, so every agent must '
            'then have display = "none" (use "random" as a control)',
            shown,
            hidden,
        )
    for a, _, i in distinct:
        if a.tom and not world.observe_locations:
            tom = path_of(i, "tom")
            raise fail(
                f"{tom} = true needs world.observe_locations = true: theory of mind reads each "
                "label against the node where it was felt",
                tom,
                "world.observe_locations",
            )
        if a.tom and (world.observe_others == "none" or a.display == "none"):
            tom = path_of(i, "tom")
            cause = (
                ("world.observe_others", 'world.observe_others = "none"')
                if world.observe_others == "none"
                else (path_of(i, "display"), f'{path_of(i, "display")} = "none"')
            )
            raise fail(
                f"{tom} = true has nothing to read with {cause[1]}: theory of mind reads the "
                "labels others display; let agents see each other and show their labels",
                tom,
                cause[0],
            )
        if world.object == "absent" and a.never_seeing_is_impossible():
            detection, prior = path_of(i, "detection"), path_of(i, "prior")
            raise fail(
                f"{detection} = 1.0 with {prior} = {show(a.prior.as_value())} and world.object "
                '= "absent": never seeing the object is impossible under that model; use '
                "detection < 1 or a prior with the absent state",
                detection,
                prior,
                "world.object",
            )
