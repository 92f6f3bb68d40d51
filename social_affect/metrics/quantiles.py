"""The three distribution functions the intervals need, as ``scipy.stats`` computes them.

``scipy.stats.t.ppf``, ``scipy.stats.norm.ppf`` and ``scipy.stats.logistic.cdf`` (standard:
``loc = 0``, ``scale = 1``) evaluate the :mod:`scipy.special` kernels ``stdtrit``, ``ndtri`` and
``expit`` where their arguments are valid, and fill in NaN or the support's bounds elsewhere
(``rv_continuous.ppf`` / ``.cdf``). Importing :mod:`scipy.stats` costs one to two CPU seconds,
the largest fixed cost of a short ``social-affect run``; :mod:`scipy.special` alone costs a
fraction of that, so the summary calls the kernels through these functions, with the same
argument rules, and :mod:`scipy.stats` is imported only where a test or a bootstrap needs it.
Each returns the same bits as the :mod:`scipy.stats` call (tests/test_quantiles.py compares
them over valid, boundary and invalid arguments).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import special


def _scalar_or_array(output: np.ndarray) -> Any:
    return output[()] if output.ndim == 0 else output


def t_ppf(q: Any, df: Any) -> Any:
    """``scipy.stats.t.ppf(q, df)``: Student's t quantile; NaN where df ≤ 0 or q ∉ [0, 1].

    Parameters
    ----------
    q, df : array_like, broadcastable
        Probabilities and degrees of freedom (df may be ``inf``: the normal quantile).

    Returns
    -------
    float or ndarray, the broadcast shape; ``-inf`` / ``inf`` at q = 0 / 1.
    """
    q, df = np.asarray(q), np.asarray(df)
    valid = df > 0
    inner = (q > 0) & (q < 1)
    output = np.full(np.broadcast_shapes(q.shape, df.shape), np.nan)
    output[valid & (q == 0)] = -np.inf
    output[valid & (q == 1)] = np.inf
    good = valid & inner
    if good.any():
        q, df = np.broadcast_arrays(q, df)
        output[good] = special.stdtrit(df[good], q[good]) * 1.0 + 0.0  # scale, loc
    return _scalar_or_array(output)


def norm_ppf(q: Any) -> Any:
    """``scipy.stats.norm.ppf(q)``: the standard normal quantile Φ⁻¹(q); NaN off [0, 1]."""
    q = np.asarray(q)
    output = np.full(q.shape, np.nan)
    output[q == 0] = -np.inf
    output[q == 1] = np.inf
    inner = (q > 0) & (q < 1)
    if inner.any():
        output[inner] = special.ndtri(q[inner]) * 1.0 + 0.0
    return _scalar_or_array(output)


def logistic_cdf(x: Any) -> Any:
    """``scipy.stats.logistic.cdf(x)``: the standard logistic CDF 1 / (1 + e⁻ˣ)."""
    x = np.asarray(x)
    x = np.asarray((x - 0) / 1, dtype=np.promote_types(x.dtype, np.float64))
    output = np.zeros(x.shape, dtype=x.dtype)
    output[np.isnan(x)] = np.nan
    output[x >= np.inf] = 1.0
    inside = (-np.inf < x) & (x < np.inf)
    if inside.any():
        output[inside] = special.expit(x[inside])
    return _scalar_or_array(output)
