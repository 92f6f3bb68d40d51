"""The env's observation dicts as row views of stacked arrays, and the policy reading them back.

``envs.observation_rows.stacked_rows`` must give exactly what ``np.stack`` of the agents'
entries gives, or refuse (None) whenever the dicts are not the env's untouched ones; the
policy's traces must not depend on which of the two paths it took.
"""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from test_social_runner import assert_same_tables

from envs import social_search_v0
from envs.observation_rows import SLOT_KEYS, Observations, stacked_rows
from experiments.experiment import DEFAULT_CONDITION, experiment_from_dict
from experiments.simulation import SocialPolicy, _slot_pairs, drive_engine, drive_pettingzoo


def _resolved(terminate: bool = False, count: int = 6):
    data = {
        "world": {
            "graph": "grid",
            "graph_params": {"rows": 3, "cols": 3},
            "start": "spread",
            "object": "random",
            "observe_others": "radius",
            "radius": 1,
            "observe_locations": True,
            "steps": 8,
            "terminate_on_find": terminate,
        },
        "agents": {"count": count, "horizon": 2, "display": "honest"},
    }
    return experiment_from_dict(data, "obs").resolve(DEFAULT_CONDITION)


def _stepped_env(steps: int = 3):
    """An env a few steps in (labels shown and seen), and its last observations."""
    resolved = _resolved()
    env = social_search_v0.parallel_env(config=resolved.env_config)
    policy = SocialPolicy(resolved, seed=1)
    observations, _ = env.reset(seed=1)
    for _ in range(steps):
        observations, *_ = env.step(policy.act(observations))
    return env, observations


def test_slot_entries_are_row_views_of_one_array_per_key():
    env, observations = _stepped_env()
    names = list(observations)
    assert isinstance(observations, Observations) and isinstance(observations, dict)
    for key in SLOT_KEYS:
        rows = [observations[a][key] for a in names]
        block = rows[0].base
        assert block is not None and block.shape == (len(names), env.config.num_agents - 1)
        assert all(row.base is block for row in rows)
        assert stacked_rows(observations, names, key) is block
        np.testing.assert_array_equal(block, np.stack(rows))
    # every agent's dict keeps the documented keys, in order, and lies in its space
    for name, obs in observations.items():
        assert list(obs) == ["location", "visible", *SLOT_KEYS]
        assert env.observation_space(name).contains(obs)


def test_stacked_rows_of_a_subset_in_any_order_equal_stacking():
    _, observations = _stepped_env()
    names = ["agent_4", "agent_0", "agent_2"]
    for key in SLOT_KEYS:
        got = stacked_rows(observations, names, key)
        np.testing.assert_array_equal(got, np.stack([observations[a][key] for a in names]))


def test_stacked_rows_refuses_what_the_env_did_not_hand_out():
    _, observations = _stepped_env()
    names = list(observations)
    key = "others_labels"
    assert stacked_rows(dict(observations), names, key) is None  # a plain dict of the same
    edited = copy.copy(observations)
    edited["agent_1"] = dict(edited["agent_1"], others_labels=edited["agent_1"][key].copy())
    assert stacked_rows(edited, names, key) is None  # one entry replaced by an equal copy
    edited["agent_1"] = np.zeros(3)  # not a dict at all
    assert stacked_rows(edited, names, key) is None
    assert stacked_rows(observations, [*names[:2], "agent_99"], key) is None  # unknown agent
    assert stacked_rows(observations, names, "location") is None  # not a slot key


def test_stacked_rows_see_in_place_edits_of_the_views():
    _, observations = _stepped_env()
    names = list(observations)
    observations["agent_3"]["others_labels"][:] = 5
    got = stacked_rows(observations, names, "others_labels")
    np.testing.assert_array_equal(got, np.stack([observations[a]["others_labels"] for a in names]))
    assert (got[3] == 5).all()


def test_observations_survive_pickle_and_deepcopy():
    _, observations = _stepped_env()
    names = list(observations)
    for twin in (pickle.loads(pickle.dumps(observations)), copy.deepcopy(observations)):
        assert twin.keys() == observations.keys()
        for key in SLOT_KEYS:
            expected = np.stack([observations[a][key] for a in names])
            got = stacked_rows(twin, names, key)
            assert got is not None  # the copies keep views and arrays together
            np.testing.assert_array_equal(got, expected)


class _PlainObservations:
    """A wrapper a user might put around the env: every observation copied into plain dicts."""

    def __init__(self, env):
        self.env = env

    def __getattr__(self, name):
        return getattr(self.env, name)

    @staticmethod
    def _plain(observations):
        return {a: {k: np.array(v) for k, v in obs.items()} for a, obs in observations.items()}

    def reset(self, **kwargs):
        observations, infos = self.env.reset(**kwargs)
        return self._plain(observations), infos

    def step(self, actions):
        observations, *rest = self.env.step(actions)
        return (self._plain(observations), *rest)


@pytest.mark.parametrize("terminate", [False, True])
def test_the_policys_fast_read_and_its_fallback_give_the_engines_traces(terminate):
    resolved = _resolved(terminate)
    engine = drive_engine(SocialPolicy(resolved, seed=3)).trace_table()
    fast = drive_pettingzoo(SocialPolicy(resolved, seed=3)).trace_table()
    env = social_search_v0.parallel_env(config=resolved.env_config)
    plain = drive_pettingzoo(SocialPolicy(resolved, seed=3), _PlainObservations(env))
    assert_same_tables(engine, fast)
    assert_same_tables(engine, plain.trace_table())


def test_actions_are_the_policys_moves_and_displays():
    resolved = _resolved()
    env = social_search_v0.parallel_env(config=resolved.env_config)
    policy = SocialPolicy(resolved, seed=2)
    observations, _ = env.reset(seed=2)
    actions = policy.act(observations)
    assert list(actions) == env.agents
    frame = policy.traces()
    for name, action in actions.items():
        assert action.dtype == np.int64 and action.shape == (2,)
        assert env.action_space(name).contains(action)
        row = frame[frame["agent"] == name].iloc[-1]
        # the action is "go to k" (k the move target), shown with the recorded display
        assert (int(action[0]), int(action[1])) == (row["action"], row["display"])


def test_slot_pairs_with_every_slot_labelled():
    rng = np.random.default_rng(5)
    n, not_seen = 41, 8
    labels = rng.integers(8, size=(3, n - 1))  # no slot empty
    where = rng.integers(20, size=(3, n - 1))
    rows = np.array([0, 1, 2])
    agent = np.array([0, 20, 40])
    observer, sender, label, node = _slot_pairs(labels, where, rows, agent, not_seen, True)
    k, slot = np.nonzero(labels != not_seen)
    np.testing.assert_array_equal(observer, rows[k])
    np.testing.assert_array_equal(sender, slot + (slot >= agent[k]))
    np.testing.assert_array_equal(label, labels[k, slot])
    np.testing.assert_array_equal(node, where[k, slot])
    empty = _slot_pairs(np.full((2, 0), not_seen), where[:1, :1], rows[:2], agent[:2], 8, True)
    assert all(a.size == 0 for a in empty)
