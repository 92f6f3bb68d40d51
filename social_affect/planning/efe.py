"""The reference evaluator: expected free energy of every enumerated policy.

``G`` is expected free energy (lower is better); ``q_pi = softmax(-gamma G + ln E)``, always.
Per predicted step, ``G`` adds ``-(information gain) - (expected utility)``, where the
information gain is the mutual information between the joint hidden state and the joint
outcome of all modalities (as in pymdp 0.0.7's ``spm_MDP_G``) and the expected utility is
``sum_m E_{Q(o_m)}[ln P(o_m | C)]``. Rollouts are "vanilla": beliefs are pushed through B
without updating on imagined outcomes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..emotion import entropy
from ..inference import joint_distribution
from ..model import GenerativeModel
from ..validation import require_int


def _joint_outcome_likelihood(a_fulls: Sequence[np.ndarray]) -> np.ndarray:
    """``P(o_1, ..., o_M | s)`` flattened: shape ``(prod O_m, prod S_f)``."""
    num_joint_states = int(np.prod(a_fulls[0].shape[1:])) if a_fulls else 1
    joint = np.ones((1, num_joint_states))
    for a in a_fulls:
        flat = a.reshape(a.shape[0], -1)
        joint = (joint[:, None, :] * flat[None, :, :]).reshape(-1, num_joint_states)
    return joint


@dataclass(frozen=True)
class EfeTables:
    """Per-joint-state ingredients of the one-step EFE, precomputed once per model.

    Attributes
    ----------
    likelihood : np.ndarray, shape (O, X)
        Joint outcome likelihood ``P(o | x)`` over ``O = prod O_m`` outcomes and ``X``
        joint states (C order over the factors).
    outcome_entropy : np.ndarray, shape (X,)
        ``H[P(o | x)]``.
    utility : np.ndarray, shape (X,)
        ``sum_m sum_o A_m[o | x] ln P(o | C_m)``.
    """

    likelihood: np.ndarray
    outcome_entropy: np.ndarray
    utility: np.ndarray

    def step_efe(self, qx: np.ndarray) -> np.ndarray:
        """One-step EFE ``-I(s; o) - EU`` of predicted joint states ``qx``, shape (K, X) → (K,)."""
        qo = qx @ self.likelihood.T
        information_gain = entropy(qo) - qx @ self.outcome_entropy
        return -information_gain - qx @ self.utility


def _utility_per_state(model: GenerativeModel) -> np.ndarray:
    total = np.zeros(model.num_states)
    for a_full, log_c in zip(model.A_full, model.log_C, strict=True):
        total = total + np.tensordot(log_c, a_full, axes=([0], [0]))
    return total


@lru_cache(maxsize=64)
def efe_tables(model: GenerativeModel) -> EfeTables:
    """The :class:`EfeTables` of a model over all its modalities (cached per model object)."""
    likelihood = _joint_outcome_likelihood(model.A_full)
    return EfeTables(
        likelihood=likelihood,
        outcome_entropy=entropy(likelihood.T),
        utility=_utility_per_state(model).ravel(),
    )


def enumerate_policies(num_controls: Sequence[int], horizon: int) -> np.ndarray:
    """Every action sequence of length ``horizon``.

    Returns
    -------
    np.ndarray, shape (P, horizon, F), int64
        ``P = prod(num_controls) ** horizon`` policies in itertools.product order over
        ``(step 0: factor 0, factor 1, ..., step 1: factor 0, ...)`` — pymdp's order.
    """
    horizon = require_int("horizon", horizon, 1)
    sizes = list(num_controls) * horizon
    grid = np.indices(sizes).reshape(len(sizes), -1).T
    return grid.reshape(-1, horizon, len(num_controls)).astype(np.int64)


def _check_qs(model: GenerativeModel, qs: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
    qs = tuple(np.asarray(q, dtype=float) for q in qs)
    if len(qs) != len(model.B) or any(
        q.shape != (s,) for q, s in zip(qs, model.num_states, strict=True)
    ):
        raise ValueError(
            f"qs must hold one marginal per factor with shapes {model.num_states}, got "
            f"{[q.shape for q in qs]}"
        )
    return qs


def expected_free_energy(
    model: GenerativeModel, qs: Sequence[np.ndarray], policies: np.ndarray
) -> np.ndarray:
    """Expected free energy of every policy, by enumeration (the reference evaluator).

    Parameters
    ----------
    model : GenerativeModel
    qs : sequence of np.ndarray
        Current posterior, ``qs[f]`` of shape ``(S_f,)``.
    policies : np.ndarray, shape (P, H, F), int
        Control index per policy, step and factor.

    Returns
    -------
    G : np.ndarray, shape (P,)
        Sum over the H predicted steps of ``-information gain - expected utility``.
    """
    qs = _check_qs(model, qs)
    policies = np.asarray(policies)
    if policies.ndim != 3 or policies.shape[2] != len(model.B):
        raise ValueError(f"policies must have shape (P, H, {len(model.B)}), got {policies.shape}")
    num_policies, horizon, _ = policies.shape
    predicted = [np.broadcast_to(q, (num_policies, q.size)) for q in qs]
    rows = []
    for tau in range(horizon):
        predicted = [
            np.einsum("jip,pi->pj", b[:, :, policies[:, tau, f]], q)
            for f, (b, q) in enumerate(zip(model.B, predicted, strict=True))
        ]
        rows.append(np.concatenate(predicted, axis=1))
    stacked = np.concatenate(rows, axis=0)  # (H * P, sum S_f), step-major
    # Many policies share predicted beliefs (e.g. all "stay" variants): evaluate each once.
    unique, inverse = np.unique(stacked, axis=0, return_inverse=True)
    split = np.cumsum(model.num_states)[:-1]
    unique_joint = np.stack([joint_distribution(np.split(row, split)).ravel() for row in unique])
    terms = efe_tables(model).step_efe(unique_joint)
    return terms[inverse.ravel()].reshape(horizon, num_policies).sum(axis=0)


def policy_posterior(G: np.ndarray, gamma: float, E: np.ndarray | None = None) -> np.ndarray:
    """``q_pi = softmax(-gamma G + ln E)``; E uniform when None. Shape (P,) → (P,)."""
    logits = -float(gamma) * np.asarray(G, dtype=float)
    if E is not None:
        E = np.asarray(E, dtype=float)
        if E.shape != logits.shape or (E < 0).any() or not E.sum() > 0:
            raise ValueError(f"E must be a non-negative vector of shape {logits.shape}")
        with np.errstate(divide="ignore"):
            logits = logits + np.log(E)
    weights = np.exp(logits - logits.max())
    return weights / weights.sum()


def first_action_marginals(
    q_pi: np.ndarray, policies: np.ndarray, num_controls: Sequence[int]
) -> tuple[np.ndarray, ...]:
    """Marginal probability of each factor's first action, ``(U_f,)`` per factor."""
    return tuple(
        np.bincount(policies[:, 0, f], weights=q_pi, minlength=u)
        for f, u in enumerate(num_controls)
    )
