"""Row-by-row kernels of the recursion on the local sets (:mod:`.local`): plan, ``q_pi · G``,
the per-node EFE on each row's union, and the spread of successor values over the controls.

Each kernel runs the same sums as its numpy reference, in the same order, for one row at a
time: the numpy versions in :mod:`.local` gather every row's level into (K, M_l) arrays and
pass over them once per successor column and per level, where a kernel keeps one row's
levels (a few dozen doubles) in cache. They read the layout's tables by each row's current
node (:meth:`.local.LocalLayout.packed`), so a batch needs no gather indices of its own.
The population step plans with :mod:`.local_lanes`, which does the plan's and ``q_pi · G``'s
operations of these kernels for the rows at one node together; :func:`plan_rows` and
:func:`expectation_rows` are its references (:func:`.local.local_plan_rows`).

What is kept exactly, as the references have it:

* the test of a safe batch, ``longest * min(weights) > floor`` over the whole batch, and, when
  it fails, every row's smallest Z on every level as the underflow test (a row whose horizon
  is below the batch's longest is computed on the levels it skips too, and they count);
* rescaling of Z (and Y) by its largest entry on each level, when the batch's longest horizon
  could overflow;
* NaN: an underflowed level that is rescaled gives NaN, and NaN marks the row failed.

Sums run in the references' order (successor columns left to right, as numpy sums fewer than
8 terms), so results differ from them only where ``exp`` or ``log`` of numba (the C library)
and of numpy differ, at the last bit.
"""

from __future__ import annotations

import numpy as np

from ..jit import kernel

_MEMO = 4
"""How many recent (belief, EFE) pairs :func:`node_efe_rows` keeps per row: a belief is its prior D
reweighted at the few nodes an agent has evidence about, so most entries of a row repeat one
of a handful of values, and an identical input gives identical bits."""


@kernel
def batch_is_safe(g, current, gamma, horizon, union_real, floor):
    """Whether ``longest * min(-gamma (g - min g)) > floor`` over the whole batch of R per-node
    EFEs ``g`` (R, K, M): no Z can underflow, so no row's smallest Z need be watched."""
    sets, num_rows, _ = g.shape
    if num_rows == 0:
        return True
    wmin = np.inf
    for r in range(sets):
        for k in range(num_rows):
            size = union_real[current[k]]  # the padding repeats the first entry
            low = g[r, k, :size].min()
            for m in range(size):
                w = (g[r, k, m] - low) * -gamma[k]
                if not w >= wmin:  # smaller, or NaN (which stays, as in numpy's min)
                    wmin = w if wmin == wmin else wmin
    return horizon.max() * wmin > floor


@kernel
def plan_rows(
    g, current, gamma, horizon, pos, pos_off, succ, cnt, succ_off, sizes, real, union_real,
    first, first_counts, rescale, safe, values, failed,
):  # fmt: skip
    """First-action values ``values`` (K, D) and ``failed`` (K,) of :func:`.local.local_plan`
    from the per-node EFE ``g`` (K, M) on each row's union (``*.packed`` of the layout)."""
    num_rows, width = g.shape
    num_succ = first.shape[1]
    if num_rows == 0:
        return
    longest = horizon.max()
    weights = np.zeros(width)
    cur = np.empty(width)
    nxt = np.empty(width)
    for k in range(num_rows):
        c = current[k]
        low = g[k, : union_real[c]].min()
        for m in range(union_real[c]):
            weights[m] = np.exp((g[k, m] - low) * -gamma[k])
        lowest = 1.0
        started = False
        for lev in range(longest - 1, 0, -1):
            base = pos_off[lev] + c * sizes[lev]
            for m in range(real[lev, c]):  # values at level lev + 1
                v = weights[pos[base + m]]
                nxt[m] = v * cur[m] if started else v
            size = real[lev - 1, c]  # padded entries repeat the first: the same Z
            base = succ_off[lev - 1] + c * sizes[lev - 1] * num_succ
            for m in range(size):
                j = base + m * num_succ
                acc = nxt[succ[j]] * cnt[j]
                for d in range(1, num_succ):
                    acc += nxt[succ[j + d]] * cnt[j + d]
                cur[m] = acc
            if rescale:
                top = cur[:size].max()
                for m in range(size):
                    cur[m] /= top
            if not safe:
                for m in range(size):
                    if not cur[m] >= lowest:  # smaller, or NaN (which stays)
                        lowest = cur[m] if lowest == lowest else lowest
            if horizon[k] <= lev:
                cur[:size] = 1.0
            started = True
        for m in range(real[0, c]):
            v = weights[pos[c * sizes[0] + m]]
            nxt[m] = v * cur[m] if started else v
        for d in range(num_succ):
            values[k, d] = nxt[first[c, d]]
        if not safe:
            for d in range(num_succ):
                if not values[k, d] >= lowest:
                    lowest = values[k, d] if lowest == lowest else lowest
        total = values[k, 0] * first_counts[c, 0]
        for d in range(1, num_succ):
            total += values[k, d] * first_counts[c, d]
        for d in range(num_succ):
            values[k, d] /= total
        failed[k] = not lowest > 0.0


@kernel
def expectation_rows(
    g, current, gamma, horizon, pos, pos_off, succ, cnt, succ_off, sizes, real, union_real,
    first, first_counts, rescale, safe, mean, failed,
):  # fmt: skip
    """``q_pi · G`` ``mean`` (R, K) and ``failed`` (R, K) of :func:`.local.local_expectation`
    from R per-node EFEs ``g`` (R, K, M) on each row's union, by the pair (Z, Y); the R
    beliefs of a row run together, sharing its tables' reads."""
    sets, num_rows, width = g.shape
    num_succ = first.shape[1]
    if num_rows == 0:
        return
    longest = horizon.max()
    weights = np.zeros((sets, width))
    shifted = np.zeros((sets, width))
    work = np.empty((4, sets, width))
    z, y, vz, vy = work[0], work[1], work[2], work[3]
    low = np.empty(sets)
    lowest = np.empty(sets)
    for k in range(num_rows):
        c = current[k]
        for r in range(sets):
            low[r] = g[r, k, : union_real[c]].min()
            for m in range(union_real[c]):
                s = g[r, k, m] - low[r]
                shifted[r, m] = s
                weights[r, m] = np.exp(s * -gamma[k])
            lowest[r] = 1.0
        started = False
        for lev in range(longest, 0, -1):
            base = pos_off[lev - 1] + c * sizes[lev - 1]
            for m in range(real[lev - 1, c]):  # the values at level lev
                at = pos[base + m]
                for r in range(sets):
                    w = weights[r, at]
                    a = w * z[r, m] if started else w
                    b = a * shifted[r, at]
                    if started:
                        b += w * y[r, m]
                    vz[r, m] = a
                    vy[r, m] = b
            if lev == 1:
                break
            size = real[lev - 2, c]
            base = succ_off[lev - 2] + c * sizes[lev - 2] * num_succ
            for m in range(size):
                j = base + m * num_succ
                for r in range(sets):
                    za = vz[r, succ[j]] * cnt[j]
                    ya = vy[r, succ[j]] * cnt[j]
                    for d in range(1, num_succ):
                        za += vz[r, succ[j + d]] * cnt[j + d]
                        ya += vy[r, succ[j + d]] * cnt[j + d]
                    z[r, m] = za
                    y[r, m] = ya
            for r in range(sets):
                if rescale:
                    top = z[r, :size].max()
                    for m in range(size):
                        z[r, m] /= top
                        y[r, m] /= top
                if not safe:
                    for m in range(size):
                        if not z[r, m] >= lowest[r]:
                            lowest[r] = z[r, m] if lowest[r] == lowest[r] else lowest[r]
                if horizon[k] <= lev - 1:  # this row's recursion has not started
                    z[r, :size] = 1.0
                    y[r, :size] = 0.0
            started = True
        for r in range(sets):
            z0 = vz[r, first[c, 0]] * first_counts[c, 0]
            y0 = vy[r, first[c, 0]] * first_counts[c, 0]
            for d in range(1, num_succ):
                z0 += vz[r, first[c, d]] * first_counts[c, d]
                y0 += vy[r, first[c, d]] * first_counts[c, d]
            least = lowest[r]
            if z0 != z0 or least != least:
                least = np.nan
            elif z0 < least:
                least = z0
            value = y0 / z0
            mean[r, k] = value + horizon[k] * low[r]
            failed[r, k] = not least > 0.0 or not np.isfinite(value)


@kernel
def node_efe_rows(belief, present, current, union, union_real, p, log_c, guard, tiny, out):
    """:func:`social_affect.population.acting.node_efe` of ``belief`` (K, S) on each row's
    union, into ``out`` (K, M): the same operations, in the same order, per entry."""
    num_rows, width = out.shape
    slope = 2.0 * p - 1.0
    gap = log_c[0] - log_c[1]
    seen_q = np.empty(_MEMO)
    seen_g = np.empty(_MEMO)
    next_slot = 0
    for k in range(num_rows):
        offset = (1.0 - p) * present[k]
        c = current[k]
        seen_q[:] = np.nan  # a row's beliefs repeat a few values: their EFE is computed once
        for m in range(union_real[c]):
            q = belief[k, union[c, m]]
            slot = -1
            if q != 0.0:  # (0.0 and -0.0 compare equal: never cached)
                for i in range(_MEMO):
                    if seen_q[i] == q:
                        slot = i
            if slot >= 0:
                out[k, m] = seen_g[slot]
                continue
            visible = q * slope
            visible += offset
            unseen = 1.0 - visible
            if guard:
                log_visible = np.log(max(visible, tiny))
                log_unseen = np.log(max(unseen, tiny))
            else:
                log_visible = np.log(visible)
                log_unseen = np.log(unseen)
            value = (log_visible * visible + log_unseen * unseen) - visible * gap
            out[k, m] = value
            seen_q[next_slot] = q
            seen_g[next_slot] = value
            next_slot = (next_slot + 1) % _MEMO
        for m in range(union_real[c], width):  # the padding repeats the first node
            out[k, m] = out[k, 0]


@kernel
def spread_rows(values, current, slot, out):
    """``out[k, u] = values[k, slot[current[k], u]]``: successor values (K, D) over the U
    controls (:meth:`.tables.NodeTables.spread_over_controls`)."""
    num_rows, num_controls = out.shape
    for k in range(num_rows):
        c = current[k]
        for u in range(num_controls):
            out[k, u] = values[k, slot[c, u]]


@kernel
def draw_rows(values, current, slot, alpha, draws, rows, action):
    """For each row index k in ``rows``: the control drawn from the successor values
    ``values[k]`` (K, D) as :func:`social_affect.population.acting._select_batch` does —
    ``(v / max v) ** alpha`` spread over the controls, the first control whose cumulative
    weight exceeds ``draw`` times the total — into ``action[k]``."""
    num_succ = values.shape[1]
    num_controls = slot.shape[1]
    scaled = np.empty(num_succ)
    cdf = np.empty(num_controls)
    for k in rows:
        top = values[k].max()
        exponent = alpha[k]
        for d in range(num_succ):
            x = values[k, d] / top
            # numpy's fast paths for an array to a scalar power, else the C library's pow
            if exponent == 1.0:
                scaled[d] = x
            elif exponent == 2.0:
                scaled[d] = x * x
            elif exponent == 0.5:
                scaled[d] = np.sqrt(x)
            else:
                scaled[d] = x**exponent
        c = current[k]
        running = 0.0
        for u in range(num_controls):
            running += scaled[slot[c, u]]
            cdf[u] = running
        target = draws[k] * running
        below = 0
        for u in range(num_controls):
            if cdf[u] <= target:
                below += 1
        action[k] = min(below, num_controls - 1)
