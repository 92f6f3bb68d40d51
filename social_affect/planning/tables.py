"""Per-node EFE tables of a model whose one controllable factor is deterministic and known.

:class:`NodeTables` holds what the exact recursion (:mod:`.recursion`) needs: the one-step
EFE ingredients given each state of the controllable factor, its transition counts, and the
successor and path layouts the recursion gathers along.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from ..emotion import entropy
from ..inference import joint_distribution
from ..model import GenerativeModel
from .efe import _joint_outcome_likelihood, _utility_per_state
from .local import LocalLayout, build_layout
from .reductions import last_axis_sum


def controllable_factor(model: GenerativeModel) -> int | None:
    """Index of the single factor with more than one control state, else None."""
    controllable = [f for f, u in enumerate(model.num_controls) if u > 1]
    return controllable[0] if len(controllable) == 1 else None


@dataclass(frozen=True)
class NodeTables:
    """EFE ingredients for a known state ``j`` of the controllable factor c.

    Only modalities that depend on some other factor carry information (given j, the rest
    are independent of the hidden states), so the mutual information is taken over those;
    expected utility sums over every modality.

    Attributes
    ----------
    factor : int
        The controllable factor c.
    likelihood : np.ndarray, shape (O', N, X')
        Joint likelihood of the informative modalities given (j, other states x').
    outcome_entropy : np.ndarray, shape (N, X')
    utility : np.ndarray, shape (N, X')
    next_state : np.ndarray, shape (N, U), int64
        ``next_state[i, u]``: where control u takes state i.
    transition_counts : np.ndarray, shape (N, N)
        ``T[i, j]``: number of controls that take i to j.
    static_others : bool
        True when every other factor's B is the identity, so their belief, and ``g``, is the
        same at every step of a rollout.
    """

    factor: int
    likelihood: np.ndarray
    outcome_entropy: np.ndarray
    utility: np.ndarray
    next_state: np.ndarray
    transition_counts: np.ndarray
    static_others: bool

    @property
    def num_states(self) -> int:
        """N, the number of states of the controllable factor."""
        return self.next_state.shape[0]

    @cached_property
    def transition_counts_t(self) -> np.ndarray:
        """``T.T``, contiguous, for ``values @ T.T``."""
        out = np.ascontiguousarray(self.transition_counts.T)
        out.setflags(write=False)
        return out

    @cached_property
    def log_largest_row_sum(self) -> float:
        """``ln max_i sum_j T[i, j]``: Z grows by at most this per step of the recursion."""
        return float(np.log(self.transition_counts.sum(axis=1).max()))

    @cached_property
    def successors(self) -> np.ndarray:
        """Shape (N, D): the distinct successors j of each i (``T[i, j] > 0``), increasing.

        D is the largest number of distinct successors (degree + 1 for "go to k" moves);
        shorter rows are padded with their first successor (with count 0), so that every
        column holds the value of some successor.
        """
        return _successor_tables(self.transition_counts)[0]

    @cached_property
    def successor_counts(self) -> np.ndarray:
        """Shape (N, D): ``T[i, successors[i, d]]``, 0 in the padding."""
        return _successor_tables(self.transition_counts)[1]

    @cached_property
    def successor_slot(self) -> np.ndarray:
        """Shape (N, U): the column d of :attr:`successors` that control u leads to from i.

        ``successors[i, successor_slot[i, u]] == next_state[i, u]``, always a counted column.
        """
        succ, counts = self.successors, self.successor_counts
        target = self.next_state[:, :, None]  # (N, U, 1)
        hit = (succ[:, None, :] == target) & (counts[:, None, :] > 0)
        out = np.argmax(hit, axis=2).astype(np.int64)
        out.setflags(write=False)
        return out

    @cached_property
    def control_layout(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """How to spread values at the successors of i over the U controls cheaply.

        Returns
        -------
        common : np.ndarray, shape (N,)
            The successor column most controls of i lead to (staying, for "go to k" moves).
        controls, slots : np.ndarray, shape (N, E)
            The other controls of i and the successor column each leads to; rows with fewer
            than E such controls are padded with a control of ``common`` (rewriting it).
        """
        slot = self.successor_slot
        n, width = slot.shape[0], self.successors.shape[1]
        counts = np.stack([np.bincount(row, minlength=width) for row in slot])
        common = np.argmax(counts, axis=1)
        others = slot != common[:, None]
        size = max(int(others.sum(axis=1).max()), 1)
        controls = np.empty((n, size), dtype=np.int64)
        slots = np.empty((n, size), dtype=np.int64)
        for i in range(n):  # once per table, at construction
            (us,) = np.nonzero(others[i])
            pad = int(np.flatnonzero(~others[i])[0])
            controls[i] = np.concatenate([us, np.full(size - us.size, pad)])
            slots[i] = slot[i, controls[i]]
        for array in (common, controls, slots):
            array.setflags(write=False)
        return common, controls, slots

    def spread_over_controls(
        self, values: np.ndarray, current: np.ndarray, out: np.ndarray | None = None
    ) -> np.ndarray:
        """``values[k, successor_slot[current[k], u]]`` for every control u, shape (K, U).

        Parameters
        ----------
        values : np.ndarray, shape (K, D)
            One value per successor column of each row's current node.
        current : np.ndarray, shape (K,), int
        out : np.ndarray, shape (K, U), optional
            Where to write the result.
        """
        common, controls, slots = self.control_layout
        num_rows, width = values.shape
        num_controls = self.next_state.shape[1]
        if out is None:
            out = np.empty((num_rows, num_controls))
        rows = np.arange(num_rows)
        out[...] = values[rows, common[current]][:, None]
        # a handful of controls per row lead elsewhere: write them over the common value
        flat_out = controls[current] + (rows * num_controls)[:, None]
        flat_in = slots[current] + (rows * width)[:, None]
        out.ravel()[flat_out.ravel()] = values.ravel()[flat_in.ravel()]
        return out

    @cached_property
    def tree_depth(self) -> int:
        """How many of the recursion's last steps run on the tree of paths from the start.

        Step k of the recursion needs ``Z_k`` only at the nodes reachable in k moves. Taken
        along every path (``D ** (L + 1)`` gathered terms per agent for the last L steps) it
        is cheaper than the dense (N, N) product while ``D ** (L + 1) <= N``.
        """
        width, n = self.successors.shape[1], self.num_states
        depth = 0
        while width ** (depth + 2) <= n:
            depth += 1
        return depth

    def path_tree(self, level: int) -> tuple[np.ndarray, np.ndarray]:
        """The nodes reached by every path of ``level`` moves, and the last move's count.

        Returns
        -------
        nodes, counts : np.ndarray, shape (N, D ** level)
            From start i, path p (C order over the ``level`` successor columns) ends at
            ``nodes[i, p]``; ``counts[i, p]`` is the T entry of its last move (0 in padding).
        """
        cache = self.__dict__.setdefault("_path_trees", {})
        if level not in cache:
            if level == 1:
                nodes, counts = self.successors, self.successor_counts
            else:
                parent, _ = self.path_tree(level - 1)
                n = self.num_states
                nodes = self.successors[parent].reshape(n, -1)
                counts = self.successor_counts[parent].reshape(n, -1)
            nodes = np.ascontiguousarray(nodes)
            counts = np.ascontiguousarray(counts)
            nodes.setflags(write=False)
            counts.setflags(write=False)
            cache[level] = nodes, counts
        return cache[level]

    def local_layout(self, horizon: int) -> LocalLayout | None:
        """The sets within ``horizon`` moves of every node (:mod:`.local`), or None where the
        largest of them holds more than half the nodes (the dense recursion is then cheaper).
        """
        cache = self.__dict__.setdefault("_local_layouts", {})
        if horizon not in cache:
            succ, counts = self.successors, self.successor_counts
            cache[horizon] = _cached_layout(
                succ.tobytes(), counts.tobytes(), succ.shape, int(horizon)
            )
        return cache[horizon]

    @cached_property
    def log_successor_counts(self) -> np.ndarray:
        """Shape (N, D): ``ln successor_counts``, ``-inf`` in the padding."""
        counts = self.successor_counts
        out = np.full(counts.shape, -np.inf)
        np.log(counts, out=out, where=counts > 0)
        out.setflags(write=False)
        return out

    def node_efe(self, q_other: np.ndarray) -> np.ndarray:
        """One-step EFE of standing at each j, for a batch of beliefs over the other factors.

        Parameters
        ----------
        q_other : np.ndarray, shape (K, X')
            Joint (product) belief over the other factors, C order.

        Returns
        -------
        np.ndarray, shape (K, N)
        """
        qo = np.einsum("ojx,kx->kjo", self.likelihood, q_other)
        # entropy(qo) with 0 ln 0 = 0 (ln 1 = 0 where Q(o | j) = 0), the same bits, fewer calls
        plogp = np.log(np.where(qo > 0, qo, 1.0))
        plogp *= qo
        information_gain = -last_axis_sum(plogp) - q_other @ self.outcome_entropy.T
        return -information_gain - q_other @ self.utility.T


@lru_cache(maxsize=16)
def _cached_layout(
    successors: bytes, counts: bytes, shape: tuple[int, int], horizon: int
) -> LocalLayout | None:
    """:func:`.local.build_layout` of the successor tables given as bytes, shared by every
    NodeTables of the same graph (a population builds its tables afresh each run)."""
    succ = np.frombuffer(successors, dtype=np.int64).reshape(shape)
    weights = np.frombuffer(counts, dtype=np.float64).reshape(shape)
    return build_layout(succ, weights, horizon, shape[0] // 2)


def _successor_tables(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = counts.shape[0]
    width = int((counts > 0).sum(axis=1).max())
    successors = np.zeros((n, width), dtype=np.int64)
    weights = np.zeros((n, width))
    for i in range(n):  # once per table, at construction
        (js,) = np.nonzero(counts[i])
        successors[i] = js[0]
        successors[i, : js.size] = js
        weights[i, : js.size] = counts[i, js]
    successors.setflags(write=False)
    weights.setflags(write=False)
    return successors, weights


@lru_cache(maxsize=64)
def node_tables(model: GenerativeModel) -> NodeTables:
    """The :class:`NodeTables` of a model with one controllable, deterministic factor."""
    c = controllable_factor(model)
    if c is None:
        raise ValueError("node tables need exactly one controllable factor")
    informative = [
        a for a, dep in zip(model.A_full, model.A_dependencies, strict=True) if dep != (c,)
    ]
    n = model.num_states[c]
    num_other_states = int(np.prod(model.num_states)) // n
    if informative:
        to_front = [np.moveaxis(a, 1 + c, 1) for a in informative]
        likelihood = _joint_outcome_likelihood([a.reshape(a.shape[0], -1) for a in to_front])
        likelihood = likelihood.reshape(likelihood.shape[0], n, num_other_states)
    else:  # every outcome depends on the known state alone: one certain "outcome", no info
        likelihood = np.ones((1, n, num_other_states))
    utility = np.moveaxis(_utility_per_state(model), c, 0).reshape(n, -1)
    next_state = np.argmax(model.B[c], axis=0)  # (N, U): deterministic, so the 1 is unique
    counts = np.zeros((n, n))
    np.add.at(counts, (np.repeat(np.arange(n), next_state.shape[1]), next_state.ravel()), 1.0)
    return NodeTables(
        factor=c,
        likelihood=likelihood,
        outcome_entropy=entropy(np.moveaxis(likelihood, 0, -1)),
        utility=utility,
        next_state=next_state.astype(np.int64),
        transition_counts=counts,
        static_others=all(
            b.shape[2] == 1 and np.array_equal(b[:, :, 0], np.eye(b.shape[0]))
            for f, b in enumerate(model.B)
            if f != c
        ),
    )


def other_factor_beliefs(
    model: GenerativeModel, qs: Sequence[np.ndarray], horizon: int
) -> np.ndarray:
    """Predicted joint belief over the uncontrolled factors at each step 1..H.

    Returns
    -------
    np.ndarray, shape (H, X')
    """
    c = controllable_factor(model)
    others = [np.asarray(q, dtype=float) for f, q in enumerate(qs) if f != c]
    b_others = [b[:, :, 0] for f, b in enumerate(model.B) if f != c]
    steps = []
    for _ in range(horizon):
        others = [b @ q for b, q in zip(b_others, others, strict=True)]
        steps.append(joint_distribution(others).ravel())
    return np.stack(steps)
