"""The analysis report's content: the summary tables (measures × groups) and the
:class:`~experiments.analyse.html.Report` that arranges figures, tables and sources."""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

from experiments.analyse import html
from experiments.analyse.figures import FigureJob
from experiments.analyse.groups import Group, key_columns
from experiments.analyse.sources import Source
from experiments.analyse.tables import BAND_COLUMNS, STEP_COLUMNS, Tables
from social_affect import metrics

TABLE_PREVIEW_ROWS = 20


def wide_summary(summary: pd.DataFrame, by: Sequence[str]) -> pd.DataFrame:
    """A :func:`social_affect.metrics.summarise` table as measures × groups.

    Each cell reads ``mean [ci_low, ci_high]`` (3 significant digits), with ``n=k`` added
    where fewer runs than the group's most entered (NaN values are left out); a cell with
    one run has no interval.
    """

    def short(value: float) -> str:
        return "—" if pd.isna(value) else html.format_value(float(f"{value:.3g}"))

    frame = summary.copy()
    label = frame[by[0]].astype(str) if by else pd.Series("all", index=frame.index)
    for key in by[1:]:
        label = label + " · " + frame[key].astype(str)
    frame["group"] = label
    most = frame.groupby("group", sort=False)["n"].transform("max")
    text = frame["mean"].map(short)
    interval = " [" + frame["ci_low"].map(short) + ", " + frame["ci_high"].map(short) + "]"
    text = text.where(frame["ci_low"].isna(), text + interval)
    frame["cell"] = text.where(frame["n"] >= most, text + " n=" + frame["n"].astype(str))
    wide = frame.pivot(index="measure", columns="group", values="cell")
    wide = wide.reindex(index=list(dict.fromkeys(frame["measure"])))
    wide = wide.reindex(columns=list(dict.fromkeys(frame["group"])))
    wide = wide.reset_index()
    wide.columns.name = None
    return wide


def _summary_tables(tables: Tables, keys: Sequence[str]) -> list[html.Table]:
    by = [*keys, "condition"]
    out = []
    steps = tables.frames.get("steps")
    if steps is not None:
        columns = [c for c in BAND_COLUMNS if c in steps]
        if columns:
            per_run = steps.groupby([*keys, "condition", "run_id"], sort=False)[columns].mean()
            summary = metrics.summarise(per_run.reset_index(), columns, by=by)
            out.append(
                html.table_from_frame(
                    wide_summary(summary, by),
                    "Per-step metrics, averaged over t",
                    "Each run's mean over its steps; then the mean over runs (seeds) "
                    "[95 % Student-t interval].",
                    max_rows=60,
                    files=("steps.csv", "steps.parquet"),
                )
            )
    outcomes = tables.frames.get("task_outcomes")
    if outcomes is not None and {"measure", "mean", "ci_low", "ci_high", "n"} <= set(outcomes):
        table_by = [c for c in by if c in outcomes]
        out.append(
            html.table_from_frame(
                wide_summary(outcomes, table_by),
                "Task outcomes",
                "Mean over seeds [95 % Student-t interval]; final_<label> is the share of "
                "agents ending in that label, share_<label> the share of (agent, t) rows; "
                "times to find are censored at T, except time_to_find_finders (finders "
                "only; a dash where no run had a finder).",
                max_rows=60,
                files=("task_outcomes.csv", "task_outcomes.parquet"),
            )
        )
    for name, title, caption in (
        (
            "contagion_vs_baseline",
            "Contagion against the baseline condition",
            "Excess adoption of a seen label minus the baseline's at the same seeds: the "
            "part of the alignment a common cause cannot explain.",
        ),
        (
            "empathic_accuracy",
            "Empathic accuracy",
            "Mean predicted probability of the labels actually seen, against chance 1/8.",
        ),
    ):
        frame = tables.frames.get(name)
        if frame is not None:
            out.append(
                html.table_from_frame(
                    frame, title, caption, max_rows=60, files=(f"{name}.csv", f"{name}.parquet")
                )
            )
    return out


def build_report(
    sources: Sequence[Source],
    groups: Sequence[Group],
    tables: Tables,
    figures: Sequence[tuple[FigureJob, bytes]],
    files: Sequence[str],
) -> html.Report:
    """Arrange the analysis as a :class:`experiments.analyse.html.Report`."""
    keys = key_columns(groups)
    sections = _figure_sections(figures)  # figures first: the overview a reader looks for
    sections.append(
        html.Section(
            "Summary",
            "Means over seeds with 95 % Student-t intervals. A dash (—) marks a value the "
            "metric leaves undefined; the note under the table says why.",
            tables=tuple(_summary_tables(tables, keys)),
        )
    )
    previews = tuple(
        html.table_from_frame(
            frame, name, max_rows=TABLE_PREVIEW_ROWS, files=(f"{name}.csv", f"{name}.parquet")
        )
        for name, frame in tables.frames.items()
    )
    sections.append(
        html.Section("Tables", "The first rows of every table written.", tables=previews)
    )
    total_runs = sum(g.traces["run_id"].nunique() for g in groups)
    summary = (
        f"{len(sources)} source{'s' if len(sources) > 1 else ''}, {len(groups)} "
        f"group{'s' if len(groups) > 1 else ''}, {total_runs} runs, "
        f"{sum(len(g.traces) for g in groups)} trace rows.",
        f"{len(figures)} figures and {len(tables.frames)} tables; "
        + (
            f"{len(tables.not_applicable)} metric × group combinations do not apply "
            "(listed below, with the reason)."
            if tables.not_applicable
            else "every metric applies."
        ),
    )
    return html.Report(
        title="social-affect analysis: " + ", ".join(s.name for s in sources),
        summary=summary,
        sources=tuple(_source_info(s) for s in sources),
        sections=tuple(sections),
        not_applicable=tuple(html.NotApplicable(*item) for item in tables.not_applicable),
        metric_docs=tuple(
            html.MetricDoc(name, m.description, m.formula, m.reference, m.per)
            for name, m in metrics.METRICS.items()
        ),
        column_docs=tuple(STEP_COLUMNS.items()),
        files=tuple(files),
    )


def _figure_sections(figures: Sequence[tuple[FigureJob, bytes]]) -> list[html.Section]:
    """One section per figure section, in the order the figures come."""
    by_section: dict[str, list] = {}
    for job, data in figures:
        by_section.setdefault(job.section, []).append(
            html.Figure(job.title, job.caption, data, job.file, wide=job.wide)
        )
    sections = []
    for title, figs in by_section.items():
        intro = ""
        if title == "Comparison":
            intro = "Every analysed group side by side (a group is a source or a sweep cell)."
        sections.append(html.Section(title, intro, figures=tuple(figs)))
    return sections


def _source_info(source: Source) -> html.SourceInfo:
    traces = source.traces
    agents = traces.groupby("run_id")["agent"].nunique()
    column = "condition" if "condition" in traces else "scenario"
    facts = [
        ("runs", str(traces["run_id"].nunique())),
        (
            "agents per run",
            f"{agents.min()}" + (f"–{agents.max()}" if agents.max() != agents.min() else ""),
        ),
        ("steps per run", str(int(traces.groupby("run_id")["t"].nunique().max()))),
        (column + "s", ", ".join(dict.fromkeys(traces[column].astype(str)))),
        ("seeds", ", ".join(str(s) for s in sorted(traces["seed"].unique().tolist())[:20])),
    ]
    if "cell" in traces:
        facts.append(("cells", ", ".join(sorted(traces["cell"].astype(str).unique()))))
    graphs = source.graphs
    if graphs:
        described = sorted({f"{g.num_nodes} nodes, {len(g.edges)} edges" for g in graphs.values()})
        facts.append(("graph", "; ".join(described)))
    else:
        facts.append(("graph", "none in provenance.json (graph metrics do not apply)"))
    return html.SourceInfo(source.name, source.kind, tuple(facts), source.provenance)
