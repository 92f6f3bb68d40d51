"""State inference: the exact posterior, a mean-field fixed-point update, and free energy.

Beliefs are tuples of per-factor marginals ``qs[f]`` of shape ``(S_f,)``. Observations are
tuples of outcome indices, one per modality. Priors are factorised (a product of marginals),
as in the agent's filter: the prior at t is the previous posterior pushed through B.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from .jit import kernel
from .model import GenerativeModel
from .validation import require_int

# log of the smallest positive double: stands in for log 0 so that 0 * log 0 terms stay 0.
LOG_FLOOR = float(np.log(np.finfo(float).tiny))


def safe_log(x: np.ndarray) -> np.ndarray:
    """``log(x)`` with zeros mapped to :data:`LOG_FLOOR` instead of ``-inf``."""
    return np.log(np.maximum(np.asarray(x, dtype=float), np.finfo(float).tiny))


@lru_cache(maxsize=64)
def _sizes(model: GenerativeModel) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """``(num_states, num_obs)`` of a model, as tuples made once (the properties rebuild them)."""
    return model.num_states, model.num_obs


def _check_obs(model: GenerativeModel, obs: Sequence[int]) -> tuple[int, ...]:
    sizes = _sizes(model)[1]
    if type(obs) is tuple and len(obs) == len(sizes):
        # the common case, Python ints in range, checked without building a new tuple
        for o, size in zip(obs, sizes, strict=True):
            if type(o) is not int or not 0 <= o < size:
                break
        else:
            return obs
    if len(obs) != len(model.A):
        raise ValueError(f"expected {len(model.A)} outcomes (one per modality), got {len(obs)}")
    return tuple(
        require_int(f"outcome of modality {m}", o, 0, size - 1)
        for m, (o, size) in enumerate(zip(obs, model.num_obs, strict=True))
    )


def _check_beliefs(model: GenerativeModel, qs: Sequence[np.ndarray], what: str) -> None:
    if len(qs) != len(model.B):
        raise ValueError(f"{what} needs one marginal per factor ({len(model.B)}), got {len(qs)}")
    for f, (q, b) in enumerate(zip(qs, model.B, strict=True)):
        size = b.shape[0]
        if np.shape(q) != (size,):
            raise ValueError(f"{what}[{f}] must have shape ({size},), got {np.shape(q)}")


PRIOR_TOLERANCE = 1e-9


def check_prior(model: GenerativeModel, prior: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
    """The prior as float arrays, if it is one probability vector per factor.

    Each ``prior[f]`` must have shape ``(S_f,)``, be finite and non-negative and sum to 1
    within :data:`PRIOR_TOLERANCE`.

    Raises
    ------
    ValueError
        Naming the factor (index and name), what is wrong and what is allowed.
    """
    sizes = _sizes(model)[0]
    if len(prior) == len(sizes) and all(
        type(q) is np.ndarray and q.dtype == np.float64 and q.shape == (size,)
        for q, size in zip(prior, sizes, strict=True)
    ):
        checked = tuple(prior)  # float vectors of the right shapes: what asarray would give
    else:
        _check_beliefs(model, prior, "prior")
        checked = tuple(np.asarray(q, dtype=float) for q in prior)
    for f, q in enumerate(checked):
        # as Python floats (one numpy call): NaN anywhere makes the sum NaN and fails, +inf
        # fails the sum, -inf both; the order of the sum moves it by ulps, far inside the
        # tolerance
        values = q.tolist()
        if not (min(values) >= 0.0 and abs(sum(values) - 1.0) <= PRIOR_TOLERANCE):
            _explain_bad_prior(model, f, q)
    return checked


def _explain_bad_prior(model: GenerativeModel, f: int, q: np.ndarray) -> None:
    """Raise the error that says what is wrong with ``prior[f]`` (:func:`check_prior`)."""
    where = f"prior over factor {f} ({model.factor_names[f]!r})"
    if not np.all(np.isfinite(q)):
        raise ValueError(f"{where} contains NaN or inf: {q!r}; it must be a distribution")
    if (q < 0).any():
        raise ValueError(
            f"{where} has negative entries (min {q.min():.6g}); probabilities must be >= 0"
        )
    total = float(q.sum())
    raise ValueError(f"{where} sums to {total:.12g}; it must sum to 1 (within {PRIOR_TOLERANCE:g})")


def joint_likelihood(model: GenerativeModel, obs: Sequence[int]) -> np.ndarray:
    """``P(o | s)`` over the joint state, shape ``(S_0, ..., S_{F-1})``.

    For a small joint state space (at most :data:`CACHED_LIKELIHOOD_SIZE` states) it is
    computed once per model and observation and shared between calls, read-only.
    """
    obs = _check_obs(model, obs)
    if _keeps_likelihoods(model):
        return _cached_likelihood(model, obs)
    return _likelihood(model, obs)


CACHED_LIKELIHOOD_SIZE = 65_536
"""Joint state spaces up to this size keep their likelihoods (at most 256 of them)."""


def _likelihood(model: GenerativeModel, obs: tuple[int, ...]) -> np.ndarray:
    likelihood = np.ones(model.num_states)
    for a_full, o in zip(model.A_full, obs, strict=True):
        likelihood = likelihood * a_full[o]
    return likelihood


@lru_cache(maxsize=64)
def _keeps_likelihoods(model: GenerativeModel) -> bool:
    return math.prod(model.num_states) <= CACHED_LIKELIHOOD_SIZE


@lru_cache(maxsize=256)
def _cached_likelihood(model: GenerativeModel, obs: tuple[int, ...]) -> np.ndarray:
    likelihood = _likelihood(model, obs)
    likelihood.setflags(write=False)
    return likelihood


def joint_distribution(qs: Sequence[np.ndarray]) -> np.ndarray:
    """The product ``q_0 ⊗ q_1 ⊗ ...``, shape ``(S_0, ..., S_{F-1})``."""
    if len(qs) == 2:  # the search model: one outer product (1 * q_0 is q_0 exactly)
        return np.multiply.outer(np.asarray(qs[0], dtype=float), qs[1])
    joint = np.ones(())
    for q in qs:
        joint = np.multiply.outer(joint, q)
    return joint


def marginals(joint: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per-factor marginals of a joint distribution over ``(S_0, ..., S_{F-1})``."""
    if joint.ndim == 2:  # the search model: what joint.sum(axis=(1,)) and (0,) call
        return np.add.reduce(joint, axis=1), np.add.reduce(joint, axis=0)
    axes = tuple(range(joint.ndim))
    return tuple(joint.sum(axis=tuple(a for a in axes if a != f)) for f in axes)


def exact_posterior(
    model: GenerativeModel, prior: Sequence[np.ndarray], obs: Sequence[int]
) -> tuple[np.ndarray, float]:
    """Bayes' rule on the joint state under a factorised prior.

    Parameters
    ----------
    model : GenerativeModel
    prior : sequence of np.ndarray
        ``prior[f]`` of shape ``(S_f,)``.
    obs : sequence of int
        One outcome index per modality.

    Returns
    -------
    posterior : np.ndarray, shape (S_0, ..., S_{F-1})
        ``P(s | o)``, normalised.
    log_evidence : float
        ``ln P(o)`` under the prior.

    Raises
    ------
    ValueError
        If the prior is not one distribution per factor (:func:`check_prior`), or the
        observation has zero probability under it.
    """
    joint, evidence = posterior_and_evidence(model, prior, obs)
    return joint, float(np.log(evidence))


def posterior_and_evidence(
    model: GenerativeModel, prior: Sequence[np.ndarray], obs: Sequence[int]
) -> tuple[np.ndarray, float]:
    """:func:`exact_posterior` with the evidence ``P(o)`` itself (no log), same checks."""
    prior = check_prior(model, prior)
    return _posterior(prior, joint_likelihood(model, obs), obs)


def _posterior(
    prior: tuple[np.ndarray, ...], likelihood: np.ndarray, obs: Sequence[int]
) -> tuple[np.ndarray, float]:
    """Bayes' rule on a checked prior and ``P(o | s)``: ``prior ⊗ ... * likelihood`` over its
    sum, the sum by numpy's reduction, the product and division in place (the same bits as
    new arrays)."""
    unnormalised = joint_distribution(prior)
    unnormalised *= likelihood
    evidence = np.add.reduce(unnormalised, axis=None)  # what ndarray.sum() calls
    if not evidence > 0:
        raise ValueError(f"observation {tuple(obs)} has zero probability under the prior")
    unnormalised /= evidence
    return unnormalised, evidence


def posterior_marginals(
    model: GenerativeModel, prior: Sequence[np.ndarray], obs: Sequence[int]
) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """The checked prior (:func:`check_prior`) and the :func:`marginals` of the exact
    posterior (:func:`posterior_and_evidence`): what one agent step needs, the same bits.

    A two-factor model with a cached likelihood (the search model) runs it in one call of
    :func:`posterior_kernel`; any prior it does not accept goes through the checks above,
    which raise.
    """
    obs = _check_obs(model, obs)
    if len(prior) == 2 and _keeps_likelihoods(model):
        p0, p1 = prior
        sizes = _sizes(model)[0]
        if (
            type(p0) is np.ndarray
            and type(p1) is np.ndarray
            and p0.dtype == np.float64
            and p1.dtype == np.float64
            and p0.shape == (sizes[0],)
            and p1.shape == (sizes[1],)
            and p0.flags.c_contiguous
            and p1.flags.c_contiguous
        ):
            # one compiled signature: writable priors (a read-only one, as D, is copied)
            k0 = p0 if p0.flags.writeable else p0.copy()
            k1 = p1 if p1.flags.writeable else p1.copy()
            status, q0, q1 = posterior_kernel(k0, k1, _cached_likelihood(model, obs))
            if status == _POSTERIOR_OK:
                return (p0, p1), (q0, q1)
            if status == _POSTERIOR_NO_EVIDENCE:
                raise ValueError(f"observation {tuple(obs)} has zero probability under the prior")
    prior = check_prior(model, prior)  # raises where the kernel refused the prior
    joint, _ = _posterior(prior, joint_likelihood(model, obs), obs)
    return prior, marginals(joint)


_POSTERIOR_OK, _POSTERIOR_BAD_PRIOR, _POSTERIOR_NO_EVIDENCE = 0, 1, 2
_PAIRWISE_BLOCK = 128  # numpy's PW_BLOCKSIZE


@kernel
def posterior_kernel(p0, p1, likelihood):
    """:func:`check_prior`'s test of the values, :func:`_posterior` and :func:`marginals` of
    a two-factor model, with numpy's bits.

    The products and the division are elementwise, as numpy's. The sums follow numpy's
    reductions of a C-contiguous (S_0, S_1) array: the total and each row's sum (axis 1) by
    numpy's pairwise summation (blocks of at most 128 terms added with 8 accumulators,
    longer runs split in two at a multiple of 8), the column sums (axis 0) by adding the
    rows in order (a single column is contiguous, so pairwise). The prior's test is that of
    :func:`check_prior`: no value below 0 and a sum within :data:`PRIOR_TOLERANCE` of 1.

    Parameters
    ----------
    p0, p1 : np.ndarray, shape (S_0,), (S_1,)
        The prior of each factor.
    likelihood : np.ndarray, shape (S_0, S_1)
        ``P(o | s)``, C-contiguous.

    Returns
    -------
    status : int
        0, or 1 where a prior fails the test, 2 where the evidence is not positive.
    q0, q1 : np.ndarray, shape (S_0,), (S_1,)
        The posterior marginals (empty unless ``status`` is 0).
    """
    if not (  # NaN fails the sums
        p0.min() >= 0.0
        and p1.min() >= 0.0
        and abs(p0.sum() - 1.0) <= PRIOR_TOLERANCE
        and abs(p1.sum() - 1.0) <= PRIOR_TOLERANCE
    ):
        return _POSTERIOR_BAD_PRIOR, np.empty(0), np.empty(0)
    rows, columns = likelihood.shape
    joint = np.empty(rows * columns)
    for i in range(rows):
        for j in range(columns):
            joint[i * columns + j] = p0[i] * p1[j] * likelihood[i, j]
    # the pairwise sums, one code for all: task 0 is the evidence (before the division),
    # task 1 + i row i, task 1 + rows the single column (when there is one)
    sums = np.empty(rows + 2)
    pending = np.empty((128, 3), dtype=np.int64)  # (start, size, halves summed) to visit
    done = np.empty(128)  # sums waiting for their sibling
    task, num_tasks = 0, 1
    while task < num_tasks:
        if task == 0:
            start, size = 0, rows * columns
        elif task <= rows:
            start, size = (task - 1) * columns, columns
        else:
            start, size = 0, rows
        pending[0, 0], pending[0, 1], pending[0, 2] = start, size, 0
        depth, count = 1, 0
        while depth > 0:
            depth -= 1
            lo, n = pending[depth, 0], pending[depth, 1]
            if n <= _PAIRWISE_BLOCK:  # numpy's pairwise_sum of one block
                if n < 8:
                    total = 0.0
                    for k in range(lo, lo + n):
                        total += joint[k]
                else:
                    r = joint[lo : lo + 8].copy()
                    k = 8
                    while k < n - n % 8:
                        for m in range(8):
                            r[m] += joint[lo + k + m]
                        k += 8
                    total = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
                    for rest in range(lo + k, lo + n):
                        total += joint[rest]
                done[count] = total
                count += 1
            elif pending[depth, 2]:  # both halves summed: left + right
                count -= 1
                done[count - 1] = done[count - 1] + done[count]
            else:  # halve at a multiple of 8: the left half is summed first
                half = n // 2
                half -= half % 8
                pending[depth, 2] = 1
                pending[depth + 1, 0], pending[depth + 1, 1] = lo + half, n - half
                pending[depth + 2, 0], pending[depth + 2, 1] = lo, half
                pending[depth + 1, 2] = pending[depth + 2, 2] = 0
                depth += 3
        sums[task] = done[0]
        if task == 0:
            evidence = sums[0]
            if not evidence > 0:
                return _POSTERIOR_NO_EVIDENCE, np.empty(0), np.empty(0)
            for k in range(rows * columns):
                joint[k] = joint[k] / evidence
            num_tasks = rows + 2 if columns == 1 else rows + 1
        task += 1
    q0 = sums[1 : rows + 1].copy()
    q1 = np.empty(columns)
    if columns == 1:
        q1[0] = sums[rows + 1]
    else:
        for j in range(columns):
            q1[j] = joint[j]
        for i in range(1, rows):
            for j in range(columns):
                q1[j] += joint[i * columns + j]
    return _POSTERIOR_OK, q0, q1


def free_energy(
    model: GenerativeModel,
    qs: Sequence[np.ndarray],
    prior: Sequence[np.ndarray],
    obs: Sequence[int],
) -> float:
    """Variational free energy of a factorised posterior.

    ``F = E_q[ln q(s) - ln P(s) - ln P(o | s)]`` with ``q`` and ``P(s)`` products of their
    marginals; ``F >= -ln P(o)`` with equality at the exact posterior when it factorises.
    """
    _check_beliefs(model, qs, "qs")
    prior = check_prior(model, prior)
    complexity = sum(
        float(np.sum(q * (safe_log(q) - safe_log(p)))) for q, p in zip(qs, prior, strict=True)
    )
    log_likelihood = safe_log(joint_likelihood(model, obs))
    accuracy = float(np.sum(joint_distribution(qs) * log_likelihood))
    return complexity - accuracy


def fixed_point_posterior(
    model: GenerativeModel,
    prior: Sequence[np.ndarray],
    obs: Sequence[int],
    num_iter: int = 16,
    tolerance: float = 1e-12,
) -> tuple[tuple[np.ndarray, ...], list[float]]:
    """Mean-field posterior by sequential, coordinate-wise fixed-point updates.

    Each factor in turn is set to its optimum given the others,
    ``ln q_f = ln P(s_f) + E_{q_\\f}[ln P(o | s)] + const``, so F never increases.

    Parameters
    ----------
    model, prior, obs
        As for :func:`exact_posterior`.
    num_iter : int
        Maximum number of sweeps over all factors (>= 1).
    tolerance : float
        Stop when a sweep lowers F by less than this.

    Returns
    -------
    qs : tuple of np.ndarray
        ``qs[f]`` of shape ``(S_f,)``.
    history : list of float
        F before the first sweep (q = prior) and after every sweep.
    """
    if num_iter < 1:
        raise ValueError(f"num_iter must be >= 1, got {num_iter}")
    prior = check_prior(model, prior)
    log_likelihood = safe_log(joint_likelihood(model, obs))
    log_prior = [safe_log(p) for p in prior]
    qs = [np.asarray(p, dtype=float).copy() for p in prior]
    history = [free_energy(model, qs, prior, obs)]
    num_factors = len(qs)
    for _ in range(num_iter):
        for f in range(num_factors):
            expected = log_likelihood
            for g in range(num_factors - 1, -1, -1):  # contract the others, last axis first
                if g != f:
                    expected = np.tensordot(expected, qs[g], axes=([g], [0]))
            logits = log_prior[f] + expected
            weights = np.exp(logits - logits.max())
            qs[f] = weights / weights.sum()
        history.append(free_energy(model, qs, prior, obs))
        if history[-2] - history[-1] < tolerance:
            break
    return tuple(qs), history


def predict(
    model: GenerativeModel, qs: Sequence[np.ndarray], actions: Sequence[int]
) -> tuple[np.ndarray, ...]:
    """Push beliefs through B: ``q'_f = B[f][:, :, u_f] @ q_f``.

    Parameters
    ----------
    actions : sequence of int
        One control index per factor (0 for uncontrollable factors).

    Notes
    -----
    Where ``B[f]`` holds only 0 and 1 the product is computed without the matrix, with the
    same bits (:func:`_transition_kinds`).
    """
    _check_beliefs(model, qs, "qs")
    if len(actions) != len(model.B):
        raise ValueError(f"expected one action per factor ({len(model.B)}), got {len(actions)}")
    out = []
    kinds = _transition_kinds(model)
    for f, (b, q, u) in enumerate(zip(model.B, qs, actions, strict=True)):
        if type(u) is not int or not 0 <= u < b.shape[2]:
            u = require_int(f"action for factor {f}", u, 0, b.shape[2] - 1)
        kind = kinds[f]
        if (
            kind is not None
            and type(q) is np.ndarray
            and q.dtype == np.float64
            and math.isfinite(np.add.reduce(q))  # NaN or inf would spread through 0 * q
        ):
            out.append(q + 0.0 if kind is _SAME else np.bincount(kind[u], q, b.shape[0]))
        else:
            out.append(b[:, :, u] @ q)
    return tuple(out)


_SAME = np.zeros((0, 0), dtype=np.int64)
"""The kind of a factor whose one control keeps every state (B is the identity)."""


@lru_cache(maxsize=64)
def _transition_kinds(model: GenerativeModel) -> tuple[np.ndarray | None, ...]:
    """How :func:`predict` pushes each factor: :data:`_SAME`, the targets (U, S) of a 0/1
    ``B`` with several controls (``targets[u, i]``: where u takes i), or None (the matrix
    product).

    The product ``B[:, :, u] @ q`` of a 0/1 matrix sums, for each next state, the entries of
    ``q`` its column holds, the zeros adding nothing to a sum started at +0: with several
    controls the slice is strided and numpy sums over the previous state in order from 0,
    as ``np.bincount`` of the targets with weights ``q`` does; with one control that keeps
    every state, any order gives ``q + 0`` (``-0`` becomes ``+0``). Finite ``q`` only: a NaN
    or inf times 0 is NaN in every row of the product.
    """
    kinds = []
    for b in model.B:
        deterministic = bool(np.all((b == 0.0) | (b == 1.0)))
        if b.shape[2] == 1 and np.array_equal(b[:, :, 0], np.eye(b.shape[0])):
            kinds.append(_SAME)
        elif deterministic and b.shape[2] > 1:
            targets = np.ascontiguousarray(np.argmax(b, axis=0).T)  # one 1 per column
            targets.setflags(write=False)
            kinds.append(targets)
        else:
            kinds.append(None)
    return tuple(kinds)
