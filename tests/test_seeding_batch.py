"""agent_uniforms: many agents' streams in one pass, equal to agent_rng's bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal

from social_affect import seeding
from social_affect.seeding import agent_rng, agent_uniforms


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 2**130),
    st.lists(st.integers(0, 2**40), min_size=1, max_size=6),
    st.integers(0, 40),
)
def test_agent_uniforms_equal_each_agents_own_stream(seed, agents, size):
    expected = np.stack([agent_rng(seed, i).random(size=size) for i in agents])
    assert_array_equal(agent_uniforms(seed, agents, size), expected, strict=True)


@pytest.mark.parametrize("seed", [0, 1, 2**32 - 1, 2**32, 2**64 - 1, 2**64])
def test_a_runs_agents_and_the_spawn_key_word_boundary(seed):
    """A run's agents, and indices whose spawn key 1 + i needs one or two 32-bit words."""
    agents = np.r_[np.arange(300), [2**32 - 3, 2**32 - 2, 2**32 - 1, 2**33]]
    expected = np.stack([agent_rng(seed, int(i)).random(size=7) for i in agents])
    assert_array_equal(agent_uniforms(seed, agents, 7), expected, strict=True)


def test_pools_and_pcg64_states_are_numpys():
    """The two stages against numpy's own SeedSequence pool and PCG64 state."""
    seed, agents = 2**40 + 17, np.arange(50)
    run = [*seeding._words(seed), 0, 0]
    entropy = np.array([[*run, 1 + i] for i in agents], dtype=np.uint32)
    pools = seeding._pools(entropy)
    states = seeding._pcg64_states(pools)
    for i, pool, (state, inc) in zip(agents, pools, states, strict=True):
        sequence = np.random.SeedSequence(seed, spawn_key=(1 + int(i),))
        assert_array_equal(pool, sequence.pool)
        reference = np.random.PCG64(sequence).state["state"]
        assert (state, inc) == (reference["state"], reference["inc"])


def test_different_agents_and_seeds_draw_differently():
    draws = agent_uniforms(5, [0, 1, 2], 16)
    assert len({row.tobytes() for row in draws}) == 3
    assert not np.array_equal(agent_uniforms(6, [0], 16), draws[:1])


def test_bad_arguments_are_refused_before_any_draw():
    with pytest.raises(ValueError, match="seed"):
        agent_uniforms(-1, [0], 3)
    with pytest.raises(ValueError, match="agent_index"):
        agent_uniforms(0, [0, -2], 3)
    with pytest.raises(ValueError, match="size"):
        agent_uniforms(0, [0], -1)
    assert agent_uniforms(0, [], 4).shape == (0, 4)
