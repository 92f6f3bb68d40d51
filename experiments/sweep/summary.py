"""Per-run measures and the per-cell summary: ``summary.csv`` and ``summary.md``.

A run's measures are :func:`social_affect.metrics.run_outcomes`' (the ``analyse`` report's
and the ``run`` command's), under its names, taken from the parts on disk once the tasks
are done: one call measures many runs, where one call per run would cost more than a small
run itself. ``summary.csv`` holds, per (cell, condition) and measure, the mean over the
seeds done with a 95% interval, and ``summary.md`` the main measures as one table.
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
"""The trace columns :func:`part_outcomes` reads."""
READ_BATCH = 1024
"""Parts read and measured at once: what bounds the memory a summary takes."""
SUMMARY_TABLE_COLUMNS = ("measure", "n", "mean", "sd", "ci_low", "ci_high")


def part_outcomes(paths: Sequence[Path]) -> Any:
    """Each part's run measured by :func:`social_affect.metrics.run_outcomes`.

    Per agent, the first step it saw the object (censored at T if never);
    ``time_to_find`` and ``success_rate`` average over agents, ``group_time_to_find`` is the
    earliest and ``group_found`` whether anyone found it (1.0 or 0.0); ``share_<label>`` is
    the share of the run's rows felt as each label and ``final_<label>`` the share of agents
    whose last row is.

    Parameters
    ----------
    paths : sequence of Path
        Part files (one run each), read :data:`READ_BATCH` at a time, only the columns
        :data:`OUTCOME_COLUMNS`.

    Returns
    -------
    DataFrame, one row per run in the order of ``paths``: ``run_id`` and
    :data:`SUMMARY_MEASURES`.
    """
    import numpy as np
    import pandas as pd
    import pyarrow.parquet as pq

    from social_affect.metrics import run_outcomes

    batches = []
    for start in range(0, len(paths), READ_BATCH):
        names = [str(p) for p in paths[start : start + READ_BATCH]]
        # no partitioning: an output folder named key=value must not become a column
        table = pq.read_table(names, columns=list(OUTCOME_COLUMNS), partitioning=None)
        batches.append(run_outcomes(table.to_pandas())[["run_id", *SUMMARY_MEASURES]])
    if not batches:
        return pd.DataFrame(columns=["run_id", *SUMMARY_MEASURES])
    runs = pd.concat(batches, ignore_index=True)
    runs["group_found"] = runs["group_found"].astype(np.float64)
    return runs


def summarise(sweep: Sweep, folder: Path) -> Any:
    """One row per (cell, condition, measure) over the seeds whose part exists.

    Each run's measures come from its part (:func:`part_outcomes`). Columns: ``cell``,
    ``condition``, the swept fields, ``measure``, ``n`` (seeds), ``mean``, ``sd``,
    ``ci_low``, ``ci_high`` (a 95% interval over seeds, as
    :func:`social_affect.metrics.summarise` gives it).
    """
    import pandas as pd

    from social_affect.metrics import summarise as mean_with_interval

    columns = ["cell", "condition", *sweep.fields, *SUMMARY_TABLE_COLUMNS]
    tasks = [task for task in sweep.tasks() if part_path(folder, task).is_file()]
    if not tasks:
        return pd.DataFrame(columns=columns)
    runs = part_outcomes([part_path(folder, task) for task in tasks])
    # task order, whatever order the parts were read in: the same sums over seeds each time
    runs = runs.set_index("run_id").loc[[task.run_id for task in tasks]].reset_index(drop=True)
    runs.insert(0, "cell", [task.cell for task in tasks])
    runs.insert(1, "condition", [task.condition for task in tasks])
    table = mean_with_interval(runs, list(SUMMARY_MEASURES), by=("cell", "condition"))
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
        "measure": {m: i for i, m in enumerate(SUMMARY_MEASURES)},
    }
    table = table.sort_values(
        ["cell", "condition", "measure"], key=lambda column: column.map(rank[column.name])
    ).reset_index(drop=True)
    return table[columns]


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
        "Each value is the mean over seeds [95% interval: Wilson for 0/1 measures, t on the "
        "log or logit scale for bounded ones, t otherwise]. Times are the step t of "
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
