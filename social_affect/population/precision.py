"""Each agent's policy precision for this step, batched: beta carried, updated, gamma out.

The rule is :mod:`social_affect.precision`'s; :func:`social_affect.social.reference_step`
applies it to one agent, plainly, and the batched step equals it (tests/test_precision.py).
"""

from __future__ import annotations

import numpy as np

from ..planning import Scratch, expected_policy_efe
from ..planning.local import LocalStep, local_expectation
from ..precision import next_beta
from .acting import local_node_efe, node_efe
from .groups import Group

FIXED, CHARGE, VALENCE = 0, 1, 2
"""``Group.precision_mode`` codes, in the order of :data:`social_affect.precision.PRECISIONS`."""


def full_node_efe(
    group: Group, belief: np.ndarray, scratch: Scratch, partial: np.ndarray | None = None
) -> np.ndarray:
    """The per-node EFE ``g(i) = -I(i) - EU(i)`` itself (constant included), shape (g, N).

    :func:`social_affect.population.acting.node_efe` leaves out the per-agent constant
    ``c = h(p) m - ln P(not | C)`` (m the mass on present states, h the binary entropy),
    which the action marginal does not need but ``q_pi · G`` does. ``partial``, when given,
    is that function's result for these rows of ``belief`` (computed elsewhere: its values
    are the same, row by row), and only the constant is added.
    """
    p = group.detection
    h = -sum(x * np.log(x) for x in (p, 1.0 - p) if x > 0.0)
    present = belief[:, : group.tables.num_states].sum(axis=1)
    if partial is None:
        g = node_efe(belief, group.tables.num_states, p, group.log_c, scratch).copy()
    else:
        g = np.array(partial, dtype=float)  # a copy
    g += (h * present - group.log_c[1])[:, None]
    return g


def step_precision(
    group: Group,
    prior: np.ndarray,
    posterior: np.ndarray,
    at: np.ndarray,
    valence: np.ndarray,
    beta: np.ndarray,
    scratch: Scratch,
    partial: tuple[np.ndarray | None, np.ndarray | None] = (None, None),
    local: LocalStep | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The precision each agent acts with now, its next beta and its affective charge.

    Parameters
    ----------
    group : Group
    prior, posterior : np.ndarray, shape (g, S)
        The belief before this step's outcome and after all of this step's evidence.
    at : np.ndarray, shape (g,), int
    valence : np.ndarray, shape (g,)
        The felt valence (after contagion): the drive of ``precision = "valence"``.
    beta : np.ndarray, shape (g,)
        ``1 / gamma`` carried from the last step.
    scratch : Scratch
    partial : (np.ndarray or None, np.ndarray or None)
        :func:`.acting.node_efe` of the whole group's prior and posterior, shape (g, N) each,
        where the caller has them (None: computed here for the ``affective_charge`` rows).
        With ``local``, only the posterior's is read, and it is
        :func:`.acting.local_node_efe`'s (g, M).
    local : LocalStep, optional
        :func:`.acting.local_step` of the group at ``at``: ``q_pi · G`` by the recursion on
        each agent's nodes within H moves (:func:`social_affect.planning.local_expectation`).

    Returns
    -------
    gamma : np.ndarray, shape (g,)
        The precision of this step's plan (``group.gamma`` for fixed agents).
    beta : np.ndarray, shape (g,)
        beta after this step (unchanged for fixed agents).
    charge : np.ndarray, shape (g,)
        AC_t for ``affective_charge`` agents, NaN for the others.
    """
    mode = group.precision_mode
    charge = np.full(mode.shape, np.nan)
    adaptive = mode != FIXED
    if not adaptive.any():
        return group.gamma, beta, charge
    rows = np.flatnonzero(mode == CHARGE)
    if rows.size and local is not None:
        charge[rows] = _local_charge(group, prior, posterior, at, beta, partial[1], local, rows)
    elif rows.size:
        before_gamma = 1.0 / beta[rows]
        horizon = group.horizon[rows]
        expected = [
            expected_policy_efe(
                full_node_efe(group, belief[rows], scratch, None if known is None else known[rows])[
                    :, None, :
                ],
                at[rows],
                group.tables,
                before_gamma,
                horizon,
            )
            for belief, known in zip((prior, posterior), partial, strict=True)
        ]
        charge[rows] = expected[0] - expected[1]
    drive = np.where(mode == CHARGE, charge, valence)
    updated = next_beta(
        beta,
        drive,
        group.precision_rate,
        group.gamma_min,
        group.gamma_max,
        group.precision_anchor,
        1.0 / group.gamma,
    )
    new_beta = np.where(adaptive, updated, beta)
    gamma = np.where(
        adaptive, np.clip(1.0 / new_beta, group.gamma_min, group.gamma_max), group.gamma
    )
    return gamma, new_beta, charge


def _local_charge(
    group: Group,
    prior: np.ndarray,
    posterior: np.ndarray,
    at: np.ndarray,
    beta: np.ndarray,
    posterior_g: np.ndarray | None,
    local: LocalStep,
    rows: np.ndarray,
) -> np.ndarray:
    """AC_t of the ``rows`` (r,) of the group by :func:`local_expectation`, prior and posterior
    in one pass; entries whose Z underflowed there are recomputed by
    :func:`social_affect.planning.expected_policy_efe` on the full per-node EFE."""
    p = group.detection
    every = rows.size == at.size
    step = (
        local
        if every
        else LocalStep(
            local.layout, at[rows], group.tables.successor_counts, local.log_largest_row_sum
        )
    )
    h = -sum(x * np.log(x) for x in (p, 1.0 - p) if x > 0.0)
    n = group.tables.num_states
    g = np.empty((2, rows.size, local.layout.union.shape[1]))
    for r, belief in enumerate((prior, posterior)):
        part = belief if every else belief[rows]
        if r == 1 and posterior_g is not None:
            g[r] = posterior_g if every else posterior_g[rows]
        else:
            g[r] = local_node_efe(part, step, p, group.log_c)
        g[r] += (h * part[:, :n].sum(axis=1) - group.log_c[1])[:, None]
    before_gamma = 1.0 / beta[rows]
    horizon = group.horizon[rows]
    mean, failed = local_expectation(g, step, before_gamma, horizon)
    for r, belief in enumerate((prior, posterior)):
        if failed[r].any():
            redo = np.flatnonzero(failed[r])
            full = full_node_efe(group, belief[rows[redo]], Scratch())
            mean[r, redo] = expected_policy_efe(
                full[:, None, :], at[rows[redo]], group.tables, before_gamma[redo], horizon[redo]
            )
    return mean[0] - mean[1]
