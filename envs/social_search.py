"""The shared search world as pure, vectorised functions: the engine behind ``social_search_v0``.

This module is the generative *process*: where every agent is, where the objects really are,
what each agent sees. It holds no agent's beliefs and imports neither PettingZoo nor
matplotlib; :mod:`envs.social_search_env` wraps it in the PettingZoo ``ParallelEnv`` API and
:mod:`envs.rendering` draws it.

Two values carry everything:

* :class:`~envs.config.SocialSearchConfig`, the frozen, validated configuration, with the
  read-only tables derived from it (adjacency, within-radius table, move mask);
* :class:`WorldState`, one immutable snapshot of the world at step ``t``.

The functions below map a state to the next one (:func:`step_world`), to what agents observe
(:func:`observe`, stacked over agents) and to who sees whom (:func:`seen_pairs`, sparse); the
flat vector layouts of an observation and of the global state live in :mod:`envs.layouts`
(re-exported here). Every update is vectorised over agents: positions are an int64 array of
shape ``(n,)``, visibility is a numpy comparison, "who sees whom" per-node lists (the agents
at each node, and each node's ball as CSR rows of the within-radius table), so its memory is
O(agents x agents seen), never agents squared; only the PettingZoo observation's ``n - 1``
slots per agent are dense, as the observation space defines them. A runner that keeps its
agents in arrays can drive these functions directly and skip the per-agent dicts; the shell
adds nothing to the dynamics.

Timing of a label: the label an agent displays with its step-t move was felt at its node at
t, before the move (``WorldState.display_nodes``); the observation that carries it (t + 1)
shows where the sender is after the move.

Conventions
-----------
* Nodes are the integers ``0..N-1``, the sorted order of the graph's own labels
  (:mod:`social_affect.worlds`), everywhere: configuration, states, observations, actions and
  infos. The labels themselves (``(r, c)`` on a grid) are for display only.
* ``K = len(LABELS) = 8`` emotion labels (:data:`social_affect.emotion.LABELS`); the label
  value ``K`` means "not seen" in observations and "nothing displayed" in the state.
* An object node equal to ``N`` means "absent" inside the engine (no agent position can equal
  it, so ``positions == object_nodes`` is exact visibility with no special case); the PettingZoo
  infos report an absent object as ``-1``.
* The other agents in an agent's observation are the remaining agents in index order
  (:func:`others_index`); with one agent there are none, and the slot arrays have shape ``(0,)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .config import (
    NOT_SEEN,
    NUM_LABELS,
    OBJECT_MODES,
    OBSERVE_MODES,
    RANDOM,
    SocialSearchConfig,
)
from .layouts import (
    flatten_observations,
    global_state,
    observation_bounds,
    observation_layout,
    state_bounds,
    state_layout,
)
from .seen import SeenView, seen_pairs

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

    Rows of agents that are not ``state.present`` are never delivered (the PettingZoo shell
    returns observations only to the agents that took part in the step); their ``others_*``
    slots show nobody. The slots are filled from the sparse :func:`seen_pairs`.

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
        ``"action_mask"`` shape (n, N), int8, only with ``config.action_mask``: 1 for the move
        targets that change the node and for staying (rows of ``config.move_mask``).
    """
    visible = object_visible(state.positions, state.object_nodes, config.object_of_agent)
    result = {"location": state.positions, "visible": visible.astype(np.int64)}
    if config.displays or config.observe_locations:
        result.update(_slot_arrays(config, state))
    if config.action_mask:
        result["action_mask"] = config.move_mask[state.positions]
    return result


def _slot_arrays(config: SocialSearchConfig, state: WorldState) -> dict[str, np.ndarray]:
    """The ``others_*`` slot arrays of :func:`observe`, (n, n - 1) each, from the sparse view.

    Every slot starts "not seen" and each seen pair (:func:`seen_pairs`) is written into its
    observer's row at its sender's slot (``sender - (sender > observer)``): O(n^2) for the
    slots themselves (the observation's size) and O(m) for the m pairs, with no (n, n)
    temporaries.
    """
    n, num_nodes = config.num_agents, config.num_nodes
    view = seen_pairs(config, state)
    slot = view.observer * max(n - 1, 0) + view.sender - (view.sender > view.observer)
    columns = []
    if config.displays:
        columns.append(("others_labels", NOT_SEEN, view.label))
    if config.observe_locations:
        columns.append(("others_locations", num_nodes, view.sender_node))
    if config.displays and config.observe_locations:
        columns.append(("others_label_nodes", num_nodes, view.label_node))
    result = {}
    for key, missing, values in columns:
        array = np.full((n, max(n - 1, 0)), missing, dtype=np.int64)
        array.ravel()[slot] = values
        result[key] = array
    return result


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
    "flatten_observations",
    "global_state",
    "initial_state",
    "object_visible",
    "observation_bounds",
    "observation_layout",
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
]
