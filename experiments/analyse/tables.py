"""The metric tables: every metric of :data:`social_affect.metrics.METRICS` over every group,
combined, with what does not apply where (and why)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import pandas as pd

from experiments.analyse.groups import Group, key_columns, tag
from social_affect import metrics

STEP_COLUMNS: dict[str, str] = {
    "agents": "agents present at the step (n)",
    "synchrony": "Kuramoto order parameter R of the agents' angles, unweighted (1: one angle)",
    "synchrony_weighted": "R weighted by each agent's radius r (intense feelings count more)",
    "centroid_valence": "mean valence V over the agents",
    "centroid_arousal": "mean arousal A over the agents",
    "spread": "root-mean-square distance of the agents' (V, A) points from the centroid",
    "label_entropy": "normalised entropy of the label occupancy (0: one label, 1: even)",
    "bimodality": "Sarle's bimodality coefficient of valence (> 5/9 suggests two camps)",
    "pairs": "agent pairs on the same or adjacent nodes (the assortativity sample)",
    "assortativity": "Newman's label assortativity r of those pairs (1: alike, < 0: unlike)",
}
"""Meaning of each per-step column (``steps.csv``)."""

COUNT_COLUMNS = ("agents", "pairs")
"""The per-step columns that count what a metric was computed over, not metrics themselves."""
BAND_COLUMNS = tuple(c for c in STEP_COLUMNS if c not in COUNT_COLUMNS)
"""The per-step metrics drawn as bands over time and averaged in the summary table."""


@dataclass
class Tables:
    """The metric tables of every group, concatenated, and what did not apply where."""

    frames: dict[str, pd.DataFrame] = field(default_factory=dict)
    not_applicable: list[tuple[str, str, str]] = field(default_factory=list)  # metric, where, why
    undefined: dict[str, dict[str, str]] = field(default_factory=dict)


def compute_tables(groups: Sequence[Group]) -> Tables:
    """Every metric of the registry over every group; ValueError → not applicable."""
    keys = key_columns(groups)
    pieces: dict[str, list[pd.DataFrame]] = {}
    result = Tables()

    def keep(name: str, frame: pd.DataFrame, group: Group) -> None:
        pieces.setdefault(name, []).append(tag(frame, group, keys))
        for column, why in (frame.attrs.get("undefined") or {}).items():
            where = f"{group.name}: " if group.name else ""
            result.undefined.setdefault(name, {})[column] = f"{where}{why}"

    for group in groups:
        where = group.name or "all runs"
        edges = None if group.graph is None else group.graph.edges
        steps = metrics.step_metrics(group.traces, edges=edges)
        keep("steps", steps, group)
        reasons = dict(steps.attrs.get("not_applicable") or {})
        if group.graph is None and "assortativity" not in steps:
            reasons.setdefault("assortativity", "no graph: provenance.json gives no world.edges")
        for column, why in reasons.items():
            result.not_applicable.append((f"steps.{column}", where, why))
        for name, metric in metrics.METRICS.items():
            if metric.per == "step" and name != "label_occupancy":
                continue  # in steps already
            try:
                frame = metric(group.traces, edges=edges)
            except ValueError as error:
                result.not_applicable.append((name, where, str(error)))
                continue
            keep(name, frame, group)
    for name, frames in pieces.items():
        combined = pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]
        combined.attrs = {"undefined": result.undefined.get(name, {})}
        result.frames[name] = combined
    if "steps" in result.frames:
        # a column present for some groups only is NaN for the others: say so
        steps = result.frames["steps"]
        partial = [c for c in steps.columns if c in STEP_COLUMNS and steps[c].isna().any()]
        for column in partial:
            result.undefined.setdefault("steps", {}).setdefault(
                column, "NaN where the metric does not apply (see the not-applicable list)"
            )
        steps.attrs = {"undefined": result.undefined.get("steps", {})}
    return result
