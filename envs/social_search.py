"""The shared search world as pure, vectorised functions: the engine behind ``social_search_v0``.

This module is the generative *process*: where every agent is, where the objects really are,
what each agent sees. It holds no agent's beliefs and imports no PettingZoo; the
:mod:`envs.social_search_v0` shell wraps it in the PettingZoo ``ParallelEnv`` API.

Two values carry everything:

* :class:`SocialSearchConfig`, the frozen, validated configuration (the graph, the agents,
  the objects, what agents see of each other, run length, rewards), with the arrays derived
  from it (move table, distance-within-radius table, the "other agents" index);
* :class:`WorldState`, one immutable snapshot of the world at step ``t``.

The functions below map a state to the next one (:func:`step_world`) and to what agents
observe (:func:`observe`). Every update is vectorised over agents: positions are an int64
array of shape ``(n,)``, visibility is a numpy comparison, "who sees whom" is a gather from a
precomputed ``(N, N)`` table.

Conventions
-----------
* Nodes are renumbered ``0..N-1`` in sorted order of their original labels
  (:mod:`social_affect.worlds`). The configuration names *original* labels; states,
  observations, actions and infos use the numbers.
* ``K = len(LABELS) = 8`` emotion labels (:data:`social_affect.emotion.LABELS`); the label
  value ``K`` means "not seen" in observations and "nothing displayed" in the state.
* An object node equal to ``N`` means "absent" inside the engine (no agent position can equal
  it, so ``positions == object_nodes`` is exact visibility with no special case); the PettingZoo
  infos report an absent object as ``-1``.
* The other agents in an agent's observation are the remaining agents in index order
  (:func:`others_index`); with one agent there are none, and the slot arrays have shape ``(0,)``.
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
from social_affect.validation import preview, require_int, require_number
from social_affect.worlds import BUILDERS, World, build_world, paper_world, world_from_networkx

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
PAPER_OBJECT_NODE = 5  # scenario 1's object


class _Default:
    """Marks a configuration field left at its default (resolved once the graph is known)."""

    def __repr__(self) -> str:
        return "<default>"


DEFAULT = _Default()
"""Object placement drawn uniformly over the nodes from the world's generator at each reset."""


# --------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------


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
    start_nodes : node label or sequence of labels
        Original node label where every agent starts, or one label per agent. A value that is
        itself a node label of the graph (e.g. ``(0, 1)`` on a grid) counts as a single label;
        lists, arrays and tuples that are not node labels are read as one label per agent.
        Default: the first node in sorted order (node 0 of the paper graph).
    objects : {"shared", "per_agent"}
        One object all agents look for, or one object per agent.
    object_nodes : node label, "random", None, or a sequence of these
        Where each object is: an original node label, ``"random"`` (uniform over the nodes,
        drawn from the environment's generator at each reset, in object order), or None
        (absent). A single value applies to every object; a sequence gives one per object.
        Default: node 5 on the paper graph (scenario 1), ``"random"`` on any other graph.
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
    start_nodes: Any = DEFAULT
    objects: str = "shared"
    object_nodes: Any = DEFAULT
    observe_others: str = "none"
    radius: int = 1
    displays: bool = False
    observe_locations: bool = False
    max_cycles: int = 29
    terminate_on_find: bool = False
    find_reward: float = 1.0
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
        for name in ("displays", "observe_locations", "terminate_on_find"):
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
        if self.start_nodes is DEFAULT:
            _set(self, "start_nodes", world.node_labels[0])
        if self.object_nodes is DEFAULT:
            is_paper = np.array_equal(world.adjacency, paper_world().adjacency)
            _set(self, "object_nodes", PAPER_OBJECT_NODE if is_paper else RANDOM)
        starts = _per_item(world, self.start_nodes, self.num_agents, "start_nodes", "agent")
        _set(self, "start_index", tuple(_node("start_nodes", world, s) for s in starts))
        specs = _per_item(world, self.object_nodes, self.num_objects, "object_nodes", "object")
        _set(self, "object_spec", tuple(_object_spec(world, s) for s in specs))
        # Lists and arrays are stored as tuples, so the frozen value holds nothing mutable.
        _set(self, "start_nodes", _freeze(self.start_nodes))
        _set(self, "object_nodes", _freeze(self.object_nodes))
        if self.observe_others == "radius":
            self.within_radius  # noqa: B018 -- pay for the table now, not in the first step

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

        Nodes are given as renumbered indices, so the result is unambiguous whatever the
        original labels were.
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


def _is_label(world: World, value: Any) -> bool:
    if isinstance(value, bool | np.bool_ | list | np.ndarray):
        return False
    try:
        world.node_index(value)
    except (ValueError, TypeError):
        return False
    return True


def _freeze(value: Any) -> Any:
    """Lists and arrays as tuples (inner lists too, e.g. grid labels read from JSON)."""
    if isinstance(value, np.ndarray):
        value = value.tolist() if value.ndim else value.item()
    if isinstance(value, list):
        return tuple(tuple(x) if isinstance(x, list) else x for x in value)
    return value


def _per_item(world: World, value: Any, count: int, name: str, what: str) -> list[Any]:
    """``value`` repeated ``count`` times, or checked to be a sequence of ``count`` items."""
    is_sequence = isinstance(value, list | tuple | range | np.ndarray) and not (
        isinstance(value, tuple) and _is_label(world, value)
    )
    if isinstance(value, np.ndarray) and value.ndim == 0:
        is_sequence = False
        value = value.item()
    if not is_sequence:
        return [value] * count
    items = list(_freeze(value))
    if len(items) != count:
        raise ValueError(
            f"{name} has {len(items)} entries, but there are {count} {what}s "
            f"(give one per {what}, or a single value for all)"
        )
    return items


def _node(name: str, world: World, label: Any) -> int:
    if isinstance(label, bool | np.bool_):
        raise ValueError(f"{name}: {label!r} is not a node label")
    try:
        return world.node_index(label)
    except (ValueError, TypeError) as error:
        raise ValueError(f"{name}: {error}") from None


def _object_spec(world: World, spec: Any) -> int | str | None:
    if isinstance(spec, str) and spec == RANDOM and RANDOM in world.node_labels:
        raise ValueError(
            f"object_nodes: {RANDOM!r} is ambiguous here, since the graph has a node named "
            f"{RANDOM!r}; rename that node"
        )
    if spec is None or (isinstance(spec, str) and spec == RANDOM):
        return spec
    if not _is_label(world, spec):
        raise ValueError(
            f"object_nodes: {spec!r} is neither a node of the graph, {RANDOM!r} nor None "
            f"(absent); nodes: {preview(world.node_labels)}"
        )
    return world.node_index(spec)


# --------------------------------------------------------------------------------------------
# State and dynamics
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class WorldState:
    """One immutable snapshot of the world (its arrays are read-only).

    Attributes
    ----------
    t : int
        Steps taken since reset.
    positions : np.ndarray, shape (n,), int64
        Node of each agent.
    object_nodes : np.ndarray, shape (num_objects,), int64
        Node of each object, ``N`` when absent.
    found : np.ndarray, shape (n,), bool
        Whether each agent has seen its object at or before ``t``.
    found_at : np.ndarray, shape (n,), int64
        Step at which each agent first saw its object, ``-1`` if not yet.
    rewarded : np.ndarray, shape (n,), bool
        Whether the find reward has been paid (a find at reset is paid with the first step).
    active : np.ndarray, shape (n,), bool
        Whether each agent is still live (neither terminated nor truncated).
    present : np.ndarray, shape (n,), bool
        Agents that took part in the last step (everyone at reset): the ones others can see
        in this observation. An agent finishing in a step is still present in it, so its
        last display is seen; from the next step on it is not.
    displayed : np.ndarray, shape (n,), int64
        Label displayed by each agent in the last step, ``K`` when nothing was displayed
        (at reset, with displays off, or by agents that did not act).
    display_nodes : np.ndarray, shape (n,), int64
        Node where each displayed label was felt: the agent's node at the start of the last
        step, before its move (``N`` exactly where ``displayed`` is ``K``). A label is read
        against this node, not against where its sender stands now.
    """

    t: int
    positions: np.ndarray
    object_nodes: np.ndarray
    found: np.ndarray
    found_at: np.ndarray
    rewarded: np.ndarray
    active: np.ndarray
    present: np.ndarray
    displayed: np.ndarray
    display_nodes: np.ndarray

    def __post_init__(self) -> None:
        for name in (
            "positions",
            "object_nodes",
            "found",
            "found_at",
            "rewarded",
            "active",
            "present",
            "displayed",
            "display_nodes",
        ):
            getattr(self, name).setflags(write=False)


@dataclass(frozen=True, eq=False)
class StepOutcome:
    """What one step produced, per agent (arrays of shape (n,)).

    Attributes
    ----------
    acted : np.ndarray, bool
        Agents that were live at the start of the step (the ones that moved).
    rewards : np.ndarray, float64
        Find reward, 0 for everyone else.
    terminated : np.ndarray, bool
        Agents that terminated in this step (found their object, when configured).
    truncated : np.ndarray, bool
        Agents cut off by ``max_cycles`` in this step (and not terminated).
    """

    acted: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray


def place_objects(config: SocialSearchConfig, rng: np.random.Generator) -> np.ndarray:
    """Object nodes for a new episode, shape (num_objects,), int64 (``N`` = absent).

    Fixed and absent objects need no randomness; the ``"random"`` ones are drawn in one call
    ``rng.integers(N, size=number_of_random_objects)``, in object order, so a runner holding
    the same generator can reproduce the placement.
    """
    nodes = np.array(config.fixed_objects, dtype=np.int64)
    to_draw = nodes < 0
    if to_draw.any():
        nodes[to_draw] = rng.integers(config.num_nodes, size=int(to_draw.sum()))
    return nodes


def object_visible(
    positions: np.ndarray, object_nodes: np.ndarray, object_of_agent: np.ndarray
) -> np.ndarray:
    """Exact visibility: each agent sees its object iff it stands on its node.

    Parameters
    ----------
    positions : np.ndarray, shape (n,), int
    object_nodes : np.ndarray, shape (num_objects,), int
        ``N`` for an absent object, which no position equals.
    object_of_agent : np.ndarray, shape (n,), int

    Returns
    -------
    np.ndarray, shape (n,), bool
    """
    return positions == object_nodes[object_of_agent]


def apply_moves(
    adjacency: np.ndarray, positions: np.ndarray, moves: np.ndarray, acting: np.ndarray
) -> np.ndarray:
    """New positions after "go to k" moves, for all agents at once.

    A move to an adjacent node succeeds; any other target (including the current node)
    leaves the agent where it is, as do agents that are not acting.

    Parameters
    ----------
    adjacency : np.ndarray, shape (N, N), bool
        The world's adjacency (no self-loops).
    positions, moves : np.ndarray, shape (n,), int
        Current nodes and move targets (each in ``0..N-1``).
    acting : np.ndarray, shape (n,), bool
    """
    return np.where(acting & adjacency[positions, moves], moves, positions)


def initial_state(config: SocialSearchConfig, rng: np.random.Generator) -> WorldState:
    """The world at reset: agents on their start nodes, objects placed with ``rng``.

    An agent that starts on its object has found it (``found_at = 0``); its reward is paid
    with the first step.
    """
    n = config.num_agents
    positions = np.array(config.start_index, dtype=np.int64)
    object_nodes = place_objects(config, rng)
    visible = object_visible(positions, object_nodes, config.object_of_agent)
    return WorldState(
        t=0,
        positions=positions,
        object_nodes=object_nodes,
        found=visible,
        found_at=np.where(visible, 0, -1).astype(np.int64),
        rewarded=np.zeros(n, dtype=bool),
        active=np.ones(n, dtype=bool),
        present=np.ones(n, dtype=bool),
        displayed=np.full(n, NOT_SEEN, dtype=np.int64),
        display_nodes=np.full(n, config.num_nodes, dtype=np.int64),
    )


def step_world(
    config: SocialSearchConfig,
    state: WorldState,
    moves: np.ndarray,
    labels: np.ndarray | None = None,
) -> tuple[WorldState, StepOutcome]:
    """Advance the world one step; the input state is not modified.

    Parameters
    ----------
    config : SocialSearchConfig
    state : WorldState
    moves : np.ndarray, shape (n,), int
        Move target of every agent, each in ``0..N-1``; entries of agents that are no longer
        live are ignored (but must still be in range).
    labels : np.ndarray, shape (n,), int, optional
        Displayed label of every agent, each in ``0..K-1``; required exactly when
        ``config.displays`` is on.

    Returns
    -------
    WorldState
        The world at ``t + 1``.
    StepOutcome
        Rewards, terminations and truncations of this step.

    Raises
    ------
    ValueError
        If moves or labels have the wrong shape or range, or labels are given (or missing)
        against ``config.displays``.
    """
    n, num_nodes = config.num_agents, config.num_nodes
    moves = _check_array("moves", moves, n, num_nodes)
    if config.displays:
        if labels is None:
            raise ValueError("labels are required when displays are on")
        labels = _check_array("labels", labels, n, NUM_LABELS)
    elif labels is not None:
        raise ValueError("labels must be None when displays are off")

    acting = state.active
    t = state.t + 1
    positions = apply_moves(config.world.adjacency, state.positions, moves, acting)
    visible = object_visible(positions, state.object_nodes, config.object_of_agent)
    newly_found = acting & visible & ~state.found
    found = state.found | newly_found
    found_at = np.where(newly_found, t, state.found_at)
    paid = acting & found & ~state.rewarded
    rewards = np.where(paid, config.find_reward, 0.0)
    if config.terminate_on_find:
        terminated = acting & found
    else:
        terminated = np.zeros(n, dtype=bool)
    truncated = acting & ~terminated if t >= config.max_cycles else np.zeros(n, dtype=bool)
    if config.displays:
        # The label goes out with the move but was felt where the agent stood before it.
        displayed = np.where(acting, labels, NOT_SEEN)
        display_nodes = np.where(acting, state.positions, num_nodes)
    else:
        displayed = np.full(n, NOT_SEEN, dtype=np.int64)
        display_nodes = np.full(n, num_nodes, dtype=np.int64)
    new_state = WorldState(
        t=t,
        positions=positions,
        object_nodes=state.object_nodes,
        found=found,
        found_at=found_at,
        rewarded=state.rewarded | paid,
        active=acting & ~terminated & ~truncated,
        present=acting,
        displayed=displayed,
        display_nodes=display_nodes,
    )
    return new_state, StepOutcome(
        acted=acting, rewards=rewards, terminated=terminated, truncated=truncated
    )


def _check_array(name: str, values: Any, n: int, upper: int) -> np.ndarray:
    array = np.asarray(values)
    if array.shape != (n,) or array.dtype.kind not in "iu":
        raise ValueError(f"{name} must be an integer array of shape ({n},), got {array!r}")
    if n and (array.min() < 0 or array.max() >= upper):
        raise ValueError(f"{name} must lie in 0..{upper - 1}, got {array!r}")
    return array.astype(np.int64, copy=False)


# --------------------------------------------------------------------------------------------
# What agents observe
# --------------------------------------------------------------------------------------------


def others_index(num_agents: int) -> np.ndarray:
    """Indices of every agent's others, in index order, shape (n, n - 1), int64.

    Row i is ``0..n-1`` without i: ``others_index(3) = [[1, 2], [0, 2], [0, 1]]``. With one
    agent the result has shape (1, 0).
    """
    n = int(num_agents)
    slots = np.arange(max(n - 1, 0), dtype=np.int64)[None, :]
    return slots + (slots >= np.arange(n, dtype=np.int64)[:, None])


def off_diagonal(full: np.ndarray) -> np.ndarray:
    """Drop the diagonal of an (n, n, ...) array: shape (n, n - 1, ...), slots as in
    :func:`others_index` (``off_diagonal(a)[i] == a[i, others_index(n)[i]]``).

    One strided copy (the off-diagonal entries of a row-major square are the rows of a
    ``(n - 1, n + 1)`` reshape minus their last column), far cheaper than a fancy-index gather.
    """
    n = full.shape[0]
    rest = full.shape[2:]
    if n <= 1:
        return np.empty((n, 0, *rest), dtype=full.dtype)
    flat = np.ascontiguousarray(full).reshape(n * n, *rest)[1:]
    return flat.reshape(n - 1, n + 1, *rest)[:, :n].reshape(n, n - 1, *rest)


def seen_by(config: SocialSearchConfig, positions: np.ndarray, present: np.ndarray) -> np.ndarray:
    """Who sees whom, shape (n, n), bool: ``seen[i, j]`` when agent i sees agent j.

    Only ``present`` agents (those that took part in the last step) can be seen.
    ``"everyone"`` sees all of them, ``"radius"`` those within ``config.radius`` hops (rows of
    the precomputed ``within_radius`` table, then a column take), ``"colocated"`` those on the
    same node, ``"none"`` nobody. The diagonal (an agent and itself) carries no meaning.
    """
    n = config.num_agents
    mode = config.observe_others
    if mode == "none":
        return np.zeros((n, n), dtype=bool)
    if mode == "everyone":
        return np.broadcast_to(present, (n, n))
    if mode == "colocated":
        return (positions[:, None] == positions[None, :]) & present
    rows = config.within_radius[positions]  # (n, N)
    return np.take(rows, positions, axis=1) & present


def seen_others(
    config: SocialSearchConfig, positions: np.ndarray, present: np.ndarray
) -> np.ndarray:
    """Which others each agent sees, shape (n, n - 1), bool (slot order of :func:`others_index`).

    :func:`seen_by` without the diagonal.
    """
    return off_diagonal(seen_by(config, positions, present))


def observe(config: SocialSearchConfig, state: WorldState) -> dict[str, np.ndarray]:
    """Every agent's observation of ``state``, stacked over agents.

    Rows of agents that are not ``state.present`` are computed too but never delivered (the
    PettingZoo shell returns observations only to the agents that took part in the step).

    Returns
    -------
    dict of np.ndarray (int64)
        ``"location"`` shape (n,): own node. ``"visible"`` shape (n,): 1 if the agent stands
        on its object, else 0. ``"others_labels"`` shape (n, n - 1), only when displays are on:
        the label each seen other displayed in the last step, ``K`` if not seen (or nothing
        was displayed). ``"others_locations"`` shape (n, n - 1), only when
        ``observe_locations``: each seen other's node now, ``N`` if not seen.
        ``"others_label_nodes"`` shape (n, n - 1), only when both are on: the node where each
        seen label was felt (its sender's node before the move), ``N`` if no label is seen.
    """
    visible = object_visible(state.positions, state.object_nodes, config.object_of_agent)
    result = {"location": state.positions, "visible": visible.astype(np.int64)}
    if config.displays or config.observe_locations:
        seen = seen_by(config, state.positions, state.present)
        if config.displays:
            labels = np.where(seen, state.displayed, NOT_SEEN)
            result["others_labels"] = off_diagonal(labels)
        if config.observe_locations:
            locations = np.where(seen, state.positions, config.num_nodes)
            result["others_locations"] = off_diagonal(locations)
        if config.displays and config.observe_locations:
            label_nodes = np.where(seen, state.display_nodes, config.num_nodes)
            result["others_label_nodes"] = off_diagonal(label_nodes)
    return result


# --------------------------------------------------------------------------------------------
# The sparse view of who sees whom
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SeenView:
    """The (observer, sender) pairs seen in one observation, as parallel arrays (COO form).

    Every array has shape (m,), dtype int64, read-only; pairs are sorted by observer, then
    sender. Pair p says: agent ``observer[p]`` sees agent ``sender[p]`` in this observation.

    Attributes
    ----------
    observer, sender : np.ndarray
        Agent indices; never equal.
    label : np.ndarray
        The label the sender displayed in the last step (``others_labels``), ``K`` when it
        displayed nothing (at reset, or with displays off).
    label_node : np.ndarray
        Where that label was felt, the sender's node before its move
        (``others_label_nodes``), ``N`` when there is no label.
    sender_node : np.ndarray
        Where the sender is now (``others_locations``).

    Notes
    -----
    The view is the world's account; which of its columns an agent actually observes depends
    on the configuration (labels need ``displays``, nodes need ``observe_locations``).
    """

    observer: np.ndarray
    sender: np.ndarray
    label: np.ndarray
    label_node: np.ndarray
    sender_node: np.ndarray

    def __post_init__(self) -> None:
        for name in ("observer", "sender", "label", "label_node", "sender_node"):
            getattr(self, name).setflags(write=False)

    def __len__(self) -> int:
        return int(self.observer.shape[0])

    @classmethod
    def empty(cls) -> SeenView:
        """No pair seen."""
        return cls(*(np.empty(0, dtype=np.int64) for _ in range(5)))

    def labelled(self) -> SeenView:
        """Only the pairs whose sender displayed a label (``label < K``), order kept."""
        keep = self.label != NOT_SEEN
        if keep.all():
            return self
        return SeenView(
            self.observer[keep],
            self.sender[keep],
            self.label[keep],
            self.label_node[keep],
            self.sender_node[keep],
        )


def seen_pairs(config: SocialSearchConfig, state: WorldState) -> SeenView:
    """Who sees whom in the observation of ``state``, sparse: only the pairs actually seen.

    Observers and senders are the agents that receive this observation (``state.present``:
    everyone at reset, afterwards the agents that acted in the last step), so the view holds
    exactly what the PettingZoo observation dicts show in their ``others_*`` slots. Nobody is
    seen when ``observe_others`` is ``"none"`` or when neither displays nor locations are
    observed.

    Agents are grouped by node: for each occupied node u, one row of the node-level "sees"
    relation (within ``radius`` hops, the same node, or every node) picks the agents an
    observer at u sees, in index order; each observer then takes its node's list without
    itself. Cost O(U·n + m) for U occupied nodes and m pairs, with no (n, n) table and no
    Python loop over agents.

    Parameters
    ----------
    config : SocialSearchConfig
    state : WorldState

    Returns
    -------
    SeenView
        Pairs sorted by observer, then sender.
    """
    mode = config.observe_others
    if mode == "none" or not (config.displays or config.observe_locations):
        return SeenView.empty()
    positions, present = state.positions, state.present
    observers = np.flatnonzero(present)
    if observers.size == 0:
        return SeenView.empty()
    if mode == "everyone":
        group = np.zeros(observers.size, dtype=np.int64)
        members = present[None, :]  # (1, n): one group that sees every present agent
    else:
        occupied = np.zeros(config.num_nodes, dtype=bool)
        occupied[positions[observers]] = True
        nodes = np.flatnonzero(occupied)  # (U,)
        group = (np.cumsum(occupied) - 1)[positions[observers]]
        if mode == "colocated":
            members = positions[None, :] == nodes[:, None]
        else:
            members = config.within_radius[nodes][:, positions]  # (U, n)
        members = members & present
    # Sorted by group, then agent index; a flat search is cheaper than a 2-D np.nonzero.
    member_group, member = np.divmod(np.flatnonzero(members), members.shape[1])
    group_size = np.bincount(member_group, minlength=members.shape[0])
    group_start = np.cumsum(group_size) - group_size
    sizes = group_size[group]  # (b,) each observer's list, itself included
    total = int(sizes.sum())
    offsets = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    observer = np.repeat(observers, sizes)
    sender = member[np.repeat(group_start[group], sizes) + offsets]
    keep = sender != observer  # exactly one self-pair per observer
    observer, sender = observer[keep], sender[keep].astype(np.int64, copy=False)
    return SeenView(
        observer=observer,
        sender=sender,
        label=state.displayed[sender],
        label_node=state.display_nodes[sender],
        sender_node=state.positions[sender],
    )


# --------------------------------------------------------------------------------------------
# Global state and text view
# --------------------------------------------------------------------------------------------


def state_layout(config: SocialSearchConfig) -> tuple[tuple[str, int, int], ...]:
    """Blocks of the global state vector: ``(name, length, maximum value)``, in order.

    ``positions`` (n, up to N-1), ``found`` (n, 0/1), ``active`` (n, 0/1), ``object_nodes``
    (num_objects, ``N`` = absent) and, when displays are on, ``displayed`` (n, ``K`` = none)
    and ``display_nodes`` (n, ``N`` = none). Every block's minimum is 0.
    """
    n, num_nodes = config.num_agents, config.num_nodes
    blocks = [
        ("positions", n, num_nodes - 1),
        ("found", n, 1),
        ("active", n, 1),
        ("object_nodes", config.num_objects, num_nodes),
    ]
    if config.displays:
        blocks.append(("displayed", n, NOT_SEEN))
        blocks.append(("display_nodes", n, num_nodes))
    return tuple(blocks)


def state_bounds(config: SocialSearchConfig) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds (int64) of :func:`global_state`, per :func:`state_layout`."""
    high = np.concatenate(
        [np.full(size, top, dtype=np.int64) for _, size, top in state_layout(config)]
    )
    return np.zeros_like(high), high


def global_state(config: SocialSearchConfig, state: WorldState) -> np.ndarray:
    """The whole world as one int64 vector, laid out as in :func:`state_layout`."""
    parts = [state.positions, state.found, state.active, state.object_nodes]
    if config.displays:
        parts.extend((state.displayed, state.display_nodes))
    return np.concatenate([np.asarray(p, dtype=np.int64) for p in parts])


def text_view(config: SocialSearchConfig, state: WorldState) -> str:
    """A plain-text picture of the world: time, objects and one line per agent."""
    num_nodes = config.num_nodes
    objects = ", ".join(
        "absent" if node == num_nodes else str(int(node)) for node in state.object_nodes
    )
    lines = [
        f"social_search_v0  t={state.t}/{config.max_cycles}  world={config.world.name} "
        f"({num_nodes} nodes)  {config.objects} object{'s' if config.num_objects > 1 else ''}"
        f" at: {objects}",
        f"{'agent':<12}{'node':>5}  {'found':<8}{'display':<10}status",
    ]
    for i, name in enumerate(config.agent_names):
        found = f"t={int(state.found_at[i])}" if state.found[i] else "no"
        display = "-" if state.displayed[i] == NOT_SEEN else LABELS[int(state.displayed[i])]
        status = "live" if state.active[i] else "done"
        lines.append(f"{name:<12}{int(state.positions[i]):>5}  {found:<8}{display:<10}{status}")
    return "\n".join(lines)


__all__ = [
    "NOT_SEEN",
    "NUM_LABELS",
    "OBJECT_MODES",
    "OBSERVE_MODES",
    "RANDOM",
    "SeenView",
    "SocialSearchConfig",
    "StepOutcome",
    "WorldState",
    "apply_moves",
    "global_state",
    "initial_state",
    "object_visible",
    "observe",
    "off_diagonal",
    "others_index",
    "place_objects",
    "seen_by",
    "seen_others",
    "seen_pairs",
    "state_bounds",
    "state_layout",
    "step_world",
    "text_view",
]
