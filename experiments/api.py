"""The front door for notebooks: every job of the command line as a function that returns values.

::

    import experiments.api as sa

    experiment = sa.load_experiment("empathy")              # a preset, or a TOML file path
    tom = experiment.resolve("tom", {"agents.count": 6})   # one condition, with overrides
    traces = sa.run(tom, seeds=3)                           # a DataFrame, as `run` writes it
    tables = sa.compute_metrics(traces, tom)                # every metric that applies
    figure = sa.plotting.collective_circumplex_figure(traces[traces.run_id == traces.run_id[0]])
    paper = sa.run_paper(seeds=2)                           # the paper's five scenarios
    env = sa.make_env(tom)                                  # the same world as a PettingZoo env

Why here: the front door wires experiment files, the environment and the numpy core together,
so it sits at the top of the import graph (``experiments → envs → social_affect``), where the
command line sits too. ``social_affect`` stays the core that imports neither of the others.

Nothing here draws with pyplot or picks a matplotlib backend: figures come back as
:class:`matplotlib.figure.Figure` objects (a notebook shows them; ``fig.savefig`` writes them),
and the path argument of every ``*_figure`` function is optional.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import pandas as pd
import pyarrow as pa

from envs import social_search_v0
from experiments.analyse.groups import Group
from experiments.analyse.sources import Graph
from experiments.analyse.tables import Tables, compute_tables
from experiments.experiment import (
    Experiment,
    ResolvedExperiment,
    experiment_from_dict,
    load_experiment,
    preset_names,
)
from experiments.paper.running import run_all
from experiments.simulation import SocialPolicy, run_one, run_tables
from social_affect import plotting
from social_affect.emotion import LABELS
from social_affect.metrics import METRICS, run_outcomes
from social_affect.scenarios import PAPER_SCENARIOS, SearchScenario
from social_affect.spec import AgentSpec, Prior
from social_affect.traces import table_to_frame
from social_affect.worlds import World


def resolve(
    experiment: Experiment | ResolvedExperiment | str | os.PathLike,
    conditions: Sequence[str] | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> list[ResolvedExperiment]:
    """The conditions to run: each named one (default: all) with ``overrides`` applied.

    Parameters
    ----------
    experiment : Experiment, ResolvedExperiment, preset name or TOML path
    conditions : sequence of str, optional
        Condition names, in the order to run them (default: the file's order).
    overrides : mapping, optional
        Dotted keys to values (``{"agents.count": 8, "world.radius": 2}``), applied over
        every condition, as ``run --agents`` does.
    """
    if isinstance(experiment, ResolvedExperiment):
        if conditions is not None or overrides:
            raise ValueError("a resolved condition takes no further conditions or overrides")
        return [experiment]
    if not isinstance(experiment, Experiment):
        experiment = load_experiment(experiment)
    names = experiment.condition_names if conditions is None else tuple(conditions)
    return [experiment.resolve(name, overrides) for name in names]


def _seed_list(seeds: int | Iterable[int]) -> list[int]:
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        if seeds < 1:
            raise ValueError(f"seeds must be >= 1 (a count) or a list of seeds, got {seeds}")
        return list(range(seeds))
    listed = list(seeds)
    if not listed:
        raise ValueError("seeds must name at least one seed")
    return listed


def run(
    experiment: Experiment | ResolvedExperiment | str | os.PathLike,
    seeds: int | Iterable[int] = 10,
    *,
    conditions: Sequence[str] | None = None,
    overrides: Mapping[str, Any] | None = None,
    progress: bool | None = False,
) -> pd.DataFrame:
    """Run conditions at the same seeds; the traces as one DataFrame.

    Parameters
    ----------
    experiment : Experiment, ResolvedExperiment, preset name or TOML path
    seeds : int or iterable of int
        A count (seeds 0..n-1, as ``run --seeds n``) or the seeds themselves.
    conditions, overrides
        As :func:`resolve`.
    progress : bool or None
        A tqdm bar over the runs (None: only when attached to a terminal).

    Returns
    -------
    pandas.DataFrame
        The rows ``social-affect run`` writes to ``traces.parquet``, in its order (each
        condition's seeds in turn), value for value.
    """
    resolved = resolve(experiment, conditions, overrides)
    tables = list(run_tables(resolved, _seed_list(seeds), progress=progress))
    return table_to_frame(pa.concat_tables(tables))


def compute_metrics(
    traces: pd.DataFrame, world: World | ResolvedExperiment | None = None
) -> Tables:
    """Every collective metric of :data:`social_affect.metrics.METRICS` that applies.

    Parameters
    ----------
    traces : DataFrame
        Traces of runs on one graph (from :func:`run`, :func:`run_paper` or a file).
    world : World or ResolvedExperiment, optional
        The graph the runs took place on; without it, graph metrics (assortativity) are
        listed as not applicable.

    Returns
    -------
    Tables
        ``frames`` (metric name → DataFrame, plus ``steps``, the per-step table) and
        ``not_applicable`` (metric, where, why), as ``analyse`` reports them.
    """
    if isinstance(world, ResolvedExperiment):
        world = world.graph
    graph = None if world is None else Graph(edges=world.edges, num_nodes=world.num_nodes)
    return compute_tables([Group("", "traces", None, traces, graph)])


def run_paper(seeds: int = 10, horizon: int = 4, progress: bool | None = False) -> pd.DataFrame:
    """The paper's five scenarios at seeds 0..seeds-1: the traces ``social-affect paper``
    writes (its report and figures are the command's job)."""
    return run_all(seeds=seeds, horizon=horizon, progress=progress)


def make_env(experiment: ResolvedExperiment, **options: Any) -> Any:
    """The condition's world as a ``social_search_v0`` PettingZoo parallel env.

    ``options`` are the env's own (``render_mode``, ``action_mask``, ``flat_observation``,
    ...). Reset it with a run's seed to meet the world :func:`run` would run at that seed.
    """
    return social_search_v0.parallel_env(config=experiment.env_config, **options)


__all__ = [
    "LABELS",
    "METRICS",
    "PAPER_SCENARIOS",
    "AgentSpec",
    "Experiment",
    "Prior",
    "ResolvedExperiment",
    "SearchScenario",
    "SocialPolicy",
    "Tables",
    "compute_metrics",
    "experiment_from_dict",
    "load_experiment",
    "make_env",
    "plotting",
    "preset_names",
    "resolve",
    "run",
    "run_one",
    "run_outcomes",
    "run_paper",
]
