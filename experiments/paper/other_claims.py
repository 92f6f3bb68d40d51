"""The paper's claims beyond Table 2 (Results and Discussion), each measured on the traces."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
import pandas as pd

from experiments.paper.criteria import COMPARISONS, compare
from experiments.paper.judging import NEUTRAL_RADIUS
from experiments.paper.runs import first_visible_t, per_run_values, runs_of, value_at
from experiments.paper.text import stats
from social_affect.scenarios import PAPER_SCENARIOS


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
        s: per_run_values(traces, s, lambda r: value_at(r, "valence", first_visible_t(r)))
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
        f"valence at the first sighting: S1 {stats(list(measured['paper_s1'].values()))}; "
        f"S3 {stats(list(measured['paper_s3'].values()))}; means differ by {gap:.3f} "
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
    at_find = value_at(run, "angle_deg", t_find)
    last_angry = float(before["angle_deg"].iloc[-1])
    step_before = value_at(run, "angle_deg", t_find - 1)
    return _circular_gap(last_angry, at_find), _circular_gap(step_before, at_find)


def _claim_s3_swing(traces: pd.DataFrame) -> ClaimResult:
    claim = "S3's mood swings by nearly 180° at the find"
    paper = "after anger, a nearly 180-degree mood change into a relaxed state (Results)"
    runs = runs_of(traces, "paper_s3")
    swings = {seed: s for seed, run in runs.items() if (s := _swing(run)) is not None}
    if not swings:
        return ClaimResult(
            claim, paper, "no seed of S3 found the object after an angry point", "not measurable"
        )
    from_angry = [s[0] for s in swings.values()]
    one_step = [s[1] for s in swings.values()]
    mean = float(np.mean(from_angry))
    text = (
        f"angle from the last angry point to the find: {stats(from_angry, 1)}°; over the "
        f"single step into the find (from the alert point before it): {stats(one_step, 1)}°"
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
    runs = runs_of(traces, "paper_s5")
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
        first = per_run_values(traces, comparison.first, comparison.per_run)
        second = per_run_values(traces, comparison.second, comparison.per_run)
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
            f"{comparison.measure}: {comparison.first} {stats(list(first.values()))}; "
            f"{comparison.second} {stats(list(second.values()))}; the first exceeds the "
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
        runs = runs_of(traces, name)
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
