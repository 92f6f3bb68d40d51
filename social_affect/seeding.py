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
