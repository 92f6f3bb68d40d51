"""The fused kernels of the population step and the env's who-sees-whom against their numpy
references: the same bits (the row sums stay numpy's), integer columns exactly."""

from __future__ import annotations

import numpy as np
import pytest

from envs.seen import seen_pairs, seen_pairs_numpy
from envs.social_search import SocialSearchConfig, initial_state, step_world
from social_affect import emotion
from social_affect.planning import Scratch
from social_affect.population import own_kernels
from social_affect.population.inference import (
    entropy_fast,
    entropy_rows,
    normalise,
    normalise_entropy,
    own_evidence,
    own_evidence_fast,
    own_posterior_fast,
    own_readout,
    readout_from,
    surprise_from,
)
from social_affect.temporal import visibility_surprise


class _Group:
    """The fields of a Group the own inference reads."""

    def __init__(self, num_nodes: int, absent: bool, p: float) -> None:
        self.detection = p
        self.absent_state = absent
        self.num_states = num_nodes + int(absent)
        self.log_c = np.log(np.array([0.7, 0.3]))

        class _Tables:
            num_states = num_nodes

        self.tables = _Tables()


def _priors(rng, g, size, zeros=True):
    q = rng.dirichlet(np.full(size, 0.5), size=g)
    if zeros and g:
        q[rng.random((g, size)) < 0.3] = 0.0  # ruled-out states
        q[:, 0] += 1e-3  # no row all zero
        q[0, :] = 1.0 / size  # a row of one repeated value
        q /= q.sum(axis=1, keepdims=True)
    return q


@pytest.mark.parametrize("absent", [False, True])
@pytest.mark.parametrize("g", [0, 1, 7, 60])
def test_own_inference_kernels_equal_numpy(absent, g):
    rng = np.random.default_rng(g + 10 * absent)
    n = 12
    group = _Group(n, absent, 0.83)
    q = _priors(rng, g, group.num_states)
    at = rng.integers(n, size=g)
    vis = rng.random(g) < 0.4
    vis &= q[np.arange(g), at] > 0  # a sighting needs the object possible there
    agents = np.arange(g)
    reference = own_evidence(group, q, at, vis)
    fast, p_visible = own_evidence_fast(group, q, at, vis)
    np.testing.assert_array_equal(fast, reference)
    normalise(reference, agents, at, vis)
    entropy = normalise_entropy(fast, agents, at, vis)
    np.testing.assert_array_equal(fast, reference)
    scratch = Scratch()
    np.testing.assert_array_equal(entropy, entropy_rows(reference, scratch))
    np.testing.assert_allclose(entropy, emotion.entropy(reference), rtol=1e-12, atol=1e-14)
    np.testing.assert_array_equal(entropy_fast(fast), entropy)
    slow = own_readout(group, q, reference, at, vis, scratch)
    quick = readout_from(group, p_visible, vis, entropy)
    for name in ("utility", "expected_utility", "valence", "entropy", "arousal"):
        np.testing.assert_array_equal(getattr(quick, name), getattr(slow, name))
    np.testing.assert_array_equal(
        surprise_from(p_visible, vis), visibility_surprise(q, at, vis, group.detection, absent)
    )


@pytest.mark.parametrize("absent", [False, True])
@pytest.mark.parametrize("n", [1, 7, 8, 12, 100, 128, 129, 200, 257, 1031])
def test_fused_own_posterior_equals_numpy_bit_for_bit(absent, n):
    """One pass per row (own evidence, numpy's pairwise row sums, division, entropy terms
    with remembered values) gives the numpy path's bits, on rows of few and of many distinct
    values (more than the kernel remembers), zero entries and a row of one value."""
    rng = np.random.default_rng(n + 1000 * absent)
    group = _Group(n, absent, 0.83)
    size = group.num_states
    g = 40
    q = _priors(rng, g, size)
    q[1] = np.round(q[1] * 8, 1) + 0.05  # few distinct values, in runs and apart
    q[2] = rng.random(size) + 0.5  # every value distinct
    q[3, ::2] = q[3, 0]  # values that come back after others
    q *= np.exp(rng.uniform(-20, 20, size=(g, 1)))  # unnormalised priors of any scale
    at = rng.integers(n, size=g)
    vis = rng.random(g) < 0.4
    vis &= q[np.arange(g), at] > 0
    agents = np.arange(g) + 5
    reference = own_evidence(group, q, at, vis)
    normalise(reference, agents, at, vis)
    posterior, p_visible, entropy = own_posterior_fast(group, q, at, vis, (agents, at, vis))
    np.testing.assert_array_equal(posterior.view(np.int64), reference.view(np.int64))
    expected = entropy_rows(reference, Scratch())
    np.testing.assert_array_equal(entropy.view(np.int64), expected.view(np.int64))
    _, p_expected = own_evidence_fast(group, q, at, vis)
    np.testing.assert_array_equal(p_visible.view(np.int64), p_expected.view(np.int64))
    np.testing.assert_allclose(entropy, emotion.entropy(reference), rtol=1e-12, atol=1e-14)


def test_fused_own_posterior_signed_zeros_no_rows_and_plain_python():
    group = _Group(9, True, 0.9)
    q = np.full((3, 10), 0.1)
    q[0, 3:] = -0.0  # negative zeros keep their sign through the division
    q[1, :] = 0.0
    q[1, 2] = 1.0
    at, vis = np.array([0, 2, 5]), np.array([False, True, False])
    agents = np.arange(3)
    reference = own_evidence(group, q, at, vis)
    normalise(reference, agents, at, vis)
    posterior, _, entropy = own_posterior_fast(group, q, at, vis, (agents, at, vis))
    np.testing.assert_array_equal(np.signbit(posterior), np.signbit(reference))
    np.testing.assert_array_equal(posterior, reference)
    np.testing.assert_array_equal(entropy, entropy_rows(reference, Scratch()))
    out = [np.empty_like(q), np.empty(3), np.empty(3), np.empty(3)]
    args = (q, at, vis, 0.9, 9, True)
    assert own_kernels.own_posterior_rows.py_func(*args, *out) == -1
    np.testing.assert_array_equal(out[0], posterior)
    np.testing.assert_array_equal(out[3], entropy)
    empty = own_posterior_fast(group, q[:0], at[:0], vis[:0], (agents[:0], at, vis))
    assert [a.shape for a in empty] == [(0, 10), (0,), (0,)]


def test_fused_own_posterior_names_the_impossible_agent():
    group = _Group(4, False, 1.0)
    q = np.array([[0.25, 0.25, 0.25, 0.25], [0.0, 1.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    at, vis = np.array([0, 0, 0]), np.array([False, True, True])  # agents 1 and 2: q = 0
    nodes, visible = np.arange(13) * 0, np.ones(13, bool)
    with pytest.raises(ValueError, match="agent 11: observation at node 0"):
        own_posterior_fast(group, q, at, vis, (np.array([10, 11, 12]), nodes, visible))


def test_normalise_entropy_names_the_impossible_agent():
    group = _Group(4, False, 1.0)  # exact detection: a sighting rules out the other nodes
    q = np.array([[0.25, 0.25, 0.25, 0.25], [0.0, 1.0, 0.0, 0.0]])
    at, vis = np.array([0, 0]), np.array([False, True])  # agent 1 sees it where q = 0
    posterior, _ = own_evidence_fast(group, q, at, vis)
    with pytest.raises(ValueError, match="agent 11: observation at node 0"):
        normalise_entropy(posterior, np.array([10, 11]), np.arange(12) * 0, np.ones(12, bool))


def test_kernels_plain_python_equals_compiled():
    rng = np.random.default_rng(3)
    q = _priors(rng, 5, 9)
    evidence = q.sum(axis=1) * 1.5
    out_c, out_p = np.empty_like(q), np.empty_like(q)
    q_c, q_p = q.copy(), q.copy()
    own_kernels.divide_entropy_terms(q_c, evidence, out_c)
    own_kernels.divide_entropy_terms.py_func(q_p, evidence, out_p)
    np.testing.assert_array_equal(out_c, out_p)
    np.testing.assert_array_equal(q_c, q_p)
    np.testing.assert_array_equal(q_c, q / evidence[:, None])


def test_polar_labels_equal_emotion():
    rng = np.random.default_rng(0)
    v = np.concatenate([rng.normal(size=500), [0.0, -0.0, 1e-13, -1.0, 1.0, -1.0, 0.0]])
    a = np.concatenate([rng.normal(size=500), [0.0, 0.0, 0.0, -0.0, -0.0, 0.0, -1.0]])
    # points on the sector edges
    edges = np.radians(emotion.SECTOR_UPPER_EDGES_DEG)
    v, a = np.concatenate([v, np.cos(edges)]), np.concatenate([a, np.sin(edges)])
    # mean of two neighbouring label vectors: exactly on the edge between them
    from social_affect.social import LABEL_UNIT_VECTORS

    mid = (LABEL_UNIT_VECTORS + np.roll(LABEL_UNIT_VECTORS, -1, axis=0)) / 2.0
    v, a = np.concatenate([v, 0.3 * mid[:, 0]]), np.concatenate([a, 0.3 * mid[:, 1]])
    radius, angle, label = own_kernels.polar_labels(v, a)
    ref_radius, ref_angle = emotion.polar(v, a)
    np.testing.assert_array_equal(radius, ref_radius)
    np.testing.assert_array_equal(angle, ref_angle)
    np.testing.assert_array_equal(label, emotion.label_index(ref_angle))
    assert not np.signbit(angle).any()  # +0, never -0
    empty = own_kernels.polar_labels(np.empty(0), np.empty(0))
    assert all(x.shape == (0,) for x in empty)


def _config(mode, agents=40, rows=4, radius=1):
    return SocialSearchConfig(
        graph="grid",
        graph_params={"rows": rows, "cols": 5},
        num_agents=agents,
        start_nodes="spread",
        object_nodes=None,
        observe_others=mode,
        radius=radius,
        displays=True,
        observe_locations=True,
    )


@pytest.mark.parametrize(
    ("mode", "agents", "radius"),
    [("radius", 40, 1), ("radius", 7, 2), ("colocated", 40, 1), ("radius", 1, 1)],
)
def test_seen_pairs_kernel_equals_numpy(mode, agents, radius):
    config = _config(mode, agents, radius=radius)
    rng = np.random.default_rng(agents)
    state = initial_state(config, rng)
    for t in range(4):
        fast, slow = seen_pairs(config, state), seen_pairs_numpy(config, state)
        assert len(fast) == len(slow) and (t > 0 or len(slow) > 0 or agents == 1)
        for name in ("observer", "sender", "label", "label_node", "sender_node"):
            np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name))
            assert getattr(fast, name).dtype == np.int64
        moves = rng.integers(config.num_nodes, size=agents)
        state, _ = step_world(config, state, moves, rng.integers(8, size=agents))
    # some agents absent (finished): neither observers nor senders
    absent = state.present.copy()
    absent[::3] = False
    import dataclasses

    state = dataclasses.replace(state, present=absent)
    fast, slow = seen_pairs(config, state), seen_pairs_numpy(config, state)
    for name in ("observer", "sender", "label", "label_node", "sender_node"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name))


@pytest.mark.parametrize("locations", [True, False])
def test_slot_pairs_equal_nonzero(locations):
    from experiments.simulation import _slot_pairs

    rng = np.random.default_rng(int(locations))
    n, k_rows, not_seen = 9, 5, 8
    labels = np.where(rng.random((k_rows, n - 1)) < 0.4, rng.integers(8, size=(k_rows, n - 1)), 8)
    where = rng.integers(12, size=(k_rows, n - 1))
    rows = np.array([0, 2, 3, 6, 8])  # controlled rows; agent numbers below
    agent = rows + 1
    got = _slot_pairs(
        labels, where if locations else where[:1, :1], rows, agent, not_seen, locations
    )
    k, slot = np.nonzero(labels != not_seen)
    expected = (
        rows[k],
        slot + (slot >= agent[k]),
        labels[k, slot],
        where[k, slot] if locations else np.full(k.size, -1),
    )
    for a, b in zip(got, expected, strict=True):
        np.testing.assert_array_equal(a, b)
        assert a.dtype == np.int64
