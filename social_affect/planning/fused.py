"""The exact recursion for one agent on a small model, fused over Python floats.

For one agent, a per-step numpy call costs more than the arithmetic it does on a graph of
a few dozen nodes. :class:`FusedTables` lays out, once per model, what the recursion of
:mod:`.recursion` needs as Python lists (each node's successors with their counts, the
successor each control leads to, the nodes each step needs); :meth:`FusedTables.marginal`
then runs the node EFE's last part, the weights, the backward sums and the normalisation
in plain floats, after one matrix product for the node EFE's expectations.

It is the same recursion: ``Z_H = 1``, ``Z_k(i) = sum_j T[i, j] w_j Z_{k+1}(j)`` with
``w_j = exp(-gamma (g_j - min g))``, ``P(u) ∝ w_{j_u} Z_1(j_u)``, with ``Z_k`` computed only
at the nodes reachable from the current one in k moves. It applies where the probability
space is safe without rescaling: every weight is at least ``exp(-gamma (max g - min g))``,
so every Z is at least that to the power H and is a normal double when
``H gamma (max g - min g) <= 700``; and every Z is at most ``(largest row sum of T)^(H-1)``.
Elsewhere it returns None and the caller uses :func:`.recursion.plan_rows`, which rescales
or falls back to log space.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from operator import itemgetter

import numpy as np

from ..model import GenerativeModel
from .tables import NodeTables, node_tables

FUSED_MAX_NODES = 64
"""Models whose controllable factor has more states than this use the numpy recursion."""

# ln of the smallest positive normal double is -708.4 (as in .recursion)
_SAFE_LOG_FLOOR = 700.0
_SAFE_LOG_SCALE = 600.0


@dataclass(frozen=True)
class FusedTables:
    """One model's recursion layout as Python lists (made once, :func:`fused_tables`).

    Attributes
    ----------
    num_states, num_outcomes : int
        N (states of the controllable factor) and O' (joint informative outcomes).
    expectations : np.ndarray, shape (X', (O' + 2) N)
        ``q @ expectations`` gives ``Q(o | j)`` for each o (N values each), then
        ``q · H_j`` (outcome entropy) and ``q · U_j`` (expected utility) for each j.
    successors : tuple of tuple of (int, float)
        ``successors[i]``: the distinct successors j of i with ``T[i, j]``, increasing j.
    slots : tuple of tuple of int
        ``slots[i][u]``: the position in ``successors[i]`` that control u leads to.
    log_largest_row_sum : float
        ``ln max_i sum_j T[i, j]``.
    """

    num_states: int
    num_outcomes: int
    expectations: np.ndarray
    successors: tuple[tuple[tuple[int, float], ...], ...]
    slots: tuple[tuple[int, ...], ...]
    log_largest_row_sum: float
    _plans: dict = field(default_factory=dict, compare=False, repr=False)

    def levels(self, current: int, horizon: int) -> tuple[tuple[int, ...], ...]:
        """``levels[k]``: the nodes reachable from ``current`` in exactly k moves, k <= H."""
        found, frontier = [(current,)], {current}
        for _ in range(horizon):
            frontier = {j for i in frontier for j, _ in self.successors[i]}
            found.append(tuple(sorted(frontier)))
        return tuple(found)

    def plan(self, current: int, horizon: int) -> tuple:
        """The gathers of the recursion from ``current`` at horizon H (made once per pair).

        Returns ``(weights, rows)``: ``weights[k]`` picks ``w`` at the nodes of level k
        (k = 1..H) of :meth:`levels`; ``rows[k]`` (k = 1..H-1) holds, per node i of level k,
        ``(pick, p, c)`` with ``Z_k(i) = sum(pick(v)) + c v[p]`` over the list ``v`` of
        ``w Z_{k+1}`` at level k + 1 followed by a 0: ``p`` is i's successor of largest
        count c, ``pick`` the others, each repeated its count times (or the trailing 0).
        """
        key = (current, horizon)
        if key not in self._plans:
            levels = self.levels(current, horizon)
            weights, rows = [None], [None]
            for k in range(1, horizon + 1):
                weights.append(_picker(levels[k]))
            for k in range(1, horizon):
                position = {j: d for d, j in enumerate(levels[k + 1])}
                level_rows = []
                for i in levels[k]:
                    pairs = sorted(self.successors[i], key=lambda pair: -pair[1])
                    (top, count), rest = pairs[0], pairs[1:]
                    repeated = [position[j] for j, c in rest for _ in range(int(c))]
                    level_rows.append((_picker(repeated or [-1]), position[top], count))
                rows.append(tuple(level_rows))
            self._plans[key] = tuple(weights), tuple(rows)
        return self._plans[key]

    def node_efe(self, q_other: np.ndarray) -> list[float]:
        """``g_j`` of :meth:`NodeTables.node_efe` for one belief ``q_other`` (X',), as floats.

        The same formula in the same order, ``-(-sum_o Q ln Q - q · H_j) - q · U_j`` with
        ``0 ln 0 = 0``; the expectations over x' come from one matrix product.
        """
        flat = (q_other @ self.expectations).tolist()
        n, log = self.num_states, math.log
        plogp = None
        for o in range(self.num_outcomes):
            terms = [p * log(p) if p > 0.0 else 0.0 for p in flat[o * n : (o + 1) * n]]
            plogp = terms if plogp is None else [a + b for a, b in zip(plogp, terms, strict=True)]
        start = self.num_outcomes * n
        entropy, utility = flat[start : start + n], flat[start + n :]
        return [-(-a - h) - u for a, h, u in zip(plogp, entropy, utility, strict=True)]

    def marginal(
        self, q_other: np.ndarray, current: int, gamma: float, horizon: int
    ) -> list[float] | None:
        """The first-action marginal (U values) at node ``current``, or None where the
        probability-space recursion is not safe without rescaling (see the module)."""
        g = self.node_efe(q_other)
        low = min(g)
        if not horizon * gamma * (max(g) - low) <= _SAFE_LOG_FLOOR:  # NaN fails too
            return None
        if (horizon - 1) * self.log_largest_row_sum > _SAFE_LOG_SCALE:
            return None
        exp, scale = math.exp, -gamma
        w = [exp((x - low) * scale) for x in g]
        weights, rows = self.plan(current, horizon)
        v = list(weights[horizon](w))  # w Z_H at level H, Z_H = 1
        for k in range(horizon - 1, 0, -1):
            v.append(0.0)
            z = [sum(pick(v)) + c * v[p] for pick, p, c in rows[k]]
            v = [a * b for a, b in zip(weights[k](w), z, strict=True)]
        # v: w_0 Z_1 at the successors of the current node (level 1), in increasing order
        total = sum([c * x for (_, c), x in zip(self.successors[current], v, strict=True)])
        return [v[d] / total for d in self.slots[current]]


def _picker(positions):
    """``itemgetter`` of these positions, returning a tuple even for a single one."""
    positions = tuple(positions)
    if len(positions) == 1:
        (only,) = positions
        return lambda values: (values[only],)
    return itemgetter(*positions)


@lru_cache(maxsize=64)
def fused_tables(model: GenerativeModel) -> FusedTables | None:
    """The :class:`FusedTables` of a model the recursion applies to, or None when it has
    more than :data:`FUSED_MAX_NODES` nodes or uncontrolled factors that move."""
    tables = node_tables(model)
    if tables.num_states > FUSED_MAX_NODES or not tables.static_others:
        return None
    return build_fused_tables(tables)


def build_fused_tables(tables: NodeTables) -> FusedTables:
    """:class:`FusedTables` from the :class:`NodeTables` of a model."""
    likelihood = tables.likelihood  # (O', N, X')
    num_outcomes, n, num_other = likelihood.shape
    columns = np.concatenate(  # (O' + 2, N, X'): outcome first, then node
        [likelihood, tables.outcome_entropy[None], tables.utility[None]], axis=0
    )
    expectations = np.ascontiguousarray(columns.reshape(-1, num_other).T)
    expectations.setflags(write=False)
    successors, slots = [], []
    for i in range(n):
        row = [(int(j), float(tables.transition_counts[i, j])) for j in tables.successors[i]]
        row = [pair for d, pair in enumerate(row) if tables.successor_counts[i, d] > 0]
        successors.append(tuple(row))
        position = {j: d for d, (j, _) in enumerate(row)}
        slots.append(tuple(position[int(j)] for j in tables.next_state[i]))
    return FusedTables(
        num_states=n,
        num_outcomes=num_outcomes,
        expectations=expectations,
        successors=tuple(successors),
        slots=tuple(slots),
        log_largest_row_sum=tables.log_largest_row_sum,
    )
