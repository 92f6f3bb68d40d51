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
    ``count`` (at most :data:`MAX_AGENTS`) and every field of the agent spec,
    :class:`social_affect.spec.AgentSpec` (the settings of each agent): ``prior``
    (``"uniform"``, ``"uniform_no_absent"``, ``{ remembered = k, precision = 5 }`` or a list
    of D's probabilities), ``detection``, ``preference``, ``horizon``, ``gamma``, ``alpha``,
    ``selection``, ``display`` (``honest``, ``random`` or ``none``), ``tom``, ``tom_noise``
    (epsilon), ``tom_model`` (how a label is read: ``"tracked"``, the default, against the
    observer's model of the sender's own belief from the visits it saw, or ``"like_me"``,
    against a stand-in, the naive reader), ``tom_standin`` (like-me's stand-in) and
    ``contagion`` (lambda), and the rest of the spec's fields.
``[[agents.each]]``
    Overrides for single agents: ``index = i`` plus any field of the agent spec.
``[conditions.<name>]``
    Overrides on the base written as dotted keys (``"agents.tom" = true``, or the nested
    TOML form ``agents.tom = true``). Every condition runs at the same seeds; a file without
    conditions has one, ``default``.

Plus optional top-level ``name`` (default: the file's stem made a name,
:func:`experiments.toml_source.name_from_stem`) and ``description``. The two tables are
checked by :mod:`experiments.sections`. A file must set at least one of ``[world]``,
``[agents]`` and ``[conditions]`` (an empty ``[world]`` runs every default on purpose): an
empty file, or one with only a name, is refused rather than run as the defaults.

:meth:`Experiment.resolve` applies base < condition < overrides (the same dotted keys; a
sweep uses them for its grid cells) and validates the result. Every bad key, type or value
raises a ``ValueError`` naming the key path (prefixed with ``conditions.<name>`` or
``overrides`` when the value came from there), the value and what is allowed. All conditions
are resolved once when the experiment is built, so a bad condition fails before any run.

:meth:`Experiment.changes` says what a condition changes against the base, as dotted
``key = value`` (:func:`setting_changes` of the two resolved experiments, written by
:func:`changes_text`): the ``run`` command's ``summary.md`` and the ``analyse`` report (which
compares resolved experiments read from ``provenance.json``) use the same two functions.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, fields
from functools import cached_property
from typing import Any

from envs.config import SocialSearchConfig
from experiments.sections import (
    AGENT_FIELDS,
    MAX_AGENTS,
    MAX_STEPS,
    TABLE_FIELDS,
    AgentOverride,
    AgentsConfig,
    WorldConfig,
    check_keys,
    parse_sections,
)
from experiments.toml_source import (
    ANY_KEY,
    NAME,
    check_dotted,
    flatten,
    name_and_description,
    read_toml,
)
from experiments.toml_source import bad as _bad
from experiments.toml_source import preset_names as _preset_names
from social_affect.spec import DISPLAYS, AgentSpec, Prior
from social_affect.worlds import World

DEFAULT_CONDITION = "default"
TOP_LEVEL_KEYS: tuple[str, ...] = ("name", "description", "world", "agents", "conditions")
SETTING_KEYS: tuple[str, ...] = ("world", "agents", "conditions")
"""The top-level keys that say what to run; an experiment file must have one."""

# --------------------------------------------------------------------------------------------
# Frozen values
# --------------------------------------------------------------------------------------------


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
    def agent_specs(self) -> tuple[AgentSpec, ...]:
        """Every agent's settings, in index order."""
        return self.agents.agents()

    @property
    def displays(self) -> bool:
        """Whether the environment's displays are on (no agent has ``display = "none"``)."""
        return all(a.display != "none" for a in self.agent_specs)

    @property
    def start_nodes(self) -> tuple[int, ...]:
        """Start node of each agent (renumbered indices; ``"spread"`` resolved)."""
        return self.env_config.start_index

    @cached_property
    def env_config(self) -> SocialSearchConfig:
        """The environment configuration: the file's world, in the env's own keywords."""
        world = self.world
        return SocialSearchConfig(
            graph=self.graph,
            num_agents=self.agents.count,
            start_nodes=world.start,
            object_nodes=world.object,
            observe_others=world.observe_others,
            radius=world.radius,
            displays=self.displays,
            observe_locations=world.observe_locations,
            max_cycles=max(1, world.steps - 1),  # a one-row run never steps
            terminate_on_find=world.terminate_on_find,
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
        return self._resolved(condition, self.conditions[condition], overrides)

    def changes(self, condition: str, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """What ``condition`` changes against the base: dotted key → its value there.

        Both the condition and the base (the file's ``[world]`` and ``[agents]`` alone) are
        resolved with ``overrides`` and compared by :func:`setting_changes`, so a condition
        that sets a value the base already has changes nothing, and a run-wide override
        (``--agents``) is no condition's change. Should the overrides fit the condition but
        not the base alone (a per-agent ``start`` list the condition replaces), the base is
        taken as written.

        Raises
        ------
        ValueError
            As :meth:`resolve`.
        """
        resolved = self.resolve(condition, overrides)
        try:
            base = self._resolved(condition, {}, overrides)
        except ValueError:
            base = self._resolved(condition, {}, None)
        return setting_changes(resolved.as_dict(), base.as_dict())

    def _resolved(
        self, condition: str, table: Mapping[str, Any], overrides: Mapping[str, Any] | None
    ) -> ResolvedExperiment:
        origins: dict[str, str] = {}
        data = _apply(self.base, table, f"conditions.{condition}", origins)
        if overrides:
            data = _apply(data, _flatten_overrides(overrides, "overrides"), "overrides", origins)
        world, agents = parse_sections(data, origins)
        return ResolvedExperiment(self.name, condition, self.description, world, agents)


# --------------------------------------------------------------------------------------------
# What a condition changes
# --------------------------------------------------------------------------------------------


class _Unset:
    """The value :func:`setting_changes` gives a key the compared block lacks."""

    def __repr__(self) -> str:
        return "UNSET"


UNSET: Any = _Unset()
"""A key of the base that the compared block does not have (e.g. provenance of an older
version); :func:`changes_text` writes it ``key unset``."""
_NOT_SETTINGS = ("name", "description")


def _dotted(block: Any, prefix: str = "") -> dict[str, Any]:
    """A nested mapping as dotted key → leaf value (lists are leaves)."""
    if isinstance(block, Mapping):
        out: dict[str, Any] = {}
        for key, value in block.items():
            out.update(_dotted(value, f"{prefix}{key}."))
        return out
    return {prefix.rstrip("."): block}


def _json(value: Any) -> str:
    return json.dumps(value, sort_keys=True, default=str)


def setting_changes(block: Mapping[str, Any], base: Mapping[str, Any]) -> dict[str, Any]:
    """The settings where one resolved experiment differs from another.

    Parameters
    ----------
    block, base : mapping
        :meth:`ResolvedExperiment.as_dict` of each (or as read back from
        ``provenance.json``); ``name`` and ``description`` are not settings.

    Returns
    -------
    dict
        Dotted key (``agents.tom``, ``world.graph_params.rows``) → ``block``'s value, for
        every key whose value differs from ``base``'s as JSON text (so ``1`` and ``1.0``
        differ, and lists compare whole), then every key of ``base`` that ``block`` lacks →
        :data:`UNSET`; in ``block``'s key order. Empty when they agree.
    """
    values, reference = _dotted(block), _dotted(base)
    changed: dict[str, Any] = {
        key: value
        for key, value in values.items()
        if key not in _NOT_SETTINGS
        and (key not in reference or _json(reference[key]) != _json(value))
    }
    changed.update({key: UNSET for key in reference if key not in values})
    return changed


def changes_text(changes: Mapping[str, Any]) -> str:
    """``key = value, ...`` (values as JSON: ``agents.tom = true``), ``key unset`` for
    :data:`UNSET`; empty for no changes."""
    return ", ".join(
        f"{key} unset" if value is UNSET else f"{key} = {_json(value)}"
        for key, value in changes.items()
    )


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
        For an unknown preset, a missing or unreadable file, invalid TOML, a file that sets
        none of ``[world]``, ``[agents]`` and ``[conditions]``, or a bad experiment (see
        :func:`experiment_from_dict`).
    """
    found = read_toml(source, "experiment")
    if not any(key in found.data for key in SETTING_KEYS):
        # an empty file is far likelier a slip (the wrong file, an unsaved one) than a wish to
        # run every default, and running it would hide the slip behind plausible results
        raise ValueError(
            f"{found.where} sets none of [world], [agents] and [conditions], so it says "
            "nothing about what to run; write them (an empty [world] table runs every default)"
        )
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
    check_keys("the experiment file", data, TOP_LEVEL_KEYS)
    name, description = name_and_description(data, name)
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
            if not NAME.match(condition):
                raise ValueError(
                    f"{path}: condition names are letters, digits, '_' and '-' "
                    f"(starting alnum), got {condition!r}"
                )
            if not isinstance(table, Mapping):
                raise _bad(path, table, 'a table of dotted keys, e.g. "agents.tom" = true')
            conditions[condition] = _flatten_overrides(table, path)
    # validate the base on its own too, so a base error is reported as such
    parse_sections(base, {})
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
    if len(prefix) == 2 and prefix[0] == "world" and prefix[1] in TABLE_FIELDS:
        return not table
    return len(prefix) >= 2


def _check_dotted(key: str, where: str) -> None:
    allowed = [
        *(f"world.{f.name}" for f in fields(WorldConfig)),
        *(f"world.{name}.{ANY_KEY}" for name in TABLE_FIELDS),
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


__all__ = [
    "AGENT_FIELDS",
    "DEFAULT_CONDITION",
    "DISPLAYS",
    "MAX_AGENTS",
    "MAX_STEPS",
    "UNSET",
    "AgentOverride",
    "AgentsConfig",
    "Experiment",
    "Prior",
    "ResolvedExperiment",
    "WorldConfig",
    "changes_text",
    "experiment_from_dict",
    "load_experiment",
    "preset_names",
    "setting_changes",
]
