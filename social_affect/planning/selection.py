"""Choosing one control from its marginal, deterministically or from one uniform draw."""

from __future__ import annotations

import bisect
import itertools

import numpy as np

TIE_TOLERANCE = 1e-9
"""Controls whose marginals are within this of the largest, relatively, are tied.

Marginals that are equal in exact arithmetic (a symmetric world: on a 3 x 3 grid at node 7,
going to 4, 6 or 8 is worth ``8 w + w_7`` each, summed in different orders) come out of the
recursion a few ulps apart, and different evaluators (the dense, path-tree and log-space
recursions, enumeration) round differently. Their relative rounding error is at most about
``H (N + gamma max|g|) eps``: each of the H backward steps sums at most N positive terms, and
each weight ``exp(-gamma (g - min g))`` carries gamma times the rounding of g. At H = 10,
N = 10^4 and ``gamma max|g| = 10^3`` that is about 1e-11, so 1e-9 covers it a hundredfold;
values closer than that are not told apart by the computation, and calling them tied costs
nothing. Deterministic selection takes the lowest such control on every path
(:func:`best_control`, :func:`best_controls`), so the paths agree whichever rounding won.
"""


def select_action(
    marginal: np.ndarray,
    alpha: float,
    rng: np.random.Generator | None,
    deterministic: bool = False,
) -> int:
    """Choose a control from its marginal.

    Deterministic: the most probable control, ties (within :data:`TIE_TOLERANCE`) to the
    lowest index (:func:`best_control`). Stochastic: a draw
    from ``softmax(alpha * ln marginal)`` using one ``rng.random()`` (inverse CDF, as in
    :func:`select_from_draw`).
    """
    marginal = _check_marginal(marginal)
    if deterministic:
        return best_control(marginal)
    if not isinstance(rng, np.random.Generator):
        raise TypeError("stochastic selection needs rng=np.random.Generator")
    return select_from_draw(marginal, alpha, rng.random())


def best_control(marginal: np.ndarray) -> int:
    """The lowest control whose marginal is at least ``(1 - TIE_TOLERANCE)`` times the largest.

    Parameters
    ----------
    marginal : np.ndarray, shape (U,)
        Finite and non-negative, not all zero.
    """
    return int(best_controls(np.asarray(marginal, dtype=float)[None])[0])


def best_controls(marginal: np.ndarray) -> np.ndarray:
    """:func:`best_control` of each row of ``marginal`` (b, U); shape (b,), int64."""
    top = marginal.max(axis=1, keepdims=True)
    return np.argmax(marginal >= top * (1.0 - TIE_TOLERANCE), axis=1).astype(np.int64)


def select_from_draw(marginal: np.ndarray, alpha: float, draw: float) -> int:
    """The control that stochastic selection picks for a given uniform ``draw`` in [0, 1).

    ``softmax(alpha ln m) = m**alpha / sum(m**alpha)``; the marginal is rescaled to a maximum
    of 1 first so that the power cannot underflow; the control is the first whose cumulative
    weight exceeds ``draw`` times the total (``searchsorted(..., side="right")``).
    """
    return draw_control(_check_marginal(marginal), alpha, draw)


def draw_control(marginal: np.ndarray, alpha: float, draw: float) -> int:
    """:func:`select_from_draw` on a marginal known to be valid (a float vector, finite,
    non-negative, not all zero): the planner's own output, unchecked."""
    weights = ((marginal / marginal.max()) ** alpha).tolist()
    # np.cumsum and searchsorted(side="right") in Python: the same left-to-right sums and the
    # same first index whose cumulative weight exceeds the target, without two numpy calls
    cdf = list(itertools.accumulate(weights))
    return min(bisect.bisect_right(cdf, draw * cdf[-1]), len(cdf) - 1)


def _check_marginal(marginal: np.ndarray) -> np.ndarray:
    marginal = np.asarray(marginal, dtype=float)
    total = marginal.sum()  # NaN or inf anywhere makes the sum non-finite
    if marginal.ndim != 1 or not (np.isfinite(total) and total > 0) or marginal.min() < 0:
        raise ValueError(
            "marginal must be a 1-D vector of finite, non-negative, not all zero "
            f"probabilities, got {marginal!r}"
        )
    return marginal
