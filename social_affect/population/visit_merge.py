"""The tracked readers' visit table after a step: each seen label adds one visit
(:class:`~.groups.Visits`), by one merge pass of a kernel, with the numpy merge it replaces
kept as its reference (the tests hold them equal)."""

from __future__ import annotations

import numpy as np

from . import tracked_kernels as kernels
from .groups import Visits


def record_visits_numpy(
    visits: Visits,
    observers: np.ndarray,
    senders: np.ndarray,
    nodes: np.ndarray,
    n: int,
    t: int,
) -> Visits:
    """The record after step t: one more visit at each (observer, sender, node), (m,) each
    (one label per (observer, sender) a step, so the keys are distinct), last seen at t."""
    if observers.size == 0:
        return visits
    new = np.sort(visits.pair_base(observers, senders, n) + nodes)
    key = visits.key
    at = np.searchsorted(key, new)
    known = at < key.size
    known[known] = key[at[known]] == new[known]
    fresh = ~known
    # a merge: the fresh keys go in at their places (earlier fresh ones shift them on), the
    # old columns fill the rest, in order; one 1-D pass per row, no np.insert
    place = at + np.cumsum(fresh) - fresh  # every new key's column in the merged table
    old = np.ones(key.size + int(fresh.sum()), dtype=bool)
    old[place[fresh]] = False
    table = np.empty((3, old.size), dtype=np.int64)
    for row, values in zip(table, visits.table, strict=True):
        row[old] = values
    table[0, place[fresh]] = new[fresh]
    table[1:, place[fresh]] = 0
    table[1, place] += 1
    table[2, place] = t
    return Visits(table)


def record_visits(
    visits: Visits,
    observers: np.ndarray,
    senders: np.ndarray,
    nodes: np.ndarray,
    n: int,
    t: int,
) -> Visits:
    """:func:`record_visits_numpy` by one merge pass (:func:`.tracked_kernels.merge_visits`)."""
    if observers.size == 0:
        return visits
    new = visits.pair_base(observers, senders, n) + nodes
    if new.size > 1 and not (new[1:] > new[:-1]).all():
        new = np.sort(new)
    new = np.ascontiguousarray(new, dtype=np.int64)
    rows = (np.ascontiguousarray(row, dtype=np.int64) for row in visits.table)  # no copies
    out = np.empty((3, visits.key.size + new.size), np.int64)
    filled = kernels.merge_visits(*rows, new, int(t), out)
    return Visits(out[:, :filled])  # each row contiguous; the spare columns unused
