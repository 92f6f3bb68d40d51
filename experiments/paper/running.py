"""Running the paper's five scenarios over seeds into one trace table, within set limits."""

from __future__ import annotations

import pandas as pd
from tqdm.auto import tqdm

from experiments.runner import run_scenario
from social_affect.scenarios import PAPER_SCENARIOS
from social_affect.spec import MAX_HORIZON
from social_affect.traces import traces_frame
from social_affect.validation import require_int

MAX_SEEDS = 1000
"""Most seeds one ``paper`` run takes: 1000 seeds are 870,000 trace rows and about two minutes
at horizon 4; more is a sweep's job."""
SECONDS_PER_SEED = 0.1
SECONDS_PER_SEED_AND_HORIZON = 0.0025
"""Rough cost of one seed of all five scenarios (measured on one core, env driver), used
only to warn before a long run."""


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
