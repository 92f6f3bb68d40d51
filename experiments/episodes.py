"""Runs of several episodes: the world restarts, the agents keep what they learned.

A run with ``world.episodes = E > 1`` is E episodes of ``world.steps`` rows each, one after
the other, under one seed. Each episode restarts the world (every agent back at its start
node, the object where ``world.object_schedule`` puts it that episode) and each agent's
belief (from its prior D of that episode). Two things carry from one episode to the next, per
agent:

* the Dirichlet counts over the object states (:mod:`social_affect.learning`), one ``(g, S)``
  array per group of the population, updated for all agents at once by
  :func:`social_affect.population.learning.update_population_counts`: at an episode's end
  they take the final posterior over the object (the ``q_object`` of the agent's last row of
  the episode) at the episode's learning rate, and the next episode's D is their mean; with
  ``learning_rate = 0`` D never changes;
* the precision belief beta (:mod:`social_affect.precision`), as ``1 / gamma`` of the agent's
  last row, so confidence built or lost in one episode starts the next. (With
  ``terminate_on_find`` an agent that has found the object is still stepped on its last
  observation until the episode ends; its rows, and so its carried state, stop at the find.)

Seeds. Episode e's action draws are rows ``e T .. (e + 1) T - 1`` of the agent's stream
(``agent_rng(seed, i).random(size=E T)``), so episode 0 of a run is the one-episode run of the
same seed, draw for draw. The world's stream of episode 0 is ``world_rng(seed)``, that of
episode e > 0 the child ``SeedSequence(seed, spawn_key=(0, e))`` (it places a ``"random"``
object or start anew each episode).

Traces: one table, episodes in order, ``t`` restarting at 0, the ``episode`` column saying
which; ``run_id`` is the run's.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from envs.social_search import NUM_LABELS
from experiments.experiment import ResolvedExperiment
from social_affect.population import Beliefs, Population, build_population, initial_beliefs
from social_affect.population.learning import (
    Counts,
    agent_row,
    counts_priors,
    initial_counts,
    update_population_counts,
)
from social_affect.seeding import WORLD_STREAM, agent_uniforms, display_rng, world_rng
from social_affect.spec import AgentSpec, Prior


@dataclass(frozen=True)
class EpisodeStart:
    """What episode ``index`` of a run starts from.

    Attributes
    ----------
    index : int
        e, 0-based.
    count : int
        E, the run's number of episodes (the agents' draw blocks are E T long).
    specs : tuple of AgentSpec
        Every agent's settings this episode (its prior is the learned D).
    beta : np.ndarray, shape (b,), optional
        Every agent's beta at the start (None: ``1 / gamma``).
    """

    index: int
    count: int
    specs: tuple[AgentSpec, ...]
    beta: np.ndarray | None = None


def episode_beliefs(
    population: Population, episode: EpisodeStart | None, indices: np.ndarray
) -> Beliefs:
    """The population's first beliefs, with the episode's starting beta where it has one
    (agents ``indices`` of the run, in population order)."""
    beliefs = initial_beliefs(population)
    if episode is None or episode.beta is None:
        return beliefs
    beta = np.asarray(episode.beta, dtype=float)[indices]
    groups = tuple(beta[group.agents] for group in population.groups)
    return dataclasses.replace(beliefs, beta=groups)


def episode_streams(
    seed: int, indices: np.ndarray, steps: int, episode: int, random_display: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Each agent's action draws and random display labels for one episode's T steps.

    Rows ``e T .. (e + 1) T - 1`` of ``agent_rng(seed, i).random(size=(e + 1) T)`` and of
    ``display_rng(seed, i).integers(K, size=(e + 1) T)`` (labels only where
    ``random_display``, else 0), so episode 0 is the one-episode run's streams exactly.

    Returns
    -------
    draws, labels : np.ndarray, shape (b, T)
    """
    first, size = episode * steps, (episode + 1) * steps
    draws = np.ascontiguousarray(agent_uniforms(seed, indices, size)[:, first:])
    labels = np.zeros((indices.size, steps), dtype=np.int64)
    for r, i in enumerate(indices.tolist()):  # a loop at set-up only
        if random_display[r]:
            labels[r] = display_rng(seed, i).integers(NUM_LABELS, size=size)[first:]
    return draws, labels


def episode_world_rng(seed: int, episode: int) -> np.random.Generator:
    """The world's stream of one episode: ``world_rng(seed)`` for episode 0."""
    if episode == 0:
        return world_rng(seed)
    sequence = np.random.SeedSequence(int(seed), spawn_key=(WORLD_STREAM, int(episode)))
    return np.random.Generator(np.random.PCG64(sequence))


def episode_experiment(experiment: ResolvedExperiment, episode: int) -> ResolvedExperiment:
    """The experiment with the object where the schedule puts it in ``episode``."""
    world = experiment.world
    if not world.object_schedule:
        return experiment
    return dataclasses.replace(
        experiment, world=dataclasses.replace(world, object=world.episode_object(episode))
    )


def learned_specs(specs: tuple[AgentSpec, ...], pop: Population, counts: Counts) -> tuple:
    """Each agent's settings with its prior set to its counts' mean (unchanged if it never
    learns, so an agent with ``learning_rate = 0`` keeps its file's prior exactly).

    ``pop`` is the run's population (its groups lay out ``counts``)."""
    priors = counts_priors(counts)
    return tuple(
        spec
        if spec.learning_rate == 0.0
        else dataclasses.replace(
            spec, prior=Prior.given(agent_row(pop, priors, i), spec.prior.absent_state)
        )
        for i, spec in enumerate(specs)
    )


def _end_of_episode(table: pa.Table, pop: Population, counts: Counts) -> tuple[Counts, np.ndarray]:
    """The counts after the episode (:func:`~social_affect.population.learning
    .update_population_counts`, from each agent's last row's ``q_object`` and its summed
    valence) and each agent's next beta (``1 / gamma`` of its last row)."""
    names = np.asarray(table.column("agent").to_pylist(), dtype=object)
    lookup = {f"agent_{i}": i for i in range(pop.num_agents)}
    agent = np.array([lookup[name] for name in names], dtype=np.int64)
    # rows are in (agent, t) order: an agent's last row is the one before the next agent's
    last = np.flatnonzero(np.append(agent[1:] != agent[:-1], True))
    if not np.array_equal(agent[last], np.arange(pop.num_agents)):
        raise ValueError("an episode's trace must hold every agent's rows, in agent order")
    # each agent's own rows summed by numpy's (pairwise) sum, as the per-agent reference does
    rows = np.split(table.column("valence").to_numpy(), last[:-1] + 1)
    valence = np.array([part.sum() for part in rows])
    q_object = table.column("q_object").take(pa.array(last)).to_pylist()
    q_final = tuple(
        np.array([q_object[i] for i in group.agents.tolist()], dtype=float) for group in pop.groups
    )
    beta = 1.0 / table.column("gamma").to_numpy()[last]
    return update_population_counts(pop, counts, q_final, valence), beta


def run_episodes_table(
    experiment: ResolvedExperiment, seed: int, driver: str = "engine"
) -> pa.Table:
    """Every episode of one (condition, seed) run, through the env's engine, as one table."""
    from experiments.simulation import SocialPolicy, drive_engine

    if driver != "engine":
        raise ValueError(
            f"driver {driver!r} runs one episode; world.episodes = "
            f"{experiment.world.episodes} runs on the engine driver"
        )

    specs = experiment.agent_specs
    pop = build_population(experiment.graph, specs)  # lays out the counts, by group
    counts = initial_counts(pop)  # a_0 = D
    count = experiment.world.episodes
    beta = None
    tables = []
    for e in range(count):
        start = EpisodeStart(e, count, learned_specs(specs, pop, counts) if e else specs, beta)
        policy = SocialPolicy(episode_experiment(experiment, e), seed, episode=start)
        drive_engine(policy, episode_world_rng(seed, e))
        table = policy.trace_table()
        tables.append(table)
        counts, beta = _end_of_episode(table, pop, counts)
    return pa.concat_tables(tables)


def learning_curve_jobs(traces, prefix: str = "") -> list[tuple]:
    """The ``analyse`` report's learning-curve figure of multi-episode traces, if any.

    Returns ``[(file, title, caption, draw)]`` (``draw(path)`` writes the PNG), or nothing
    for traces of one episode.
    """
    if "episode" not in traces.columns or not (traces["episode"] > 0).any():
        return []
    from social_affect import plotting
    from social_affect.metrics import episode_curves, episode_outcomes

    curves = episode_curves(episode_outcomes(traces))
    return [
        (
            f"{prefix}learning_curve.png",
            "Learning curves over episodes",
            "Per condition, the mean over runs of each episode's time to find (moves until "
            "the first sighting, censored at the episode's rows) and of the precision γ at "
            "the episode's end, with 95 % t bands over runs.",
            lambda path, c=curves: plotting.learning_curve_figure(c, path),
        )
    ]


EPISODE_SEED_FACTOR = 100_000
"""With ``as_seeds``, episode e of seed s is read as seed ``s * EPISODE_SEED_FACTOR + e``."""


def episodes_as_runs(traces, as_seeds: bool = False):
    """Multi-episode traces with each episode as its own run: ``run_id`` gains ``-ep<e>``.

    The per-run metrics (:func:`social_affect.metrics.run_outcomes` and the rest) key rows by
    (run, agent, t); t restarts in each episode, so they read one episode at a time this way.
    With ``as_seeds`` each (seed, episode) also gets its own seed number, for the comparisons
    that pair conditions by seed (the ``analyse`` report): pairs are then (seed, episode)
    and its intervals treat episodes as independent, which learning across them makes them
    not; the episode-level statistics are :func:`social_affect.metrics.episode_outcomes` and
    the learning curves. Traces of one episode (or without the column) are returned as they
    are.
    """
    if "episode" not in traces.columns or not (traces["episode"] > 0).any():
        return traces
    traces = traces.copy()
    traces["run_id"] = traces["run_id"].astype(str) + "-ep" + traces["episode"].astype(str)
    if as_seeds:
        traces["seed"] = traces["seed"] * EPISODE_SEED_FACTOR + traces["episode"]
    return traces


def mean_over_episodes(runs, keys: tuple[str, ...] = ("condition", "seed")):
    """Per-episode run measures (one row per run and episode) averaged over each run's
    episodes, so that seeds stay the unit of every interval."""
    return runs.groupby(list(keys), sort=False).mean(numeric_only=True).reset_index()
