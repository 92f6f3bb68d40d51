"""Run seeds: one integer per run, spawned into independent streams in a fixed order.

``SeedSequence(seed).spawn(...)`` children go to the world first, then agent_0, agent_1, ...
Child i of ``SeedSequence(s)`` is ``SeedSequence(s, spawn_key=(i,))``, so each stream can be
rebuilt on its own: an agent's randomness never depends on how many others there are, and the
environment can make its world stream from the same integer seed the runner uses.

:func:`agent_uniforms` gives many agents' first draws at once, the numbers of
``agent_rng(seed, i).random(size)`` for each i: it hashes every agent's seed sequence in one
vectorised pass (numpy's ``SeedSequence`` algorithm, O'Neill's ``seed_seq`` hash, on arrays)
and seeds PCG64 from it as ``PCG64(SeedSequence)`` does, so a run's 1,000 agents cost about
as much to set up as a few of :func:`agent_rng`'s. tests/test_seeding.py checks it against
:func:`agent_rng` and the pool and state numpy itself computes.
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


# numpy's SeedSequence (numpy/random/bit_generator.pyx) and PCG64 seeding (pcg64.c), on arrays
_POOL = 4
_INIT_A, _MULT_A = 0x43B0D7E5, 0x931E8875
_INIT_B, _MULT_B = 0x8B51F9DD, 0x58F38DED
_MIX_L, _MIX_R = 0xCA01F9DD, 0x4973F715
_MASK32, _MASK128 = 0xFFFFFFFF, (1 << 128) - 1
_PCG_MULT = (2549297995355413924 << 64) + 4865540595714422341  # PCG_DEFAULT_MULTIPLIER_128


def _words(value: int) -> list[int]:
    """A non-negative int as 32-bit words, least significant first (``[0]`` for 0)."""
    words = []
    while True:
        words.append(value & _MASK32)
        value >>= 32
        if not value:
            return words


def _hashmix(values: np.ndarray, const: list[int]) -> np.ndarray:
    values = values ^ np.uint32(const[0])
    const[0] = (const[0] * _MULT_A) & _MASK32
    values = values * np.uint32(const[0])
    return values ^ (values >> np.uint32(16))


def _mix(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    result = np.uint32(_MIX_L) * x - np.uint32(_MIX_R) * y
    return result ^ (result >> np.uint32(16))


def _pools(entropy: np.ndarray) -> np.ndarray:
    """(b, 4) uint32: ``SeedSequence.pool`` of each row of assembled entropy (b, L) uint32."""
    const = [_INIT_A]
    rows = entropy.shape[0]
    mixer = [
        _hashmix(entropy[:, i] if i < entropy.shape[1] else np.zeros(rows, np.uint32), const)
        for i in range(_POOL)
    ]
    for src in range(_POOL):
        for dst in range(_POOL):
            if src != dst:
                mixer[dst] = _mix(mixer[dst], _hashmix(mixer[src], const))
    for src in range(_POOL, entropy.shape[1]):
        for dst in range(_POOL):
            mixer[dst] = _mix(mixer[dst], _hashmix(entropy[:, src], const))
    return np.stack(mixer, axis=1)


def _pcg64_states(pools: np.ndarray) -> list[tuple[int, int]]:
    """PCG64's (state, inc) after ``PCG64(SeedSequence)`` from each pool (b, 4).

    ``generate_state(4, uint64)`` of the pool, then ``pcg64_set_seed``: seed and increment
    are the 128-bit words (w0 << 64 | w1) and (w2 << 64 | w3), and PCG's ``srandom`` steps
    the state twice.
    """
    const = _INIT_B
    words = np.empty((pools.shape[0], 8), dtype=np.uint32)
    with np.errstate(over="ignore"):
        for i in range(8):
            value = pools[:, i % _POOL] ^ np.uint32(const)
            const = (const * _MULT_B) & _MASK32
            value = value * np.uint32(const)
            words[:, i] = value ^ (value >> np.uint32(16))
    state64 = words.astype("<u4").view("<u8").astype(np.uint64).tolist()
    out = []
    for w0, w1, w2, w3 in state64:
        inc = ((((w2 << 64) | w3) << 1) | 1) & _MASK128
        state = (inc * 1) & _MASK128  # state 0 stepped once: 0 * mult + inc
        state = (state + ((w0 << 64) | w1)) & _MASK128
        out.append(((state * _PCG_MULT + inc) & _MASK128, inc))
    return out


def agent_uniforms(seed: int, agents: np.ndarray | list[int], size: int) -> np.ndarray:
    """The first ``size`` uniforms of each agent's stream, in one pass.

    Row r equals ``agent_rng(seed, agents[r]).random(size=size)`` bit for bit.

    Parameters
    ----------
    seed : int
        The run seed (≥ 0).
    agents : array_like of int, shape (b,)
        Agent indices i (≥ 0).
    size : int
        Draws per agent (≥ 0).

    Returns
    -------
    np.ndarray, shape (b, size), float64 in [0, 1).
    """
    seed = _check_seed(seed)
    size = require_int("size", size, 0)
    indices = [require_int("agent_index", i, 0) for i in np.asarray(agents).ravel().tolist()]
    run = _words(seed)
    run += [0] * (_POOL - len(run))  # padded to the pool when a spawn key follows
    keys = [WORLD_STREAM + 1 + i for i in indices]
    out = np.empty((len(keys), size))
    short = [r for r, key in enumerate(keys) if key <= _MASK32]  # one-word spawn keys
    if short:
        entropy = np.empty((len(short), len(run) + 1), dtype=np.uint32)
        entropy[:, : len(run)] = run
        entropy[:, len(run)] = [keys[r] for r in short]
        with np.errstate(over="ignore"):
            states = _pcg64_states(_pools(entropy))
        bits = np.random.PCG64(0)
        draw = np.random.Generator(bits)
        for r, (state, inc) in zip(short, states, strict=True):
            bits.state = {
                "bit_generator": "PCG64",
                "state": {"state": state, "inc": inc},
                "has_uint32": 0,
                "uinteger": 0,
            }
            out[r] = draw.random(size=size)
    for r, key in enumerate(keys):  # agent indices beyond 2**32 - 2: the plain way
        if key > _MASK32:
            out[r] = agent_rng(seed, indices[r]).random(size=size)
    return out
