"""The first-action marginals of a model, by the recursion where it applies, else enumeration."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..inference import joint_distribution
from ..model import GenerativeModel
from ..validation import require_int, require_number
from .efe import (
    _check_qs,
    enumerate_policies,
    expected_free_energy,
    first_action_marginals,
    policy_posterior,
)
from .recursion import recursion_blocker, recursive_log_marginals
from .tables import node_tables, other_factor_beliefs

PLANNERS = ("auto", "enumerate", "recursion")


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
