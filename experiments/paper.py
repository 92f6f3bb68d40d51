"""The paper reproduction: five scenarios × seeds → traces, report and figures.

Outputs (all written atomically into ``out``):

* ``traces.parquet`` — one row per scenario × seed × t (DESIGN §6);
* ``provenance.json`` — package version, resolved scenarios, seeds, horizon;
* ``report.md`` — per scenario: the narrative derived from the data beside the paper's
  Table 2 row, find times per seed, and how many seeds meet each reproduction criterion;
* ``paper_s<k>_circumplex.png`` and ``paper_s3_beliefs.png``.
"""

from __future__ import annotations

import os
import platform
import sys
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

import social_affect
from experiments.runner import run_scenario
from social_affect.narrative import narrative
from social_affect.plotting import beliefs_figure, circumplex_figure
from social_affect.scenarios import PAPER_SCENARIOS, SearchScenario, scenario_world, search_model
from social_affect.traces import traces_frame, write_json, write_text, write_traces
from social_affect.validation import require_int
from social_affect.worlds import PAPER_EDGES

DEFAULT_OUT = Path("outputs/paper")
REMEMBERED_WRONG_NODE = PAPER_SCENARIOS["paper_s3"].remembered_node


@dataclass(frozen=True)
class Context:
    """Cross-scenario facts some criteria compare against."""

    mean_final_arousal_s4: float


Criterion = Callable[[pd.DataFrame, Context], bool]


def first_visible_t(run: pd.DataFrame) -> int | None:
    """First t at which the object was seen, or None."""
    seen = run.loc[run["visible"], "t"]
    return int(seen.iloc[0]) if len(seen) else None


def _label_at(run: pd.DataFrame, t: int | None) -> str | None:
    return None if t is None else str(run.loc[run["t"] == t, "label"].iloc[0])


def _first_miss_at(run: pd.DataFrame, node: int) -> int | None:
    misses = run.loc[(run["node"] == node) & ~run["visible"], "t"]
    return int(misses.iloc[0]) if len(misses) else None


CRITERIA: dict[str, dict[str, Criterion]] = {
    "paper_s1": {
        "first label alert": lambda r, c: r["label"].iloc[0] == "alert",
        "object found": lambda r, c: bool(r["found"].iloc[-1]),
        "last label calm": lambda r, c: r["label"].iloc[-1] == "calm",
    },
    "paper_s2": {
        "every label calm": lambda r, c: bool((r["label"] == "calm").all()),
        "object seen at t = 2": lambda r, c: first_visible_t(r) == 2,
    },
    "paper_s3": {
        "calm at t = 0": lambda r, c: r["label"].iloc[0] == "calm",
        "angry at the first miss at node 6": lambda r, c: (
            _label_at(r, _first_miss_at(r, REMEMBERED_WRONG_NODE)) == "angry"
        ),
        "relaxed or happy at the find": lambda r, c: (
            _label_at(r, first_visible_t(r)) in ("relaxed", "happy")
        ),
        "last label calm": lambda r, c: r["label"].iloc[-1] == "calm",
    },
    "paper_s4": {
        "first label alert": lambda r, c: r["label"].iloc[0] == "alert",
        "last label calm": lambda r, c: r["label"].iloc[-1] == "calm",
        "never found": lambda r, c: not bool(r["found"].any()),
    },
    "paper_s5": {
        "at least two angry points": lambda r, c: int((r["label"] == "angry").sum()) >= 2,
        "at least one depressed or sad point": lambda r, c: bool(
            r["label"].isin(["depressed", "sad"]).any()
        ),
        "final arousal above S4's mean": lambda r, c: (
            float(r["arousal"].iloc[-1]) > c.mean_final_arousal_s4
        ),
    },
}


NEGATIVE_LABELS = ("angry", "sad", "depressed")


@dataclass(frozen=True)
class Comparison:
    """A claim comparing two scenarios by a per-run number, averaged over seeds.

    Holds when ``mean(first) > mean(second)``.
    """

    claim: str
    measure: str
    first: str
    second: str
    per_run: Callable[[pd.DataFrame], float | None]


def _arousal_at_find(run: pd.DataFrame) -> float | None:
    t = first_visible_t(run)
    return None if t is None else float(run.loc[run["t"] == t, "arousal"].iloc[0])


def _negative_share(run: pd.DataFrame) -> float:
    return float(run["label"].isin(NEGATIVE_LABELS).mean())


COMPARISONS: tuple[Comparison, ...] = (
    Comparison(
        claim="at the find, scenario 1 is less relaxed (more aroused) than scenario 3",
        measure="arousal at the first sighting",
        first="paper_s1",
        second="paper_s3",
        per_run=_arousal_at_find,
    ),
    Comparison(
        claim="scenario 5 spends more time in negative states than scenario 4",
        measure="share of angry, sad or depressed points",
        first="paper_s5",
        second="paper_s4",
        per_run=_negative_share,
    ),
    Comparison(
        claim="scenario 5 ends more aroused than scenario 4",
        measure="arousal at the last point",
        first="paper_s5",
        second="paper_s4",
        per_run=lambda run: float(run["arousal"].iloc[-1]),
    ),
)


def compare(traces: pd.DataFrame) -> pd.DataFrame:
    """Every :data:`COMPARISONS` claim: its two means over seeds and whether it holds.

    Runs where the measure is undefined (e.g. no find) are left out of the mean.
    """
    records = []
    for comparison in COMPARISONS:
        means = []
        for scenario in (comparison.first, comparison.second):
            runs = traces[traces["scenario"] == scenario]
            values = [comparison.per_run(run.sort_values("t")) for _, run in runs.groupby("seed")]
            values = [v for v in values if v is not None]
            means.append(float(np.mean(values)) if values else float("nan"))
        records.append(
            {
                "claim": comparison.claim,
                "measure": comparison.measure,
                "first": comparison.first,
                "second": comparison.second,
                "first_mean": means[0],
                "second_mean": means[1],
                "holds": bool(means[0] > means[1]),
            }
        )
    return pd.DataFrame.from_records(records)


def check_inputs(seeds: int, horizon: int) -> None:
    """Raise ValueError for a seed count or horizon below 1."""
    require_int("seeds", seeds, 1)
    require_int("horizon", horizon, 1)


def run_all(
    seeds: int = 10, horizon: int = 4, driver: str = "env", progress: bool | None = None
) -> pd.DataFrame:
    """Every paper scenario for seeds 0..seeds-1 at one horizon, as one trace table.

    ``progress=None`` shows a bar only when attached to a terminal.
    """
    check_inputs(seeds, horizon)
    jobs = [
        (s.with_horizon(horizon), seed) for s in PAPER_SCENARIOS.values() for seed in range(seeds)
    ]
    rows = []
    disable = None if progress is None else not progress
    for scenario, seed in tqdm(jobs, desc="paper runs", unit="run", disable=disable):
        rows.extend(run_scenario(scenario, seed, driver=driver))
    return traces_frame(rows)


def evaluate(traces: pd.DataFrame) -> pd.DataFrame:
    """Every criterion for every (scenario, seed): columns scenario, seed, criterion, passed."""
    runs = {key: run.sort_values("t") for key, run in traces.groupby(["scenario", "seed"])}
    s4_final = [float(r["arousal"].iloc[-1]) for (name, _), r in runs.items() if name == "paper_s4"]
    context = Context(float(np.mean(s4_final)) if s4_final else float("nan"))
    records = []
    for (name, seed), run in runs.items():
        for criterion, check in CRITERIA.get(name, {}).items():
            records.append(
                {
                    "scenario": name,
                    "seed": int(seed),
                    "criterion": criterion,
                    "passed": bool(check(run, context)),
                }
            )
    return pd.DataFrame.from_records(records, columns=["scenario", "seed", "criterion", "passed"])


def representative_seed(verdicts: pd.DataFrame, scenario: str) -> int:
    """The lowest seed meeting all of a scenario's criteria, else seed 0."""
    mine = verdicts[verdicts["scenario"] == scenario]
    passing = mine.groupby("seed")["passed"].all()
    passing = passing[passing]
    return int(passing.index.min()) if len(passing) else 0


def _run(traces: pd.DataFrame, scenario: str, seed: int) -> pd.DataFrame:
    run = traces[(traces["scenario"] == scenario) & (traces["seed"] == seed)]
    return run.sort_values("t")


def report_markdown(traces: pd.DataFrame, verdicts: pd.DataFrame, horizon: int) -> str:
    """The reproduction report: narratives, find times and criterion counts per scenario."""
    seeds = sorted(traces["seed"].unique().tolist())
    lines = [
        "# Reproduction of Pattisapu et al. (2024), *Free Energy in a Circumplex Model of Emotion*",
        "",
        f"Seeds {seeds[0]}..{seeds[-1]} ({len(seeds)} seeds), planning horizon {horizon}, "
        f"social-affect {social_affect.__version__}.",
        "",
    ]
    for name, scenario in PAPER_SCENARIOS.items():
        lines += _scenario_section(traces, verdicts, name, scenario, len(seeds))
    if set(PAPER_SCENARIOS) <= set(traces["scenario"]):
        lines += [
            "## Comparisons between scenarios (means over seeds)",
            "",
            "| claim (paper) | measure | first | second | holds |",
            "|---|---|---:|---:|---|",
        ]
        for row in compare(traces).itertuples():
            lines.append(
                f"| {row.claim} | {row.measure} | {row.first}: {row.first_mean:.3f} | "
                f"{row.second}: {row.second_mean:.3f} | {'yes' if row.holds else 'no'} |"
            )
        lines.append("")
    return "\n".join(lines) + "\n"


def _scenario_section(
    traces: pd.DataFrame,
    verdicts: pd.DataFrame,
    name: str,
    scenario: SearchScenario,
    num_seeds: int,
) -> list[str]:
    mine = traces[traces["scenario"] == name]
    if mine.empty:
        return []
    rep = representative_seed(verdicts, name)
    lines = [
        f"## {name}: {scenario.description}",
        "",
        f"- Paper (Table 2): {scenario.paper_narrative}",
    ]
    rep_run = _run(traces, name, rep)
    lines.append(
        f"- This run (seed {rep}, representative): "
        f"{narrative(rep_run['label'].tolist(), rep_run['arousal'].tolist())}"
    )
    lines += ["", "| seed | found at t | narrative |", "|---:|---:|---|"]
    for seed, run in mine.groupby("seed"):
        run = run.sort_values("t")
        found = first_visible_t(run)
        lines.append(
            f"| {seed} | {'—' if found is None else found} | "
            f"{narrative(run['label'].tolist(), run['arousal'].tolist())} |"
        )
    lines += ["", f"| criterion | seeds meeting it (of {num_seeds}) |", "|---|---:|"]
    counts = verdicts[verdicts["scenario"] == name].groupby("criterion", sort=False)["passed"]
    for criterion, passed in counts:
        lines.append(f"| {criterion} | {int(passed.sum())} |")
    lines.append("")
    return lines


def write_figures(traces: pd.DataFrame, verdicts: pd.DataFrame, out: Path) -> list[Path]:
    """Circumplex figures for each scenario's representative seed, and S3's belief plot."""
    paths = []
    for name, scenario in PAPER_SCENARIOS.items():
        if not (traces["scenario"] == name).any():
            continue
        seed = representative_seed(verdicts, name)
        run = _run(traces, name, seed)
        paths.append(
            circumplex_figure(
                run,
                out / f"{name}_circumplex.png",
                title=f"{name} (seed {seed}): {scenario.description}",
            )
        )
        if name == "paper_s3":
            labels = search_model(scenario_world(scenario), scenario).state_labels[1]
            paths.append(
                beliefs_figure(
                    run,
                    out / f"{name}_beliefs.png",
                    object_node=scenario.object_node,
                    state_labels=labels,
                    title=f"{name} (seed {seed}): belief over the object",
                )
            )
    return paths


def provenance(seeds: int, horizon: int, driver: str) -> dict:
    """What produced the outputs: versions, resolved scenarios, seeds."""
    return {
        "package": "social-affect",
        "version": social_affect.__version__,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "numpy": np.__version__,
        "pandas": pd.__version__,
        "command": "paper",
        "seeds": list(range(seeds)),
        "seed_scheme": "SeedSequence(seed).spawn: world first, then agent_0",
        "horizon": horizon,
        "driver": driver,
        "world": {"name": "paper", "edges": [list(e) for e in PAPER_EDGES]},
        "planner": "auto: exact backward recursion where it applies, else enumeration",
        "scenarios": {n: asdict(s.with_horizon(horizon)) for n, s in PAPER_SCENARIOS.items()},
    }


def prepare_out(out: str | Path) -> Path:
    """Create the output folder (and parents) and check it is writable, before any work."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"output folder {out} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(f"cannot create output folder {out}: {error.strerror}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise ValueError(f"output folder {out} is not writable")
    return out


def reproduce(
    seeds: int = 10, horizon: int = 4, out: str | Path = DEFAULT_OUT, progress: bool | None = None
) -> dict[str, Path]:
    """Run the paper reproduction and write every output into ``out``.

    Returns
    -------
    dict
        Output name → path.
    """
    check_inputs(seeds, horizon)
    out = prepare_out(out)
    traces = run_all(seeds, horizon, progress=progress)
    verdicts = evaluate(traces)
    outputs = {
        "traces": write_traces(traces, out / "traces.parquet"),
        "provenance": write_json(provenance(seeds, horizon, "env"), out / "provenance.json"),
        "report": write_text(report_markdown(traces, verdicts, horizon), out / "report.md"),
    }
    for path in write_figures(traces, verdicts, out):
        outputs[path.stem] = path
    return outputs


def command(args) -> int:
    """``social-affect paper``: check the inputs and the folder, then reproduce."""
    from experiments import UsageError

    try:
        check_inputs(args.seeds, args.horizon)
    except ValueError as error:
        raise UsageError(str(error)) from None
    try:
        prepare_out(args.out)
    except ValueError as error:
        raise UsageError(f"--out: {error}") from None
    outputs = reproduce(seeds=args.seeds, horizon=args.horizon, out=args.out)
    print(f"wrote {len(outputs)} files to {args.out}:")
    for path in outputs.values():
        print(f"  {path}")
    print(f"see {outputs['report']} for the reproduction report")
    return 0
