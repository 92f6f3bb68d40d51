"""Multi-agent experiments as TOML files, validated into frozen values before anything runs.

An experiment file has up to four tables (keys equal the dataclass fields below):

``[world]`` (:class:`WorldConfig`)
    ``graph`` and ``graph_params`` (a builder of :data:`social_affect.worlds.BUILDERS`),
    ``start`` (one node for every agent, one node per agent, or ``"spread"``: agent i at node
    ``i mod N``), ``object`` (a node, ``"random"`` or ``"absent"``), ``observe_others``,
    ``radius``, ``observe_locations``, ``steps`` (rows per run T, at most :data:`MAX_STEPS`)
    and ``terminate_on_find``.
    Nodes are the renumbered indices ``0..N-1``.
``[agents]`` (:class:`AgentsConfig`)
    ``count`` (at most :data:`MAX_AGENTS`) and every field of :class:`AgentConfig` (the
    settings of each agent): ``prior``
    (``"uniform"``, ``"uniform_no_absent"`` or ``{ remembered = k, precision = 5 }``),
    ``detection``, ``preference``, ``horizon``, ``gamma``, ``alpha``, ``selection``,
    ``display`` (``honest``, ``random`` or ``none``), ``tom``, ``tom_noise`` (epsilon),
    ``tom_standin`` and ``contagion`` (lambda).
``[[agents.each]]``
    Overrides for single agents: ``index = i`` plus any field of :class:`AgentConfig`.
``[conditions.<name>]``
    Overrides on the base written as dotted keys (``"agents.tom" = true``, or the nested
    TOML form ``agents.tom = true``). Every condition runs at the same seeds; a file without
    conditions has one, ``default``.

Plus optional top-level ``name`` (default: the file's stem) and ``description``.

:meth:`Experiment.resolve` applies base < condition < overrides (the same dotted keys; a
sweep uses them for its grid cells) and validates the result. Every bad key, type or value
raises a ``ValueError`` naming the key path (prefixed with ``conditions.<name>`` or
``overrides`` when the value came from there), the value and what is allowed. All conditions
are resolved once when the experiment is built, so a bad condition fails before any run.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from typing import Any

import numpy as np

from envs.config import OBSERVE_MODES, SocialSearchConfig
from experiments.toml_source import ANY_KEY, check_dotted, flatten, read_toml, show
from experiments.toml_source import bad as _bad
from experiments.toml_source import preset_names as _preset_names
from social_affect.scenarios import object_prior
from social_affect.validation import AGENT_SETTINGS, is_finite_number, is_integer
from social_affect.worlds import BUILDERS, World

DEFAULT_CONDITION = "default"
PRIOR_KINDS: tuple[str, ...] = ("uniform", "uniform_no_absent")
DISPLAYS: tuple[str, ...] = ("honest", "random", "none")
OBJECT_WORDS: tuple[str, ...] = ("random", "absent")
START_WORDS: tuple[str, ...] = ("spread",)
TOP_LEVEL_KEYS: tuple[str, ...] = ("name", "description", "world", "agents", "conditions")
PRIOR_KEYS: tuple[str, ...] = ("remembered", "precision", "absent_state")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]*$")
_TABLE_FIELDS = ("graph_params",)  # world fields whose sub-keys a dotted key may set

MAX_AGENTS = 10_000
"""Most agents one experiment takes (``agents.count``): ten ``crowd`` presets. Agents that
see each other exchange labels every step, so a run's memory grows with the square of the
count: 10,000 agents at one node took 22 s and 5.7 GB for two steps on one core."""
MAX_STEPS = 100_000
"""Most rows per run (``world.steps``): over 3,000 times the presets' 30; a run's time and
trace rows grow linearly with it."""


# --------------------------------------------------------------------------------------------
# Frozen values
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Prior:
    """The prior D over an agent's object factor (the paper's scenarios' forms).

    Attributes
    ----------
    kind : {"uniform", "uniform_no_absent", "remembered"}
        Uniform over the N nodes and the "absent" state, uniform over the nodes only, or a
        remembered node: ``softmax(precision * onehot(remembered))``.
    remembered : int or None
        The remembered node (``kind == "remembered"`` only).
    precision : float
        Logit gap of the remembered node.
    absent_state : bool
        Whether the object factor has the "absent" state (last, index N).
    """

    kind: str = "uniform"
    remembered: int | None = None
    precision: float = 5.0
    absent_state: bool = True

    def vector(self, num_nodes: int) -> np.ndarray:
        """D, shape ``(N + absent_state,)``."""
        return object_prior(num_nodes, self.absent_state, self.remembered, self.precision)

    def as_value(self) -> str | dict[str, Any]:
        """The TOML form: a name, or ``{remembered, precision, absent_state}``."""
        if self.kind != "remembered":
            return self.kind
        return {
            "remembered": self.remembered,
            "precision": float(self.precision),
            "absent_state": self.absent_state,
        }


@dataclass(frozen=True)
class AgentConfig:
    """One agent's model and settings (every field of ``[agents]`` but ``count``).

    Attributes
    ----------
    prior : Prior
        D over the object factor, and whether that factor has an "absent" state.
    detection : float
        ``P(visible | on the object)`` in the agent's model, in (0.5, 1].
    preference : float
        ``C = [preference, 0]`` logits over (visible, not visible).
    horizon : int
        Planning horizon H >= 1.
    gamma, alpha : float
        Policy and action precision (> 0).
    selection : {"stochastic", "deterministic"}
    display : {"honest", "random", "none"}
        What the agent shows with each move: its felt label, a uniform random label, or
        nothing (``none`` turns the environment's displays off and so applies to everyone).
    tom : bool
        Theory of mind: read each seen label as evidence about the object.
    tom_noise : float
        epsilon in (0, 1]: the share of labels the observer expects at random.
    tom_standin : {"self", "prior"}
        The other's belief the observer simulates: its own prior this step, or D.
    contagion : float
        lambda in [0, 1]: the felt point is ``(1 - lambda) own + lambda seen``.
    """

    prior: Prior = Prior()
    detection: float = 0.95
    preference: float = 1.0
    horizon: int = 4
    gamma: float = 16.0
    alpha: float = 16.0
    selection: str = "stochastic"
    display: str = "honest"
    tom: bool = False
    tom_noise: float = 0.1
    tom_standin: str = "self"
    contagion: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """The file's field names and plain values (numbers as numbers, never booleans)."""
        return {f.name: _plain_field(self, f.name) for f in fields(AgentConfig)}


AGENT_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(AgentConfig))


@dataclass(frozen=True)
class AgentOverride:
    """One ``[[agents.each]]`` entry: agent ``index`` with some fields replaced."""

    index: int
    values: Mapping[str, Any]

    def as_dict(self) -> dict[str, Any]:
        probe = replace(AgentConfig(), **self.values)
        return {"index": self.index, **{k: _plain_field(probe, k) for k in self.values}}


@dataclass(frozen=True)
class AgentsConfig(AgentConfig):
    """The ``[agents]`` table: settings for every agent, their number and single overrides."""

    count: int = 1
    each: tuple[AgentOverride, ...] = ()

    def agent(self, index: int) -> AgentConfig:
        """Agent ``index``'s settings: the table's, with its ``[[agents.each]]`` entries."""
        base = {name: getattr(self, name) for name in AGENT_FIELDS}
        for override in self.each:
            if override.index == index:
                base.update(override.values)
        return AgentConfig(**base)

    def agents(self) -> tuple[AgentConfig, ...]:
        """Every agent's settings, in index order."""
        return tuple(self.agent(i) for i in range(self.count))

    def as_dict(self) -> dict[str, Any]:
        return {
            "count": self.count,
            **AgentConfig.as_dict(self),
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

    def as_dict(self) -> dict[str, Any]:
        data = {f.name: getattr(self, f.name) for f in fields(WorldConfig)}
        data["graph_params"] = dict(self.graph_params)
        if isinstance(self.start, tuple):
            data["start"] = list(self.start)
        return data


def _plain_field(config: AgentConfig, name: str) -> Any:
    value = getattr(config, name)
    if name == "prior":
        return value.as_value()
    if name in AGENT_SETTINGS and AGENT_SETTINGS[name].convert is float:
        return float(value)
    return value


@dataclass(frozen=True, eq=False)
class ResolvedExperiment:
    """One condition of an experiment with every override applied: what one run needs.

    Attributes
    ----------
    name : str
        The experiment's name (``scenario`` in traces).
    condition : str
    description : str
    world : WorldConfig
    agents : AgentsConfig
    """

    name: str
    condition: str
    description: str
    world: WorldConfig
    agents: AgentsConfig

    @cached_property
    def graph(self) -> World:
        """The world's graph as arrays (nodes renumbered 0..N-1)."""
        return SocialSearchConfig(
            graph=self.world.graph, graph_params=dict(self.world.graph_params)
        ).world

    @property
    def num_nodes(self) -> int:
        return self.graph.num_nodes

    @property
    def num_agents(self) -> int:
        return self.agents.count

    @cached_property
    def agent_configs(self) -> tuple[AgentConfig, ...]:
        """Every agent's settings, in index order."""
        return self.agents.agents()

    @property
    def displays(self) -> bool:
        """Whether the environment's displays are on (no agent has ``display = "none"``)."""
        return all(a.display != "none" for a in self.agent_configs)

    @cached_property
    def start_nodes(self) -> tuple[int, ...]:
        """Start node of each agent (renumbered indices)."""
        start, n = self.world.start, self.agents.count
        if start == "spread":
            return tuple(i % self.num_nodes for i in range(n))
        if isinstance(start, tuple):
            return start
        return (int(start),) * n

    @cached_property
    def env_config(self) -> SocialSearchConfig:
        """The environment configuration (original node labels, as the env expects)."""
        labels = self.graph.node_labels
        obj = self.world.object
        object_label = None if obj == "absent" else "random" if obj == "random" else labels[obj]
        return SocialSearchConfig(
            graph=self.graph,
            num_agents=self.agents.count,
            start_nodes=[labels[s] for s in self.start_nodes],
            object_nodes=object_label,
            observe_others=self.world.observe_others,
            radius=self.world.radius,
            displays=self.displays,
            observe_locations=self.world.observe_locations,
            max_cycles=max(1, self.world.steps - 1),  # a one-row run never steps
            terminate_on_find=self.world.terminate_on_find,
        )

    def as_dict(self) -> dict[str, Any]:
        """The resolved experiment with the file's field names (numbers never booleans)."""
        return {
            "name": self.name,
            "description": self.description,
            "world": self.world.as_dict(),
            "agents": self.agents.as_dict(),
        }


@dataclass(frozen=True, eq=False)
class Experiment:
    """A validated experiment file: a base and its named conditions.

    Attributes
    ----------
    name : str
    description : str
    base : mapping
        The file's ``world`` and ``agents`` tables as read (validated).
    conditions : mapping
        Condition name → its dotted-key overrides (``{"default": {}}`` without conditions).
    """

    name: str
    description: str
    base: Mapping[str, Any]
    conditions: Mapping[str, Mapping[str, Any]]

    def __post_init__(self) -> None:
        for condition in self.conditions:
            self.resolve(condition)  # every condition must resolve before any run

    @property
    def condition_names(self) -> tuple[str, ...]:
        return tuple(self.conditions)

    def resolve(
        self, condition: str, overrides: Mapping[str, Any] | None = None
    ) -> ResolvedExperiment:
        """One condition with ``overrides`` applied (base < condition < overrides).

        Parameters
        ----------
        condition : str
            One of :attr:`condition_names`.
        overrides : mapping, optional
            Dotted keys (``"agents.count"``, ``"world.radius"``, ``"world.graph_params.rows"``)
            to values, as in a condition table.

        Raises
        ------
        ValueError
            For an unknown condition, or any bad key or value (naming its path).
        """
        if condition not in self.conditions:
            raise ValueError(
                f"unknown condition {condition!r} of experiment {self.name!r}; "
                f"conditions: {', '.join(self.conditions)}"
            )
        origins: dict[str, str] = {}
        data = _apply(self.base, self.conditions[condition], f"conditions.{condition}", origins)
        if overrides:
            data = _apply(data, _flatten_overrides(overrides, "overrides"), "overrides", origins)
        world, agents = _parse_sections(data, origins)
        return ResolvedExperiment(self.name, condition, self.description, world, agents)


# --------------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------------


def preset_names() -> tuple[str, ...]:
    """Names of the experiment presets shipped with the package (sweep presets excluded)."""
    return _preset_names("experiment")


def load_experiment(source: str | os.PathLike) -> Experiment:
    """An experiment from a preset name or a TOML file path.

    A string without a path separator or ``.toml`` suffix is a preset name; anything else is
    a file (:func:`experiments.toml_source.read_toml`).

    Raises
    ------
    ValueError
        For an unknown preset, a missing or unreadable file, invalid TOML, or a bad
        experiment (see :func:`experiment_from_dict`).
    """
    found = read_toml(source, "experiment")
    return experiment_from_dict(found.data, found.data.get("name", found.name))


def experiment_from_dict(data: Mapping[str, Any], name: str) -> Experiment:
    """An experiment from the parsed contents of a file (``name`` unless the data has one).

    Raises
    ------
    ValueError
        Naming the key path, the value and what is allowed.
    """
    if not isinstance(data, Mapping):
        raise ValueError(f"an experiment must be a table, got {type(data).__name__}")
    _check_keys("the experiment file", data, TOP_LEVEL_KEYS)
    name = data.get("name", name)
    if not isinstance(name, str) or not _NAME.match(name):
        raise _bad("name", name, "a name of letters, digits, '_' and '-' (starting alnum)")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise _bad("description", description, "a string")
    base = {}
    for section in ("world", "agents"):
        table = data.get(section, {})
        if not isinstance(table, Mapping):
            raise _bad(section, table, "a table")
        base[section] = dict(table)
    conditions_table = data.get("conditions")
    if conditions_table is None:
        conditions: dict[str, dict[str, Any]] = {DEFAULT_CONDITION: {}}
    else:
        if not isinstance(conditions_table, Mapping) or not conditions_table:
            raise _bad("conditions", conditions_table, "a non-empty table of condition tables")
        conditions = {}
        for condition, table in conditions_table.items():
            path = f"conditions.{condition}"
            if not _NAME.match(condition):
                raise ValueError(
                    f"{path}: condition names are letters, digits, '_' and '-' "
                    f"(starting alnum), got {condition!r}"
                )
            if not isinstance(table, Mapping):
                raise _bad(path, table, 'a table of dotted keys, e.g. "agents.tom" = true')
            conditions[condition] = _flatten_overrides(table, path)
    # validate the base on its own too, so a base error is reported as such
    _parse_sections(base, {})
    return Experiment(name, description, base, conditions)


# --------------------------------------------------------------------------------------------
# Overrides
# --------------------------------------------------------------------------------------------


def _flatten_overrides(table: Mapping[str, Any], where: str) -> dict[str, Any]:
    """Nested or dotted keys → ``{"section.field": value}`` (and ``world.graph_params.k``)."""
    flat = flatten(table, where, leaf=_is_setting)
    for key in flat:
        _check_dotted(key, where)
    return flat


def _is_setting(prefix: tuple[str, ...], table: Mapping[str, Any]) -> bool:
    """Whether a table at ``prefix`` is a field's value: below a section, except a table
    field's sub-keys (an empty one sets the field to ``{}``)."""
    if len(prefix) == 2 and prefix[0] == "world" and prefix[1] in _TABLE_FIELDS:
        return not table
    return len(prefix) >= 2


def _check_dotted(key: str, where: str) -> None:
    allowed = [
        *(f"world.{f.name}" for f in fields(WorldConfig)),
        *(f"world.{name}.{ANY_KEY}" for name in _TABLE_FIELDS),
        "agents.count",
        *(f"agents.{f}" for f in AGENT_FIELDS),
        "agents.each",
    ]
    check_dotted(key, where, allowed)


def _apply(
    data: Mapping[str, Any], overrides: Mapping[str, Any], where: str, origins: dict[str, str]
) -> dict[str, Any]:
    """A copy of the sections with dotted overrides set; records where each came from."""
    result = {section: dict(table) for section, table in data.items()}
    for key, value in overrides.items():
        parts = key.split(".")
        table = result.setdefault(parts[0], {})
        if len(parts) == 3:
            inner = table.get(parts[1], {})
            if not isinstance(inner, Mapping):
                raise _bad(f"{parts[0]}.{parts[1]}", inner, "a table")
            table[parts[1]] = {**inner, parts[2]: value}
        else:
            table[parts[1]] = value
        origins[".".join(parts[:2])] = where
    return result


# --------------------------------------------------------------------------------------------
# Parsing and validation
# --------------------------------------------------------------------------------------------


def _check_keys(path: str, table: Mapping[str, Any], allowed: tuple[str, ...] | list[str]) -> None:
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
    allowed = '"uniform", "uniform_no_absent" or a table { remembered = k, precision = 5 }'
    if isinstance(value, str) and value in PRIOR_KINDS:
        return Prior(kind=value, absent_state=value == "uniform")
    if not isinstance(value, Mapping):
        raise _bad(path, value, allowed)
    _check_keys(path, value, PRIOR_KEYS)
    if "remembered" not in value:
        raise ValueError(f"{path} = {show(value)}: a table prior needs 'remembered = <node>'")
    remembered = _int(f"{path}.remembered", value["remembered"], 0, num_nodes - 1)
    precision = _number(
        f"{path}.precision", value.get("precision", 5.0), lambda x: True, "a finite number"
    )
    absent = _bool(f"{path}.absent_state", value.get("absent_state", True))
    return Prior("remembered", remembered, precision, absent)


def _agent_setting(name: str) -> Callable[[str, Any, int], Any]:
    """The check of a setting whose rule is the core's (:data:`AGENT_SETTINGS`)."""
    rule = AGENT_SETTINGS[name]

    def check(path: str, value: Any, num_nodes: int) -> Any:
        if not rule.accepts(value):
            raise _bad(path, value, rule.describe(show))
        return rule.convert(value)

    return check


AGENT_CHECKS: dict[str, Callable[[str, Any, int], Any]] = {
    "prior": _parse_prior,
    **{name: _agent_setting(name) for name in AGENT_SETTINGS},
    "display": lambda p, v, n: _choice(p, v, DISPLAYS),
}
assert set(AGENT_CHECKS) == set(AGENT_FIELDS)


def _parse_sections(
    data: Mapping[str, Any], origins: Mapping[str, str]
) -> tuple[WorldConfig, AgentsConfig]:
    def where(path: str) -> str:
        key = ".".join(path.split(".")[:2])
        origin = origins.get(key)
        return f"{origin}: {path}" if origin else path

    world_table = data.get("world", {})
    agents_table = data.get("agents", {})
    for section, table in (("world", world_table), ("agents", agents_table)):
        if not isinstance(table, Mapping):
            raise _bad(section, table, "a table")
    world_fields = [f.name for f in fields(WorldConfig)]
    _check_keys("world", world_table, world_fields)
    _check_keys("agents", agents_table, ["count", *AGENT_FIELDS, "each"])

    # The graph first: nodes are checked against it.
    w = {**{f.name: f.default for f in fields(WorldConfig) if f.name != "graph_params"}}
    w.update(world_table)
    graph = _choice(where("world.graph"), w["graph"], tuple(sorted(BUILDERS)))
    params = w.get("graph_params", {})
    if not isinstance(params, Mapping):
        raise _bad(where("world.graph_params"), params, "a table of the builder's parameters")
    try:
        num_nodes = SocialSearchConfig(graph=graph, graph_params=dict(params)).num_nodes
    except ValueError as error:
        raise ValueError(
            f"{where('world.graph_params')} = {show(dict(params))} does not build a "
            f"{graph!r} graph: {error}"
        ) from None

    count = _int(where("agents.count"), agents_table.get("count", 1), 1, MAX_AGENTS)
    last = num_nodes - 1
    start = w["start"]
    if isinstance(start, str):
        if start not in START_WORDS:
            raise _bad(
                where("world.start"), start, f'a node in 0..{last}, a list of nodes or "spread"'
            )
    elif isinstance(start, list | tuple):
        if len(start) != count:
            raise ValueError(
                f"{where('world.start')} = {show(start)} has {len(start)} entries for "
                f"{count} agents (agents.count); give one node per agent, one node for all, "
                'or "spread"'
            )
        start = tuple(_int(f"{where('world.start')}[{i}]", s, 0, last) for i, s in enumerate(start))
    else:
        if not is_integer(start):
            raise _bad(
                where("world.start"), start, f'a node in 0..{last}, a list of nodes or "spread"'
            )
        start = _int(where("world.start"), start, 0, last)
    obj = w["object"]
    if isinstance(obj, str):
        _choice(where("world.object"), obj, OBJECT_WORDS)
    elif not is_integer(obj) or not 0 <= obj <= last:
        raise _bad(where("world.object"), obj, f'a node in 0..{last}, "random" or "absent"')
    else:
        obj = int(obj)
    world = WorldConfig(
        graph=graph,
        graph_params=dict(params),
        start=start,
        object=obj,
        observe_others=_choice(where("world.observe_others"), w["observe_others"], OBSERVE_MODES),
        radius=_int(where("world.radius"), w["radius"], 0),
        observe_locations=_bool(where("world.observe_locations"), w["observe_locations"]),
        steps=_int(where("world.steps"), w["steps"], 1, MAX_STEPS),
        terminate_on_find=_bool(where("world.terminate_on_find"), w["terminate_on_find"]),
    )

    base_values = {
        name: AGENT_CHECKS[name](where(f"agents.{name}"), agents_table[name], num_nodes)
        for name in AGENT_FIELDS
        if name in agents_table
    }
    each_raw = agents_table.get("each", [])
    if not isinstance(each_raw, list | tuple):
        raise _bad(where("agents.each"), each_raw, "an array of tables ([[agents.each]])")
    overrides = []
    seen_index: set[int] = set()
    for k, entry in enumerate(each_raw):
        path = f"{where('agents.each')}[{k}]"
        if not isinstance(entry, Mapping):
            raise _bad(path, entry, "a table with index = i and fields of [agents]")
        _check_keys(path, entry, ["index", *AGENT_FIELDS])
        if "index" not in entry:
            raise ValueError(f"{path}: missing 'index = <agent number in 0..{count - 1}>'")
        index = _int(f"{path}.index", entry["index"], 0, count - 1)
        if index in seen_index:
            raise ValueError(f"{path}.index = {index}: agent {index} already has an entry")
        seen_index.add(index)
        values = {
            name: AGENT_CHECKS[name](f"{path}.{name}", entry[name], num_nodes)
            for name in AGENT_FIELDS
            if name in entry
        }
        overrides.append(AgentOverride(index, values))
    agents = AgentsConfig(**base_values, count=count, each=tuple(overrides))
    _check_agents(world, agents, origins)
    return world, agents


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

    configs = agents.agents()
    displays = {a.display for a in configs}
    if "none" in displays and len(displays) > 1:
        # name an agent that does have a display, beside one that has none
        index = next(i for i, a in enumerate(configs) if a.display != "none")
        silent = next(i for i, a in enumerate(configs) if a.display == "none")
        shown, hidden = path_of(index, "display"), path_of(silent, "display")
        raise fail(
            f"{shown} = {show(configs[index].display)} is not allowed beside {hidden} = "
            '"none": "none" turns the world\'s displays off for everyone, so every agent must '
            'then have display = "none" (use "random" as a control)',
            shown,
            hidden,
        )
    for i, a in enumerate(configs):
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
        if a.detection == 1.0 and world.object == "absent" and not a.prior.absent_state:
            detection, prior = path_of(i, "detection"), path_of(i, "prior")
            raise fail(
                f"{detection} = 1.0 with {prior} = {show(a.prior.as_value())} and world.object "
                '= "absent": never seeing the object is impossible under that model; use '
                "detection < 1 or a prior with the absent state",
                detection,
                prior,
                "world.object",
            )


__all__ = [
    "AGENT_FIELDS",
    "DEFAULT_CONDITION",
    "DISPLAYS",
    "MAX_AGENTS",
    "MAX_STEPS",
    "AgentConfig",
    "AgentOverride",
    "AgentsConfig",
    "Experiment",
    "Prior",
    "ResolvedExperiment",
    "WorldConfig",
    "experiment_from_dict",
    "load_experiment",
    "preset_names",
]
