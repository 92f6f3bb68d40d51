"""Expected free energy and the action distribution it implies.

``G`` is expected free energy (lower is better); ``q_pi = softmax(-gamma G + ln E)``, always.
Per predicted step, ``G`` adds ``-(information gain) - (expected utility)``, where the
information gain is the mutual information between the joint hidden state and the joint
outcome of all modalities (as in pymdp 0.0.7's ``spm_MDP_G``) and the expected utility is
``sum_m E_{Q(o_m)}[ln P(o_m | C)]``. Rollouts are "vanilla": beliefs are pushed through B
without updating on imagined outcomes.

Two evaluators give the same action distribution:

* :func:`expected_free_energy` enumerates every policy (the reference);
* :func:`recursive_log_marginals` is the exact backward recursion of DESIGN §4 for models
  whose one controllable factor is deterministic and known; :func:`recursion_blocker` says
  when it applies, and :func:`action_marginals` picks it automatically.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .emotion import entropy
from .inference import joint_distribution
from .model import GenerativeModel
from .validation import require_int, require_number

_ONE_HOT_TOLERANCE = 1e-12
PLANNERS = ("auto", "enumerate", "recursion")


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


# --- the exact recursion --------------------------------------------------------------------


def controllable_factor(model: GenerativeModel) -> int | None:
    """Index of the single factor with more than one control state, else None."""
    controllable = [f for f, u in enumerate(model.num_controls) if u > 1]
    return controllable[0] if len(controllable) == 1 else None


def recursion_blocker(
    model: GenerativeModel, qs: Sequence[np.ndarray], E: np.ndarray | None = None
) -> str | None:
    """Why the exact recursion cannot be used here, or None when it can (DESIGN §4).

    The recursion needs exactly one controllable factor, with deterministic transitions and
    a one-hot current belief; every other factor uncontrolled; and a uniform policy prior
    over the full set of action sequences.
    """
    blocker = _model_blocker(model)
    if blocker is not None:
        return blocker
    c = controllable_factor(model)
    if abs(float(np.max(qs[c])) - 1.0) > _ONE_HOT_TOLERANCE:
        return f"factor {c}'s current state is not known (its belief is not one-hot)"
    if E is not None and not np.allclose(E, np.ravel(E)[0]):
        return "the policy prior E is not uniform"
    return None


@lru_cache(maxsize=64)
def _model_blocker(model: GenerativeModel) -> str | None:
    c = controllable_factor(model)
    if c is None:
        return "the recursion needs exactly one factor with more than one control state"
    b = model.B[c]
    if not np.all((b == 0.0) | (b == 1.0)):
        return f"factor {c}'s transitions are not deterministic"
    return None


@dataclass(frozen=True)
class NodeTables:
    """EFE ingredients for a known state ``j`` of the controllable factor c.

    Only modalities that depend on some other factor carry information (given j, the rest
    are independent of the hidden states), so the mutual information is taken over those;
    expected utility sums over every modality.

    Attributes
    ----------
    factor : int
        The controllable factor c.
    likelihood : np.ndarray, shape (O', N, X')
        Joint likelihood of the informative modalities given (j, other states x').
    outcome_entropy : np.ndarray, shape (N, X')
    utility : np.ndarray, shape (N, X')
    next_state : np.ndarray, shape (N, U), int64
        ``next_state[i, u]``: where control u takes state i.
    transition_counts : np.ndarray, shape (N, N)
        ``T[i, j]``: number of controls that take i to j.
    static_others : bool
        True when every other factor's B is the identity, so their belief, and ``g``, is the
        same at every step of a rollout.
    """

    factor: int
    likelihood: np.ndarray
    outcome_entropy: np.ndarray
    utility: np.ndarray
    next_state: np.ndarray
    transition_counts: np.ndarray
    static_others: bool

    @property
    def num_states(self) -> int:
        """N, the number of states of the controllable factor."""
        return self.next_state.shape[0]

    def node_efe(self, q_other: np.ndarray) -> np.ndarray:
        """One-step EFE of standing at each j, for a batch of beliefs over the other factors.

        Parameters
        ----------
        q_other : np.ndarray, shape (K, X')
            Joint (product) belief over the other factors, C order.

        Returns
        -------
        np.ndarray, shape (K, N)
        """
        qo = np.einsum("ojx,kx->kjo", self.likelihood, q_other)
        information_gain = entropy(qo) - q_other @ self.outcome_entropy.T
        return -information_gain - q_other @ self.utility.T


@lru_cache(maxsize=64)
def node_tables(model: GenerativeModel) -> NodeTables:
    """The :class:`NodeTables` of a model with one controllable, deterministic factor."""
    c = controllable_factor(model)
    if c is None:
        raise ValueError("node tables need exactly one controllable factor")
    informative = [
        a for a, dep in zip(model.A_full, model.A_dependencies, strict=True) if dep != (c,)
    ]
    n = model.num_states[c]
    num_other_states = int(np.prod(model.num_states)) // n
    if informative:
        to_front = [np.moveaxis(a, 1 + c, 1) for a in informative]
        likelihood = _joint_outcome_likelihood([a.reshape(a.shape[0], -1) for a in to_front])
        likelihood = likelihood.reshape(likelihood.shape[0], n, num_other_states)
    else:  # every outcome depends on the known state alone: one certain "outcome", no info
        likelihood = np.ones((1, n, num_other_states))
    utility = np.moveaxis(_utility_per_state(model), c, 0).reshape(n, -1)
    next_state = np.argmax(model.B[c], axis=0)  # (N, U): deterministic, so the 1 is unique
    counts = np.zeros((n, n))
    np.add.at(counts, (np.repeat(np.arange(n), next_state.shape[1]), next_state.ravel()), 1.0)
    return NodeTables(
        factor=c,
        likelihood=likelihood,
        outcome_entropy=entropy(np.moveaxis(likelihood, 0, -1)),
        utility=utility,
        next_state=next_state.astype(np.int64),
        transition_counts=counts,
        static_others=all(
            b.shape[2] == 1 and np.array_equal(b[:, :, 0], np.eye(b.shape[0]))
            for f, b in enumerate(model.B)
            if f != c
        ),
    )


def other_factor_beliefs(
    model: GenerativeModel, qs: Sequence[np.ndarray], horizon: int
) -> np.ndarray:
    """Predicted joint belief over the uncontrolled factors at each step 1..H.

    Returns
    -------
    np.ndarray, shape (H, X')
    """
    c = controllable_factor(model)
    others = [np.asarray(q, dtype=float) for f, q in enumerate(qs) if f != c]
    b_others = [b[:, :, 0] for f, b in enumerate(model.B) if f != c]
    steps = []
    for _ in range(horizon):
        others = [b @ q for b, q in zip(b_others, others, strict=True)]
        steps.append(joint_distribution(others).ravel())
    return np.stack(steps)


def recursive_log_marginals(
    node_efe: np.ndarray,
    current: np.ndarray,
    tables: NodeTables,
    gamma: float,
    horizon: int | None = None,
) -> np.ndarray:
    """Log marginal of the first action by the exact backward recursion (batched).

    With ``g_k(j)`` the EFE of being at j after step k, a policy's ``G`` is
    ``sum_k g_k(s_k)`` and ``P(u_0) ∝ sum over the remaining controls of exp(-gamma G)``.
    Backward: ``Z_H = 1``, ``Z_k(i) = sum_j T[i, j] exp(-gamma g_k(j)) Z_{k+1}(j)``; then
    ``P(u_0 = u) ∝ exp(-gamma g_0(j_u)) Z_1(j_u)`` with ``j_u = next_state[current, u]``.

    Parameters
    ----------
    node_efe : np.ndarray, shape (K, H, N) or (K, 1, N)
        ``g_k(j)`` for K agents; a single step means the same ``g`` at every step.
    current : np.ndarray, shape (K,), int
        Each agent's current state of the controllable factor.
    tables : NodeTables
    gamma : float
        Policy precision.
    horizon : int, optional
        H; defaults to the length of the step axis of ``node_efe``.

    Returns
    -------
    np.ndarray, shape (K, U)
        Normalised log marginals of the first control.
    """
    steps = node_efe.shape[1]
    horizon = steps if horizon is None else horizon
    if steps not in (1, horizon):
        raise ValueError(f"node_efe has {steps} steps; expected 1 or the horizon {horizon}")
    current = np.asarray(current)
    linear = _linear_recursion(node_efe, current, tables, gamma, horizon)
    return (
        linear if linear is not None else _log_recursion(node_efe, current, tables, gamma, horizon)
    )


def _linear_recursion(
    node_efe: np.ndarray, current: np.ndarray, tables: NodeTables, gamma: float, horizon: int
) -> np.ndarray | None:
    """The recursion in probability space; None where something underflowed to 0.

    Each step's weights are scaled by a per-agent constant (their best node gets weight 1)
    and Z is rescaled to a maximum of 1 after every step: constants common to every policy
    cancel when the first-action marginal is normalised.
    """
    steps = node_efe.shape[1]
    weights = np.exp(-gamma * (node_efe - node_efe.min(axis=2, keepdims=True)))
    transpose_counts = tables.transition_counts.T
    z = np.ones((node_efe.shape[0], node_efe.shape[2]))
    for k in range(horizon - 1, 0, -1):
        z = (weights[:, k if steps > 1 else 0, :] * z) @ transpose_counts
        z /= z.max(axis=1, keepdims=True)
        if not z.min() > 0.0:
            return None
    first = weights[:, 0, :] * z
    paths = first[np.arange(first.shape[0])[:, None], tables.next_state[current]]  # (K, U)
    if not paths.min() > 0.0:
        return None
    return np.log(paths / paths.sum(axis=1, keepdims=True))


def _log_recursion(
    node_efe: np.ndarray, current: np.ndarray, tables: NodeTables, gamma: float, horizon: int
) -> np.ndarray:
    """The recursion by exact log-sum-exp over reachable nodes: safe at any precision."""
    steps = node_efe.shape[1]
    counts = tables.transition_counts
    log_t = np.log(np.where(counts > 0, counts, 1.0))
    log_t[counts == 0] = -np.inf
    log_z = np.zeros(node_efe.shape[::2])
    for k in range(horizon - 1, 0, -1):
        a = -gamma * node_efe[:, k if steps > 1 else 0, :] + log_z
        terms = log_t[None, :, :] + a[:, None, :]
        top = terms.max(axis=2, keepdims=True)
        log_z = np.log(np.exp(terms - top).sum(axis=2)) + top[..., 0]
    a0 = -gamma * node_efe[:, 0, :] + log_z
    logits = np.take_along_axis(a0, tables.next_state[current], axis=1)
    top = logits.max(axis=1, keepdims=True)
    return logits - (top + np.log(np.exp(logits - top).sum(axis=1, keepdims=True)))


def action_marginals(
    model: GenerativeModel,
    qs: Sequence[np.ndarray],
    horizon: int,
    gamma: float,
    E: np.ndarray | None = None,
    method: str = "auto",
) -> tuple[np.ndarray, ...]:
    """Marginal distribution of each factor's first action under ``q_pi``.

    Parameters
    ----------
    model : GenerativeModel
    qs : sequence of np.ndarray
        Current posterior, ``qs[f]`` of shape ``(S_f,)``.
    horizon : int
        Policy length H >= 1; policies are all ``prod(U)^H`` action sequences.
    gamma : float
        Policy precision.
    E : np.ndarray, shape (P,), optional
        Policy prior; uniform when None.
    method : {"auto", "enumerate", "recursion"}
        ``auto`` uses the recursion exactly when :func:`recursion_blocker` allows it.

    Returns
    -------
    tuple of np.ndarray
        ``(U_f,)`` per factor.
    """
    horizon = require_int("horizon", horizon, 1)
    gamma = require_number("gamma", gamma, positive=True)
    if method not in PLANNERS:
        raise ValueError(f"method must be 'auto', 'enumerate' or 'recursion', got {method!r}")
    qs = _check_qs(model, qs)
    if E is not None:
        num_policies = int(np.prod(model.num_controls)) ** horizon
        E = np.asarray(E, dtype=float)
        if E.shape != (num_policies,) or not np.all(np.isfinite(E)) or (E < 0).any():
            raise ValueError(
                f"E must be a non-negative vector of shape ({num_policies},) (one prior weight "
                f"per policy), got shape {E.shape}"
            )
    blocker = recursion_blocker(model, qs, E)
    if method == "recursion" and blocker is not None:
        raise ValueError(f"the exact recursion does not apply: {blocker}")
    if method == "enumerate" or blocker is not None:
        policies = enumerate_policies(model.num_controls, horizon)
        q_pi = policy_posterior(expected_free_energy(model, qs, policies), gamma, E)
        return first_action_marginals(q_pi, policies, model.num_controls)
    tables = node_tables(model)
    if tables.static_others:
        others = joint_distribution([q for f, q in enumerate(qs) if f != tables.factor]).ravel()
        g = tables.node_efe(others[None])[:, None, :]  # (1, 1, N): the same at every step
    else:
        g = tables.node_efe(other_factor_beliefs(model, qs, horizon))[None]  # (1, H, N)
    current = np.array([int(np.argmax(qs[tables.factor]))])
    marginal = np.exp(recursive_log_marginals(g, current, tables, gamma, horizon)[0])
    return tuple(marginal if f == tables.factor else np.ones(1) for f in range(len(model.B)))


def select_action(
    marginal: np.ndarray,
    alpha: float,
    rng: np.random.Generator | None,
    deterministic: bool = False,
) -> int:
    """Choose a control from its marginal.

    Deterministic: the most probable control, ties to the lowest index. Stochastic: a draw
    from ``softmax(alpha * ln marginal)`` using one ``rng.random()`` (inverse CDF).
    """
    marginal = np.asarray(marginal, dtype=float)
    total = marginal.sum()  # NaN or inf anywhere makes the sum non-finite
    if marginal.ndim != 1 or not (np.isfinite(total) and total > 0) or marginal.min() < 0:
        raise ValueError(
            "marginal must be a 1-D vector of finite, non-negative, not all zero "
            f"probabilities, got {marginal!r}"
        )
    if deterministic:
        return int(np.argmax(marginal))
    if not isinstance(rng, np.random.Generator):
        raise TypeError("stochastic selection needs rng=np.random.Generator")
    # softmax(alpha ln m) = m**alpha / sum(m**alpha); rescale first so the power cannot underflow
    weights = (marginal / marginal.max()) ** alpha
    cdf = np.cumsum(weights)
    return int(min(np.searchsorted(cdf, rng.random() * cdf[-1], side="right"), cdf.size - 1))
