"""Expected free energy and the action distribution it implies.

``G`` is expected free energy (lower is better); ``q_pi = softmax(-gamma G + ln E)``, always.
Per predicted step, ``G`` adds ``-(information gain) - (expected utility)``, where the
information gain is the mutual information between the joint hidden state and the joint
outcome of all modalities (as in pymdp 0.0.7's ``spm_MDP_G``) and the expected utility is
``sum_m E_{Q(o_m)}[ln P(o_m | C)]``. Rollouts are "vanilla": beliefs are pushed through B
without updating on imagined outcomes.

Two evaluators give the same action distribution:

* :func:`expected_free_energy` enumerates every policy (the reference);
* :func:`recursive_log_marginals` is the exact backward recursion (docs/design.md) for models
  whose one controllable factor is deterministic and known; :func:`recursion_blocker` says
  when it applies, and :func:`action_marginals` picks it automatically.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from .emotion import entropy
from .inference import joint_distribution
from .model import GenerativeModel
from .validation import require_int, require_number

_ONE_HOT_TOLERANCE = 1e-12
PLANNERS = ("auto", "enumerate", "recursion")


def _joint_outcome_likelihood(a_fulls: Sequence[np.ndarray]) -> np.ndarray:
    """``P(o_1, ..., o_M | s)`` flattened: shape ``(prod O_m, prod S_f)``."""
    num_joint_states = int(np.prod(a_fulls[0].shape[1:])) if a_fulls else 1
    joint = np.ones((1, num_joint_states))
    for a in a_fulls:
        flat = a.reshape(a.shape[0], -1)
        joint = (joint[:, None, :] * flat[None, :, :]).reshape(-1, num_joint_states)
    return joint


@dataclass(frozen=True)
class EfeTables:
    """Per-joint-state ingredients of the one-step EFE, precomputed once per model.

    Attributes
    ----------
    likelihood : np.ndarray, shape (O, X)
        Joint outcome likelihood ``P(o | x)`` over ``O = prod O_m`` outcomes and ``X``
        joint states (C order over the factors).
    outcome_entropy : np.ndarray, shape (X,)
        ``H[P(o | x)]``.
    utility : np.ndarray, shape (X,)
        ``sum_m sum_o A_m[o | x] ln P(o | C_m)``.
    """

    likelihood: np.ndarray
    outcome_entropy: np.ndarray
    utility: np.ndarray

    def step_efe(self, qx: np.ndarray) -> np.ndarray:
        """One-step EFE ``-I(s; o) - EU`` of predicted joint states ``qx``, shape (K, X) → (K,)."""
        qo = qx @ self.likelihood.T
        information_gain = entropy(qo) - qx @ self.outcome_entropy
        return -information_gain - qx @ self.utility


def _utility_per_state(model: GenerativeModel) -> np.ndarray:
    total = np.zeros(model.num_states)
    for a_full, log_c in zip(model.A_full, model.log_C, strict=True):
        total = total + np.tensordot(log_c, a_full, axes=([0], [0]))
    return total


@lru_cache(maxsize=64)
def efe_tables(model: GenerativeModel) -> EfeTables:
    """The :class:`EfeTables` of a model over all its modalities (cached per model object)."""
    likelihood = _joint_outcome_likelihood(model.A_full)
    return EfeTables(
        likelihood=likelihood,
        outcome_entropy=entropy(likelihood.T),
        utility=_utility_per_state(model).ravel(),
    )


def enumerate_policies(num_controls: Sequence[int], horizon: int) -> np.ndarray:
    """Every action sequence of length ``horizon``.

    Returns
    -------
    np.ndarray, shape (P, horizon, F), int64
        ``P = prod(num_controls) ** horizon`` policies in itertools.product order over
        ``(step 0: factor 0, factor 1, ..., step 1: factor 0, ...)`` — pymdp's order.
    """
    horizon = require_int("horizon", horizon, 1)
    sizes = list(num_controls) * horizon
    grid = np.indices(sizes).reshape(len(sizes), -1).T
    return grid.reshape(-1, horizon, len(num_controls)).astype(np.int64)


def _check_qs(model: GenerativeModel, qs: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
    qs = tuple(np.asarray(q, dtype=float) for q in qs)
    if len(qs) != len(model.B) or any(
        q.shape != (s,) for q, s in zip(qs, model.num_states, strict=True)
    ):
        raise ValueError(
            f"qs must hold one marginal per factor with shapes {model.num_states}, got "
            f"{[q.shape for q in qs]}"
        )
    return qs


def expected_free_energy(
    model: GenerativeModel, qs: Sequence[np.ndarray], policies: np.ndarray
) -> np.ndarray:
    """Expected free energy of every policy, by enumeration (the reference evaluator).

    Parameters
    ----------
    model : GenerativeModel
    qs : sequence of np.ndarray
        Current posterior, ``qs[f]`` of shape ``(S_f,)``.
    policies : np.ndarray, shape (P, H, F), int
        Control index per policy, step and factor.

    Returns
    -------
    G : np.ndarray, shape (P,)
        Sum over the H predicted steps of ``-information gain - expected utility``.
    """
    qs = _check_qs(model, qs)
    policies = np.asarray(policies)
    if policies.ndim != 3 or policies.shape[2] != len(model.B):
        raise ValueError(f"policies must have shape (P, H, {len(model.B)}), got {policies.shape}")
    num_policies, horizon, _ = policies.shape
    predicted = [np.broadcast_to(q, (num_policies, q.size)) for q in qs]
    rows = []
    for tau in range(horizon):
        predicted = [
            np.einsum("jip,pi->pj", b[:, :, policies[:, tau, f]], q)
            for f, (b, q) in enumerate(zip(model.B, predicted, strict=True))
        ]
        rows.append(np.concatenate(predicted, axis=1))
    stacked = np.concatenate(rows, axis=0)  # (H * P, sum S_f), step-major
    # Many policies share predicted beliefs (e.g. all "stay" variants): evaluate each once.
    unique, inverse = np.unique(stacked, axis=0, return_inverse=True)
    split = np.cumsum(model.num_states)[:-1]
    unique_joint = np.stack([joint_distribution(np.split(row, split)).ravel() for row in unique])
    terms = efe_tables(model).step_efe(unique_joint)
    return terms[inverse.ravel()].reshape(horizon, num_policies).sum(axis=0)


def policy_posterior(G: np.ndarray, gamma: float, E: np.ndarray | None = None) -> np.ndarray:
    """``q_pi = softmax(-gamma G + ln E)``; E uniform when None. Shape (P,) → (P,)."""
    logits = -float(gamma) * np.asarray(G, dtype=float)
    if E is not None:
        E = np.asarray(E, dtype=float)
        if E.shape != logits.shape or (E < 0).any() or not E.sum() > 0:
            raise ValueError(f"E must be a non-negative vector of shape {logits.shape}")
        with np.errstate(divide="ignore"):
            logits = logits + np.log(E)
    weights = np.exp(logits - logits.max())
    return weights / weights.sum()


def first_action_marginals(
    q_pi: np.ndarray, policies: np.ndarray, num_controls: Sequence[int]
) -> tuple[np.ndarray, ...]:
    """Marginal probability of each factor's first action, ``(U_f,)`` per factor."""
    return tuple(
        np.bincount(policies[:, 0, f], weights=q_pi, minlength=u)
        for f, u in enumerate(num_controls)
    )


# --- the exact recursion --------------------------------------------------------------------


def controllable_factor(model: GenerativeModel) -> int | None:
    """Index of the single factor with more than one control state, else None."""
    controllable = [f for f, u in enumerate(model.num_controls) if u > 1]
    return controllable[0] if len(controllable) == 1 else None


def recursion_blocker(
    model: GenerativeModel, qs: Sequence[np.ndarray], E: np.ndarray | None = None
) -> str | None:
    """Why the exact recursion cannot be used here, or None when it can.

    The recursion needs exactly one controllable factor, with deterministic transitions and
    a one-hot current belief; every other factor uncontrolled; and a uniform policy prior
    over the full set of action sequences.
    """
    blocker = _model_blocker(model)
    if blocker is not None:
        return blocker
    c = controllable_factor(model)
    if abs(float(np.max(qs[c])) - 1.0) > _ONE_HOT_TOLERANCE:
        return f"factor {c}'s current state is not known (its belief is not one-hot)"
    if E is not None and not np.allclose(E, np.ravel(E)[0]):
        return "the policy prior E is not uniform"
    return None


@lru_cache(maxsize=64)
def _model_blocker(model: GenerativeModel) -> str | None:
    c = controllable_factor(model)
    if c is None:
        return "the recursion needs exactly one factor with more than one control state"
    b = model.B[c]
    if not np.all((b == 0.0) | (b == 1.0)):
        return f"factor {c}'s transitions are not deterministic"
    return None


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
        information_gain = entropy(qo) - q_other @ self.outcome_entropy.T
        return -information_gain - q_other @ self.utility.T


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


def recursive_log_marginals(
    node_efe: np.ndarray,
    current: np.ndarray,
    tables: NodeTables,
    gamma: float | np.ndarray,
    horizon: int | np.ndarray | None = None,
) -> np.ndarray:
    """Log marginal of the first action by the exact backward recursion (batched).

    With ``g_k(j)`` the EFE of being at j after step k, a policy's ``G`` is
    ``sum_k g_k(s_k)`` and ``P(u_0) ∝ sum over the remaining controls of exp(-gamma G)``.
    Backward: ``Z_H = 1``, ``Z_k(i) = sum_j T[i, j] exp(-gamma g_k(j)) Z_{k+1}(j)``; then
    ``P(u_0 = u) ∝ exp(-gamma g_0(j_u)) Z_1(j_u)`` with ``j_u = next_state[current, u]``.

    Each agent (row) has its own precision and horizon. The recursion runs in probability
    space; a row whose weights underflow there is recomputed in log space, alone.

    Parameters
    ----------
    node_efe : np.ndarray, shape (K, H_max, N) or (K, 1, N)
        ``g_k(j)`` for K agents; a single step means the same ``g`` at every step.
    current : np.ndarray, shape (K,), int
        Each agent's current state of the controllable factor.
    tables : NodeTables
    gamma : float or np.ndarray, shape (K,)
        Policy precision (> 0), one for all agents or one per agent.
    horizon : int or np.ndarray, shape (K,), optional
        H >= 1, one for all or one per agent; defaults to the length of the step axis of
        ``node_efe``, which must be 1 or the largest horizon.

    Returns
    -------
    np.ndarray, shape (K, U)
        Normalised log marginals of the first control.
    """
    node_efe, current, gamma, horizon = _recursion_inputs(node_efe, current, tables, gamma, horizon)
    marginal, failed = _linear_recursion(node_efe, current, tables, gamma, horizon)
    with np.errstate(divide="ignore"):
        log_marginal = np.log(marginal)
    if failed.any():
        log_marginal[failed] = _log_recursion(
            node_efe[failed], current[failed], tables, gamma[failed], horizon[failed]
        )
    return log_marginal


def recursive_marginals(
    node_efe: np.ndarray,
    current: np.ndarray,
    tables: NodeTables,
    gamma: float | np.ndarray,
    horizon: int | np.ndarray | None = None,
) -> np.ndarray:
    """The first-action marginals of :func:`recursive_log_marginals`, as probabilities.

    The same recursion, without the log and exp round trip for the rows that stay in
    probability space. Arguments as there; returns shape (K, U).
    """
    return plan_batch(node_efe, current, tables, gamma, horizon)[1]


class Scratch:
    """Work arrays reused from call to call, one per name (reallocated when the shape changes).

    Large temporaries cost more to allocate (fresh pages from the system) than to fill; a
    caller stepping the same batch many times keeps one of these. Nothing handed back to a
    caller ever lives in it.
    """

    def __init__(self) -> None:
        self._arrays: dict[str, np.ndarray] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype=np.float64) -> np.ndarray:
        """An uninitialised array of this shape and dtype, the same one each time."""
        array = self._arrays.get(name)
        if array is None or array.shape != shape or array.dtype != dtype:
            array = self._arrays[name] = np.empty(shape, dtype=dtype)
        return array


def plan_batch(
    node_efe: np.ndarray,
    current: np.ndarray,
    tables: NodeTables,
    gamma: float | np.ndarray,
    horizon: int | np.ndarray | None = None,
    scratch: Scratch | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`recursive_marginals`, also giving each row's marginal per successor.

    Arguments as there; ``scratch`` holds reusable work arrays.

    Returns
    -------
    values : np.ndarray, shape (K, D)
        ``P(u)`` of a control u leading to successor column d of the current node
        (:attr:`NodeTables.successors`); NaN in rows that fell back to log space.
    marginal : np.ndarray, shape (K, U)
        The first-action marginal (``values`` spread over the controls, or the log path's).
    failed : np.ndarray, shape (K,), bool
        Rows computed in log space.
    """
    node_efe, current, gamma, horizon = _recursion_inputs(node_efe, current, tables, gamma, horizon)
    with np.errstate(invalid="ignore", divide="ignore", under="ignore"):
        values, failed = _linear_recursion_core(
            node_efe, current, tables, gamma, horizon, scratch or Scratch()
        )
    marginal = tables.spread_over_controls(values, current)
    if failed.any():
        values[failed] = np.nan
        marginal[failed] = np.exp(
            _log_recursion(
                node_efe[failed], current[failed], tables, gamma[failed], horizon[failed]
            )
        )
    return values, marginal, failed


def _recursion_inputs(
    node_efe: np.ndarray,
    current: np.ndarray,
    tables: NodeTables,
    gamma: float | np.ndarray,
    horizon: int | np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validated ``(node_efe, current, gamma, horizon)`` with one gamma and H per row."""
    node_efe = np.asarray(node_efe, dtype=float)
    if node_efe.ndim != 3 or node_efe.shape[2] != tables.num_states:
        raise ValueError(
            f"node_efe must have shape (K, steps, {tables.num_states}), got {node_efe.shape}"
        )
    num_agents, steps, _ = node_efe.shape
    gamma = _per_agent("gamma", gamma, num_agents)
    if gamma.dtype.kind not in "iuf" or not (gamma > 0).all() or not np.isfinite(gamma).all():
        raise ValueError(f"gamma must be a finite number > 0 for every agent, got {gamma}")
    horizon = _per_agent("horizon", steps if horizon is None else horizon, num_agents)
    if horizon.dtype.kind not in "iu" or not (horizon >= 1).all():
        raise ValueError(f"horizon must be an integer >= 1 for every agent, got {horizon}")
    longest = int(horizon.max()) if num_agents else 1
    if steps not in (1, longest):
        raise ValueError(f"node_efe has {steps} steps; expected 1 or the horizon {longest}")
    current = np.asarray(current)
    if current.shape != (num_agents,):
        raise ValueError(f"current must have shape ({num_agents},), got {current.shape}")
    return node_efe, current, gamma.astype(float, copy=False), horizon


def _per_agent(name: str, value, num_agents: int) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype == bool:
        raise ValueError(f"{name} must be numbers, not booleans, got {value!r}")
    if array.ndim == 0:
        return np.full(num_agents, array[()])
    if array.shape != (num_agents,):
        raise ValueError(
            f"{name} must be a scalar or have shape ({num_agents},), got {array.shape}"
        )
    return array


# ln of the largest Z the probability-space recursion may reach without rescaling (e^600)
_SAFE_LOG_SCALE = 600.0


def _shifted_log_weights(node_efe: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """``-gamma (g_k - min_j g_k)``: each step's best node gets log weight 0.

    Subtracting before scaling keeps the numbers that matter (near 0) exact: a constant
    common to every node of a step is common to every policy and cancels in the marginal.
    """
    shifted = node_efe - node_efe.min(axis=2, keepdims=True)
    shifted *= -gamma[:, None, None]
    return shifted


def _successor_sum(values: np.ndarray, tables: NodeTables) -> np.ndarray:
    """``sum_j T[i, j] values[:, j]`` for every i: shape (K, N) → (K, N), one BLAS product."""
    return values @ tables.transition_counts_t


def _linear_recursion(
    node_efe: np.ndarray,
    current: np.ndarray,
    tables: NodeTables,
    gamma: np.ndarray,
    horizon: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Marginals by the recursion in probability space, and which rows underflowed there.

    Each step's weights are scaled by a per-agent constant (their best node gets weight 1)
    and, when the horizon is long enough for Z to overflow, Z is rescaled to a maximum of 1
    after every step: constants common to every policy cancel when the first-action marginal
    is normalised. A row runs only the steps below its own horizon; above it, its Z stays 1.
    The last steps run along the paths from the current node (:attr:`NodeTables.tree_depth`).
    """
    with np.errstate(invalid="ignore", divide="ignore", under="ignore"):
        values, failed = _linear_recursion_core(
            node_efe, current, tables, gamma, horizon, Scratch()
        )
        return tables.spread_over_controls(values, current), failed


def _linear_recursion_core(
    node_efe: np.ndarray,
    current: np.ndarray,
    tables: NodeTables,
    gamma: np.ndarray,
    horizon: np.ndarray,
    scratch: Scratch,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-successor marginals (K, D) in probability space, and the rows that underflowed."""
    num_agents, steps, n = node_efe.shape
    width = tables.successors.shape[1]
    if num_agents == 0:
        return np.zeros((0, width)), np.zeros(0, dtype=bool)
    weights = scratch.get("weights", node_efe.shape)
    np.subtract(node_efe, node_efe.min(axis=2, keepdims=True), out=weights)
    weights *= -gamma[:, None, None]
    np.exp(weights, out=weights)
    lowest = np.ones(num_agents)
    longest, shortest = int(horizon.max()), int(horizon.min())
    depth = min(tables.tree_depth, longest - 1)
    # every weight is <= 1, so Z_k <= (largest row sum of T) ** (H - k): rescaling each step
    # is needed only where that bound could overflow (never at H = 4 on 100 nodes)
    rescale = (longest - 1) * np.log(tables.transition_counts.sum(axis=1).max()) > _SAFE_LOG_SCALE

    def step_weights(k: int) -> np.ndarray:
        return weights[:, k if steps > 1 else 0, :]

    # dense steps: Z_k = T (w_k * Z_{k+1}) at every node, from Z_H = 1
    z = None
    for k in range(longest - 1, depth, -1):
        values = step_weights(k)
        if z is not None:
            values = np.multiply(values, z, out=scratch.get("values", (num_agents, n)))
        z = np.matmul(values, tables.transition_counts_t, out=scratch.get("z", (num_agents, n)))
        if rescale:
            z /= z.max(axis=1, keepdims=True)
        # an underflow in a row that does not need step k only sends that row to log space
        np.minimum(lowest, z.min(axis=1), out=lowest)
        if k >= shortest:  # rows whose horizon is <= k have not started: their Z is 1
            z[horizon <= k] = 1.0
    # the last `depth` steps along every path from the current node: Z_l is only needed at
    # the nodes reachable in l moves, and each path's value is gathered, never a dense product
    offset = (np.arange(num_agents) * n)[:, None]
    nodes, _ = tables.path_tree(depth + 1)
    shape = (num_agents, width ** (depth + 1))
    flat = np.add(nodes[current], offset, out=scratch.get("flat", shape, np.int64))
    # (the last step's values are returned: never a scratch array)
    values = np.take(step_weights(depth), flat, out=scratch.get("paths", shape) if depth else None)
    if z is not None:
        values *= np.take(z, flat, out=scratch.get("paths_z", shape))
    for level in range(depth, 0, -1):
        _, counts = tables.path_tree(level + 1)
        values *= counts[current]
        z_level = values.reshape(num_agents, -1, width).sum(axis=2)
        if rescale:
            z_level /= z_level.max(axis=1, keepdims=True)
        np.minimum(lowest, z_level.min(axis=1), out=lowest)
        if level >= shortest:
            z_level[horizon <= level] = 1.0
        nodes, _ = tables.path_tree(level)
        values = np.take(step_weights(level - 1), nodes[current] + offset) * z_level
    # values: w_0 Z_1 at the successors of the current node; T[current, j] controls lead to
    # successor j, and every successor is reached by some control
    np.minimum(lowest, values.min(axis=1), out=lowest)
    values /= (values * tables.successor_counts[current]).sum(axis=1, keepdims=True)
    return values, ~(lowest > 0.0)  # NaN (0 / 0) counts as failed


def _log_recursion(
    node_efe: np.ndarray,
    current: np.ndarray,
    tables: NodeTables,
    gamma: np.ndarray,
    horizon: np.ndarray,
) -> np.ndarray:
    """The recursion by exact log-sum-exp over each node's successors: safe at any precision.

    ``ln Z`` is shifted to a maximum of 0 per row after every step and the step weights are
    shifted as in :func:`_shifted_log_weights`, so every number stays near the scale of the
    differences that decide the marginal, however large ``gamma * |G|`` is.
    """
    steps = node_efe.shape[1]
    log_weights = _shifted_log_weights(node_efe, gamma)
    log_counts = tables.log_successor_counts
    log_z = np.zeros(node_efe.shape[::2])
    longest = int(horizon.max()) if horizon.size else 1
    for k in range(longest - 1, 0, -1):
        a = log_weights[:, k if steps > 1 else 0, :] + log_z
        terms = a[:, tables.successors] + log_counts  # (K, N, D); padding is -inf
        top = terms.max(axis=2, keepdims=True)
        # shift the large part before adding the small one: (top - max) + ln(sum) keeps the
        # bits that (ln(sum) + top) - max would round away when |top| is huge
        stepped = (top[..., 0] - top[..., 0].max(axis=1, keepdims=True)) + np.log(
            np.exp(terms - top).sum(axis=2)
        )
        log_z = np.where((horizon > k)[:, None], stepped, log_z)
    a0 = log_weights[:, 0, :] + log_z
    logits = np.take_along_axis(a0, tables.next_state[current], axis=1)
    shifted = logits - logits.max(axis=1, keepdims=True)
    return shifted - np.log(np.exp(shifted).sum(axis=1, keepdims=True))


def action_marginals(
    model: GenerativeModel,
    qs: Sequence[np.ndarray],
    horizon: int,
    gamma: float,
    E: np.ndarray | None = None,
    method: str = "auto",
) -> tuple[np.ndarray, ...]:
    """Marginal distribution of each factor's first action under ``q_pi``.

    Parameters
    ----------
    model : GenerativeModel
    qs : sequence of np.ndarray
        Current posterior, ``qs[f]`` of shape ``(S_f,)``.
    horizon : int
        Policy length H >= 1; policies are all ``prod(U)^H`` action sequences.
    gamma : float
        Policy precision.
    E : np.ndarray, shape (P,), optional
        Policy prior; uniform when None.
    method : {"auto", "enumerate", "recursion"}
        ``auto`` uses the recursion exactly when :func:`recursion_blocker` allows it.

    Returns
    -------
    tuple of np.ndarray
        ``(U_f,)`` per factor.
    """
    horizon = require_int("horizon", horizon, 1)
    gamma = require_number("gamma", gamma, positive=True)
    if method not in PLANNERS:
        raise ValueError(f"method must be 'auto', 'enumerate' or 'recursion', got {method!r}")
    qs = _check_qs(model, qs)
    if E is not None:
        num_policies = int(np.prod(model.num_controls)) ** horizon
        E = np.asarray(E, dtype=float)
        if E.shape != (num_policies,) or not np.all(np.isfinite(E)) or (E < 0).any():
            raise ValueError(
                f"E must be a non-negative vector of shape ({num_policies},) (one prior weight "
                f"per policy), got shape {E.shape}"
            )
    blocker = recursion_blocker(model, qs, E)
    if method == "recursion" and blocker is not None:
        raise ValueError(f"the exact recursion does not apply: {blocker}")
    if method == "enumerate" or blocker is not None:
        policies = enumerate_policies(model.num_controls, horizon)
        q_pi = policy_posterior(expected_free_energy(model, qs, policies), gamma, E)
        return first_action_marginals(q_pi, policies, model.num_controls)
    tables = node_tables(model)
    if tables.static_others:
        others = joint_distribution([q for f, q in enumerate(qs) if f != tables.factor]).ravel()
        g = tables.node_efe(others[None])[:, None, :]  # (1, 1, N): the same at every step
    else:
        g = tables.node_efe(other_factor_beliefs(model, qs, horizon))[None]  # (1, H, N)
    current = np.array([int(np.argmax(qs[tables.factor]))])
    marginal = np.exp(recursive_log_marginals(g, current, tables, gamma, horizon)[0])
    return tuple(marginal if f == tables.factor else np.ones(1) for f in range(len(model.B)))


def select_action(
    marginal: np.ndarray,
    alpha: float,
    rng: np.random.Generator | None,
    deterministic: bool = False,
) -> int:
    """Choose a control from its marginal.

    Deterministic: the most probable control, ties to the lowest index. Stochastic: a draw
    from ``softmax(alpha * ln marginal)`` using one ``rng.random()`` (inverse CDF, as in
    :func:`select_from_draw`).
    """
    marginal = _check_marginal(marginal)
    if deterministic:
        return int(np.argmax(marginal))
    if not isinstance(rng, np.random.Generator):
        raise TypeError("stochastic selection needs rng=np.random.Generator")
    return select_from_draw(marginal, alpha, rng.random())


def select_from_draw(marginal: np.ndarray, alpha: float, draw: float) -> int:
    """The control that stochastic selection picks for a given uniform ``draw`` in [0, 1).

    ``softmax(alpha ln m) = m**alpha / sum(m**alpha)``; the marginal is rescaled to a maximum
    of 1 first so that the power cannot underflow; the control is the first whose cumulative
    weight exceeds ``draw`` times the total (``searchsorted(..., side="right")``).
    """
    marginal = _check_marginal(marginal)
    weights = (marginal / marginal.max()) ** alpha
    cdf = np.cumsum(weights)
    return int(min(np.searchsorted(cdf, draw * cdf[-1], side="right"), cdf.size - 1))


def _check_marginal(marginal: np.ndarray) -> np.ndarray:
    marginal = np.asarray(marginal, dtype=float)
    total = marginal.sum()  # NaN or inf anywhere makes the sum non-finite
    if marginal.ndim != 1 or not (np.isfinite(total) and total > 0) or marginal.min() < 0:
        raise ValueError(
            "marginal must be a 1-D vector of finite, non-negative, not all zero "
            f"probabilities, got {marginal!r}"
        )
    return marginal
