"""The batched tracked reader's data layout: the visit table's merge, and the sort-free
distinct values it uses, against plain references (dicts, np.unique)."""

from __future__ import annotations

import numpy as np

from social_affect.planning import Scratch
from social_affect.population.distinct import distinct_cells, distinct_columns, distinct_hashes
from social_affect.population.groups import Visits
from social_affect.population.tracked import record_visits


def test_visit_table_merge_equals_a_dict_of_records_and_leaves_the_old_one_alone():
    rng = np.random.default_rng(5)
    n, agents = 7, 6
    visits = Visits.empty()
    counts: dict[tuple[int, int, int], int] = {}
    last: dict[tuple[int, int, int], int] = {}
    history = []
    for t in range(12):
        pairs = rng.choice(agents * agents, size=int(rng.integers(0, 15)), replace=False)
        observers, senders = np.divmod(pairs, agents)
        nodes = rng.integers(0, n, pairs.size)
        history.append((visits, visits.table.copy()))
        visits = record_visits(visits, observers, senders, nodes, n, t)
        for o, s, v in zip(observers, senders, nodes, strict=True):
            counts[o, s, v] = counts.get((o, s, v), 0) + 1
            last[o, s, v] = t
    assert (np.diff(visits.key) > 0).all()
    assert visits.key.size == len(counts)  # one column per (observer, sender, node) seen
    for o in range(agents):
        for s in range(agents):
            expected = {v: c for (a, b, v), c in counts.items() if (a, b) == (o, s)}
            assert visits.record(o, s, n) == expected
    at = {int(key): i for i, key in enumerate(visits.key)}
    for (o, s, v), step in last.items():
        key = int(Visits.pair_base(np.array([o]), np.array([s]), n)[0]) + v
        assert visits.last[at[key]] == step
    for old, copy in history:  # each step returned a new table
        np.testing.assert_array_equal(old.table, copy)


def _same_partition(first, inverse, values):
    """``first``/``inverse`` group ``values`` exactly as np.unique does (up to the order)."""
    _, ref_inverse = np.unique(values, axis=0, return_inverse=True)
    ref_inverse = ref_inverse.ravel()
    assert first.size == ref_inverse.max(initial=-1) + 1
    assert (inverse[first] == np.arange(first.size)).all()  # a representative is its own
    # same classes: equal values share an id, and ids map one to one onto np.unique's
    pairs = set(zip(inverse.tolist(), ref_inverse.tolist(), strict=True))
    assert len(pairs) == first.size


def test_distinct_hashes_group_equal_values_even_when_their_slots_collide():
    rng = np.random.default_rng(0)
    # values that share their low bits (one slot of the table) and repeat
    base = rng.integers(0, 2**40, 30).astype(np.uint64) << np.uint64(20)
    values = base[rng.integers(0, base.size, 500)]
    first, inverse = distinct_hashes(values)
    _same_partition(first, inverse, values)
    np.testing.assert_array_equal(values[first[inverse]], values)
    empty_first, empty_inverse = distinct_hashes(np.zeros(0, dtype=np.uint64))
    assert empty_first.size == empty_inverse.size == 0


def test_distinct_columns_tell_rows_apart_by_every_column():
    rng = np.random.default_rng(1)
    a = rng.integers(0, 3, 400).astype(np.uint64)
    b = rng.integers(0, 4, 400).astype(np.uint64)
    first, inverse = distinct_columns((a, b))
    _same_partition(first, inverse, np.column_stack([a, b]))


def test_distinct_cells_equal_np_unique():
    rng = np.random.default_rng(2)
    scratch = Scratch()
    for size in (50, 1000, 3):  # the presence table is reused at other sizes
        key = rng.integers(0, size, 200)
        cells, position = distinct_cells(key, size, scratch, "test")
        ref_cells, ref_position = np.unique(key, return_inverse=True)
        np.testing.assert_array_equal(cells, ref_cells)
        np.testing.assert_array_equal(position, ref_position)
