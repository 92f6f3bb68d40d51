"""The exact recursion on the nodes within H moves of each agent: its plan and ``q_pi · G``.

Step k of the backward recursion (:mod:`.recursion`, docs/design.md) needs ``Z_k`` only at
``R_k(c)``, the nodes reachable from the current node c in exactly k moves, and ``Z_k`` there
needs the step weights and ``Z_{k+1}`` only at ``R_{k+1}(c)``. On a graph whose H-step
neighbourhoods are small (a grid at H = 4: 41 of 100 nodes, 25 at the largest level below H),
the recursion on those sets alone does the same sums as the dense ``(N, N)`` products, without
the zeros:

    Z_k(i) = sum_d T[i, s_d(i)] w_k(s_d(i)) Z_{k+1}(s_d(i)),   i in R_k(c),

with ``s_d(i)`` the distinct successors of i (:attr:`NodeTables.successors`). The sums run
over the successors in increasing order, so the values equal the dense recursion's to within
rounding (the order of a BLAS product's additions is the library's), never more.

:class:`LocalLayout` holds, per start node, the sets ``R_1 .. R_H`` and where each set's
successors sit in the next set; :class:`LocalStep` is a batch's gather indices for one array
of current nodes (built once per population step, shared by the plan and both
``q_pi · G`` evaluations). The per-node EFE is needed only on ``U(c) = R_1 ∪ .. ∪ R_H``; each
row's weights are shifted by the minimum over ``U(c)`` (a constant per row: it cancels in the
marginal and is added back to ``q_pi · G``), so the best reachable node has weight 1.

:func:`local_plan` gives the first-action values (:func:`.recursion.plan_rows`'s ``values``);
:func:`local_expectation` gives ``q_pi · G`` by the pair (Z, Y) of :mod:`.expectation`. Both
report the rows whose Z underflowed, for the caller to recompute in log space. Both run in
the kernels of :mod:`.local_lanes`, which take the rows at one current node together
(:attr:`LocalStep.groups`) and read the layout's tables by that node
(:attr:`LocalLayout.packed`). Their references: :func:`local_plan_rows` and
:func:`local_expectation_rows`, one row at a time in :mod:`.local_kernels` (the same bits),
and :func:`local_plan_numpy` and :func:`local_expectation_numpy`, by whole-batch numpy passes
over :class:`LocalStep`'s gathers (equal to 1e-12).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import local_kernels, local_lanes
from .reductions import last_axis_sum

_SAFE_LOG_SCALE = 600.0
"""ln of the largest Z the probability-space recursion may reach without rescaling (e^600)."""


_BUILD_LIMIT = 20_000_000
"""The most candidate entries (start nodes × set size × successors) a layout is built from."""


@dataclass(frozen=True)
class LocalLayout:
    """The sets reachable from every start node in 1..H moves, as gather tables.

    Attributes
    ----------
    union : np.ndarray, shape (N, M), int64
        ``U(c)``: every node reachable from c in 1..H moves, ordered by the fewest moves that
        reach it, then by index; rows padded with their first node.
    positions : tuple of (np.ndarray or None), one per level l = 1..H
        ``positions[l - 1][c, m]``: the column of ``union[c]`` holding the m-th node of
        ``R_l(c)`` (shape (N, M_l)); None where that is column m for every start (on graphs
        where every node can stay, ``R_l(c)`` is a prefix of ``union[c]``).
    successors : tuple of np.ndarray, one per level l = 1..H-1, shape (D, N, M_l)
        ``successors[l - 1][d, c, m]``: the column in ``R_{l+1}(c)`` of successor d of the
        m-th node of ``R_l(c)`` (0 in the padding).
    counts : tuple of np.ndarray, one per level l = 1..H-1, shape (D, N, M_l)
        ``T[i, s_d(i)]`` for those successors, 0 in padded columns (a padded entry of a set
        repeats its first node, successors and counts included, so its Z is never 0).
    first : np.ndarray, shape (N, D), int64
        The column in ``R_1(c)`` of each successor column of c (:attr:`NodeTables.successors`).
    sizes : tuple of int
        ``M_l``, the padded size of each level l = 1..H.
    level_sizes : np.ndarray, shape (H, N), int64
        ``|R_l(c)|``, the real entries of each set (the rest repeat its first entry).
    union_sizes : np.ndarray, shape (N,), int64
        ``|U(c)|``.
    """

    union: np.ndarray
    positions: tuple
    successors: tuple
    counts: tuple
    first: np.ndarray
    sizes: tuple
    level_sizes: np.ndarray
    union_sizes: np.ndarray

    @property
    def horizon(self) -> int:
        """H, the number of levels."""
        return len(self.sizes)

    @cached_property
    def packed(self) -> tuple[np.ndarray, ...]:
        """The tables as flat arrays for :mod:`.local_kernels`, each level's block read by
        start node: level l's entries of start c are contiguous, successors innermost.

        Returns
        -------
        positions, position_offsets : np.ndarray, int64
            ``positions[position_offsets[l - 1] + c M_l + m]`` is ``positions[l - 1][c, m]``
            (m where that is None).
        successors, counts, successor_offsets : np.ndarray
            ``successors[successor_offsets[l - 1] + (c M_l + m) D + d]`` is
            ``successors[l - 1][d, c, m]`` (int64), and so for ``counts`` (float64), for the
            levels l = 1..H-1.
        sizes : np.ndarray, shape (H,), int64
        level_sizes, union_sizes : np.ndarray, int64
            As the attributes (the kernels skip each set's padding: its Z is its first
            entry's, and the union's padding is read by no set's real entry).
        """
        n = self.union.shape[0]
        positions = [
            np.broadcast_to(np.arange(size), (n, size)) if pos is None else pos
            for pos, size in zip(self.positions, self.sizes, strict=True)
        ]
        successors = [succ.transpose(1, 2, 0) for succ in self.successors]  # (N, M_l, D)
        counts = [cnt.transpose(1, 2, 0) for cnt in self.counts]
        out = []
        for blocks, dtype in ((positions, np.int64), (successors, np.int64), (counts, float)):
            flat = [np.asarray(b, dtype=dtype).ravel() for b in blocks]
            offsets = np.cumsum([0] + [f.size for f in flat])[:-1].astype(np.int64)
            out.append((np.concatenate([*flat, np.zeros(0, dtype=dtype)]), offsets))
        (pos, pos_off), (succ, succ_off), (cnt, _) = out
        sizes = np.array(self.sizes, dtype=np.int64)
        arrays = (pos, pos_off, succ, cnt, succ_off, sizes, self.level_sizes, self.union_sizes)
        return tuple(_frozen(a) for a in arrays)


def build_layout(
    successors: np.ndarray, counts: np.ndarray, horizon: int, limit: int
) -> LocalLayout | None:
    """The :class:`LocalLayout` of a graph given by its successor tables, for H moves, or
    None when some set of nodes reachable in 1..H moves holds more than ``limit`` nodes (or
    building it would take more than :data:`_BUILD_LIMIT` entries).

    Vectorised over the start nodes (no loop over them): each level's sets are the sorted
    distinct successors of the last level's, and every "where is node j in c's set" is one
    ``searchsorted`` on the keys ``c N + j``.

    Parameters
    ----------
    successors, counts : np.ndarray, shape (N, D)
        :attr:`NodeTables.successors` and :attr:`NodeTables.successor_counts`.
    horizon : int
        H >= 1.
    limit : int
    """
    n = successors.shape[0]
    starts = np.arange(n)[:, None]
    sets, sizes = [], []  # R_l(c), sorted by index (padded with the row's first), and |R_l(c)|
    frontier = starts
    for _ in range(horizon):
        if frontier.size * successors.shape[1] > _BUILD_LIMIT:
            return None  # a graph this dense plans faster by the dense recursion anyway
        frontier, size = _row_unique(successors[frontier].reshape(n, -1))
        if frontier.shape[1] > limit:
            return None
        sets.append(frontier)
        sizes.append(size)
    # the first level that reaches each (c, j): the smallest l over the real entries
    real = [np.arange(r.shape[1]) < size[:, None] for r, size in zip(sets, sizes, strict=True)]
    keys = np.concatenate([(starts * n + r)[m] for r, m in zip(sets, real, strict=True)])
    levels = np.concatenate([np.full(int(m.sum()), lv) for lv, m in enumerate(real)])
    order = np.lexsort((levels, keys))
    keys, levels = keys[order], levels[order]
    first_of = np.ones(keys.size, dtype=bool)
    first_of[1:] = keys[1:] != keys[:-1]
    union_keys, union_levels = keys[first_of], levels[first_of]  # sorted by c N + j

    def first_level(r: np.ndarray) -> np.ndarray:
        return union_levels[np.searchsorted(union_keys, starts * n + r)]

    # each set in (first level reached, index) order; the union is the same over all levels
    ordered = [_row_sorted(r, first_level(r) * n + r, m) for r, m in zip(sets, real, strict=True)]
    union, union_size = _row_unique_keys(union_keys, union_levels, n)
    if union.shape[1] > limit:
        return None
    union_real = np.arange(union.shape[1]) < union_size[:, None]
    union_lookup = _lookup(union, union_real, n)
    positions = []
    for r, m in zip(ordered, real, strict=True):
        pos = np.where(m, union_lookup(r), np.arange(r.shape[1]))  # padding points at itself
        positions.append(None if (pos == np.arange(pos.shape[1])).all() else _frozen(pos))
    succ_tables, count_tables = [], []
    for level in range(horizon - 1):
        r = ordered[level]
        find = _lookup(ordered[level + 1], real[level + 1], n)
        nodes = successors[r]  # (N, M_l, D)
        cnt = counts[r]  # a padded entry repeats its row's first node: never 0, never read
        succ = np.where(cnt > 0, find(nodes.reshape(n, -1)).reshape(nodes.shape), 0)
        # successor-major, (D, N, M_l): a batch's gather is (D, K, M_l) without a transpose
        succ_tables.append(_frozen(succ.transpose(2, 0, 1)))
        count_tables.append(_frozen(cnt.transpose(2, 0, 1)))
    first = np.where(counts > 0, _lookup(ordered[0], real[0], n)(successors), 0)
    return LocalLayout(
        union=_frozen(union),
        positions=tuple(positions),
        successors=tuple(succ_tables),
        counts=tuple(count_tables),
        first=_frozen(first),
        sizes=tuple(r.shape[1] for r in ordered),
        level_sizes=_frozen(np.stack(sizes).astype(np.int64)),
        union_sizes=_frozen(union_size.astype(np.int64)),
    )


def _row_unique(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each row's distinct values, increasing, padded with the row's smallest; and counts."""
    s = np.sort(values, axis=1)
    keep = np.ones(s.shape, dtype=bool)
    keep[:, 1:] = s[:, 1:] != s[:, :-1]
    size = keep.sum(axis=1)
    out = np.repeat(s[:, :1], int(size.max()), axis=1)
    rows, cols = np.nonzero(keep)
    out[rows, np.cumsum(keep, axis=1)[rows, cols] - 1] = s[rows, cols]
    return out, size


def _row_sorted(nodes: np.ndarray, key: np.ndarray, real: np.ndarray) -> np.ndarray:
    """Each row's real ``nodes`` in increasing ``key`` order, padding after (its first)."""
    key = np.where(real, key, np.iinfo(np.int64).max)
    out = np.take_along_axis(nodes, np.argsort(key, axis=1, kind="stable"), axis=1)
    return np.where(real, out, out[:, :1])


def _row_unique_keys(keys: np.ndarray, levels: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The union rows from its sorted keys ``c N + j``: nodes by (level, index), padded."""
    start, node = keys // n, keys % n
    order = np.lexsort((node, levels, start))
    start, node = start[order], node[order]
    size = np.bincount(start, minlength=n)
    column = np.arange(start.size) - np.repeat(np.cumsum(size) - size, size)
    out = np.empty((n, int(size.max())), dtype=np.int64)
    out[start, column] = node
    pad = np.arange(out.shape[1]) >= size[:, None]
    return np.where(pad, out[:, :1], out), size


def _lookup(rows: np.ndarray, real: np.ndarray, n: int):
    """A function giving, for nodes (N, X), their columns in ``rows`` (N, M) of the same start
    (every node looked up must be a real entry of its row)."""
    starts = np.arange(rows.shape[0])[:, None]
    keys = (starts * n + rows)[real]
    columns = np.broadcast_to(np.arange(rows.shape[1]), rows.shape)[real]
    order = np.argsort(keys, kind="stable")
    keys, columns = keys[order], columns[order]

    def find(nodes: np.ndarray) -> np.ndarray:
        return columns[np.searchsorted(keys, starts * n + nodes)]

    return find


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.ascontiguousarray(array)
    array.setflags(write=False)
    return array


class LocalStep:
    """A batch's gather indices into its rows' local sets, for one array of current nodes.

    Parameters
    ----------
    layout : LocalLayout
    current : np.ndarray, shape (K,), int
        Each row's current node.
    successor_counts : np.ndarray, shape (N, D)
        :attr:`NodeTables.successor_counts`.
    log_largest_row_sum : float
        :attr:`NodeTables.log_largest_row_sum` (when Z may need rescaling).
    """

    def __init__(
        self,
        layout: LocalLayout,
        current: np.ndarray,
        successor_counts: np.ndarray,
        log_largest_row_sum: float,
    ) -> None:
        self.current = np.ascontiguousarray(current, dtype=np.int64)
        self.layout = layout
        self.sizes = layout.sizes
        self.log_largest_row_sum = log_largest_row_sum
        self.successor_counts = np.ascontiguousarray(successor_counts, dtype=np.float64)
        # the gather indices below serve the numpy reference (the kernels read the layout)

    @cached_property
    def _rows(self) -> np.ndarray:
        return np.arange(self.num_rows)[:, None]

    @cached_property
    def union(self) -> np.ndarray:
        """Each row's union (K, M): ``layout.union[current]``."""
        return self.layout.union[self.current]

    @cached_property
    def _levels(self) -> list:
        width = self.layout.union.shape[1]
        return [
            None if pos is None else pos[self.current] + self._rows * width
            for pos in self.layout.positions
        ]

    @cached_property
    def _successors(self) -> list:
        # (D, K, M_l) each: successor column d of every row is one contiguous block
        return [
            np.take(succ, self.current, axis=1) + (self._rows * self.sizes[level + 1])[None]
            for level, succ in enumerate(self.layout.successors)
        ]

    @cached_property
    def _counts(self) -> list:
        return [np.take(cnt, self.current, axis=1) for cnt in self.layout.counts]

    @cached_property
    def _first(self) -> np.ndarray:
        return self.layout.first[self.current] + self._rows * self.sizes[0]

    @cached_property
    def groups(self) -> tuple[np.ndarray, np.ndarray]:
        """The rows by current node, for :mod:`.local_lanes`: ``order`` (K,), the rows sorted
        by current node (stably), and ``starts`` (G + 1,), where each of the G nodes that
        some row is at begins in ``order`` (and the end)."""
        order = np.argsort(self.current, kind="stable")
        sizes = np.bincount(self.current)
        starts = np.concatenate([[0], np.cumsum(sizes[sizes > 0])])
        return order.astype(np.int64), starts.astype(np.int64)

    @cached_property
    def first_counts(self) -> np.ndarray:
        """``T[c, s_d(c)]`` of each row's current node, (K, D)."""
        return self.successor_counts[self.current]

    @property
    def num_rows(self) -> int:
        """K."""
        return self.current.shape[0]

    def gather(self, matrix: np.ndarray) -> np.ndarray:
        """``matrix[k, union[current[k], m]]``: a (K, X) array's values on each row's set."""
        return np.take(matrix, self.union + self._rows * matrix.shape[1])

    def at_level(self, values: np.ndarray, level: int) -> np.ndarray:
        """Values on the union (C, K, M) at the nodes of level l (1..H): (C, K, M_l)."""
        flat = self._levels[level - 1]
        if flat is None:
            return values[..., : self.sizes[level - 1]]
        return np.take(values.reshape(values.shape[0], -1), flat, axis=1)

    def back(self, values: np.ndarray, level: int) -> np.ndarray:
        """``sum_d T[i, s_d(i)] values(s_d(i))`` at the nodes i of level l, from values at
        level l + 1: (C, K, M_{l+1}) to (C, K, M_l); successors summed in increasing order."""
        channels = values.shape[0]
        terms = np.take(values.reshape(channels, -1), self._successors[level - 1], axis=1)
        terms *= self._counts[level - 1]  # (C, D, K, M_l)
        out = terms[:, 0].copy()
        for d in range(1, terms.shape[1]):
            out += terms[:, d]
        return out

    def first_step(self, values: np.ndarray) -> np.ndarray:
        """Values at level 1 (C, K, M_1) at each successor column of the current node
        (C, K, D)."""
        return np.take(values.reshape(values.shape[0], -1), self._first, axis=1)

    def rescales(self, longest: int) -> bool:
        """Whether Z could overflow in ``longest`` steps (every weight is at most 1)."""
        return (longest - 1) * self.log_largest_row_sum > _SAFE_LOG_SCALE


_SAFE_LOG_FLOOR = -700.0
"""ln of the smallest positive normal double is -708.4: a Z above e^-700 is normal."""


def local_plan(
    g: np.ndarray, step: LocalStep, gamma: np.ndarray, horizon: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """First-action values at the successors of each row's current node, by the recursion
    on the local sets; and the rows whose Z underflowed (to recompute in log space).

    Parameters
    ----------
    g : np.ndarray, shape (K, M)
        Each row's per-node EFE on its union (:meth:`LocalStep.gather`), one g for every step.
    step : LocalStep
    gamma : np.ndarray, shape (K,)
        Policy precision (> 0).
    horizon : np.ndarray, shape (K,), int
        1 <= H <= the layout's horizon.

    Returns
    -------
    values : np.ndarray, shape (K, D)
        ``P(u)`` of a control leading to successor column d (:func:`.recursion.plan_rows`).
    failed : np.ndarray, shape (K,), bool
    """
    g = np.ascontiguousarray(g, dtype=np.float64)
    values = np.empty((g.shape[0], step.layout.first.shape[1]))
    if g.shape[0] == 0:
        return values, np.zeros(0, dtype=bool)
    lowest = np.empty(g.shape[0])
    safe = _run_lanes(local_lanes.plan_lanes, g, step, gamma, horizon, (values, lowest))
    return values, ~(lowest > 0.0) & (not safe)


def local_plan_rows(
    g: np.ndarray, step: LocalStep, gamma: np.ndarray, horizon: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`local_plan` by the row kernel (:func:`.local_kernels.plan_rows`), one row at a
    time: the lanes kernel's results, bit for bit."""
    g = np.ascontiguousarray(g, dtype=np.float64)
    values = np.empty((g.shape[0], step.layout.first.shape[1]))
    failed = np.zeros(g.shape[0], dtype=bool)
    _run_rows(local_kernels.plan_rows, g, g[None], step, gamma, horizon, (values, failed))
    return values, failed


def local_plan_numpy(
    g: np.ndarray, step: LocalStep, gamma: np.ndarray, horizon: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`local_plan` by whole-batch numpy passes (the reference of its kernel)."""
    with np.errstate(invalid="ignore", divide="ignore", under="ignore"):
        return _local_plan_numpy(g, step, gamma, horizon)


def _batch_is_safe(g: np.ndarray, step: LocalStep, gamma: np.ndarray, horizon: np.ndarray) -> bool:
    """Whether no Z of the batch can fall below ``exp(_SAFE_LOG_FLOOR)`` (every weight is at
    least ``exp(min(-gamma (g - min g)))``), as the numpy references test it."""
    sizes = step.layout.union_sizes
    return bool(
        local_kernels.batch_is_safe(g, step.current, gamma, horizon, sizes, _SAFE_LOG_FLOOR)
    )


def _row_parameters(gamma: np.ndarray, horizon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    gamma = np.ascontiguousarray(gamma, dtype=np.float64)
    return gamma, np.ascontiguousarray(horizon, dtype=np.int64)


def _local_plan_numpy(g, step, gamma, horizon):
    longest, shortest = int(horizon.max()), int(horizon.min())
    weights = g - g.min(axis=1, keepdims=True)
    weights *= -gamma[:, None]
    safe = longest * weights.min() > _SAFE_LOG_FLOOR
    np.exp(weights, out=weights)
    weights = weights[None]
    rescale = step.rescales(longest)
    lowest = np.ones(step.num_rows)
    z = None
    for k in range(longest - 1, 0, -1):
        values = step.at_level(weights, k + 1)
        if z is not None:
            values = values * z
        z = step.back(values, k)
        if rescale:
            z /= z.max(axis=2, keepdims=True)
        if not safe:
            np.minimum(lowest, z[0].min(axis=1), out=lowest)
        if k >= shortest:
            z[:, horizon <= k] = 1.0
    values = step.at_level(weights, 1)
    if z is not None:
        values = values * z
    values = step.first_step(values)[0]
    if not safe:
        np.minimum(lowest, values.min(axis=1), out=lowest)
    values /= last_axis_sum(values * step.first_counts)[:, None]
    return values, ~(lowest > 0.0)


def local_expectation(
    g: np.ndarray, step: LocalStep, gamma: np.ndarray, horizon: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``q_pi · G`` of R beliefs per row by the pair (Z, Y) of :mod:`.expectation` on the
    local sets, and the (R, K) entries whose Z underflowed.

    Parameters
    ----------
    g : np.ndarray, shape (R, K, M)
        R per-node EFEs per row on its union, each the full value (constant included).
    step : LocalStep
    gamma : np.ndarray, shape (K,)
    horizon : np.ndarray, shape (K,), int

    Returns
    -------
    mean : np.ndarray, shape (R, K)
    failed : np.ndarray, shape (R, K), bool
    """
    g = np.ascontiguousarray(g, dtype=np.float64)
    mean, lowest = np.empty(g.shape[:2]), np.empty(g.shape[:2])
    if g.shape[1] == 0:
        return mean, np.zeros(g.shape[:2], dtype=bool)
    sure = np.empty(g.shape[:2], dtype=bool)  # Z_0 > 0 and Y_0 / Z_0 finite
    outputs = (mean, lowest, sure)
    safe = _run_lanes(local_lanes.expectation_lanes, g, step, gamma, horizon, outputs)
    return mean, (~(lowest > 0.0) & (not safe)) | ~sure


def local_expectation_rows(
    g: np.ndarray, step: LocalStep, gamma: np.ndarray, horizon: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`local_expectation` by the row kernel (:func:`.local_kernels.expectation_rows`):
    the lanes kernel's results, bit for bit."""
    g = np.ascontiguousarray(g, dtype=np.float64)
    mean = np.empty(g.shape[:2])
    failed = np.zeros(g.shape[:2], dtype=bool)
    _run_rows(local_kernels.expectation_rows, g, g, step, gamma, horizon, (mean, failed))
    return mean, failed


def _run_lanes(lanes_kernel, g, step, gamma, horizon, outputs) -> bool:
    """Call a kernel of :mod:`.local_lanes` on ``g`` with the step's groups and tables, the
    rows' parameters and the batch's rescale test; returns whether the batch is safe (no row
    is then tested for underflow)."""
    gamma, horizon = _row_parameters(gamma, horizon)
    longest = int(horizon.max())
    sizes = step.layout.union_sizes
    wmin = lanes_kernel(
        g, step.current, gamma, horizon, *step.groups, *step.layout.packed[:7], sizes,
        step.layout.first, step.successor_counts, step.rescales(longest), *outputs,
    )  # fmt: skip
    return bool(longest * wmin > _SAFE_LOG_FLOOR)


def _run_rows(rows_kernel, g, batch, step, gamma, horizon, outputs) -> None:
    """Call a row kernel of :mod:`.local_kernels` on ``g`` with the step's tables, the rows'
    parameters, and the batch's rescale and safe tests (``batch``: ``g`` as (R, K, M))."""
    gamma, horizon = _row_parameters(gamma, horizon)
    rescale = batch.shape[1] > 0 and step.rescales(int(horizon.max()))
    safe = _batch_is_safe(batch, step, gamma, horizon)
    rows_kernel(
        g, step.current, gamma, horizon, *step.layout.packed, step.layout.first,
        step.successor_counts, rescale, safe, *outputs,
    )  # fmt: skip


def local_expectation_numpy(
    g: np.ndarray, step: LocalStep, gamma: np.ndarray, horizon: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`local_expectation` by whole-batch numpy passes (the reference of its kernel)."""
    with np.errstate(invalid="ignore", divide="ignore", under="ignore"):
        return _local_expectation_numpy(g, step, gamma, horizon)


def _local_expectation_numpy(g, step, gamma, horizon):
    sets = g.shape[0]
    longest, shortest = int(horizon.max()), int(horizon.min())
    low = g.min(axis=2)  # (R, K): each belief's best reachable node, added back at the end
    shifted = g - low[..., None]
    weights = shifted * -gamma[:, None]
    safe = longest * weights.min() > _SAFE_LOG_FLOOR
    np.exp(weights, out=weights)
    rescale = step.rescales(longest)
    lowest = np.ones((sets, step.num_rows))
    z = y = None
    for k in range(longest, 0, -1):
        w, s = step.at_level(weights, k), step.at_level(shifted, k)
        vz = w if z is None else w * z
        vy = vz * s
        if y is not None:
            vy += w * y
        if k == 1:
            break
        both = step.back(np.concatenate([vz, vy]), k - 1)
        z, y = both[:sets], both[sets:]
        if rescale:
            top = z.max(axis=2, keepdims=True)
            z /= top
            y /= top
        if not safe:
            np.minimum(lowest, z.min(axis=2), out=lowest)
        if k - 1 >= shortest:  # rows whose horizon is <= k - 1 have not started
            late = horizon <= k - 1
            z[:, late] = 1.0
            y[:, late] = 0.0
    both = step.first_step(np.concatenate([vz, vy])) * step.first_counts
    z0, y0 = last_axis_sum(both[:sets]), last_axis_sum(both[sets:])
    np.minimum(lowest, z0, out=lowest)
    mean = y0 / z0
    return mean + horizon * low, ~(lowest > 0.0) | ~np.isfinite(mean)
