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

The batch's safe test (``longest * min(-gamma (g - min g)) > floor`` over every row and
belief, :func:`.local_kernels.batch_is_safe`) is taken in the same pass that computes the
weights: each lane tracks its smallest Z on every level, and the underflow test applies it
only when the whole batch turned out unsafe, which is what the row kernels report.
"""

from __future__ import annotations

import numpy as np

from ..jit import kernel


@kernel
def plan_lanes(
    g, current, gamma, horizon, order, starts, pos, pos_off, succ, cnt, succ_off, sizes, real,
    union_real, first, first_counts, rescale, floor, values, failed,
):  # fmt: skip
    """:func:`.local_kernels.plan_rows`'s ``values`` (K, D) and ``failed`` (K,) from the
    per-node EFE ``g`` (K, M), the rows taken by current node (``order``, group ``starts``)."""
    num_rows, width = g.shape
    num_succ = first.shape[1]
    if num_rows == 0:
        return
    longest = horizon.max()
    lanes = np.diff(starts).max()
    weights = np.zeros((width, lanes))
    cur = np.empty((width, lanes))
    nxt = np.empty((width, lanes))
    lowest = np.empty(lanes)
    wmin = np.inf
    for grp in range(starts.size - 1):
        a, count = starts[grp], starts[grp + 1] - starts[grp]
        c = current[order[a]]
        for lane in range(count):
            k = order[a + lane]
            low = g[k, : union_real[c]].min()
            k0 = k1 = np.nan  # the last two distinct w and their exps
            e0 = e1 = 0.0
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
            lowest[lane] = 1.0
        for lev in range(longest - 1, -1, -1):
            base = pos_off[lev] + c * sizes[lev]
            for m in range(real[lev, c]):  # values at level lev + 1
                at = pos[base + m]
                if lev < longest - 1:
                    for lane in range(count):
                        nxt[m, lane] = weights[at, lane] * cur[m, lane]
                else:
                    for lane in range(count):
                        nxt[m, lane] = weights[at, lane]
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
            for m in range(size):
                for lane in range(count):
                    if not cur[m, lane] >= lowest[lane]:
                        lowest[lane] = cur[m, lane] if lowest[lane] == lowest[lane] else np.nan
            for lane in range(count):
                if horizon[order[a + lane]] <= lev:
                    cur[:size, lane] = 1.0
        for lane in range(count):
            k = order[a + lane]
            least = lowest[lane]
            for d in range(num_succ):
                values[k, d] = nxt[first[c, d], lane]
                if not values[k, d] >= least:
                    least = values[k, d] if least == least else least
            total = values[k, 0] * first_counts[c, 0]
            for d in range(1, num_succ):
                total += values[k, d] * first_counts[c, d]
            for d in range(num_succ):
                values[k, d] /= total
            failed[k] = not least > 0.0
    if longest * wmin > floor:  # the batch is safe: no row is tested for underflow
        failed[:] = False


@kernel
def expectation_lanes(
    g, current, gamma, horizon, order, starts, pos, pos_off, succ, cnt, succ_off, sizes, real,
    union_real, first, first_counts, rescale, floor, mean, failed,
):  # fmt: skip
    """:func:`.local_kernels.expectation_rows`'s ``mean`` (R, K) and ``failed`` (R, K) from R
    per-node EFEs ``g`` (R, K, M): the lanes of a group are its rows times the R beliefs."""
    sets, num_rows, width = g.shape
    num_succ = first.shape[1]
    if num_rows == 0:
        return
    longest = horizon.max()
    lanes = sets * np.diff(starts).max()
    weights, shifted = np.zeros((width, lanes)), np.zeros((width, lanes))
    z, y = np.zeros((width, lanes)), np.zeros((width, lanes))
    vz, vy = np.zeros((width, lanes)), np.zeros((width, lanes))
    low, lowest, row = np.empty(lanes), np.empty(lanes), np.empty(lanes, dtype=np.int64)
    sure = np.empty((sets, num_rows), dtype=np.bool_)  # z0 > 0 and y0 / z0 finite
    wmin = np.inf
    for grp in range(starts.size - 1):
        a, n = starts[grp], starts[grp + 1] - starts[grp]
        c, count = current[order[a]], sets * n
        for lane in range(count):
            r, k = lane // n, order[a + lane % n]
            row[lane] = k
            lo = low[lane] = g[r, k, : union_real[c]].min()
            k0 = k1 = np.nan  # the last two distinct w and their exps
            e0 = e1 = 0.0
            for m in range(union_real[c]):
                s = g[r, k, m] - lo
                shifted[m, lane] = s
                w = s * -gamma[k]
                if not w >= wmin:
                    wmin = w if wmin == wmin else wmin
                if w == k0:  # a row repeats a few values: exp(w) of one is its bits
                    weights[m, lane] = e0
                elif w == k1:
                    weights[m, lane] = e1
                else:
                    k1, e1, k0, e0 = k0, e0, w, np.exp(w)
                    weights[m, lane] = e0
            lowest[lane] = 1.0
        for lev in range(longest, 0, -1):
            base = pos_off[lev - 1] + c * sizes[lev - 1]
            for m in range(real[lev - 1, c]):  # the values at level lev
                at = pos[base + m]
                if lev < longest:
                    for lane in range(count):
                        w = weights[at, lane]
                        v = w * z[m, lane]
                        vz[m, lane] = v
                        vy[m, lane] = v * shifted[at, lane] + w * y[m, lane]
                else:
                    for lane in range(count):
                        w = weights[at, lane]
                        vz[m, lane] = w
                        vy[m, lane] = w * shifted[at, lane]
            if lev == 1:
                break
            size = real[lev - 2, c]
            base = succ_off[lev - 2] + c * sizes[lev - 2] * num_succ
            for m in range(size):  # the successors of level lev - 1's entries, in order
                j = base + m * num_succ
                s, t = succ[j], cnt[j]  # locals: the stores below cannot move them
                for lane in range(count):
                    z[m, lane] = vz[s, lane] * t
                    y[m, lane] = vy[s, lane] * t
                for d in range(1, num_succ):
                    s, t = succ[j + d], cnt[j + d]
                    for lane in range(count):
                        z[m, lane] += vz[s, lane] * t
                        y[m, lane] += vy[s, lane] * t
            for lane in range(count * rescale):
                top = z[:size, lane].max()
                for m in range(size):
                    z[m, lane] /= top
                    y[m, lane] /= top
            for m in range(size):
                for lane in range(count):
                    if not z[m, lane] >= lowest[lane]:
                        lowest[lane] = z[m, lane] if lowest[lane] == lowest[lane] else np.nan
            for lane in range(count):
                if horizon[row[lane]] <= lev - 1:  # this row's recursion has not started
                    z[:size, lane] = 1.0
                    y[:size, lane] = 0.0
        for lane in range(count):
            r, k = lane // n, row[lane]
            z0 = vz[first[c, 0], lane] * first_counts[c, 0]
            y0 = vy[first[c, 0], lane] * first_counts[c, 0]
            for d in range(1, num_succ):
                z0 += vz[first[c, d], lane] * first_counts[c, d]
                y0 += vy[first[c, d], lane] * first_counts[c, d]
            value = y0 / z0
            mean[r, k] = value + horizon[k] * low[lane]
            failed[r, k] = not lowest[lane] > 0.0
            sure[r, k] = z0 > 0.0 and np.isfinite(value)
    safe = longest * wmin > floor
    for r in range(sets):
        for k in range(num_rows):
            failed[r, k] = (failed[r, k] and not safe) or not sure[r, k]
