"""An emotion trajectory told in words, in the style of the paper's Table 2.

Rule: collapse consecutive equal labels into runs; a run whose arousal falls by more than
``threshold`` from its first to its last point reads "decreasingly <label>" ("calmer" for
calm); flicker — three or more consecutive short runs (at most ``flicker_max`` points each)
alternating between two labels — reads "a ⇔ b", and takes in a longer run of either label that
ends it unless that run reads "decreasingly ...".
Steps are joined with " ⇒ ".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

ARROW = " ⇒ "
ALTERNATION = " ⇔ "


@dataclass(frozen=True)
class LabelRun:
    """A maximal stretch of one label: ``start`` and ``stop`` (exclusive) time indices."""

    label: str
    start: int
    stop: int
    arousal_drop: float


def label_runs(labels: Sequence[str], arousal: Sequence[float]) -> list[LabelRun]:
    """Consecutive equal labels collapsed into :class:`LabelRun` values."""
    if len(labels) != len(arousal):
        raise ValueError(f"{len(labels)} labels but {len(arousal)} arousal values")
    runs: list[LabelRun] = []
    start = 0
    for t in range(1, len(labels) + 1):
        if t == len(labels) or labels[t] != labels[start]:
            runs.append(LabelRun(labels[start], start, t, arousal[start] - arousal[t - 1]))
            start = t
    return runs


def _describe(run: LabelRun, threshold: float) -> str:
    if run.arousal_drop > threshold:
        return "calmer" if run.label == "calm" else f"decreasingly {run.label}"
    return run.label


@dataclass(frozen=True)
class Stage:
    """One step of a narrative: a label run, or a flicker between two labels.

    Attributes
    ----------
    labels : tuple of str
        One label, or the two labels of an alternation (in the order they first appear).
    start, stop : int
        Time indices covered, ``stop`` exclusive.
    decreasing : bool
        A single-label stage whose arousal falls by more than the threshold.
    """

    labels: tuple[str, ...]
    start: int
    stop: int
    decreasing: bool = False

    @property
    def text(self) -> str:
        """The stage in words: ``"Angry"``, ``"Decreasingly alert"``, ``"Calmer"``, ``"A ⇔ B"``."""
        if len(self.labels) == 2:
            return ALTERNATION.join(label.capitalize() for label in self.labels)
        (label,) = self.labels
        if self.decreasing:
            return "Calmer" if label == "calm" else f"Decreasingly {label}"
        return label.capitalize()


def stages(
    labels: Sequence[str],
    arousal: Sequence[float],
    threshold: float = 0.1,
    flicker_max: int = 3,
) -> list[Stage]:
    """The steps of :func:`narrative`, with the time span each covers."""
    runs = label_runs(labels, arousal)
    out: list[Stage] = []
    i = 0
    while i < len(runs):
        # extend runs[i:j] while it keeps flickering between runs[i] and runs[i + 1]
        j = i
        while (
            j < len(runs)
            and runs[j].stop - runs[j].start <= flicker_max
            and (j < i + 2 or runs[j].label == runs[j - 2].label)
        ):
            j += 1
        if j - i >= 3:
            # a longer stay in one of the two labels ends the flicker; unless it says more
            # ("decreasingly ..."), it is part of it
            if (
                j < len(runs)
                and runs[j].label in (runs[i].label, runs[i + 1].label)
                and _describe(runs[j], threshold) == runs[j].label
            ):
                j += 1
            out.append(Stage((runs[i].label, runs[i + 1].label), runs[i].start, runs[j - 1].stop))
            i = j
        else:
            run = runs[i]
            decreasing = run.arousal_drop > threshold
            out.append(Stage((run.label,), run.start, run.stop, decreasing))
            i += 1
    return out


def narrative(
    labels: Sequence[str],
    arousal: Sequence[float],
    threshold: float = 0.1,
    flicker_max: int = 3,
) -> str:
    """The trajectory in words, e.g. ``"Calm ⇒ Angry ⇒ Decreasingly alert ⇒ Relaxed ⇒ Calm"``.

    Parameters
    ----------
    labels : sequence of str
        Circumplex label at each t.
    arousal : sequence of float
        Arousal at each t.
    threshold : float
        Arousal fall within one run above which the run is "decreasingly" that label.
    flicker_max : int
        Longest run (in points) that can take part in an "a ⇔ b" alternation.
    """
    return ARROW.join(stage.text for stage in stages(labels, arousal, threshold, flicker_max))
