"""Label assortativity per step of agents on the same or adjacent nodes (Newman 2003)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from .columns import _compact
from .index import K, NotApplicable, _Index, _origin_note, _undefined, per_index


def _edge_arrays(edges: Any, num_nodes: int, metric: str) -> tuple[np.ndarray, np.ndarray, int]:
    """Directed adjacency in CSR form (both directions, self-loops dropped)."""
    if edges is None:
        raise NotApplicable(
            f"{metric} needs the graph: pass edges=(E, 2) node pairs (provenance world.edges)"
        )
    arr = np.asarray(edges)
    if arr.size == 0:
        arr = arr.reshape(0, 2)
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{metric}: edges must be an (E, 2) integer array, got shape {arr.shape}")
    if (arr < 0).any():
        raise ValueError(f"{metric}: edges must hold non-negative node indices")
    arr = arr[arr[:, 0] != arr[:, 1]].astype(np.int64)
    size = max(num_nodes, int(arr.max()) + 1 if len(arr) else 0)
    src = np.concatenate([arr[:, 0], arr[:, 1]])
    dst = np.concatenate([arr[:, 1], arr[:, 0]])
    pair = np.unique(src * size + dst)  # duplicate edges count once
    src, dst = pair // size, pair % size
    indptr = np.zeros(size + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=size), out=indptr[1:])
    return indptr, dst, size


def _positions(sorted_keys: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Index of each query in ``sorted_keys`` (unique, ascending), -1 where absent."""
    top = int(sorted_keys[-1]) + 1 if len(sorted_keys) else 0
    if top <= 4 * (len(query) + len(sorted_keys)) + 1024:
        lookup = np.full(top + 1, -1, dtype=np.int64)
        lookup[sorted_keys] = np.arange(len(sorted_keys))
        return lookup[np.minimum(query, top)]  # query >= top -> the -1 sentinel
    pos = np.minimum(np.searchsorted(sorted_keys, query), len(sorted_keys) - 1)
    return np.where(sorted_keys[pos] == query, pos, -1)


CHUNK = 1 << 16
"""Occupied (step, node) cells paired at once: bounds the pairing's memory (whole steps)."""


@per_index
def _assortativity(ix: _Index, edges: Any) -> dict[str, np.ndarray]:
    ix.need_agents(2)
    node = ix.node()
    indptr, dst, size = _edge_arrays(edges, int(node.max()) + 1, ix.metric)
    m = ix.num_steps

    # occupied (step, node) cells with their label histograms, (C,) and (C, K)
    cells, cell_of, occupancy = _compact(ix.step_code * size + node)
    num_cells = len(cells)
    # counts are exact integers in any width: the narrowest whose products of two cells'
    # counts (the same-label ends between them) fit
    most = int(occupancy.max(initial=0))
    small = np.int16 if most < 181 else np.int32 if most < 46_000 else np.int64
    hist = np.zeros((num_cells, K), dtype=small)
    key = cell_of  # reused: each row's (cell, label) slot of hist
    key *= K
    key += ix.label
    np.add.at(hist.reshape(-1), key, small(1))  # no (C · K) 64-bit temporary
    del key, cell_of
    cell_step = cells // size
    ends, diagonal, row = np.empty(m), np.empty(m), np.empty((m, K))
    # cells are sorted by step, and a cell meets only cells of its own step: pair them a
    # block of whole steps at a time (every per-step sum then adds the same terms in the
    # same order as over all cells at once)
    first = np.searchsorted(cell_step, np.arange(m + 1))  # each step's first cell
    lo = 0
    while lo < m:
        hi = max(lo + 1, int(np.searchsorted(first, first[lo] + CHUNK, side="right")) - 1)
        hi = min(hi, m)
        block = slice(int(first[lo]), int(first[hi]))
        ends[lo:hi], diagonal[lo:hi], row[lo:hi] = _assortativity_block(
            cells[block] - lo * size, occupancy[block], hist[block], indptr, dst, size, hi - lo
        )
        lo = hi
    with np.errstate(invalid="ignore", divide="ignore"):
        share = row / ends[:, None]
        expected = (share * share).sum(axis=1)
        r = (diagonal / ends - expected) / (1.0 - expected)
    # one label among the pairs' ends (expected = 1) or no pair: r is 0/0
    defined = (ends > 0) & (1.0 - expected > 1e-12)
    return {
        "pairs": (ends / 2).round().astype(np.int64),
        "assortativity": np.where(defined, r, np.nan),
    }


def _assortativity_block(
    cells: np.ndarray,
    occupancy: np.ndarray,
    hist: np.ndarray,
    indptr: np.ndarray,
    dst: np.ndarray,
    size: int,
    m: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-step pair ends, same-label ends and label rows of a block of whole steps.

    ``cells`` (C,) are the block's occupied cells (step · size + node, ascending, the step
    counted within the block: 0..m-1), ``hist`` (C, K) their label counts.
    """
    num_cells = len(cells)
    cell_step, cell_node = cells // size, cells % size

    # every occupied cell meets the occupied cells on adjacent nodes at the same step
    degree = indptr[cell_node + 1] - indptr[cell_node]
    source = np.repeat(np.arange(num_cells), degree)
    offset = np.arange(len(source)) - np.repeat(np.cumsum(degree) - degree, degree)
    neighbour = dst[np.repeat(indptr[cell_node], degree) + offset]
    target = _positions(cells, cell_step[source] * size + neighbour)
    hit = target >= 0
    source, target = source[hit], target[hit]

    # an agent's pairs: the others on its node plus everyone on adjacent nodes
    near = np.bincount(source, weights=occupancy[target], minlength=num_cells)
    agent_degree = occupancy - 1 + near
    ends = np.bincount(cell_step, weights=occupancy * agent_degree, minlength=m)
    # Σ_a hist[c, a] · hist[c', a] over adjacent occupied cells, a cell's K counts read as
    # one row; and Σ_a hist (hist - 1) within a cell (integers: exact in any order)
    same_label = np.einsum("ij,ij->i", np.take(hist, source, axis=0), np.take(hist, target, axis=0))
    own = np.einsum("ij,ij->i", hist, hist) - occupancy
    diagonal = np.bincount(cell_step, weights=own, minlength=m) + np.bincount(
        cell_step[source], weights=same_label, minlength=m
    )
    # a_a ∝ Σ over agents of label a of their degree: one (step, label) bin per count
    keys = (cell_step * K)[:, None] + np.arange(K)
    weights = hist * agent_degree[:, None]
    row = np.bincount(keys.ravel(), weights=weights.ravel(), minlength=m * K).reshape(m, K)
    return ends, diagonal, row


def assortativity(traces: pd.DataFrame, edges: Any = None) -> pd.DataFrame:
    r"""Label assortativity per step: do agents on the same or neighbouring nodes feel alike?

    At each step, agents i ≠ j form a pair when they stand on the same node or on nodes joined
    by an edge. ``e_ab`` is the fraction of (ordered) pair ends with labels (a, b), each pair
    counted both ways, ``a_a = Σ_b e_ab``, and Newman's coefficient is
    ``r = (Σ_a e_aa − Σ_a a_a²) / (1 − Σ_a a_a²)``: 1 when pairs always share a label, 0 when
    labels mix as by chance, negative when neighbours differ. Computed from node × label
    counts without listing the pairs: ``Σ_b e_ab ∝ Σ_{i: label a} deg_i`` and
    ``Σ_a e_aa ∝ Σ_i #{neighbours of i with i's label}``. NaN (with ``pairs`` beside it) at a
    step with no pair or with one label among all pair ends (r = 0/0). Needs at least 2
    agents per run and the graph's ``edges``.

    Reference: Newman 2003, "Mixing patterns in networks", Physical Review E 67:026126, eq. 2
    (networkx's ``attribute_assortativity_coefficient`` computes the same on an explicit graph).

    Parameters
    ----------
    edges : array (E, 2) of int
        The world graph's edges over the trace's node indices (self-loops ignored).

    Returns
    -------
    DataFrame per (run_id, t): ``condition``, ``run_id``, ``t``, ``agents``, ``pairs``
    (unordered), ``assortativity``.
    """
    ix = _Index(traces, "assortativity")
    frame = ix.step_frame(agents=ix.agents_per_step, **_assortativity(ix, edges))
    _origin_note(frame, traces)
    return _undefined(frame, "assortativity", "no neighbouring pair, or one label among pairs")
