"""A group's exact inference on its own observation, and its own emotion readout.

Location is observed exactly, so the object posterior is ``prior * P(o_t | n_t, x)``
normalised, where the likelihood is p / 1 - p / 0 (or 1 - p / p / 1) at x = n_t, at the
other nodes and at "absent". The readout is that of :func:`social_affect.agent.agent_step`:
U and EU under the prior, arousal from the posterior's entropy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import emotion
from ..planning import Scratch
from . import own_kernels
from .groups import Group

_TINY = np.finfo(float).tiny


def entropy_rows(q: np.ndarray, scratch: Scratch, name: str = "log_q") -> np.ndarray:
    """:func:`social_affect.emotion.entropy` of each row in four passes.

    ``x ln max(x, tiny)`` is ``x ln x`` for every normal x and 0 at x = 0 (and within 1e-305
    of it for subnormal x). ``name`` is the scratch array used.

    Parameters
    ----------
    q : np.ndarray, shape (g, S)

    Returns
    -------
    np.ndarray, shape (g,)
    """
    log_q = np.maximum(q, _TINY, out=scratch.get(name, q.shape))
    np.log(log_q, out=log_q)
    log_q *= q
    return -log_q.sum(axis=1)


def own_evidence(group: Group, q: np.ndarray, at: np.ndarray, vis: np.ndarray) -> np.ndarray:
    """The priors times the likelihood of each agent's own outcome (not normalised).

    Parameters
    ----------
    group : Group
    q : np.ndarray, shape (g, S)
        The priors.
    at : np.ndarray, shape (g,), int
        Each agent's node.
    vis : np.ndarray, shape (g,), bool
        Each agent's own visibility outcome.

    Returns
    -------
    np.ndarray, shape (g, S)
        A fresh array.
    """
    p, n = group.detection, group.tables.num_states
    rows = np.arange(q.shape[0])
    posterior = q * np.where(vis, 1.0 - p, p)[:, None]
    posterior[rows, at] = q[rows, at] * np.where(vis, p, 1.0 - p)
    if group.absent_state:
        posterior[:, n] = np.where(vis, 0.0, q[:, n])
    return posterior


def own_evidence_fast(
    group: Group, q: np.ndarray, at: np.ndarray, vis: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`own_evidence` (a kernel) and ``P(visible | n_t, q)`` (g,).

    ``P(visible | n_t, q) = (1 - p)(Σ_{x<N} q_x - q_{n_t}) + p q_{n_t}`` is what
    :func:`own_readout` computes for EU and :func:`social_affect.temporal.visibility_surprise`
    for F_t, with the same operations (so the same bits).
    """
    q = np.ascontiguousarray(q, dtype=np.float64)
    p, n = float(group.detection), int(group.tables.num_states)
    posterior = np.empty_like(q)
    q_at = np.empty(q.shape[0])
    own_kernels.evidence_rows(
        q,
        np.ascontiguousarray(at, dtype=np.int64),
        np.ascontiguousarray(vis, dtype=np.bool_),
        p,
        n,
        bool(group.absent_state),
        posterior,
        q_at,
    )
    present = q[:, :n].sum(axis=1)
    return posterior, (1.0 - p) * (present - q_at) + p * q_at


def own_posterior_fast(
    group: Group,
    q: np.ndarray,
    at: np.ndarray,
    vis: np.ndarray,
    population: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`own_evidence_fast` then :func:`normalise_entropy`, in one kernel pass per row
    (:func:`~.own_kernels.own_posterior_rows`) for S <= 128 (else those two): the
    normalised posterior (g, S), fresh,
    ``P(visible | n_t, q)`` (g,) and the posterior's entropy (g,), with the same bits.

    ``population`` is (agents, nodes, visible): the group's agents and the population's
    nodes and outcomes, which name an impossible observation (the same ValueError as
    :func:`normalise`).
    """
    q = np.ascontiguousarray(q, dtype=np.float64)
    if q.shape[1] > own_kernels.BLOCK:  # numpy sums longer rows in halves: the two kernels
        agents, nodes, visible = population
        posterior, p_visible = own_evidence_fast(group, q, at, vis)
        return posterior, p_visible, normalise_entropy(posterior, agents, nodes, visible)
    p, n = float(group.detection), int(group.tables.num_states)
    g = q.shape[0]
    posterior = np.empty_like(q)
    q_at, present, entropy = np.empty(g), np.empty(g), np.empty(g)
    bad = own_kernels.own_posterior_rows(
        q,
        np.ascontiguousarray(at, dtype=np.int64),
        np.ascontiguousarray(vis, dtype=np.bool_),
        p,
        n,
        bool(group.absent_state),
        posterior,
        q_at,
        present,
        entropy,
    )
    if bad >= 0:
        agents, nodes, visible = population
        _zero_evidence(int(agents[bad]), nodes, visible)
    return posterior, (1.0 - p) * (present - q_at) + p * q_at, entropy


def normalise_entropy(
    posterior: np.ndarray, agents: np.ndarray, nodes: np.ndarray, visible: np.ndarray
) -> np.ndarray:
    """:func:`normalise` in place, and the entropy of each normalised row (g,), as
    :func:`entropy_rows` gives it (the division and the terms in one kernel pass).

    Raises the same ValueError as :func:`normalise`.
    """
    evidence = posterior.sum(axis=1)
    if not (evidence > 0).all():
        _zero_evidence(int(agents[np.flatnonzero(~(evidence > 0))[0]]), nodes, visible)
    terms = np.empty_like(posterior)
    own_kernels.divide_entropy_terms(posterior, evidence, terms)
    return -terms.sum(axis=1)


def entropy_fast(q: np.ndarray) -> np.ndarray:
    """:func:`entropy_rows` with the terms in one kernel pass; ``q`` (g, S) C-contiguous."""
    terms = np.empty_like(q)
    own_kernels.divide_entropy_terms(q.copy(), np.ones(q.shape[0]), terms)
    return -terms.sum(axis=1)


def readout_from(
    group: Group, p_visible: np.ndarray, vis: np.ndarray, entropy: np.ndarray
) -> OwnReadout:
    """:func:`own_readout` from ``P(visible | n_t, q)`` (g,) and the posterior's entropy (g,)."""
    log_c = group.log_c
    utility = np.where(vis, log_c[0], log_c[1])
    expected = p_visible * log_c[0] + (1.0 - p_visible) * log_c[1]
    return OwnReadout(
        utility=utility,
        expected_utility=expected,
        valence=utility - expected,
        entropy=entropy,
        arousal=emotion.arousal(entropy, group.num_states),
    )


def surprise_from(p_visible: np.ndarray, vis: np.ndarray) -> np.ndarray:
    """``F_t = -ln P(o_t | n_t, q)`` from ``P(visible | n_t, q)`` (g,), as
    :func:`social_affect.temporal.visibility_surprise` gives it (inf where impossible)."""
    with np.errstate(divide="ignore"):
        return -np.where(vis, np.log(p_visible), np.log1p(-p_visible))


def _zero_evidence(bad: int, nodes: np.ndarray, visible: np.ndarray) -> None:
    raise ValueError(
        f"agent {bad}: observation at node {int(nodes[bad])} (visible="
        f"{bool(visible[bad])}) has zero probability under its prior"
    )


def normalise(
    posterior: np.ndarray, agents: np.ndarray, nodes: np.ndarray, visible: np.ndarray
) -> None:
    """Normalise each row of ``posterior`` (g, S) in place.

    Raises
    ------
    ValueError
        Naming the first agent (of ``agents``, the group's) whose evidence is 0: its own
        observation (``nodes`` and ``visible`` are the population's, (b,)) is impossible
        under its prior.
    """
    evidence = posterior.sum(axis=1)
    if not (evidence > 0).all():
        _zero_evidence(int(agents[np.flatnonzero(~(evidence > 0))[0]]), nodes, visible)
    posterior /= evidence[:, None]


@dataclass(frozen=True, eq=False)
class OwnReadout:
    """The own emotion of a group's agents, before contagion; arrays of shape (g,).

    Attributes
    ----------
    utility, expected_utility : np.ndarray
        U and EU of the own visibility outcome under the prior.
    valence : np.ndarray
        ``U - EU``.
    entropy : np.ndarray
        H of the posterior (nats).
    arousal : np.ndarray
        The entropy rescaled to [-1, 1].
    """

    utility: np.ndarray
    expected_utility: np.ndarray
    valence: np.ndarray
    entropy: np.ndarray
    arousal: np.ndarray


def own_readout(
    group: Group,
    q: np.ndarray,
    posterior: np.ndarray,
    at: np.ndarray,
    vis: np.ndarray,
    scratch: Scratch,
) -> OwnReadout:
    """U and EU under the priors ``q`` (g, S), arousal from the ``posterior`` (g, S).

    ``at`` and ``vis`` (g,) are each agent's node and own visibility outcome.
    """
    n, p = group.tables.num_states, group.detection
    prior_present = q[:, :n].sum(axis=1)
    q_at = q[np.arange(q.shape[0]), at]
    p_visible = (1.0 - p) * (prior_present - q_at) + p * q_at
    return readout_from(group, p_visible, vis, entropy_rows(posterior, scratch))
