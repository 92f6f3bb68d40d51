"""Planning and action selection for a group: the O(N) per-node EFE, the recursion, a draw.

Every present state's outcome has the same entropy ``h(p)``, so the per-node EFE needs no
(N, S) table; planning is :func:`social_affect.planning.plan_batch` with one gamma and one
horizon per agent on the group's tables, and selection works on the D successor values.
"""

from __future__ import annotations

import numpy as np

from ..planning import (
    NodeTables,
    Scratch,
    best_controls,
    local_kernels,
    plan_batch,
    recursive_marginals,
)
from ..planning.local import LocalStep, local_plan
from .groups import Group
from .inference import _TINY


def plan_and_select(
    group: Group,
    posterior: np.ndarray,
    at: np.ndarray,
    draws: np.ndarray,
    scratch: Scratch,
    gamma: np.ndarray | None = None,
    g: np.ndarray | None = None,
    local: LocalStep | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Each agent's action marginal on its ``posterior`` (g, S), and the move it draws.

    Parameters
    ----------
    group : Group
    posterior : np.ndarray, shape (g, S)
    at : np.ndarray, shape (g,), int
        Each agent's node.
    draws : np.ndarray, shape (g,)
        One uniform in [0, 1) per agent (read by stochastic selection only).
    scratch : Scratch
    gamma : np.ndarray, shape (g,), optional
        The policy precision of each agent this step (default ``group.gamma``).
    g : np.ndarray, shape (g, N) or (g, M), optional
        :func:`node_efe` of ``posterior`` (with ``local``: :func:`local_node_efe`), when the
        caller has it (default: computed here).
    local : LocalStep, optional
        :func:`local_step` of ``group`` at ``at``: plan on each agent's nodes within H moves
        (:mod:`social_affect.planning.local`), else by the dense recursion.

    Returns
    -------
    action : np.ndarray, shape (g,), int64
    marginal : np.ndarray, shape (g, N)
        Fresh.
    """
    gamma = group.gamma if gamma is None else gamma
    if local is not None:
        if g is None:
            g = local_node_efe(posterior, local, group.detection, group.log_c)
        successor_values, marginal, failed = _local_marginals(group, posterior, at, g, gamma, local)
    else:
        if g is None:
            g = node_efe(posterior, group.tables.num_states, group.detection, group.log_c, scratch)
        successor_values, marginal, failed = plan_batch(
            g[:, None, :], at, group.tables, gamma, group.horizon, scratch
        )
    action = _select_batch(
        successor_values,
        marginal,
        failed,
        at,
        group.tables,
        group.alpha,
        draws,
        group.deterministic,
        scratch,
    )
    return action, marginal


def local_step(group: Group, at: np.ndarray) -> LocalStep | None:
    """The group's gather indices on each agent's nodes within H moves of ``at`` (g,), or
    None where its graph's H-move neighbourhoods are too large to pay (the dense recursion)."""
    tables = group.tables
    layout = tables.local_layout(int(group.horizon.max())) if at.size else None
    if layout is None:
        return None
    return LocalStep(layout, at, tables.successor_counts, tables.log_largest_row_sum)


def local_node_efe(belief: np.ndarray, local: LocalStep, p: float, log_c: np.ndarray) -> np.ndarray:
    """:func:`node_efe` of ``belief`` (g, S) on each row's union (:meth:`LocalStep.gather`),
    shape (g, M), the same values node by node; a fresh array (by a row-by-row kernel:
    :func:`local_node_efe_numpy` is its reference)."""
    union = local.layout.union
    belief = np.ascontiguousarray(belief, dtype=np.float64)
    present = belief[:, : union.shape[0]].sum(axis=1)
    guard = bool(p >= 1.0 or not (present > 0.0).all())
    out = np.empty((belief.shape[0], union.shape[1]))
    log_c = np.ascontiguousarray(log_c, dtype=np.float64)
    local_kernels.node_efe_rows(
        belief,
        present,
        local.current,
        union,
        local.layout.union_sizes,
        float(p),
        log_c,
        guard,
        _TINY,
        out,
    )
    return out


def local_node_efe_numpy(
    belief: np.ndarray, local: LocalStep, p: float, log_c: np.ndarray
) -> np.ndarray:
    """:func:`local_node_efe` by numpy passes over the gathered beliefs."""
    n = local.layout.union.shape[0]
    present = belief[:, :n].sum(axis=1)
    q_nodes = local.gather(belief)
    shape = q_nodes.shape
    return _node_efe_values(
        q_nodes,
        present,
        p,
        log_c,
        (np.empty(shape), np.empty(shape), np.empty(shape), np.empty(shape)),
    )


def _local_marginals(
    group: Group,
    posterior: np.ndarray,
    at: np.ndarray,
    g: np.ndarray,
    gamma: np.ndarray,
    local: LocalStep,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`social_affect.planning.plan_batch`'s three results from the local recursion;
    rows whose Z underflowed there are planned again from the full per-node EFE (dense, then
    log space)."""
    tables = group.tables
    values, failed = local_plan(g, local, gamma, group.horizon)
    marginal = np.empty((values.shape[0], tables.next_state.shape[1]))
    local_kernels.spread_rows(values, local.current, tables.successor_slot, marginal)
    if failed.any():
        rows = np.flatnonzero(failed)
        full = node_efe(posterior[rows], tables.num_states, group.detection, group.log_c, Scratch())
        values[rows] = np.nan
        marginal[rows] = recursive_marginals(
            full[:, None, :], at[rows], tables, gamma[rows], group.horizon[rows]
        )
    return values, marginal, failed


def node_efe(
    posterior: np.ndarray, n: int, p: float, log_c: np.ndarray, scratch: Scratch
) -> np.ndarray:
    """The per-node EFE ``g(i)`` of every agent, up to a constant per agent, shape (g, N).

    With ``v_i = P(visible at i) = (1 - p) m + (2p - 1) q_i`` (m the mass on present
    states), the information gain is ``H_b(v_i) - h(p) m`` and the expected utility
    ``v_i ln P(vis | C) + (1 - v_i) ln P(not | C)``, so

        g(i) = v_i ln v_i + (1 - v_i) ln(1 - v_i) - v_i (ln P(vis | C) - ln P(not | C)) + c,

    where ``c = h(p) m - ln P(not | C)`` is the same at every node. The planner's marginal
    depends on g only through ``g - min_i g``, so c is left out. The result is a scratch
    array (valid until the next call).
    """
    q_nodes = posterior[:, :n]
    shape = q_nodes.shape
    names = ("visible", "unseen", "log_visible", "log_unseen")
    out = tuple(scratch.get(name, shape) for name in names)
    return _node_efe_values(q_nodes, q_nodes.sum(axis=1), p, log_c, out)


def _node_efe_values(
    q_nodes: np.ndarray,
    present: np.ndarray,
    p: float,
    log_c: np.ndarray,
    out: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
) -> np.ndarray:
    """:func:`node_efe` at the nodes whose beliefs are ``q_nodes`` (g, X), ``present`` (g,)
    the mass on present states; written into the four work arrays ``out`` (g, X), the
    result in the third."""
    visible = np.multiply(q_nodes, 2.0 * p - 1.0, out=out[0])
    visible += ((1.0 - p) * present)[:, None]
    unseen = np.subtract(1.0, visible, out=out[1])
    log_visible, log_unseen = out[2], out[3]
    # v > 0 and 1 - v >= 1 - p > 0 unless p = 1 or some belief has no mass on present states
    if p >= 1.0 or not (present > 0.0).all():
        np.log(np.maximum(visible, _TINY, out=log_visible), out=log_visible)
        np.log(np.maximum(unseen, _TINY, out=log_unseen), out=log_unseen)
    else:
        np.log(visible, out=log_visible)
        np.log(unseen, out=log_unseen)
    log_unseen *= unseen
    log_visible *= visible
    log_visible += log_unseen
    visible *= float(log_c[0] - log_c[1])
    log_visible -= visible
    return log_visible


def select_actions(
    marginal: np.ndarray, alpha: np.ndarray, draws: np.ndarray, deterministic: np.ndarray
) -> np.ndarray:
    """Row-wise :func:`social_affect.planning.select_action` from given uniform draws.

    Deterministic rows take :func:`social_affect.planning.best_controls` (the argmax, ties
    within :data:`social_affect.planning.TIE_TOLERANCE` to the lowest index); stochastic rows
    the first control whose cumulative ``(m / max m) ** alpha`` exceeds ``draw`` times the
    total, exactly as :func:`social_affect.planning.select_from_draw` does for one row.

    Parameters
    ----------
    marginal : np.ndarray, shape (b, U)
    alpha : np.ndarray, shape (b,)
    draws : np.ndarray, shape (b,)
    deterministic : np.ndarray, shape (b,), bool

    Returns
    -------
    np.ndarray, shape (b,), int64
    """
    action = best_controls(marginal)
    stochastic = np.flatnonzero(~deterministic)
    if stochastic.size:
        scaled = marginal[stochastic] / marginal[stochastic].max(axis=1, keepdims=True)
        weights = _powers(scaled, alpha[stochastic])
        action[stochastic] = _draw_controls(weights, draws[stochastic])
    return action


def _powers(scaled: np.ndarray, exponents: np.ndarray) -> np.ndarray:
    """``scaled ** exponent`` row by row, (K, D) and (K,), in place where it can be.

    Each exponent is applied as a scalar, as the one-agent path applies it.
    """
    first = float(exponents[0])
    if (exponents == first).all():
        return scaled**first
    for value in np.unique(exponents):
        chosen = exponents == value
        scaled[chosen] = scaled[chosen] ** float(value)
    return scaled


def _draw_controls(
    weights: np.ndarray, draws: np.ndarray, scratch: Scratch | None = None
) -> np.ndarray:
    """The first control of each row whose cumulative weight exceeds ``draw`` times the total.

    ``searchsorted(cdf, draw * cdf[-1], side="right")`` per row, as
    :func:`social_affect.planning.select_from_draw`; ``weights`` (K, U), ``draws`` (K,).
    """
    count, num_controls = weights.shape
    cdf_out = below_out = None
    if scratch is not None:
        cdf_out = scratch.get("cdf", (count, num_controls))
        below_out = scratch.get("below", (count, num_controls), bool)
    cdf = np.cumsum(weights, axis=1, out=cdf_out)
    target = draws * cdf[:, -1]
    below = np.less_equal(cdf, target[:, None], out=below_out)
    return np.minimum(np.count_nonzero(below, axis=1), num_controls - 1)


def _select_batch(
    values: np.ndarray,
    marginal: np.ndarray,
    failed: np.ndarray,
    current: np.ndarray,
    tables: NodeTables,
    alpha: np.ndarray,
    draws: np.ndarray,
    deterministic: np.ndarray,
    scratch: Scratch,
) -> np.ndarray:
    """:func:`select_actions` on the output of :func:`social_affect.planning.plan_batch`.

    A marginal row holds only D distinct values (one per successor of the current node), so
    the scaling and the power run on ``values`` (b, D) and are spread over the controls; the
    cumulative sum runs over the U controls in order, exactly as
    :func:`social_affect.planning.select_from_draw` does.
    """
    b = marginal.shape[0]
    action = np.empty(b, dtype=np.int64)
    if deterministic.any():
        action[deterministic] = best_controls(marginal[deterministic])
    generic = ~deterministic & failed  # marginals from the log path: no per-successor values
    if generic.any():
        rows = np.flatnonzero(generic)
        action[rows] = select_actions(
            marginal[rows], alpha[rows], draws[rows], np.zeros(rows.size, dtype=bool)
        )
    stochastic = ~(deterministic | failed)
    if not stochastic.any():
        return action
    local_kernels.draw_rows(
        np.ascontiguousarray(values, dtype=np.float64),
        np.ascontiguousarray(current, dtype=np.int64),
        tables.successor_slot,
        np.ascontiguousarray(alpha, dtype=np.float64),
        np.ascontiguousarray(draws, dtype=np.float64),
        np.flatnonzero(stochastic),
        action,
    )
    return action


def _draw_numpy(
    values: np.ndarray,
    current: np.ndarray,
    tables: NodeTables,
    alpha: np.ndarray,
    draws: np.ndarray,
    scratch: Scratch,
) -> np.ndarray:
    """The stochastic draw of :func:`_select_batch` by numpy passes (its kernel's
    reference): ``(v / max v) ** alpha`` on the successor values (b, D), spread over the
    controls, then the cumulative draw of :func:`_draw_controls`."""
    scaled = _powers(values / values.max(axis=1, keepdims=True), alpha)
    num_controls = tables.next_state.shape[1]
    weights = tables.spread_over_controls(
        scaled, current, out=scratch.get("weights", (scaled.shape[0], num_controls))
    )
    return _draw_controls(weights, draws, scratch)
