"""The paper's reproduction criteria, judged per run, and its comparisons across scenarios.

A criterion is one checkable fact of a scenario's Table 2 row or text ("first label alert",
"never found"); a comparison is a claim about two scenarios' means over seeds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from experiments.paper.runs import first_visible_t, label_at, per_run_values, value_at
from social_affect.scenarios import PAPER_SCENARIOS

REMEMBERED_WRONG_NODE = PAPER_SCENARIOS["paper_s3"].agent.prior.remembered
"""Where S3's prior wrongly puts the object: its first miss there is the angry moment."""


@dataclass(frozen=True)
class Context:
    """Cross-scenario facts some criteria compare against."""

    mean_final_arousal_s4: float


Criterion = Callable[[pd.DataFrame, Context], bool]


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
            label_at(r, _first_miss_at(r, REMEMBERED_WRONG_NODE)) == "angry"
        ),
        "relaxed or happy at the find": lambda r, c: (
            label_at(r, first_visible_t(r)) in ("relaxed", "happy")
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

    Holds when ``mean(first) > mean(second)``; undefined (and not holding) when either
    scenario has no run where the measure is defined.
    """

    claim: str
    measure: str
    first: str
    second: str
    per_run: Callable[[pd.DataFrame], float | None]


def _arousal_at_find(run: pd.DataFrame) -> float | None:
    return value_at(run, "arousal", first_visible_t(run))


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

    Runs where the measure is undefined (e.g. no find) are left out of the mean; ``n_first``
    and ``n_second`` count the runs that remain. A mean over no runs is NaN and the claim
    then does not hold.
    """
    records = []
    for comparison in COMPARISONS:
        record = {
            "claim": comparison.claim,
            "measure": comparison.measure,
            "first": comparison.first,
            "second": comparison.second,
        }
        for key, scenario in (("first", comparison.first), ("second", comparison.second)):
            values = list(per_run_values(traces, scenario, comparison.per_run).values())
            record[f"{key}_mean"] = float(np.mean(values)) if values else float("nan")
            record[f"n_{key}"] = len(values)
        record["holds"] = bool(record["first_mean"] > record["second_mean"])  # NaN: False
        records.append(record)
    return pd.DataFrame.from_records(records)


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
