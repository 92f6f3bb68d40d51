"""Flat int64 layouts: one agent's observation as a vector, and the global state.

The blocks each vector is made of (``(key, length, maximum value)``, in order), their bounds
(for ``Box`` spaces) and the functions laying the engine's arrays out along them. The shell
(:mod:`envs.social_search_env`) builds its ``flat_observation`` and ``state_space`` from here;
:mod:`envs.social_search` re-exports every name.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .config import NOT_SEEN, SocialSearchConfig

if TYPE_CHECKING:  # the engine imports this module, so its state type only for annotations
    from .social_search import WorldState


def observation_layout(config: SocialSearchConfig) -> tuple[tuple[str, int, int], ...]:
    """Blocks of one agent's flat observation: ``(key, length, maximum value)``, in order.

    The keys of :func:`observe` other than ``action_mask``, each as many entries as it has
    values: ``location`` (1, N-1), ``visible`` (1, 1), ``others_labels`` (n-1, ``K``),
    ``others_locations`` (n-1, ``N``), ``others_label_nodes`` (n-1, ``N``), the last three
    only when configured. Every block's minimum is 0.
    """
    others, num_nodes = config.num_agents - 1, config.num_nodes
    blocks = [("location", 1, num_nodes - 1), ("visible", 1, 1)]
    if config.displays:
        blocks.append(("others_labels", others, NOT_SEEN))
    if config.observe_locations:
        blocks.append(("others_locations", others, num_nodes))
    if config.displays and config.observe_locations:
        blocks.append(("others_label_nodes", others, num_nodes))
    return tuple(blocks)


def observation_bounds(config: SocialSearchConfig) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds (int64) of one flat observation, per :func:`observation_layout`."""
    return _bounds(observation_layout(config))


def flatten_observations(
    config: SocialSearchConfig, observations: dict[str, np.ndarray]
) -> np.ndarray:
    """Stacked observations (:func:`observe`) as one flat int64 row per agent, shape (n, D).

    Row i is agent i's blocks laid end to end, as in :func:`observation_layout`
    (``action_mask`` is not part of it).
    """
    n = config.num_agents
    columns = [
        np.asarray(observations[key], dtype=np.int64).reshape(n, size)
        for key, size, _ in observation_layout(config)
    ]
    return np.concatenate(columns, axis=1)


def _bounds(layout: tuple[tuple[str, int, int], ...]) -> tuple[np.ndarray, np.ndarray]:
    high = np.concatenate([np.full(size, top, dtype=np.int64) for _, size, top in layout])
    return np.zeros_like(high), high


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
    return _bounds(state_layout(config))


def global_state(config: SocialSearchConfig, state: WorldState) -> np.ndarray:
    """The whole world as one int64 vector, laid out as in :func:`state_layout`."""
    parts = [state.positions, state.found, state.active, state.object_nodes]
    if config.displays:
        parts.extend((state.displayed, state.display_nodes))
    return np.concatenate([np.asarray(p, dtype=np.int64) for p in parts])


__all__ = [
    "flatten_observations",
    "global_state",
    "observation_bounds",
    "observation_layout",
    "state_bounds",
    "state_layout",
]
