"""Per-run measures and the per-cell summary: ``summary.csv`` and ``summary.md``.

A run's measures are :func:`social_affect.metrics.run_outcomes`' (the ``analyse`` report's
and the ``run`` command's), under its names. ``summary.csv`` holds, per (cell, condition)
and measure, the mean over the seeds done with a Student-t 95% interval, and ``summary.md``
the main measures as one table.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from experiments.sweep.folder import part_path
from experiments.sweep.spec import Sweep
from experiments.sweep.values import count_text
from social_affect.emotion import LABELS

SUMMARY_MEASURES: tuple[str, ...] = (
    "time_to_find",
    "group_time_to_find",
    "success_rate",
    "group_found",
    *(f"share_{label}" for label in LABELS),
    *(f"final_{label}" for label in LABELS),
)
"""The run measures a sweep's summary averages, in table order (``run_outcomes``' names)."""
OUTCOME_COLUMNS = ("run_id", "condition", "agent", "t", "found", "valence", "arousal", "label")
"""The trace columns :func:`run_summary` reads."""
SUMMARY_TABLE_COLUMNS = ("measure", "n", "mean", "sd", "ci_low", "ci_high")


def run_summary(table: Any) -> dict[str, float]:
    """One run's measures: :func:`social_affect.metrics.run_outcomes` of its rows.

    Per agent, the first step it saw the object (censored at T if never);
    ``time_to_find`` and ``success_rate`` average over agents, ``group_time_to_find`` is the
    earliest and ``group_found`` whether anyone found it (1.0 or 0.0); ``share_<label>`` is
    the share of the run's rows felt as each label and ``final_<label>`` the share of agents
    whose last row is.

    Parameters
    ----------
    table : pyarrow.Table
        One run's traces, with at least the columns :data:`OUTCOME_COLUMNS`.
    """
    from social_affect.metrics import run_outcomes

    frame = table.select(list(OUTCOME_COLUMNS)).to_pandas()
    outcomes = run_outcomes(frame).iloc[0]
    return {measure: float(outcomes[measure]) for measure in SUMMARY_MEASURES}


def summary_measures() -> list[str]:
    """The run measures a sweep's summary averages, in table order."""
    return list(SUMMARY_MEASURES)


def part_summary(path: Path) -> dict[str, float]:
    """:func:`run_summary` of a part already on disk (a run finished earlier)."""
    import pyarrow.parquet as pq

    return run_summary(pq.read_table(path, columns=list(OUTCOME_COLUMNS)))


def summarise(
    sweep: Sweep, folder: Path, results: Mapping[str, Mapping[str, Any]] | None = None
) -> Any:
    """One row per (cell, condition, measure) over the seeds whose part exists.

    Each run's measures (:func:`run_summary`) come from its task's result, or, for a part an
    earlier run wrote, from the part itself. Columns: ``cell``, ``condition``, the swept
    fields, ``measure``, ``n`` (seeds), ``mean``, ``sd``, ``ci_low``, ``ci_high`` (a
    Student-t 95% interval over seeds).
    """
    import pandas as pd

    from social_affect.metrics import summarise as mean_with_interval

    results = results or {}
    rows = []
    for task in sweep.tasks():
        if task.name in results:
            numbers = results[task.name]["summary"]
        elif part_path(folder, task).is_file():
            numbers = part_summary(part_path(folder, task))
        else:
            continue
        rows.append({"cell": task.cell, "condition": task.condition, **numbers})
    if not rows:
        return pd.DataFrame(columns=["cell", "condition", *sweep.fields, *SUMMARY_TABLE_COLUMNS])
    measures = summary_measures()
    table = mean_with_interval(pd.DataFrame(rows), measures, by=("cell", "condition"))
    values = pd.DataFrame(
        [
            {"cell": cell.id, "condition": c, **dict(sweep.columns(cell.id, c))}
            for cell in sweep.cells
            for c in sweep.conditions
        ]
    )
    table = table.merge(values, on=["cell", "condition"], how="left")
    rank = {
        "cell": {c.id: i for i, c in enumerate(sweep.cells)},
        "condition": {c: i for i, c in enumerate(sweep.conditions)},
        "measure": {m: i for i, m in enumerate(measures)},
    }
    table = table.sort_values(
        ["cell", "condition", "measure"], key=lambda column: column.map(rank[column.name])
    ).reset_index(drop=True)
    return table[["cell", "condition", *sweep.fields, *SUMMARY_TABLE_COLUMNS]]


def summary_markdown(summary: Any, sweep: Sweep, failures: Sequence[Mapping[str, Any]] = ()) -> str:
    """``summary.md``: the per-cell table, one row per (cell, condition)."""
    lines = [f"# Sweep {sweep.name}", ""]
    if sweep.description:
        lines += [sweep.description, ""]
    lines += [
        f"Base experiment `{sweep.experiment.name}`; {sweep.shape} "
        f"({_seed_text(sweep.seeds)}, the same in every cell and condition); swept: "
        + ", ".join(f"`{f}`" for f in sweep.fields)
        + ".",
        "",
        "Each value is the mean over seeds [Student-t 95% interval]. Times are the step t of "
        "the first sighting, with unfound agents (or groups) censored at T; *agent* averages "
        "over agents, *group* is the first find by anyone. `summary.csv` holds every "
        "measure, including the share of time in each label and of last labels.",
        "",
        markdown_table(summary_rows(summary)),
        "",
    ]
    if failures:
        lines += [f"## {count_text(len(failures), 'failed run')}", ""]
        lines += [
            f"- cell `{f['cell']}`, condition `{f['condition']}`, seed {f['seed']}: {f['error']}"
            for f in failures
        ]
        lines.append("")
    return "\n".join(lines)


SHOWN_MEASURES: tuple[tuple[str, str, bool], ...] = (
    ("time_to_find", "time to find (agent)", False),
    ("group_time_to_find", "time to find (group)", False),
    ("success_rate", "success (agent)", True),
    ("group_found", "success (group)", True),
)


def summary_rows(summary: Any) -> list[dict[str, str]]:
    """The summary's main measures as text, one dict per (cell, condition)."""
    out: list[dict[str, str]] = []
    if summary is None or not len(summary):
        return out
    for (cell, condition), group in summary.groupby(["cell", "condition"], sort=False):
        by = group.set_index("measure")
        row = {"cell": cell, "condition": condition, "seeds": str(int(by["n"].max()))}
        for measure, title, percent in SHOWN_MEASURES:
            row[title] = _interval_text(by.loc[measure], percent)
        shares = {name: float(by.loc[f"share_{name}", "mean"]) for name in LABELS}
        top = max(shares, key=shares.get)
        row["most felt label"] = f"{top} ({shares[top]:.0%})"
        out.append(row)
    return out


def _interval_text(row: Any, percent: bool = False) -> str:
    scale, unit = (100.0, "%") if percent else (1.0, "")
    mean, low, high = (float(row[k]) * scale for k in ("mean", "ci_low", "ci_high"))
    if math.isnan(low):
        return f"{mean:.1f}{unit}"
    return f"{mean:.1f}{unit} [{low:.1f}, {high:.1f}]"


def markdown_table(rows: Sequence[Mapping[str, str]]) -> str:
    """Rows of text (:func:`summary_rows`) as one Markdown table, the first row's keys as header."""
    if not rows:
        return "(no finished runs)"
    header = list(rows[0])
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(r[h]) for h in header) + " |" for r in rows]
    return "\n".join(lines)


def _seed_text(seeds: Sequence[int]) -> str:
    if list(seeds) == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"seeds {seeds[0]}..{seeds[-1]}"
    return "seeds " + ", ".join(str(s) for s in seeds)


def write_summary(
    summary: Any, folder: Path, sweep: Sweep, failures: Sequence[Mapping[str, Any]] = ()
) -> None:
    """``summary.csv`` (tidy: one row per cell, condition and measure) and ``summary.md``."""
    from social_affect.traces import write_text

    write_text(summary.to_csv(index=False, float_format="%.10g"), folder / "summary.csv")
    write_text(summary_markdown(summary, sweep, failures), folder / "summary.md")
