"""``social-affect analyse PATH... [--out DIR] [--force]``: metrics, figures and a report.

PATH is any of:

* a traces file (Parquet, the trace schema), with ``provenance.json`` beside it if there;
* a run folder (``traces.parquet`` + ``provenance.json``, as ``run`` and ``paper`` write);
* a sweep folder (``parts/*.parquet`` + ``provenance.json`` with ``cells.<cell>.world``):
  every cell is analysed on its own graph, and the cells are compared.

The graph comes from ``provenance.json`` (``world.edges``; a sweep: ``cells.<cell>.world``).

Outputs (staged beside ``--out`` and swapped in together; default ``PATH/analysis`` for one
folder, the file's folder ``/analysis`` for one traces file):

* ``steps.csv`` / ``steps.parquet`` — :func:`social_affect.metrics.step_metrics`: one row per
  (run_id, t) with ``synchrony``, ``synchrony_weighted`` and every other per-step metric that
  applies;
* ``<metric>.csv`` / ``<metric>.parquet`` for every other metric of
  :data:`social_affect.metrics.METRICS` that applies (``label_occupancy``, ``run_outcomes``,
  ``task_outcomes``, ``contagion``, ...), and ``not_applicable.csv`` naming those that do not,
  with the reason;
* the figures as PNG (and one animated GIF per analysed group);
* ``report.html`` — self-contained: every figure embedded, tables, each source's provenance,
  what each metric means and what does not apply;
* ``provenance.json`` — what ran, on which paths, when (the only file holding times and
  paths).

Every file but ``provenance.json`` is a function of the inputs, byte for byte.
"""

from __future__ import annotations

import json
import os
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from experiments import UsageError

PROVENANCE = "provenance.json"
TRACES = "traces.parquet"
PARTS = "parts"

MAX_CONDITION_FIGURES = 8
"""Per group, conditions drawn one figure each (the rest are in the comparison figures)."""
MAX_GROUP_FIGURES = 6
"""Groups (sweep cells, sources) drawn in detail; all of them enter the comparisons."""
GIF_MAX_FRAMES = 45
TABLE_PREVIEW_ROWS = 20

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


# --------------------------------------------------------------------------------------------
# sources


@dataclass(frozen=True)
class Graph:
    """A world graph as the provenance gives it: renumbered edges and the node count."""

    edges: np.ndarray  # (E, 2) int64
    num_nodes: int


@dataclass(frozen=True)
class Source:
    """One PATH, read.

    Attributes
    ----------
    name : str
        How the report names it (the file or folder name, never an absolute path).
    path : Path
    kind : str
        ``"traces file"``, ``"run folder"`` or ``"sweep folder"``.
    traces : DataFrame
    provenance : dict or None
    graphs : dict
        Cell (``None`` outside sweeps) → :class:`Graph`, where the provenance has one.
    """

    name: str
    path: Path
    kind: str
    traces: pd.DataFrame
    provenance: dict | None
    graphs: dict[str | None, Graph] = field(default_factory=dict)


def _read_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise UsageError(f"{path}: not a readable JSON file ({error})") from None
    if not isinstance(data, dict):
        raise UsageError(f"{path}: expected a JSON object, got {type(data).__name__}")
    return data


def _graph(block: Any, where: str, fallback_nodes: Any = None) -> Graph | None:
    """A :class:`Graph` from a provenance ``world`` block; None when it names no edges."""
    if not isinstance(block, dict) or "edges" not in block:
        return None
    edges = block["edges"]
    try:
        array = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        exact = np.array_equal(array, np.asarray(edges, dtype=float).reshape(-1, 2))
    except (TypeError, ValueError):
        exact = False
    if not exact or (array.size and array.min() < 0):
        raise UsageError(
            f"{where}.edges must be a list of [i, j] pairs of node numbers >= 0, "
            f"got {str(edges)[:80]}"
        )
    num_nodes = block.get("num_nodes", fallback_nodes)
    if num_nodes is None:
        num_nodes = int(array.max()) + 1 if array.size else 1
    if isinstance(num_nodes, bool) or not isinstance(num_nodes, int) or num_nodes < 1:
        raise UsageError(f"{where}.num_nodes must be a positive integer, got {num_nodes!r}")
    if array.size and array.max() >= num_nodes:
        raise UsageError(
            f"{where}.edges name node {int(array.max())}, beyond num_nodes = {num_nodes}"
        )
    return Graph(array, num_nodes)


def _read_traces(path: Path) -> pd.DataFrame:
    from social_affect.traces import read_traces

    try:
        traces = read_traces(path)
    except (ValueError, FileNotFoundError) as error:
        raise UsageError(str(error)) from None
    if traces.empty:
        raise UsageError(f"{path}: the traces file has no rows")
    return traces


def load_source(path: str | os.PathLike) -> Source:
    """Read one PATH (a traces file, a run folder or a sweep folder).

    Raises
    ------
    experiments.UsageError
        For a path that is none of these, an unreadable file or a malformed provenance,
        naming the path and what was expected.
    """
    given = os.fspath(path)
    if not given.strip():
        raise UsageError("PATH must be a non-empty path")
    path = Path(given)
    if path.is_file():
        traces = _read_traces(path)
        beside = path.parent / PROVENANCE
        provenance = _read_json(beside) if path.name == TRACES and beside.is_file() else None
        return _with_graphs(path.name, path, "traces file", traces, provenance)
    if not path.is_dir():
        raise UsageError(f"{given}: no such file or folder")
    provenance = _read_json(path / PROVENANCE) if (path / PROVENANCE).is_file() else None
    name = path.resolve().name or given
    if (path / PARTS).is_dir():
        parts = sorted((path / PARTS).glob("*.parquet"))
        if not parts:
            raise UsageError(f"{given}: a sweep folder whose {PARTS}/ holds no .parquet parts")
        traces = pd.concat([_read_traces(p) for p in parts], ignore_index=True)
        return _with_graphs(name, path, "sweep folder", traces, provenance)
    if (path / TRACES).is_file():
        return _with_graphs(name, path, "run folder", _read_traces(path / TRACES), provenance)
    raise UsageError(
        f"{given}: neither a traces file, a run folder ({TRACES}) nor a sweep folder "
        f"({PARTS}/*.parquet)"
    )


def _with_graphs(name, path, kind, traces, provenance) -> Source:
    graphs: dict[str | None, Graph] = {}
    if provenance is not None:
        if kind == "sweep folder":
            cells = provenance.get("cells")
            if isinstance(cells, dict):
                for cell, block in cells.items():
                    world = block.get("world") if isinstance(block, dict) else None
                    graph = _graph(world, f"{PROVENANCE} → cells.{cell}.world")
                    if graph is not None:
                        graphs[str(cell)] = graph
        else:
            graph = _graph(
                provenance.get("world"), f"{PROVENANCE} → world", provenance.get("num_nodes")
            )
            if graph is not None:
                graphs[None] = graph
    for graph in graphs.values():
        top = int(traces["node"].max())
        if top >= graph.num_nodes:
            raise UsageError(
                f"{path}: the traces visit node {top} but the graph in {PROVENANCE} has "
                f"{graph.num_nodes} nodes"
            )
    return Source(name, path, kind, traces, provenance, graphs)


def default_out(paths: Sequence[str]) -> Path:
    """``PATH/analysis`` for a run folder; ``<folder of the file>/analysis`` for one file;
    the sibling ``PATH-analysis`` for a sweep folder, whose only Parquet files are its parts."""
    if len(paths) != 1:
        raise UsageError("--out is required when analysing more than one PATH")
    path = Path(paths[0])
    if path.is_file():
        return path.parent / "analysis"
    if (path / "sweep.json").is_file():
        return path.with_name(f"{path.name}-analysis")
    return path / "analysis"


# --------------------------------------------------------------------------------------------
# groups: what is analysed together (one graph)


@dataclass(frozen=True)
class Group:
    """Traces analysed together on one graph: a source, or one cell of a sweep."""

    name: str  # "" for the only group
    source: str
    cell: str | None
    traces: pd.DataFrame
    graph: Graph | None


def groups_of(sources: Sequence[Source]) -> list[Group]:
    """One group per source, or per cell of a sweep source (cells in sorted order)."""
    many_sources = len(sources) > 1
    names = [s.name for s in sources]
    labels = [
        f"{n} ({i + 1})" if names.count(n) > 1 else n for i, n in enumerate(names)
    ]  # two folders both called "analysis" stay apart
    groups = []
    for source, label in zip(sources, labels, strict=True):
        if source.kind == "sweep folder" and "cell" in source.traces:
            for cell, part in source.traces.groupby("cell", sort=True):
                name = f"{label} · {cell}" if many_sources else str(cell)
                graph = source.graphs.get(str(cell))
                groups.append(Group(name, label, str(cell), part.reset_index(drop=True), graph))
        else:
            name = label if many_sources else ""
            groups.append(Group(name, label, None, source.traces, source.graphs.get(None)))
    return groups


def _key_columns(groups: Sequence[Group]) -> list[str]:
    keys = []
    if len({g.source for g in groups}) > 1:
        keys.append("source")
    if any(g.cell is not None for g in groups):
        keys.append("cell")
    return keys


def _tag(frame: pd.DataFrame, group: Group, keys: Sequence[str]) -> pd.DataFrame:
    values = {"source": group.source, "cell": group.cell}
    tagged = frame.copy()
    for position, key in enumerate(keys):
        column = tagged.pop(key) if key in tagged else values[key]  # a sweep's traces carry it
        tagged.insert(position, key, column)
    tagged.attrs = dict(frame.attrs)
    return tagged


# --------------------------------------------------------------------------------------------
# metrics


@dataclass
class Tables:
    """The metric tables of every group, concatenated, and what did not apply where."""

    frames: dict[str, pd.DataFrame] = field(default_factory=dict)
    not_applicable: list[tuple[str, str, str]] = field(default_factory=list)  # metric, where, why
    undefined: dict[str, dict[str, str]] = field(default_factory=dict)


def compute_tables(groups: Sequence[Group]) -> Tables:
    """Every metric of the registry over every group; ValueError → not applicable."""
    from social_affect import metrics

    keys = _key_columns(groups)
    pieces: dict[str, list[pd.DataFrame]] = {}
    result = Tables()

    def keep(name: str, frame: pd.DataFrame, group: Group) -> None:
        pieces.setdefault(name, []).append(_tag(frame, group, keys))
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


# --------------------------------------------------------------------------------------------
# figures


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=-]+", "_", text).strip("_") or "all"


@dataclass
class FigureJob:
    """A figure to draw: its file name, report title and caption, and how to draw it."""

    file: str
    title: str
    caption: str
    draw: Callable[[Path], Any]
    wide: bool = False
    section: str = ""


def _conditions(traces: pd.DataFrame) -> list[str]:
    column = "condition" if "condition" in traces else "scenario"
    return list(dict.fromkeys(traces[column].astype(str)))


def _condition_rows(traces: pd.DataFrame, condition: str) -> pd.DataFrame:
    column = "condition" if "condition" in traces else "scenario"
    return traces[traces[column].astype(str) == condition]


def _representative(part: pd.DataFrame) -> tuple[str, pd.DataFrame]:
    """The run with the lowest seed (then run_id) of a condition: a stated, simple rule."""
    firsts = part.groupby("run_id", sort=True)["seed"].first().sort_values(kind="stable")
    run_id = str(firsts.index[0])
    return run_id, part[part["run_id"] == run_id]


def figure_jobs(groups: Sequence[Group], tables: Tables) -> list[FigureJob]:
    """Every figure of the report, in order (not yet drawn)."""
    from social_affect import plotting

    jobs: list[FigureJob] = []
    keys = _key_columns(groups)
    steps_all = tables.frames.get("steps")
    runs_all = tables.frames.get("run_outcomes")
    for index, group in enumerate(groups):
        if index >= MAX_GROUP_FIGURES:
            break
        section = group.name or "Figures"
        prefix = f"{_slug(group.name)}_" if group.name else ""
        traces = group.traces
        steps = _rows_of(steps_all, group, keys)
        runs = _rows_of(runs_all, group, keys)
        multi = bool(traces.groupby("run_id")["agent"].nunique().max() > 1)
        graph = group.graph
        conditions = _conditions(traces)
        if graph is not None:
            jobs.append(
                FigureJob(
                    f"{prefix}graph.png",
                    "The world graph",
                    f"{graph.num_nodes} nodes, {len(graph.edges)} edges, from provenance.json.",
                    lambda p, g=graph: plotting.graph_figure(g.edges, g.num_nodes, p),
                    section=section,
                )
            )
        if steps is not None and "synchrony" in steps:
            jobs.append(
                FigureJob(
                    f"{prefix}synchrony.png",
                    "Synchrony and the group centroid over time",
                    "Kuramoto R of the agents' angles, unweighted and radius-weighted; the "
                    "centroid's valence and arousal. Lines: mean over runs; bands: 95 % "
                    "Student-t intervals over seeds.",
                    lambda p, s=steps: plotting.synchrony_figure(s, p),
                    section=section,
                )
            )
        band_columns = [c for c in BAND_COLUMNS if steps is not None and c in steps]
        band_columns = [c for c in band_columns if steps[c].notna().any()]
        if band_columns:
            jobs.append(
                FigureJob(
                    f"{prefix}conditions.png",
                    "Per-step metrics by condition",
                    "Mean over runs (seeds) at each t with a 95 % Student-t band, one panel per "
                    "metric of steps.csv.",
                    lambda p, s=steps, c=band_columns: plotting.condition_bands_figure(s, c, p),
                    wide=True,
                    section=section,
                )
            )
        jobs.append(
            FigureJob(
                f"{prefix}label_occupancy.png",
                "Label occupancy over time",
                "Share of agents (pooled over the runs of each condition) feeling each label "
                "at each t, stacked.",
                lambda p, tr=traces: plotting.label_occupancy_figure(tr, p),
                wide=True,
                section=section,
            )
        )
        if runs is not None and {"time_to_find", "group_time_to_find"} <= set(runs.columns):
            jobs.append(
                FigureJob(
                    f"{prefix}conditions_overview.png",
                    "Time to find and label occupancy per condition",
                    "Left: mean time to find per agent and for the group (its first find), "
                    "with 95 % Student-t intervals over seeds. Right: the share of all "
                    "agent-steps spent in each label.",
                    lambda p, r=runs, tr=traces: plotting.conditions_overview_figure(r, tr, p),
                    wide=True,
                    section=section,
                )
            )
        if runs is not None:
            for measure, what, note in (
                (
                    "group_time_to_find",
                    "time to the group's first find",
                    " A run without a find counts as T (censored).",
                ),
                ("success_rate", "share of agents that found the object", ""),
            ):
                if measure in runs and runs[measure].notna().any():
                    jobs.append(
                        FigureJob(
                            f"{prefix}{measure}.png",
                            what.capitalize(),
                            "One dot per run; black: mean and 95 % Student-t interval over "
                            f"seeds.{note}",
                            lambda p, r=runs, m=measure, w=what: (
                                plotting.condition_intervals_figure(r, m, p, ylabel=w)
                            ),
                            section=section,
                        )
                    )
        for condition in conditions[:MAX_CONDITION_FIGURES]:
            part = _condition_rows(traces, condition)
            run_id, run = _representative(part)
            slug = _slug(condition)
            if multi:
                moment = _liveliest_step(steps, run_id, run)
                jobs.append(
                    FigureJob(
                        f"{prefix}circumplex_{slug}.png",
                        f"{condition}: every agent on the circumplex",
                        f"Run {run_id} (the lowest seed) at t = {moment}, the step where its "
                        "agents' feelings are most spread; trails fade over the 8 steps "
                        "before, coloured by the label felt.",
                        lambda p, r=run, c=condition, t=moment: (
                            plotting.collective_circumplex_figure(
                                r, p, t=t, title=f"{c}: {r['run_id'].iloc[0]}, t = {t}"
                            )
                        ),
                        section=section,
                    )
                )
                if graph is not None:
                    jobs.append(
                        FigureJob(
                            f"{prefix}snapshot_{slug}.png",
                            f"{condition}: the agents on the graph",
                            f"Run {run_id} at the same t = {moment}; each agent on its node, "
                            "coloured by its label.",
                            lambda p, r=run, g=graph, t=moment, c=condition: (
                                plotting.graph_snapshot_figure(
                                    r, g.edges, g.num_nodes, p, t=t, title=f"{c}: t = {t}"
                                )
                            ),
                            section=section,
                        )
                    )
            else:
                others = part[part["run_id"] != run_id]
                jobs.append(
                    FigureJob(
                        f"{prefix}circumplex_{slug}.png",
                        f"{condition}: the circumplex trajectory",
                        f"Run {run_id} (the lowest seed) in colour, numbered at its turning "
                        f"points and label changes; the other {others['run_id'].nunique()} "
                        "runs faint behind it.",
                        lambda p, r=run, o=others, c=condition, i=run_id: (
                            plotting.circumplex_figure(r, p, title=f"{c}: {i}", others=o)
                        ),
                        section=section,
                    )
                )
        first = _condition_rows(traces, conditions[0])
        run_id, run = _representative(first)
        jobs.append(
            FigureJob(
                f"{prefix}animation.gif",
                f"The whole of run {run_id}, animated",
                "Every agent on the circumplex with fading trails"
                + (", and on the graph" if graph is not None else "")
                + f"; at most {GIF_MAX_FRAMES} frames (long runs show every k-th step).",
                lambda p, r=run, g=graph: plotting.run_animation(
                    r,
                    p,
                    edges=None if g is None else g.edges,
                    num_nodes=None if g is None else g.num_nodes,
                    max_frames=GIF_MAX_FRAMES,
                    title=str(r["run_id"].iloc[0]),
                ),
                wide=graph is not None,
                section=section,
            )
        )
    if len(groups) > 1 and steps_all is not None:
        jobs.extend(_comparison_jobs(tables, keys))
    return jobs


def _liveliest_step(steps: pd.DataFrame | None, run_id: str, run: pd.DataFrame) -> int:
    """The run's step of largest spread (earliest on ties); the middle step without one."""
    if steps is not None and "spread" in steps:
        mine = steps[steps["run_id"] == run_id].sort_values("t", kind="stable")
        if mine["spread"].notna().any():
            return int(mine["t"].to_numpy()[int(np.nanargmax(mine["spread"].to_numpy()))])
    times = np.unique(run["t"])
    return int(times[len(times) // 2])


def _rows_of(frame: pd.DataFrame | None, group: Group, keys: Sequence[str]) -> pd.DataFrame | None:
    if frame is None:
        return None
    mask = np.ones(len(frame), dtype=bool)
    values = {"source": group.source, "cell": group.cell}
    for key in keys:
        mask &= (frame[key] == values[key]).to_numpy()
    part = frame[mask]
    return part if len(part) else None


def _series(frame: pd.DataFrame, keys: Sequence[str]) -> pd.DataFrame:
    """The frame with ``condition`` replaced by "<source · cell> · <condition>" for comparing."""
    label = frame["condition"].astype(str)
    for key in reversed(keys):
        label = frame[key].astype(str) + " · " + label
    return frame.assign(condition=label)


def _comparison_jobs(tables: Tables, keys) -> list[FigureJob]:
    from social_affect import plotting

    section = "Comparison"
    jobs = []
    steps = _series(tables.frames["steps"], keys)
    columns = [c for c in BAND_COLUMNS if c in steps and steps[c].notna().any()]
    if columns:
        jobs.append(
            FigureJob(
                "compare_conditions.png",
                "Per-step metrics, every group and condition",
                "Mean over seeds at each t with 95 % Student-t bands; series named "
                "group · condition.",
                lambda p: plotting.condition_bands_figure(steps, columns, p),
                wide=True,
                section=section,
            )
        )
    runs = tables.frames.get("run_outcomes")
    if (
        runs is not None
        and "group_time_to_find" in runs
        and runs["group_time_to_find"].notna().any()
    ):
        series = _series(runs, keys)
        jobs.append(
            FigureJob(
                "compare_time_to_find.png",
                "Time to the group's first find, every group and condition",
                "One dot per run; black: mean and 95 % Student-t interval over seeds.",
                lambda p: plotting.condition_intervals_figure(
                    series, "group_time_to_find", p, ylabel="time to first find"
                ),
                wide=True,
                section=section,
            )
        )
    return jobs


# --------------------------------------------------------------------------------------------
# the report


def wide_summary(summary: pd.DataFrame, by: Sequence[str]) -> pd.DataFrame:
    """A :func:`social_affect.metrics.summarise` table as measures × groups.

    Each cell reads ``mean [ci_low, ci_high]`` (3 significant digits), with ``n=k`` added
    where fewer runs than the group's most entered (NaN values are left out); a cell with
    one run has no interval.
    """
    from experiments.report import format_value

    def short(value: float) -> str:
        return "—" if pd.isna(value) else format_value(float(f"{value:.3g}"))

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


def _summary_tables(tables: Tables, keys: Sequence[str]) -> list:
    from experiments.report import table_from_frame
    from social_affect import metrics

    by = [*keys, "condition"]
    out = []
    steps = tables.frames.get("steps")
    if steps is not None:
        columns = [c for c in BAND_COLUMNS if c in steps]
        if columns:
            per_run = steps.groupby([*keys, "condition", "run_id"], sort=False)[columns].mean()
            summary = metrics.summarise(per_run.reset_index(), columns, by=by)
            out.append(
                table_from_frame(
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
            table_from_frame(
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
                table_from_frame(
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
):
    """Arrange the analysis as a :class:`experiments.report.Report`."""
    from experiments import report as html
    from social_affect import metrics

    keys = _key_columns(groups)
    by_section: dict[str, list] = {}
    for job, data in figures:
        by_section.setdefault(job.section, []).append(
            html.Figure(job.title, job.caption, data, job.file, wide=job.wide)
        )
    sections = []
    for title, figs in by_section.items():  # figures first: the overview a reader looks for
        intro = ""
        if title == "Comparison":
            intro = "Every analysed group side by side (a group is a source or a sweep cell)."
        sections.append(html.Section(title, intro, figures=tuple(figs)))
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


def _source_info(source: Source):
    from experiments.report import SourceInfo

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
    return SourceInfo(source.name, source.kind, tuple(facts), source.provenance)


# --------------------------------------------------------------------------------------------
# writing


def _write_frame(frame: pd.DataFrame, folder: Path, name: str) -> list[str]:
    from social_affect.traces import atomic_write_bytes

    plain = frame.copy()
    plain.attrs = {}  # keep the files a function of the values only
    atomic_write_bytes(folder / f"{name}.csv", lambda tmp: plain.to_csv(tmp, index=False))
    atomic_write_bytes(folder / f"{name}.parquet", lambda tmp: plain.to_parquet(tmp, index=False))
    return [f"{name}.csv", f"{name}.parquet"]


def analyse(
    sources: Sequence[Source | str | os.PathLike], folder: Path, progress: bool | None = None
) -> dict[str, Any]:
    """Analyse the sources (or paths) and write every output but provenance into ``folder``.

    Returns
    -------
    dict
        ``files`` (names written), ``sources``, ``groups``, ``not_applicable``.
    """
    from tqdm.auto import tqdm

    from experiments import report as html
    from social_affect.traces import write_text

    sources = [s if isinstance(s, Source) else load_source(s) for s in sources]
    folder = Path(folder)
    groups = groups_of(sources)
    tables = compute_tables(groups)
    files: list[str] = []
    for name, frame in tables.frames.items():
        files += _write_frame(frame, folder, name)
    if tables.not_applicable:
        files += _write_frame(
            pd.DataFrame(tables.not_applicable, columns=["metric", "where", "reason"]),
            folder,
            "not_applicable",
        )
    jobs = figure_jobs(groups, tables)
    drawn = []
    show = sys.stderr.isatty() if progress is None else progress
    for job in tqdm(jobs, desc="figures", unit="fig", disable=not show):
        path = folder / job.file
        job.draw(path)
        drawn.append((job, path.read_bytes()))
        files.append(job.file)
    files.append("report.html")
    report = build_report(sources, groups, tables, drawn, sorted(files))
    write_text(html.render(report), folder / "report.html")
    return {
        "files": files,
        "sources": sources,
        "groups": groups,
        "not_applicable": tables.not_applicable,
    }


def provenance(sources: Sequence[Source], files: Sequence[str]) -> dict[str, Any]:
    """``provenance.json``: the shared header, then every source's path, kind and origin."""
    from experiments.outputs import provenance_header

    return {
        **provenance_header("analyse"),
        "sources": [
            {
                "name": s.name,
                "path": str(s.path.resolve()),
                "kind": s.kind,
                "runs": int(s.traces["run_id"].nunique()),
                "rows": len(s.traces),
                "made_by": None if s.provenance is None else s.provenance.get("command"),
                "source_git": None if s.provenance is None else s.provenance.get("git"),
            }
            for s in sources
        ],
        "files": sorted(files),
    }


def command(args) -> int:
    """``social-affect analyse``: read every PATH, check the folder, then analyse."""
    from experiments.outputs import check_output_dir, staged_output
    from experiments.report import render  # noqa: F401  (fail early if Jinja2 is missing)
    from social_affect.traces import write_json

    paths = list(args.paths)
    out = Path(args.out) if args.out is not None else default_out(paths)
    sources = [load_source(p) for p in paths]  # every input is read and checked first
    check_output_dir(out, force=args.force, command="analyse")
    inputs = {s.path.resolve() for s in sources}
    if out.resolve() in inputs:
        raise UsageError(f"--out: {out} is one of the PATHs being analysed")
    with staged_output(out, force=args.force, command="analyse") as stage:
        result = analyse(sources, stage)
        write_json(provenance(sources, result["files"]), stage / PROVENANCE)
    print(f"analysed {len(result['groups'])} group(s) into {out}:")
    print(f"  {len(result['files'])} files; open {out / 'report.html'}")
    if result["not_applicable"]:
        print(f"  {len(result['not_applicable'])} metric(s) do not apply (listed in the report)")
    return 0
