"""The exact likelihood of a recorded search under the agent's model, vectorised over steps.

For an agent of the paper's model with parameters θ = (γ, α, D's precision, detection p),
the probability of a recorded trajectory factorises over steps::

    P(a_0..a_{T-1} | o_0..o_{T-1}, θ) = Π_t P(a_t | q_t, n_t, θ),

because the agent's beliefs are a deterministic function of its own recorded outcomes: the
location is observed exactly and the object does not move (B over the object is the
identity), so the object posterior after step t is

    q_t(x) ∝ D(x) Π_{s ≤ t} P(o_s | n_s, x),

with ``P(visible | i, x) = p`` at ``x = i``, ``1 - p`` at another node and 0 when absent
(docs/design.md, "The search task and the agent's model"). All T posteriors come from one
cumulative sum of log likelihoods. Each step's choice is then what
:func:`social_affect.agent.agent_step` draws from: the first-action marginal of
``q(π) = softmax(-γ G)`` by the exact backward recursion
(:func:`social_affect.planning.recursive_log_marginals`, here batched over the T steps, each
step a row) on the per-node EFE of :func:`social_affect.population.acting.node_efe`, and
selection ``softmax(α ln marginal)`` (:func:`social_affect.planning.select_from_draw`).
Where a trajectory records the node sequence only, a step's probability is that of every
control leading to the next node.

With ``labels``, each recorded label adds ``P(ℓ_t) = (1 - ε) 1(ℓ_t = ℓ̂_t) + ε / K`` (K = 8
labels), where ``ℓ̂_t`` is the label the readout gives from the same beliefs (valence
``U - EU`` against the prior predictive, arousal from the posterior entropy; docs/design.md,
"Emotion readout"). For k mismatches out of m labels the ε that maximises this is
``min(1, K k / ((K - 1) m))`` (``1 - (K - 1) ε / K`` is the chance of a match), so ε is
profiled out in closed form.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .. import emotion
from ..planning import NodeTables, Scratch, recursive_log_marginals
from ..population.acting import node_efe
from ..population.tables import group_tables
from ..spec import AgentSpec, Prior
from ..worlds import World
from .trajectory import UNKNOWN, Trajectory

NUM_LABELS = len(emotion.LABELS)
DEFAULTS: dict[str, float] = {
    "gamma": AgentSpec.gamma,
    "alpha": AgentSpec.alpha,
    "prior_precision": Prior.precision,
    "detection": AgentSpec.detection,
    "tom_noise": AgentSpec.tom_noise,
    "contagion": AgentSpec.contagion,
}
"""The paper's value of each parameter, used for those not fitted unless the caller says."""


@dataclass(frozen=True, eq=False)
class FitProblem:
    """What is known about the recorded agent; the rest (``values``) is estimated.

    Attributes
    ----------
    world : World
    horizon : int
        H of the agent's planner.
    preference : float
        C = [preference, 0] over (visible, not visible).
    absent_state : bool
        Whether the agent's object factor has the "absent" state.
    remembered : int or None
        The node of a remembered prior ``softmax(precision * onehot(k))``; None: uniform D
        (``prior_precision`` then has no meaning).
    fixed : mapping
        Values of the parameters not estimated (defaults: :data:`DEFAULTS`).
    tom : bool
        Whether the agent reads others' labels (theory of mind); only a social recording
        (:class:`social_affect.fit.social.SocialLikelihood`) has any.
    tom_model : {"tracked", "like_me"}
        How it reads them (:class:`social_affect.spec.AgentSpec`'s ``tom_model``).
    """

    world: World
    horizon: int = 4
    preference: float = 1.0
    absent_state: bool = True
    remembered: int | None = None
    fixed: Mapping[str, float] = field(default_factory=dict)
    tom: bool = False
    tom_model: str = AgentSpec.tom_model

    def __post_init__(self) -> None:
        spec = self.spec(DEFAULTS)  # the AgentSpec checks every setting
        object.__setattr__(self, "horizon", spec.horizon)
        unknown = set(self.fixed) - set(DEFAULTS)
        if unknown:
            raise ValueError(f"unknown fixed parameter {sorted(unknown)[0]!r}")
        self.spec({**DEFAULTS, **self.fixed})

    @property
    def num_states(self) -> int:
        """S, the number of object states."""
        return self.world.num_nodes + int(self.absent_state)

    @property
    def log_c(self) -> np.ndarray:
        """``ln P(o | C)`` over (visible, not visible)."""
        return emotion.log_softmax(np.array([self.preference, 0.0]))

    def values(self, estimated: Mapping[str, float]) -> dict[str, float]:
        """Every parameter's value: the estimated ones, else fixed, else the default."""
        return {**DEFAULTS, **self.fixed, **estimated}

    def spec(self, values: Mapping[str, float]) -> AgentSpec:
        """The :class:`AgentSpec` of these parameter values (stochastic selection).

        Parameters missing from ``values`` take their :data:`DEFAULTS`.
        """
        values = {**DEFAULTS, **values}
        if self.remembered is None:
            prior = Prior(absent_state=self.absent_state)
        else:
            prior = Prior(
                kind="remembered",
                remembered=self.remembered,
                precision=values["prior_precision"],
                absent_state=self.absent_state,
            )
        return AgentSpec(
            prior=prior,
            detection=values["detection"],
            preference=self.preference,
            horizon=self.horizon,
            gamma=values["gamma"],
            alpha=values["alpha"],
            tom=self.tom,
            tom_model=self.tom_model,
            tom_noise=values["tom_noise"],
            contagion=values["contagion"],
        )

    def tables(self) -> NodeTables:
        """The planning tables (only their graph structure is read by the recursion)."""
        return group_tables(self.world, 0.75, self.log_c, self.absent_state)


def object_beliefs(
    trajectory: Trajectory, num_nodes: int, detection: float, D: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The object belief before and after each recorded outcome.

    Parameters
    ----------
    D : np.ndarray, shape (S,)
        The prior over the object (S = N or N + 1 with the absent state last).

    Returns
    -------
    prior, posterior : np.ndarray, shape (T, S)
        ``prior[0] = D``, ``prior[t] = posterior[t - 1]``.
    """
    t_steps, s = trajectory.num_steps, D.size
    p = detection
    like = np.empty((t_steps, s))
    like[:, :num_nodes] = np.where(trajectory.visible[:, None], 1.0 - p, p)
    like[np.arange(t_steps), trajectory.nodes] = np.where(trajectory.visible, p, 1.0 - p)
    if s > num_nodes:
        like[:, num_nodes] = np.where(trajectory.visible, 0.0, 1.0)
    with np.errstate(divide="ignore"):
        log_post = np.log(D) + np.cumsum(np.log(like), axis=0)
    top = log_post.max(axis=1, keepdims=True)
    if not np.isfinite(top).all():
        first = int(np.flatnonzero(~np.isfinite(top[:, 0]))[0])
        raise ValueError(
            f"row {trajectory.rows[first]}: the outcomes up to here are impossible under the "
            f"model (detection {p:g}{'' if s > num_nodes else ', no absent state'})"
        )
    posterior = np.exp(log_post - top)
    posterior /= posterior.sum(axis=1, keepdims=True)
    prior = np.concatenate([D[None], posterior[:-1]])
    return prior, posterior


@dataclass(eq=False)
class Likelihood:
    """``ln P(recorded choices [, labels] | θ)`` of one trajectory, as a function of θ.

    Beliefs (and the per-node EFE) depend on (detection, prior precision) only and the
    recursion on γ as well; both are kept from the last call, so a search over γ and α alone
    computes the beliefs once.

    Parameters
    ----------
    problem : FitProblem
    trajectory : Trajectory
        Checked against ``problem.world`` (:func:`check_trajectory`) by the caller.
    labels : bool
        Add the recorded labels' likelihood (ε profiled out).
    """

    problem: FitProblem
    trajectory: Trajectory
    labels: bool = False
    _beliefs: tuple = field(default=(None, None), repr=False)
    _plans: tuple = field(default=(None, None), repr=False)

    def __post_init__(self) -> None:
        self._tables = self.problem.tables()
        traj = self.trajectory
        known = traj.actions != UNKNOWN
        # steps with a choice: a recorded control, else a move to a recorded next node
        self._moves = np.flatnonzero(~known[:-1])
        self._controls = np.flatnonzero(known)
        if self.labels and not (traj.labels != UNKNOWN).any():
            raise ValueError("--labels: the trajectory records no labels")

    @property
    def num_choices(self) -> int:
        """How many recorded choices the likelihood counts."""
        return int(self._moves.size + self._controls.size)

    @property
    def num_labels(self) -> int:
        """How many recorded labels it counts (0 without ``labels``)."""
        return int((self.trajectory.labels != UNKNOWN).sum()) if self.labels else 0

    def beliefs(self, values: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Prior and posterior over the object (T, S) and the per-node EFE g (T, N)."""
        key = (values["detection"], values["prior_precision"])
        if self._beliefs[0] != key:
            pb = self.problem
            D = pb.spec(values).prior.vector(pb.world.num_nodes)
            prior, post = object_beliefs(self.trajectory, pb.world.num_nodes, key[0], D)
            g = node_efe(post, pb.world.num_nodes, key[0], pb.log_c, Scratch()).copy()
            self._beliefs = (key, (prior, post, g))
        return self._beliefs[1]

    def log_marginals(self, values: Mapping[str, float]) -> np.ndarray:
        """``ln`` first-action marginal at every step, shape (T, U)."""
        key = tuple(values[k] for k in ("detection", "prior_precision", "tom_noise", "gamma"))
        if self._plans[0] != key:
            _, _, g = self.beliefs(values)
            log_m = recursive_log_marginals(
                g[:, None, :], self.trajectory.nodes, self._tables, key[3], self.problem.horizon
            )
            self._plans = (key, log_m)
        return self._plans[1]

    def choice_log_probs(self, values: Mapping[str, float]) -> np.ndarray:
        """``ln P(a_t)`` of every counted choice: recorded controls first, then moves."""
        values = self.problem.values(values)
        logits = values["alpha"] * self.log_marginals(values)
        logits -= logits.max(axis=1, keepdims=True)
        log_p = logits - np.log(np.exp(logits).sum(axis=1, keepdims=True))
        traj = self.trajectory
        out = [log_p[self._controls, traj.actions[self._controls]]]
        if self._moves.size:
            t = self._moves
            leads = self._tables.next_state[traj.nodes[t]] == traj.nodes[t + 1][:, None]
            masked = np.where(leads, log_p[t], -np.inf)
            top = masked.max(axis=1, keepdims=True)
            out.append(top[:, 0] + np.log(np.exp(masked - top).sum(axis=1)))
        return np.concatenate(out)

    def label_matches(self, values: Mapping[str, float]) -> tuple[int, int]:
        """(matches, recorded labels): how many recorded labels the readout predicts."""
        values = self.problem.values(values)
        predicted = self.predicted_labels(values)
        recorded = self.trajectory.labels
        known = recorded != UNKNOWN
        return int((predicted[known] == recorded[known]).sum()), int(known.sum())

    def predicted_labels(self, values: Mapping[str, float]) -> np.ndarray:
        """The readout's label at each step, shape (T,)."""
        values = self.problem.values(values)
        prior, post, _ = self.beliefs(values)
        return predicted_labels(self.trajectory, prior, post, values["detection"], self.problem)

    def __call__(self, values: Mapping[str, float]) -> float:
        """The log-likelihood at ``values`` (parameters missing from it: fixed or default)."""
        total = float(self.choice_log_probs(values).sum())
        if self.labels:
            matches, count = self.label_matches(values)
            total += label_log_likelihood(matches, count, best_label_noise(matches, count))
        return total


def predicted_labels(
    trajectory: Trajectory,
    prior: np.ndarray,
    posterior: np.ndarray,
    detection: float,
    problem: FitProblem,
) -> np.ndarray:
    """The readout's label at each step from the given beliefs, shape (T,), int64.

    ``P(visible at n_t) = (1 - p) m_t + (2p - 1) prior_t[n_t]`` with ``m_t`` the prior's mass
    on present states; valence ``U - EU`` against that prediction, arousal from the
    posterior's entropy over the S object states, and the sector of the polar angle.
    """
    n = problem.world.num_nodes
    rows = np.arange(trajectory.num_steps)
    mass = prior[:, :n].sum(axis=1)
    p_vis = (1.0 - detection) * mass + (2.0 * detection - 1.0) * prior[rows, trajectory.nodes]
    p_outcome = np.stack([p_vis, 1.0 - p_vis], axis=1)
    outcome = np.where(trajectory.visible, 0, 1)
    valence = emotion.valence(outcome, p_outcome, problem.log_c)
    arousal = emotion.arousal(emotion.entropy(posterior), problem.num_states)
    radius, angle = emotion.polar(valence, arousal)
    return emotion.label_index(angle, radius).astype(np.int64)


def best_label_noise(matches: int, count: int) -> float:
    """The ε maximising ``label_log_likelihood``: ``min(1, K k / ((K - 1) m))``."""
    if count == 0:
        return 1.0
    return min(1.0, NUM_LABELS * (count - matches) / ((NUM_LABELS - 1) * count))


def label_log_likelihood(matches: int, count: int, eps: float) -> float:
    """``m ln(1 - (K - 1) ε / K) + k ln(ε / K)`` for m matches and k mismatches."""
    k = count - matches
    hit = 1.0 - (NUM_LABELS - 1) * eps / NUM_LABELS
    total = 0.0
    if matches:
        total += matches * (np.log(hit) if hit > 0 else -np.inf)
    if k:
        total += k * (np.log(eps / NUM_LABELS) if eps > 0 else -np.inf)
    return float(total)
