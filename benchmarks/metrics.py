"""Every collective metric over a 1,000,000-row trace table, timed, with peak memory.

The table: 1,000 agents × 1,000 steps in one run, random walks on a 32×32 grid (about one
agent per node), each agent seeing the others on its own and the four adjacent nodes (about
five a step, the sparse ``seen_*`` lists), with the columns the metrics read and no
``q_object``. Every entry of ``social_affect.metrics.METRICS`` runs on it, plus
``step_metrics``; the paired contagion metrics need a baseline condition, so for those the same
rows are relabelled as two runs of one seed (agents 0–499 ``baseline``, 500–999
``contagion``, those two columns categoricals). The ``seen_*`` lists are Arrow list columns
(offsets and values, no object per row); ``--object-lists`` gives one numpy array per row
instead. Building the table is not timed.

The metrics run as ``analyse`` runs them: one pass over all of them inside
``social_affect.metrics.shared_index()``, so the first metric on a table builds its index
(integer codes, checked columns, flattened lists) and the later ones, and repeated
per-step results (``step_metrics`` after ``synchrony`` …), reuse it. The total is the best
of ``--repeats`` such passes (timeit's convention: other processes on the machine only ever
add time), each pass in a fresh block; the per-metric lines are that pass's. Peak memory is
the peak resident set size during that pass, the table itself included: the memory freed
while building the table is handed back to the OS, then the kernel's peak mark is reset
(``/proc/self/clear_refs``; elsewhere, the whole process's ``ru_maxrss``); the resident
size before the metrics is printed beside it. ``--traced`` adds a pass under
``tracemalloc`` for the metrics' own peak allocation (slow).

Run: ``python benchmarks/metrics.py [--agents 1000] [--steps 1000] [--side 32] [--repeats 3]``
Last line: ``metrics over <rows> rows: X s, Y MB peak``.

``--analyse`` instead runs the ``contagion_sweep`` preset into a temporary folder (a local
pool, as ``social-affect sweep`` does), times it, then times ``social-affect analyse`` of it
(default options: no per-cell figures, PNG) in the same process, and prints
``analyse contagion_sweep: X s (sweep itself Y s)`` as its last line. Both are wall-clock
times of one call each, so they share whatever else the machine is doing; the line before
gives the analysis's CPU time (this process, and the two it forks to draw the figures),
which other processes move less. The sweep imports most of what the analysis needs
(pandas, scipy.stats), so the analysis's line holds little import time.
"""

from __future__ import annotations

import argparse
import gc
import resource
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from social_affect import metrics as M
from social_affect.emotion import LABELS, label_index, polar


def grid_edges(side: int) -> np.ndarray:
    node = np.arange(side * side).reshape(side, side)
    right = np.stack([node[:, :-1].ravel(), node[:, 1:].ravel()], axis=1)
    down = np.stack([node[:-1, :].ravel(), node[1:, :].ravel()], axis=1)
    return np.concatenate([right, down])


def _split(values: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    cells = np.empty(len(lengths), dtype=object)
    cells[:] = np.split(values, np.cumsum(lengths)[:-1])
    return cells


def _arrow_lists(values: np.ndarray, lengths: np.ndarray) -> pd.Series:
    """The rows' lists as one Arrow list column (offsets + values: no object per row)."""
    offsets = np.zeros(len(lengths) + 1, dtype=np.int32)
    np.cumsum(lengths, out=offsets[1:])
    return pd.Series(pd.arrays.ArrowExtensionArray(pa.ListArray.from_arrays(offsets, values)))


def synthetic_traces(
    agents: int, steps: int, side: int, seed: int = 0, object_lists: bool = False
) -> pd.DataFrame:
    """Random walks on a side×side grid with smooth affect and the sparse seen lists.

    The ``seen_*`` lists are Arrow list columns (``pd.ArrowDtype``), or with
    ``object_lists`` one numpy array per row (what ``DataFrame.to_pandas`` gives by default).
    """
    rng = np.random.default_rng(seed)
    num_nodes = side * side
    moves = np.array([[0, 0], [0, 1], [0, -1], [1, 0], [-1, 0]])
    row = np.empty((agents, steps), dtype=np.int64)
    col = np.empty((agents, steps), dtype=np.int64)
    row[:, 0], col[:, 0] = rng.integers(0, side, agents), rng.integers(0, side, agents)
    step = moves[rng.integers(0, len(moves), (agents, steps))]
    for t in range(1, steps):  # setup only: a walk is sequential in t
        row[:, t] = np.clip(row[:, t - 1] + step[:, t, 0], 0, side - 1)
        col[:, t] = np.clip(col[:, t - 1] + step[:, t, 1], 0, side - 1)
    node = row * side + col

    # affect: a shared slow wave plus per-agent AR(1) noise
    phase = rng.uniform(0, 2 * np.pi, (agents, 1))
    wave = np.sin(np.linspace(0, 12 * np.pi, steps)[None, :] + 0.3 * phase)
    noise = rng.normal(0, 0.3, (agents, steps)).cumsum(axis=1) * 0.05
    valence = np.clip(0.6 * wave + noise, -1, 1)
    arousal = np.clip(0.6 * np.cos(np.linspace(0, 7 * np.pi, steps))[None, :] - noise, -1, 1)
    radius, angle = polar(valence, arousal)
    label = label_index(angle)

    # who sees whom at t: the others on the closed grid neighbourhood of one's node at t
    t_of = np.broadcast_to(np.arange(steps), (agents, steps)).ravel()
    flat_node = node.ravel()
    key = t_of * num_nodes + flat_node
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    observers, senders = [], []
    for dr, dc in moves:
        r2, c2 = row.ravel() + dr, col.ravel() + dc
        inside = (r2 >= 0) & (r2 < side) & (c2 >= 0) & (c2 < side)
        target = t_of * num_nodes + r2 * side + c2
        lo = np.searchsorted(sorted_key, target, side="left")
        hi = np.searchsorted(sorted_key, target, side="right")
        count = np.where(inside, hi - lo, 0)
        obs = np.repeat(np.arange(len(key)), count)
        start = np.repeat(lo - np.cumsum(count) + count, count)
        observers.append(obs)
        senders.append(order[start + np.arange(len(obs))])
    observer = np.concatenate(observers)
    sender_row = np.concatenate(senders)
    keep = observer != sender_row
    observer, sender_row = observer[keep], sender_row[keep]
    sort = np.lexsort((sender_row // steps, observer))
    observer, sender_row = observer[sort], sender_row[sort]
    sender_agent = sender_row // steps
    # the label shown with the sender's previous move (its own label at t - 1; t = 0: none)
    sender_prev = np.maximum(sender_row - 1, sender_agent * steps)
    first = (sender_row % steps) == 0
    observer, sender_agent, sender_prev = (
        observer[~first],
        sender_agent[~first],
        sender_prev[~first],
    )
    lengths = np.bincount(observer, minlength=agents * steps)
    seen_labels = label.ravel()[sender_prev]
    seen_prob = rng.uniform(0.05, 0.6, len(observer))
    lists = _split if object_lists else _arrow_lists

    frame = pd.DataFrame(
        {
            "run_id": "bench-contagion-seed0",
            "scenario": "bench",
            "condition": "contagion",
            "seed": np.int64(0),
            "agent": np.repeat(np.asarray([f"agent_{i}" for i in range(agents)], object), steps),
            "t": t_of.astype(np.int64),
            "node": flat_node,
            "found": (rng.random((agents, steps)) < 0.002).cumsum(axis=1).ravel() > 0,
            "valence": valence.ravel(),
            "arousal": arousal.ravel(),
            "radius": radius.ravel(),
            "angle_deg": angle.ravel(),
            "label": np.asarray(LABELS, dtype=object)[label.ravel()],
            "seen_agents": lists(sender_agent, lengths),
            "seen_labels": lists(seen_labels, lengths),
            "seen_nodes": lists(flat_node[sender_prev], lengths),
            "seen_label_prob": lists(seen_prob, lengths),
        }
    )
    return frame


def two_conditions(traces: pd.DataFrame, agents: int) -> pd.DataFrame:
    """The same rows as a baseline run and a contagion run of one seed (half the agents each).

    The two relabelled columns are categoricals (two values each); every other column is
    shared with ``traces``.
    """
    number = pd.Series(traces["agent"].unique()).str.slice(6).astype(np.int64).to_numpy()
    code = pd.factorize(traces["agent"], sort=False)[0]
    base = number[code] < agents // 2
    names = {
        "condition": ["contagion", "baseline"],
        "run_id": ["bench-contagion-seed0", "bench-baseline-seed0"],
    }
    return traces.assign(
        **{
            column: pd.Categorical.from_codes(base.astype(np.int8), categories=values)
            for column, values in names.items()
        }
    )


def _release_freed_memory() -> None:
    """Hand memory freed while building the table back to the OS (glibc, Arrow's pool)."""
    gc.collect()
    pa.default_memory_pool().release_unused()
    try:
        import ctypes

        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass


PAIRED = {"contagion_paired", "contagion_vs_baseline"}


def run_all(traces, relabelled, edges, repeats: int = 1) -> tuple[float, list, float]:
    """Every metric once, as ``analyse`` calls them: inside one ``shared_index`` block, so
    the first metric on a table builds its index and the rest reuse it. Best of ``repeats``
    such passes (each with a fresh block): (the pass's seconds, per metric (name, seconds in
    that pass, rows out), the least CPU seconds of a pass)."""
    calls = [
        (name, metric, relabelled if name in PAIRED else traces)
        for name, metric in M.METRICS.items()
    ]
    calls.append(("step_metrics", M.step_metrics, traces))
    best_total, best, best_cpu = float("inf"), [], float("inf")
    for _ in range(repeats):
        timings = []
        start, cpu = time.perf_counter(), time.process_time()
        with M.shared_index():
            for name, function, table in calls:
                begin = time.perf_counter()
                out = function(table, edges=edges)
                timings.append((name, time.perf_counter() - begin, len(out)))
        total = time.perf_counter() - start
        best_cpu = min(best_cpu, time.process_time() - cpu)
        if total < best_total:
            best_total, best = total, timings
    return best_total, best, best_cpu


def _peak_rss_mb() -> float:
    """The process's peak resident set size so far, in MB (``VmHWM``, else ``ru_maxrss``)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    scale = 1024 if sys.platform != "darwin" else 1024 * 1024  # ru_maxrss: KiB on Linux
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / scale


def _current_rss_mb() -> float:
    """The process's resident set size now, in MB (``VmRSS``; NaN where unavailable)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def _reset_peak_rss() -> bool:
    """Reset the peak-RSS mark to the current RSS (Linux ≥ 4.0); False where unsupported."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


def analyse_against_sweep() -> tuple[float, float, float, float]:
    """Seconds to run the contagion_sweep preset into a temporary folder, then to analyse it
    (wall-clock both), and the analysis's CPU seconds (less moved by other load) in this
    process and in the processes it forks to draw the figures."""
    import os
    import tempfile

    from experiments.cli import main as cli

    os.environ.setdefault("MPLBACKEND", "Agg")
    with tempfile.TemporaryDirectory() as folder:
        sweep, out = Path(folder) / "sweep", Path(folder) / "analysis"
        start = time.perf_counter()
        if cli(["sweep", "contagion_sweep", "--out", str(sweep)]) != 0:
            raise SystemExit("the sweep failed")
        swept = time.perf_counter() - start
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        start, cpu = time.perf_counter(), time.process_time()
        if cli(["analyse", str(sweep), "--out", str(out)]) != 0:
            raise SystemExit("analyse failed")
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        drawing = (after.ru_utime + after.ru_stime) - (children.ru_utime + children.ru_stime)
        return wall, swept, cpu, drawing


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--side", type=int, default=32, help="grid side (nodes = side²)")
    parser.add_argument("--repeats", type=int, default=3, help="calls per metric (best kept)")
    parser.add_argument("--traced", action="store_true", help="also trace allocations")
    parser.add_argument(
        "--object-lists",
        action="store_true",
        help="seen_* lists as one numpy array per row instead of Arrow list columns",
    )
    parser.add_argument(
        "--analyse", action="store_true", help="time analyse of contagion_sweep against the sweep"
    )
    args = parser.parse_args()
    if args.analyse:
        analysed, swept, cpu, drawing = analyse_against_sweep()
        print(
            f"analyse CPU time: {cpu:.1f} s in this process, {drawing:.1f} s in its "
            "figure-drawing processes"
        )
        print(f"analyse contagion_sweep: {analysed:.1f} s (sweep itself {swept:.1f} s)")
        return

    start = time.perf_counter()
    traces = synthetic_traces(args.agents, args.steps, args.side, object_lists=args.object_lists)
    relabelled = two_conditions(traces, args.agents)
    edges = grid_edges(args.side)
    seen = int(M.index._lists(traces, "seen_agents", "benchmark", np.int64)[0].sum())
    print(
        f"table: {len(traces):,} rows ({args.agents} agents × {args.steps} steps, "
        f"{args.side}×{args.side} grid), {seen:,} seen entries, built in "
        f"{time.perf_counter() - start:.1f} s (not timed below)",
        flush=True,
    )

    _release_freed_memory()
    table_mb = _current_rss_mb()
    reset = _reset_peak_rss()
    total, timings, cpu = run_all(traces, relabelled, edges, max(1, args.repeats))
    peak_mb = _peak_rss_mb()
    width = max(len(name) for name, _, _ in timings)
    print(
        f"one pass over every metric, sharing one index per table (best of "
        f"{max(1, args.repeats)} passes; the first metric on a table builds its index):"
    )
    for name, seconds, rows in timings:
        print(f"  {name:<{width}}  {seconds:7.3f} s  ({rows:,} rows out)")

    if args.traced:
        tracemalloc.start()
        run_all(traces, relabelled, edges)
        _, traced_peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        print(f"  peak allocation inside the metrics (traced pass): {traced_peak / 2**20:.0f} MB")

    what = "peak RSS during the metrics, table included" if reset else "peak RSS of the process"
    lists = "numpy arrays per row" if args.object_lists else "Arrow list columns"
    print(f"  ({what}; resident before them: {table_mb:.0f} MB; seen_* as {lists})")
    print(
        f"  (CPU time of the least costly pass: {cpu:.2f} s; BLAS threads as the environment sets)"
    )
    print(f"metrics over {len(traces)} rows: {total:.2f} s, {peak_mb:.0f} MB peak")


if __name__ == "__main__":
    main()
