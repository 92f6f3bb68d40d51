"""``social-affect run PRESET_OR_FILE``: every condition of an experiment at the same seeds.

The command checks its inputs (:func:`plan`), runs each (condition, seed) with
:func:`experiments.simulation.run_table`, appending the traces to ``traces.parquet`` as they
finish, and writes ``summary.md`` / ``summary.csv`` (the task measures and label shares of
:func:`social_affect.metrics.run_outcomes`, under its names, summarised over seeds by
:func:`social_affect.metrics.summarise`, after a table of what each condition changes against
the base experiment) and ``provenance.json``. A rerun into a folder an earlier ``run`` made
removes the ``analysis/`` that ``analyse`` made there from the traces it replaces, and says
so (:func:`experiments.outputs.staged_output`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from experiments.experiment import Experiment, ResolvedExperiment, load_experiment
from experiments.simulation import run_tables
from social_affect.emotion import LABELS
from social_affect.traces import table_to_frame

LONG_RUN_SECONDS = 60.0
"""A ``run`` estimated (:func:`experiments.simulation.estimated_seconds`) to take longer says
so, with the estimate, before it starts."""
DEFAULT_SEEDS = 10
MAX_SEEDS = 100_000
"""Most seeds one ``run`` takes (``--seeds``), per condition: 100,000 seeds of ``empathy``'s
four conditions are 48 million trace rows; more (or other seed values) is a sweep's job."""


# --------------------------------------------------------------------------------------------
# Summaries
# --------------------------------------------------------------------------------------------

RUN_MEASURES: tuple[tuple[str, str], ...] = (
    ("time_to_find", "time to find, per agent (mean over agents; unfound = T)"),
    ("group_time_to_find", "time to find, group (first find by any agent; unfound = T)"),
    ("success_rate", "success rate, per agent (share of agents that found the object)"),
    ("group_found", "success, group (any agent found the object)"),
)
TIME_MEASURES: tuple[str, ...] = ("time_to_find", "group_time_to_find")
"""The run measures that are step counts in [0, T] (an unfound agent counts T)."""
SUMMARY_COLUMNS: tuple[str, ...] = (
    "run_id",
    "condition",
    "seed",
    "agent",
    "t",
    "found",
    "valence",
    "arousal",
    "label",
    "episode",
)
"""The trace columns :func:`run_measures` reads."""
_LABEL_MEASURES = tuple(f"share_{label}" for label in LABELS) + tuple(
    f"final_{label}" for label in LABELS
)


def check_censoring(frame: pd.DataFrame, steps: Mapping[str, int]) -> None:
    """Refuse an unfound agent whose rows are not its condition's T: it would be censored wrong.

    Parameters
    ----------
    frame : DataFrame
        Trace columns :data:`SUMMARY_COLUMNS`.
    steps : mapping
        Rows per run T of each condition.
    """
    from social_affect.metrics import agent_outcomes

    agents = agent_outcomes(frame)
    horizon = agents["condition"].map(steps)
    wrong = ~agents["found"] & (agents["steps"] != horizon)
    if wrong.any():
        bad = agents[wrong].iloc[0]
        raise ValueError(
            f"run_measures: {bad['run_id']!r} {bad['agent']} never found the object but has "
            f"{bad['steps']} rows, not T = {horizon[wrong].iloc[0]} of condition "
            f"{bad['condition']!r}"
        )


def run_measures(frame: pd.DataFrame, steps: Mapping[str, int] | None = None) -> pd.DataFrame:
    """One row per (condition, seed): the task measures and label shares of that run.

    A run of several episodes (``world.episodes``) is measured episode by episode and its
    row is the mean over its episodes. The columns of
    :func:`social_affect.metrics.run_outcomes` (the ``analyse`` report's) the summary shows:
    ``time_to_find`` (per agent, unfound agents censored at T, mean over agents),
    ``group_time_to_find`` (the first find by anyone, T if none), ``success_rate``,
    ``group_found`` (as 0/1), ``share_<label>`` and ``final_<label>``.

    Parameters
    ----------
    frame : DataFrame
        Trace columns :data:`SUMMARY_COLUMNS`.
    steps : mapping, optional
        Rows per run T of each condition, checked by :func:`check_censoring` when given.
    """
    from experiments.episodes import episodes_as_runs, mean_over_episodes
    from social_affect.metrics import run_outcomes

    frame = episodes_as_runs(frame)  # several episodes: each measured alone, then averaged
    if steps is not None:
        check_censoring(frame, steps)
    runs = run_outcomes(frame)
    runs["group_found"] = runs["group_found"].astype(np.float64)
    runs = runs[["condition", "seed", *(m for m, _ in RUN_MEASURES), *_LABEL_MEASURES]]
    return mean_over_episodes(runs) if runs.duplicated(["condition", "seed"]).any() else runs


def summary_table(
    runs: pd.DataFrame, conditions: Sequence[str], steps: Mapping[str, int] | None = None
) -> pd.DataFrame:
    """Each measure per condition: mean over seeds with a 95% interval
    (:func:`social_affect.metrics.summarise`).

    With ``steps`` (rows per run T of each condition), a time to find lies in [0, T] (an
    unfound agent counts T), so its interval is taken within that range too, never past T.

    Returns
    -------
    DataFrame with ``condition``, ``measure``, ``n`` (seeds), ``mean``, ``sd``, ``ci_low``,
    ``ci_high``, ``interval``; conditions in the given order.
    """
    from social_affect.metrics import MEASURE_RANGES, summarise

    measures = [*(m for m, _ in RUN_MEASURES), *_LABEL_MEASURES]
    parts = []
    for condition in conditions:
        ranges = dict(MEASURE_RANGES)
        if steps is not None:
            ranges.update({m: (0.0, float(steps[condition])) for m in TIME_MEASURES})
        part = runs[runs["condition"] == condition]
        parts.append(summarise(part, measures, by=("condition",), level=0.95, ranges=ranges))
    table = pd.concat(parts, ignore_index=True)
    order = {c: k for k, c in enumerate(conditions)}
    table = table.sort_values(
        ["condition", "measure"],
        key=lambda s: s.map(order) if s.name == "condition" else s.map(measures.index),
    )
    return table.reset_index(drop=True)


def _interval(row: pd.Series, percent: bool = False) -> str:
    scale = 100.0 if percent else 1.0
    mean = row["mean"] * scale
    if not np.isfinite(row["ci_low"]):
        return f"{mean:.1f}" + ("%" if percent else "")
    low, high = row["ci_low"] * scale, row["ci_high"] * scale
    unit = "%" if percent else ""
    return f"{mean:.1f}{unit} [{low:.1f}, {high:.1f}]"


def _cell_reader(summary: pd.DataFrame) -> Callable[..., str]:
    """``cell(condition, measure, percent=False)``: that summary row as text, "n/a" if none."""
    lookup = {(r.condition, r.measure): r for r in summary.itertuples(index=False)}

    def cell(condition: str, measure: str, percent: bool = False) -> str:
        row = lookup.get((condition, measure))
        return "n/a" if row is None else _interval(pd.Series(row._asdict()), percent)

    return cell


def conditions_markdown(
    experiment: Experiment,
    resolved: Sequence[ResolvedExperiment],
    overrides: Mapping[str, Any] | None = None,
) -> list[str]:
    """summary.md's lines saying what each condition changes against the base experiment
    (:meth:`experiments.experiment.Experiment.changes` with the run's ``overrides``)."""
    from experiments.experiment import changes_text

    lines = [
        "## Conditions",
        "",
        "What each condition changes against the base experiment (the file's [world] and "
        "[agents] tables), as key = value.",
        "",
        "| condition | changes |",
        "|---|---|",
    ]
    for r in resolved:
        text = changes_text(experiment.changes(r.condition, overrides)) or "the base"
        cell = text.replace("|", "\\|")  # a '|' in a value would end the table cell
        lines.append(f"| {r.condition} | {cell} |")
    return [*lines, ""]


def summary_markdown(
    summary: pd.DataFrame,
    experiment: Experiment,
    resolved: Sequence[ResolvedExperiment],
    seeds,
    overrides: Mapping[str, Any] | None = None,
) -> str:
    """summary.md: what each condition changes, the task table and the label tables, one
    row per condition (``overrides``: the run-wide ones the conditions were resolved with)."""
    seeds = list(seeds)
    cell = _cell_reader(summary)
    first = resolved[0]
    lines = [
        f"# {experiment.name}",
        "",
        experiment.description or "",
        "",
        f"{first.num_agents} agents on {first.graph.name} ({first.num_nodes} nodes), "
        f"T = {first.world.steps} steps per run, seeds {seeds[0]}..{seeds[-1]} "
        f"({len(seeds)} per condition, the same for every condition).",
        "",
        "Each cell: the mean over seeds [95% interval: Wilson for 0/1 measures, t on the "
        "log or logit scale for bounded ones, t otherwise]. Times are steps t (rows) "
        "of the first sighting, with unfound agents (or groups) censored at T.",
        "",
        *conditions_markdown(experiment, resolved, overrides),
        "## Task",
        "",
        "| condition | time to find (agent) | time to find (group) | success (agent) "
        "| success (group) |",
        "|---|---|---|---|---|",
    ]
    for r in resolved:
        c = r.condition
        lines.append(
            f"| {c} | {cell(c, 'time_to_find')} | {cell(c, 'group_time_to_find')} "
            f"| {cell(c, 'success_rate', True)} | {cell(c, 'group_found', True)} |"
        )
    for title, prefix, note in (
        ("Share of time in each label", "share_", "share of all (agent, t) rows"),
        ("Share of last labels", "final_", "share of agents whose last row has the label"),
    ):
        lines += [
            "",
            f"## {title}",
            "",
            f"Percent; {note}.",
            "",
            "| condition | " + " | ".join(LABELS) + " |",
            "|---|" + "---|" * len(LABELS),
        ]
        for r in resolved:
            cells = [cell(r.condition, f"{prefix}{label}", True) for label in LABELS]
            lines.append(f"| {r.condition} | " + " | ".join(cells) + " |")
    lines += ["", "Measures:", ""]
    lines += [f"- `{m}`: {text}" for m, text in RUN_MEASURES]
    lines += [
        "- `share_<label>`: share of the run's (agent, t) rows with that felt label",
        "- `final_<label>`: share of the run's agents whose last row has that felt label",
        "",
    ]
    return "\n".join(lines)


def _console_table(summary: pd.DataFrame, resolved: Sequence[ResolvedExperiment]) -> str:
    """The task table the command prints: one line per condition."""
    cell = _cell_reader(summary)
    columns = (
        ("time to find (agent)", "time_to_find", False),
        ("time to find (group)", "group_time_to_find", False),
        ("success (agent)", "success_rate", True),
    )
    width = max(len("condition"), *(len(r.condition) for r in resolved)) + 2
    lines = [f"{'condition':<{width}}" + "".join(f"{title:>26}" for title, _, _ in columns)]
    for r in resolved:
        cells = [cell(r.condition, measure, percent) for _, measure, percent in columns]
        lines.append(f"{r.condition:<{width}}" + "".join(f"{c:>26}" for c in cells))
    lines.append(
        "(mean over seeds [95% interval: Wilson where each seed's value is 0 or 1, t on the "
        "logit scale for shares of agents and for times within [0, T]]; unfound censored at T)"
    )
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# The command
# --------------------------------------------------------------------------------------------


def world_block(experiment: ResolvedExperiment) -> dict[str, Any]:
    """The graph as the paper run writes it: name and edges (renumbered nodes)."""
    return {"name": experiment.graph.name, "edges": experiment.graph.edges.tolist()}


def provenance(
    experiment: Experiment, resolved: Sequence[ResolvedExperiment], seeds: Sequence[int]
) -> dict[str, Any]:
    """provenance.json: what produced the outputs, every condition's resolved experiment."""
    from experiments.outputs import provenance_header

    first = resolved[0]
    return {
        **provenance_header("run"),
        "experiment": experiment.name,
        "seeds": [int(s) for s in seeds],
        "seed_scheme": (
            "SeedSequence(seed) children: world first, then agent_0, agent_1, ...; random "
            "displays from seeding.display_rng(seed, i); each agent's uniforms drawn in one "
            "block of T"
        ),
        "driver": "engine",
        "num_nodes": first.num_nodes,
        "world": world_block(first),
        "conditions": {r.condition: r.as_dict() for r in resolved},
    }


def _usage(error: ValueError) -> Exception:
    from experiments import UsageError

    return UsageError(str(error))


def plan(args: Any) -> tuple[Experiment, list[ResolvedExperiment], list[int], Path]:
    """Check every input of ``social-affect run`` before any work; UsageError otherwise.

    ``--seeds`` is at most :data:`MAX_SEEDS`; ``--agents`` (``agents.count``) and the
    experiment's ``world.steps`` are bounded by :data:`experiments.experiment.MAX_AGENTS` and
    :data:`~experiments.experiment.MAX_STEPS`.
    """
    from experiments import UsageError

    try:
        experiment = load_experiment(args.experiment)
    except ValueError as error:
        raise _usage(error) from None
    seeds = DEFAULT_SEEDS if args.seeds is None else args.seeds
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise UsageError(f"--seeds must be an integer >= 1, got {seeds!r}")
    if seeds > MAX_SEEDS:
        raise UsageError(
            f"--seeds must be an integer in 1..{MAX_SEEDS:,}, got {seeds:,} "
            "(more seeds are a sweep's job: social-affect sweep)"
        )
    if args.conditions is None:
        names = list(experiment.condition_names)
    else:
        names = [c.strip() for c in str(args.conditions).split(",")]
        unknown = [c for c in names if c not in experiment.condition_names]
        if unknown or not all(names):
            raise UsageError(
                f"--conditions {args.conditions!r}: unknown condition(s) "
                f"{', '.join(repr(c) for c in unknown) or repr('')}; "
                f"{experiment.name} has: {', '.join(experiment.condition_names)}"
            )
        names = list(dict.fromkeys(names))
    overrides = run_overrides(args)
    try:
        resolved = [experiment.resolve(name, overrides) for name in names]
    except ValueError as error:
        message = str(error).replace("overrides: agents.count", "--agents (agents.count)")
        raise UsageError(message) from None
    out = Path(args.out) if args.out is not None else Path("outputs") / experiment.name
    return experiment, resolved, list(range(seeds)), out


def run_overrides(args: Any) -> dict[str, Any]:
    """The dotted overrides ``run`` applies to every condition: ``--agents`` as
    ``agents.count``; UsageError for a bad value."""
    from experiments import UsageError

    if args.agents is None:
        return {}
    if isinstance(args.agents, bool) or not isinstance(args.agents, int) or args.agents < 1:
        raise UsageError(f"--agents must be an integer >= 1, got {args.agents!r}")
    return {"agents.count": args.agents}


def duration_text(seconds: float) -> str:
    """``seconds`` in the unit a person plans with: ``"3 min"``, ``"5.2 h"``, ``"41 days"``."""
    if seconds < 2 * 3600:
        return f"{max(1, round(seconds / 60))} min"
    if seconds < 3 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:,.0f} days"


def long_run_warning(resolved: Sequence[ResolvedExperiment], seeds: Sequence[int]) -> str | None:
    """The line printed before a run estimated to take over :data:`LONG_RUN_SECONDS`, or None.

    The estimate is :func:`experiments.simulation.estimated_seconds` of each condition, times
    the seeds: rough (a factor of about 3), for one core.
    """
    from experiments.simulation import estimated_seconds

    each = [estimated_seconds(r) for r in resolved]
    total = len(seeds) * sum(each)
    if total <= LONG_RUN_SECONDS:
        return None
    slowest = resolved[int(np.argmax(each))]
    runs = len(seeds) * len(resolved)
    horizon = max(a.horizon for a in slowest.agent_specs)
    return (
        f"{runs:,} run{'s' * (runs != 1)}, the longest {slowest.num_agents:,} agents on "
        f"{slowest.num_nodes:,} nodes at horizon {horizon} for {slowest.world.steps:,} steps: "
        f"expect about {duration_text(total)} on one core (Ctrl-C stops cleanly)"
    )


def command(args: Any) -> int:
    """``social-affect run PRESET_OR_FILE``: run every condition at the same seeds."""
    import sys

    from experiments.outputs import check_output_dir, staged_output
    from social_affect.traces import TraceWriter, write_json, write_text

    experiment, resolved, seeds, out = plan(args)
    check_output_dir(out, force=args.force, command="run")
    warning = long_run_warning(resolved, seeds)
    if warning is not None:
        print(f"social-affect run: {warning}", file=sys.stderr, flush=True)
    small, removed = [], []
    with staged_output(out, force=args.force, command="run", removed=removed) as stage:
        # Runs are appended to the staged Parquet file as they finish (encoded on a thread
        # while the next run is simulated), so memory holds at most two runs' traces; the
        # folder only changes when every file is complete.
        with TraceWriter(stage / "traces.parquet") as writer:
            for table in run_tables(resolved, seeds, description=f"{experiment.name} runs"):
                writer.write(table)
                small.append(table.select(list(SUMMARY_COLUMNS)))
            # the summary is computed while the writer thread encodes the last run's table
            steps = {r.condition: r.world.steps for r in resolved}
            frame = table_to_frame(pa.concat_tables(small))
            runs = run_measures(frame, steps)
            summary = summary_table(runs, [r.condition for r in resolved], steps)
        rows = writer.rows
        summary.to_csv(stage / "summary.csv", index=False, float_format="%.6g")
        markdown = summary_markdown(summary, experiment, resolved, seeds, run_overrides(args))
        write_text(markdown, stage / "summary.md")
        write_json(provenance(experiment, resolved, seeds), stage / "provenance.json")
    conditions = f"{len(resolved)} condition{'s' * (len(resolved) != 1)}"
    seed_count = f"{len(seeds)} seed{'s' * (len(seeds) != 1)}"
    stale = "".join(
        f"; removed {name}/, made from the traces this run replaced" for name in removed
    )
    print(
        f"wrote {rows:,} trace rows ({conditions} x {seed_count}) to {out}/: "
        f"traces.parquet, summary.md, summary.csv, provenance.json{stale}"
    )
    print(_console_table(summary, resolved))
    return 0


__all__ = [
    "DEFAULT_SEEDS",
    "MAX_SEEDS",
    "RUN_MEASURES",
    "SUMMARY_COLUMNS",
    "check_censoring",
    "command",
    "conditions_markdown",
    "duration_text",
    "long_run_warning",
    "plan",
    "provenance",
    "run_measures",
    "run_overrides",
    "summary_markdown",
    "summary_table",
    "world_block",
]
