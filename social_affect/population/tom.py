"""Batched theory of mind: equations (1)-(3) of :mod:`social_affect.social`, for a group.

A seen label's likelihood (:func:`social_affect.social.tom_label_likelihood`) takes three
values (x = k, x another node, absent), and the stand-in's reweighted entropy ``H(b')``
follows in O(1) per label from per-observer sums (``sum b ln b`` over present states, the
present mass, ``b_absent``) and ``b_k``: ToM costs O(m + g S) for m seen labels.
"""

from __future__ import annotations

import numpy as np

from .. import emotion
from ..planning import Scratch
from ..social import NUM_LABELS
from .groups import Group
from .inference import _TINY, entropy_rows
from .seen import Pairs

# log-likelihood exponents beyond this are rescaled row by row before exp (e^600 * S stays
# far below the float64 maximum, and e^-600 far above its smallest normal number)
_SAFE_EXPONENT = 600.0
# a row whose largest mass is below e^-100 could lose every state to factors of e^-600
_TAME_ROW_MAX = float(np.exp(-100.0))
# a complement ``present - b_k`` that would lose more bits than this is summed from its terms
_CANCELLATION_BITS = 10


def read_labels(
    group: Group,
    q: np.ndarray,
    posterior: np.ndarray,
    pairs: Pairs,
    seen_label_prob: np.ndarray,
    scratch: Scratch,
) -> None:
    """:func:`theory_of_mind` on the labels ``pairs`` of one group.

    Writes each label's empathic accuracy at its position in ``seen_label_prob`` (m,).
    """
    prob = seen_label_prob if pairs.index is None else np.empty(pairs.size)
    theory_of_mind(group, q, posterior, pairs.rows, pairs.nodes, pairs.labels, prob, scratch)
    if pairs.index is not None:
        seen_label_prob[pairs.index] = prob


def theory_of_mind(
    group: Group,
    q: np.ndarray,
    posterior: np.ndarray,
    r: np.ndarray,
    k: np.ndarray,
    shown: np.ndarray,
    prob: np.ndarray,
    scratch: Scratch,
) -> None:
    """Multiply every label's likelihood into ``posterior`` and write its empathic accuracy.

    Parameters
    ----------
    group : Group
    q : np.ndarray, shape (g, S)
        The priors (the stand-in b is the prior, or D with ``tom_standin = "prior"``).
    posterior : np.ndarray, shape (g, S)
        The prior times the own likelihood, updated in place (not normalised).
    r, k, shown : np.ndarray, shape (m,), int
        Each seen label's observer row in the group, the node where it was felt, the label.
    prob : np.ndarray, shape (m,)
        Receives ``P(ℓ | k) = sum_x b(x) P(ℓ | x, k)``.

    Notes
    -----
    ``P(ℓ | x, k)`` takes three values (x = k, another node, absent) set by the observer's ε
    and by whether ℓ matches ``ℓ̂(seen, k)`` and ``ℓ̂(not seen, k)`` (a code 0..3), and ℓ̂
    depends on (observer, k) only. So everything is computed once per distinct (observer, k)
    "key" and label, and the labels enter only as counts per (key, label): the O(m) work is
    a few integer passes. In log space each row's sum is ``E_r`` (the "elsewhere" logs of all
    its labels) at every present node, plus ``A`` at the nodes it saw labels at, and the
    absent logs at "absent"; ``E_r`` is common to the row and cancels in the normalisation,
    so only the keyed nodes and "absent" are multiplied.
    """
    g = q.shape[0]
    n = group.tables.num_states
    standin = np.where(group.standin_prior[:, None], group.D, q) if group.standin_prior.any() else q
    present = standin[:, :n].sum(axis=1)
    sum_blogb = -entropy_rows(standin[:, :n], scratch, "standin_log")
    b_absent = standin[:, n] if group.absent_state else np.zeros(g)
    unique_keys, inverse = _distinct_keys(r * n + k, g * n, scratch)
    r_u, k_u = np.divmod(unique_keys, n)
    b_k_u = standin[r_u, k_u]
    rest_u, rest_blogb_u = _complements(standin[:, :n], r_u, k_u, present, sum_blogb)
    seen_u, unseen_u = _predicted_labels(
        b_k_u,
        rest_u,
        rest_blogb_u,
        sum_blogb[r_u],
        b_absent[r_u],
        group.detection,
        group.log_c,
        group.num_states,
    )
    values = _label_likelihood_values(group.detection, group.tom_noise)
    labels = np.arange(NUM_LABELS)
    code = 2 * (labels == seen_u[:, None]) + (labels == unseen_u[:, None])  # (keys, K)
    cell_table = r_u[:, None] * 4 + code
    at_k, elsewhere, absent_value = (np.take(table, cell_table) for table in values)
    # empathic accuracy of every (key, label), then of every seen label
    accuracy = (
        b_k_u[:, None] * at_k + rest_u[:, None] * elsewhere + b_absent[r_u][:, None] * absent_value
    )
    cell = inverse * NUM_LABELS + shown
    np.take(accuracy.ravel(), cell, out=prob)
    # how many of each label were read at each key
    count = np.bincount(cell, minlength=unique_keys.size * NUM_LABELS).reshape(-1, NUM_LABELS)
    log_at_k, log_elsewhere, log_absent = (np.take(table, cell_table) for table in np.log(values))
    extra = (count * (log_at_k - log_elsewhere)).sum(axis=1)  # A at each key
    common = np.bincount(r_u, weights=(count * log_elsewhere).sum(axis=1), minlength=g)
    absent_extra = (
        np.bincount(r_u, weights=(count * log_absent).sum(axis=1), minlength=g) - common
        if group.absent_state
        else np.zeros(g)
    )
    _multiply_label_evidence(posterior, r_u, k_u, extra, absent_extra, n, group.absent_state)


def keep_support(posterior: np.ndarray, allowed: np.ndarray) -> None:
    """Hold at the smallest normal number every state of the normalised ``posterior`` that
    the labels took to 0 though the own evidence allowed it (``allowed``), in place.

    Labels never rule a state out (every ``P(ℓ | x, k) >= ε / K > 0``), but hundreds of them
    can put a state more than 745 nats down, where float64 holds 0; a later sighting there
    would then have "zero probability" (all nodes under a certain "absent", say). Held at
    2.2e-308 the state is 0 to every readout and planner, and a later observation can still
    revive it as in exact arithmetic. :func:`social_affect.social.reference_step` does the
    same. (Such a row sums to 1 within its ulp.)
    """
    lost = allowed & (posterior == 0.0)
    if lost.any():
        posterior[lost] = _TINY


def _complements(
    nodes: np.ndarray, r_u: np.ndarray, k_u: np.ndarray, present: np.ndarray, sum_blogb: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``R = sum_{x present, x != k} b(x)`` and ``sum_{x present, x != k} b ln b`` per key.

    By subtraction, ``R = present - b_k`` loses ``log2(present / R)`` bits: nothing is left
    when b is sure of k (``1 - 1e-17`` is 1 in float64, though the other nodes hold 1e-17),
    and a stand-in sure of k would then be read as if "not seen at k" left it sure of k. So
    where the subtraction would lose more than :data:`_CANCELLATION_BITS` bits (only at a
    row's most probable node, so at most one key per row) both sums are taken over their own
    terms. Elsewhere ``R >= present / 2`` and the subtraction is exact to an ulp or two.

    Parameters
    ----------
    nodes : np.ndarray, shape (g, N)
        The stand-ins over the present states.
    r_u, k_u : np.ndarray, shape (keys,), int
        Each key's row and node.
    present, sum_blogb : np.ndarray, shape (g,)
        Each row's present mass and ``sum b ln b`` over its present states.
    """
    b_k = nodes[r_u, k_u]
    rest = present[r_u] - b_k
    rest_blogb = sum_blogb[r_u] - _xlogx(b_k)
    lossy = np.flatnonzero(rest < present[r_u] * 2.0**-_CANCELLATION_BITS)
    if lossy.size:
        others = nodes[r_u[lossy]]  # a copy, one row per lossy key
        others[np.arange(lossy.size), k_u[lossy]] = 0.0
        rest[lossy] = others.sum(axis=1)
        rest_blogb[lossy] = _xlogx(others).sum(axis=1)
    return rest, rest_blogb


def _distinct_keys(
    key: np.ndarray, num_keys: int, scratch: Scratch
) -> tuple[np.ndarray, np.ndarray]:
    """The distinct values of ``key`` (m,) in ``0..num_keys - 1``, increasing, and the
    position of each key among them, found without sorting through a presence table."""
    present_keys = scratch.get("present_keys", (num_keys,), bool)
    present_keys[:] = False
    present_keys[key] = True
    unique_keys = np.flatnonzero(present_keys)
    position = scratch.get("key_position", (num_keys,), np.int64)
    position[unique_keys] = np.arange(unique_keys.size)
    return unique_keys, position[key]


def _label_likelihood_values(detection: float, tom_noise: np.ndarray) -> np.ndarray:
    """The likelihood's three values per (observer, code), from each observer's ε.

    Returns
    -------
    np.ndarray, shape (3, g * 4)
        Value at k / elsewhere / absent, at column ``observer * 4 + code``, where code is
        ``2 * (ℓ == ℓ̂(seen, k)) + (ℓ == ℓ̂(not seen, k))``.
    """
    p = detection
    eps = tom_noise[:, None]
    match, miss = 1.0 - eps + eps / NUM_LABELS, eps / NUM_LABELS
    m_seen = np.concatenate([miss, miss, match, match], axis=1)  # code 2 ms + mu
    m_unseen = np.concatenate([miss, match, miss, match], axis=1)
    return np.stack(
        [p * m_seen + (1.0 - p) * m_unseen, (1.0 - p) * m_seen + p * m_unseen, m_unseen]
    ).reshape(3, -1)


def _multiply_label_evidence(
    posterior: np.ndarray,
    r_u: np.ndarray,
    k_u: np.ndarray,
    extra: np.ndarray,
    absent_extra: np.ndarray,
    n: int,
    absent_state: bool,
) -> None:
    """Multiply ``exp(extra)`` in at each key (r_u, k_u) and ``exp(absent_extra)`` (g,) at
    "absent", in place.

    A row is multiplied as it is when every exponent is within :data:`_SAFE_EXPONENT` and
    its largest mass is at least :data:`_TAME_ROW_MAX` (then its largest mass stays above
    ``e^-700``: something survives). Any other row (tiny ε and many labels, or an own
    outcome that left only tiny masses) is multiplied in log space by :func:`_log_multiply`.
    (A row's largest mass can be that small after the own outcome: at p = 1, or when a
    sighting rules out an "absent" that held nearly all of it.)
    """
    g, num_states = posterior.shape
    wild = np.zeros(g, dtype=bool)
    wild[r_u[np.abs(extra) > _SAFE_EXPONENT]] = True
    wild |= np.abs(absent_extra) > _SAFE_EXPONENT
    wild |= posterior.max(axis=1) < _TAME_ROW_MAX
    if not wild.any():
        posterior.ravel()[r_u * num_states + k_u] *= np.exp(extra)
        if absent_state:
            posterior[:, n] *= np.exp(absent_extra)
        return
    rows = np.flatnonzero(wild)
    log_tom = np.zeros((rows.size, num_states))
    if absent_state:
        log_tom[:, n] = absent_extra[rows]
    where = np.flatnonzero(wild[r_u])
    log_tom[np.searchsorted(rows, r_u[where]), k_u[where]] = extra[where]
    posterior[rows] = _log_multiply(posterior[rows], log_tom)
    tame = np.flatnonzero(~wild[r_u])
    posterior.ravel()[r_u[tame] * num_states + k_u[tame]] *= np.exp(extra[tame])
    if absent_state:
        calm = ~wild
        posterior[calm, n] *= np.exp(absent_extra[calm])


def _log_multiply(posterior: np.ndarray, log_factor: np.ndarray) -> np.ndarray:
    """``posterior * exp(log_factor)`` (K, S) up to a constant per row, in log space.

    Each row is shifted by its largest ``ln posterior + log_factor`` over the states its
    posterior allows (> 0): a state the own outcome ruled out (log -inf) never sets the
    shift, so a huge factor there (many labels saying "absent" to an agent that sees the
    object) cannot push every allowed state below the float64 range. A row with no allowed
    state stays 0 (its observation is impossible: :func:`.inference.normalise` says so).
    """
    with np.errstate(divide="ignore"):
        log_post = np.log(posterior)
    log_post += log_factor
    top = log_post.max(axis=1, keepdims=True)
    np.copyto(top, 0.0, where=~np.isfinite(top))
    log_post -= top
    return np.exp(log_post)


def _xlogx(x: np.ndarray) -> np.ndarray:
    """``x ln x`` with ``0 ln 0 = 0``."""
    x = np.asarray(x, dtype=float)
    return x * np.log(x, out=np.zeros_like(x), where=x > 0)


def _predicted_labels(
    b_k: np.ndarray,
    rest: np.ndarray,
    rest_blogb: np.ndarray,
    sum_blogb: np.ndarray,
    b_absent: np.ndarray,
    detection: float,
    log_c: np.ndarray,
    num_states: int,
) -> tuple[np.ndarray, np.ndarray]:
    """ℓ̂(seen, k) and ℓ̂(not seen, k) for every seen label, from per-observer sums.

    For an outcome whose likelihood is ``w_k`` at x = k, ``w_r`` at the other nodes and
    ``w_a`` at "absent", ``b' = b w / Z`` with ``Z = w_k b_k + w_r R + w_a b_a``,
    ``R`` the present mass off k (``rest``), and

        H(b') = ln Z - (sum_x b w ln b + sum_x b w ln w) / Z,

    where ``sum b w ln b = w_k b_k ln b_k + w_r rest_blogb + w_a b_a ln b_a`` (``rest_blogb``
    the sum of ``b ln b`` over the present states off k) and
    ``sum b w ln w = b_k w_k ln w_k + R w_r ln w_r + b_a w_a ln w_a``. ``rest`` and
    ``rest_blogb`` come from :func:`_complements`, accurate however sure b is of k;
    ``sum_blogb`` is the sum over every present state.
    """
    p = detection
    p_seen = p * b_k + (1.0 - p) * rest  # P(seen | k, b); "absent" is never seen
    p_unseen = (1.0 - p) * b_k + p * rest + b_absent
    expected = p_seen * log_c[0] + p_unseen * log_c[1]
    xlogx_k, xlogx_absent = _xlogx(b_k), _xlogx(b_absent)
    prior_entropy = -(sum_blogb + xlogx_absent)
    labels = []
    for outcome, (w_k, w_r, w_a), z in (
        (0, (p, 1.0 - p, 0.0), p_seen),
        (1, (1.0 - p, p, 1.0), p_unseen),
    ):
        weighted_log_b = w_k * xlogx_k + w_r * rest_blogb + w_a * xlogx_absent
        weighted_log_w = (
            b_k * _xlogx(np.float64(w_k)) + rest * _xlogx(np.float64(w_r))
        ) + b_absent * _xlogx(np.float64(w_a))
        with np.errstate(divide="ignore", invalid="ignore"):
            h = np.log(z) - (weighted_log_b + weighted_log_w) / z
        # an outcome the stand-in calls impossible leaves b unchanged (see social.py)
        h = np.where(z > 0, h, prior_entropy)
        arousal = emotion.arousal(h, num_states)
        _, angle = emotion.polar(log_c[outcome] - expected, arousal)
        labels.append(emotion.label_index(angle))
    return labels[0], labels[1]
