"""SuperSuit's observation wrappers work on the env's flat observation option."""

from __future__ import annotations

import numpy as np
import pytest
import supersuit

from envs import social_search_v0

WRAPPERS = {
    "flatten_v0": lambda env: supersuit.flatten_v0(env),
    "dtype_v0": lambda env: supersuit.dtype_v0(env, np.float32),
    "frame_stack_v2": lambda env: supersuit.frame_stack_v2(env, 3),
}


def _flat_env():
    return social_search_v0.parallel_env(
        num_agents=3,
        displays=True,
        observe_others="everyone",
        observe_locations=True,
        flat_observation=True,
    )


@pytest.mark.parametrize("name", sorted(WRAPPERS))
def test_supersuit_wrappers_accept_the_flat_observation(name):
    env = WRAPPERS[name](_flat_env())
    width = _flat_env().observation_space("agent_0").shape[0]
    observations, _ = env.reset(seed=0)
    for _ in range(5):
        actions = {a: env.action_space(a).sample() for a in env.agents}
        observations, *_ = env.step(actions)
        for agent, obs in observations.items():
            assert env.observation_space(agent).contains(obs), (name, agent, obs)
    expected = 3 * width if name == "frame_stack_v2" else width
    assert all(obs.shape == (expected,) for obs in observations.values())


def test_frame_stack_keeps_the_latest_frame_last():
    env = supersuit.frame_stack_v2(_flat_env(), 2)
    plain = _flat_env()
    stacked, _ = env.reset(seed=3)
    reference, _ = plain.reset(seed=3)
    for _ in range(4):
        actions = {a: (int(reference[a][0]), 0) for a in plain.agents}  # stay, show "happy"
        stacked, *_ = env.step(actions)
        reference, *_ = plain.step(actions)
        width = reference["agent_0"].shape[0]
        for agent in reference:
            np.testing.assert_array_equal(stacked[agent][width:], reference[agent])
