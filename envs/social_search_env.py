"""The PettingZoo shell of the shared search world: ``ParallelEnv`` and AEC forms.

A thin layer over the pure engine (:mod:`envs.social_search`): it checks actions
(:mod:`envs.actions`), keeps the current :class:`~envs.social_search.WorldState`, and builds
the per-agent dicts PettingZoo expects from the engine's stacked arrays. It adds nothing to
the dynamics. The public, versioned entry point is :mod:`envs.social_search_v0`, whose
docstring is the environment's card (spaces, values, options, version history).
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

from social_affect.seeding import world_rng
from social_affect.worlds import World

from . import rendering
from .actions import action_space, allowed_actions, mask_space, parse_action, parse_actions
from .config import NOT_SEEN, NUM_LABELS, SocialSearchConfig
from .observation_rows import SLOT_KEYS, Observations
from .social_search import (
    WorldState,
    flatten_observations,
    global_state,
    initial_state,
    observation_bounds,
    observe,
    state_bounds,
    step_world,
)

RENDER_MODES: tuple[str, ...] = ("human", "ansi", "rgb_array")


# --------------------------------------------------------------------------------------------
# The parallel environment
# --------------------------------------------------------------------------------------------


class SocialSearchParallelEnv(ParallelEnv):
    """Several searchers on one graph (PettingZoo ``ParallelEnv``).

    Parameters
    ----------
    config : SocialSearchConfig, optional
        A ready configuration; alternatively pass its fields as keywords (not both).
    render_mode : {"human", "ansi", "rgb_array"} or None
        ``human`` prints the text view (on every reset/step and on ``render()``), ``ansi``
        returns it as a string, ``rgb_array`` returns the graph drawn with matplotlib.
    render_agents : {"labels", "names"}
        ``rgb_array`` only: colour agents by their displayed label (default) or give each a
        distinct colour and its name.
    render_layout : {"spring", "circular", "grid"}
        ``rgb_array`` only: node layout; ``"grid"`` needs a grid graph.
    **config_fields
        Fields of :class:`~envs.config.SocialSearchConfig`: ``graph``, ``graph_params``,
        ``num_agents``, ``start_nodes``, ``objects``, ``object_nodes``, ``observe_others``,
        ``radius``, ``displays``, ``observe_locations``, ``max_cycles``,
        ``terminate_on_find``, ``find_reward``, ``action_mask``, ``flat_observation``,
        ``info_object_node``.

    Raises
    ------
    ValueError
        For any bad configuration field (naming it and what is allowed), an unknown keyword,
        an unknown render mode, style or layout, before anything runs.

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
        render_agents: str = "labels",
        render_layout: str = "spring",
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
        rendering.check_options(config, render_agents, render_layout)

        self._config = config
        self.render_mode = render_mode
        self._render_options = (render_agents, render_layout)
        self._renderer: rendering.RgbRenderer | None = None
        self.possible_agents: list[str] = list(config.agent_names)
        self._index = {name: i for i, name in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        self._live: set[str] = set()
        self._state: WorldState | None = None
        self._rng: np.random.Generator | None = None

        self.observation_spaces = {a: self._observation_space() for a in self.possible_agents}
        self.action_spaces = {a: action_space(config) for a in self.possible_agents}
        low, high = state_bounds(config)
        self.state_space = spaces.Box(low=low, high=high, dtype=np.int64)
        self._num_nodes = config.num_nodes
        self._n = config.num_agents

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

    def _observation_space(self) -> spaces.Space:
        config = self._config
        if config.flat_observation:
            low, high = observation_bounds(config)
            return spaces.Box(low=low, high=high, dtype=np.int64)
        n, num_nodes = config.num_agents, config.num_nodes
        items: list[tuple[str, spaces.Space]] = [
            ("location", spaces.Discrete(num_nodes)),
            ("visible", spaces.Discrete(2)),
        ]
        slots = np.full(n - 1, num_nodes + 1)
        if config.displays:
            items.append(("others_labels", spaces.MultiDiscrete(np.full(n - 1, NUM_LABELS + 1))))
        if config.observe_locations:
            items.append(("others_locations", spaces.MultiDiscrete(slots)))
        if config.displays and config.observe_locations:
            items.append(("others_label_nodes", spaces.MultiDiscrete(slots)))
        if config.action_mask:
            items.append(("action_mask", mask_space(config)))
        return spaces.Dict(items)

    def observation_space(self, agent: str) -> spaces.Space:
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
    ) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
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
        observations, infos = self._observations_and_infos(np.arange(self._n))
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

        observations, infos = self._observations_and_infos(acting)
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
        parsed = parse_actions(self._config, live, [actions[a] for a in live])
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
                    f"step with {allowed_actions(self._config)}"
                )

    # ---- per-agent dicts -------------------------------------------------------------------

    def _observations_and_infos(self, index: np.ndarray) -> tuple[dict[str, Any], dict]:
        """The observations and infos of the agents ``index`` (all of them, or those that
        acted), from one call of the engine's stacked :func:`observe`.

        Each ``others_*`` entry of an agent's dict is a row view of one stacked array built
        for this step (no per-agent copy); the dicts are gathered in an
        :class:`Observations`, which keeps those arrays for :func:`stacked_rows`.
        """
        config = self._config
        arrays = observe(config, self._state)  # type: ignore[arg-type]
        everyone = len(index) == self._n  # then no rows need gathering
        names = [self.possible_agents[i] for i in index.tolist()]
        masks = None
        if config.action_mask:
            moves = arrays.pop("action_mask")
            moves = moves if everyone else moves[index]
            if config.displays:
                labels = np.ones((len(names), NUM_LABELS), dtype=np.int8)
                masks = list(zip(moves, labels, strict=True))
            else:
                masks = list(moves)
        infos = self._infos(index, names)
        if masks is not None and config.flat_observation:
            for name, mask in zip(names, masks, strict=True):
                infos[name]["action_mask"] = mask
        if config.flat_observation:
            flat = flatten_observations(config, arrays)
            rows = flat if everyone else flat[index]
            return dict(zip(names, rows, strict=True)), infos
        stacked = {k: arrays[k] if everyone else arrays[k][index] for k in arrays}
        dicts = [
            {"location": loc, "visible": vis}
            for loc, vis in zip(stacked["location"], stacked["visible"], strict=True)
        ]
        views = {}
        for key in SLOT_KEYS:
            if key in stacked:
                views[key] = rows = list(stacked[key])  # row views, not copies
                for entry, row in zip(dicts, rows, strict=True):
                    entry[key] = row
        if masks is not None:
            for entry, mask in zip(dicts, masks, strict=True):
                entry["action_mask"] = mask
        blocks = {k: (stacked[k], views[k]) for k in views}
        return Observations(names, dicts, blocks), infos

    def _infos(self, index: np.ndarray, names: list[str]) -> dict[str, dict[str, Any]]:
        state: WorldState = self._state  # type: ignore[assignment]
        config = self._config
        displayed = state.displayed[index]
        displayed = np.where(displayed == NOT_SEEN, -1, displayed).tolist()
        t = state.t
        infos = {
            name: {"node": node, "found": found, "found_at": found_at, "t": t, "display": shown}
            for name, node, found, found_at, shown in zip(
                names,
                state.positions[index].tolist(),
                state.found[index].tolist(),
                state.found_at[index].tolist(),
                displayed,
                strict=True,
            )
        }
        if config.info_object_node:
            object_nodes = state.object_nodes[config.object_of_agent[index]]
            object_nodes = np.where(object_nodes == self._num_nodes, -1, object_nodes)
            for name, node in zip(names, object_nodes.tolist(), strict=True):
                infos[name]["object_node"] = node
        return infos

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
            print(rendering.text_view(self._config, self._state))
            return None
        if self.render_mode == "ansi":
            return rendering.text_view(self._config, self._state)
        if self._renderer is None:
            self._renderer = rendering.RgbRenderer(self._config, *self._render_options)
        return self._renderer.draw(self._state)

    def close(self) -> None:
        """Release the rendering figure (the environment can still be reset and used)."""
        if self._renderer is not None:
            self._renderer.close()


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
        raise ValueError(
            f"{error}; configuration keywords are: {', '.join(allowed)} "
            "(and render_mode, render_agents, render_layout)"
        ) from None


raw_env = SocialSearchParallelEnv
"""The ``ParallelEnv`` class itself."""


def parallel_env(**config: Any) -> SocialSearchParallelEnv:
    """The environment as a PettingZoo ``ParallelEnv``.

    Parameters
    ----------
    **config
        ``render_mode``, ``render_agents``, ``render_layout`` and the fields of
        :class:`~envs.config.SocialSearchConfig`; all have defaults (the paper's scenario 1
        with one agent).
    """
    return SocialSearchParallelEnv(**config)


# --------------------------------------------------------------------------------------------
# The AEC form
# --------------------------------------------------------------------------------------------


class _CheckedParallelToAEC(parallel_to_aec_wrapper):
    """PettingZoo's parallel-to-AEC conversion, checking each action when it is given.

    The plain conversion buffers actions until the last agent of a cycle acts, so a bad action
    from agent_0 would surface only on agent_1's turn (and again on every later step); here it
    raises at once, naming the agent that gave it, and nothing is buffered.
    """

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if not (self.terminations[agent] or self.truncations[agent]):
            parse_action(self.env.config, agent, action)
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


__all__ = [
    "RENDER_MODES",
    "SocialSearchParallelEnv",
    "allowed_actions",
    "env",
    "parallel_env",
    "parse_action",
    "raw_env",
]
