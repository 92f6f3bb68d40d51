"""Tests for social_affect.seeding: one integer seed, spawned streams in a fixed order."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal

from social_affect.seeding import agent_rng, display_rng, world_rng


def _spawned(seed: int, k: int) -> list[np.random.Generator]:
    """The reference of docs/design.md, "Seeds": SeedSequence(seed).spawn(k), one Generator each."""
    return [np.random.default_rng(child) for child in np.random.SeedSequence(seed).spawn(k)]


def _same_stream(a: np.random.Generator, b: np.random.Generator) -> bool:
    return a.bit_generator.state == b.bit_generator.state and np.array_equal(
        a.integers(0, 2**63, size=8), b.integers(0, 2**63, size=8)
    )


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**64), st.integers(1, 6))
def test_world_stream_is_child_zero_whatever_the_number_of_children(seed, k):
    assert _same_stream(world_rng(seed), _spawned(seed, k)[0])


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**64), st.integers(0, 4), st.integers(0, 3))
def test_agent_stream_is_child_one_plus_i_whatever_the_number_of_agents(seed, i, extra):
    children = _spawned(seed, 1 + i + 1 + extra)  # world + agents 0..i (+ extra agents)
    assert _same_stream(agent_rng(seed, i), children[1 + i])


def test_streams_are_reproducible():
    assert_array_equal(world_rng(42).random(5), world_rng(42).random(5))
    assert_array_equal(agent_rng(42, 3).random(5), agent_rng(42, 3).random(5))


def test_streams_are_distinct():
    draws = [world_rng(7).random(4)] + [agent_rng(7, i).random(4) for i in range(4)]
    draws.append(world_rng(8).random(4))
    draws.append(agent_rng(8, 0).random(4))
    assert len({d.tobytes() for d in draws}) == len(draws)


def test_streams_are_not_the_plain_seeded_generator():
    # default_rng(seed) is the parent, not a spawned child: none of the streams may reuse it
    parent = np.random.default_rng(5).random(4)
    assert not np.array_equal(world_rng(5).random(4), parent)
    assert not np.array_equal(agent_rng(5, 0).random(4), parent)


def test_numpy_integer_seeds_are_accepted():
    assert_array_equal(world_rng(np.int64(9)).random(3), world_rng(9).random(3))
    assert_array_equal(agent_rng(np.uint32(9), 1).random(3), agent_rng(9, 1).random(3))


def test_streams_ignore_the_global_numpy_state():
    np.random.seed(1)  # noqa: NPY002 (the legacy global state must not matter)
    first = agent_rng(3, 0).random(3)
    np.random.seed(2)  # noqa: NPY002 (the legacy global state must not matter)
    assert_array_equal(agent_rng(3, 0).random(3), first)


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True, None])
def test_bad_seeds_are_rejected(seed):
    with pytest.raises(ValueError, match=r"seed must be an integer >= 0"):
        world_rng(seed)
    with pytest.raises(ValueError, match=r"seed must be an integer >= 0"):
        agent_rng(seed, 0)


def test_negative_agent_index_is_rejected():
    with pytest.raises(ValueError, match=r"agent_index must be an integer >= 0, got -1"):
        agent_rng(0, -1)


def test_display_stream_is_the_first_child_of_the_agents_own_sequence():
    for seed, i in ((0, 0), (7, 3), (2**40, 11)):
        agent_sequence = np.random.SeedSequence(seed).spawn(1 + i + 1)[1 + i]
        expected = np.random.default_rng(agent_sequence.spawn(1)[0])
        assert _same_stream(display_rng(seed, i), expected)


def test_display_streams_are_distinct_from_world_and_agent_streams():
    draws = [world_rng(7).random(4)]
    for i in range(5):
        draws += [agent_rng(7, i).random(4), display_rng(7, i).random(4)]
    draws.append(display_rng(8, 0).random(4))
    assert len({d.tobytes() for d in draws}) == len(draws)
    assert_array_equal(display_rng(7, 2).random(6), display_rng(7, 2).random(6))
    with pytest.raises(ValueError, match=r"agent_index must be an integer >= 0"):
        display_rng(0, -1)
    with pytest.raises(ValueError, match=r"seed must be an integer >= 0"):
        display_rng(-1, 0)
