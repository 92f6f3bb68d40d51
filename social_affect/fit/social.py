"""The likelihood of a recorded social search: beliefs replayed from what the agent saw.

In a population an agent's object belief is no longer a function of its own outcomes
alone: with theory of mind each label ℓ it saw, felt at node k, multiplies in
``P(ℓ | x, k)`` (docs/design.md, "The social channel"), which depends on the label noise ε
(``tom_noise``) and on the observer's own prior (the like-me reader) or on its record of
the sender's visits (the tracked reader, which also reads a finder's staying). Its felt
label is moreover pulled towards the seen labels by the contagion weight λ. The choices
still factorise over steps given the recorded outcomes and seen labels::

    P(a_0..a_{T-1} | o, seen, θ) = Π_t P(a_t | q_t, n_t, θ),

so the beliefs are replayed step by step through the public population step itself
(:func:`social_affect.population.population_step`, one agent, its recorded node, outcome
and seen labels fed in, its own choice ignored): whatever reader and contagion rule the
library runs, the replay runs the same. The step's beliefs and felt label do not depend on γ
or α, so one replay serves every (γ, α); the choice probabilities then come from the
batched recursion of :class:`social_affect.fit.likelihood.Likelihood` on the replayed
posteriors.

What is identified by what: ``tom_noise`` moves the beliefs, hence the choices (and the
labels' arousal); ``contagion`` moves the felt label only (beliefs and choices are untouched),
so it is identified through recorded labels (``labels=True``) only, and a choices-only fit
refuses it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from ..planning import Scratch
from ..population import Seen, build_population, initial_beliefs, population_step
from ..population.acting import node_efe
from .likelihood import Likelihood


@dataclass(frozen=True, eq=False)
class SeenRecord:
    """The labels one agent saw: one entry per (step, sender), in time order.

    Attributes
    ----------
    t : np.ndarray, shape (m,), int64
        The step (row) at which the label was seen.
    sender : np.ndarray, shape (m,), int64
        Who showed it (an agent number).
    label : np.ndarray, shape (m,), int64
        Index into :data:`social_affect.emotion.LABELS`.
    node : np.ndarray, shape (m,), int64
        Where the sender felt it; -1 where the world did not show it.
    """

    t: np.ndarray
    sender: np.ndarray
    label: np.ndarray
    node: np.ndarray

    def __post_init__(self) -> None:
        arrays = [np.asarray(getattr(self, n), dtype=np.int64).reshape(-1) for n in _FIELDS]
        if len({a.size for a in arrays}) != 1:
            raise ValueError("SeenRecord arrays t, sender, label, node must be parallel")
        if arrays[0].size and (np.diff(arrays[0]) < 0).any():
            raise ValueError("SeenRecord.t must be in time order")
        for name, array in zip(_FIELDS, arrays, strict=True):
            object.__setattr__(self, name, array)

    @property
    def size(self) -> int:
        """m, the number of labels seen."""
        return int(self.t.size)

    def at(self, t: int) -> Seen:
        """What was seen at step ``t``, as the population step's :class:`Seen` (observer 0)."""
        lo, hi = np.searchsorted(self.t, [t, t + 1])
        sl = slice(int(lo), int(hi))
        node = np.maximum(self.node[sl], 0)  # unshown node: only contagion reads, any will do
        return Seen(np.zeros(hi - lo, dtype=np.int64), self.sender[sl], self.label[sl], node)


_FIELDS = ("t", "sender", "label", "node")
_REPLAY_KEYS = ("detection", "prior_precision", "tom_noise", "contagion")


@dataclass(eq=False)
class SocialLikelihood(Likelihood):
    """:class:`Likelihood` of a recorded agent that saw others' labels.

    Parameters
    ----------
    problem, trajectory, labels
        As for :class:`Likelihood`; ``problem.tom`` says whether the agent reads the labels.
    seen : SeenRecord
        What the agent saw at each step.
    """

    seen: SeenRecord = field(default_factory=lambda: SeenRecord([], [], [], []))
    _replay: tuple = field(default=(None, None), repr=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        seen, n = self.seen, self.problem.world.num_nodes
        if seen.size and (seen.t.min() < 0 or seen.t.max() >= self.trajectory.num_steps):
            raise ValueError(f"seen labels at steps outside 0..{self.trajectory.num_steps - 1}")
        if self.problem.tom and (seen.node < 0).any():
            raise ValueError(
                "theory of mind reads where each label was felt, but the recording has "
                "seen_nodes -1 (the world did not show it): fit without tom"
            )
        if (seen.node >= n).any():
            raise ValueError(f"a seen node is not in the graph (0..{n - 1})")

    def replay(self, values: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Prior and posterior (T, S) and felt label (T,) by the population step, replayed."""
        values = self.problem.values(values)
        key = tuple(values[k] for k in _REPLAY_KEYS)
        if self._replay[0] != key:
            self._replay = (key, self.replay_many([values])[0])
        return self._replay[1]

    def replay_many(
        self, many: Sequence[Mapping[str, float]]
    ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """:meth:`replay` at several parameter values at once: one population, a copy each.

        The copies do not see each other; each is fed the recorded node, outcome and seen
        labels, so each replays this agent under its own values in one population step per
        recorded step.
        """
        specs = [self.problem.spec(self.problem.values(v)) for v in many]
        k, traj = len(specs), self.trajectory
        pop = build_population(self.problem.world, specs)
        beliefs = initial_beliefs(pop)
        t_steps = traj.num_steps
        prior = np.empty((k, t_steps, self.problem.num_states))
        post = np.empty_like(prior)
        felt = np.empty((k, t_steps), dtype=np.int64)
        draws = np.full(k, 0.5)  # the replay ignores the copies' own choices
        for t in range(t_steps):
            one = self.seen.at(t)
            copies = np.repeat(np.arange(k), one.size)
            seen = Seen(copies, *(np.tile(a, k) for a in (one.sender, one.label, one.node)))
            nodes = np.full(k, traj.nodes[t])
            visible = np.full(k, traj.visible[t])
            for i in range(k):
                prior[i, t] = beliefs.q[pop.group_of[i]][pop.row_of[i]]
            step = population_step(pop, beliefs, nodes, visible, seen, draws)
            beliefs = step.beliefs
            for i in range(k):
                post[i, t] = step.q_object(i)
            felt[:, t] = step.label
        return [(prior[i], post[i], felt[i]) for i in range(k)]

    def at_many(self, many: Sequence[Mapping[str, float]]) -> np.ndarray:
        """The log-likelihood at each of ``many`` values, with one batched replay."""
        out = []
        for values, replayed in zip(many, self.replay_many(many), strict=True):
            values = self.problem.values(values)
            self._replay = (tuple(values[k] for k in _REPLAY_KEYS), replayed)
            out.append(self(values))
        return np.array(out)

    def beliefs(self, values: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Prior and posterior (T, S) after the seen labels, and the per-node EFE g (T, N)."""
        values = self.problem.values(values)
        key = tuple(values[k] for k in ("detection", "prior_precision", "tom_noise"))
        if self._beliefs[0] != key:
            prior, post, _ = self.replay(values)
            pb = self.problem
            g = node_efe(post, pb.world.num_nodes, values["detection"], pb.log_c, Scratch())
            self._beliefs = (key, (prior, post, g.copy()))
        return self._beliefs[1]

    def predicted_labels(self, values: Mapping[str, float]) -> np.ndarray:
        """The felt label at each step (after contagion), shape (T,)."""
        return self.replay(values)[2]


GRIDS = {"tom_noise": np.geomspace(1e-3, 1.0, 31), "contagion": np.linspace(0.0, 1.0, 21)}
"""The values :func:`profile_social` evaluates by default: ε log-spaced, λ evenly."""


@dataclass(frozen=True)
class GridFit:
    """A one-parameter fit on a grid.

    Attributes
    ----------
    name : str
    estimate : float
        The grid value of highest log-likelihood.
    interval : (float, float)
        The likelihood interval at the grid's resolution: from the estimate outwards, the
        grid values within ``χ²₁(level) / 2`` of the maximum, widened to the first grid value
        beyond on each side (the log-likelihood may jump between grid values, so nothing
        between them is assumed); it ends at the grid's end when the drop is never reached.
    log_likelihood : float
    grid, log_likelihoods : np.ndarray, shape (K,)
    """

    name: str
    estimate: float
    interval: tuple[float, float]
    log_likelihood: float
    grid: np.ndarray
    log_likelihoods: np.ndarray


def profile_social(
    likelihood: SocialLikelihood,
    name: str,
    values: Mapping[str, float],
    *,
    grid: np.ndarray | None = None,
    level: float = 0.95,
) -> GridFit:
    """Estimate ``tom_noise`` or ``contagion`` on a grid, the other parameters at ``values``.

    A grid rather than a gradient search: the like-me reader predicts the other's label by
    the sector rule and the felt label is a sector too, so the log-likelihood jumps where a
    predicted or felt label changes sector as the parameter moves; a finite-difference
    gradient or Hessian there is meaningless, while the likelihood interval is still well
    defined. All grid values are replayed in one batched population step per recorded step.
    ``contagion`` moves the felt label only, so it needs ``likelihood.labels``.
    """
    if name not in GRIDS:
        raise ValueError(f"profile_social fits one of {', '.join(GRIDS)}, got {name!r}")
    if name == "tom_noise" and not likelihood.problem.tom:
        raise ValueError("tom_noise needs an agent that reads others' labels (tom)")
    if name == "contagion" and not likelihood.labels:
        raise ValueError(
            "contagion moves only the felt label, not the choices: fit it with the labels"
        )
    grid = np.asarray(GRIDS[name] if grid is None else grid, dtype=float)
    if grid.ndim != 1 or grid.size < 2 or (np.diff(grid) <= 0).any():
        raise ValueError(f"the {name} grid must be increasing, with at least 2 values")
    low = 0.0 if name == "contagion" else np.nextafter(0.0, 1.0)
    if grid[0] < low or grid[-1] > 1.0:
        raise ValueError(f"{name} values must lie in [{low:g}, 1], got {grid[0]:g}..{grid[-1]:g}")
    lls = likelihood.at_many([{**values, name: float(e)} for e in grid])
    best = int(np.argmax(lls))
    floor = lls[best] - stats.chi2.ppf(level, 1) / 2.0
    return GridFit(
        name=name,
        estimate=float(grid[best]),
        interval=(_crossing(grid, lls, floor, best, -1), _crossing(grid, lls, floor, best, 1)),
        log_likelihood=float(lls[best]),
        grid=grid,
        log_likelihoods=lls,
    )


def _crossing(grid, lls, floor, best, direction) -> float:
    i = best
    while 0 <= i + direction < grid.size and lls[i + direction] >= floor:
        i += direction
    return float(grid[min(max(i + direction, 0), grid.size - 1)])
