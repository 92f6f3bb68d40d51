"""Collective-emotion metrics: trace tables in, tidy tables out.

Every metric is a pure function ``f(traces, ...) -> pd.DataFrame`` over the trace schema (one
row per run, agent and step t), grouped by ``condition`` and ``run_id``; a trace without a
``condition`` column (the single-agent paper runs) takes its ``scenario`` as its condition
(:func:`with_condition`). The work is done with ``np.bincount`` / sorting over integer codes
of (run, t) and (run, agent): no Python loop over rows, agents or runs (only over the eight
labels or the lags of a cross-correlation).

Symbols: ``V`` valence, ``A`` arousal, ``r = hypot(V, A)``, ``theta`` the angle in radians,
``K = 8`` labels (:data:`social_affect.emotion.LABELS`), ``n`` agents present at a step.

Applicability and missing values
    A metric that cannot apply to a table raises ``ValueError`` saying why before any work
    (e.g. ``"synchrony needs at least 2 agents per run; ..."``). Where a metric applies but a
    value is mathematically undefined for one group (zero variance, no neighbouring pair, no
    agent that found the object), the cell is NaN and a count column beside it (``agents``,
    ``pairs``, ``n``, ``finders``) shows why; the frame's ``attrs["undefined"]`` says how
    many cells and the rule. :func:`step_metrics` drops the columns that do not apply and
    records the reasons in ``attrs["not_applicable"]``.

The origin
    A row with ``radius`` below :data:`social_affect.emotion.ORIGIN_RADIUS` (1e-12) has no
    direction: its label is "happy" and its angle 0 by convention. The label and angle
    metrics count it so and say how many such rows they met in ``attrs["origin"]``; the
    radius-weighted synchrony gives it no weight.

Ranges
    Felt valence and arousal keep the agent's own radius under contagion, so they can pass
    ±1 (docs/design.md, "Emotion readout"); no metric clips them.

The registry :data:`METRICS` maps names to :class:`Metric` reporters (Mesa's DataCollector
style): the function, a description, its formula, a reference and the unit of its rows.

Modules
    :mod:`.index` the shared index of a trace table and the input checks; :mod:`.columns`
    the fast readers of its columns (codes, flattened lists, content keys);
    :mod:`.geometry` centroid and spread; :mod:`.occupancy` label occupancy and entropy;
    :mod:`.sync` synchrony; :mod:`.polarisation` bimodality; :mod:`.mixing` assortativity;
    :mod:`.steps` every per-step metric in one table; :mod:`.correlation` lagged
    cross-correlation and lead-lag; :mod:`.influence` contagion and empathic accuracy;
    :mod:`.outcomes` task outcomes; :mod:`.episodes` per-episode outcomes and recovery
    after a change; :mod:`.intervals` intervals over seeds (Wilson,
    transformed t, t, bootstrap); :mod:`.survival` Kaplan–Meier of the times to find;
    :mod:`.comparisons` conditions against a reference, paired by seed, Holm-adjusted;
    :mod:`.registry` :data:`METRICS`. Every public name is importable from
    ``social_affect.metrics``; no submodule is named like a function.
"""

from __future__ import annotations

from .comparisons import compare_conditions, holm
from .correlation import MAX_LAG, MAX_PAIRS, MIN_OVERLAP, cross_correlation, lead_lag
from .episodes import episode_curves, episode_outcomes, recovery
from .geometry import centroid, spread
from .index import CHANCE, K, NotApplicable, shared_index, with_condition
from .influence import (
    BASELINE,
    contagion,
    contagion_paired,
    contagion_vs_baseline,
    empathic_accuracy,
)
from .intervals import (
    MEASURE_RANGES,
    PROPORTIONS,
    mean_interval,
    summarise,
    t_half_width,
    wilson_interval,
)
from .mixing import assortativity
from .occupancy import label_entropy, label_occupancy
from .outcomes import OUTCOME_MEASURES, agent_outcomes, run_outcomes, task_outcomes
from .polarisation import bimodality
from .registry import METRICS, Metric
from .steps import step_metrics
from .survival import survival, survival_curve
from .sync import synchrony
from .temporal import temporal_occupancy, temporal_shares

__all__ = [
    "BASELINE",
    "CHANCE",
    "MAX_LAG",
    "MAX_PAIRS",
    "MEASURE_RANGES",
    "METRICS",
    "MIN_OVERLAP",
    "OUTCOME_MEASURES",
    "PROPORTIONS",
    "K",
    "Metric",
    "NotApplicable",
    "agent_outcomes",
    "assortativity",
    "bimodality",
    "centroid",
    "compare_conditions",
    "contagion",
    "contagion_paired",
    "contagion_vs_baseline",
    "cross_correlation",
    "empathic_accuracy",
    "episode_curves",
    "episode_outcomes",
    "holm",
    "label_entropy",
    "label_occupancy",
    "lead_lag",
    "mean_interval",
    "recovery",
    "run_outcomes",
    "shared_index",
    "spread",
    "step_metrics",
    "summarise",
    "survival",
    "survival_curve",
    "synchrony",
    "t_half_width",
    "task_outcomes",
    "temporal_occupancy",
    "temporal_shares",
    "wilson_interval",
    "with_condition",
]
