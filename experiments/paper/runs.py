"""Single runs read back out of a paper trace table: per seed, per time step, the typical one."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from social_affect.emotion import LABELS


def first_visible_t(run: pd.DataFrame) -> int | None:
    """First t at which the object was seen, or None."""
    seen = run.loc[run["visible"], "t"]
    return int(seen.iloc[0]) if len(seen) else None


def label_at(run: pd.DataFrame, t: int | None) -> str | None:
    """The run's label at step ``t`` (None for ``t`` None)."""
    return None if t is None else str(run.loc[run["t"] == t, "label"].iloc[0])


def value_at(run: pd.DataFrame, column: str, t: int | None) -> float | None:
    """The run's ``column`` at step ``t`` (None for ``t`` None)."""
    return None if t is None else float(run.loc[run["t"] == t, column].iloc[0])


def runs_of(traces: pd.DataFrame, scenario: str) -> dict[int, pd.DataFrame]:
    """A scenario's runs: seed → its rows in time order (empty when the traces have none)."""
    mine = traces[traces["scenario"] == scenario]
    return {int(seed): run.sort_values("t") for seed, run in mine.groupby("seed")}


def per_run_values(
    traces: pd.DataFrame, scenario: str, measure: Callable[[pd.DataFrame], float | None]
) -> dict[int, float]:
    """Seed → ``measure(run)`` over a scenario's runs, leaving out runs where it is None."""
    values = {seed: measure(run) for seed, run in runs_of(traces, scenario).items()}
    return {seed: float(v) for seed, v in values.items() if v is not None}


def representative_seed(traces: pd.DataFrame, scenario: str) -> int:
    """The medoid of a scenario's label sequences: the seed whose labels differ, summed over
    the other seeds, at the fewest time steps (Hamming distance); ties go to the lowest seed.

    A typical run, not a lucky one: with uniform priors most seeds find the object late, and
    the medoid is one of those.
    """
    runs = runs_of(traces, scenario)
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
