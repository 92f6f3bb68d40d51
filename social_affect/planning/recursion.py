"""The exact backward recursion over the controllable factor (docs/design.md), batched.

It runs in probability space (dense steps, then the last ones along the paths from each
row's current node); a row whose weights underflow there is recomputed by the exact
log-sum-exp recursion, alone. :func:`recursion_blocker` says when the recursion applies.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from ..model import GenerativeModel
from .reductions import last_axis_min, last_axis_sum
from .tables import NodeTables, controllable_factor

_ONE_HOT_TOLERANCE = 1e-12


def recursion_blocker(
    model: GenerativeModel, qs: Sequence[np.ndarray], E: np.ndarray | None = None
) -> str | None:
    """Why the exact recursion cannot be used here, or None when it can.

    The recursion needs exactly one controllable factor, with deterministic transitions and
    a one-hot current belief; every other factor uncontrolled; and a uniform policy prior
    over the full set of action sequences.
    """
    blocker = model_blocker(model)
    if blocker is not None:
        return blocker
    c = controllable_factor(model)
    if abs(float(np.max(qs[c])) - 1.0) > _ONE_HOT_TOLERANCE:
        return f"factor {c}'s current state is not known (its belief is not one-hot)"
    if E is not None and not np.allclose(E, np.ravel(E)[0]):
        return "the policy prior E is not uniform"
    return None


@lru_cache(maxsize=64)
def model_blocker(model: GenerativeModel) -> str | None:
    """The part of :func:`recursion_blocker` that depends on the model alone (cached)."""
    c = controllable_factor(model)
    if c is None:
        return "the recursion needs exactly one factor with more than one control state"
    b = model.B[c]
    if not np.all((b == 0.0) | (b == 1.0)):
        return f"factor {c}'s transitions are not deterministic"
    return None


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
    return plan_rows(node_efe, current, tables, gamma, horizon, scratch or Scratch())


def plan_rows(
    node_efe: np.ndarray,
    current: np.ndarray,
    tables: NodeTables,
    gamma: np.ndarray,
    horizon: np.ndarray,
    scratch: Scratch,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`plan_batch` on inputs already checked: float ``node_efe`` (K, steps, N), int
    ``current`` (K,), float ``gamma`` and int ``horizon`` (K,), every row valid.

    For callers that validated once where their batch was built (the single agent step,
    the population step); it does no checks of its own.
    """
    with np.errstate(invalid="ignore", divide="ignore", under="ignore"):
        values, failed = _linear_recursion_core(node_efe, current, tables, gamma, horizon, scratch)
    if values.shape[0] == 1:  # one agent: gather its row directly
        marginal = values[:, tables.successor_slot[current[0]]]
    else:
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


def _shifted_log_weights(
    node_efe: np.ndarray, gamma: np.ndarray, out: np.ndarray | None = None
) -> np.ndarray:
    """``-gamma (g_k - min_j g_k)``: each step's best node gets log weight 0.

    Subtracting before scaling keeps the numbers that matter (near 0) exact: a constant
    common to every node of a step is common to every policy and cancels in the marginal.
    Written into ``out`` (shape of ``node_efe``) when given.
    """
    shifted = np.subtract(node_efe, last_axis_min(node_efe)[..., None], out=out)
    shifted *= -gamma[0] if gamma.shape[0] == 1 else -gamma[:, None, None]
    return shifted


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
    """Per-successor marginals (K, D) in probability space, and the rows that underflowed.

    A first pass checks only that no Z anywhere in the batch reached 0 (one reduction over
    the whole array per step); where some did, a second pass finds the rows, as
    :func:`_recursion_pass` with per-row minima always did. Both give the same values.
    """
    num_agents = node_efe.shape[0]
    if num_agents == 0:
        return np.zeros((0, tables.successors.shape[1])), np.zeros(0, dtype=bool)
    values, lowest = _recursion_pass(node_efe, current, tables, gamma, horizon, scratch, False)
    if lowest > 0.0:  # every Z of every row stayed positive (NaN fails too)
        return values, np.zeros(num_agents, dtype=bool)
    values, lowest = _recursion_pass(node_efe, current, tables, gamma, horizon, scratch, True)
    return values, ~(lowest > 0.0)  # NaN (0 / 0) counts as failed


# ln of the smallest positive normal double is -708.4: a Z bounded below by e^-700 is normal
_SAFE_LOG_FLOOR = -700.0


def _recursion_pass(
    node_efe: np.ndarray,
    current: np.ndarray,
    tables: NodeTables,
    gamma: np.ndarray,
    horizon: np.ndarray,
    scratch: Scratch,
    per_row: bool,
) -> tuple[np.ndarray, np.ndarray | float]:
    """One pass of the recursion: the values (K, D) and the smallest Z met, per row (K,)
    when ``per_row``, else over the whole batch (a float)."""
    num_agents, steps, n = node_efe.shape
    weights = _shifted_log_weights(node_efe, gamma, out=scratch.get("weights", node_efe.shape))
    if num_agents == 1:
        longest = shortest = int(horizon[0])
    else:
        longest, shortest = int(horizon.max()), int(horizon.min())
    depth = min(tables.tree_depth, longest - 1)
    # every weight is <= 1, so Z_k <= (largest row sum of T) ** (H - k): rescaling each step
    # is needed only where that bound could overflow (never at H = 4 on 100 nodes)
    rescale = (longest - 1) * tables.log_largest_row_sum > _SAFE_LOG_SCALE
    # every node has a successor, so Z_k >= (smallest weight) ** (H - k) and the last values
    # >= (smallest weight) ** H: no Z can reach 0 when H ln(smallest weight) > -700
    # (NaN fails the test; rescaled Z have no such bound)
    safe = not rescale and not per_row and longest * weights.min() > _SAFE_LOG_FLOOR
    np.exp(weights, out=weights)
    lowest = np.ones(num_agents) if per_row else 1.0

    def track(z: np.ndarray) -> None:
        nonlocal lowest
        if per_row:
            np.minimum(lowest, z.min(axis=1), out=lowest)
        elif not safe and not z.min() > 0.0:
            lowest = 0.0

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
        track(z)
        if k >= shortest:  # rows whose horizon is <= k have not started: their Z is 1
            z[horizon <= k] = 1.0
    # the last `depth` steps along every path from the current node: Z_l is only needed at
    # the nodes reachable in l moves, and each path's value is gathered, never a dense product
    if depth == 0:  # the successors of the current node only
        here = tables.successors[current]
        if num_agents > 1:
            here = here + (np.arange(num_agents) * n)[:, None]
        values = np.take(step_weights(0), here)
        if z is not None:
            values *= np.take(z, here)
    else:
        values = _path_tree_steps(
            step_weights, z, current, tables, horizon, shortest, depth, scratch, rescale, track
        )
    # values: w_0 Z_1 at the successors of the current node; T[current, j] controls lead to
    # successor j, and every successor is reached by some control
    track(values)
    values /= last_axis_sum(values * tables.successor_counts[current])[:, None]
    return values, lowest


def _path_tree_steps(
    step_weights, z, current, tables, horizon, shortest, depth, scratch, rescale, track
):
    """``w_0 Z_1`` at the successors of the current node, from the last ``depth`` steps
    taken along every path from it (:meth:`NodeTables.path_tree`); shape (K, D)."""
    num_agents, width, n = current.shape[0], tables.successors.shape[1], tables.num_states
    offset = (np.arange(num_agents) * n)[:, None]
    nodes, _ = tables.path_tree(depth + 1)
    shape = (num_agents, width ** (depth + 1))
    flat = np.add(nodes[current], offset, out=scratch.get("flat", shape, np.int64))
    values = np.take(step_weights(depth), flat, out=scratch.get("paths", shape))
    if z is not None:
        values *= np.take(z, flat, out=scratch.get("paths_z", shape))
    for level in range(depth, 0, -1):
        _, counts = tables.path_tree(level + 1)
        values *= counts[current]
        z_level = last_axis_sum(values.reshape(num_agents, -1, width))
        if rescale:
            z_level /= z_level.max(axis=1, keepdims=True)
        track(z_level)
        if level >= shortest:
            z_level[horizon <= level] = 1.0
        nodes, _ = tables.path_tree(level)
        values = np.take(step_weights(level - 1), nodes[current] + offset) * z_level
    return values  # (a fresh array: never a scratch one)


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
