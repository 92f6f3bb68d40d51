"""One multi-agent run's trace, recorded step by step into arrays and assembled once.

:class:`TraceLog` is what :class:`experiments.simulation.SocialPolicy` records into. The
layout is columnar from the start, never a row (dict or object) per agent-step:

* every per-agent column (node, action, the floats of the population step, ...) is one
  preallocated (T, b) array, row t written at step t (one contiguous copy per column and
  step); the trace's agent-major row order (agent r, then t) is its transpose, raveled once
  at assembly;
* the object posteriors are one (T, b, S) block when every agent has the same S (slice t,
  the step's (b, S) posteriors, one contiguous copy at step t), moved to agent-major rows by
  one transposing copy at assembly;
* the labels seen, a variable number per row, are kept as each step's COO pairs (observer
  rows sorted, each observer's senders in order; packed into a few large buffers, see
  :class:`_PairStore`) and moved to their rows once, at the end,
  by a counting sort: pair p of step t, observer o, goes to ``start[o, t] + p - first_t[o]``
  with ``start`` the running count of pairs over rows in (agent, t) order and ``first_t[o]``
  the position of o's first pair within step t. That is the stable order a sort of the rows
  ``o T + t`` would give, found in O(pairs) without sorting.

String columns are built by Arrow from codes (``take`` on the few distinct names), and every
column is one contiguous Arrow array, so the table is the one the row-by-row assembly gave.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pyarrow as pa

from social_affect.emotion import LABELS
from social_affect.jit import kernel
from social_affect.population import Seen
from social_affect.temporal import TEMPORAL_EMOTIONS, temporal_codes
from social_affect.traces import COLUMN_TYPES, MULTI_AGENT_COLUMNS, MULTI_AGENT_SCHEMA, run_id

_FLOATS = tuple(name for name, dtype in COLUMN_TYPES.items() if dtype == pa.float64())
"""Every float column of the trace: the population step's field of the same name."""
_INTS = ("node", "action", "display", "label", "mood_label")
_SEEN = (
    ("seen_agents", "sender", np.int64),
    ("seen_labels", "label", np.int64),
    ("seen_nodes", "node", np.int64),
    ("seen_label_prob", "prob", np.float64),
)
_LABEL_NAMES = pa.array(LABELS, type=pa.string())
_TEMPORAL_NAMES = pa.array(TEMPORAL_EMOTIONS, type=pa.string())


class TraceLog:
    """Per-step arrays of one policy's agents, assembled into the tidy trace by :meth:`table`.

    Parameters
    ----------
    population : Population
        The policy's agents (their groups say how the posteriors are laid out).
    names : list of str
        The agents' names, in row order (``agent_<i>``).
    steps : int
        At most this many steps are recorded (the run's T).
    identity : dict
        ``scenario``, ``condition``, ``seed`` and ``episode`` of the run.
    terminate_on_find : bool
        Whether an agent's rows end at its find.
    """

    def __init__(
        self,
        population: Any,
        names: list[str],
        steps: int,
        identity: dict[str, Any],
        terminate_on_find: bool,
    ) -> None:
        b = len(names)
        self.population, self.names, self.identity = population, names, identity
        self.terminate_on_find = terminate_on_find
        self.t = 0
        # (T, b): row t is step t, written contiguously; .T gives the (b, T) views
        self._present = np.empty((steps, b), dtype=bool)
        self._visible = np.empty((steps, b), dtype=bool)
        self._ints = {name: np.empty((steps, b), dtype=np.int64) for name in _INTS}
        self._floats = {name: np.empty((steps, b), dtype=np.float64) for name in _FLOATS}
        self._counts = np.zeros((steps, b), dtype=np.int64)  # labels seen per (t, agent)
        self._pairs = _PairStore(steps, b, getattr(population, "num_nodes", None))
        sizes = {group.num_states for group in population.groups}
        self.q = np.empty((steps, b, sizes.pop())) if len(sizes) == 1 else None
        self.q_rows: list[list[np.ndarray]] = []  # per step, one row per agent, when S differs
        self.seen: list[dict[str, Any]] = []  # per step: the pairs, observer-sorted (packed)

    # (b, T) views of the (T, b) step rows, for the assembly
    @property
    def present(self) -> np.ndarray:
        return self._present.T

    @property
    def visible(self) -> np.ndarray:
        return self._visible.T

    @property
    def ints(self) -> dict[str, np.ndarray]:
        return {name: values.T for name, values in self._ints.items()}

    @property
    def floats(self) -> dict[str, np.ndarray]:
        return {name: values.T for name, values in self._floats.items()}

    @property
    def counts(self) -> np.ndarray:
        return self._counts.T

    def record(
        self,
        present: np.ndarray,
        nodes: np.ndarray,
        visible: np.ndarray,
        seen: Seen,
        result: Any,
        display: np.ndarray,
    ) -> None:
        """Step t's arrays (each shape (b,), the pairs (m,)), copied into the log."""
        t = self.t
        self._present[t] = present
        self._visible[t] = visible
        ints = self._ints
        ints["node"][t] = nodes
        ints["action"][t] = result.action
        ints["display"][t] = display
        ints["label"][t] = result.label
        ints["mood_label"][t] = result.mood_label
        for name in _FLOATS:
            self._floats[name][t] = getattr(result, name)
        self._record_beliefs(t, result)
        self.seen.append(self._pairs.add(t, seen, result.seen_label_prob, self._counts[t]))
        self.t = t + 1

    def _record_beliefs(self, t: int, result: Any) -> None:
        population = self.population
        b = len(self.names)
        if self.q is None:  # agents of different S: one row each
            self.q_rows.append([result.q_object(i) for i in range(b)])
        elif len(population.groups) == 1:
            self.q[t] = result.beliefs.q[0][:b]
        else:
            for group, q in zip(population.groups, result.beliefs.q, strict=True):
                self.q[t, group.agents] = q

    # ---- assembly ----------------------------------------------------------------------

    def _keep(self) -> np.ndarray:
        """(b, t) rows of the trace: agents present, and with ``terminate_on_find`` not past
        their find."""
        steps = self.t
        keep = self.present[:, :steps]
        if self.terminate_on_find:
            # An agent's trace ends at its find. A reset cannot end an agent, so the env ends
            # one that starts on its object in step 1, and that step still brings it an
            # observation (t = 1): past the find, so not a row.
            found = np.logical_or.accumulate(self.visible[:, :steps], axis=1)
            found_before = np.zeros_like(found)
            found_before[:, 1:] = found[:, :-1]
            keep = keep & ~found_before
        return keep

    def table(self) -> pa.Table:
        """The recorded rows as an Arrow table (:data:`MULTI_AGENT_SCHEMA`), agent-major."""
        steps, b = self.t, len(self.names)
        if steps == 0:
            return MULTI_AGENT_SCHEMA.empty_table()
        keep2 = self._keep()
        keep = keep2.ravel()
        every = bool(keep.all())
        rows = int(keep.sum()) if not every else keep.size

        def flat(array: np.ndarray) -> np.ndarray:  # (b, T) -> the kept rows, agent-major
            values = array[:, :steps].ravel()
            return values if every else values[keep]

        visible = self.visible[:, :steps]
        found = np.logical_or.accumulate(visible, axis=1)
        agent_codes = np.repeat(np.arange(b, dtype=np.int64), steps)
        t_of = np.tile(np.arange(steps, dtype=np.int64), b)
        identity = self.identity
        name, condition, seed = identity["scenario"], identity["condition"], identity["seed"]
        columns: dict[str, Any] = {
            "run_id": _repeated(run_id(name, seed, condition), rows),
            "scenario": _repeated(name, rows),
            "seed": np.full(rows, seed, dtype=np.int64),
            "agent": _names(pa.array(self.names, type=pa.string()), _at(agent_codes, keep)),
            "t": _at(t_of, keep),
            "visible": flat(visible),
            "found": flat(found),
            "label": _names(_LABEL_NAMES, flat(self.ints["label"])),
            "q_object": self._q_column(keep2),
            "condition": _repeated(condition, rows),
            "episode": np.full(rows, identity["episode"], dtype=np.int64),
            **self._seen_lists(keep2),
            "temporal_emotion": _names(
                _TEMPORAL_NAMES, flat(temporal_codes(self.floats["free_energy"][:, :steps]))
            ),
            "mood_label": _names(_LABEL_NAMES, flat(self.ints["mood_label"])),
        }
        for column in ("node", "action", "display"):
            columns[column] = flat(self.ints[column])
        for column in _FLOATS:
            columns[column] = flat(self.floats[column])
        arrays = [_arrow(columns[c], COLUMN_TYPES[c]) for c in MULTI_AGENT_SCHEMA.names]
        return pa.Table.from_arrays(arrays, schema=MULTI_AGENT_SCHEMA)

    def _q_column(self, keep2: np.ndarray) -> pa.Array:
        steps, keep = self.t, keep2.ravel()
        if self.q is not None:  # one S for everyone: (T, b, S), moved to rows once
            size = self.q.shape[2]
            if keep.all():
                block = self.q[:steps].transpose(1, 0, 2).reshape(-1, size)  # one copy
            else:
                agent, t = np.nonzero(keep2)  # the kept rows, agent-major
                block = self.q[t, agent]
            offsets = np.arange(block.shape[0] + 1, dtype=np.int32) * size
            return pa.ListArray.from_arrays(pa.array(offsets), pa.array(block.reshape(-1)))
        kept = [self.q_rows[t][r] for r, t in zip(*np.nonzero(keep2), strict=True)]
        return _list(
            np.array([row.size for row in kept], dtype=np.int64),
            np.concatenate(kept) if kept else np.empty(0),
            pa.float64(),
        )

    def _seen_lists(self, keep2: np.ndarray) -> dict[str, pa.Array]:
        """The pairs of every step as per-row lists, rows in (agent, t) order (module
        docstring: a counting sort)."""
        steps = self.t
        counts = self.counts[:, :steps] * keep2  # a dropped row lists nothing
        start = np.zeros(counts.size + 1, dtype=np.int64)
        np.cumsum(counts.ravel(), out=start[1:])
        total = int(start[-1])
        out = {column: np.empty(total, dtype=dtype) for column, _, dtype in _SEEN}
        rows_start = start[:-1].reshape(counts.shape)
        for t, pairs in enumerate(self.seen):
            seen_t = self.counts[:, t]  # every pair of step t, a dropped row's too
            if not pairs["size"]:
                continue
            first = np.cumsum(seen_t) - seen_t  # where each observer's pairs begin in step t
            dest = np.repeat(rows_start[:, t] - first, seen_t) + np.arange(seen_t.sum())
            kept = None if keep2[:, t].all() else np.repeat(keep2[:, t], seen_t)
            if kept is not None:
                dest = dest[kept]
            for column, key, _ in _SEEN:
                values = pairs[key]
                if values is None:  # no label of the step was read with ToM
                    out[column][dest] = np.nan
                else:
                    out[column][dest] = values if kept is None else values[kept]
        lengths = counts.ravel()[keep2.ravel()]
        return {
            column: _list(lengths, out[column], MULTI_AGENT_COLUMNS[column].value_type)
            for column, _, _ in _SEEN
        }


class _PairStore:
    """Every step's seen pairs, packed into a few large buffers (no per-step allocation).

    The log keeps the pairs of all T steps until assembly; kept as each step's own int64
    arrays they are 40 bytes a pair of fresh memory every step. Here each step's pairs are
    copied, in one kernel pass (:func:`_pack_pairs`), into the free end of a chunk: senders
    and nodes as int16 when the run's agent and node numbers fit in it (else int32), labels
    as int8 (exact: the pass checks that every value fits, else the step keeps int64
    copies), and ToM's probabilities only when some are not NaN. The observer column is not
    kept: the pass counts each observer's pairs into the step's row of the log's counts,
    which is all the assembly needs (the pairs are observer-sorted). A chunk holds ``pairs
    of the step x steps left`` pairs (at least :data:`_MIN_CHUNK`), so a run of steps of
    similar size fills about one.
    """

    def __init__(self, steps: int, num_agents: int, num_nodes: int | None) -> None:
        self.steps = steps
        small = int(np.iinfo(np.int16).max)
        self.dtypes = {
            "sender": np.int16 if num_agents <= small else np.int32,
            "label": np.int8,
            "node": np.int16 if num_nodes is not None and num_nodes <= small else np.int32,
            "prob": np.float64,
        }
        self.chunk: dict[str, np.ndarray] = {}
        self.used = 0

    def add(self, t: int, seen: Seen, prob: Any, counts: np.ndarray) -> dict[str, Any]:
        """Pack step ``t``'s pairs (observer-sorted first if need be); fill ``counts`` (b,),
        zeros on entry, with each observer's number of pairs; the packed columns as views."""
        columns = {
            "observer": np.ascontiguousarray(seen.observer, dtype=np.int64),
            "sender": np.ascontiguousarray(seen.sender, dtype=np.int64),
            "label": np.ascontiguousarray(seen.label, dtype=np.int64),
            "node": np.ascontiguousarray(seen.node, dtype=np.int64),
            "prob": np.ascontiguousarray(prob, dtype=np.float64),
        }
        m = columns["observer"].shape[0]
        if m == 0:
            return {"size": 0}
        if self.used + m > self.chunk.get("sender", _NO_PAIRS).shape[0]:
            size = max(m * (self.steps - t), _MIN_CHUNK)
            self.chunk = {key: np.empty(size, dtype=dtype) for key, dtype in self.dtypes.items()}
            self.used = 0
        span = slice(self.used, self.used + m)
        out = {key: chunk[span] for key, chunk in self.chunk.items()}
        packed = (out["sender"], out["label"], out["node"])
        status = _pack_pairs(*columns.values(), counts, *packed, *self._bounds())
        if status & _OUTSIDE:
            counts[:] = 0
            observer = columns["observer"]
            raise ValueError(f"seen.observer must lie in 0..{counts.shape[0] - 1}, got {observer}")
        if status & _UNSORTED:  # keep each observer's sender order
            order = np.argsort(columns["observer"], kind="stable")
            columns = {key: values[order] for key, values in columns.items()}
            counts[:] = 0
            status = _pack_pairs(*columns.values(), counts, *packed, *self._bounds())
        self.used += m
        if status & _WIDE:  # some value does not fit its packed dtype: int64 copies
            out.update({key: columns[key].copy() for key in ("sender", "label", "node")})
        if status & _READ:
            out["prob"][:] = columns["prob"]
        else:  # the chunk's memory is left untouched
            out["prob"] = None
        return {"size": m, **out}

    def _bounds(self) -> tuple[int, int, int, int]:
        """The ranges of the packed sender and node dtypes."""
        sender, node = np.iinfo(self.dtypes["sender"]), np.iinfo(self.dtypes["node"])
        return int(sender.min), int(sender.max), int(node.min), int(node.max)


_NO_PAIRS = np.empty(0)
_MIN_CHUNK = 4096  # pairs
_UNSORTED, _WIDE, _READ, _OUTSIDE = 1, 2, 4, 8
""":func:`_pack_pairs`'s status bits: observers out of order, a value too wide for its
packed dtype, a probability that is not NaN, an observer outside the rows."""


@kernel
def _pack_pairs(
    observer, sender, label, node, prob, counts, sender_out, label_out, node_out, *bounds
):  # pragma: no cover
    """Count each observer's pairs into ``counts`` and copy the integer columns into the
    packed ``*_out`` arrays, whose ranges ``bounds`` gives (sender low, high, node low,
    high); the status bits of :data:`_OUTSIDE` and :data:`_UNSORTED` (either stops the
    pass: then nothing is valid), :data:`_WIDE` and :data:`_READ`."""
    s_low, s_high, w_low, w_high = bounds
    status = 0
    last = observer[0]
    num_rows = counts.shape[0]
    for p in range(observer.shape[0]):
        o = observer[p]
        if o < 0 or o >= num_rows:
            return _OUTSIDE
        if o < last:
            return _UNSORTED
        last = o
        counts[o] += 1
        s, k, w = sender[p], label[p], node[p]
        if s < s_low or s > s_high or k < -128 or k > 127 or w < w_low or w > w_high:
            status |= _WIDE
        sender_out[p] = s
        label_out[p] = k
        node_out[p] = w
        if prob[p] == prob[p]:
            status |= _READ
    return status


def _at(values: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """``values`` (one per (agent, t) row) at the kept rows."""
    return values if keep.all() else values[keep]


def _list(lengths: np.ndarray, values: np.ndarray, value_type: pa.DataType) -> pa.Array:
    """A list array of rows of the given lengths over the concatenated ``values``."""
    if values.size > np.iinfo(np.int32).max:
        raise ValueError("a trace list column holds too many values for one table")
    offsets = np.zeros(lengths.size + 1, dtype=np.int32)
    np.cumsum(lengths, out=offsets[1:])
    return pa.ListArray.from_arrays(pa.array(offsets), pa.array(values, type=value_type))


def _repeated(value: str, rows: int) -> pa.Array:
    return pa.array([value], type=pa.string()).take(np.zeros(rows, dtype=np.int64))


def _names(names: pa.Array, codes: np.ndarray) -> pa.Array:
    """The string of each code, a plain (not dictionary) string array."""
    return names.take(pa.array(codes, type=pa.int64()))


def _arrow(values: Any, dtype: pa.DataType) -> pa.Array:
    if isinstance(values, pa.Array):
        return values
    return pa.array(values, type=dtype)


__all__ = ["TraceLog"]
