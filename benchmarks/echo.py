"""The echo preset over seeds: how confident of a false answer each kind of reader grows.

For each condition of ``echo`` (no_tom, like_me, tracked) at the same seeds, through
:func:`experiments.api.run`: at each t, the wrong answer's mass of an agent is
``max_{y != truth} q_t(y)`` (its confidence in a false answer; the truth is the object's
node, or the absent state with ``--absent``), averaged over the agents of a run; printed is
its mean over runs with a 95% t interval at a few times and at its peak, its mean over t,
and the share of agents that found the object. The figure plots the same means with their
bands over t.

Run: ``python benchmarks/echo.py [--seeds 20] [--absent] [--figure outputs/echo.png]``
(the README's figure: ``python benchmarks/echo.py --seeds 20 --figure docs/echo.png``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

import experiments.api as sa
from social_affect.metrics import t_half_width

TIMES = (0, 5, 10, 15, 20, 29)
COLOURS = {"no_tom": "0.5", "like_me": "tab:red", "tracked": "tab:blue"}


def wrong_mass(traces: pd.DataFrame, truth: int) -> pd.DataFrame:
    """Per run and t, the agents' mean ``max_{y != truth} q_t(y)``; columns run_id, t, wrong."""
    q = np.stack(traces["q_object"].to_numpy())
    others = np.delete(q, truth, axis=1)
    frame = traces[["run_id", "t"]].assign(wrong=others.max(axis=1))
    return frame.groupby(["run_id", "t"], as_index=False)["wrong"].mean()


def mean_and_half_width(per_run: pd.DataFrame) -> pd.DataFrame:
    """Over runs, at each t: mean and 95% t half-width of ``wrong``."""
    grouped = per_run.groupby("t")["wrong"]
    half = t_half_width(grouped.std(ddof=1), grouped.size())
    return pd.DataFrame({"mean": grouped.mean(), "half": half})


def measure(seeds: int, absent: bool) -> tuple[dict[str, pd.DataFrame], dict[str, float], int]:
    """Each condition's wrong-answer curve, share of agents that found, and the truth's index."""
    overrides = {"world.object": "absent"} if absent else None
    experiment = sa.load_experiment("echo")
    curves, found = {}, {}
    truth = -1
    for condition in experiment.condition_names:
        resolved = experiment.resolve(condition, overrides)
        traces = sa.run(resolved, seeds=seeds)
        size = len(traces["q_object"].iloc[0])
        truth = size - 1 if absent else int(resolved.env_config.object_nodes)
        curves[condition] = mean_and_half_width(wrong_mass(traces, truth))
        found[condition] = float(traces.groupby(["run_id", "agent"])["found"].max().mean())
    return curves, found, truth


def figure(curves: dict[str, pd.DataFrame], title: str) -> Figure:
    """Mean wrong-answer mass over t, one line and 95% band per condition."""
    fig = Figure(figsize=(5.0, 3.2), dpi=110)
    ax = fig.add_subplot()
    for condition, curve in curves.items():
        t = curve.index.to_numpy()
        colour = COLOURS.get(condition, None)
        ax.plot(t, curve["mean"], color=colour, label=condition)
        low, high = curve["mean"] - curve["half"], curve["mean"] + curve["half"]
        ax.fill_between(t, low, high, color=colour, alpha=0.2, linewidth=0)
    ax.set_xlabel("t")
    ax.set_ylabel("max q of a wrong answer")
    ax.set_ylim(0.0, 1.0)
    ax.set_title(title, fontsize=9)
    ax.legend(frameon=False, fontsize=8)
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=20, help="seeds 0..n-1 (>= 2)")
    parser.add_argument("--absent", action="store_true", help='world.object = "absent"')
    parser.add_argument("--figure", type=Path, default=Path("outputs/echo.png"))
    args = parser.parse_args(argv)
    if args.seeds < 2:
        parser.error(f"--seeds must be >= 2 (an interval needs two runs), got {args.seeds}")
    curves, found, truth = measure(args.seeds, args.absent)
    where = "object absent" if args.absent else f"object at node {truth}"
    print(f"echo, {where}, {args.seeds} seeds: mean max q of a wrong answer ± 95% half-width")
    for condition, curve in curves.items():
        cells = ", ".join(
            f"t={t} {curve.loc[t, 'mean']:.3f}±{curve.loc[t, 'half']:.3f}"
            for t in TIMES
            if t in curve.index
        )
        peak = int(curve["mean"].idxmax())
        print(
            f"  {condition:>8}: {cells}; peak {curve.loc[peak, 'mean']:.3f}"
            f"±{curve.loc[peak, 'half']:.3f} at t={peak}; mean over t {curve['mean'].mean():.3f}; "
            f"agents found {found[condition]:.1%}"
        )
    args.figure.parent.mkdir(parents=True, exist_ok=True)
    title = f"echo ({where}), {args.seeds} seeds, mean and 95% band"
    figure(curves, title).savefig(args.figure)
    print(f"figure: {args.figure}")


if __name__ == "__main__":
    main()
