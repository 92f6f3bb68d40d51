"""The validated, frozen generative model of a factorised discrete POMDP.

Symbols follow the active-inference literature (and pymdp):

* ``A[m]``: likelihood of modality m, shape ``(O_m, *[S_f for f in A_dependencies[m]])``;
  columns sum to one over the outcome axis.
* ``B[f]``: transitions of factor f, shape ``(S_f, S_f, U_f)`` with
  ``B[f][s_next, s_prev, u]``; columns sum to one over ``s_next``.
* ``C[m]``: preferences over outcomes of modality m, shape ``(O_m,)``, as logits:
  ``log P(o | C) = log_softmax(C[m])``.
* ``D[f]``: prior over the initial state of factor f, shape ``(S_f,)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .emotion import log_softmax
from .validation import require_detection, require_int

_TOLERANCE = 1e-8


def _frozen_array(x: np.ndarray, name: str) -> np.ndarray:
    array = np.array(x, dtype=float)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} contains NaN or inf")
    array.setflags(write=False)
    return array


def _check_distribution(array: np.ndarray, name: str, axis: int = 0) -> None:
    if (array < 0).any():
        raise ValueError(f"{name} has negative entries (min {array.min():.3g}); must be >= 0")
    sums = array.sum(axis=axis)
    if sums.size == 0:
        return
    worst = float(sums.flat[int(np.argmax(np.abs(sums - 1.0)))])
    if abs(worst - 1.0) > _TOLERANCE:
        raise ValueError(
            f"{name} is not normalised over axis {axis}: a column sums to {worst:.6g} "
            "(must sum to 1)"
        )


@dataclass(frozen=True, eq=False)
class GenerativeModel:
    """A factorised discrete POMDP, checked once at construction and immutable after.

    Parameters
    ----------
    A : sequence of np.ndarray
        ``A[m]`` of shape ``(O_m, *[S_f for f in A_dependencies[m]])``.
    B : sequence of np.ndarray
        ``B[f]`` of shape ``(S_f, S_f, U_f)``.
    C : sequence of np.ndarray
        ``C[m]`` of shape ``(O_m,)``, preference logits.
    D : sequence of np.ndarray
        ``D[f]`` of shape ``(S_f,)``.
    A_dependencies : sequence of sequence of int, optional
        Factors each modality depends on, in increasing order; default: all factors.
    factor_names, modality_names : sequence of str, optional
    state_labels : sequence of sequence of str, optional
        One label per state of each factor.
    outcome_labels : sequence of sequence of str, optional
        One label per outcome of each modality.

    Raises
    ------
    ValueError
        For non-normalised columns, mismatched shapes, negative, NaN or inf entries.
    """

    A: tuple[np.ndarray, ...]
    B: tuple[np.ndarray, ...]
    C: tuple[np.ndarray, ...]
    D: tuple[np.ndarray, ...]
    A_dependencies: tuple[tuple[int, ...], ...] | None = None
    factor_names: tuple[str, ...] | None = None
    modality_names: tuple[str, ...] | None = None
    state_labels: tuple[tuple[str, ...], ...] | None = None
    outcome_labels: tuple[tuple[str, ...], ...] | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("A", "B", "C", "D"):
            value = getattr(self, name)
            if isinstance(value, np.ndarray) and value.dtype == object and value.ndim == 1:
                set_(self, name, list(value))  # pymdp-style object array of arrays
            elif isinstance(value, np.ndarray):
                raise TypeError(
                    f"{name} must be a sequence of arrays (one per "
                    f"{'modality' if name in 'AC' else 'factor'}), got a single numpy array"
                )
        A = tuple(_frozen_array(a, f"A[{m}]") for m, a in enumerate(self.A))
        B = tuple(_frozen_array(b, f"B[{f}]") for f, b in enumerate(self.B))
        C = tuple(_frozen_array(c, f"C[{m}]") for m, c in enumerate(self.C))
        D = tuple(_frozen_array(d, f"D[{f}]") for f, d in enumerate(self.D))
        if not A or not B:
            raise ValueError("a model needs at least one modality (A) and one factor (B)")
        num_factors = len(B)
        if len(D) != num_factors:
            raise ValueError(f"D has {len(D)} factors but B has {num_factors}")
        if len(C) != len(A):
            raise ValueError(f"C has {len(C)} modalities but A has {len(A)}")
        num_states = []
        for f, b in enumerate(B):
            if b.ndim != 3 or b.shape[0] != b.shape[1]:
                raise ValueError(f"B[{f}] must have shape (S, S, U), got {b.shape}")
            if b.shape[2] < 1:
                raise ValueError(f"B[{f}] needs at least one control state")
            _check_distribution(b, f"B[{f}]")
            num_states.append(b.shape[0])
        for f, d in enumerate(D):
            if d.shape != (num_states[f],):
                raise ValueError(f"D[{f}] must have shape ({num_states[f]},), got {d.shape}")
            _check_distribution(d, f"D[{f}]")
        deps = self.A_dependencies
        if deps is None:
            deps = tuple(tuple(range(num_factors)) for _ in A)
        deps = tuple(tuple(int(f) for f in dep) for dep in deps)
        if len(deps) != len(A):
            raise ValueError(f"A_dependencies has {len(deps)} entries for {len(A)} modalities")
        for m, (a, dep) in enumerate(zip(A, deps, strict=True)):
            if (
                not dep
                or list(dep) != sorted(set(dep))
                or not all(0 <= f < num_factors for f in dep)
            ):
                raise ValueError(
                    f"A_dependencies[{m}] = {dep} must be increasing factor indices in "
                    f"0..{num_factors - 1}"
                )
            expected = tuple(num_states[f] for f in dep)
            if a.ndim != 1 + len(dep) or a.shape[1:] != expected:
                raise ValueError(
                    f"A[{m}] must have shape (O, {', '.join(map(str, expected))}), got {a.shape}"
                )
            _check_distribution(a, f"A[{m}]")
            if C[m].shape != (a.shape[0],):
                raise ValueError(f"C[{m}] must have shape ({a.shape[0]},), got {C[m].shape}")
        set_(self, "A", A)
        set_(self, "B", B)
        set_(self, "C", C)
        set_(self, "D", D)
        set_(self, "A_dependencies", deps)
        set_(self, "factor_names", _names(self.factor_names, num_factors, "factor"))
        set_(self, "modality_names", _names(self.modality_names, len(A), "modality"))
        set_(self, "state_labels", _labels(self.state_labels, num_states, "state_labels"))
        set_(
            self,
            "outcome_labels",
            _labels(self.outcome_labels, [a.shape[0] for a in A], "outcome_labels"),
        )

    @property
    def num_states(self) -> tuple[int, ...]:
        """``S_f`` for each factor."""
        return tuple(b.shape[0] for b in self.B)

    @property
    def num_controls(self) -> tuple[int, ...]:
        """``U_f`` for each factor."""
        return tuple(b.shape[2] for b in self.B)

    @property
    def num_obs(self) -> tuple[int, ...]:
        """``O_m`` for each modality."""
        return tuple(a.shape[0] for a in self.A)

    @cached_property
    def log_C(self) -> tuple[np.ndarray, ...]:
        """``log P(o | C) = log_softmax(C[m])`` for each modality, shape ``(O_m,)``."""
        return tuple(_frozen_array(log_softmax(c), "log C") for c in self.C)

    @cached_property
    def A_full(self) -> tuple[np.ndarray, ...]:
        """``A[m]`` broadcast to every factor: shape ``(O_m, S_0, ..., S_{F-1})``."""
        full = []
        for a, dep in zip(self.A, self.A_dependencies, strict=True):
            shape = [a.shape[0]] + [
                self.num_states[f] if f in dep else 1 for f in range(len(self.B))
            ]
            full.append(np.broadcast_to(a.reshape(shape), (a.shape[0], *self.num_states)))
        return tuple(full)


def _names(names: Sequence[str] | None, count: int, kind: str) -> tuple[str, ...]:
    if names is None:
        return tuple(f"{kind}_{i}" for i in range(count))
    names = tuple(str(n) for n in names)
    if len(names) != count:
        raise ValueError(f"{kind}_names has {len(names)} entries, expected {count}")
    return names


def _labels(labels, sizes: Sequence[int], what: str) -> tuple[tuple[str, ...], ...]:
    if labels is None:
        return tuple(tuple(str(i) for i in range(size)) for size in sizes)
    labels = tuple(tuple(str(x) for x in group) for group in labels)
    if [len(group) for group in labels] != list(sizes):
        raise ValueError(f"{what} sizes {[len(g) for g in labels]} do not match {list(sizes)}")
    return labels


def visibility_likelihood(num_nodes: int, detection: float, absent_state: bool) -> np.ndarray:
    """The paper's object-visibility likelihood.

    Parameters
    ----------
    num_nodes : int
        Number of locations N.
    detection : float
        ``p = P(visible | agent on the object)``, in (0.5, 1]; ``1 - p`` is the false-alarm
        rate when the object is elsewhere.
    absent_state : bool
        Whether the object factor has an extra last state "absent" (never visible).

    Returns
    -------
    np.ndarray, shape (2, N, S_object)
        ``A[o, i, j]`` with o = 0 visible, 1 not visible; agent at i, object at j.
    """
    detection = require_detection(detection)
    require_int("num_nodes", num_nodes, 1)
    num_object = num_nodes + int(absent_state)
    visible = np.full((num_nodes, num_object), 1.0 - detection)
    visible[np.arange(num_nodes), np.arange(num_nodes)] = detection
    if absent_state:
        visible[:, -1] = 0.0
    return np.stack([visible, 1.0 - visible])
