"""Verdicts on the paper's Table 2: each run's narrative against its scenario's row.

A Table 2 row ("Calm ⇒ Angry ⇒ Relaxed ⇒ Calm") is read as stages; each run's own narrative
stages are matched to them in order (:func:`judge_run`), and a scenario's verdict is the
share of its seeds that agree (:func:`scenario_verdict`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from experiments.paper.runs import runs_of
from social_affect.emotion import LABELS
from social_affect.narrative import Stage, stages
from social_affect.scenarios import PAPER_SCENARIOS

NEUTRAL_RADIUS = 0.1
"""Points closer than this to the circumplex origin are read as neutral: their angle, and so
their label, is set by differences of a few hundredths in valence and arousal."""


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


def _match_stage(
    stage: PaperStage,
    ours: Sequence[Stage],
    labels: Sequence[str],
    radius: np.ndarray,
    start: int,
) -> tuple[int, int, tuple[str, float]] | None:
    """The span (first, last) of our stages, from ``start`` on, that a row stage matches,
    with its weakest label: the first span away from the neutral origin, else the first."""
    chosen = None
    for first, last in _candidates(stage, ours, labels, start):
        t0, t1 = ours[first].start, ours[last].stop
        weak = _weakest(stage, labels[t0:t1], radius[t0:t1])
        if chosen is None:
            chosen = (first, last, weak)
        if weak[1] >= NEUTRAL_RADIUS:
            return first, last, weak
    return chosen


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
        chosen = _match_stage(stage, ours, labels, radius, i)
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
        runs = runs_of(traces, name)
        if not runs:
            continue
        row = paper_stages(scenario.paper_narrative)
        per_seed = {seed: judge_run(row, run) for seed, run in runs.items()}
        out[name] = (scenario_verdict(list(per_seed.values())), per_seed)
    return out
