"""What the agents saw of each other (:class:`Seen`), and which of it each group reads.

A group reads every label its agents saw for contagion when any of them feels it
(``contagion > 0``), and the labels seen by its agents with theory of mind for ToM;
:func:`route_pairs` finds both once per step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..social import NUM_LABELS
from .groups import Population


@dataclass(frozen=True)
class Seen:
    """What everyone saw of the others this step, as sparse parallel arrays (COO).

    Attributes
    ----------
    observer : np.ndarray, shape (m,), int64
        The observing agent's row in the population (sorted, by convention).
    sender : np.ndarray, shape (m,), int64
        The sender's agent number (>= 0) in the caller's own numbering, e.g. the env's: the
        step never reads it, so a sender may be an agent outside this population (one driven
        by another policy).
    label : np.ndarray, shape (m,), int64
        The label shown, an index into :data:`social_affect.emotion.LABELS`.
    node : np.ndarray, shape (m,), int64
        The node where the sender felt it.
    """

    observer: np.ndarray
    sender: np.ndarray
    label: np.ndarray
    node: np.ndarray

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("observer", "sender", "label", "node"):
            array = np.asarray(getattr(self, name))
            if array.size == 0:
                array = array.astype(np.int64).reshape(0)
            if array.ndim != 1 or not np.issubdtype(array.dtype, np.integer):
                raise ValueError(
                    f"Seen.{name} must be a 1-D integer array, got {array.dtype} {array.shape}"
                )
            arrays[name] = array.astype(np.int64, copy=False)
        sizes = {a.size for a in arrays.values()}
        if len(sizes) != 1:
            raise ValueError(
                "Seen arrays must be parallel; got sizes "
                + ", ".join(f"{k}={v.size}" for k, v in arrays.items())
            )
        label = arrays["label"]
        if label.size and (label.min() < 0 or label.max() >= NUM_LABELS):
            raise ValueError(f"Seen.label must lie in 0..{NUM_LABELS - 1}, got {label}")
        for name, array in arrays.items():
            object.__setattr__(self, name, array)

    @classmethod
    def empty(cls) -> Seen:
        """Nobody saw anybody."""
        none = np.zeros(0, dtype=np.int64)
        return cls(none, none, none, none)

    @property
    def size(self) -> int:
        """m, the number of seen labels."""
        return self.observer.size


@dataclass(frozen=True, eq=False)
class Pairs:
    """Some of the seen labels, one group's, by their positions in a :class:`Seen`.

    Attributes
    ----------
    seen : Seen
    observer_row : np.ndarray or None, shape (m,)
        Every seen label's observer row in the observer's own group; None when no group
        reads labels this step.
    index : np.ndarray or None, shape (m',), int64
        The positions of these labels in ``seen``; None for all of them, in order (then the
        arrays below are ``seen``'s own, never copies).
    """

    seen: Seen
    observer_row: np.ndarray | None
    index: np.ndarray | None

    @property
    def size(self) -> int:
        """m', the number of labels."""
        return self.seen.size if self.index is None else self.index.size

    def _take(self, array: np.ndarray) -> np.ndarray:
        return array if self.index is None else array[self.index]

    @property
    def rows(self) -> np.ndarray:
        """Each label's observer row in the group, shape (m',)."""
        return self._take(self.observer_row)

    @property
    def nodes(self) -> np.ndarray:
        """Where each label was felt, shape (m',)."""
        return self._take(self.seen.node)

    @property
    def labels(self) -> np.ndarray:
        """Each label, shape (m',)."""
        return self._take(self.seen.label)

    @property
    def senders(self) -> np.ndarray:
        """Who showed each label, shape (m',)."""
        return self._take(self.seen.sender)

    def split(self, mask: np.ndarray) -> tuple[Pairs, Pairs]:
        """These labels where ``mask`` (m',) is False, and where it is True."""
        if mask.all():
            return Pairs(self.seen, self.observer_row, _NO_PAIRS), self
        index = np.arange(self.seen.size) if self.index is None else self.index
        return (
            Pairs(self.seen, self.observer_row, index[~mask]),
            Pairs(self.seen, self.observer_row, index[mask]),
        )

    def label_cells(self) -> np.ndarray:
        """``row * NUM_LABELS + label`` of each label: a cell of a (g, NUM_LABELS) table."""
        return self.rows * NUM_LABELS + self.labels


_NO_PAIRS = np.zeros(0, dtype=np.int64)


def route_pairs(pop: Population, seen: Seen) -> list[tuple[Pairs, Pairs]]:
    """For each group, the labels it reads for contagion and those it reads with ToM.

    Contagion pulls with every label a group's agents saw; theory of mind reads those seen
    by its agents with ``tom``. A group that neither feels contagion nor has ToM, or a step
    where nobody saw anybody, reads none: no O(m) work at all.
    """
    social = [
        bool(seen.size) and bool(group.tom.any() or (group.contagion > 0).any())
        for group in pop.groups
    ]
    if not any(social):
        seen_group = seen_row = None
    elif len(pop.groups) == 1:  # one group holds every agent in order: rows are agents
        seen_group, seen_row = None, seen.observer
    else:
        seen_group, seen_row = pop.group_of[seen.observer], pop.row_of[seen.observer]
    routes = []
    for gi, group in enumerate(pop.groups):
        if not social[gi]:
            pairs = tom_pairs = _NO_PAIRS
        elif seen_group is None:  # one group: every pair is this group's
            pairs = None
            tom_pairs = None if group.tom.all() else np.flatnonzero(group.tom[seen_row])
        else:
            pairs = np.flatnonzero(seen_group == gi)
            tom_pairs = pairs if group.tom.all() else pairs[group.tom[seen_row[pairs]]]
        routes.append((Pairs(seen, seen_row, pairs), Pairs(seen, seen_row, tom_pairs)))
    return routes
