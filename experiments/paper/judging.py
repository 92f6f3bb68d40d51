"""The paper reproduction: five scenarios × seeds → traces, report and figures.

Outputs (staged beside ``out`` and swapped in together, see :mod:`experiments.outputs`):

* ``traces.parquet`` — one row per scenario × seed × t (the trace schema, docs/design.md);
* ``provenance.json`` — what produced the run: versions, git commit, command line, time,
  resolved scenarios, seeds, horizon, which ``q_object`` index is "absent";
* ``report.md`` — per scenario a verdict on the paper's Table 2 row (``agrees``,
  ``agrees in part``, ``differs``) with its evidence and seeds, the paper's other claims as
  measured, the spread over seeds and how many seeds meet each reproduction criterion;
* figures: ``paper_fig2_graph.png`` (the graph), ``paper_fig4_s1_s3.png`` and
  ``paper_fig5_s4_s5.png`` (the paper's side-by-side circumplex panels),
  ``paper_s<k>_circumplex.png`` (each scenario's representative seed, the other seeds faint
  behind) and ``paper_s3_beliefs.png`` (Fig. 3).

Every file but ``provenance.json`` is a function of (seeds, horizon), byte for byte.
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

import social_affect
from experiments.outputs import provenance_header, staged_output
from experiments.runner import run_scenario
from social_affect.emotion import LABELS
from social_affect.narrative import Stage, narrative, stages
from social_affect.scenarios import PAPER_SCENARIOS, SearchScenario, scenario_world, search_model
from social_affect.traces import traces_frame, write_json, write_text, write_traces
from social_affect.validation import require_int
from social_affect.worlds import PAPER_EDGES

DEFAULT_OUT = Path("outputs/paper")
REMEMBERED_WRONG_NODE = PAPER_SCENARIOS["paper_s3"].remembered_node

MAX_SEEDS = 1000
"""Most seeds one ``paper`` run takes: 1000 seeds are 870,000 trace rows and about two minutes
at horizon 4; more is a sweep's job."""
MAX_HORIZON = 100
"""Longest planning horizon: 100 moves look more than twice past the longest run (44 rows);
each step's planning cost grows linearly with the horizon."""
SECONDS_PER_SEED = 0.1
SECONDS_PER_SEED_AND_HORIZON = 0.0025
"""Rough cost of one seed of all five scenarios (measured on one core, env driver), used
only to warn before a long run."""

NEUTRAL_RADIUS = 0.1
"""Points closer than this to the circumplex origin are read as neutral: their angle, and so
their label, is set by differences of a few hundredths in valence and arousal."""


# --------------------------------------------------------------------------------------------
# running


def check_inputs(seeds: int, horizon: int) -> None:
    """Raise ValueError for a seed count or horizon outside 1..MAX."""
    require_int("seeds", seeds, 1, MAX_SEEDS)
    require_int("horizon", horizon, 1, MAX_HORIZON)


def estimated_seconds(seeds: int, horizon: int) -> float:
    """A rough single-core estimate of :func:`run_all`'s wall time."""
    return seeds * (SECONDS_PER_SEED + SECONDS_PER_SEED_AND_HORIZON * horizon)


def run_all(
    seeds: int = 10, horizon: int = 4, driver: str = "env", progress: bool | None = None
) -> pd.DataFrame:
    """Every paper scenario for seeds 0..seeds-1 at one horizon, as one trace table.

    ``progress=None`` shows a bar only when attached to a terminal.
    """
    check_inputs(seeds, horizon)
    scenarios = [s.with_horizon(horizon) for s in PAPER_SCENARIOS.values()]
    rows = []
    disable = None if progress is None else not progress
    bar = tqdm(total=len(scenarios) * seeds, desc="paper runs", unit="run", disable=disable)
    with bar:
        for scenario in scenarios:
            for seed in range(seeds):
                rows.extend(run_scenario(scenario, seed, driver=driver))
                bar.update()
    return traces_frame(rows)


# --------------------------------------------------------------------------------------------
# reproduction criteria (per run) and comparisons (across scenarios)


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


def _value_at(run: pd.DataFrame, column: str, t: int | None) -> float | None:
    return None if t is None else float(run.loc[run["t"] == t, column].iloc[0])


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

    Holds when ``mean(first) > mean(second)``; undefined (and not holding) when either
    scenario has no run where the measure is defined.
    """

    claim: str
    measure: str
    first: str
    second: str
    per_run: Callable[[pd.DataFrame], float | None]


def _arousal_at_find(run: pd.DataFrame) -> float | None:
    return _value_at(run, "arousal", first_visible_t(run))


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


def _runs(traces: pd.DataFrame, scenario: str) -> dict[int, pd.DataFrame]:
    mine = traces[traces["scenario"] == scenario]
    return {int(seed): run.sort_values("t") for seed, run in mine.groupby("seed")}


def _per_run(
    traces: pd.DataFrame, scenario: str, measure: Callable[[pd.DataFrame], float | None]
) -> dict[int, float]:
    values = {seed: measure(run) for seed, run in _runs(traces, scenario).items()}
    return {seed: float(v) for seed, v in values.items() if v is not None}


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
            values = list(_per_run(traces, scenario, comparison.per_run).values())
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


# --------------------------------------------------------------------------------------------
# the representative seed


def representative_seed(traces: pd.DataFrame, scenario: str) -> int:
    """The medoid of a scenario's label sequences: the seed whose labels differ, summed over
    the other seeds, at the fewest time steps (Hamming distance); ties go to the lowest seed.

    A typical run, not a lucky one: with uniform priors most seeds find the object late, and
    the medoid is one of those.
    """
    runs = _runs(traces, scenario)
    if not runs:
        raise ValueError(f"no runs of scenario {scenario!r} in the traces")
    seeds = sorted(runs)
    codes = {label: i for i, label in enumerate(LABELS)}
    length = max(len(run) for run in runs.values())
    matrix = np.full((len(seeds), length), -1)
    for row, seed in enumerate(seeds):
        labels = runs[seed]["label"].map(codes).to_numpy()
        matrix[row, : len(labels)] = labels
    distance = (matrix[:, None, :] != matrix[None, :, :]).sum(axis=(1, 2))
    return seeds[int(np.argmin(distance))]  # argmin takes the first (lowest seed) of ties


# --------------------------------------------------------------------------------------------
# verdicts on Table 2


@dataclass(frozen=True)
class PaperStage:
    """One step of a Table 2 row: a label (``decreasing`` when its arousal falls) or an
    alternation between two labels."""

    labels: tuple[str, ...]
    decreasing: bool = False

    @property
    def text(self) -> str:
        return Stage(self.labels, 0, 0, self.decreasing).text


_PAPER_WORDS = {"anger": "angry", "depression": "depressed"}


def paper_stages(row: str) -> tuple[PaperStage, ...]:
    """A Table 2 row (``"Calm ⇒ Angry ⇒ Decreasingly alert ⇒ ..."``) as stages.

    The paper's nouns read as the labels ("Anger" → angry, "Depression" → depressed);
    "Calmer" is calm with falling arousal, and consecutive steps of one label ("Calm ⇒
    Calmer") are one stage, as the trajectory's own narrative would tell it.
    """
    out: list[PaperStage] = []
    for part in row.split("⇒"):
        words = part.strip()
        if "⇔" in words:
            pair = tuple(_paper_label(w) for w in words.split("⇔"))
            out.append(PaperStage(pair))
            continue
        decreasing = words.lower().startswith("decreasingly ") or words.lower() == "calmer"
        label = "calm" if words.lower() == "calmer" else _paper_label(words.split()[-1])
        if out and out[-1].labels == (label,):
            out[-1] = PaperStage((label,), out[-1].decreasing or decreasing)
        else:
            out.append(PaperStage((label,), decreasing))
    return tuple(out)


def _paper_label(word: str) -> str:
    word = word.strip().lower()
    label = _PAPER_WORDS.get(word, word)
    if label not in LABELS:
        raise ValueError(f"{word!r} is not a circumplex label ({', '.join(LABELS)})")
    return label


@dataclass(frozen=True)
class SeedVerdict:
    """How one run's narrative compares with a Table 2 row.

    Attributes
    ----------
    verdict : str
        ``"agrees"``: every stage of the row appears in order, each with points away from
        the neutral origin, and the run has no other (non-neutral) stage; ``"agrees in
        part"``: every stage appears in order but the run has more, or a stage shows only
        near-neutral points, or only the row's first and last stages match the run's;
        ``"differs"``: otherwise.
    found : tuple of bool
        Per row stage: found in order.
    weakest : tuple of (str, float) or None
        Per row stage found: the stage's label with the smallest largest radius among the
        matched points, and that radius (None where not found).
    extra : tuple of str
        The run's non-neutral stages (as text) that no row stage accounts for.
    """

    verdict: str
    found: tuple[bool, ...]
    weakest: tuple[tuple[str, float] | None, ...]
    extra: tuple[str, ...]

    @property
    def neutral(self) -> tuple[bool, ...]:
        """Per row stage: found only as near-neutral points (radius < NEUTRAL_RADIUS)."""
        return tuple(w is not None and w[1] < NEUTRAL_RADIUS for w in self.weakest)


def _stage_matches(paper: PaperStage, ours: Stage) -> bool:
    if len(paper.labels) == 2:
        return set(paper.labels) == set(ours.labels)
    return paper.labels[0] in ours.labels and (not paper.decreasing or ours.decreasing)


def _alternates(labels: Sequence[str], pair: tuple[str, ...]) -> bool:
    kept = [label for label in labels if label in pair]
    runs = [label for i, label in enumerate(kept) if i == 0 or kept[i - 1] != label]
    return len(runs) >= 3


def _candidates(stage: PaperStage, ours: Sequence[Stage], labels: Sequence[str], start: int):
    """Spans (first, last) of our stages, from ``start`` on, that match a row stage."""
    for j in range(start, len(ours)):
        if _stage_matches(stage, ours[j]):
            yield j, j
        elif len(stage.labels) == 2 and set(ours[j].labels) & set(stage.labels):
            last = j  # consecutive stages that touch the pair, while the pair alternates
            while last + 1 < len(ours) and set(ours[last + 1].labels) & set(stage.labels):
                last += 1
                if _alternates(labels[ours[j].start : ours[last].stop], stage.labels):
                    yield j, last
                    break


def _weakest(stage: PaperStage, labels: Sequence[str], radius: np.ndarray) -> tuple[str, float]:
    largest = {
        wanted: max(
            (float(r) for lab, r in zip(labels, radius, strict=True) if lab == wanted),
            default=0.0,
        )
        for wanted in stage.labels
    }
    label = min(largest, key=largest.get)
    return label, largest[label]


def judge_run(row: Sequence[PaperStage], run: pd.DataFrame) -> SeedVerdict:
    """Compare one run with a Table 2 row (see :class:`SeedVerdict`).

    Row stages are matched in order to the run's narrative stages, each to the first
    matching stage that lies away from the neutral origin (else to the first matching one);
    an alternation "a ⇔ b" matches one stage alternating a and b, or consecutive stages that
    each show a or b and over which a and b take turns at least three times (so another label
    may sit between turns inside a flicker, as in "Sad ⇔ Angry ⇒ Depressed ⇒ Angry").
    """
    labels = run["label"].tolist()
    radius = run["radius"].to_numpy(dtype=float)
    ours = stages(labels, run["arousal"].tolist())
    used: set[int] = set()
    found: list[bool] = []
    weakest: list[tuple[str, float] | None] = []
    i = 0
    for stage in row:
        chosen = None
        for first, last in _candidates(stage, ours, labels, i):
            t0, t1 = ours[first].start, ours[last].stop
            weak = _weakest(stage, labels[t0:t1], radius[t0:t1])
            if chosen is None:
                chosen = (first, last, weak)
            if weak[1] >= NEUTRAL_RADIUS:
                chosen = (first, last, weak)
                break
        if chosen is None:
            found.append(False)
            weakest.append(None)
            continue
        first, last, weak = chosen
        found.append(True)
        weakest.append(weak)
        used.update(range(first, last + 1))
        i = last + 1
    extra = tuple(
        dict.fromkeys(
            stage.text
            for k, stage in enumerate(ours)
            if k not in used and float(radius[stage.start : stage.stop].max()) >= NEUTRAL_RADIUS
        )
    )
    ends_match = (
        bool(ours) and _stage_matches(row[0], ours[0]) and _stage_matches(row[-1], ours[-1])
    )
    neutral = any(w is not None and w[1] < NEUTRAL_RADIUS for w in weakest)
    if all(found) and not neutral and not extra:
        verdict = "agrees"
    elif all(found) or ends_match:
        verdict = "agrees in part"
    else:
        verdict = "differs"
    return SeedVerdict(verdict, tuple(found), tuple(weakest), extra)


VERDICT_SHARE = 0.8
"""A scenario ``agrees`` when at least this share of its seeds agree, and ``differs`` when
more than half of them differ; otherwise it ``agrees in part``."""


def scenario_verdict(per_seed: Sequence[SeedVerdict]) -> str:
    """The scenario's verdict from its seeds' (see :data:`VERDICT_SHARE`)."""
    if not per_seed:
        raise ValueError("a verdict needs at least one run")
    counts = Counter(v.verdict for v in per_seed)
    if counts["agrees"] >= VERDICT_SHARE * len(per_seed):
        return "agrees"
    if counts["differs"] > len(per_seed) / 2:
        return "differs"
    return "agrees in part"


def verdicts(traces: pd.DataFrame) -> dict[str, tuple[str, dict[int, SeedVerdict]]]:
    """Per paper scenario in the traces: (scenario verdict, per-seed verdicts)."""
    out = {}
    for name, scenario in PAPER_SCENARIOS.items():
        runs = _runs(traces, name)
        if not runs:
            continue
        row = paper_stages(scenario.paper_narrative)
        per_seed = {seed: judge_run(row, run) for seed, run in runs.items()}
        out[name] = (scenario_verdict(list(per_seed.values())), per_seed)
    return out


# --------------------------------------------------------------------------------------------
# the paper's other claims, measured


def _seeds_text(seeds: Sequence[int]) -> str:
    seeds = sorted(seeds)
    return "seed " + str(seeds[0]) if len(seeds) == 1 else "seeds " + ", ".join(map(str, seeds))


def _range(values: Sequence[float], digits: int = 3) -> str:
    low, high = min(values), max(values)
    return (
        f"{low:.{digits}f}"
        if round(low, digits) == round(high, digits)
        else (f"{low:.{digits}f}..{high:.{digits}f}")
    )


def _stats(values: Sequence[float], digits: int = 3) -> str:
    """``mean ± sd (min..max, n runs)``; the caller handles an empty list."""
    v = np.asarray(values, dtype=float)
    if v.size == 1:
        return f"{v[0]:.{digits}f} (1 run)"
    return (
        f"{v.mean():.{digits}f} ± {v.std(ddof=1):.{digits}f} "
        f"({v.min():.{digits}f}..{v.max():.{digits}f}, {v.size} runs)"
    )


@dataclass(frozen=True)
class ClaimResult:
    """A claim of the paper as measured here: ``measured`` says what was found in words and
    numbers; ``verdict`` is ``agrees``, ``agrees in part``, ``differs`` or ``not measurable``
    (with the reason in ``measured``)."""

    claim: str
    paper: str
    measured: str
    verdict: str


def _circular_gap(a: float, b: float) -> float:
    d = abs(a - b) % 360.0
    return min(d, 360.0 - d)


EQUAL_VALENCE = 0.1
"""Two mean valences within this of each other count as "equally positive"."""
NEARLY_180 = 30.0
"""A swing within this many degrees of 180° counts as "nearly 180°"."""
SPIKE_WINDOW = 3
"""A spike counts as at the paper's t when it falls within this many steps of it."""


def _claim_find_valence(traces: pd.DataFrame) -> ClaimResult:
    claim = "S1 and S3 are equally positive in valence at the find"
    paper = "both agents enter equivalently positively valenced states (Discussion)"
    measured = {
        s: _per_run(traces, s, lambda r: _value_at(r, "valence", first_visible_t(r)))
        for s in ("paper_s1", "paper_s3")
    }
    missing = [s for s, v in measured.items() if not v]
    if missing:
        return ClaimResult(
            claim, paper, f"no seed of {' or '.join(missing)} found the object", "not measurable"
        )
    means = {s: float(np.mean(list(v.values()))) for s, v in measured.items()}
    gap = abs(means["paper_s1"] - means["paper_s3"])
    positive = min(means.values()) > 0
    text = (
        f"valence at the first sighting: S1 {_stats(list(measured['paper_s1'].values()))}; "
        f"S3 {_stats(list(measured['paper_s3'].values()))}; means differ by {gap:.3f} "
        f"(equal: within {EQUAL_VALENCE})"
    )
    verdict = "agrees" if positive and gap <= EQUAL_VALENCE else "differs"
    return ClaimResult(claim, paper, text, verdict)


def _swing(run: pd.DataFrame) -> tuple[float, float] | None:
    """(degrees from the last angry point before the find to the find, degrees over the
    step into the find), or None without a find after an angry point."""
    t_find = first_visible_t(run)
    if t_find is None or t_find == 0:
        return None
    before = run[(run["t"] < t_find) & (run["label"] == "angry")]
    if before.empty:
        return None
    at_find = _value_at(run, "angle_deg", t_find)
    last_angry = float(before["angle_deg"].iloc[-1])
    step_before = _value_at(run, "angle_deg", t_find - 1)
    return _circular_gap(last_angry, at_find), _circular_gap(step_before, at_find)


def _claim_s3_swing(traces: pd.DataFrame) -> ClaimResult:
    claim = "S3's mood swings by nearly 180° at the find"
    paper = "after anger, a nearly 180-degree mood change into a relaxed state (Results)"
    swings = {
        seed: s for seed, run in _runs(traces, "paper_s3").items() if (s := _swing(run)) is not None
    }
    if not swings:
        return ClaimResult(
            claim, paper, "no seed of S3 found the object after an angry point", "not measurable"
        )
    from_angry = [s[0] for s in swings.values()]
    one_step = [s[1] for s in swings.values()]
    mean = float(np.mean(from_angry))
    text = (
        f"angle from the last angry point to the find: {_stats(from_angry, 1)}°; over the "
        f"single step into the find (from the alert point before it): {_stats(one_step, 1)}°"
    )
    verdict = "agrees" if abs(mean - 180.0) <= NEARLY_180 else "differs"
    return ClaimResult(claim, paper, text, verdict)


def _spike_times(run: pd.DataFrame, label: str, count: int = 2) -> list[tuple[int, float]]:
    """The ``count`` points of ``label`` with the largest radius, as (t, radius) by t."""
    points = run[run["label"] == label].nlargest(count, "radius", keep="first")
    return sorted((int(t), float(r)) for t, r in zip(points["t"], points["radius"], strict=True))


def _claim_s5_spikes(traces: pd.DataFrame) -> ClaimResult:
    claim = "S5's anger and depression spike late (t ≈ 26 and 43; t ≈ 20 and 40)"
    paper = (
        '"both anger and depression in this agent spike at later time steps (26 out of 43 and '
        '20 out of 40, respectively)", read against the figure as anger at t ≈ 26 and 43 and '
        "depression at t ≈ 20 and 40"
    )
    runs = _runs(traces, "paper_s5")
    if not runs:
        return ClaimResult(claim, paper, "no run of S5", "not measurable")
    targets = {"angry": (26, 43), "depressed": (20, 40)}
    parts, hits, strong_hits = [], 0, 0
    for label, wanted in targets.items():
        found = Counter(
            tuple((t, round(r, 3)) for t, r in _spike_times(run, label)) for run in runs.values()
        )
        if not any(found):
            parts.append(f"no {label} point in any seed")
            continue
        described = []
        for spikes, n in found.most_common():
            where = ", ".join(f"t = {t} (r = {r:.3f})" for t, r in spikes) or f"no {label} point"
            described.append(f"{where} in {n} of {len(runs)} seeds")
        parts.append(f"largest {label} points: " + "; ".join(described))
        typical = found.most_common(1)[0][0]
        for target in wanted:
            near = [(t, r) for t, r in typical if abs(t - target) <= SPIKE_WINDOW]
            hits += bool(near)
            strong_hits += any(r >= NEUTRAL_RADIUS for _, r in near)
    total = sum(len(w) for w in targets.values())
    text = "; ".join(parts) + (
        f". {hits} of the paper's {total} times have a spike within ±{SPIKE_WINDOW} steps, "
        f"{strong_hits} of them away from the neutral origin (r ≥ {NEUTRAL_RADIUS})"
    )
    if strong_hits == total:
        verdict = "agrees"
    elif hits:
        verdict = "agrees in part"
    else:
        verdict = "differs"
    return ClaimResult(claim, paper, text, verdict)


def _claim_s4_s5(traces: pd.DataFrame) -> list[ClaimResult]:
    out = []
    table = compare(traces).set_index("claim")
    paper_text = {
        "scenario 5 spends more time in negative states than scenario 4": (
            "S5 spends more time in highly negatively valenced states (Results)"
        ),
        "scenario 5 ends more aroused than scenario 4": (
            "S5 ends in a state of higher arousal upon failing to find the object (Results)"
        ),
        "at the find, scenario 1 is less relaxed (more aroused) than scenario 3": (
            "agents with uniform priors were not as relaxed when they found it (Results)"
        ),
    }
    for comparison in COMPARISONS:
        row = table.loc[comparison.claim]
        first = _per_run(traces, comparison.first, comparison.per_run)
        second = _per_run(traces, comparison.second, comparison.per_run)
        if not first or not second:
            empty = comparison.first if not first else comparison.second
            reason = f"undefined: no run of {empty} where '{comparison.measure}' exists"
            out.append(
                ClaimResult(
                    comparison.claim, paper_text[comparison.claim], reason, "not measurable"
                )
            )
            continue
        holding = sum(a > b for a in first.values() for b in second.values())
        text = (
            f"{comparison.measure}: {comparison.first} {_stats(list(first.values()))}; "
            f"{comparison.second} {_stats(list(second.values()))}; the first exceeds the "
            f"second in {holding} of {len(first) * len(second)} pairs of runs (agrees: the "
            "means and most pairs; in part: one of the two)"
        )
        pairs_hold = holding > len(first) * len(second) / 2
        verdict = {2: "agrees", 1: "agrees in part", 0: "differs"}[
            int(bool(row["holds"])) + int(pairs_hold)
        ]
        out.append(ClaimResult(comparison.claim, paper_text[comparison.claim], text, verdict))
    return out


def _claim_less_aroused_at_end(traces: pd.DataFrame) -> ClaimResult:
    claim = "every scenario ends less aroused than it began"
    paper = "agents in all scenarios finished in a low arousal ... state, relative to their initial"
    lower, total, parts = 0, 0, []
    for name in PAPER_SCENARIOS:
        runs = _runs(traces, name)
        if not runs:
            continue
        n = sum(float(r["arousal"].iloc[-1]) < float(r["arousal"].iloc[0]) for r in runs.values())
        lower += n
        total += len(runs)
        parts.append(f"{name} {n}/{len(runs)}")
    if not total:
        return ClaimResult(claim, paper, "no runs", "not measurable")
    text = "runs whose last arousal is below their first: " + ", ".join(parts)
    verdict = "agrees" if lower == total else ("differs" if lower == 0 else "agrees in part")
    return ClaimResult(claim, paper, text, verdict)


def claims(traces: pd.DataFrame) -> list[ClaimResult]:
    """The paper's claims beyond Table 2, each measured on the traces."""
    return [
        _claim_find_valence(traces),
        _claim_s3_swing(traces),
        _claim_s5_spikes(traces),
        *_claim_s4_s5(traces),
        _claim_less_aroused_at_end(traces),
    ]


# --------------------------------------------------------------------------------------------
# spread over seeds


PHASE_JUMP = 0.5
"""A scenario's mean arousal moving by more than this over its last step marks a cycle that
the run's end cuts at one phase."""


def spread_notes(traces: pd.DataFrame, name: str) -> list[str]:
    """Plain statements of how much the seeds of one scenario differ."""
    runs = _runs(traces, name)
    if not runs:
        return []
    n = len(runs)
    texts = Counter(narrative(r["label"].tolist(), r["arousal"].tolist()) for r in runs.values())
    notes = []
    if len(texts) == 1:
        notes.append(f"All {n} seeds tell the same narrative.")
    else:
        common, count = texts.most_common(1)[0]
        notes.append(
            f"{len(texts)} distinct narratives over {n} seeds; the commonest ({count} seeds): "
            f"{common}."
        )
    finds = [t for r in runs.values() if (t := first_visible_t(r)) is not None]
    if not finds:
        notes.append(f"No seed finds the object within {len(next(iter(runs.values())))} steps.")
    else:
        notes.append(
            f"Found in {len(finds)} of {n} seeds, at t = {int(np.median(finds))} (median; "
            f"{min(finds)}..{max(finds)})."
        )
    finals = np.array([float(r["arousal"].iloc[-1]) for r in runs.values()])
    spread = "" if n == 1 else f", sd {finals.std(ddof=1):.3f} over seeds"
    notes.append(f"Final arousal {finals.mean():.3f}{spread}.")
    length = min(len(r) for r in runs.values())
    same_phase = n > 1 and finals.std() < 1e-9
    if length >= 2:
        last = np.array([float(r["arousal"].iloc[length - 1]) for r in runs.values()])
        before = np.array([float(r["arousal"].iloc[length - 2]) for r in runs.values()])
        if abs(last.mean() - before.mean()) > PHASE_JUMP:
            notes.append(
                f"Phase artefact: the mean arousal is {before.mean():.3f} at t = {length - 2} "
                f"and {last.mean():.3f} at t = {length - 1}. The belief cycles (once every node "
                "has been searched and missed, it flattens out again), so the final value "
                "depends on where the run "
                f"stops{' — and every seed stops at the same phase' if same_phase else ''}."
            )
    return notes


# --------------------------------------------------------------------------------------------
# the report


def _criteria_table(verdicts_table: pd.DataFrame, name: str, num_seeds: int) -> list[str]:
    lines = [f"| criterion | seeds meeting it (of {num_seeds}) | seeds failing |", "|---|---:|---|"]
    mine = verdicts_table[verdicts_table["scenario"] == name]
    for criterion, group in mine.groupby("criterion", sort=False):
        failing = group.loc[~group["passed"], "seed"].tolist()
        lines.append(
            f"| {criterion} | {int(group['passed'].sum())} | "
            f"{_seeds_text(failing) if failing else 'none'} |"
        )
    return lines


def _row_evidence(
    row: Sequence[PaperStage], per_seed: dict[int, SeedVerdict], runs: dict[int, pd.DataFrame]
) -> list[str]:
    n = len(per_seed)
    lines = []
    for k, stage in enumerate(row):
        found = [s for s, v in per_seed.items() if v.found[k]]
        weak = [s for s, v in per_seed.items() if v.found[k] and v.neutral[k]]
        where = "first " if k == 0 else ("last " if k == len(row) - 1 else "")
        text = f"- Paper's {where}stage *{stage.text}*: found in order in {len(found)} of {n} seeds"
        missing = sorted(set(per_seed) - set(found))
        if missing:
            text += f" (not in {_seeds_text(missing)})"
        if weak:
            names = sorted({per_seed[s].weakest[k][0] for s in weak})
            radii = [per_seed[s].weakest[k][1] for s in weak]
            text += (
                f"; in {len(weak)} of them its {' and '.join(names)} points are only "
                f"near-neutral (largest radius {_range(radii)} < {NEUTRAL_RADIUS})"
            )
        lines.append(text + ".")
    extras = Counter(text for v in per_seed.values() for text in v.extra)
    for text, count in sorted(extras.items(), key=lambda kv: (-kv[1], kv[0])):
        seeds = [s for s, v in per_seed.items() if text in v.extra]
        lines.append(
            f"- Not in the paper's row: *{text}* in {count} of {n} seeds ({_seeds_text(seeds)})."
        )
    row_labels = {label for stage in row for label in stage.labels}
    visited = {
        seed: {
            str(label)
            for label, r in zip(run["label"], run["radius"], strict=True)
            if r >= NEUTRAL_RADIUS
        }
        for seed, run in runs.items()
    }
    others = sorted(
        {lab for labs in visited.values() for lab in labs} - row_labels, key=LABELS.index
    )
    if others:
        described = []
        for label in others:
            seeds = [s for s, labs in visited.items() if label in labs]
            described.append(f"{label} in {len(seeds)} of {n} ({_seeds_text(seeds)})")
        lines.append(
            "- Labels visited (at radius ≥ "
            f"{NEUTRAL_RADIUS}) that the row does not name: " + "; ".join(described) + "."
        )
    counts = Counter(v.verdict for v in per_seed.values())
    lines.append(
        "- Seeds: "
        + ", ".join(
            f"{counts[v]} {v}" for v in ("agrees", "agrees in part", "differs") if counts[v]
        )
        + "."
    )
    return lines


def _evidence_summary(per_seed: dict[int, SeedVerdict]) -> str:
    """One cell: in how many seeds the row's stages appear in order, and what else shows."""
    n = len(per_seed)
    in_order = sum(all(v.found) for v in per_seed.values())
    parts = [f"row's stages in order in {in_order}/{n} seeds"]
    weak = sum(any(v.neutral) for v in per_seed.values())
    if weak:
        parts.append(f"a stage only near-neutral in {weak}/{n}")
    extras = Counter(text for v in per_seed.values() for text in v.extra)
    if extras:
        shown = sorted(extras.items(), key=lambda kv: (-kv[1], kv[0]))
        parts.append("also " + ", ".join(f"{text} ({count}/{n})" for text, count in shown))
    return "; ".join(parts)


def report_markdown(traces: pd.DataFrame, verdicts_table: pd.DataFrame, horizon: int) -> str:
    """The reproduction report (see the module docstring)."""
    seeds = sorted(traces["seed"].unique().tolist())
    judged = verdicts(traces)
    lines = [
        "# Reproduction of Pattisapu et al. (2024), *Free Energy in a Circumplex Model of Emotion*",
        "",
        f"Seeds {seeds[0]}..{seeds[-1]} ({len(seeds)} seed{'s' if len(seeds) != 1 else ''}), "
        f"planning horizon {horizon}, "
        f"social-affect {social_affect.__version__}.",
        "",
        "How to read this report. Labels are the eight sectors [c − 22.5°, c + 22.5°) around "
        "happy 0°, excited 45°, alert 90°, angry 135°, sad 180°, depressed 225°, calm 270° and "
        "relaxed 315°. A narrative collapses equal consecutive labels; *decreasingly x* marks "
        "a stay whose arousal falls by more than 0.1, *a ⇔ b* a flicker between two labels. "
        f"Points within {NEUTRAL_RADIUS} of the origin are near-neutral and do not count as "
        "the emotion their sector names. A run *agrees* with its Table 2 row when the row's "
        "stages appear in order, each away from the origin, and nothing else does; it "
        "*agrees in part* when they appear in order among other stages (or only near the "
        "origin), or when at least the first and last stages match; otherwise it *differs*. "
        f"A scenario agrees when {VERDICT_SHARE:.0%} of its seeds agree and differs when "
        "more than half differ. The representative seed is the medoid of the label "
        "sequences (fewest differing steps summed over the other seeds).",
        "",
        "## Table 2, row by row",
        "",
        "| scenario | paper (Table 2) | representative seed: narrative | verdict | evidence |",
        "|---|---|---|---|---|",
    ]
    for name, (verdict, per_seed) in judged.items():
        rep = representative_seed(traces, name)
        run = _runs(traces, name)[rep]
        lines.append(
            f"| {name} | {PAPER_SCENARIOS[name].paper_narrative} | {rep}: "
            f"{narrative(run['label'].tolist(), run['arousal'].tolist())} | **{verdict}** | "
            f"{_evidence_summary(per_seed)} |"
        )
    lines += ["", "## The paper's other claims, measured", ""]
    lines += ["| claim | paper | measured | verdict |", "|---|---|---|---|"]
    for result in claims(traces):
        lines.append(
            f"| {result.claim} | {result.paper} | {result.measured} | **{result.verdict}** |"
        )
    lines.append("")
    for name, scenario in PAPER_SCENARIOS.items():
        if name in judged:
            lines += _scenario_section(traces, verdicts_table, judged[name], name, scenario)
    return "\n".join(lines) + "\n"


def _scenario_section(
    traces: pd.DataFrame,
    verdicts_table: pd.DataFrame,
    judged: tuple[str, dict[int, SeedVerdict]],
    name: str,
    scenario: SearchScenario,
) -> list[str]:
    verdict, per_seed = judged
    runs = _runs(traces, name)
    rep = representative_seed(traces, name)
    row = paper_stages(scenario.paper_narrative)
    lines = [
        f"## {name}: {scenario.description}",
        "",
        f"- Paper (Table 2): {scenario.paper_narrative}",
        f"- Verdict: **{verdict}**.",
        *_row_evidence(row, per_seed, runs),
        *(f"- {note}" for note in spread_notes(traces, name)),
        f"- Representative seed: {rep} (medoid of the label sequences).",
        "",
        "| seed | found at t | narrative | verdict |",
        "|---:|---:|---|---|",
    ]
    for seed, run in runs.items():
        found = first_visible_t(run)
        lines.append(
            f"| {seed} | {'never' if found is None else found} | "
            f"{narrative(run['label'].tolist(), run['arousal'].tolist())} | "
            f"{per_seed[seed].verdict} |"
        )
    lines += ["", *_criteria_table(verdicts_table, name, len(runs)), ""]
    return lines


# --------------------------------------------------------------------------------------------
# figures


def _others(traces: pd.DataFrame, name: str, seed: int) -> pd.DataFrame:
    mine = traces[(traces["scenario"] == name) & (traces["seed"] != seed)]
    return mine.sort_values(["seed", "t"])


def write_figures(traces: pd.DataFrame, out: Path) -> list[Path]:
    """The paper's figures: the graph, each scenario's representative seed on the circumplex
    (other seeds faint behind), the S1 | S3 and S4 | S5 panels, and S3's belief plot."""
    from social_affect import plotting

    paths = [_graph_figure(plotting, out)]
    chosen = {}
    for name, scenario in PAPER_SCENARIOS.items():
        if not (traces["scenario"] == name).any():
            continue
        seed = representative_seed(traces, name)
        chosen[name] = seed
        run = _runs(traces, name)[seed]
        paths.append(
            plotting.circumplex_figure(
                run,
                out / f"{name}_circumplex.png",
                title=f"{name} (seed {seed}): {scenario.description}",
                others=_others(traces, name, seed),
            )
        )
        if name == "paper_s3":
            labels = search_model(scenario_world(scenario), scenario).state_labels[1]
            paths.append(
                plotting.beliefs_figure(
                    run,
                    out / f"{name}_beliefs.png",
                    object_node=scenario.object_node,
                    state_labels=labels,
                    title=f"{name} (seed {seed}): belief over the object",
                )
            )
    for figure, pair, title in (
        ("paper_fig4_s1_s3.png", ("paper_s1", "paper_s3"), "Impact of priors (Fig. 4)"),
        ("paper_fig5_s4_s5.png", ("paper_s4", "paper_s5"), "Object presence (Fig. 5)"),
    ):
        if not all(name in chosen for name in pair):
            continue
        panels = [
            (
                _runs(traces, name)[chosen[name]],
                _others(traces, name, chosen[name]),
                f"Scenario {name[-1]} (seed {chosen[name]}): {PAPER_SCENARIOS[name].description}",
            )
            for name in pair
        ]
        paths.append(plotting.circumplex_panels_figure(panels, out / figure, title=title))
    return paths


def _graph_figure(plotting, out: Path) -> Path:
    s1 = PAPER_SCENARIOS["paper_s1"]
    return plotting.graph_figure(
        PAPER_EDGES,
        scenario_world(s1).num_nodes,
        out / "paper_fig2_graph.png",
        start_node=s1.start_node,
        object_node=s1.object_node,
        title="The search graph (Fig. 2a): the agent starts at 0; the object is at 5 in S1–S3",
    )


# --------------------------------------------------------------------------------------------
# provenance and the command


def provenance(seeds: int, horizon: int, driver: str, argv: Sequence[str] | None = None) -> dict:
    """What produced the outputs: the shared header, then the run's own settings."""
    scenarios = {}
    for name, scenario in PAPER_SCENARIOS.items():
        resolved = scenario.with_horizon(horizon)
        states = search_model(scenario_world(resolved), resolved).state_labels[1]
        scenarios[name] = {
            **asdict(resolved),
            "q_object_states": list(states),
            "q_object_absent_index": states.index("absent") if "absent" in states else None,
        }
    return {
        **provenance_header("paper", argv),
        "seeds": list(range(seeds)),
        "seed_scheme": "SeedSequence(seed).spawn: world first, then agent_0",
        "horizon": horizon,
        "driver": driver,
        "world": {"name": "paper", "edges": [list(e) for e in PAPER_EDGES]},
        "planner": "auto: exact backward recursion where it applies, else enumeration",
        "q_object": (
            "posterior over the object factor: one entry per node 0..N-1, then 'absent' "
            "when the scenario's model has that state (q_object_absent_index)"
        ),
        "scenarios": scenarios,
    }


def reproduce(
    seeds: int = 10,
    horizon: int = 4,
    out: str | Path = DEFAULT_OUT,
    progress: bool | None = None,
    force: bool = False,
    argv: Sequence[str] | None = None,
) -> dict[str, Path]:
    """Run the paper reproduction and write every output into ``out``.

    The folder is checked before any run, the outputs are staged beside it and swapped in
    together (:func:`experiments.outputs.staged_output`).

    Returns
    -------
    dict
        Output name → final path.
    """
    check_inputs(seeds, horizon)
    with staged_output(out, force=force, command="paper") as stage:
        traces = run_all(seeds, horizon, progress=progress)
        table = evaluate(traces)
        written = [
            write_traces(traces, stage / "traces.parquet"),
            write_text(report_markdown(traces, table, horizon), stage / "report.md"),
            *write_figures(traces, stage),
            write_json(provenance(seeds, horizon, "env", argv), stage / "provenance.json"),
        ]
    final = Path(out)
    return {path.stem: final / path.name for path in written}


def command(args) -> int:
    """``social-affect paper``: check the inputs and the folder, then reproduce."""
    from experiments import UsageError

    try:
        check_inputs(args.seeds, args.horizon)
    except ValueError as error:
        raise UsageError(str(error)) from None
    estimate = estimated_seconds(args.seeds, args.horizon)
    if estimate > 30:
        print(
            f"{len(PAPER_SCENARIOS) * args.seeds} runs at horizon {args.horizon}: expect about "
            f"{math.ceil(estimate / 60)} min",
            file=sys.stderr,
        )
    started = time.perf_counter()
    outputs = reproduce(
        seeds=args.seeds, horizon=args.horizon, out=args.out, force=getattr(args, "force", False)
    )
    print(f"wrote {len(outputs)} files to {args.out} in {time.perf_counter() - started:.1f} s:")
    for path in outputs.values():
        print(f"  {path}")
    print(f"see {outputs['report']} for the reproduction report")
    return 0
