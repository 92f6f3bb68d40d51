"""The batched tracked reader: equation (4) of :mod:`social_affect.tracked`, for a group.

The visit records of every tracked (observer, sender) pair live in one sorted table
(:class:`~.groups.Visits`): a column per (observer, sender, node) with a visit seen, so the
state grows with the pairs actually seen, never with agents². A step gathers each seen
label's record flat (one entry per visited node, :class:`_Records`: O(m + E) for m labels
and E entries, no padding to the longest record). A label's classes and predicted labels
depend only on its observer's D, its record, k and g, and in a crowd many labels repeat
another's (many observers saw one sender make the same visits: on the benchmark's crowd of
1,000, the distinct records are 0.2% of the labels at the first step and about 20% by the
thirtieth), so they are computed once per distinct record (:func:`_distinct_records`), on a
padded (V, U) block of those alone, where every belief b_j^x follows from per-record sums in
O(1):

* ``w(y) = D(y) ρ^{c_y}`` at the visited nodes, D elsewhere; the unvisited present mass
  ``U = sum D`` over the present nodes off V and k, and ``sum D ln D`` there, come from each
  observer's totals by subtraction, or from their own terms where the subtraction would
  lose more than ten bits (as :func:`.tom._complements` does);
* the sums over V less one node u come from prefix and suffix sums along the padded records
  (no cancellation);
* a class's belief is D reweighted on four parts (k, u, the other present states, "absent"),
  so its predicted labels follow from :func:`.tom._predicted_labels` on the part sums;
* x = k is one part per dwell d = 0..g (the gap rule), kept as how many d predict each
  label, so a label's average display term is ``ε / K + (1 - ε) count / (g + 1)``; x = u
  off k takes the finder's factor η (:data:`social_affect.tracked.FINDER_LEAVES`).

Per label there remain its display terms (O(m + E)). Labels are then combined per
(observer, k) key as (4): the log display terms summed over the key's senders for each
outcome, the outcome summed out per hypothesis. Each key's value is common to every present
x except k and its senders' visited nodes, so only those (row, node) cells and "absent" are
multiplied in, as in :mod:`.tom`.

The step runs :func:`read_tracked`: the same formulas in the kernels of
:mod:`.tracked_kernels`, a few row-by-row passes (each label's or record's work while its
numbers are in cache), equal to the numpy version :func:`read_tracked_numpy` to the last
bits (the tests hold them to 1e-12), which stays as the reference. Its layout, for speed
(the arithmetic of earlier versions unchanged, bit for bit):

* no sort in a step but the new keys' own: distinct records by an open-addressing hash table
  (:func:`.distinct.distinct_hashes`), distinct (key, node) cells by presence tables
  (:func:`.distinct.distinct_cells`), the visit table's new columns merged in row by row;
* arrays with a short axis (the two outcomes, a record's V entries) keep it first, so
  numpy's loops run along the labels or records; sums over a record's entries are still
  taken along its padded row (:func:`_entry_sums`), in numpy's order for that layout;
* a display term takes one of two values per observer, so its log and its value are
  gathered from per-row tables (:func:`_display_tables`), and D's per-row totals and
  distinct-row ids are computed once per group (:func:`_group_constants`).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from ..emotion import SECTOR_UPPER_EDGES_DEG
from ..planning import Scratch
from ..social import NUM_LABELS
from ..tracked import FINDER_LEAVES
from . import tracked_kernels as kernels
from .distinct import distinct_cells, distinct_columns, distinct_rows, mix, pack_columns
from .groups import Group, Visits
from .seen import Pairs
from .tom import _distinct_keys, _multiply_label_evidence, _predicted_labels, _xlogx
from .visit_merge import record_visits as record_visits

_CANCELLATION_BITS = 10


@dataclass(frozen=True)
class _Records:
    """The seen labels' visit records, flat: one entry per (label, visited node), (E,) each,
    a label's entries contiguous and in node order; and per label (m,): its first entry,
    its number of entries and g, the steps since the observer last saw the sender."""

    label: np.ndarray
    position: np.ndarray
    node: np.ndarray
    count: np.ndarray
    start: np.ndarray
    length: np.ndarray
    unseen: np.ndarray

    def padded(self, which: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The records of the labels ``which`` (u,), padded: nodes and counts, (V, u), entry
        first (count 0 = none; V their longest record)."""
        width = int(self.length[which].max(initial=0))
        index = self.start[which] + np.arange(width)[:, None]
        valid = np.arange(width)[:, None] < self.length[which]
        index = np.where(valid, index, 0)
        if self.node.size == 0:
            none = np.zeros((width, which.size), np.int64)
            return none, none
        return np.where(valid, self.node[index], 0), np.where(valid, self.count[index], 0)


def _records(visits: Visits, base: np.ndarray, n: int, t: int) -> _Records:
    """Each label's visit record (its pair's rows of ``visits``), flat, and its g (see
    :func:`unseen_steps`); O(m + E), never (m, V)."""
    lo = np.searchsorted(visits.key, base)
    length = np.searchsorted(visits.key, base + n) - lo
    start = np.cumsum(length) - length
    label = np.repeat(np.arange(base.size), length)
    position = np.arange(label.size) - start[label]
    index = lo[label] + position
    last = np.zeros(base.size, dtype=np.int64)
    if label.size:  # a label's entries are contiguous: reduce each run (those with any)
        has = np.flatnonzero(length)
        last[has] = np.maximum.reduceat(visits.last[index], start[has])
    return _Records(
        label=label,
        position=position,
        node=visits.key[index] - base[label],  # no int64 division
        count=visits.count[index],
        start=start,
        length=length,
        unseen=unseen_steps(last, t),
    )


def unseen_steps(last: np.ndarray, t: int) -> np.ndarray:
    """``g = max(0, t - last - 1)``: the steps since the observer last saw the sender, at
    step t; ``last`` is the step of its last sighting, 0 for a sender never seen (labels come
    from step 1 on, felt at step 0)."""
    return np.maximum(t - last - 1, 0)


def _exclusive_sums(values: np.ndarray) -> np.ndarray:
    """``sum_{j' != j} values[j']`` for every entry j of each record, from prefix and
    suffix sums, (V, m) (entry first: numpy's loops run along the m records)."""
    prefix = np.zeros_like(values)
    suffix = np.zeros_like(values)
    if values.shape[0] > 1:
        prefix[1:] = np.cumsum(values[:-1], axis=0)
        suffix[:-1] = np.cumsum(values[:0:-1], axis=0)[::-1]
    return prefix + suffix


def _entry_sums(values: np.ndarray) -> np.ndarray:
    """The sum over each record's entries of ``values`` (V, m), (m,): taken along rows of
    the (m, V) transpose, so each is numpy's pairwise sum of a record's padded row, as the
    record-first layout gave (a sum along axis 0 would add the entries in another order)."""
    return np.ascontiguousarray(values.T).sum(axis=1)


@dataclass(frozen=True)
class _Constants:
    """What a group's D gives every step (a Group and its D are never written after
    :func:`.groups.build_population`): each row's distinct-D id (g,) and, over the present
    states, its mass and ``sum D ln D`` (g,)."""

    d_id: np.ndarray
    present: np.ndarray
    blogb: np.ndarray
    xlogx_distinct: np.ndarray
    """``D ln D`` over the present states of each distinct D (its id's row), (d, N)."""


_CONSTANTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _group_constants(group: Group) -> _Constants:
    """:class:`_Constants` of ``group``, computed on first use."""
    constants = _CONSTANTS.get(group)
    if constants is None:
        n = group.num_states - int(group.absent_state)
        D_nodes = group.D[:, :n]
        first, d_id = distinct_rows(np.ascontiguousarray(group.D).view(np.uint64))
        constants = _CONSTANTS[group] = _Constants(
            d_id=d_id,
            present=D_nodes.sum(axis=1),
            blogb=_xlogx(D_nodes).sum(axis=1),
            xlogx_distinct=np.ascontiguousarray(_xlogx(D_nodes[first])),
        )
    return constants


def _unvisited(group: Group, D_nodes: np.ndarray, rows: np.ndarray, k: np.ndarray, record):
    """``U`` and ``sum D ln D`` over the present nodes off the record and k, shape (m,).

    Parameters
    ----------
    D_nodes : np.ndarray, shape (g, N)
        The group's D over the present states (a view is fine: not written); each label
        reads its observer's row (``rows``), whose totals are taken once per group
        (:func:`_group_constants`), not per label, so the cost is O(m V), not O(m N).
    record : tuple of np.ndarray, shape (V, m) each
        The padded records, entry first: nodes, counts, D there (0 off the record) and its
        ``x ln x``, and whether the entry is at k (:func:`_beliefs` has them all).
    """
    constants = _group_constants(group)
    present_rows, blogb_rows = constants.present, constants.blogb
    present = present_rows[rows]
    nodes, counts, d_v, xlogx_d_v, at_k = record
    d_k = np.where(at_k.any(axis=0), 0.0, D_nodes[rows, k])
    mass = present - _entry_sums(d_v) - d_k
    blogb = blogb_rows[rows] - _entry_sums(xlogx_d_v) - _xlogx(d_k)
    lossy = np.flatnonzero(mass < present * 2.0**-_CANCELLATION_BITS)
    if lossy.size:
        rest = D_nodes[rows[lossy]]  # a copy, one row per lossy label
        hit = np.where(counts[:, lossy] > 0, nodes[:, lossy], k[lossy])
        rest[np.arange(lossy.size), hit] = 0.0
        rest[np.arange(lossy.size), k[lossy]] = 0.0
        mass[lossy] = rest.sum(axis=1)
        blogb[lossy] = _xlogx(rest).sum(axis=1)
    return mass, blogb


def _normalised_parts(b_k, rest, rest_blogb, b_a):
    """Normalise a belief given by its parts: (b_k, R, sum_R b ln b, b_absent) → the same,
    plus the present ``sum b ln b``, for :func:`.tom._predicted_labels`."""
    total = b_k + rest + b_a
    log_total = np.log(total)
    b_k, rest, b_a = b_k / total, rest / total, b_a / total
    rest_blogb = rest_blogb / total - rest * log_total
    return b_k, rest, rest_blogb, rest_blogb + _xlogx(b_k), b_a


def _class_labels(group: Group, parts) -> tuple[np.ndarray, np.ndarray]:
    """ℓ̂(seen, k) and ℓ̂(not seen, k) of beliefs given by unnormalised parts."""
    b_k, rest, rest_blogb, sum_blogb, b_a = _normalised_parts(*parts)
    return _predicted_labels(
        b_k, rest, rest_blogb, sum_blogb, b_a, group.detection, group.log_c, group.num_states
    )


def _beliefs(group, rows, D_nodes, D_absent, nodes, counts, k, unseen, t):
    """The parts of every class's belief: miss-all (m,), x = k (one per label and dwell
    d = 0..g, label by label), x = u (V, m); and which label each x = k part belongs to.
    ``nodes`` and ``counts`` are the padded records (V, m), entry first.

    At step t a sender's u = t - 1 - sum c unseen visits are misses at unknown nodes, each
    μ on the present states (:func:`social_affect.tracked.unknown_miss`): they matter only
    in the miss-all class, the one that keeps "absent"."""
    m = k.size
    p = group.detection
    rho = (1.0 - p) / p
    valid = counts > 0
    at_k = valid & (nodes == k)
    c_k = np.where(at_k, counts, 0).sum(axis=0)
    d_k = D_nodes[rows, k]
    w_k = d_k * rho**c_k
    off_k = valid & ~at_k
    d_u = np.where(valid, D_nodes[rows, nodes], 0.0)
    s_u = rho ** np.where(off_k, counts, 0)
    w_v = np.where(off_k, d_u * s_u, 0.0)
    xlogx_d_u, xlogx_w_v = _xlogx(d_u), _xlogx(w_v)  # each used twice
    record = (nodes, counts, d_u, xlogx_d_u, at_k)
    unvisited, unvisited_blogb = _unvisited(group, D_nodes, rows, k, record)
    visited, visited_blogb = _entry_sums(w_v), _entry_sums(xlogx_w_v)
    zero = np.zeros(m)
    # every miss is p at each present state off its node and 1 at "absent": p^C on the present
    look = p ** counts.sum(axis=0)
    if group.absent_state:
        n = D_nodes.shape[1]
        unknown = np.maximum(t - 1 - counts.sum(axis=0), 0)
        look = look * (((1.0 - p) + (n - 1) * p) / n) ** unknown
    rest = unvisited + visited
    rest_blogb = unvisited_blogb + visited_blogb
    miss_all = (look * w_k, look * rest, look * rest_blogb + _xlogx(look) * rest, D_absent)
    # at p = 1 without "absent", misses at every node leave nothing: that class then holds
    # no state x (every node is visited), and any finite stand-in keeps the sums finite
    empty = (miss_all[0] + miss_all[1] + miss_all[3]) == 0
    if empty.any():
        miss_all = tuple(
            np.where(empty, value, part)
            for part, value in zip(miss_all, (1.0, 0.0, 0.0, 0.0), strict=True)
        )
    # x = k: seen c_k times at k, plus d = 0..g unseen steps there (a finder stays)
    of = np.repeat(np.arange(m), unseen + 1)
    first = np.cumsum(unseen + 1) - (unseen + 1)
    sightings = c_k[of] + np.arange(of.size) - first[of]
    scale = rho**sightings
    at_x_k = tuple(
        np.where(sightings > 0, part, base[of])
        for part, base in zip(
            (
                d_k[of],
                scale * rest[of],
                scale * rest_blogb[of] + _xlogx(scale) * rest[of],
                zero[of],
            ),
            miss_all,
            strict=True,
        )
    )
    others = unvisited + _exclusive_sums(w_v)
    others_blogb = unvisited_blogb + _exclusive_sums(xlogx_w_v)
    at_u = (
        s_u * w_k,
        d_u + s_u * others,
        xlogx_d_u + s_u * others_blogb + _xlogx(s_u) * others,
        np.zeros_like(d_u),
    )
    return miss_all, at_x_k, at_u, of, off_k


def _display_tables(eps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per observer row (g,), ``ln[(1 - ε) + ε / K]`` and ``ln(ε / K)``: the two values of a
    display term's log (a match, a miss), ``(2, g)``, and the same with the finder's ``ln η``
    added (the x = u classes); their exps are taken once per row, not per label."""
    logs = np.stack([np.log(1.0 - eps + eps / NUM_LABELS), np.log(eps / NUM_LABELS)])
    return logs, logs + np.log(FINDER_LEAVES)


def _distinct_records(group, rows, records: _Records, k) -> tuple[np.ndarray, np.ndarray]:
    """One label per distinct (D, record, k, g), and each label's distinct record, (m,).

    A label's classes and predicted labels are a function of its observer's D (its group's
    detection and preference are common), its sender's record, k and g alone, so they are
    computed once per distinct one: in a crowd, most labels repeat another's (many observers
    saw the same sender make the same visits), and the per-label work that remains is the
    display terms and their sums. Bits are those of computing every label on its own.

    A record is hashed from its entries (node, count, position), summed per label mod 2^64,
    and checked entry by entry against its representative; a collision falls back to the
    exact sort of whole padded rows.
    """
    d_id = _group_constants(group).d_id
    entry = mix(
        records.node.astype(np.uint64)
        | (records.count.astype(np.uint64) << np.uint64(24))
        | (records.position.astype(np.uint64) << np.uint64(48))
    )
    summed = np.concatenate([[np.uint64(0)], np.cumsum(entry, dtype=np.uint64)])
    ends = records.start + records.length
    record_hash = summed[ends] - summed[records.start]  # exact mod 2^64
    head = (d_id[rows], k, records.unseen, records.length)
    first, inverse = distinct_columns((*pack_columns(head, rows.size), record_hash))  # checked
    same = True
    if records.label.size:  # and equal entries (a packing past 24/24/16 bits only collides)
        rep = first[inverse[records.label]]
        at = records.start[rep] + records.position
        same = bool(
            (records.node[at] == records.node).all() and (records.count[at] == records.count).all()
        )
    if not same:
        nodes, counts = records.padded(np.arange(rows.size))
        exact = np.column_stack([*head, nodes.T, counts.T])
        _, first, inverse = np.unique(exact, axis=0, return_index=True, return_inverse=True)
        inverse = inverse.ravel()
    return first, inverse


def _predicted(group, classes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ℓ̂(seen, k) and ℓ̂(not seen, k) of every class of the distinct records, outcome first
    (each outcome's values contiguous): miss-all (2, U); x = k as counts over the dwells
    d = 0..g of each label value, (2, U * K) (record-major); x = u (2, V * U), entry-major,
    0 off the record."""
    miss_all, at_x_k, at_u, of, off_k = classes
    size, dwells = off_k.shape[1], of.size
    flat_u = tuple(part[off_k] for part in at_u)  # only the record's own nodes
    parts = tuple(
        np.concatenate([a, b, c]) for a, b, c in zip(miss_all, at_x_k, flat_u, strict=True)
    )
    shown = np.stack(_class_labels(group, parts))  # (2, classes)
    at_u_labels = np.zeros((2, *off_k.shape), dtype=shown.dtype)
    at_u_labels[:, off_k] = shown[:, size + dwells :]
    cell = (np.arange(2)[:, None] * size + of) * NUM_LABELS + shown[:, size : size + dwells]
    at_k_counts = np.bincount(cell.ravel(), minlength=2 * size * NUM_LABELS)
    return shown[:, :size], at_k_counts.reshape(2, -1), at_u_labels.reshape(2, -1)


def _terms(group, rows, labels, predicted, inverse, unseen, entries):
    """Display terms of every label's classes and outcomes, as logs and as values, outcome
    first: miss-all and x = k (2, m), and x = u at each record entry off k (``entries``:
    their labels and positions), (2, e).

    ``predicted`` is :func:`_predicted` of the distinct records, ``inverse`` (m,) each
    label's record among them, ``unseen`` (m,) its g. A miss-all or x = u term is one of two
    values per observer (:func:`_display_tables`), so both its log and its exp are gathers.
    (Every array is outcome first: numpy's inner loops then run along m, not along 2.)
    """
    miss_pred, k_pred, u_pred = predicted
    eps = group.tom_noise[rows]
    logs, logs_u = _display_tables(group.tom_noise)
    values, values_u = np.exp(logs).ravel(), np.exp(logs_u).ravel()
    logs, logs_u = logs.ravel(), logs_u.ravel()
    g = group.tom_noise.size  # a cell of the (2, g) tables: the row, plus g where ℓ̂ != ℓ
    r, c = entries
    u_cell = c * miss_pred.shape[1] + inverse[r]  # entry-major
    k_cell = inverse * NUM_LABELS + labels
    labels_u, rows_u = labels[r], rows[r]
    cells_miss_all, log_k, cells_u = [], [], []
    for o in (0, 1):
        cells_miss_all.append(np.where(miss_pred[o][inverse] == labels, rows, rows + g))
        # x = k: the display term averaged over the dwell d, uniform on 0..g, is
        # ε / K + (1 - ε) (how many d predict ℓ) / (g + 1)
        matches = k_pred[o][k_cell]
        log_k.append(np.log(eps / NUM_LABELS + (1.0 - eps) * matches / (unseen + 1.0)))
        # x = u in the record, off k: j saw it at u and is seen at k all the same
        cells_u.append(np.where(u_pred[o][u_cell] == labels_u, rows_u, rows_u + g))
    cells_miss_all, log_k, cells_u = np.stack(cells_miss_all), np.stack(log_k), np.stack(cells_u)
    log_terms = (logs[cells_miss_all], log_k, logs_u[cells_u])
    return log_terms, (values[cells_miss_all], np.exp(log_k), values_u[cells_u])


def read_tracked_numpy(
    group: Group,
    q: np.ndarray,
    posterior: np.ndarray,
    pairs: Pairs,
    visits: Visits,
    t: int,
    seen_label_prob: np.ndarray,
    scratch: Scratch,
) -> None:
    """Multiply equation (4) of the labels ``pairs`` into ``posterior`` (g, S), in place, and
    write each label's empathic accuracy at its position in ``seen_label_prob``.

    ``visits`` is the record before this step t (the count of steps before it); ``q``
    (g, S) the priors.
    """
    n = group.num_states - int(group.absent_state)
    rows, k, labels = pairs.rows, pairs.nodes, pairs.labels
    base = visits.pair_base(group.agents[rows], pairs.senders, n)
    records = _records(visits, base, n, t)
    # the dwell is the finder's action model, as η: at η = 1 a finder moves like anyone
    unseen = records.unseen if FINDER_LEAVES < 1.0 else np.zeros_like(records.unseen)
    D_absent = group.D[rows, n] if group.absent_state else np.zeros(rows.size)
    one, inverse = _distinct_records(group, rows, records, k)
    nodes_one, counts_one = records.padded(one)
    classes = _beliefs(
        group, rows[one], group.D[:, :n], D_absent[one], nodes_one, counts_one, k[one],
        unseen[one], t,
    )  # fmt: skip
    predicted = _predicted(group, classes)
    # the record entries off k, where x = u is a class of its own
    off = records.node != k[records.label]
    entries = (records.label[off], records.position[off])
    entry_nodes = records.node[off]
    logs, values = _terms(group, rows, labels, predicted, inverse, unseen, entries)
    log_miss_all, log_k, log_u = logs
    _accuracy(group, q, rows, k, (entries[0], entry_nodes), values, pairs, seen_label_prob)
    g = q.shape[0]
    keys, inverse = _distinct_keys(rows * n + k, g * n, scratch)
    key_row, key_node = np.divmod(keys, n)
    base_logs = np.stack(
        [np.bincount(inverse, weights=log_miss_all[o], minlength=keys.size) for o in (0, 1)]
    )
    # deviations from the miss-all class at k and at every visited node off k, per key
    entry_key = np.concatenate([inverse, inverse[entries[0]]])
    entry_node = np.concatenate([k, entry_nodes])
    deviation = np.concatenate([log_k - log_miss_all, log_u - log_miss_all[:, entries[0]]], axis=1)
    cells, cell_of = distinct_cells(entry_key * n + entry_node, keys.size * n, scratch, "cell")
    cell_key, cell_node = np.divmod(cells, n)
    d = np.stack([np.bincount(cell_of, weights=deviation[o], minlength=cells.size) for o in (0, 1)])
    p = group.detection
    with np.errstate(divide="ignore"):
        log_p, log_miss = np.log(p), np.log(1.0 - p)
    generic = np.logaddexp(log_miss + base_logs[0], log_p + base_logs[1])  # x another node
    on_k = cell_node == key_node[cell_key]
    value = np.logaddexp(
        np.where(on_k, log_p, log_miss) + base_logs[0, cell_key] + d[0],
        np.where(on_k, log_miss, log_p) + base_logs[1, cell_key] + d[1],
    )
    extra_cells, extra_of = distinct_cells(key_row[cell_key] * n + cell_node, g * n, scratch, "row")
    extra = np.bincount(extra_of, weights=value - generic[cell_key], minlength=extra_cells.size)
    r_u, k_u = np.divmod(extra_cells, n)
    absent_extra = (
        np.bincount(key_row, weights=base_logs[1] - generic, minlength=g)
        if group.absent_state
        else np.zeros(g)
    )
    _multiply_label_evidence(posterior, r_u, k_u, extra, absent_extra, n, group.absent_state)


def _accuracy(group, q, rows, k, entries, terms, pairs, seen_label_prob) -> None:
    """Each label's ``sum_x prior(x) sum_o P(o | x, k) (display term)``; ``entries`` are the
    labels and nodes of the record entries off k (x = u classes), ``terms`` the display
    terms of :func:`_terms`."""
    miss_all, at_k, at_u = terms
    label_u, node_u = entries
    p = group.detection
    n = group.num_states - int(group.absent_state)
    m = rows.size
    q_k = q[rows, k]
    q_u = q[rows[label_u], node_u]
    q_absent = q[rows, n] if group.absent_state else np.zeros(m)
    q_visited = np.bincount(label_u, weights=q_u, minlength=m)
    q_other = q[:, :n].sum(axis=1)[rows] - q_k - q_visited  # O(g N + e), not O(m N)
    elsewhere = (1.0 - p) * miss_all[0] + p * miss_all[1]
    at_visited = q_u * ((1.0 - p) * at_u[0] + p * at_u[1])
    accuracy = (
        q_k * (p * at_k[0] + (1.0 - p) * at_k[1])
        + np.bincount(label_u, weights=at_visited, minlength=m)
        + np.maximum(q_other, 0.0) * elsewhere
        + q_absent * miss_all[1]
    )
    if pairs.index is None:
        seen_label_prob[:] = accuracy
    else:
        seen_label_prob[pairs.index] = accuracy


def read_tracked(
    group: Group,
    q: np.ndarray,
    posterior: np.ndarray,
    pairs: Pairs,
    visits: Visits,
    t: int,
    seen_label_prob: np.ndarray,
    scratch: Scratch,
) -> None:
    """:func:`read_tracked_numpy` by the kernels of :mod:`.tracked_kernels` (the same
    arithmetic to the last bits: the tests hold them to 1e-12)."""
    n = group.num_states - int(group.absent_state)
    rows, k, labels = (
        np.ascontiguousarray(a, np.int64) for a in (pairs.rows, pairs.nodes, pairs.labels)
    )
    m = rows.size
    base = visits.pair_base(group.agents[rows], pairs.senders, n)
    lo, length, unseen = (np.empty(m, np.int64) for _ in range(3))
    # the dwell is the finder's action model, as η: at η = 1 a finder moves like anyone
    # (g = unseen_steps of the last sighting, else 0)
    kernels.gather_records(visits.key, visits.last, base, n, t, FINDER_LEAVES < 1.0, lo,
                           length, unseen)  # fmt: skip
    constants = _group_constants(group)
    head = np.stack([constants.d_id[rows], k, unseen])
    first, inverse = np.empty(m, np.int64), np.empty(m, np.int64)
    first = first[: kernels.distinct_records(visits.key, visits.count, base, lo, length, head,
                                             first, inverse)]  # fmt: skip
    reps = np.column_stack([rows[first], k[first], unseen[first], lo[first], length[first],
                            base[first], constants.d_id[rows[first]]])  # fmt: skip
    offsets = np.concatenate([[0], np.cumsum(2 + unseen[first] + length[first])])
    parts, sums = np.empty((4, offsets[-1])), np.empty((first.size, 3))
    D = np.ascontiguousarray(group.D)
    p = float(group.detection)
    powers = _powers(group, n, t, int(unseen.max(initial=0)) + int(length.max(initial=0)))
    rows_constants = (constants.present, constants.blogb, constants.xlogx_distinct)
    kernels.record_classes(D, n, bool(group.absent_state), rows_constants, reps, visits.key,
                           visits.count, powers, offsets, parts, sums)  # fmt: skip
    kernels.entry_classes(D, reps, visits.key, visits.count, constants.xlogx_distinct, powers,
                          offsets, sums, parts)  # fmt: skip
    shown = np.empty((parts.shape[1], 2), np.int8)
    log_c = np.ascontiguousarray(group.log_c, dtype=float)
    edges = np.ascontiguousarray(SECTOR_UPPER_EDGES_DEG, dtype=float)
    kernels.class_labels(parts, p, log_c, group.num_states, edges, shown)
    if (shown < 0).any():  # as emotion.label_index refuses them
        raise ValueError("angles must be finite to have a label, got a predicted label's NaN")
    logs, logs_u = _display_tables(group.tom_noise)
    tables = np.ascontiguousarray(np.concatenate([logs, logs_u, np.exp(logs), np.exp(logs_u)]))
    log_terms, log_u = np.empty((4, m)), np.zeros((2, int(length.sum())))
    entry_node = np.empty(log_u.shape[1], np.int64)
    accuracy = seen_label_prob if pairs.index is None else np.empty(m)
    q_present = q[:, :n].sum(axis=1)
    kernels.label_terms(rows, k, labels, inverse, unseen, lo, length, base, visits.key, offsets,
                        shown, tables, np.ascontiguousarray(q), q_present, p,
                        np.ascontiguousarray(group.tom_noise, dtype=float), float(NUM_LABELS), n,
                        bool(group.absent_state), log_terms, log_u, accuracy,
                        entry_node)  # fmt: skip
    if pairs.index is not None:
        seen_label_prob[pairs.index] = accuracy
    g = q.shape[0]
    size = m + log_u.shape[1]
    cell_row, cell_node, extra = np.empty(size, np.int64), np.empty(size, np.int64), np.empty(size)
    absent_extra = np.zeros(g)
    with np.errstate(divide="ignore"):
        log_p, log_miss = np.log(p), np.log(1.0 - p)
    cells = kernels.row_evidence(rows, k, length, entry_node, log_terms, log_u, g, n,
                                 float(log_p), float(log_miss), cell_row, cell_node, extra,
                                 absent_extra)  # fmt: skip
    if not group.absent_state:
        absent_extra[:] = 0.0
    _multiply_label_evidence(posterior, cell_row[:cells], cell_node[:cells], extra[:cells],
                             absent_extra, n, group.absent_state)  # fmt: skip


def _powers(group: Group, n: int, t: int, longest: int) -> np.ndarray:
    """ρ^c, its x ln x, the miss-all factor ``look`` of c visits seen at step t and its
    x ln x (:func:`_beliefs`, the same numpy operations), for c = 0 .. t + longest, (4, c)."""
    p = group.detection
    c = np.arange(t + longest + 2)
    rho_c = ((1.0 - p) / p) ** c
    look = p**c
    if group.absent_state:
        look = look * (((1.0 - p) + (n - 1) * p) / n) ** np.maximum(t - 1 - c, 0)
    return np.ascontiguousarray(np.stack([rho_c, _xlogx(rho_c), look, _xlogx(look)]))
