"""Fused row-by-row kernels of a group's own inference and readout (:mod:`.inference`).

The numpy path makes about a dozen passes over the (g, S) beliefs per step: the likelihood
product, the own node's entry, the "absent" column, the row sums, the division, and four
passes of the entropy. These kernels make two, one row at a time:

* :func:`evidence_rows`: ``posterior = q * P(o_t | n_t, x)`` (not normalised), and each
  prior at the agent's node, ``q_{n_t}``;
* :func:`divide_entropy_terms`: each row divided by its sum, and the entropy's terms
  ``x ln max(x, tiny)`` (``x ln x`` for normal x, 0 at x = 0).

The row sums (the evidence, the entropy ``H = -Σ_x x ln max(x, tiny)``, the prior's present
mass) stay numpy's ``sum(axis=1)``, one pass each: its pairwise order gives the numpy path's
bits, so a felt point exactly on a sector edge gets the same label.

Where a step reads no label with theory of mind (nothing between the evidence and the
normalisation), :func:`own_posterior_rows` does all of it in one pass per row, for rows of
at most :data:`BLOCK` states: the evidence, the three sums in numpy's own pairwise order
(one block of 8 accumulators; longer rows keep the two kernels and numpy's sums), the
division and the entropy's terms, computing each distinct value of a row once.

And one over agents, :func:`polar_label_rows`: from numpy's ``arctan2`` and ``hypot`` of each
point, its angle and label, as :func:`social_affect.emotion.polar` and
:func:`social_affect.emotion.label_index` give them (the same bits).

Each kernel's ``.py_func`` is the same loop in plain Python; the numpy functions of
:mod:`.inference` and :mod:`social_affect.emotion` are the references the tests compare
with.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel

_TINY = float(np.finfo(float).tiny)


@kernel
def evidence_rows(q, at, vis, p, num_nodes, absent, posterior, q_at):  # pragma: no cover
    """Fill ``posterior`` (g, S) with the unnormalised own posterior and ``q_at`` (g,) with
    each agent's prior at its node.

    Parameters
    ----------
    q : np.ndarray, shape (g, S), float64
        The priors.
    at : np.ndarray, shape (g,), int64
        Each agent's node n_t.
    vis : np.ndarray, shape (g,), bool
        Each agent's own outcome.
    p : float
        Detection probability.
    num_nodes : int
        N, the present states (the state N, when ``absent``, is "absent").
    absent : bool
    posterior : np.ndarray, shape (g, S), float64
        Output.
    q_at : np.ndarray, shape (g,), float64
        Output: ``q[i, at[i]]``.
    """
    g, size = q.shape
    for i in range(g):
        node = at[i]
        if vis[i]:
            other, here = 1.0 - p, p
        else:
            other, here = p, 1.0 - p
        for x in range(size):
            posterior[i, x] = q[i, x] * other
        q_at[i] = q[i, node]
        posterior[i, node] = q[i, node] * here
        if absent:
            posterior[i, num_nodes] = 0.0 if vis[i] else q[i, num_nodes]


@kernel
def divide_entropy_terms(posterior, evidence, terms):  # pragma: no cover
    """Divide each row of ``posterior`` (g, S) by its ``evidence`` (g,) in place (ones leave
    it as it is) and write ``x ln max(x, tiny)`` of every entry into ``terms`` (g, S).

    A row repeats few values (on the 10x10 benchmark grid, runs of equal entries are about 4
    long), so one division and one log serve each run.
    """
    g, size = posterior.shape
    for i in range(g):
        total = evidence[i]
        last, value, term = -1.0, 0.0, 0.0
        for x in range(size):
            raw = posterior[i, x]
            if raw != last:  # equal entries give equal quotients and terms
                last = raw
                value = raw / total
                term = value * math.log(max(value, _TINY))
            posterior[i, x] = value
            terms[i, x] = term


_LOG_TINY = math.log(_TINY)
BLOCK = 128
"""numpy's ``PW_BLOCKSIZE``: a row of at most this many entries is summed in one block."""
_CACHE = 8  # distinct values remembered per row


@kernel
def own_posterior_rows(
    q, at, vis, p, num_nodes, absent, posterior, q_at, present, entropy
):  # pragma: no cover
    """The whole own inference of a group in one pass per row, for rows of at most
    :data:`BLOCK` states: what :func:`evidence_rows`, the row sums of
    :func:`social_affect.population.inference.normalise_entropy` and
    :func:`divide_entropy_terms` give, with the same bits.

    Per row i: ``posterior[i]`` = the own evidence normalised, ``q_at[i] = q[i, n_t]``,
    ``present[i] = Σ_{x<N} q[i, x]`` and ``entropy[i] = -Σ_x x ln max(x, tiny)``. Each sum
    is numpy's pairwise summation of ``sum(axis=1)`` on a contiguous row of at most 128
    entries (0 plus, below 8 entries, a plain loop; else 8 accumulators over the multiples
    of 8, combined as ``((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))``, then the rest;
    ``numpy/_core/src/umath/loops_utils.h.src``), so it has numpy's bits. A row's entries
    repeat few values (prior x a likelihood that is the same off the agent's node; on the
    10x10 benchmark grid about 5 distinct values over 101 entries): the last :data:`_CACHE`
    distinct nonzero raw values of a row keep their quotient and term, so most entries cost
    a comparison, not a division and a log (equal nonzero floats have equal bits; a zero's
    sign is kept by computing it).

    Returns
    -------
    int
        The first row whose evidence is not > 0 (its posterior is left unnormalised), or -1.
    """
    g, size = q.shape
    terms = np.empty(size)
    cache_raw, cache_value, cache_term = np.empty(_CACHE), np.empty(_CACHE), np.empty(_CACHE)

    def pairwise(a, n):
        if n < 8:
            res = 0.0
            for k in range(n):
                res += a[k]
            return res
        r0, r1, r2, r3, r4, r5, r6, r7 = a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]
        k = 8
        while k < n - (n % 8):
            r0, r1, r2, r3 = r0 + a[k], r1 + a[k + 1], r2 + a[k + 2], r3 + a[k + 3]
            r4, r5, r6, r7 = r4 + a[k + 4], r5 + a[k + 5], r6 + a[k + 6], r7 + a[k + 7]
            k += 8
        res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        for j in range(k, n):
            res += a[j]
        return 0.0 + res

    bad = -1
    for i in range(g):
        row, out = q[i], posterior[i]
        node = at[i]
        other, here = (1.0 - p, p) if vis[i] else (p, 1.0 - p)
        for x in range(size):
            out[x] = row[x] * other
        q_at[i] = row[node]
        out[node] = row[node] * here
        if absent:
            out[num_nodes] = 0.0 if vis[i] else row[num_nodes]
        present[i] = pairwise(row, num_nodes)
        total = pairwise(out, size)
        if not total > 0.0:
            bad = i if bad < 0 else bad
            entropy[i] = np.nan
            continue
        filled, last, value, term = 0, np.nan, 0.0, 0.0  # last: the last nonzero raw value
        for x in range(size):
            raw = out[x]
            if raw == 0.0:  # computed, not remembered: -0 and +0 compare equal
                value = raw / total
                term = value * _LOG_TINY  # ln max(±0, tiny) = ln tiny
                last = np.nan  # value and term are the zero's now
            elif raw != last:  # a new run: a remembered value, or a division and a log
                hit = -1
                for c in range(min(filled, _CACHE)):
                    if cache_raw[c] == raw:
                        hit = c
                        break
                if hit >= 0:
                    value, term = cache_value[hit], cache_term[hit]
                else:
                    value = raw / total
                    term = value * math.log(max(value, _TINY))
                    slot = filled % _CACHE  # the oldest, once full
                    cache_raw[slot], cache_value[slot], cache_term[slot] = raw, value, term
                    filled += 1
                last = raw
            out[x] = value
            terms[x] = term
        entropy[i] = -pairwise(terms, size)
    return bad


@kernel
def polar_label_rows(atan, radius, edges, origin, angle, label):  # pragma: no cover
    """Angle in degrees mod 360 of each ``atan = atan2(A, V)`` (0 at the origin, ``radius <
    origin``, and where the mod rounds to 360) and its label: the number of sector ``edges``
    (increasing) at or below the angle, mod the number of labels."""
    num_labels = edges.shape[0]
    to_degrees = 180.0 / math.pi  # numpy's degrees: x * (180 / pi)
    for i in range(atan.shape[0]):
        # numpy's mod 360 of |degrees| <= 180: fmod is exact (the value itself), plus 360
        # when negative, +0 for -0
        theta = atan[i] * to_degrees
        if theta < 0.0:
            theta += 360.0
        elif theta == 0.0:
            theta = 0.0
        if theta >= 360.0 or radius[i] < origin:
            theta = 0.0
        k = 0
        while k < num_labels and edges[k] <= theta:
            k += 1
        angle[i] = theta
        label[i] = k % num_labels


def polar_labels(valence: np.ndarray, arousal: np.ndarray) -> tuple[np.ndarray, ...]:
    """Radius, angle (degrees) and label index of each point (b,), in one pass: what
    :func:`social_affect.emotion.polar` and :func:`social_affect.emotion.label_index` of its
    angle give."""
    from ..emotion import ORIGIN_RADIUS, SECTOR_UPPER_EDGES_DEG

    valence = np.ascontiguousarray(valence, dtype=np.float64)
    arousal = np.ascontiguousarray(arousal, dtype=np.float64)
    # numpy's hypot and arctan2 (their own SIMD loops, whose bits libm's need not match:
    # a point on a sector edge must get numpy's label)
    radius, atan = np.hypot(valence, arousal), np.arctan2(arousal, valence)
    angle = np.empty(valence.shape[0])
    label = np.empty(valence.shape[0], dtype=np.int64)
    edges = np.ascontiguousarray(SECTOR_UPPER_EDGES_DEG, dtype=np.float64)
    polar_label_rows(atan, radius, edges, float(ORIGIN_RADIUS), angle, label)
    return radius, angle, label
