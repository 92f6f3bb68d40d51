"""Multi-agent runs: active-inference searchers in ``social_search_v0``, one run at a time.

The runner the ``run`` command (:mod:`experiments.run_command`), sweeps, benchmarks and tests
share; it writes nothing.

One run is one (experiment condition, seed): :func:`run_one` is a pure function of the
resolved experiment and the seed, returning the run's trace as a DataFrame, so a sweep can
map it over a process pool or a cluster.

Seeds. The integer seed gives the world's stream ``seeding.world_rng(seed)`` (the object's
random placement, through the environment's ``reset``), agent i's stream
``seeding.agent_rng(seed, i)`` and, for ``random`` displays, agent i's own display stream
``seeding.display_rng(seed, i)``. Each agent's draws are taken in one block at the start,
``rng.random(size=T)`` (which equals T scalar draws), so row t of the block is the uniform its
stochastic action selection uses at step t and no Python loop over agents enters the step.

Two drivers give identical traces (tested):

* ``"pettingzoo"`` steps the public ``ParallelEnv`` of ``social_search_v0``, with the agents as
  a :class:`SocialPolicy`: given the env's observation dict it returns the env's action dict,
  so a user may run their own loop and mix these agents with other policies (random,
  scripted, learned) for other agents of the same env;
* ``"engine"`` (the default, faster) drives the env's engine (:mod:`envs.social_search`) with
  arrays: ``initial_state``, ``object_visible``, ``seen_pairs`` and ``step_world``.

The whole population is stepped at once by ``social_affect.population.population_step``.

Timing of what is seen. The label agent j shows with its step-t move was felt at j's node at
t, before the move; the observation at t + 1 carries it. So row t + 1's ``seen_labels`` and
``seen_nodes`` are the senders' row-t ``display`` and ``node``. Only labelled pairs are listed
(nothing at t = 0, and nothing when displays are off); ``seen_nodes`` is -1 when the world's
``observe_locations`` is off (the agent does not see where a label was felt).

Displays. ``honest`` shows the felt label (after contagion), or the mood's label with
``display_source = "mood"``, ``random`` a uniform label from
the agent's display stream, ``none`` nothing (the env's displays are off for everyone).
"""

from __future__ import annotations

import operator
import sys
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from envs.observation_rows import stacked_rows
from envs.social_search import (
    NOT_SEEN,
    initial_state,
    object_visible,
    seen_pairs,
    step_world,
)
from experiments import episodes
from experiments.experiment import ResolvedExperiment
from experiments.sections import planning_groups
from experiments.trace_log import TraceLog
from social_affect.jit import kernel
from social_affect.population import (
    Seen,
    build_population,
    population_step,
)
from social_affect.seeding import world_rng
from social_affect.traces import table_to_frame

DRIVERS: tuple[str, ...] = ("engine", "pettingzoo")
# A run's rough single-core cost (estimated_seconds), measured on rings and grids of 13..4,000
# nodes with 1..4,000 agents; within a factor of about 3 there.
SECONDS_PER_NODE_PAIR_AND_GROUP = 7e-7
SECONDS_PER_STEP = 5e-3
SECONDS_PER_PLANNING_UNIT = 5e-8
SECONDS_PER_AGENT_PAIR_STEP = 1e-7
SECONDS_PER_TOM_PAIR_STEP = 1.8e-6
SECONDS_PER_TOM_PAIR_NODE_STEP = 2.5e-8
HONEST, RANDOM, NONE = 0, 1, 2
_LOCATION, _VISIBLE = operator.itemgetter("location"), operator.itemgetter("visible")
_DISPLAY_CODES = {"honest": HONEST, "random": RANDOM, "none": NONE}


# --------------------------------------------------------------------------------------------
# The agents as a policy
# --------------------------------------------------------------------------------------------


class SocialPolicy:
    """Active-inference agents of one run, stepped together, as a PettingZoo policy.

    Parameters
    ----------
    experiment : ResolvedExperiment
        The condition being run (its world is the env's configuration).
    seed : int
        The run's seed (the env must be reset with the same seed).
    agents : sequence of int, optional
        The agent numbers this policy controls (default: all); other agents of the env may be
        driven by any other policy. Agent i uses ``agent_rng(seed, i)`` whatever the others.

    Notes
    -----
    Call :meth:`act` once per observation, t = 0, 1, ...: with the observations of ``reset``
    and then of every ``step``. It returns an action for each controlled agent present in the
    observations; pass the env only those still live (``env.agents``). :meth:`traces` gives
    the rows recorded so far. With ``terminate_on_find`` an agent's rows end at its find (the
    row of its first sighting), also for one that starts on the object.
    """

    def __init__(
        self,
        experiment: ResolvedExperiment,
        seed: int,
        agents: Sequence[int] | None = None,
        *,
        episode: episodes.EpisodeStart | None = None,
    ) -> None:
        n = experiment.num_agents
        indices = np.arange(n) if agents is None else np.asarray(list(agents), dtype=np.int64)
        if indices.ndim != 1 or (indices.size and (indices.min() < 0 or indices.max() >= n)):
            raise ValueError(f"agents must be agent numbers in 0..{n - 1}, got {agents!r}")
        if np.unique(indices).size != indices.size or indices.size == 0:
            raise ValueError(f"agents must be distinct and non-empty, got {agents!r}")
        self.experiment = experiment
        self.seed = int(seed)
        self.indices = np.sort(indices)
        self.names = [f"agent_{i}" for i in self.indices.tolist()]
        self._row = {name: r for r, name in enumerate(self.names)}
        self._num_agents = n
        self._displays = experiment.displays
        self._locations = experiment.world.observe_locations
        steps = experiment.world.steps
        # episode e of E (experiments.episodes): its specs and beta, and rows e T.. of draws
        self.episode = 0 if episode is None else episode.index
        configs = specs = experiment.agent_specs if episode is None else episode.specs
        self.population = build_population(experiment.graph, [specs[i] for i in self.indices])
        self.beliefs = episodes.episode_beliefs(self.population, episode, self.indices)
        self.display_mode = np.array(
            [_DISPLAY_CODES[configs[i].display] for i in self.indices], dtype=np.int64
        )
        self.shows_mood = np.array([configs[i].display_source == "mood" for i in self.indices])
        # One block of uniforms per agent (row t is step t's draw), and of random labels
        self.draws, self.random_labels = episodes.episode_streams(
            self.seed, self.indices, steps, self.episode, self.display_mode == RANDOM
        )
        self._last_nodes = np.array(experiment.start_nodes, dtype=np.int64)[self.indices]
        self._last_visible = np.zeros(self.indices.size, dtype=bool)
        self.t = 0
        identity = {
            "scenario": experiment.name,
            "condition": experiment.condition,
            "seed": self.seed,
            "episode": self.episode,
        }
        terminate = experiment.world.terminate_on_find
        self._log = TraceLog(self.population, self.names, steps, identity, terminate)

    # ---- the array interface (the engine driver uses it directly) --------------------------

    def step(
        self, nodes: np.ndarray, visible: np.ndarray, seen: Seen, present: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """One step of every controlled agent.

        Parameters
        ----------
        nodes : np.ndarray, shape (b,), int64
            Own node of each controlled agent (in :attr:`indices` order).
        visible : np.ndarray, shape (b,), bool
            Whether each sees the object.
        seen : Seen
            The labels seen: ``observer`` a row 0..b-1 of the controlled agents (their agent
            numbers when the policy controls everyone), ``sender`` an agent number.
        present : np.ndarray, shape (b,), bool
            Agents that received this observation (the others have finished: their rows are
            not recorded).

        Returns
        -------
        moves, displays : np.ndarray, shape (b,), int64
            Move targets and shown labels (-1 where nothing is shown).
        """
        steps = self.experiment.world.steps
        if self.t >= steps:
            raise RuntimeError(f"the run has {steps} steps; no observation is left to act on")
        # A finished agent gets no observation: it is fed its last one again (always
        # consistent with its model), and its rows are not recorded.
        present = np.asarray(present, dtype=bool)
        nodes = np.where(present, nodes, self._last_nodes).astype(np.int64)
        visible = np.where(present, visible, self._last_visible)
        self._last_nodes, self._last_visible = nodes, visible
        draws = self.draws[:, self.t]
        model_seen = seen
        if not self._locations and seen.size:
            # Where a label was felt is not observed (-1); only ToM reads it, and ToM needs
            # observe_locations, so any valid node will do for contagion.
            model_seen = Seen(seen.observer, seen.sender, seen.label, np.zeros_like(seen.node))
        result = population_step(self.population, self.beliefs, nodes, visible, model_seen, draws)
        self.beliefs = result.beliefs
        display = np.where(
            self.display_mode == HONEST,
            np.where(self.shows_mood, result.mood_label, result.label),
            np.where(self.display_mode == RANDOM, self.random_labels[:, self.t], -1),
        ).astype(np.int64)
        self._log.record(present, nodes, visible, seen, result, display)
        self.t += 1
        return np.asarray(result.action, dtype=np.int64), display

    # ---- the PettingZoo interface ----------------------------------------------------------

    def act(self, observations: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
        """The env's action dict for the controlled agents in ``observations``.

        Each action is ``int`` (move target) with displays off, else an int64 array
        ``[move, label]`` (row views of one (b, 2) array).
        """
        names, rows, given = self._controlled(observations)
        count = len(names)
        present = np.zeros(self.indices.size, dtype=bool)
        present[rows] = True
        nodes = self._last_nodes.copy()
        nodes[rows] = np.fromiter(map(_LOCATION, given), np.int64, count)
        visible = np.zeros(self.indices.size, dtype=bool)
        visible[rows] = np.fromiter(map(_VISIBLE, given), np.int64, count) != 0
        seen = self._parse_seen(observations, names, rows)
        moves, display = self.step(nodes, visible, seen, present)
        if not self._displays:
            return dict(zip(names, moves[rows].tolist(), strict=True))
        pairs = np.stack([moves, display], axis=1)
        return dict(zip(names, pairs if count == pairs.shape[0] else pairs[rows], strict=True))

    def _controlled(
        self, observations: Mapping[str, Mapping[str, Any]]
    ) -> tuple[list[str], np.ndarray, list[Mapping[str, Any]]]:
        """The controlled agents in ``observations``: names, rows (ascending), observations."""
        names = list(observations)
        if names == self.names:  # every controlled agent and no other, in row order
            return names, np.arange(len(names)), list(observations.values())
        picked = sorted(
            (r, name) for name in names if (r := self._row.get(name)) is not None
        )  # others are another policy's agents
        names = [name for _, name in picked]
        rows = np.array([r for r, _ in picked], dtype=np.int64)
        return names, rows, [observations[name] for name in names]

    def _parse_seen(
        self, observations: Mapping[str, Mapping[str, Any]], names: list[str], rows: np.ndarray
    ) -> Seen:
        """The labelled slots of the named agents' observations (rows ``rows``, ascending)."""
        if not self._displays or not names or self._num_agents < 2:
            return Seen.empty()
        labels = _stacked(observations, names, "others_labels")
        if self._locations:
            where = _stacked(observations, names, "others_label_nodes")
        else:
            where = np.full((1, 1), -1, dtype=np.int64)  # read only with locations
        observer, sender, label, node = _slot_pairs(
            np.ascontiguousarray(labels, dtype=np.int64),
            np.ascontiguousarray(where, dtype=np.int64),
            rows,
            np.ascontiguousarray(self.indices[rows], dtype=np.int64),
            NOT_SEEN,
            bool(self._locations),
        )
        return Seen(observer=observer, sender=sender, label=label, node=node)

    # ---- results ---------------------------------------------------------------------------

    def trace_table(self) -> pa.Table:
        """The rows recorded so far as an Arrow table (core then multi-agent columns)."""
        return self._log.table()

    def traces(self) -> pd.DataFrame:
        """The rows recorded so far: one per (agent, t), agents in index order."""
        return table_to_frame(self.trace_table())


def _stacked(observations: Mapping[str, Mapping[str, Any]], names: list[str], key: str):
    """The ``key`` entries of ``names`` as one (len(names), n - 1) array: read back from the
    env's stacked arrays when they are its untouched row views, else stacked here."""
    block = stacked_rows(observations, names, key)
    if block is None:
        block = np.stack([observations[name][key] for name in names])
    return block


@kernel
def _slot_pairs(labels, where, rows, agent, not_seen, locations):
    """The labelled slots of the stacked ``others_*`` rows (k, n - 1) as pairs, row-major (by
    observer, then sender): ``nonzero(labels != not_seen)`` and its entries in one kernel.

    Row k is controlled row ``rows[k]``, agent number ``agent[k]``; the sender of slot s is
    s, or s + 1 from the agent's own number on. ``node`` is -1 without ``locations``. One
    pass over ``labels``: the labelled slots' flat positions go to a buffer of the
    worst-case size (left untouched past the slots found), and only those are read again.
    """
    width = labels.shape[1]
    found = np.empty(labels.size, dtype=np.int64)
    count = 0
    for k in range(labels.shape[0]):
        for s in range(width):
            if labels[k, s] != not_seen:
                found[count] = k * width + s
                count += 1
    observer = np.empty(count, dtype=np.int64)
    sender = np.empty(count, dtype=np.int64)
    label = np.empty(count, dtype=np.int64)
    node = np.empty(count, dtype=np.int64)
    for p in range(count):
        k = found[p] // width
        s = found[p] - k * width
        observer[p] = rows[k]
        sender[p] = s + 1 if s >= agent[k] else s
        label[p] = labels[k, s]
        node[p] = where[k, s] if locations else -1
    return observer, sender, label, node


# --------------------------------------------------------------------------------------------
# One run
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Check:
    seed: int
    driver: str


def _check_run(seed: Any, driver: Any) -> _Check:
    if isinstance(seed, bool | np.bool_) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    if driver not in DRIVERS:
        raise ValueError(f"driver must be one of {DRIVERS}, got {driver!r}")
    return _Check(int(seed), driver)


def engine_seen(config: Any, state: Any) -> Seen:
    """The labels each agent sees in the engine's ``state``, as the population step takes them.

    Empty with displays off; ``node`` is -1 where ``observe_locations`` is off.
    """
    if not config.displays:
        return Seen.empty()
    view = seen_pairs(config, state).labelled()
    node = view.label_node if config.observe_locations else np.full(len(view), -1, np.int64)
    return Seen(observer=view.observer, sender=view.sender, label=view.label, node=node)


def drive_engine(policy: SocialPolicy, rng: np.random.Generator | None = None) -> SocialPolicy:
    """Run the whole of ``policy``'s run on the env's engine, with arrays.

    The policy must control every agent and be fresh (t = 0); it is returned, its trace
    recorded. ``rng`` is the world's stream (default ``world_rng(policy.seed)``).
    """
    config = policy.experiment.env_config
    state = initial_state(config, world_rng(policy.seed) if rng is None else rng)
    steps = policy.experiment.world.steps
    for t in range(steps):
        visible = object_visible(state.positions, state.object_nodes, config.object_of_agent)
        seen = engine_seen(config, state)
        moves, display = policy.step(state.positions, visible, seen, state.present)
        if t + 1 < steps:
            state, _ = step_world(config, state, moves, display if config.displays else None)
            if not state.present.any():  # everyone has finished: no row is left to record
                break
    return policy


def drive_pettingzoo(policy: SocialPolicy, env: Any = None) -> SocialPolicy:
    """Run the whole of ``policy``'s run through the public PettingZoo API.

    ``env`` is a ``social_search_v0`` parallel env of the policy's experiment (default: a new
    one); it is reset with the policy's seed. The policy must control every agent and be fresh.
    """
    if env is None:
        from envs import social_search_v0

        env = social_search_v0.parallel_env(config=policy.experiment.env_config)
    observations, _ = env.reset(seed=policy.seed)
    steps = policy.experiment.world.steps
    for t in range(steps):
        actions = policy.act(observations)
        if t + 1 < steps:
            observations, *_ = env.step({a: actions[a] for a in env.agents})
    return policy


def estimated_seconds(experiment: ResolvedExperiment) -> float:
    """A rough single-core estimate of one run's wall time, from N, H, the agents and T.

    Building each planning group's tables costs O(N^2); each step then costs a fixed
    overhead, the planning of every agent and, where agents see each other's labels, the
    label pairs (a share ``s`` of the b^2 pairs, :func:`_share_seen`), each read by a
    ``tracked`` theory-of-mind observer at O(N) (its record of the sender). An agent's planning is
    the backward recursion: H levels, each a sum over every node's successors (its neighbours
    and itself), so O(H N (deg + 1)) per agent-step, with deg the mean degree. Hence, with
    the ``SECONDS_*`` constants,

    ``groups N^2 c_tables + T (c_step + c_plan N (deg + 1) sum_i H_i + c_pairs s b^2
    + (c_tom + c_tom_node N) s b_tom (b - 1))``, b_tom the ``tracked`` readers.
    """
    graph = experiment.graph
    n = float(graph.num_nodes)
    degree = float(graph.adjacency.sum()) / n
    specs = experiment.agent_specs
    agents = float(len(specs))
    seen = _share_seen(experiment, n, degree)
    trackers = sum(a.tom and a.tom_model == "tracked" for a in specs)
    tom_pairs = trackers * max(agents - 1.0, 0.0) * seen
    per_step = (
        SECONDS_PER_STEP
        + SECONDS_PER_PLANNING_UNIT * n * (degree + 1.0) * sum(a.horizon for a in specs)
        + SECONDS_PER_AGENT_PAIR_STEP * agents * agents * seen
        + (SECONDS_PER_TOM_PAIR_STEP + SECONDS_PER_TOM_PAIR_NODE_STEP * n) * tom_pairs
    )
    tables = SECONDS_PER_NODE_PAIR_AND_GROUP * planning_groups(experiment.agents) * n * n
    return tables + experiment.world.steps * per_step


def _share_seen(experiment: ResolvedExperiment, n: float, degree: float) -> float:
    """The share of agent pairs that exchange labels, roughly: all of them for "everyone",
    else those within ``radius`` hops (``(deg + 1)^radius`` of N nodes) when agents spread."""
    world = experiment.world
    if not experiment.displays or world.observe_others == "none":
        return 0.0
    if world.observe_others == "everyone":
        return 1.0
    radius = world.radius if world.observe_others == "radius" else 0
    return min(1.0, (degree + 1.0) ** radius / n)


def run_table(experiment: ResolvedExperiment, seed: int, *, driver: str = "engine") -> pa.Table:
    """:func:`run_one` as an Arrow table (cheaper to gather and write for many runs)."""
    from threadpoolctl import threadpool_limits

    check = _check_run(seed, driver)
    if experiment.world.episodes > 1:
        with threadpool_limits(limits=1, user_api="blas"):
            return episodes.run_episodes_table(experiment, check.seed, check.driver)
    # Small products run faster on one BLAS thread, and the results do not depend on how
    # many threads a machine has.
    with threadpool_limits(limits=1, user_api="blas"):
        policy = SocialPolicy(experiment, check.seed)
        if check.driver == "engine":
            drive_engine(policy)
        else:
            drive_pettingzoo(policy)
        return policy.trace_table()


def run_tables(
    experiments: Sequence[ResolvedExperiment],
    seeds: Sequence[int],
    *,
    progress: bool | None = None,
    description: str = "runs",
) -> Iterator[pa.Table]:
    """Every (condition, seed) run's trace table, conditions first, in order.

    The ``run`` command writes these, one after the other, to ``traces.parquet``.
    ``progress=None`` shows a bar over the runs only when attached to a terminal.
    """
    from tqdm import tqdm

    tasks = [(r, s) for r in experiments for s in seeds]
    disable = not sys.stderr.isatty() if progress is None else not progress
    with tqdm(total=len(tasks), desc=description, unit="run", disable=disable) as bar:
        for experiment, seed in tasks:
            yield run_table(experiment, seed)
            bar.update()


def run_one(experiment: ResolvedExperiment, seed: int, *, driver: str = "engine") -> pd.DataFrame:
    """Run one (experiment condition, seed) and return its trace.

    Parameters
    ----------
    experiment : ResolvedExperiment
        One condition, with any overrides applied (:meth:`Experiment.resolve`).
    seed : int
        The run's seed (>= 0).
    driver : {"engine", "pettingzoo"}
        Drive the env's engine with arrays, or its public PettingZoo API; the traces are
        identical.

    Returns
    -------
    pandas.DataFrame
        One row per (agent, t), agents in index order; the core trace columns with
        ``scenario`` = the experiment's name and ``run_id`` = ``<name>-<condition>-seed<seed>``,
        then ``condition``, ``display``, ``own_valence``, ``own_arousal``, ``seen_agents``,
        ``seen_labels``, ``seen_nodes`` and ``seen_label_prob``, then the emotion-over-time
        columns ``free_energy``, ``temporal_emotion``, ``mood_valence``, ``mood_arousal`` and
        ``mood_label``.
    """
    return table_to_frame(run_table(experiment, seed, driver=driver))


__all__ = [
    "DRIVERS",
    "SocialPolicy",
    "drive_engine",
    "drive_pettingzoo",
    "engine_seen",
    "estimated_seconds",
    "run_one",
    "run_table",
    "run_tables",
]
