"""The README's numbers for emotion that acts: the ``reversal`` and ``affective_crowd`` presets.

Reads the traces the ``run`` command wrote and prints, per condition, means over seeds with
95% t intervals (:func:`social_affect.metrics.episode_curves` semantics):

* ``reversal``: time to find (moves) late before the reversal (episodes 16-31), in the first
  episode after it (32), a few after (33-36) and late (48-63); gamma at the episode's end at
  the same points; and episodes after the reversal until the time to find is back within 20%
  of a level:

  - the *pre-reversal level* (the run's mean over episodes 16-31): the issue's literal
    measure; on the paper graph node 11 is 4 moves from the start and node 5 only 2, so it
    is out of reach by the graph, and the script says so when no run meets it;
  - the *shortest path* to the new node (4 moves), the optimum ratio;
  - the *learned level* (added): the run's own mean time to find over episodes 48-63, the
    level it settles at once it has learned node 11. It can always be met (some late
    episode is at or below the mean), so it measures how fast a run settles, not how well:
    read it beside the late level itself;
  - the ``fixed`` condition's late level (its mean over episodes 48-63 and seeds): one
    common level, so a condition that settles worse cannot score as fast;

  and the learning-curve figure (``--figure``);
* ``affective_crowd``: per-agent time to find and success, and the spread of gamma across
  agents (the standard deviation over agents at each t, averaged over t), per seed.

Run: ``python benchmarks/affect_results.py [--reversal outputs/reversal]
[--crowd outputs/affective_crowd] [--figure docs/images/reversal_learning_curve.png]``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from social_affect.metrics import episode_curves, episode_outcomes, recovery
from social_affect.traces import read_traces

CHANGE = 32
SHORTEST_TO_NEW = 4  # moves from node 0 to node 11 on the paper graph


def _ci(values: np.ndarray) -> str:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size < 2:
        return f"{values.mean():.2f} (n = {values.size})" if values.size else "n = 0"
    half = stats.t.ppf(0.975, values.size - 1) * values.std(ddof=1) / np.sqrt(values.size)
    return f"{values.mean():.2f} [{values.mean() - half:.2f}, {values.mean() + half:.2f}]"


LEARNED = object()  # the level of :func:`learned_recovery`
LATE = (48, 63)


def learned_recovery(outcomes, tolerance: float = 0.2):
    """:func:`social_affect.metrics.recovery` against each run's own late level: its mean
    time to find over episodes 48-63, once it has learned the new node."""
    parts = []
    for _, run in outcomes.groupby(["condition", "run_id", "agent"], sort=False):
        late = run[(run["episode"] >= LATE[0]) & (run["episode"] <= LATE[1])]
        parts.append(recovery(run, CHANGE, tolerance, 16, float(late["time_to_find"].mean())))
    return pd.concat(parts, ignore_index=True)


def reversal(folder: Path, figure: Path | None) -> None:
    traces = read_traces(folder / "traces.parquet")
    outcomes = episode_outcomes(traces)
    windows = {"16-31": (16, 31), "32": (32, 32), "33-36": (33, 36), "48-63": (48, 63)}
    print("reversal: time to find (moves) and gamma at the episode's end, mean over seeds")
    for condition, part in outcomes.groupby("condition", sort=False):
        cells = []
        for name, (lo, hi) in windows.items():
            chosen = part[(part["episode"] >= lo) & (part["episode"] <= hi)]
            per_seed = chosen.groupby("seed")[["time_to_find", "gamma_end"]].mean()
            cells.append(
                f"ep {name}: ttf {_ci(per_seed['time_to_find'])}, "
                f"gamma {_ci(per_seed['gamma_end'])}"
            )
        print(f"  {condition}: " + "; ".join(cells))
    late = outcomes[(outcomes["condition"] == "fixed") & (outcomes["episode"] >= 48)]
    levels = [("pre-reversal level", None), ("shortest path", SHORTEST_TO_NEW)]
    if len(late):
        fixed_late = float(late["time_to_find"].mean())
        levels.append((f"fixed condition's late level ({fixed_late:.2f} moves)", fixed_late))
    levels.insert(2, ("learned level (the run's own mean over episodes 48-63)", LEARNED))
    for label, level in levels:
        back = (
            learned_recovery(outcomes)
            if level is LEARNED
            else recovery(outcomes, CHANGE, 0.2, 16, level)
        )
        print(f"episodes after the reversal until within 20% of the {label}:")
        for condition, part in back.groupby("condition", sort=False):
            k = part["episodes_to_recover"].to_numpy()
            recovered = int(part["recovered"].sum())
            median = np.nanmedian(k) if recovered else float("nan")
            if not recovered:
                print(f"  {condition}: never reached (0/{len(part)} seeds)")
                continue
            print(
                f"  {condition}: recovered in {recovered}/{len(part)} seeds; median "
                f"{median:.1f}, mean of those recovered {_ci(k)}; level {_ci(part['level'])}"
            )
    if figure is not None:
        from social_affect.plotting import learning_curve_figure

        curves = episode_curves(outcomes)
        path = learning_curve_figure(curves, figure, change=CHANGE, title="reversal")
        print(f"wrote {path}")


def crowd(folder: Path) -> None:
    traces = read_traces(folder / "traces.parquet")
    print("affective_crowd: per seed, then mean over seeds [95% t interval]")
    for condition, part in traces.groupby("condition", sort=False):
        first = part[part["visible"]].groupby(["seed", "agent"])["t"].min()
        agents = part.groupby(["seed", "agent"]).size().rename("rows").to_frame()
        agents["ttf"] = first.reindex(agents.index).fillna(30.0)
        agents["found"] = first.reindex(agents.index).notna()
        per_seed = agents.groupby("seed")[["ttf", "found"]].mean()
        spread = part.groupby(["seed", "t"])["gamma"].std().groupby("seed").mean()
        level = part.groupby("seed")["gamma"].mean()
        print(
            f"  {condition}: time to find {_ci(per_seed['ttf'])}, success "
            f"{_ci(per_seed['found'])}, gamma {_ci(level)}, spread of gamma {_ci(spread)}"
        )
    actions = traces.pivot_table(
        index=["seed", "agent", "t"], columns="condition", values="action", aggfunc="first"
    )
    same = (actions.iloc[:, 0] == actions.iloc[:, 1]).mean()
    print(f"  rows with the same action in both conditions: {same:.1%}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reversal", type=Path, default=Path("outputs/reversal"))
    parser.add_argument("--crowd", type=Path, default=Path("outputs/affective_crowd"))
    parser.add_argument("--figure", type=Path, default=None)
    args = parser.parse_args()
    if (args.reversal / "traces.parquet").exists():
        reversal(args.reversal, args.figure)
    if (args.crowd / "traces.parquet").exists():
        crowd(args.crowd)


if __name__ == "__main__":
    main()
