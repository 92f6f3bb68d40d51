"""Trace tables → figures (PNG). The only matplotlib user; always the Agg backend."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from .emotion import LABEL_CENTRES_DEG
from .traces import atomic_write_bytes

if TYPE_CHECKING:  # tables arrive as pandas DataFrames; pandas itself is imported in traces
    import pandas as pd


def _save(fig: plt.Figure, path: str | os.PathLike, dpi: int) -> Path:
    path = Path(path)
    try:
        atomic_write_bytes(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))
    finally:
        plt.close(fig)
    return path


def _one_run(run: pd.DataFrame) -> pd.DataFrame:
    if run.empty:
        raise ValueError("cannot plot an empty run")
    for column, what in (("run_id", "run"), ("agent", "agent")):
        if column in run and run[column].nunique() > 1:
            raise ValueError(f"expected one {what}, got {run[column].nunique()}; select one first")
    return run.sort_values("t")


def circumplex_figure(
    run: pd.DataFrame, path: str | os.PathLike, title: str = "", dpi: int = 100
) -> Path:
    """One run's trajectory on the circumplex (paper Figs 1, 4, 5).

    Polar axes with the eight label ticks; each point is (angle, radius) at one t, numbered
    by t and joined in time order.
    """
    run = _one_run(run)
    theta = np.radians(run["angle_deg"].to_numpy())
    radius = run["radius"].to_numpy()
    fig = plt.figure(figsize=(5.2, 5.2))
    ax = fig.add_subplot(projection="polar")
    ax.plot(theta, radius, color="tab:blue", alpha=0.35, linewidth=1)
    ax.scatter(theta, radius, c=run["t"].to_numpy(), cmap="viridis", s=22, zorder=3)
    for t, th, r in zip(run["t"].to_numpy(), theta, radius, strict=True):
        ax.annotate(str(t), (th, r), fontsize=6, xytext=(3, 3), textcoords="offset points")
    ax.set_xticks(np.radians([c for _, c in LABEL_CENTRES_DEG]))
    ax.set_xticklabels([name for name, _ in LABEL_CENTRES_DEG])
    ax.set_ylim(0, max(1.0, float(radius.max()) * 1.05))
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path, dpi)


def beliefs_figure(
    run: pd.DataFrame,
    path: str | os.PathLike,
    object_node: int | None,
    state_labels: Sequence[str] | None = None,
    title: str = "",
    dpi: int = 100,
) -> Path:
    """Object belief × time in grayscale with the agent and the true object (paper Fig. 3).

    Black is belief 1, white 0. Blue dots: the agent's node at each t. Red crosses: the
    object's true node (none when absent). ``state_labels`` name the belief rows (default:
    their indices); an "absent" state is the top row.
    """
    run = _one_run(run)
    beliefs = np.stack(run["q_object"].to_numpy()).T  # (S_object, T)
    if state_labels is None:
        state_labels = [str(i) for i in range(beliefs.shape[0])]
    if len(state_labels) != beliefs.shape[0]:
        raise ValueError(f"{len(state_labels)} state labels for {beliefs.shape[0]} belief rows")
    t = run["t"].to_numpy()
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    ax.imshow(
        beliefs,
        cmap="gray_r",
        vmin=0.0,
        vmax=1.0,
        aspect="auto",
        origin="lower",
        extent=(t[0] - 0.5, t[-1] + 0.5, -0.5, beliefs.shape[0] - 0.5),
        interpolation="nearest",
    )
    ax.scatter(t, run["node"].to_numpy(), color="tab:blue", s=14, label="agent", zorder=3)
    if object_node is not None:
        ax.scatter(
            t,
            np.full(t.shape, object_node),
            marker="x",
            color="red",
            s=18,
            label="object",
            zorder=3,
        )
    ax.set_xlabel("t")
    ax.set_ylabel("object location")
    ax.set_yticks(range(beliefs.shape[0]))
    ax.set_yticklabels(list(state_labels), fontsize=7)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path, dpi)
