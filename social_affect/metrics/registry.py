"""The registry :data:`METRICS`: every metric by name with its formula and reference."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pandas as pd

from .correlation import cross_correlation, lead_lag
from .geometry import centroid, spread
from .influence import contagion, contagion_paired, contagion_vs_baseline, empathic_accuracy
from .mixing import assortativity
from .occupancy import label_entropy, label_occupancy
from .outcomes import agent_outcomes, run_outcomes, task_outcomes
from .polarisation import bimodality
from .sync import synchrony


@dataclass(frozen=True)
class Metric:
    """A named reporter: ``function(traces, ...) -> DataFrame`` and what it means.

    ``per`` is the unit of the result's rows: ``"step"`` (run, t), ``"agent"``, ``"run"``,
    ``"pair"`` (two agents of a run) or ``"condition"``. ``needs_edges``: the function takes
    the graph as ``edges=``. Calling the Metric passes ``edges`` only to those that take it.
    """

    function: Callable[..., pd.DataFrame]
    description: str
    formula: str
    reference: str
    per: str
    needs_edges: bool = False

    def __post_init__(self) -> None:
        if self.per not in ("step", "agent", "run", "pair", "condition"):
            raise ValueError(f"Metric.per must be step/agent/run/pair/condition, got {self.per!r}")

    def __call__(self, traces: pd.DataFrame, edges: Any = None, **options: Any) -> pd.DataFrame:
        if self.needs_edges:
            return self.function(traces, edges=edges, **options)
        return self.function(traces, **options)


METRICS: dict[str, Metric] = {
    "centroid": Metric(
        centroid,
        "Group centroid of (valence, arousal)",
        "V̄(t) = (1/n) Σ_i V_i(t),  Ā(t) = (1/n) Σ_i A_i(t)",
        "Bachi 1963, Papers of the Regional Science Association 10:83-132",
        "step",
    ),
    "spread": Metric(
        spread,
        "Root-mean-square distance of the agents' points from the centroid",
        "sqrt((1/n) Σ_i [(V_i − V̄)² + (A_i − Ā)²])",
        "Bachi 1963, Papers of the Regional Science Association 10:83-132",
        "step",
    ),
    "label_occupancy": Metric(
        label_occupancy,
        "How many agents feel each label",
        "count_ℓ(t) = #{i : label_i(t) = ℓ},  fraction_ℓ(t) = count_ℓ(t) / n",
        "Russell 1980, J. Personality and Social Psychology 39:1161-1178",
        "step",
    ),
    "label_entropy": Metric(
        label_entropy,
        "Normalised entropy of the label occupancy (0 = one label, 1 = even)",
        "H(t) = −Σ_ℓ p_ℓ ln p_ℓ / ln 8",
        "Shannon 1948, Bell System Technical Journal 27:379-423; Pielou 1966, "
        "J. Theoretical Biology 13:131-144",
        "step",
    ),
    "synchrony": Metric(
        synchrony,
        "Kuramoto order parameter of the agents' circumplex angles",
        "R = |(1/n) Σ_j e^{iθ_j}|,  R_w = |Σ_j r_j e^{iθ_j}| / Σ_j r_j",
        "Kuramoto 1984, Chemical Oscillations, Waves, and Turbulence; Strogatz 2000, "
        "Physica D 143:1-20; Mardia & Jupp 2000, Directional Statistics §2.4",
        "step",
    ),
    "bimodality": Metric(
        bimodality,
        "Sarle's bimodality coefficient of valence (> 5/9 suggests two camps)",
        "BC = (G1² + 1) / (G2 + 3(n−1)²/((n−2)(n−3))), G1, G2 bias-corrected skewness and "
        "excess kurtosis",
        "SAS Institute 1990, SAS/STAT User's Guide; Pfister et al. 2013, Frontiers in "
        "Psychology 4:700",
        "step",
    ),
    "assortativity": Metric(
        assortativity,
        "Newman's label assortativity of agents on the same or adjacent nodes",
        "r = (Σ_a e_aa − Σ_a a_a²) / (1 − Σ_a a_a²)",
        "Newman 2003, Physical Review E 67:026126",
        "step",
        needs_edges=True,
    ),
    "cross_correlation": Metric(
        cross_correlation,
        "Lagged cross-correlation of valence and arousal of pairs that met",
        "ρ_ab(k) = corr_t(x_a(t), x_b(t + k)),  |k| ≤ 10",
        "Box, Jenkins & Reinsel 2008, Time Series Analysis §11.1",
        "pair",
    ),
    "lead_lag": Metric(
        lead_lag,
        "The lag of peak cross-correlation: k > 0 means agent_a leads agent_b",
        "k* = argmax_k ρ_ab(k)",
        "Boker et al. 2002, Psychological Methods 7:338-355",
        "pair",
    ),
    "contagion": Metric(
        contagion,
        "Excess adoption of a seen label, pooled over labels",
        "P(label = ℓ | ℓ seen) − P(label = ℓ | ℓ not seen)",
        "Christakis & Fowler 2007, NEJM 357:370-379; Aral et al. 2009, PNAS 106:21544-21549",
        "run",
    ),
    "contagion_paired": Metric(
        contagion_paired,
        "Excess adoption minus the baseline condition's, seed by seed",
        "Δ_s = excess(condition, s) − excess(baseline, s)",
        "Law 2015, Simulation Modeling and Analysis §11.2 (common random numbers)",
        "run",
    ),
    "contagion_vs_baseline": Metric(
        contagion_vs_baseline,
        "Mean paired excess-adoption difference with a 95% t interval",
        "mean Δ ± t_{0.975,n−1} sd(Δ)/√n",
        "Student 1908, Biometrika 6:1-25",
        "condition",
    ),
    "empathic_accuracy": Metric(
        empathic_accuracy,
        "Mean predicted probability of the labels actually seen (ToM)",
        "mean p vs 1/8;  mean ln p vs ln(1/8)",
        "Ickes 1997, Empathic Accuracy; Gneiting & Raftery 2007, JASA 102:359-378",
        "run",
    ),
    "agent_outcomes": Metric(
        agent_outcomes,
        "Each agent's first find (censored at its T rows) and final feeling",
        "time_to_find = min{t : found(t)}, T if never found",
        "—",
        "agent",
    ),
    "run_outcomes": Metric(
        run_outcomes,
        "Success rate, time to first find (agents, group), final feeling",
        "success = finders / agents;  group time = min_i time_to_find_i (censored at T)",
        "—",
        "run",
    ),
    "task_outcomes": Metric(
        task_outcomes,
        "Task outcomes per condition with 95% t intervals over seeds",
        "mean ± t_{0.975,n−1} sd/√n",
        "Student 1908, Biometrika 6:1-25",
        "condition",
    ),
}
"""Every metric by name (Mesa DataCollector style); call ``METRICS[name](traces, edges)``."""
