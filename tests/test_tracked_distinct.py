"""The tracked reader's record search and distinct-record table
(social_affect.population.tracked_kernels.gather_records and distinct_records) against a
plain dict of whole records, on crowds large enough that the table doubles several times."""

from __future__ import annotations

import numpy as np
import pytest

from social_affect.population import tracked_kernels


def _crowd(rng, pairs, n, templates):
    """A visit table of ``pairs`` (observer, sender) pairs, each pair's record one of
    ``templates`` random records (so many repeat), with random last sightings."""
    shapes = []
    for _ in range(templates):
        nodes = np.sort(rng.choice(n, size=int(rng.integers(0, 5)), replace=False))
        shapes.append((nodes, rng.integers(1, 4, size=nodes.size)))
    base = np.sort(rng.choice(50 * pairs, size=pairs, replace=False)).astype(np.int64) * n
    keys, counts = [], []
    for b in base:
        nodes, count = shapes[int(rng.integers(templates))]
        keys.append(b + nodes)
        counts.append(count)
    key = np.concatenate(keys).astype(np.int64)
    count = np.concatenate(counts).astype(np.int64)
    last = rng.integers(0, 6, size=key.size).astype(np.int64)
    return base, key, count, last


def _expected(base, key, count, last, n, t, head):
    """Each label's (lo, length, g) and its distinct record's id, ids in order of first
    appearance, by whole records in a dict."""
    lo = np.searchsorted(key, base)
    length = np.searchsorted(key, base + n) - lo
    ids, first, inverse, unseen = {}, [], [], []
    for i, (a, size) in enumerate(zip(lo, length, strict=True)):
        top = int(last[a : a + size].max(initial=0))
        g = max(t - top - 1, 0)
        unseen.append(g)
        record = (
            int(head[0, i]), int(head[1, i]), g,
            tuple(key[a : a + size] - base[i]), tuple(count[a : a + size]),
        )  # fmt: skip
        if record not in ids:
            ids[record] = len(ids)
            first.append(i)
        inverse.append(ids[record])
    return lo, length, np.array(unseen), np.array(first), np.array(inverse)


@pytest.mark.parametrize(
    ("pairs", "templates", "shuffle"),
    [(9000, 40, False), (6000, 5000, False), (3000, 2500, True), (1, 1, False)],
)
def test_distinct_records_equal_a_dict_of_whole_records(pairs, templates, shuffle):
    rng = np.random.default_rng(pairs + templates)
    n, t = 7, 9
    base, key, count, last = _crowd(rng, pairs, n, templates)
    labels = np.repeat(np.arange(pairs), rng.integers(1, 3, size=pairs))  # some pairs twice
    if shuffle:  # out of key order: the search restarts
        labels = rng.permutation(labels)
    base = base[labels]
    m = base.size
    head = np.stack([rng.integers(0, 2, m), rng.integers(0, 3, m), np.zeros(m, np.int64)])
    lo, length, unseen = (np.empty(m, np.int64) for _ in range(3))
    tracked_kernels.gather_records(key, last, base, n, t, True, lo, length, unseen)
    head[2] = unseen
    first, inverse = np.empty(m, np.int64), np.empty(m, np.int64)
    distinct = tracked_kernels.distinct_records(key, count, base, lo, length, head, first,
                                                inverse)  # fmt: skip
    expected = _expected(base, key, count, last, n, t, head)
    assert np.array_equal(lo, expected[0]) and np.array_equal(length, expected[1])
    assert np.array_equal(unseen, expected[2])
    assert distinct == expected[3].size
    assert np.array_equal(first[:distinct], expected[3])
    assert np.array_equal(inverse, expected[4])
    if templates > 4096:
        assert distinct > 2048  # the table (4,096 slots at first) doubled


def test_without_the_dwell_every_g_is_zero():
    rng = np.random.default_rng(3)
    n = 5
    base, key, _, last = _crowd(rng, 50, n, 10)
    lo, length, unseen = (np.empty(base.size, np.int64) for _ in range(3))
    tracked_kernels.gather_records(key, last, base, n, 20, False, lo, length, unseen)
    assert (unseen == 0).all()
    assert length.sum() == key.size
