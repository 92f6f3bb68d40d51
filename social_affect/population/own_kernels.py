"""Fused row-by-row kernels of a group's own inference and readout (:mod:`.inference`).

The numpy path makes about a dozen passes over the (g, S) beliefs per step: the likelihood
product, the own node's entry, the "absent" column, the row sums, the division, and four
passes of the entropy. These kernels make two, one row at a time:

* :func:`evidence_rows`: ``posterior = q * P(o_t | n_t, x)`` (not normalised), and, from the
  same pass over the priors, ``P(visible | n_t, q) = (1 - p)(Σ_{x<N} q_x - q_{n_t}) + p q_{n_t}``
  (the outcome's predictive probability: the readout's EU and the surprise F_t use it);
* :func:`normalise_entropy_rows`: each row divided by its sum, and its entropy
  ``H = -Σ_x q_x ln max(q_x, tiny)``, whose terms are ``x ln x`` for normal x and 0 at x = 0.

And one over agents, :func:`polar_label_rows`: radius, angle and label of each point, as
:func:`social_affect.emotion.polar` and :func:`social_affect.emotion.label_index` give them.

Each kernel's ``.py_func`` is the same loop in plain Python; the numpy functions of
:mod:`.inference` and :mod:`social_affect.emotion` are the references the tests compare
with (sums run left to right here, pairwise in numpy: the last bit may differ).
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel

_TINY = float(np.finfo(float).tiny)


@kernel
def evidence_rows(q, at, vis, p, num_nodes, absent, posterior, p_visible):  # pragma: no cover
    """Fill ``posterior`` (g, S) with the unnormalised own posterior and ``p_visible`` (g,).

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
    p_visible : np.ndarray, shape (g,), float64
        Output: ``P(visible | n_t, q)``.
    """
    g, size = q.shape
    for i in range(g):
        node = at[i]
        if vis[i]:
            other, here = 1.0 - p, p
        else:
            other, here = p, 1.0 - p
        present = 0.0
        for x in range(size):
            posterior[i, x] = q[i, x] * other
        for x in range(num_nodes):
            present += q[i, x]
        q_at = q[i, node]
        posterior[i, node] = q_at * here
        if absent:
            posterior[i, num_nodes] = 0.0 if vis[i] else q[i, num_nodes]
        p_visible[i] = (1.0 - p) * (present - q_at) + p * q_at


@kernel
def normalise_entropy_rows(posterior, entropy):  # pragma: no cover
    """Normalise each row of ``posterior`` (g, S) in place and write its entropy (g,).

    Returns the first row whose sum is not > 0 (left unnormalised, with the rows after it),
    or -1 when every row was normalised.
    """
    g, size = posterior.shape
    for i in range(g):
        total = 0.0
        for x in range(size):
            total += posterior[i, x]
        if not total > 0.0:
            return i
        h = 0.0
        last, last_log = -1.0, 0.0  # a row repeats few values: one log for each run
        for x in range(size):
            value = posterior[i, x] / total
            posterior[i, x] = value
            if value != last:
                last, last_log = value, math.log(max(value, _TINY))
            h -= value * last_log
        entropy[i] = h
    return -1


@kernel
def polar_label_rows(valence, arousal, edges, origin, radius, angle, label):  # pragma: no cover
    """Radius ``hypot(V, A)``, angle ``atan2(A, V)`` in degrees mod 360 (0 at the origin,
    ``radius < origin``, and where the mod rounds to 360) and the label: the number of
    sector ``edges`` (increasing) at or below the angle, mod the number of labels."""
    num_labels = edges.shape[0]
    to_degrees = 180.0 / math.pi
    for i in range(valence.shape[0]):
        v, a = valence[i], arousal[i]
        r = math.hypot(v, a)
        degrees = math.atan2(a, v) * to_degrees
        # numpy's mod 360 of |degrees| <= 180: fmod is exact (the value itself), plus 360
        # when negative, +0 for -0
        theta = degrees
        if theta < 0.0:
            theta += 360.0
        elif theta == 0.0:
            theta = 0.0  # +0, as numpy's mod gives for -0
        if theta >= 360.0 or r < origin:
            theta = 0.0
        k = 0
        while k < num_labels and edges[k] <= theta:
            k += 1
        radius[i] = r
        angle[i] = theta
        label[i] = k % num_labels


@kernel
def entropy_rows_kernel(q, entropy):  # pragma: no cover
    """``entropy[i] = -Σ_x q[i, x] ln max(q[i, x], tiny)`` of each row of ``q`` (g, S)."""
    g, size = q.shape
    for i in range(g):
        h = 0.0
        last, last_log = -1.0, 0.0
        for x in range(size):
            value = q[i, x]
            if value != last:
                last, last_log = value, math.log(max(value, _TINY))
            h -= value * last_log
        entropy[i] = h


def polar_labels(valence: np.ndarray, arousal: np.ndarray) -> tuple[np.ndarray, ...]:
    """Radius, angle (degrees) and label index of each point (b,), in one pass: what
    :func:`social_affect.emotion.polar` and :func:`social_affect.emotion.label_index` of its
    angle give."""
    from ..emotion import ORIGIN_RADIUS, SECTOR_UPPER_EDGES_DEG

    valence = np.ascontiguousarray(valence, dtype=np.float64)
    arousal = np.ascontiguousarray(arousal, dtype=np.float64)
    radius, angle = np.empty(valence.shape[0]), np.empty(valence.shape[0])
    label = np.empty(valence.shape[0], dtype=np.int64)
    edges = np.ascontiguousarray(SECTOR_UPPER_EDGES_DEG, dtype=np.float64)
    polar_label_rows(valence, arousal, edges, float(ORIGIN_RADIUS), radius, angle, label)
    return radius, angle, label
