"""The local recursion's plan and ``q_pi · G`` with a batch's rows grouped by current node.

Rows at the same current node c read the same tables (``R_l(c)``, successors, counts), so
:func:`plan_lanes` and :func:`expectation_lanes` take the rows of one node together as lanes:
each table entry is read once per group, and the sums over a group's rows are one contiguous
loop (``z[m, :] += vz[s_d(m), :] * T[m, s_d(m)]``) that the compiler can vectorise, where the
row kernels of :mod:`.local_kernels` read each entry once per row and sum one scalar at a time.
The rows are in :attr:`.local.LocalStep.groups` order; the results are written back by row.

Every lane does the operations of its row in :mod:`.local_kernels`, in the same order
(successor columns left to right; no reassociation, no fused multiply-add), so the results are
theirs bit for bit; the tests compare them with the row kernels and the numpy references.

A group's weights ``exp(-gamma (g - min g))`` are computed into a small (M, lanes) buffer as
the group starts, and in the same pass the batch's safe test (``longest * min(-gamma (g -
min g)) > floor`` over every row and belief, :func:`.local_kernels.batch_is_safe`): each
kernel returns that minimum and each row's smallest Z on every level, and the caller applies
the underflow test only when the whole batch turned out unsafe, as the row kernels do. A
lane's recursion starts from ``Z = 1`` (and ``Y = 0``) where the row kernels start from the
weights themselves: ``w * 1.0`` is ``w``, and ``w s + 0.0`` is ``w s`` (never -0.0: w, s >= 0).
A belief repeats a few values over a row's nodes (its prior, reweighted where the agent has
evidence), so each row keeps its last two distinct exponents and their ``exp``: the same bits
for about one ``exp`` in ten (on the benchmark's grid, 2.2 distinct values in 28 nodes).
"""

from __future__ import annotations

import numpy as np

from ..jit import kernel


@kernel
def plan_lanes(
    g, current, gamma, horizon, order, starts, pos, pos_off, succ, cnt, succ_off, sizes, real,
    union_real, first, first_counts, rescale, values, lowest,
):  # fmt: skip
    """:func:`.local_kernels.plan_rows`'s ``values`` (K, D) from the per-node EFE ``g``
    (K, M), the rows taken by current node (``order``, group ``starts``); each row's smallest
    Z (K,) (NaN if one is), and returns ``min(-gamma (g - min g))`` over the batch."""
    width, num_succ, longest = g.shape[1], first.shape[1], horizon.max()
    lanes = np.diff(starts).max()
    weights, cur, nxt = np.zeros((width, lanes)), np.empty((width, lanes)), np.empty((width, lanes))
    wmin = np.inf
    for grp in range(starts.size - 1):
        a, count = starts[grp], starts[grp + 1] - starts[grp]
        c = current[order[a]]
        for lane in range(count):
            k = order[a + lane]
            low, lowest[k] = g[k, : union_real[c]].min(), 1.0
            k0, k1, e0, e1 = np.nan, np.nan, 0.0, 0.0  # the last two distinct w, their exps
            for m in range(union_real[c]):
                w = (g[k, m] - low) * -gamma[k]
                if not w >= wmin:  # smaller, or NaN (which stays): batch_is_safe's test
                    wmin = w if wmin == wmin else wmin
                if w == k0:  # a row repeats a few values: exp(w) of one is its bits
                    weights[m, lane] = e0
                elif w == k1:
                    weights[m, lane] = e1
                else:
                    k1, e1, k0, e0 = k0, e0, w, np.exp(w)
                    weights[m, lane] = e0
        cur[: real[longest - 1, c], :count] = 1.0
        for lev in range(longest - 1, -1, -1):
            base = pos_off[lev] + c * sizes[lev]
            for m in range(real[lev, c]):  # values at level lev + 1
                at = pos[base + m]
                for lane in range(count):
                    nxt[m, lane] = weights[at, lane] * cur[m, lane]
            if lev == 0:
                break
            size = real[lev - 1, c]
            base = succ_off[lev - 1] + c * sizes[lev - 1] * num_succ
            for m in range(size):  # the successors of level lev's entries, in order
                j = base + m * num_succ
                s, t = succ[j], cnt[j]  # locals: the stores below cannot move them
                for lane in range(count):
                    cur[m, lane] = nxt[s, lane] * t
                for d in range(1, num_succ):
                    s, t = succ[j + d], cnt[j + d]
                    for lane in range(count):
                        cur[m, lane] += nxt[s, lane] * t
            for lane in range(count * rescale):
                top = cur[:size, lane].max()
                for m in range(size):
                    cur[m, lane] /= top
            for lane in range(count):
                k = order[a + lane]
                for m in range(size):
                    if not cur[m, lane] >= lowest[k]:
                        lowest[k] = cur[m, lane] if lowest[k] == lowest[k] else np.nan
                if horizon[k] <= lev:
                    cur[:size, lane] = 1.0
        for lane in range(count):
            k = order[a + lane]
            for d in range(num_succ):
                values[k, d] = nxt[first[c, d], lane]
                if not values[k, d] >= lowest[k]:
                    lowest[k] = values[k, d] if lowest[k] == lowest[k] else np.nan
            total = values[k, 0] * first_counts[c, 0]
            for d in range(1, num_succ):
                total += values[k, d] * first_counts[c, d]
            values[k] /= total
    return wmin


@kernel
def expectation_lanes(
    g, current, gamma, horizon, order, starts, pos, pos_off, succ, cnt, succ_off, sizes, real,
    union_real, first, first_counts, rescale, mean, lowest, sure,
):  # fmt: skip
    """:func:`.local_kernels.expectation_rows`'s ``mean`` (R, K) from R per-node EFEs ``g``
    (R, K, M), a group's lanes its rows times the R beliefs; each entry's smallest Z on the
    levels (R, K) (NaN if one is), ``sure`` (R, K): ``Z_0 > 0`` and ``Y_0 / Z_0`` finite; and
    returns ``min(-gamma (g - min g))`` over the batch."""
    sets, width = g.shape[0], g.shape[2]
    num_succ, longest, lanes = first.shape[1], horizon.max(), sets * np.diff(starts).max()
    weights, shifted = np.zeros((width, lanes)), np.zeros((width, lanes))
    z, y = np.empty((width, lanes)), np.empty((width, lanes))
    vz, vy = np.empty((width, lanes)), np.empty((width, lanes))
    low, least, wmin = np.empty(lanes), np.empty(lanes), np.inf
    for grp in range(starts.size - 1):
        a, n = starts[grp], starts[grp + 1] - starts[grp]
        c, count = current[order[a]], sets * n
        for lane in range(count):
            r, k = lane // n, order[a + lane % n]
            lo = low[lane] = g[r, k, : union_real[c]].min()
            k0, k1, e0, e1 = np.nan, np.nan, 0.0, 0.0  # as in plan_lanes
            for m in range(union_real[c]):
                s = shifted[m, lane] = g[r, k, m] - lo
                w = s * -gamma[k]
                if not w >= wmin:
                    wmin = w if wmin == wmin else wmin
                if w == k0:
                    weights[m, lane] = e0
                elif w == k1:
                    weights[m, lane] = e1
                else:
                    k1, e1, k0, e0 = k0, e0, w, np.exp(w)
                    weights[m, lane] = e0
        z[: real[longest - 1, c], :count], y[: real[longest - 1, c], :count] = 1.0, 0.0
        least[:count] = 1.0
        for lev in range(longest, 0, -1):
            base = pos_off[lev - 1] + c * sizes[lev - 1]
            for m in range(real[lev - 1, c]):  # the values at level lev
                at = pos[base + m]
                for lane in range(count):
                    w = weights[at, lane]
                    v = w * z[m, lane]
                    vz[m, lane] = v
                    vy[m, lane] = v * shifted[at, lane] + w * y[m, lane]
            if lev == 1:
                break
            size = real[lev - 2, c]
            base = succ_off[lev - 2] + c * sizes[lev - 2] * num_succ
            for m in range(size):  # the successors of level lev - 1's entries, in order
                j = base + m * num_succ
                s, t = succ[j], cnt[j]  # locals: the stores below cannot move them
                for lane in range(count):
                    z[m, lane], y[m, lane] = vz[s, lane] * t, vy[s, lane] * t
                for d in range(1, num_succ):
                    s, t = succ[j + d], cnt[j + d]
                    for lane in range(count):
                        z[m, lane] += vz[s, lane] * t
                        y[m, lane] += vy[s, lane] * t
            for lane in range(count * rescale):
                top = z[:size, lane].max()
                z[:size, lane], y[:size, lane] = z[:size, lane] / top, y[:size, lane] / top
            for m in range(size):
                for lane in range(count):
                    if not z[m, lane] >= least[lane]:
                        least[lane] = z[m, lane] if least[lane] == least[lane] else np.nan
            for lane in range(count):
                if horizon[order[a + lane % n]] <= lev - 1:  # this row has not started
                    z[:size, lane], y[:size, lane] = 1.0, 0.0
        for lane in range(count):
            r, k = lane // n, order[a + lane % n]
            z0, y0 = (
                vz[first[c, 0], lane] * first_counts[c, 0],
                vy[first[c, 0], lane] * first_counts[c, 0],
            )
            for d in range(1, num_succ):
                z0 += vz[first[c, d], lane] * first_counts[c, d]
                y0 += vy[first[c, d], lane] * first_counts[c, d]
            mean[r, k] = y0 / z0 + horizon[k] * low[lane]
            lowest[r, k], sure[r, k] = least[lane], z0 > 0.0 and np.isfinite(y0 / z0)
    return wmin
