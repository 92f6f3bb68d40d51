"""The tracked reader's kernels (social_affect.population.tracked_kernels) against the numpy
reference they replace: the whole read (posterior and empathic accuracy, to 1e-12), the
predicted labels class by class (equal), and the visit table's merge (equal)."""

from __future__ import annotations

import numpy as np
import pytest

from social_affect import emotion
from social_affect.planning import Scratch
from social_affect.population import (
    Seen,
    build_population,
    initial_beliefs,
    population_step,
    tracked_kernels,
    visit_merge,
)
from social_affect.population import tracked as batched
from social_affect.population.groups import Visits
from social_affect.population.seen import Pairs
from social_affect.spec import AgentSpec, Prior
from social_affect.worlds import ring_world


def _agents(rng, count, n, detection, absent_state, concentrated=False):
    agents = []
    for i in range(count):
        D = rng.dirichlet(np.full(n + absent_state, float(rng.choice([0.3, 5.0]))))
        if concentrated and i % 2:  # sure of one node: U is summed from its terms
            D = np.full(n + absent_state, 1e-9)
            D[i % n] = 1.0
            D /= D.sum()
        elif detection == 1.0:
            D = 0.5 * D + 0.5 / D.size
        agents.append(
            AgentSpec(
                prior=Prior.given(D, absent_state), detection=detection, tom=True,
                tom_model="tracked", tom_noise=float(rng.choice([0.05, 0.3])),
            )
        )  # fmt: skip
    return agents


def _compare_reads(pop, beliefs, seen, t, worst):
    """Both reads of group 0's tracked labels on the same inputs; the largest gap."""
    group, q = pop.groups[0], beliefs.q[0]
    order = np.random.default_rng(t).permutation(seen.size) if t % 3 == 2 else None
    if order is not None:  # labels out of key order: the searches restart, rows interleave
        seen = Seen(seen.observer[order], seen.sender[order], seen.label[order], seen.node[order])
    pairs = Pairs(seen, seen.observer, None)
    out = []
    for read in (batched.read_tracked_numpy, batched.read_tracked):
        posterior = q * np.exp(np.random.default_rng(t).normal(size=q.shape))
        prob = np.full(seen.size, np.nan)
        read(group, q, posterior, pairs, beliefs.visits, t, prob, Scratch())
        out.append((posterior / posterior.sum(axis=1, keepdims=True), prob))
    (post_ref, prob_ref), (post, prob) = out
    assert np.isfinite(post).all() and np.isfinite(prob).all()
    return max(worst, float(np.abs(post - post_ref).max()), float(np.abs(prob - prob_ref).max()))


@pytest.mark.parametrize(
    ("detection", "absent_state", "concentrated"),
    [(0.9, True, False), (0.7, False, False), (1.0, True, False), (1.0, False, False),
     (0.95, True, True)],
)  # fmt: skip
def test_kernel_read_equals_the_numpy_reference(detection, absent_state, concentrated):
    # 5 nodes, 7 agents: senders share nodes and revisit them (long records, gaps g > 0,
    # senders never seen before, one-label keys and crowded ones)
    rng = np.random.default_rng(int(detection * 100) + 2 * absent_state + concentrated)
    n, count = 5, 7
    pop = build_population(ring_world(n), _agents(rng, count, n, detection, absent_state,
                                                  concentrated))  # fmt: skip
    beliefs, worst = initial_beliefs(pop), 0.0
    for t in range(10):
        pairs = [(o, s) for o in range(count) for s in range(count) if o != s]
        keep = rng.random(len(pairs)) < (0.9 if t % 4 else 0.15)
        observer, sender = np.array(pairs, dtype=np.int64)[keep].reshape(-1, 2).T
        where = rng.integers(0, n, size=count)
        seen = Seen(observer, sender, rng.integers(0, 8, observer.size), where[sender])
        if seen.size:
            worst = _compare_reads(pop, beliefs, seen, t, worst)
        own = rng.integers(0, n, size=count)
        step = population_step(pop, beliefs, own, own == 2, seen, rng.random(count))
        beliefs = step.beliefs
    assert beliefs.visits.key.size > 2 * count  # records grew
    assert worst < 1e-12


def test_one_label_and_a_record_longer_than_any_other():
    rng = np.random.default_rng(11)
    pop = build_population(ring_world(6), _agents(rng, 2, 6, 0.9, True))
    beliefs = initial_beliefs(pop)
    for t in range(8):  # agent 0 sees agent 1 at every node in turn, then once more
        seen = Seen(np.array([0]), np.array([1]), np.array([t % 8]), np.array([t % 6]))
        if t:
            assert _compare_reads(pop, beliefs, seen, t, 0.0) < 1e-12
        step = population_step(pop, beliefs, np.zeros(2, int), np.zeros(2, bool), seen,
                               np.full(2, 0.5))  # fmt: skip
        beliefs = step.beliefs
    assert beliefs.visits.record(0, 1, 6) == {0: 2, 1: 2, 2: 1, 3: 1, 4: 1, 5: 1}


def _class_parts(rng, size):
    parts = rng.random((4, size)) * rng.choice([1e-8, 1.0, 1e3], size=(4, size))
    parts[2] = -parts[1] * rng.random(size) * 5  # sum R b ln b <= 0 for a mass below 1
    parts[3, rng.random(size) < 0.3] = 0.0  # no "absent"
    parts[0, rng.random(size) < 0.1] = 0.0  # b_k = 0
    parts[1, rng.random(size) < 0.1] = 0.0  # nothing off k
    empty = parts[0] + parts[1] + parts[3] == 0
    parts[1, empty] = 1.0
    return np.ascontiguousarray(parts)


@pytest.mark.parametrize("detection", [0.95, 0.6, 1.0])
def test_kernel_labels_equal_the_readout_class_by_class(detection):
    rng = np.random.default_rng(int(detection * 100))
    group = build_population(ring_world(9), [AgentSpec(detection=detection)]).groups[0]
    log_c, edges = np.asarray(group.log_c, float), emotion.SECTOR_UPPER_EDGES_DEG
    for size in (0, 1, 20_000):
        parts = _class_parts(rng, size)
        expected = np.stack(batched._class_labels(group, tuple(parts)))
        shown = np.empty((size, 2), np.int8)
        tracked_kernels.class_labels(parts, detection, log_c, group.num_states, edges, shown)
        np.testing.assert_array_equal(shown.T, expected)
    assert tracked_kernels._ORIGIN_RADIUS == emotion.ORIGIN_RADIUS
    # a belief of no mass has no angle: marked, as emotion.label_index refuses it
    shown = np.zeros((1, 2), np.int8)
    tracked_kernels.class_labels(np.zeros((4, 1)), detection, log_c, group.num_states, edges,
                                 shown)  # fmt: skip
    assert (shown == -1).all()


def test_kernel_merge_equals_the_numpy_merge_in_and_out_of_order():
    rng = np.random.default_rng(4)
    n, agents = 7, 9
    fast = slow = Visits.empty()
    for t in range(10):
        pairs = rng.choice(agents * agents, size=int(rng.integers(0, 30)), replace=False)
        observers, senders = np.divmod(pairs, agents)  # in random order
        nodes = rng.integers(0, n, pairs.size)
        fast = visit_merge.record_visits(fast, observers, senders, nodes, n, t)
        slow = visit_merge.record_visits_numpy(slow, observers, senders, nodes, n, t)
        np.testing.assert_array_equal(fast.table, slow.table)
    assert fast.key.size > 50


def test_kernel_labels_equal_the_readout_on_both_sides_of_a_sector_edge():
    # move "absent"'s mass until the reference's label changes, bisect to the last ulp:
    # there the kernel's test of sides leaves the decision to atan2, as emotion.polar
    group = build_population(ring_world(9), [AgentSpec(detection=0.9)]).groups[0]
    log_c, edges = np.asarray(group.log_c, float), emotion.SECTOR_UPPER_EDGES_DEG

    def labels(absent):
        fixed = np.array([[0.2], [0.5], [-0.9]]) * np.ones(absent.size)  # b_k, R, sum_R b ln b
        parts = np.ascontiguousarray(np.vstack([fixed, absent]))
        shown = np.empty((absent.size, 2), np.int8)
        tracked_kernels.class_labels(parts, 0.9, log_c, group.num_states, edges, shown)
        return shown.T, np.stack(batched._class_labels(group, tuple(parts)))

    grid = np.linspace(0.0, 50.0, 2001)
    _, reference = labels(grid)
    changes = np.flatnonzero(np.diff(reference[1]))
    assert changes.size >= 1  # the unseen outcome's label turns as "absent" grows
    for at in changes[:3]:
        lo, hi = grid[at], grid[at + 1]
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            lo, hi = (
                (mid, hi) if labels(np.array([mid]))[1][1, 0] == reference[1, at] else (lo, mid)
            )
        near = np.array([np.nextafter(lo, -1.0), lo, hi, np.nextafter(hi, 99.0)])
        shown, expected = labels(near)
        np.testing.assert_array_equal(shown, expected)
        assert expected[1, 1] != expected[1, 2]  # the edge is between them


def test_no_labels_change_nothing():
    rng = np.random.default_rng(2)
    pop = build_population(ring_world(4), _agents(rng, 2, 4, 0.9, True))
    beliefs = initial_beliefs(pop)
    none = np.zeros(0, np.int64)
    posterior = beliefs.q[0].copy()
    batched.read_tracked(pop.groups[0], beliefs.q[0], posterior,
                         Pairs(Seen(none, none, none, none), none, None), beliefs.visits, 3,
                         np.zeros(0), Scratch())  # fmt: skip
    np.testing.assert_array_equal(posterior, beliefs.q[0])
