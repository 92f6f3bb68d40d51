"""Row-by-row kernels of the batched tracked reader (:mod:`.tracked`) and its visit table.

The numpy reference (:func:`.tracked.read_tracked_numpy`) makes some sixty passes over the
step's labels and record entries, with gathers and scatters between them; these kernels make
a handful, each label's or record's work done in one go while its few numbers are in cache:

* :func:`gather_records`: each label's record in the visit table (its first column and
  length) and its g from its last sighting, by a galloping search from the previous label's
  column (labels come in key order, so the search is short), O(m + v) at worst;
* :func:`distinct_records`: one label per distinct (D, record, k, g), by an open-addressing
  table on a hash of them, every match checked entry by entry (so exact: no fallback); the
  table is sized by the distinct records, not the labels (a crowd's are a fifth of them or
  fewer), so it stays in cache;
* :func:`record_classes`: the parts of every class's belief of each distinct record (the
  formulas of :func:`.tracked._beliefs`), flat: miss-all, x = k for d = 0..g, x = u at each
  entry; a class that is the miss-all one (x = k never seen there, c_k + d = 0) and the
  stand-in at the entry at k (never read) are marked as copies of it;
* :func:`class_labels`: ℓ̂(seen, k) and ℓ̂(not seen, k) of every class, as
  :func:`.tracked._class_labels` (normalisation, :func:`.tom._predicted_labels`, and the
  readout's :func:`social_affect.emotion.polar` and :func:`~social_affect.emotion.label_index`:
  the sector from the point's side of each edge's line, and, within 1e-10 of a line or of
  the origin, from atan2 and the same float operations as the readout's, so the labels are
  the readout's); a copy takes its class's labels (about a sixth of a crowd's classes);
* :func:`label_terms`: each label's log display terms and its empathic accuracy
  (:func:`.tracked._terms`, :func:`.tracked._accuracy`), and its record's nodes, flat;
* :func:`row_evidence`: equation (4) per (observer, k) key and its (row, node) cells, one
  observer row at a time (the end of :func:`.tracked.read_tracked_numpy`), a cell's value
  less the key's value elsewhere taken as one logaddexp, not as the difference of two; it
  reads each label's nodes beside its terms (not through the visit table), and the labels
  as they come when they come by row (as a step's do);
* :func:`merge_visits`: the visit table after a step, one merge pass
  (:func:`.visit_merge.record_visits_numpy`).

Sums run along each record in entry order, and per key in label order, where numpy sums
pairwise; powers come from per-step tables built by numpy (the same values), ``exp`` and
``log`` are the C library's: results differ from the reference at the last bits only (the
tests hold them to 1e-12, and the labels equal).
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel

_RAD_TO_DEG = 180.0 / math.pi  # numpy's degrees: x * (180 / pi)
_ORIGIN_RADIUS = 1e-12  # social_affect.emotion.ORIGIN_RADIUS (a test checks they agree)
_LN2 = math.log(2.0)


@kernel
def gather_records(vkey, vlast, base, n, t, dwell, lo, length, unseen):
    """Each label's record: its first column ``lo`` in the table (sorted ``vkey``), its
    ``length`` (columns from ``base`` to ``base + n``) and its g, ``unseen``: with ``dwell``,
    :func:`.tracked.unseen_steps` of the largest ``last`` there at step t (0 for none), else
    0; (m,) each, written in place."""
    v = vkey.shape[0]
    at, previous = 0, -1
    for i in range(base.shape[0]):
        b = base[i]
        if b < previous:
            at = 0  # out of order: search from the start
        step, hi = 1, at
        while hi < v and vkey[hi] < b:  # gallop, then bisect in (at, hi]
            at = hi + 1
            hi += step
            step *= 2
        hi = min(hi, v)
        while at < hi:
            mid = (at + hi) // 2
            if vkey[mid] < b:
                at = mid + 1
            else:
                hi = mid
        end, top = at, 0
        while end < v and vkey[end] < b + n:
            top = max(top, vlast[end])
            end += 1
        lo[i], length[i] = at, end - at
        unseen[i] = max(t - top - 1, 0) if dwell else 0
        previous = b


@kernel
def distinct_records(vkey, vcount, base, lo, length, head, first, inverse):
    """One label per distinct (``head``, record): ``head`` (3, m) holds D's id, k and g;
    writes each label's distinct record ``inverse`` (m,) and the distinct ones' first
    labels in ``first`` (m,), in order of appearance; returns their number.

    The table's slots hold a hash and a distinct id side by side, at most half full: it
    starts small and doubles as distinct records come (a crowd's labels repeat a few records
    many times, and a table sized by them stays in cache). Each distinct record is kept
    packed (its head, length and entries in a row of ``store``), so a label that repeats one
    reads two places; every match is checked field by field."""
    m = base.shape[0]
    size = 16
    while size < min(2 * m, 4096):
        size *= 2
    table = np.full((size, 2), -1, np.int64)
    hashes = np.empty(m, np.int64)
    store = np.empty(4 * m + 2 * length.sum(), np.int64)
    start = np.empty(m + 1, np.int64)
    distinct, filled = 0, 0
    for i in range(m):
        h = np.uint64(length[i])
        for c in range(3):  # D's id, k, g, then (node, count) per entry
            h = (h ^ np.uint64(head[c, i])) * np.uint64(0x9E3779B97F4A7C15)
        for e in range(lo[i], lo[i] + length[i]):
            h = (h ^ np.uint64(vkey[e] - base[i])) * np.uint64(0x9E3779B97F4A7C15)
            h = (h ^ np.uint64(vcount[e])) * np.uint64(0x9E3779B97F4A7C15)
        h = (h ^ (h >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)  # splitmix64's end
        h = (h ^ (h >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        key = np.int64(h ^ (h >> np.uint64(31)))
        slot = key & (size - 1)
        while True:
            j = table[slot, 1]
            if j < 0:
                first[distinct], inverse[i], start[distinct] = i, distinct, filled
                hashes[distinct] = key
                for c in range(3):
                    store[filled + c] = head[c, i]
                store[filled + 3] = length[i]
                for e in range(length[i]):
                    store[filled + 4 + 2 * e] = vkey[lo[i] + e] - base[i]
                    store[filled + 5 + 2 * e] = vcount[lo[i] + e]
                filled += 4 + 2 * length[i]
                distinct += 1
                if 2 * distinct > size:  # double the table, the ids kept
                    size *= 2
                    table = np.full((size, 2), -1, np.int64)
                    for d in range(distinct):
                        slot = hashes[d] & (size - 1)
                        while table[slot, 1] >= 0:
                            slot = (slot + 1) & (size - 1)
                        table[slot, 0], table[slot, 1] = hashes[d], d
                else:
                    table[slot, 0], table[slot, 1] = key, distinct - 1
                break
            at = start[j]
            same = table[slot, 0] == key and store[at + 3] == length[i]
            for c in range(3):
                same = same and store[at + c] == head[c, i]
            e = 0
            while same and e < length[i]:
                same = store[at + 4 + 2 * e] == vkey[lo[i] + e] - base[i]
                same = same and store[at + 5 + 2 * e] == vcount[lo[i] + e]
                e += 1
            if same:
                inverse[i] = j
                break
            slot = (slot + 1) & (size - 1)
    return distinct


@kernel
def record_classes(D, n, absent, constants, reps, vkey, vcount, powers, offsets, parts, sums):
    """The parts (b_k, R, sum_R b ln b, b_absent) of the miss-all and x = k classes of each
    distinct record, unnormalised, into ``parts`` (4, C): record u's classes from
    ``offsets[u]`` on, miss-all, then x = k for d = 0..g (:func:`entry_classes` writes the
    x = u ones after them); and its U, sum_U D ln D and w_k into ``sums`` (u, 3). An x = k
    class never seen at k (c_k + d = 0) is the miss-all class: it is written as a copy of
    it (b_k part -1, then its column; :func:`class_labels` copies its labels).

    ``reps`` (u, 7) holds each record's row, k, g, first column, length, pair base and D's
    id; ``constants`` is (present mass (g,), its sum D ln D (g,), D ln D per D id (d, N));
    ``powers`` (4, c) holds ρ^c, its x ln x, the miss-all class's factor ``p^c μ^(t-1-c)``
    for c visits seen (:func:`.tracked._beliefs`' ``look``) and its x ln x, for c = 0, 1, ...
    The formulas are :func:`.tracked._beliefs`' (and ``_unvisited``'s)."""
    present_rows, blogb_rows, xlogx_d = constants
    for u in range(reps.shape[0]):
        r, k, g, lo, length, base, d_id = reps[u]
        d_k = D[r, k]
        c_k, total, any_k = 0, 0, False
        sum_d, sum_xd, visited, visited_b = 0.0, 0.0, 0.0, 0.0
        for e in range(lo, lo + length):
            v, c = vkey[e] - base, vcount[e]
            d_v = D[r, v]
            total += c
            sum_d += d_v
            sum_xd += xlogx_d[d_id, v]
            if v == k:
                c_k, any_k = c, True
            else:
                w = d_v * powers[0, c]
                visited += w
                visited_b += w * math.log(w) if w > 0 else 0.0
        d_off = 0.0 if any_k else d_k
        mass = present_rows[r] - sum_d - d_off
        blogb = blogb_rows[r] - sum_xd - (0.0 if any_k else xlogx_d[d_id, k])
        if mass < present_rows[r] * 2.0**-10:  # from its own terms (see _unvisited)
            mass, blogb = 0.0, 0.0
            for y in range(n):
                off = y != k
                for e in range(lo, lo + length):
                    off = off and vkey[e] - base != y
                if off:
                    mass += D[r, y]
                    blogb += xlogx_d[d_id, y]
        w_k = d_k * powers[0, c_k]
        sums[u, 0], sums[u, 1], sums[u, 2] = mass, blogb, w_k
        look = powers[2, total]
        rest, rest_b = mass + visited, blogb + visited_b
        at = offsets[u]
        parts[0, at] = look * w_k
        parts[1, at] = look * rest
        parts[2, at] = look * rest_b + powers[3, total] * rest
        parts[3, at] = D[r, n] if absent else 0.0
        if parts[0, at] + parts[1, at] + parts[3, at] == 0.0:  # p = 1, no "absent": no state
            parts[0, at], parts[1, at], parts[2, at] = 1.0, 0.0, 0.0
        for d in range(g + 1):
            s = c_k + d
            if s > 0:
                parts[0, at + 1 + d] = d_k
                parts[1, at + 1 + d] = powers[0, s] * rest
                parts[2, at + 1 + d] = powers[0, s] * rest_b + powers[1, s] * rest
                parts[3, at + 1 + d] = 0.0
            else:  # the miss-all class again: its labels copied (see class_labels)
                parts[0, at + 1 + d], parts[1, at + 1 + d] = -1.0, at


@kernel
def entry_classes(D, reps, vkey, vcount, xlogx_d, powers, offsets, sums, parts):
    """The x = u classes' parts of each distinct record (one per entry, after its x = k
    ones; at the entry at k, never read, a copy of the miss-all class), from :func:`record_classes`'
    ``sums``: the sums over the record's other entries come from prefix and suffix sums (no
    cancellation), as :func:`.tracked._exclusive_sums`."""
    longest = 1
    for u in range(reps.shape[0]):
        longest = max(longest, reps[u, 4])
    w = np.zeros(longest)
    xw = np.zeros(longest)
    after = np.zeros(longest)  # the sums after each entry, w then w ln w
    after_x = np.zeros(longest)
    for u in range(reps.shape[0]):
        r, k, g, lo, length, base, d_id = reps[u]
        mass, blogb, w_k = sums[u, 0], sums[u, 1], sums[u, 2]
        for e in range(length):
            v, c = vkey[lo + e] - base, vcount[lo + e]
            w[e] = 0.0 if v == k else D[r, v] * powers[0, c]
            xw[e] = w[e] * math.log(w[e]) if w[e] > 0 else 0.0
        if length:
            after[length - 1], after_x[length - 1] = 0.0, 0.0
        for e in range(length - 2, -1, -1):
            after[e], after_x[e] = after[e + 1] + w[e + 1], after_x[e + 1] + xw[e + 1]
        at = offsets[u] + 2 + g
        before, before_x = 0.0, 0.0
        for e in range(length):
            v, c = vkey[lo + e] - base, vcount[lo + e]
            if e:
                before, before_x = before + w[e - 1], before_x + xw[e - 1]
            if v == k:  # never read: a copy of the miss-all class's labels
                parts[0, at + e], parts[1, at + e] = -1.0, offsets[u]
                continue
            others = mass + (before + after[e])
            others_b = blogb + (before_x + after_x[e])
            s_u = powers[0, c]
            parts[0, at + e] = s_u * w_k
            parts[1, at + e] = D[r, v] + s_u * others
            parts[2, at + e] = xlogx_d[d_id, v] + s_u * others_b + powers[1, c] * others
            parts[3, at + e] = 0.0


@kernel
def class_labels(parts, p, log_c, num_states, edges, shown):
    """ℓ̂(seen, k) and ℓ̂(not seen, k) of every class given by its unnormalised ``parts``
    (4, C), into ``shown`` (C, 2) (-1 for a non-finite angle): :func:`.tracked._class_labels`
    row by row (the normalisation, then :func:`.tom._predicted_labels` and the readout's
    polar angle and sector, ``edges`` the sectors' upper edges). A class whose ``b_k`` part
    is negative (never a belief's) is a copy of the earlier class ``parts[1, c]``: its labels
    are copied, not computed again (the same inputs give the same labels)."""
    log_s = math.log(num_states)
    lines = np.empty((2, 4))  # cos and sin of the edges 22.5, 67.5, 112.5 and 157.5 degrees
    for a in range(4):
        lines[0, a] = math.cos(edges[a] * (math.pi / 180.0))
        lines[1, a] = math.sin(edges[a] * (math.pi / 180.0))
    xw = np.zeros(2)  # w ln w of the outcomes' weights p and 1 - p (0 ln 0 = 1 ln 1 = 0)
    for a, w in enumerate((p, 1.0 - p)):
        xw[a] = w * math.log(w) if w > 0 else 0.0
    for c in range(parts.shape[1]):
        if parts[0, c] < 0.0:  # a copy of the earlier class parts[1, c]
            source = int(parts[1, c])
            shown[c, 0], shown[c, 1] = shown[source, 0], shown[source, 1]
            continue
        total = parts[0, c] + parts[1, c] + parts[3, c]
        log_total = math.log(total)
        b_k, rest, b_a = parts[0, c] / total, parts[1, c] / total, parts[3, c] / total
        rest_b = parts[2, c] / total - rest * log_total
        xl_k = b_k * math.log(b_k) if b_k > 0 else 0.0
        xl_a = b_a * math.log(b_a) if b_a > 0 else 0.0
        sum_b = rest_b + xl_k
        p_seen = p * b_k + (1.0 - p) * rest
        p_unseen = (1.0 - p) * b_k + p * rest + b_a
        expected = p_seen * log_c[0] + p_unseen * log_c[1]
        for o in range(2):
            w_k, w_r, w_a, z = (p, 1.0 - p, 0.0, p_seen) if o == 0 else (1.0 - p, p, 1.0, p_unseen)
            if z > 0:
                log_b = w_k * xl_k + w_r * rest_b + w_a * xl_a
                log_w = (b_k * xw[o] + rest * xw[1 - o]) + b_a * 0.0
                h = math.log(z) - (log_b + log_w) / z
            else:  # an outcome the belief calls impossible leaves it unchanged
                h = -(sum_b + xl_a)
            arousal = 2.0 * h / log_s - 1.0
            valence = log_c[o] - expected
            # the sector by the side of each edge's line (4 lines, 8 edges), unless the point
            # is within 1e-10 of a line or of the origin: then atan2, as emotion.polar
            size = abs(valence) + abs(arousal)
            label, near = 0, not size > 1e-11 or not size < np.inf
            for a in range(4):
                side = arousal * lines[0, a] - valence * lines[1, a]
                near = near or abs(side) <= 1e-10 * size
                label += 1 if side > 0.0 else (0 if arousal >= 0.0 else 2)
            if near:
                radius = math.hypot(valence, arousal)
                angle = math.atan2(arousal, valence) * _RAD_TO_DEG
                # numpy's mod 360 (fmod is the identity on atan2's range), then polar's rule
                turned = angle + 360.0 if angle < 0.0 else angle
                if turned >= 360.0 or radius < _ORIGIN_RADIUS:
                    turned = 0.0
                if not math.isfinite(turned):
                    shown[c, o] = -1
                    continue
                label = 0
                for edge in edges:
                    label += edge <= turned
            shown[c, o] = label % edges.shape[0]


@kernel
def label_terms(rows, k, labels, inverse, unseen, lo, length, base, vkey, offsets, shown,
                tables, q, q_present, p, eps, num_labels, n, absent, log_terms, log_u,
                accuracy, entry_node):  # fmt: skip
    """Each label's log display terms, miss-all and x = k, into ``log_terms`` (4, m) (o = 0,
    then 1, each class), and x = u at each record entry off k into ``log_u`` (2, E) (entry
    ``sum of earlier lengths + position``); its empathic accuracy, into ``accuracy`` (m,);
    and each entry's node, into ``entry_node`` (E,) (:func:`row_evidence` then reads the
    record beside its terms, not in the visit table).

    ``tables`` (8, g) holds per observer row the log display terms of a match and a miss,
    then the same with ln η, then their exps (:func:`.tracked._display_tables`); ``q``
    (g, S) the priors, ``q_present`` (g,) their present mass."""
    entry = 0
    values = np.zeros((2, 3))  # display terms of miss-all, x = k and of x = u (for q_u)
    longest = 0
    for i in range(rows.shape[0]):
        longest = max(longest, unseen[i])
    cache, cached_eps = np.full((longest + 1, longest + 2, 2), np.nan), np.nan
    for i in range(rows.shape[0]):
        r, kk, label, g = rows[i], k[i], labels[i], unseen[i]
        at = offsets[inverse[i]]
        e_r = eps[r]
        for o in range(2):
            miss = 1 if shown[at, o] != label else 0
            log_terms[2 * o, i] = tables[miss, r]
            values[o, 0] = tables[4 + miss, r]
            matches = 0
            for d in range(g + 1):
                matches += shown[at + 1 + d, o] == label
            if g == 0:  # ε / K + (1 - ε) 1(match) is the table's (the same two sums)
                log_terms[2 * o + 1, i] = tables[1 - matches, r]
                values[o, 1] = tables[5 - matches, r]
            else:  # a cache of the logs and exps per (g, matches), for the current ε
                if e_r != cached_eps:
                    cache[:, :, 0], cached_eps = np.nan, e_r
                if not cache[g, matches, 0] == cache[g, matches, 0]:
                    log_k = math.log(e_r / num_labels + (1.0 - e_r) * matches / (g + 1.0))
                    cache[g, matches, 0], cache[g, matches, 1] = log_k, math.exp(log_k)
                log_terms[2 * o + 1, i] = cache[g, matches, 0]
                values[o, 1] = cache[g, matches, 1]
        q_k = q[r, kk]
        q_visited, at_visited = 0.0, 0.0
        for e in range(length[i]):
            v = vkey[lo[i] + e] - base[i]
            entry_node[entry + e] = v
            if v != kk:
                for o in range(2):
                    miss = 1 if shown[at + 2 + g + e, o] != label else 0
                    log_u[o, entry + e] = tables[2 + miss, r]
                    values[o, 2] = tables[6 + miss, r]
                q_u = q[r, v]
                q_visited += q_u
                at_visited += q_u * ((1.0 - p) * values[0, 2] + p * values[1, 2])
        entry += length[i]
        q_other = q_present[r] - q_k - q_visited
        elsewhere = (1.0 - p) * values[0, 0] + p * values[1, 0]
        accuracy[i] = (
            q_k * (p * values[0, 1] + (1.0 - p) * values[1, 1])
            + at_visited
            + max(q_other, 0.0) * elsewhere
            + (q[r, n] if absent else 0.0) * values[1, 0]
        )


@kernel
def row_evidence(rows, k, length, entry_node, log_terms, log_u, num_rows, n, log_p, log_miss,
                 cell_row, cell_node, extra, absent_extra):  # fmt: skip
    """Equation (4) of the labels, one observer row at a time: per (row, k) key the labels'
    log terms summed per outcome, and per (row, node) cell the sum over its keys of each
    key's value there less its value at any other present node; writes the cells and their
    sums (returns how many) and each row's "absent" sum ``absent_extra`` (g,), as the end of
    :func:`.tracked.read_tracked_numpy`. ``entry_node`` (E,) holds the records' nodes, entry
    by entry (:func:`label_terms`)."""
    m = rows.shape[0]
    start = np.zeros(num_rows + 1, np.int64)  # the labels by row (a counting sort)
    entry = np.zeros(m, np.int64)
    ordered = True
    for i in range(m):
        start[rows[i] + 1] += 1
        ordered = ordered and (i == 0 or rows[i - 1] <= rows[i])
    for i in range(1, m):
        entry[i] = entry[i - 1] + length[i - 1]
    for r in range(num_rows):
        start[r + 1] += start[r]
    order, fill = np.arange(m), start[:-1].copy()
    for i in range(0 if ordered else m):  # labels by row already: the identity
        order[fill[rows[i]]] = i
        fill[rows[i]] += 1
    key_first = np.full(n, -1, np.int64)  # per row: each key's labels, chained
    chain = np.full(m, -1, np.int64)
    keys = np.empty(n, np.int64)
    dev = np.zeros((2, n))
    touched = np.zeros(n, np.int64)
    nodes = np.empty(n, np.int64)
    row_extra = np.zeros(n)
    row_on = np.zeros(n, np.int64)
    row_nodes = np.empty(n, np.int64)
    cells = 0
    for r in range(num_rows):
        num_keys, num_row_nodes = 0, 0
        for j in range(start[r + 1] - 1, start[r] - 1, -1):  # chained in label order
            i = order[j]
            if key_first[k[i]] < 0:
                keys[num_keys] = k[i]
                num_keys += 1
            chain[i] = key_first[k[i]]
            key_first[k[i]] = i
        for a in range(num_keys - 1, -1, -1):
            kk = keys[a]
            base0, base1, num_nodes = 0.0, 0.0, 1
            nodes[0], touched[kk] = kk, 1  # the key's node first, then its senders'
            i = key_first[kk]
            while i >= 0:
                base0 += log_terms[0, i]
                base1 += log_terms[2, i]
                dev[0, kk] += log_terms[1, i] - log_terms[0, i]
                dev[1, kk] += log_terms[3, i] - log_terms[2, i]
                for e in range(entry[i], entry[i] + length[i]):
                    v = entry_node[e]
                    if v != kk:  # appended unless there, without a branch
                        nodes[num_nodes] = v
                        num_nodes += 1 - touched[v]
                        touched[v] = 1
                        dev[0, v] += log_u[0, e] - log_terms[0, i]
                        dev[1, v] += log_u[1, e] - log_terms[2, i]
                i = chain[i]
            key_first[kk] = -1
            x, y = log_miss + base0, log_p + base1  # the key's value at any other node
            generic = x + _LN2 if x == y else max(x, y) + math.log1p(math.exp(-abs(x - y)))
            # a cell's value less the generic one, as one logaddexp: the outcomes' weights
            # at k (p, 1 - p) and elsewhere (1 - p, p) with the key's sums, less generic
            at_k0, at_k1 = log_p + base0 - generic, log_miss + base1 - generic
            off_k0, off_k1 = log_miss + base0 - generic, log_p + base1 - generic
            for b in range(num_nodes):
                v = nodes[b]
                x = (at_k0 if v == kk else off_k0) + dev[0, v]
                y = (at_k1 if v == kk else off_k1) + dev[1, v]
                value = x + _LN2 if x == y else max(x, y) + math.log1p(math.exp(-abs(x - y)))
                row_nodes[num_row_nodes] = v  # appended unless there, without a branch
                num_row_nodes += 1 - row_on[v]
                row_on[v] = 1
                row_extra[v] += value
                dev[0, v], dev[1, v], touched[v] = 0.0, 0.0, 0
            absent_extra[r] += base1 - generic
        for b in range(num_row_nodes):
            v = row_nodes[b]
            cell_row[cells], cell_node[cells], extra[cells] = r, v, row_extra[v]
            cells += 1
            row_extra[v], row_on[v] = 0.0, 0
    return cells


@kernel
def merge_visits(key, count, last, new, t, out):
    """The visit table (its rows ``key``, ``count``, ``last``, (v,) each) with one more
    visit, seen at step t, at each of the sorted distinct keys ``new``, into the first
    columns of ``out`` (3, v + len(new)): one merge pass; returns how many it filled."""
    v = key.shape[0]
    i, w = 0, 0
    for j in range(new.shape[0]):
        while i < v and key[i] < new[j]:
            out[0, w], out[1, w], out[2, w] = key[i], count[i], last[i]
            i += 1
            w += 1
        if i < v and key[i] == new[j]:
            out[0, w], out[1, w], out[2, w] = new[j], count[i] + 1, t
            i += 1
        else:
            out[0, w], out[1, w], out[2, w] = new[j], 1, t
        w += 1
    while i < v:
        out[0, w], out[1, w], out[2, w] = key[i], count[i], last[i]
        i += 1
        w += 1
    return w
