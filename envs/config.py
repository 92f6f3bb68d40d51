"""The configuration of the shared search world: one frozen, validated value.

:class:`SocialSearchConfig` names the graph, the agents, the objects, what agents see of each
other, the run length, the rewards and a few observation options, checks every field on
construction (a bad one raises ``ValueError`` naming it, the value and what is allowed) and
derives the read-only tables the engine (:mod:`envs.social_search`) uses: the graph as
arrays, the within-radius table, the move mask, the object of each agent.

Nodes are integers ``0..N-1`` on every graph: the renumbered, sorted node order of
:class:`social_affect.worlds.World`, the same numbers that experiment files, states,
observations, actions and infos use. A graph's own labels (``(r, c)`` on a grid, names on a
networkx graph) are for display only (the text view, the grid layout; ``world.node_labels[i]``
is node i's label) and are refused as node values, with a message giving the index.

Env keywords and experiment-file keys
-------------------------------------
One meaning, one name, with two kept exceptions: PettingZoo's own ``num_agents`` and
``max_cycles``, and ``start_nodes`` / ``object_nodes``, the published keywords of
``social_search_v0`` (a rename would need a new version). Values are the same on both sides
unless noted; :attr:`experiments.experiment.ResolvedExperiment.env_config` translates.

| Env keyword         | Experiment key            | Values, or why they differ                  |
|---------------------|---------------------------|---------------------------------------------|
| `graph`             | `world.graph`             | the env also takes a networkx graph, World  |
| `graph_params`      | `world.graph_params`      | same                                        |
| `num_agents`        | `agents.count`            | same (PettingZoo's name)                    |
| `start_nodes`       | `world.start`             | a node, one per agent, or `"spread"`        |
| `objects`           | -                         | files always use `"shared"`                 |
| `object_nodes`      | `world.object`            | a node, `"random"`, `"absent"` (env: None)  |
| `observe_others`    | `world.observe_others`    | same                                        |
| `radius`            | `world.radius`            | same                                        |
| `displays`          | from `agents.display`     | on unless some agent's display is `"none"`  |
| `observe_locations` | `world.observe_locations` | same                                        |
| `max_cycles`        | `world.steps`             | moves, not rows: `max(1, steps - 1)`        |
| `terminate_on_find` | `world.terminate_on_find` | same                                        |
| `find_reward`       | -                         | files use 1.0                               |
| `action_mask`, `flat_observation`, `info_object_node` | - | files leave them off          |

``displays`` (whether the display channel exists) and ``agents.display`` (what each agent
shows: ``honest``, ``random`` or ``none``) are different things, hence different names. The
env also takes one object node per object (``objects="per_agent"``).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import networkx as nx
import numpy as np

from social_affect.emotion import LABELS
from social_affect.validation import is_integer, require_int, require_number
from social_affect.worlds import (
    BUILDERS,
    PAPER_EDGES,
    World,
    build_world,
    paper_world,
    world_from_networkx,
)

NUM_LABELS: int = len(LABELS)
"""K, the number of displayable emotion labels."""
NOT_SEEN: int = NUM_LABELS
"""Label category meaning "not seen" (observations) or "nothing displayed" (state)."""
OBSERVE_MODES: tuple[str, ...] = ("none", "everyone", "radius", "colocated")
"""What an agent sees of the others: nothing, everyone, graph neighbours within ``radius``
hops, or only agents on its own node."""
OBJECT_MODES: tuple[str, ...] = ("shared", "per_agent")
"""One object all agents search for, or one object per agent (agent i's is object i)."""
RANDOM: str = "random"
"""``object_nodes`` value: placed uniformly over the nodes at each reset."""
ABSENT: str = "absent"
"""``object_nodes`` value: no such object (the same as None), as experiment files write it."""
SPREAD: str = "spread"
"""``start_nodes`` value: agent i starts at node ``i mod N``, as in experiment files."""
PAPER_OBJECT_NODE = 5  # scenario 1's object
WORLD_BYTES_PER_NODE_PAIR = 8
"""Peak bytes per node pair (i, j) of building a world and this configuration: the world is
dense in N (its (N, N) bool adjacency, a copy and its transpose while it is checked, the
(N, N) move mask and the within-radius table), so a graph of N nodes needs ~8 N^2 bytes."""
MAX_WORLD_BYTES = 16 * 2**30
"""Most memory a world built from a builder name or a networkx graph may need (16 GiB: about
46,000 nodes); a larger graph is refused before any array is allocated."""
_INT_TYPES = (int, np.integer)


class _Default:
    """Marks a configuration field left at its default (resolved once the graph is known)."""

    def __repr__(self) -> str:
        return "<default>"


DEFAULT = _Default()
"""``object_nodes`` left unset: node 5 on the paper graph (scenario 1), ``"random"`` elsewhere."""


@dataclass(frozen=True, eq=False)
class SocialSearchConfig:
    """The shared world's configuration: validated on construction, immutable afterwards.

    Every field has a default, so ``SocialSearchConfig()`` is the paper's setting: its
    13-node graph, one agent at node 0, the object at node 5 (scenario 1), 29 moves (30
    observations), no displays, and an agent that searches on after finding.

    Parameters
    ----------
    graph : networkx.Graph, World or str
        A connected undirected networkx graph with at least two nodes, an already built
        :class:`~social_affect.worlds.World`, or a builder name from
        :data:`social_affect.worlds.BUILDERS` (``"paper"``, ``"grid"``, ``"ring"``,
        ``"random"``). A networkx graph is read once, here; later changes to it are ignored.
    graph_params : mapping or None
        Keyword parameters of the builder (``grid``: rows, cols; ``ring``: n; ``random``: n, p,
        seed). The ``random`` builder needs an integer ``seed`` (not an ``rng``), so the same
        configuration always gives the same graph. Only allowed with a builder name.
    num_agents : int
        Number of agents n >= 1, named ``agent_0 .. agent_{n-1}``.
    start_nodes : int, sequence of int, or "spread"
        Node index (``0..N-1``) where every agent starts, one index per agent (a list, tuple,
        range or array), or ``"spread"``: agent i at node ``i mod N``. Default 0.
    objects : {"shared", "per_agent"}
        One object all agents look for, or one object per agent.
    object_nodes : int, "random", "absent", None, or a sequence of these
        Where each object is: a node index, ``"random"`` (uniform over the nodes, drawn from
        the environment's generator at each reset, in object order), or ``"absent"`` / None
        (no object). A single value applies to every object; a sequence gives one per
        object. Default: node 5 on the paper graph (scenario 1), ``"random"`` on any other
        graph.
    observe_others : {"none", "everyone", "radius", "colocated"}
        Which other agents each agent sees: nobody, everybody, agents within ``radius``
        graph hops, or only agents on the same node. Seeing governs the ``others_labels``
        and ``others_locations`` observations.
    radius : int
        Hops for ``observe_others="radius"``, >= 0 (0 is the same as ``"colocated"``).
    displays : bool
        Whether agents display an emotion label as part of their action (and observe
        others' labels).
    observe_locations : bool
        Whether agents also observe where the others they see are.
    max_cycles : int
        Steps after which every live agent is truncated, >= 1.
    terminate_on_find : bool
        Whether an agent terminates in the step it has found its object (the paper's runs
        continue: False).
    find_reward : float
        Reward in the step an agent first sees its object (finite).
    action_mask : bool
        Whether observations carry an ``action_mask`` in PettingZoo's convention: 1 for the
        move targets that change the node (the neighbours) and for staying (the own node), 0
        for the other targets, which would also leave the agent where it is.
    flat_observation : bool
        Whether each observation is one flat int64 vector (a ``Box``, for wrappers such as
        SuperSuit's that need one) instead of a ``Dict``; the action mask then goes into the
        infos, as PettingZoo does for observations that are not dicts.
    info_object_node : bool
        Whether infos carry ``object_node``, where the agent's object really is: ground
        truth for analysis, which a policy reading infos must not see (off by default).

    Attributes
    ----------
    world : World
        The graph as arrays, renumbered ``0..N-1``.
    start_index : tuple of int
        Start node of each agent (renumbered), length ``num_agents``.
    object_spec : tuple
        Per object: a renumbered node index, ``"random"`` or None (absent).
    """

    graph: Any = "paper"
    graph_params: Mapping[str, Any] | None = None
    num_agents: int = 1
    start_nodes: Any = 0
    objects: str = "shared"
    object_nodes: Any = DEFAULT
    observe_others: str = "none"
    radius: int = 1
    displays: bool = False
    observe_locations: bool = False
    max_cycles: int = 29
    terminate_on_find: bool = False
    find_reward: float = 1.0
    action_mask: bool = False
    flat_observation: bool = False
    info_object_node: bool = False
    world: World = field(init=False, repr=False)
    start_index: tuple[int, ...] = field(init=False, repr=False)
    object_spec: tuple[int | str | None, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # Cheap scalar checks first, then the graph, then everything naming its nodes.
        _set(self, "num_agents", require_int("num_agents", self.num_agents, 1))
        if self.objects not in OBJECT_MODES:
            raise ValueError(f"objects must be one of {OBJECT_MODES}, got {self.objects!r}")
        if self.observe_others not in OBSERVE_MODES:
            raise ValueError(
                f"observe_others must be one of {OBSERVE_MODES}, got {self.observe_others!r}"
            )
        _set(self, "radius", require_int("radius", self.radius, 0))
        for name in (
            "displays",
            "observe_locations",
            "terminate_on_find",
            "action_mask",
            "flat_observation",
            "info_object_node",
        ):
            _set(self, name, _check_bool(name, getattr(self, name)))
        _set(self, "max_cycles", require_int("max_cycles", self.max_cycles, 1))
        _set(self, "find_reward", require_number("find_reward", self.find_reward))
        if self.graph_params is not None:
            if not isinstance(self.graph_params, Mapping):
                kind = type(self.graph_params).__name__
                raise ValueError(f"graph_params must be a mapping or None, got {kind}")
            _set(self, "graph_params", dict(self.graph_params))  # a copy: later edits ignored

        world = _resolve_world(self.graph, self.graph_params)
        _set(self, "world", world)
        if self.object_nodes is DEFAULT:
            is_paper = np.array_equal(world.adjacency, paper_world().adjacency)
            _set(self, "object_nodes", PAPER_OBJECT_NODE if is_paper else RANDOM)
        _set(self, "start_index", _start_index(world, self.start_nodes, self.num_agents))
        _set(self, "object_spec", _object_spec(world, self.object_nodes, self.num_objects))
        # Lists and arrays are stored as tuples, so the frozen value holds nothing mutable.
        _set(self, "start_nodes", _freeze(self.start_nodes))
        _set(self, "object_nodes", _freeze(self.object_nodes))
        if self.observe_others == "radius":
            self.within_radius_lists  # noqa: B018 -- pay for the tables now, not in a step

    # ---- sizes -----------------------------------------------------------------------------

    @property
    def num_nodes(self) -> int:
        """Number of locations N."""
        return self.world.num_nodes

    @property
    def num_objects(self) -> int:
        """1 for a shared object, ``num_agents`` for one object per agent."""
        return 1 if self.objects == "shared" else self.num_agents

    @property
    def agent_names(self) -> tuple[str, ...]:
        """``("agent_0", "agent_1", ...)``, fixed for the configuration."""
        return tuple(f"agent_{i}" for i in range(self.num_agents))

    # ---- derived arrays (computed once, read-only) ---------------------------------------

    @cached_property
    def within_radius(self) -> np.ndarray:
        """Shape (N, N), bool: ``within_radius[i, j]`` when j is at most ``radius`` hops from i.

        Built when the configuration is (for ``observe_others="radius"``), by a
        breadth-first search cut off at ``radius`` from every node.
        """
        return _readonly(self.world.within_hops(self.radius))

    @cached_property
    def within_radius_lists(self) -> tuple[np.ndarray, np.ndarray]:
        """:attr:`within_radius` as sparse rows (CSR): ``(start, nodes)``, int64.

        Node i's ball is ``nodes[start[i]:start[i + 1]]``, increasing; ``start`` has shape
        (N + 1,) and ``nodes`` one entry per (node, node within ``radius`` hops) pair.
        """
        rows, cols = np.nonzero(self.within_radius)
        start = np.zeros(self.num_nodes + 1, dtype=np.int64)
        np.cumsum(np.bincount(rows, minlength=self.num_nodes), out=start[1:])
        return _readonly(start), _readonly(cols.astype(np.int64))

    @cached_property
    def move_mask(self) -> np.ndarray:
        """Shape (N, N), int8: row i marks the targets that move an agent at node i, and i.

        The neighbours of i and i itself (staying); every other target is a no-op that also
        stays, so masking it removes only duplicates of "stay".
        """
        mask = self.world.adjacency | np.eye(self.num_nodes, dtype=bool)
        return _readonly(mask.astype(np.int8))

    @cached_property
    def object_of_agent(self) -> np.ndarray:
        """Index of the object each agent searches for, shape (n,), int64."""
        if self.objects == "shared":
            return _readonly(np.zeros(self.num_agents, dtype=np.int64))
        return _readonly(np.arange(self.num_agents, dtype=np.int64))

    @cached_property
    def fixed_objects(self) -> np.ndarray:
        """Object nodes before random placement, shape (num_objects,), int64.

        A node index, ``N`` for absent, ``-1`` for a node still to be drawn.
        """
        n = self.num_nodes
        codes = [n if s is None else -1 if s == RANDOM else s for s in self.object_spec]
        return _readonly(np.array(codes, dtype=np.int64))

    def with_max_cycles(self, max_cycles: int) -> SocialSearchConfig:
        """The same configuration with another run length (validated).

        Unlike ``dataclasses.replace``, the graph is not read again: the copy shares this
        configuration's world and derived tables.
        """
        new = copy.copy(self)
        _set(new, "max_cycles", require_int("max_cycles", max_cycles, 1))
        return new

    # ---- provenance ------------------------------------------------------------------------

    def as_dict(self) -> dict[str, Any]:
        """The resolved configuration as plain, JSON-friendly values (for provenance files).

        Nodes are given as indices, one per agent (``start_nodes``) and per object
        (``object_nodes``, None for absent), so ``"spread"`` and single values are resolved.
        """
        params = {k: v for k, v in (self.graph_params or {}).items()}
        return {
            "graph": self.graph if isinstance(self.graph, str) else self.world.name,
            "graph_params": params,
            "num_nodes": self.num_nodes,
            "num_agents": self.num_agents,
            "start_nodes": list(self.start_index),
            "objects": self.objects,
            "object_nodes": list(self.object_spec),
            "observe_others": self.observe_others,
            "radius": self.radius,
            "displays": self.displays,
            "observe_locations": self.observe_locations,
            "max_cycles": self.max_cycles,
            "terminate_on_find": self.terminate_on_find,
            "find_reward": self.find_reward,
            "action_mask": self.action_mask,
            "flat_observation": self.flat_observation,
            "info_object_node": self.info_object_node,
        }


def _set(obj: object, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _check_bool(name: str, value: Any) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def builder_num_nodes(builder: str, params: Mapping[str, Any] | None) -> int | None:
    """The number of nodes the builder ``builder`` makes from ``params``, without building it.

    None when the parameters do not say (a missing or mistyped one, an unknown builder): the
    builder itself then says what is wrong.
    """
    params = params or {}
    if builder == "paper":
        return len({node for edge in PAPER_EDGES for node in edge})
    if builder == "grid":
        rows, cols = params.get("rows"), params.get("cols")
        if is_integer(rows) and is_integer(cols) and rows > 0 and cols > 0:
            return int(rows) * int(cols)
        return None
    if builder in ("ring", "random"):
        n = params.get("n")
        return int(n) if is_integer(n) and n > 0 else None
    return None


def format_bytes(size: float) -> str:
    """``size`` bytes in binary units, to 2 significant digits (``"931 GiB"``)."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if size < 1024 or unit == "TiB":
            return f"{size:.2g} {unit}" if size < 100 else f"{size:,.0f} {unit}"
        size /= 1024
    raise AssertionError("unreachable")


def check_world_size(name: str, num_nodes: int) -> None:
    """Refuse a world of ``num_nodes`` nodes whose dense tables exceed :data:`MAX_WORLD_BYTES`.

    Raises
    ------
    ValueError
        ``<name> builds a world of N nodes: its dense node-by-node tables need about X; the
        limit is 16 GiB (about M nodes)``.
    """
    need = WORLD_BYTES_PER_NODE_PAIR * float(num_nodes) ** 2
    if need > MAX_WORLD_BYTES:
        most = int((MAX_WORLD_BYTES / WORLD_BYTES_PER_NODE_PAIR) ** 0.5)
        raise ValueError(
            f"{name} builds a world of {num_nodes:,} nodes: its dense node-by-node tables "
            f"({WORLD_BYTES_PER_NODE_PAIR} bytes per node pair) need about "
            f"{format_bytes(need)}; the limit is {format_bytes(MAX_WORLD_BYTES)} "
            f"(about {most:,} nodes)"
        )


def _resolve_world(graph: Any, params: Mapping[str, Any] | None) -> World:
    """The :class:`World` named by the ``graph`` and ``graph_params`` fields."""
    if isinstance(graph, World | nx.Graph):
        if params:
            raise ValueError(
                "graph_params only apply to a builder name "
                f"({', '.join(sorted(BUILDERS))}), not to a given graph"
            )
        if isinstance(graph, World):
            return graph
        check_world_size("graph", graph.number_of_nodes())
        try:
            return world_from_networkx(graph)
        except (ValueError, TypeError) as error:
            raise ValueError(f"graph: {error}") from None
    if not isinstance(graph, str):
        raise ValueError(
            "graph must be a networkx.Graph, a World or a builder name "
            f"({', '.join(sorted(BUILDERS))}), got {type(graph).__name__}"
        )
    if graph not in BUILDERS:
        raise ValueError(f"graph: unknown builder {graph!r}; choose one of {sorted(BUILDERS)}")
    kwargs = dict(params or {})
    nodes = builder_num_nodes(graph, kwargs)
    if nodes is not None:
        check_world_size(f"graph_params {kwargs!r} of {graph!r}", nodes)
    if graph == "random":
        if "rng" in kwargs:
            raise ValueError(
                "graph_params for the 'random' builder take an integer 'seed', not an 'rng' "
                "(so the same configuration always gives the same graph)"
            )
        if "seed" not in kwargs:
            raise ValueError(
                "graph_params for the 'random' builder need an integer 'seed' "
                "(e.g. {'n': 100, 'p': 0.05, 'seed': 0})"
            )
        seed = require_int("graph_params['seed']", kwargs.pop("seed"), 0)
        kwargs["rng"] = np.random.default_rng(seed)
    elif "seed" in kwargs:
        raise ValueError(
            f"graph_params['seed'] only applies to the 'random' builder, not {graph!r}"
        )
    try:
        return build_world(graph, kwargs)
    except (ValueError, TypeError) as error:
        raise ValueError(f"graph: {error}") from None


def _freeze(value: Any) -> Any:
    """Lists, ranges and arrays as tuples, numpy integers as ints."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, list | tuple | range):
        return tuple(_freeze(x) for x in value)
    if isinstance(value, np.integer):
        return int(value)
    return value


def _per_item(
    world: World, name: str, value: Any, count: int, what: str, allowed: str
) -> list[tuple[str, Any]]:
    """``(field path, value)`` for each of ``count`` items: one value for all, or a sequence."""
    if isinstance(value, np.ndarray):
        value = value.tolist()  # a 0-d array becomes its scalar
    if not isinstance(value, list | tuple | range):
        return [(name, value)] * count
    items = list(value)
    if len(items) != count:
        are = f"is {count} {what}" if count == 1 else f"are {count} {what}s"
        raise ValueError(
            f"{name} has {len(items)} entries, but there {are}: expected {allowed}"
            f"{_label_hint(world, value)}"
        )
    return [(f"{name}[{i}]", item) for i, item in enumerate(items)]


def _node(world: World, path: str, value: Any, allowed: str) -> int:
    """The node index ``value``, or a ``ValueError`` naming ``path`` and what is allowed."""
    if (
        isinstance(value, _INT_TYPES)
        and not isinstance(value, bool | np.bool_)
        and 0 <= value < world.num_nodes
    ):
        return int(value)
    raise ValueError(
        f"{path} = {value!r} is not allowed: expected {allowed}{_label_hint(world, value)}"
    )


def _label_hint(world: World, value: Any) -> str:
    """A pointer to the index when ``value`` is one of the graph's display labels."""
    label = tuple(value) if isinstance(value, list) else value  # (r, c) read from JSON
    try:
        index = world.node_index(label)
    except ValueError:
        return ""
    return f"; {label!r} is the label of node {index} (labels are for display only)"


def _start_index(world: World, value: Any, count: int) -> tuple[int, ...]:
    """The ``start_nodes`` field as one node index per agent."""
    num_nodes = world.num_nodes
    if isinstance(value, str) and value == SPREAD:
        return tuple(i % num_nodes for i in range(count))
    allowed = f"a node index in 0..{num_nodes - 1}, one per agent ({count}), or {SPREAD!r}"
    return tuple(
        _node(world, path, item, allowed)
        for path, item in _per_item(world, "start_nodes", value, count, "agent", allowed)
    )


def _object_spec(world: World, value: Any, count: int) -> tuple[int | str | None, ...]:
    """The ``object_nodes`` field as one node index, ``"random"`` or None per object."""
    allowed = (
        f"a node index in 0..{world.num_nodes - 1}, {RANDOM!r}, {ABSENT!r} or None, "
        f"or one such per object ({count})"
    )
    specs: list[int | str | None] = []
    for path, item in _per_item(world, "object_nodes", value, count, "object", allowed):
        if item is None or (isinstance(item, str) and item == ABSENT):
            specs.append(None)
        elif isinstance(item, str) and item == RANDOM:
            specs.append(RANDOM)
        else:
            specs.append(_node(world, path, item, allowed))
    return tuple(specs)


__all__ = [
    "ABSENT",
    "DEFAULT",
    "MAX_WORLD_BYTES",
    "NOT_SEEN",
    "NUM_LABELS",
    "OBJECT_MODES",
    "OBSERVE_MODES",
    "RANDOM",
    "SPREAD",
    "SocialSearchConfig",
    "builder_num_nodes",
    "check_world_size",
    "format_bytes",
]
