"""Circumplex synchrony per step: the Kuramoto order parameter of the agents' angles."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .index import _group_sum, _Index, _origin_note, per_index


@per_index
def _synchrony(ix: _Index) -> dict[str, np.ndarray]:
    ix.need_agents(2)
    theta = np.radians(ix.floats("angle_deg"))
    r = ix.floats("radius")
    if (r < 0).any():
        raise ValueError(f"{ix.metric}: column 'radius' must be non-negative")
    cos, sin = np.cos(theta), np.sin(theta)
    s, n = ix.step_code, ix.num_steps
    unweighted = np.hypot(_group_sum(s, cos, n), _group_sum(s, sin, n)) / ix.agents_per_step
    total_r = _group_sum(s, r, n)
    resultant = np.hypot(_group_sum(s, r * cos, n), _group_sum(s, r * sin, n))
    with np.errstate(invalid="ignore", divide="ignore"):
        weighted = np.where(total_r > 0, resultant / np.where(total_r > 0, total_r, 1), unweighted)
    # rounding may lift a perfect alignment a few ulps above 1
    return {
        "synchrony": np.minimum(unweighted, 1.0),
        "synchrony_weighted": np.minimum(weighted, 1.0),
    }


def synchrony(traces: pd.DataFrame) -> pd.DataFrame:
    r"""Circumplex synchrony: the Kuramoto order parameter of the agents' angles, per step.

    ``R(t) = |(1/n) Σ_j exp(i θ_j(t))|`` (unweighted) and
    ``R_w(t) = |Σ_j r_j(t) exp(i θ_j(t))| / Σ_j r_j(t)`` (radius-weighted: intense feelings
    count more; where every radius is 0 the weights are equal and ``R_w = R``). Both lie in
    [0, 1]: 1 when all agents feel the same direction, 0 for directions spread evenly round
    the circle. Needs at least 2 agents per run (one oscillator is trivially in phase).

    Reference: Kuramoto 1984, "Chemical Oscillations, Waves, and Turbulence", Springer
    (the order parameter); Strogatz 2000, "From Kuramoto to Crawford", Physica D 143:1-20;
    the weighted mean resultant length: Mardia & Jupp 2000, "Directional Statistics", Wiley,
    §2.4.

    Returns
    -------
    DataFrame per (run_id, t): ``condition``, ``run_id``, ``t``, ``agents``, ``synchrony``,
    ``synchrony_weighted``.
    """
    ix = _Index(traces, "synchrony")
    return _origin_note(ix.step_frame(agents=ix.agents_per_step, **_synchrony(ix)), traces)
