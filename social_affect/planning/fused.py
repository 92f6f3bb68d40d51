"""The exact recursion for one agent on a small model, fused into one compiled call.

For one agent, a per-step numpy call costs more than the arithmetic it does on a graph of
a few dozen nodes. :class:`FusedTables` lays out, once per model, what the recursion of
:mod:`.recursion` needs as Python lists (each node's successors with their counts, the
successor each control leads to, the nodes each step needs); :meth:`FusedTables.marginal`
then runs the node EFE's last part, the weights, the backward sums and the normalisation
in plain floats, after one matrix product for the node EFE's expectations. That Python
version is the reference; :meth:`FusedTables.choose` runs the same operations in the same
order in :func:`fused_step_kernel` (numba, :mod:`social_affect.jit`), so with the same bits,
and selects the control there too. Compiled, the recursion costs little even at a hundred
nodes, so models up to :data:`FUSED_MAX_NODES` take this path.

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

from ..jit import kernel
from ..model import GenerativeModel
from .selection import TIE_TOLERANCE
from .tables import NodeTables, node_tables

FUSED_MAX_NODES = 256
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
            levels, rows = self._plan_lists(current, horizon)
            weights = [None] + [_picker(level) for level in levels[1:]]
            pickers = [None] + [
                tuple((_picker(repeated or [-1]), p, c) for repeated, p, c in level_rows)
                for level_rows in rows[1:]
            ]
            self._plans[key] = tuple(weights), tuple(pickers)
        return self._plans[key]

    def _plan_lists(self, current: int, horizon: int) -> tuple[tuple, list]:
        """:meth:`levels`, and per level k = 1..H-1 the rows ``(repeated, p, c)`` of
        :meth:`plan` as plain lists (``rows[0]`` is None)."""
        levels = self.levels(current, horizon)
        rows = [None]
        for k in range(1, horizon):
            position = {j: d for d, j in enumerate(levels[k + 1])}
            level_rows = []
            for i in levels[k]:
                pairs = sorted(self.successors[i], key=lambda pair: -pair[1])
                (top, count), rest = pairs[0], pairs[1:]
                repeated = [position[j] for j, c in rest for _ in range(int(c))]
                level_rows.append((repeated, position[top], count))
            rows.append(level_rows)
        return levels, rows

    def program(self, current: int, horizon: int) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`plan` packed into two arrays for :func:`fused_step_kernel` (made once per
        pair).

        Returns
        -------
        program : np.ndarray, int64
            ``program[k - 1]`` (k = 1..H) the position where the nodes of level k start, and
            ``program[H]`` where they end; the nodes of levels 1..H; for k = H-1 down to 1,
            per node of level k, the number of repeated positions, those positions and
            ``p``; last, the successor position each control leads to from ``current``.
        counts : np.ndarray, float64
            ``c`` of each of those rows, in the same order, then ``T[current, j]`` for the
            nodes j of level 1.
        """
        key = ("program", current, horizon)
        if key not in self._plans:
            levels, rows = self._plan_lists(current, horizon)
            starts = [horizon + 1]
            for level in levels[1:]:
                starts.append(starts[-1] + len(level))
            program = starts + [j for level in levels[1:] for j in level]
            counts = []
            for k in range(horizon - 1, 0, -1):
                for repeated, p, c in rows[k]:
                    program += [len(repeated), *repeated, p]
                    counts.append(c)
            program += list(self.slots[current])
            counts += [c for _, c in self.successors[current]]
            arrays = np.array(program, dtype=np.int64), np.array(counts, dtype=np.float64)
            for array in arrays:
                array.setflags(write=False)
            self._plans[key] = arrays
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

    def choose(
        self,
        q_other: np.ndarray,
        current: int,
        gamma: float,
        horizon: int,
        mode: int = 0,
        alpha: float = 1.0,
        draw: float = 0.0,
    ) -> tuple[np.ndarray, int] | None:
        """:meth:`marginal` (as an array) and the control ``mode`` selects, by
        :func:`fused_step_kernel`: the same bits, compiled; None where :meth:`marginal` is.

        Parameters
        ----------
        q_other : np.ndarray, shape (X',), float64
        current, gamma, horizon
            As for :meth:`marginal`.
        mode, alpha, draw
            As for :func:`fused_step_kernel`; the action is -1 for ``mode`` 0.
        """
        program, counts = self.program(current, horizon)
        ok, action, marginal = fused_step_kernel(
            q_other @ self.expectations,
            self.num_outcomes,
            program,
            counts,
            float(gamma),
            int(horizon),
            self.log_largest_row_sum,
            int(mode),
            float(alpha),
            float(draw),
        )
        return (marginal, action) if ok else None


SELECT_NONE, SELECT_BEST, SELECT_DRAW = 0, 1, 2
"""``mode`` of :func:`fused_step_kernel`: no selection, the best control, or a draw."""


@kernel
def fused_step_kernel(
    flat, num_outcomes, program, counts, gamma, horizon, log_largest_row_sum, mode, alpha, draw
):
    """:meth:`FusedTables.marginal` and the control's selection, compiled.

    The same operations in the same order as the Python reference: the node EFE's last part
    (``p ln p`` with ``0 ln 0 = 0``, summed over the outcomes in order), the weights, the
    backward sums left to right from 0 as Python's ``sum`` adds floats, the normalisation;
    then :func:`.selection.best_control` (``mode`` 1) or :func:`.selection.draw_control`
    (``mode`` 2: numpy's ``**`` with its exact special cases for the exponents 1, -1, 0,
    0.5 and 2, an inverse CDF summed left to right, the first index whose cumulative weight
    exceeds ``draw`` times the total).

    Parameters
    ----------
    flat : np.ndarray, shape ((O' + 2) N,)
        ``q_other @ FusedTables.expectations``.
    num_outcomes : int
        O'.
    program, counts : np.ndarray
        :meth:`FusedTables.program` of the current node and H.
    gamma : float
    horizon : int
    log_largest_row_sum : float
    mode : int
        :data:`SELECT_NONE`, :data:`SELECT_BEST` or :data:`SELECT_DRAW`.
    alpha, draw : float
        Action precision and the uniform draw (``mode`` 2).

    Returns
    -------
    ok : bool
        False where the probability space is not safe (:meth:`FusedTables.marginal` returns
        None); the other values are then empty.
    action : int
        The chosen control (-1 when ``mode`` is 0 or not ``ok``).
    marginal : np.ndarray, shape (U,)
    """
    n = flat.shape[0] // (num_outcomes + 2)
    g, low, high = np.empty(n), 0.0, 0.0
    for j in range(n):
        total = 0.0
        for o in range(num_outcomes):
            p = flat[o * n + j]
            term = p * np.log(p) if p > 0.0 else 0.0
            total = term if o == 0 else total + term
        g[j] = -(-total - flat[num_outcomes * n + j]) - flat[(num_outcomes + 1) * n + j]
        if j == 0 or g[j] < low:  # min() and max() of the list: the first extreme
            low = g[j]
        if j == 0 or g[j] > high:
            high = g[j]
    if not horizon * gamma * (high - low) <= _SAFE_LOG_FLOOR or (  # NaN fails too
        (horizon - 1) * log_largest_row_sum > _SAFE_LOG_SCALE
    ):
        return False, -1, np.empty(0)
    w = np.empty(n)
    for j in range(n):
        w[j] = np.exp((g[j] - low) * -gamma)
    v = np.empty(program[horizon] - program[horizon - 1])
    for r in range(v.shape[0]):  # w Z_H at level H, Z_H = 1
        v[r] = w[program[program[horizon - 1] + r]]
    cursor, row = program[horizon], 0
    for k in range(horizon - 1, 0, -1):
        stepped = np.empty(program[k] - program[k - 1])
        for r in range(stepped.shape[0]):
            repeated = program[cursor]
            total = 0.0
            for t in range(repeated):
                total += v[program[cursor + 1 + t]]
            cursor += repeated + 1
            z = total + counts[row] * v[program[cursor]]
            cursor += 1
            row += 1
            stepped[r] = w[program[program[k - 1] + r]] * z
        v = stepped
    total = 0.0
    for d in range(v.shape[0]):  # v: w_0 Z_1 at the successors of the current node
        total += counts[row + d] * v[d]
    num_controls = program.shape[0] - cursor
    marginal = np.empty(num_controls)
    for u in range(num_controls):
        marginal[u] = v[program[cursor + u]] / total
    if mode == SELECT_NONE:
        return True, -1, marginal
    top = marginal.max()
    if mode == SELECT_BEST:
        for u in range(num_controls):
            if marginal[u] >= top * (1.0 - TIE_TOLERANCE):
                return True, u, marginal
    cdf = np.empty(num_controls)
    for u in range(num_controls):
        x = marginal[u] / top
        if alpha == 1.0:
            weight = x
        elif alpha == -1.0:
            weight = 1.0 / x
        elif alpha == 0.0:
            weight = 1.0
        elif alpha == 0.5:
            weight = np.sqrt(x)
        elif alpha == 2.0:
            weight = x * x
        else:
            weight = x**alpha
        cdf[u] = weight if u == 0 else cdf[u - 1] + weight
    for u in range(num_controls):
        if cdf[u] > draw * cdf[num_controls - 1]:
            return True, u, marginal
    return True, num_controls - 1, marginal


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
    successors, slots, plans = _graph_layout(tables.next_state.tobytes(), tables.next_state.shape)
    return FusedTables(
        num_states=n,
        num_outcomes=num_outcomes,
        expectations=expectations,
        successors=successors,
        slots=slots,
        log_largest_row_sum=tables.log_largest_row_sum,
        _plans=plans,
    )


@lru_cache(maxsize=16)
def _graph_layout(next_state: bytes, shape: tuple[int, int]) -> tuple[tuple, tuple, dict]:
    """:attr:`FusedTables.successors` and :attr:`FusedTables.slots` of the moves
    ``next_state`` (N, U) given as bytes, and one cache of plans for them: shared by every
    model of the same graph (a run builds its model afresh)."""
    moves = np.frombuffer(next_state, dtype=np.int64).reshape(shape).tolist()
    successors, slots = [], []
    for row in moves:  # T[i, j] = the number of controls that take i to j
        targets = sorted(set(row))
        successors.append(tuple((j, float(row.count(j))) for j in targets))
        position = {j: d for d, j in enumerate(targets)}
        slots.append(tuple(position[j] for j in row))
    return tuple(successors), tuple(slots), {}
