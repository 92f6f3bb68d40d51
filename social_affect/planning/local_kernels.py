"""Row-by-row kernels of the recursion on the local sets (:mod:`.local`): plan, ``q_pi · G``,
the per-node EFE on each row's union, and the spread of successor values over the controls.

Each kernel runs the same sums as its numpy reference, in the same order, for one row at a
time: the numpy versions in :mod:`.local` gather every row's level into (K, M_l) arrays and
pass over them once per successor column and per level, where a kernel keeps one row's
levels (a few dozen doubles) in cache. They read the layout's tables by each row's current
node (:meth:`.local.LocalLayout.packed`), so a batch needs no gather indices of its own.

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


@kernel
def plan_rows(
    g, current, gamma, horizon, pos, succ, cnt, sizes, first, first_counts, rescale, floor,
    values, failed,
):  # fmt: skip
    """First-action values ``values`` (K, D) and ``failed`` (K,) of :func:`.local.local_plan`
    from the per-node EFE ``g`` (K, M) on each row's union."""
    num_rows, width = g.shape
    num_succ = first.shape[1]
    if num_rows == 0:
        return
    longest, wmin = horizon.max(), np.inf
    for k in range(num_rows):
        low = g[k].min()
        for m in range(width):
            w = (g[k, m] - low) * -gamma[k]
            if not w >= wmin:  # smaller, or NaN (which stays, as in numpy's min)
                wmin = w if wmin == wmin else wmin
    safe = longest * wmin > floor
    weights = np.empty(width)
    cur = np.empty(width)
    nxt = np.empty(width)
    for k in range(num_rows):
        c = current[k]
        low = g[k].min()
        for m in range(width):
            weights[m] = np.exp((g[k, m] - low) * -gamma[k])
        lowest = 1.0
        started = False
        for lev in range(longest - 1, 0, -1):
            for m in range(sizes[lev]):  # values at level lev + 1
                v = weights[pos[lev, c, m]]
                nxt[m] = v * cur[m] if started else v
            size = sizes[lev - 1]
            for m in range(size):
                acc = nxt[succ[lev - 1, 0, c, m]] * cnt[lev - 1, 0, c, m]
                for d in range(1, num_succ):
                    acc += nxt[succ[lev - 1, d, c, m]] * cnt[lev - 1, d, c, m]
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
        for m in range(sizes[0]):
            v = weights[pos[0, c, m]]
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
    g, current, gamma, horizon, pos, succ, cnt, sizes, first, first_counts, rescale, floor,
    mean, failed,
):  # fmt: skip
    """``q_pi · G`` ``mean`` (R, K) and ``failed`` (R, K) of :func:`.local.local_expectation`
    from R per-node EFEs ``g`` (R, K, M) on each row's union, by the pair (Z, Y)."""
    sets, num_rows, width = g.shape
    num_succ = first.shape[1]
    if num_rows == 0:
        return
    longest, wmin = horizon.max(), np.inf
    for r in range(sets):
        for k in range(num_rows):
            low = g[r, k].min()
            for m in range(width):
                w = (g[r, k, m] - low) * -gamma[k]
                if not w >= wmin:
                    wmin = w if wmin == wmin else wmin
    safe = longest * wmin > floor
    weights = np.empty(width)
    shifted = np.empty(width)
    z = np.empty(width)
    y = np.empty(width)
    vz = np.empty(width)
    vy = np.empty(width)
    for r in range(sets):
        for k in range(num_rows):
            c = current[k]
            low = g[r, k].min()
            for m in range(width):
                s = g[r, k, m] - low
                shifted[m] = s
                weights[m] = np.exp(s * -gamma[k])
            lowest = 1.0
            started = False
            for lev in range(longest, 0, -1):
                for m in range(sizes[lev - 1]):  # the values at level lev
                    at = pos[lev - 1, c, m]
                    w = weights[at]
                    a = w * z[m] if started else w
                    b = a * shifted[at]
                    if started:
                        b += w * y[m]
                    vz[m] = a
                    vy[m] = b
                if lev == 1:
                    break
                size = sizes[lev - 2]
                for m in range(size):
                    za = vz[succ[lev - 2, 0, c, m]] * cnt[lev - 2, 0, c, m]
                    ya = vy[succ[lev - 2, 0, c, m]] * cnt[lev - 2, 0, c, m]
                    for d in range(1, num_succ):
                        za += vz[succ[lev - 2, d, c, m]] * cnt[lev - 2, d, c, m]
                        ya += vy[succ[lev - 2, d, c, m]] * cnt[lev - 2, d, c, m]
                    z[m] = za
                    y[m] = ya
                if rescale:
                    top = z[:size].max()
                    for m in range(size):
                        z[m] /= top
                        y[m] /= top
                if not safe:
                    for m in range(size):
                        if not z[m] >= lowest:
                            lowest = z[m] if lowest == lowest else lowest
                if horizon[k] <= lev - 1:  # this row's recursion has not started
                    z[:size] = 1.0
                    y[:size] = 0.0
                started = True
            z0 = vz[first[c, 0]] * first_counts[c, 0]
            y0 = vy[first[c, 0]] * first_counts[c, 0]
            for d in range(1, num_succ):
                z0 += vz[first[c, d]] * first_counts[c, d]
                y0 += vy[first[c, d]] * first_counts[c, d]
            if z0 != z0 or lowest != lowest:
                lowest = np.nan
            elif z0 < lowest:
                lowest = z0
            value = y0 / z0
            mean[r, k] = value + horizon[k] * low
            failed[r, k] = not lowest > 0.0 or not np.isfinite(value)


@kernel
def node_efe_rows(belief, present, current, union, p, log_c, guard, tiny, out):
    """:func:`social_affect.population.acting.node_efe` of ``belief`` (K, S) on each row's
    union, into ``out`` (K, M): the same operations, in the same order, per entry."""
    num_rows, width = out.shape
    slope = 2.0 * p - 1.0
    gap = log_c[0] - log_c[1]
    for k in range(num_rows):
        offset = (1.0 - p) * present[k]
        c = current[k]
        for m in range(width):
            visible = belief[k, union[c, m]] * slope
            visible += offset
            unseen = 1.0 - visible
            if guard:
                log_visible = np.log(max(visible, tiny))
                log_unseen = np.log(max(unseen, tiny))
            else:
                log_visible = np.log(visible)
                log_unseen = np.log(unseen)
            out[k, m] = (log_visible * visible + log_unseen * unseen) - visible * gap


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
