"""Valence polarisation per step: Sarle's bimodality coefficient."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .index import _group_sum, _Index, _undefined, per_index


@per_index
def _bimodality(ix: _Index, column: str = "valence") -> np.ndarray:
    ix.need_agents(4, " (the sample kurtosis needs n > 3)")
    x = ix.floats(column)
    s, m = ix.step_code, ix.num_steps
    n = ix.agents_per_step.astype(np.float64)
    mean = _group_sum(s, x, m) / n
    d = x - mean[s]
    d2 = d * d
    m2 = _group_sum(s, d2, m) / n
    m3 = _group_sum(s, d2 * d, m) / n
    m4 = _group_sum(s, d2 * d2, m) / n
    # identical values leave only rounding in m2: treat as no spread (BC is 0/0 there)
    spread_ok = (m2 > (1e-12 * (1.0 + np.abs(mean))) ** 2) & (n > 3)
    with np.errstate(invalid="ignore", divide="ignore"):
        g1 = m3 / m2**1.5
        g2 = m4 / m2**2 - 3.0
        skew = g1 * np.sqrt(n * (n - 1)) / (n - 2)
        kurt = ((n + 1) * g2 + 6) * (n - 1) / ((n - 2) * (n - 3))
        bc = (skew**2 + 1) / (kurt + 3 * (n - 1) ** 2 / ((n - 2) * (n - 3)))
    return np.where(spread_ok, bc, np.nan)


def bimodality(traces: pd.DataFrame, column: str = "valence") -> pd.DataFrame:
    r"""Valence polarisation: Sarle's bimodality coefficient of the agents' valence per step.

    ``BC = (G1² + 1) / (G2 + 3 (n−1)² / ((n−2)(n−3)))`` with the small-sample (bias-corrected)
    sample skewness ``G1 = sqrt(n(n−1))/(n−2) · m3/m2^{3/2}`` and excess kurtosis
    ``G2 = (n−1)/((n−2)(n−3)) · ((n+1)(m4/m2² − 3) + 6)``, ``m_k = (1/n) Σ (x − x̄)^k``.
    BC lies in (0, 1]; a uniform distribution gives 5/9, a normal one 1/3, two separated
    peaks approach 1: values above 5/9 suggest bimodality. Needs at least 4 agents per run;
    a step where every agent has the same valence (m2 = 0, BC = 0/0) is NaN.

    Reference: SAS Institute 1990, "SAS/STAT User's Guide" (the coefficient, after Sarle);
    Pfister, Schwarz, Janczyk, Dale & Freeman 2013, "Good things peak in pairs: a note on the
    bimodality coefficient", Frontiers in Psychology 4:700 (the 5/9 benchmark).

    Returns
    -------
    DataFrame per (run_id, t): ``condition``, ``run_id``, ``t``, ``agents``, ``bimodality``.
    """
    ix = _Index(traces, "bimodality")
    frame = ix.step_frame(agents=ix.agents_per_step, bimodality=_bimodality(ix, column))
    return _undefined(frame, "bimodality", "every agent has the same valence (m2 = 0)")
