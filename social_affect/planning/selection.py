"""Choosing one control from its marginal, deterministically or from one uniform draw."""

from __future__ import annotations

import numpy as np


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
