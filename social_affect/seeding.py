"""Run seeds: one integer per run, spawned into independent streams in a fixed order.

``SeedSequence(seed).spawn(...)`` children go to the world first, then agent_0, agent_1, ...
Child i of ``SeedSequence(s)`` is ``SeedSequence(s, spawn_key=(i,))``, so each stream can be
rebuilt on its own: an agent's randomness never depends on how many others there are, and the
environment can make its world stream from the same integer seed the runner uses.
"""

from __future__ import annotations

import numpy as np

from .validation import require_int

WORLD_STREAM = 0


def _check_seed(seed: int) -> int:
    return require_int("seed", seed, 0)


def world_rng(seed: int) -> np.random.Generator:
    """The world's generator for run seed ``seed`` (child 0)."""
    return np.random.Generator(
        np.random.PCG64(np.random.SeedSequence(_check_seed(seed), spawn_key=(WORLD_STREAM,)))
    )


def agent_rng(seed: int, agent_index: int) -> np.random.Generator:
    """agent_i's generator for run seed ``seed`` (child ``1 + i``)."""
    agent_index = require_int("agent_index", agent_index, 0)
    return np.random.Generator(
        np.random.PCG64(
            np.random.SeedSequence(_check_seed(seed), spawn_key=(WORLD_STREAM + 1 + agent_index,))
        )
    )


def display_rng(seed: int, agent_index: int) -> np.random.Generator:
    """agent_i's stream for ``random`` label displays for run seed ``seed``.

    The first child of agent_i's own seed sequence (spawn key ``(1 + i, 0)``): distinct from
    :func:`world_rng` and :func:`agent_rng`, so drawing displays never shifts an agent's
    action draws, and it too depends on neither the number of agents nor the display policy
    of the others.
    """
    agent_index = require_int("agent_index", agent_index, 0)
    return np.random.Generator(
        np.random.PCG64(
            np.random.SeedSequence(_check_seed(seed), spawn_key=(WORLD_STREAM + 1 + agent_index, 0))
        )
    )
