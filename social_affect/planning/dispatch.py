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
from .fused import SELECT_NONE, fused_tables
from .recursion import (
    _ONE_HOT_TOLERANCE,
    Scratch,
    model_blocker,
    plan_rows,
    recursion_blocker,
)
from .tables import controllable_factor, node_tables, other_factor_beliefs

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
    marginal = recursion_marginal(model, qs, horizon, gamma)
    factor = controllable_factor(model)
    return tuple(marginal if f == factor else np.ones(1) for f in range(len(model.B)))


def recursion_marginal(
    model: GenerativeModel, qs: Sequence[np.ndarray], horizon: int, gamma: float
) -> np.ndarray | None:
    """The controllable factor's first-action marginal by the exact recursion, or None.

    None where :func:`recursion_blocker` (with a uniform E) says the recursion does not
    apply. Nothing is checked: ``qs`` must be float marginals of the model's shapes, and
    ``horizon`` (>= 1) and ``gamma`` (> 0) valid, as :class:`~social_affect.spec.AgentSpec`
    keeps them; :func:`action_marginals` is the checked entry point.

    Returns
    -------
    np.ndarray, shape (U,)
        The probabilities (not their log), normalised.
    """
    found = recursion_choice(model, qs, horizon, gamma)
    return None if found is None else found[0]


def recursion_choice(
    model: GenerativeModel,
    qs: Sequence[np.ndarray],
    horizon: int,
    gamma: float,
    mode: int = SELECT_NONE,
    alpha: float = 1.0,
    draw: float = 0.0,
) -> tuple[np.ndarray, int] | None:
    """:func:`recursion_marginal` and, where the fused kernel planned, the chosen control.

    Small models with static other factors plan by :meth:`.fused.FusedTables.choose`, which
    also selects the control as ``mode``, ``alpha`` and ``draw`` say
    (:func:`.fused.fused_step_kernel`); elsewhere the action is -1 and the caller selects
    from the marginal. None where the recursion does not apply. Unchecked, as
    :func:`recursion_marginal`.

    Returns
    -------
    marginal : np.ndarray, shape (U,)
    action : int
    """
    if model_blocker(model) is not None:
        return None
    tables = node_tables(model)
    q_c = qs[tables.factor].tolist()
    top = max(q_c)
    if not abs(top - 1.0) <= _ONE_HOT_TOLERANCE:
        return None
    here = q_c.index(top)  # the first largest, as argmax
    if tables.static_others:
        others = [q for f, q in enumerate(qs) if f != tables.factor]
        joint = others[0] if len(others) == 1 else joint_distribution(others).ravel()
        fused = fused_tables(model)  # small models: the recursion compiled, one call
        if fused is not None:
            found = fused.choose(joint, here, gamma, horizon, mode, alpha, draw)
            if found is not None:
                return found
        g = tables.node_efe(joint[None])[:, None, :]  # (1, 1, N): the same at every step
    else:
        g = tables.node_efe(other_factor_beliefs(model, qs, horizon))[None]  # (1, H, N)
    current = np.array([here])
    rows = plan_rows(
        g, current, tables, np.array([float(gamma)]), np.array([int(horizon)]), Scratch()
    )
    return rows[1][0], -1
