"""``social_search_v0``: several searchers on one graph, as a PettingZoo parallel environment.

A thin shell around the pure engine in :mod:`envs.social_search`: it parses and checks
actions, keeps the current :class:`~envs.social_search.WorldState`, and builds the
per-agent dicts PettingZoo expects. The environment is the generative *process* (the true
world); it holds no agent's beliefs.

Module functions, as in PettingZoo's own environments:

* :func:`parallel_env` ``(**config)`` → the :class:`SocialSearchParallelEnv`;
* :func:`env` ``(**config)`` → its AEC form (PettingZoo's parallel-to-AEC conversion, checking
  each action as it is given);
* :data:`raw_env` → the ``ParallelEnv`` class itself.

Every keyword has a default, so ``parallel_env()`` is the paper's scenario 1: its 13-node graph,
one agent at node 0, the object at node 5, ``max_cycles=29`` (30 observations), searching on
after the find.

Spaces (built once; the same objects on every call)
---------------------------------------------------
Observation, a ``Dict`` (keys in this order):

* ``"location"`` ``Discrete(N)``: own node;
* ``"visible"`` ``Discrete(2)``: 1 if the agent stands on its object (the world's observation is
  exact), else 0;
* ``"others_labels"`` ``MultiDiscrete([K + 1] * (n - 1))``, only when ``displays`` is on: the
  label each other agent displayed in this step, category ``K = 8`` meaning "not seen" (at
  reset, out of view, or finished);
* ``"others_locations"`` ``MultiDiscrete([N + 1] * (n - 1))``, only when
  ``observe_locations``: each other agent's node, ``N`` when not seen.
* ``"others_label_nodes"`` ``MultiDiscrete([N + 1] * (n - 1))``, only when ``displays`` and
  ``observe_locations`` are both on: the node where each seen label was felt (its sender's
  node at the start of the step, before the move), ``N`` when no label is seen.

The slots list the other agents in index order (agent_1's slots are agent_0, agent_2, ...).
With one agent there are no others: the slot spaces are ``MultiDiscrete([])`` of shape
``(0,)`` and the values empty int64 arrays, so the keys (and the code that reads them) do not
depend on the number of agents.

Action: ``Discrete(N)``, the move target ("go to k", as in the paper), when displays are off;
``MultiDiscrete([N, K])``, (move target, displayed label index into
:data:`social_affect.emotion.LABELS`), when they are on.

Dynamics
--------
A move to a non-adjacent node leaves the agent where it is. Reward ``find_reward`` (+1) comes
in the step an agent first sees its object; an agent that starts on its object has found it at
reset and is paid with the first step (and, with ``terminate_on_find``, terminates then).
Agents leave ``agents`` in the step they terminate or are truncated; after ``max_cycles``
steps every live agent is truncated (an agent terminating in that very step is terminated, not
truncated). An agent finished in an earlier step is "not seen" by the others; one finishing
in this step still acted, so its display and location in this step are seen.

Infos (Python types, never NaN): ``node``, ``found``, ``found_at`` (step of the first find,
``-1`` if none), ``object_node`` (``-1`` when absent), ``t`` (steps taken) and ``display``
(label shown this step, ``-1`` if none).

Seeding follows Gymnasium: ``reset(seed=s)`` makes the world generator
``social_affect.seeding.world_rng(s)`` (child 0 of ``SeedSequence(s)``, as a runner spawning
world-then-agents streams would); ``reset()`` on a fresh environment seeds from entropy, later
``reset()`` calls continue the stream. Random object placement is the only randomness.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec_wrapper
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from social_affect.emotion import LABELS
from social_affect.seeding import world_rng
from social_affect.worlds import World

from .social_search import (
    NOT_SEEN,
    NUM_LABELS,
    SocialSearchConfig,
    WorldState,
    global_state,
    initial_state,
    observe,
    state_bounds,
    step_world,
    text_view,
)

RENDER_MODES: tuple[str, ...] = ("human", "ansi", "rgb_array")
_INT_TYPES = (int, np.integer)
_BOOL_TYPES = (bool, np.bool_)


class SocialSearchParallelEnv(ParallelEnv):
    """Several searchers on one graph (PettingZoo ``ParallelEnv``).

    Parameters
    ----------
    config : SocialSearchConfig, optional
        A ready configuration; alternatively pass its fields as keywords (not both).
    render_mode : {"human", "ansi", "rgb_array"} or None
        ``human`` prints the text view (on every reset/step and on ``render()``), ``ansi``
        returns it as a string, ``rgb_array`` returns the graph drawn with matplotlib.
    **config_fields
        Fields of :class:`~envs.social_search.SocialSearchConfig`: ``graph``,
        ``graph_params``, ``num_agents``, ``start_nodes``, ``objects``, ``object_nodes``,
        ``observe_others``, ``radius``, ``displays``, ``observe_locations``, ``max_cycles``,
        ``terminate_on_find``, ``find_reward``.

    Raises
    ------
    ValueError
        For any bad configuration field (naming it and what is allowed), an unknown keyword
        or an unknown render mode, before anything runs.

    Attributes
    ----------
    possible_agents : list of str
        ``["agent_0", ..., "agent_{n-1}"]``, fixed.
    agents : list of str
        The live agents (empty before the first reset).
    state_space : gymnasium.spaces.Box
        Bounds of :meth:`state` (int64).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "social_search_v0",
        "render_modes": list(RENDER_MODES),
        "render_fps": 4,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        config: SocialSearchConfig | None = None,
        *,
        render_mode: str | None = None,
        **config_fields: Any,
    ) -> None:
        if config is None:
            config = _make_config(config_fields)
        elif config_fields:
            raise ValueError(
                "pass either a SocialSearchConfig or configuration keywords, not both "
                f"(got keywords {sorted(config_fields)})"
            )
        elif not isinstance(config, SocialSearchConfig):
            raise ValueError(f"config must be a SocialSearchConfig, got {type(config).__name__}")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(
                f"render_mode must be None or one of {RENDER_MODES}, got {render_mode!r}"
            )

        self._config = config
        self.render_mode = render_mode
        self.possible_agents: list[str] = list(config.agent_names)
        self._index = {name: i for i, name in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        self._live: set[str] = set()
        self._state: WorldState | None = None
        self._rng: np.random.Generator | None = None
        self._figure: Any = None
        self._layout: np.ndarray | None = None

        n, num_nodes = config.num_agents, config.num_nodes
        self.observation_spaces = {a: self._observation_space() for a in self.possible_agents}
        self.action_spaces = {a: self._action_space() for a in self.possible_agents}
        low, high = state_bounds(config)
        self.state_space = spaces.Box(low=low, high=high, dtype=np.int64)
        self._num_nodes = num_nodes
        self._n = n

    # ---- configuration ---------------------------------------------------------------------

    @property
    def config(self) -> SocialSearchConfig:
        """The frozen configuration in force."""
        return self._config

    @property
    def world(self) -> World:
        """The graph as arrays (nodes renumbered 0..N-1)."""
        return self._config.world

    @property
    def max_cycles(self) -> int:
        """Steps after which live agents are truncated.

        Assignable (PettingZoo's API test sets it); the new value is validated and replaces
        the configuration's, and applies from the next step.
        """
        return self._config.max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        self._config = self._config.with_max_cycles(value)

    # ---- spaces ----------------------------------------------------------------------------

    def _observation_space(self) -> spaces.Dict:
        config = self._config
        n, num_nodes = config.num_agents, config.num_nodes
        items: list[tuple[str, spaces.Space]] = [
            ("location", spaces.Discrete(num_nodes)),
            ("visible", spaces.Discrete(2)),
        ]
        if config.displays:
            items.append(("others_labels", spaces.MultiDiscrete(np.full(n - 1, NUM_LABELS + 1))))
        if config.observe_locations:
            items.append(("others_locations", spaces.MultiDiscrete(np.full(n - 1, num_nodes + 1))))
        if config.displays and config.observe_locations:
            items.append(
                ("others_label_nodes", spaces.MultiDiscrete(np.full(n - 1, num_nodes + 1)))
            )
        return spaces.Dict(items)

    def _action_space(self) -> spaces.Space:
        config = self._config
        if config.displays:
            return spaces.MultiDiscrete(np.array([config.num_nodes, NUM_LABELS]))
        return spaces.Discrete(config.num_nodes)

    def observation_space(self, agent: str) -> spaces.Dict:
        """The observation space of ``agent`` (the same object on every call)."""
        try:
            return self.observation_spaces[agent]
        except (KeyError, TypeError):
            raise ValueError(self._unknown(agent)) from None

    def action_space(self, agent: str) -> spaces.Space:
        """The action space of ``agent`` (the same object on every call)."""
        try:
            return self.action_spaces[agent]
        except (KeyError, TypeError):
            raise ValueError(self._unknown(agent)) from None

    def _unknown(self, agent: Any) -> str:
        return f"unknown agent {agent!r}; agents are {_agent_range(self.possible_agents)}"

    # ---- episode ---------------------------------------------------------------------------

    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, dict[str, Any]]]:
        """Start an episode.

        Parameters
        ----------
        seed : int or None
            Non-negative integer: the world generator becomes
            ``social_affect.seeding.world_rng(seed)``. None: seed from fresh entropy on the
            first reset, else continue the current stream.
        options : mapping or None
            Accepted for API compatibility; no option is read.

        Returns
        -------
        observations, infos : dict
            One entry per agent.
        """
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(f"options must be a mapping or None, got {type(options).__name__}")
        if seed is not None:
            self._rng = world_rng(seed)
        elif self._rng is None:
            self._rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence()))
        self._state = initial_state(self._config, self._rng)
        self.agents = list(self.possible_agents)
        self._live = set(self.agents)
        everyone = np.arange(self._n)
        observations = self._observations(everyone)
        infos = self._infos(everyone)
        if self.render_mode == "human":
            self.render()
        return observations, infos

    def step(self, actions: Mapping[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """Move every live agent at once.

        Parameters
        ----------
        actions : mapping
            One action per live agent: an integer move target in ``0..N-1`` (Python or
            numpy integer) when displays are off; a pair (move target, label in ``0..K-1``)
            when they are on.

        Returns
        -------
        observations, rewards, terminations, truncations, infos : dict
            Fresh dicts keyed by the agents that were live at the start of the step.

        Raises
        ------
        ValueError
            For an action out of range or of the wrong type or shape, an action for an
            unknown or finished agent, or a missing action for a live agent; the message
            names the agent and the allowed range. Nothing changes in that case.
        RuntimeError
            If called before :meth:`reset`.
        """
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        if not isinstance(actions, Mapping):
            raise ValueError(
                f"actions must be a dict from agent name to action, got {type(actions).__name__}"
            )
        if not self.agents and not actions:
            return {}, {}, {}, {}, {}
        moves, labels = self._parse_actions(actions)
        names = self.agents
        acting = np.flatnonzero(self._state.active)
        self._state, outcome = step_world(self._config, self._state, moves, labels)

        observations = self._observations(acting)
        infos = self._infos(acting)
        rewards = dict(zip(names, outcome.rewards[acting].tolist(), strict=True))
        terminations = dict(zip(names, outcome.terminated[acting].tolist(), strict=True))
        truncations = dict(zip(names, outcome.truncated[acting].tolist(), strict=True))
        if (outcome.terminated | outcome.truncated).any():
            self.agents = [self.possible_agents[i] for i in np.flatnonzero(self._state.active)]
            self._live = set(self.agents)
        else:
            self.agents = list(names)
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    # ---- actions ---------------------------------------------------------------------------

    def _parse_actions(self, actions: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray | None]:
        """Check the actions and spread them into full-length move (and label) arrays."""
        if actions.keys() != self._live:
            self._raise_for_agents(actions)
        live = self.agents
        values = [actions[a] for a in live]
        parsed = _fast_parse(values, self._config.displays, self._num_nodes)
        if parsed is None:  # something unusual: parse one by one, naming the first bad agent
            parsed = np.array(
                [self._parse_one(a, v) for a, v in zip(live, values, strict=True)],
                dtype=np.int64,
            )
        index = self._state.active  # type: ignore[union-attr]
        moves = np.zeros(self._n, dtype=np.int64)
        if self._config.displays:
            labels = np.zeros(self._n, dtype=np.int64)
            moves[index] = parsed[:, 0]
            labels[index] = parsed[:, 1]
            return moves, labels
        moves[index] = parsed
        return moves, None

    def _raise_for_agents(self, actions: Mapping[str, Any]) -> None:
        for agent in actions:
            if agent not in self._index:
                raise ValueError(
                    f"action for {self._unknown(agent)}; live agents: {_agent_range(self.agents)}"
                )
            if agent not in self._live:
                raise ValueError(
                    f"action for {agent!r}, which has already terminated or been truncated; "
                    f"live agents: {_agent_range(self.agents) or 'none (call reset())'}"
                )
        for agent in self.agents:
            if agent not in actions:
                raise ValueError(
                    f"missing action for live agent {agent!r}: every live agent must act each "
                    f"step with {self._allowed()}"
                )

    def _allowed(self) -> str:
        last = self._num_nodes - 1
        if self._config.displays:
            return (
                f"a pair (move target in 0..{last}, displayed label in 0..{NUM_LABELS - 1}), "
                f"MultiDiscrete([{self._num_nodes}, {NUM_LABELS}])"
            )
        return f"an integer move target in 0..{last}, Discrete({self._num_nodes})"

    def _parse_one(self, agent: str, value: Any) -> int | tuple[int, int]:
        """``value`` as a move (or move, label); ValueError naming ``agent`` if invalid."""
        bad = ValueError(f"invalid action for {agent!r}: expected {self._allowed()}, got {value!r}")
        if self._config.displays:
            if isinstance(value, np.ndarray):
                if value.shape != (2,) or value.dtype.kind not in "iu":
                    raise bad
                move, label = value.tolist()
            elif isinstance(value, list | tuple) and len(value) == 2:
                if not all(_is_int(x) for x in value):
                    raise bad
                move, label = (int(x) for x in value)
            else:
                raise bad
            if not (0 <= move < self._num_nodes and 0 <= label < NUM_LABELS):
                raise bad
            return move, label
        if isinstance(value, np.ndarray):
            if value.shape != () or value.dtype.kind not in "iu":
                raise bad
            value = value.item()
        if not _is_int(value) or not 0 <= value < self._num_nodes:
            raise bad
        return int(value)

    # ---- per-agent dicts -------------------------------------------------------------------

    def _observations(self, index: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
        arrays = observe(self._config, self._state)  # type: ignore[arg-type]
        names = [self.possible_agents[i] for i in index.tolist()]
        keys = list(arrays)
        if len(index) == self._n:  # everyone acted: no need to gather rows
            columns = [arrays[k] for k in keys]
        else:
            columns = [arrays[k][index] for k in keys]
        if len(keys) == 2:
            return {
                name: {"location": loc, "visible": vis}
                for name, loc, vis in zip(names, columns[0], columns[1], strict=True)
            }
        return {
            name: dict(zip(keys, row, strict=True))
            for name, *row in zip(names, *columns, strict=True)
        }

    def _infos(self, index: np.ndarray) -> dict[str, dict[str, Any]]:
        state: WorldState = self._state  # type: ignore[assignment]
        config = self._config
        num_nodes = self._num_nodes
        object_nodes = state.object_nodes[config.object_of_agent[index]]
        object_nodes = np.where(object_nodes == num_nodes, -1, object_nodes).tolist()
        displayed = state.displayed[index]
        displayed = np.where(displayed == NOT_SEEN, -1, displayed).tolist()
        t = state.t
        return {
            self.possible_agents[i]: {
                "node": node,
                "found": found,
                "found_at": found_at,
                "object_node": obj,
                "t": t,
                "display": display,
            }
            for i, node, found, found_at, obj, display in zip(
                index.tolist(),
                state.positions[index].tolist(),
                state.found[index].tolist(),
                state.found_at[index].tolist(),
                object_nodes,
                displayed,
                strict=True,
            )
        }

    # ---- global state ----------------------------------------------------------------------

    def state(self) -> np.ndarray:
        """The whole world as one int64 vector (see :func:`envs.social_search.state_layout`)."""
        if self._state is None:
            raise RuntimeError("call reset() before state()")
        return global_state(self._config, self._state)

    @property
    def world_state(self) -> WorldState | None:
        """The current immutable engine state (None before the first reset)."""
        return self._state

    # ---- rendering -------------------------------------------------------------------------

    def render(self) -> str | np.ndarray | None:
        """Render per ``render_mode``: print (human), a string (ansi) or an RGB array."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() called without a render_mode; pass render_mode= to the environment"
            )
            return None
        if self._state is None:
            raise RuntimeError("call reset() before render()")
        if self.render_mode == "human":
            print(text_view(self._config, self._state))
            return None
        if self.render_mode == "ansi":
            return text_view(self._config, self._state)
        return self._render_rgb()

    def _render_rgb(self) -> np.ndarray:
        import networkx as nx
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.collections import LineCollection
        from matplotlib.figure import Figure

        config = self._config
        state: WorldState = self._state  # type: ignore[assignment]  # render() checked it
        num_nodes = self._num_nodes
        if self._layout is None:
            graph = config.world.to_networkx()
            # The layout has its own fixed generator: drawing never touches the world stream.
            if num_nodes <= 300:
                layout = nx.spring_layout(graph, seed=0)
            else:
                layout = nx.circular_layout(graph)
            self._layout = np.array([layout[i] for i in range(num_nodes)], dtype=float)
        if self._figure is None:
            self._figure = Figure(figsize=(5, 5), dpi=80)
            FigureCanvasAgg(self._figure)
        figure = self._figure
        figure.clear()
        ax = figure.add_axes((0.02, 0.02, 0.96, 0.9))
        ax.set_axis_off()
        xy = self._layout
        rows, cols = np.nonzero(np.triu(config.world.adjacency))
        ax.add_collection(
            LineCollection(
                np.stack([xy[rows], xy[cols]], axis=1), colors="0.75", linewidths=1.0, zorder=1
            )
        )
        ax.scatter(xy[:, 0], xy[:, 1], s=120, c="white", edgecolors="0.4", zorder=2)
        if num_nodes <= 40:
            for i, (x, y) in enumerate(xy):
                ax.text(x, y, str(i), ha="center", va="center", fontsize=6, zorder=3)
        present = state.object_nodes[state.object_nodes < num_nodes]
        if present.size:
            ax.scatter(
                xy[present, 0],
                xy[present, 1],
                s=700,
                marker="*",
                c="gold",
                edgecolors="darkgoldenrod",
                zorder=1.5,
            )
        # Agents sit on a small ring around their node, coloured by their displayed label.
        n = self._n
        angle = 2 * np.pi * np.arange(n) / max(n, 1)
        spread = 0.04 * np.ptp(xy, axis=0).max() if num_nodes > 1 else 0.04
        offsets = spread * np.stack([np.cos(angle), np.sin(angle)], axis=1) * (n > 1)
        agent_xy = xy[state.positions] + offsets
        palette = _label_colours()
        colours = palette[state.displayed].copy()
        colours[~state.active, 3] = 0.35  # finished agents fade out
        # Agents that have found their object get a black ring.
        ax.scatter(
            agent_xy[:, 0],
            agent_xy[:, 1],
            s=60,
            c=colours,
            edgecolors="black",
            linewidths=np.where(state.found, 1.8, 0.0),
            zorder=5,
        )
        ax.set_title(
            f"social_search_v0  t={state.t}/{config.max_cycles}  "
            f"found {int(state.found.sum())}/{n}",
            fontsize=9,
        )
        if config.displays:
            handles = [
                ax.scatter([], [], s=30, color=palette[k], label=LABELS[k])
                for k in range(NUM_LABELS)
            ]
            ax.legend(handles=handles, fontsize=6, loc="lower left", ncol=4, frameon=False)
        ax.autoscale_view()
        ax.margins(0.08)
        canvas = figure.canvas
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        """Release the rendering figure (the environment can still be reset and used)."""
        self._figure = None


def _label_colours() -> np.ndarray:
    """RGBA per label index 0..K-1 (a qualitative palette) plus grey for "nothing shown"."""
    from matplotlib import colormaps

    # tab10 without its grey (index 7), which is kept for "nothing shown".
    colours = colormaps["tab10"](np.array([0, 1, 2, 3, 4, 5, 6, 8])[:NUM_LABELS])
    return np.vstack([colours, [0.6, 0.6, 0.6, 1.0]])


def _is_int(value: Any) -> bool:
    return isinstance(value, _INT_TYPES) and not isinstance(value, _BOOL_TYPES)


def _fast_parse(values: list[Any], displays: bool, num_nodes: int) -> np.ndarray | None:
    """All actions as one int64 array if every one is valid, else None (then check each).

    Vectorised: one ``np.asarray`` and range check over all agents; the per-value Python work
    is a ``type`` lookup, so booleans and floats cannot slip through numpy's type promotion.
    """
    types = set(map(type, values))
    if displays:
        if types != {np.ndarray}:
            return None  # lists/tuples, or junk: the careful per-agent path decides
        if any(v.dtype.kind not in "iu" for v in values):
            return None
        try:
            array = np.asarray(values)
        except ValueError:  # ragged shapes
            return None
        if array.shape != (len(values), 2):
            return None
        if len(values) and (
            array.min() < 0 or array[:, 0].max() >= num_nodes or array[:, 1].max() >= NUM_LABELS
        ):
            return None
        return array.astype(np.int64, copy=False)
    if not all(issubclass(t, _INT_TYPES) and not issubclass(t, _BOOL_TYPES) for t in types):
        return None
    try:
        array = np.asarray(values)
    except OverflowError:
        return None
    if array.dtype.kind not in "iu" or array.shape != (len(values),):
        return None
    if len(values) and (array.min() < 0 or array.max() >= num_nodes):
        return None
    return array.astype(np.int64, copy=False)


def _agent_range(agents: list[str]) -> str:
    if not agents:
        return ""
    if len(agents) <= 4:
        return ", ".join(agents)
    return f"{agents[0]} .. {agents[-1]} ({len(agents)} agents)"


def _make_config(fields: dict[str, Any]) -> SocialSearchConfig:
    try:
        return SocialSearchConfig(**fields)
    except TypeError as error:
        from dataclasses import fields as dataclass_fields

        allowed = sorted(f.name for f in dataclass_fields(SocialSearchConfig) if f.init)
        raise ValueError(f"{error}; configuration keywords are: {', '.join(allowed)}") from None


raw_env = SocialSearchParallelEnv
"""The ``ParallelEnv`` class itself."""


def parallel_env(**config: Any) -> SocialSearchParallelEnv:
    """The environment as a PettingZoo ``ParallelEnv``.

    Parameters
    ----------
    **config
        ``render_mode`` and the fields of :class:`~envs.social_search.SocialSearchConfig`;
        all have defaults (the paper's scenario 1 with one agent).
    """
    return SocialSearchParallelEnv(**config)


class _CheckedParallelToAEC(parallel_to_aec_wrapper):
    """PettingZoo's parallel-to-AEC conversion, checking each action when it is given.

    The plain conversion buffers actions until the last agent of a cycle acts, so a bad action
    from agent_0 would surface only on agent_1's turn (and again on every later step); here it
    raises at once, naming the agent that gave it, and nothing is buffered.
    """

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if not (self.terminations[agent] or self.truncations[agent]):
            self.env._parse_one(agent, action)
        super().step(action)


class _OrderedAEC(OrderEnforcingWrapper):
    """PettingZoo's order-enforcing wrapper, with ``max_cycles`` passed to the world."""

    @property
    def max_cycles(self) -> int:
        """Steps before every live agent is truncated; assignable, checked by the env."""
        return self.unwrapped.max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        self.unwrapped.max_cycles = value


def env(**config: Any) -> AECEnv:
    """The environment in PettingZoo's AEC form.

    PettingZoo's ``parallel_to_aec`` conversion of :func:`parallel_env` (with its order
    enforcing wrapper), except that each action is checked when it is given.
    """
    return _OrderedAEC(_CheckedParallelToAEC(parallel_env(**config)))


__all__ = ["RENDER_MODES", "SocialSearchParallelEnv", "env", "parallel_env", "raw_env"]
