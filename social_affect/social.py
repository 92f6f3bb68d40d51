r"""The social channel: reading another's emotion label as evidence, and catching it.

This module is the plain, one-agent-at-a-time reference; :mod:`social_affect.population`
computes the same over a whole population at once and is tested against it.

Setting
-------
An observer searches N nodes for an object ``x`` in S states (``S = N + 1`` when the last
state is "absent"). Its own visibility likelihood, standing at node k, is

    P(o = seen | x, k) = p if x = k;  1 - p if x is another node;  0 if x is absent,

with ``p`` its detection, and ``P(o = not seen | x, k) = 1 - P(seen | x, k)``. Its
preferences give ``ln P(o | C) = log_softmax(C)`` with ``C = [preference, 0]``.

Theory of mind (cognitive empathy)
----------------------------------
Two readers explain another's label, chosen by ``tom_model``. ``"tracked"`` keeps a model
of each sender's own belief from the visits the observer saw it make, and the ones it did
not see as misses at unknown nodes (equations (4) and (5), derived in
:mod:`social_affect.tracked`), and is the default; ``"like_me"``, below, uses a
stand-in for it, the naive model, kept for comparison. For a searcher who has found the
object the stand-in is wrong by construction: its calm reads as "it did not see it", which
the tracked reader does not do (:class:`social_affect.spec.AgentSpec`'s ``tom_model``).

The like-me reader. Another agent displays a label ℓ (one of the K = 8 circumplex labels)
that it felt at node k. The observer explains ℓ by simulating the other's readout: *had* the
other seen outcome o
at k, with a belief b before it, its readout would have been

    b'(x) = b(x) P(o | x, k) / P(o | k, b),     P(o | k, b) = sum_x b(x) P(o | x, k),
    U = ln P(o | C),   EU = sum_o' P(o' | k, b) ln P(o' | C),   V = U - EU,
    A = 2 H(b') / ln S - 1,

and its label ℓ̂(o, k) the sector of ``atan2(A, V)``. The observer uses its *own* detection,
C and S for the other, and a stand-in for the other's belief: ``b`` is the observer's own
prior at this step (its previous posterior, D at t = 0) with ``tom_standin = "self"``, or D
with ``"prior"``. The same b serves every label seen that step and is taken before any of
this step's evidence. (When the stand-in gives an outcome probability 0, ``P(o | k, b) = 0``,
the simulated other keeps ``b' = b``; only states with ``b(x) = 0`` then use that label, and
the observer's own prior is 0 there too, so the convention never moves a posterior.)

Displays are honest but imperfectly read: with probability ``1 - ε`` the other shows ℓ̂ and
with probability ε a uniform label. Marginalising the outcome the other saw,

    P(ℓ | x, k) = sum_o P(o | x, k) [(1 - ε) 1(ℓ = ℓ̂(o, k)) + ε / K].        (1)

Since ``P(o | x, k)`` depends on x only through "x = k", "x another node" or "absent", so does
(1): it takes three values per seen label. Before any evidence, the observer's predicted
probability of the label it is shown (its empathic accuracy signal) is

    P(ℓ | k) = sum_x b(x) P(ℓ | x, k).                                          (2)

Treating labels as independent given x, Bayes' rule multiplies them in with the likelihood
of the observer's own outcome ``o_t`` at its own node ``n_t``:

    q(x) ∝ prior(x) P(o_t | x, n_t) prod_{seen (ℓ, k)} P(ℓ | x, k).             (3)

Numerically, (3) is a sum of logs shifted by its largest value over the states the own
outcome allows (many labels can put "absent" hundreds of nats up for an agent that sees the
object), and since every ``P(ℓ | x, k) >= ε / K > 0`` no state the own outcome allows is
left at 0: one that falls past float64's range is held at its smallest normal number, so a
later observation there stays possible, as in exact arithmetic. A remembered D that float64
would hold at 0 somewhere is refused at detection 1 when the agent is made
(:meth:`social_affect.spec.AgentSpec.prior_underflows`).

This posterior is the one the observer carries on and plans with (``q_object``, entropy,
arousal, planning). Utility, expected utility and so the observer's own valence are
unchanged: they concern its own outcome under its own prior.

Limits of the like-me reader, as such: the labels are treated as independent given x, so a
fact shared by several senders (or repeated by one over several steps) is counted each time
it is shown (the tracked reader shares one outcome among the senders at a node); planning
keeps to the observer's own modalities (it does not value the information others' labels
will bring); the other's own contagion and display policy are not modelled (a ``random``
displayer is read as an honest one, and averages out only through ε).

Contagion (affective empathy)
-----------------------------
With weight λ in [0, 1] the felt point is ``(1 - λ) own + λ seen``, where ``own = (V, A)``
and ``seen`` points along the mean direction of one unit vector per seen sender, at its
label's sector centre, scaled to the agent's own intensity ``r = hypot(V, A)``:

    m = (1 / n) sum_j (cos c_j, sin c_j),    seen = r m / |m|.

If nobody is seen, or the mean resultant ``|m| < 1e-12`` (the directions cancel), there is no
pull: the felt point is the own point. Beliefs are untouched; the felt label is what the
agent shows. The sum is taken over label counts with the centres' exact unit vectors, so
both implementations give the same bits; a mean direction that falls exactly on a sector
edge (happy and excited seen once each: 22.5 degrees) is labelled as its rounding falls.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from . import emotion
from .emotion import LABELS
from .inference import check_prior
from .model import GenerativeModel, visibility_likelihood
from .planning import action_marginals, best_control, mean_policy_efe, select_from_draw
from .precision import affective_charge, next_beta
from .scenarios import search_model
from .spec import AgentSpec
from .validation import require_int
from .worlds import World

NUM_LABELS = len(LABELS)
NO_PULL_RESULTANT = 1e-12
_HALF = float(np.sqrt(0.5))
# (cos c, sin c) of each label centre c = 0, 45, ..., 315 degrees, written exactly (cos 90
# degrees is 0, not 6e-17): a mean of seen directions that cancels then cancels exactly
LABEL_UNIT_VECTORS: np.ndarray = np.array(
    [[1.0, 0.0], [_HALF, _HALF], [0.0, 1.0], [-_HALF, _HALF],
     [-1.0, 0.0], [-_HALF, -_HALF], [0.0, -1.0], [_HALF, -_HALF]]
)  # fmt: skip
LABEL_UNIT_VECTORS.setflags(write=False)


# |precision| up to this keeps every state of a remembered D positive in float64 (exp(-745)
# is the last to round above 0), with room for 1e19 states in the normalisation
def _num_nodes(agent: AgentSpec, num_states: int) -> int:
    return num_states - int(agent.prior.absent_state)


def outcome_likelihood(agent: AgentSpec, num_states: int, node: int) -> np.ndarray:
    """``P(o | x, k)`` for an agent at node k, shape (2, S) (row 0 seen, 1 not seen)."""
    n = _num_nodes(agent, num_states)
    require_int("node", node, 0, n - 1)
    return visibility_likelihood(n, agent.detection, agent.prior.absent_state)[:, node, :]


def predicted_label(agent: AgentSpec, standin: np.ndarray, node: int, outcome: int) -> int:
    """ℓ̂(o, k): the label the observer predicts for another who saw ``outcome`` at ``node``.

    Parameters
    ----------
    agent : AgentSpec
        The observer's (its detection, C and S stand in for the other's).
    standin : np.ndarray, shape (S,)
        b, the stand-in for the other's belief before the outcome.
    node : int
        k, where the label was felt.
    outcome : int
        o: 0 seen, 1 not seen.

    Returns
    -------
    int
        Index into :data:`social_affect.emotion.LABELS`.
    """
    likelihood = outcome_likelihood(agent, standin.size, node)
    p_outcome = standin @ likelihood.T  # P(o' | k, b), shape (2,)
    evidence = p_outcome[outcome]
    after = standin * likelihood[outcome] / evidence if evidence > 0 else standin
    log_c = agent.log_c
    valence = log_c[outcome] - p_outcome @ log_c
    arousal = emotion.arousal(emotion.entropy(after), standin.size)
    _, angle = emotion.polar(valence, arousal)
    return int(emotion.label_index(angle))


def tom_label_likelihood(
    agent: AgentSpec, standin: np.ndarray, label: int, node: int
) -> np.ndarray:
    """``P(ℓ | x, k)`` of equation (1) for every object state x, shape (S,)."""
    require_int("label", label, 0, NUM_LABELS - 1)
    likelihood = outcome_likelihood(agent, standin.size, node)
    eps = agent.tom_noise
    total = np.zeros(standin.size)
    for outcome in (0, 1):
        shown = predicted_label(agent, standin, node, outcome)
        total += likelihood[outcome] * ((1.0 - eps) * (label == shown) + eps / NUM_LABELS)
    return total


def empathic_accuracy(standin: np.ndarray, label_likelihood: np.ndarray) -> float:
    """``P(ℓ | k) = sum_x b(x) P(ℓ | x, k)``, equation (2)."""
    return float(standin @ label_likelihood)


def contagion_point(
    valence: float, arousal: float, seen_labels: Sequence[int], weight: float
) -> tuple[float, float]:
    """The felt point ``(1 - λ) own + λ seen`` (no pull when nobody or no direction is seen).

    Parameters
    ----------
    valence, arousal : float
        The agent's own point.
    seen_labels : sequence of int
        One label index per seen sender.
    weight : float
        λ in [0, 1].
    """
    if len(seen_labels) == 0:
        return float(valence), float(arousal)
    counts = np.bincount(np.asarray(seen_labels, dtype=np.int64), minlength=NUM_LABELS)
    mean_cos = float((counts * LABEL_UNIT_VECTORS[:, 0]).sum()) / counts.sum()
    mean_sin = float((counts * LABEL_UNIT_VECTORS[:, 1]).sum()) / counts.sum()
    resultant = float(np.hypot(mean_cos, mean_sin))
    if resultant < NO_PULL_RESULTANT:
        return float(valence), float(arousal)
    scale = float(np.hypot(valence, arousal)) / resultant
    return (
        float((1.0 - weight) * valence + weight * (scale * mean_cos)),
        float((1.0 - weight) * arousal + weight * (scale * mean_sin)),
    )


@dataclass(frozen=True)
class SocialStep:
    """What one agent's step produced (the reference for a row of a population step)."""

    q_object: np.ndarray
    utility: float
    expected_utility: float
    own_valence: float
    own_arousal: float
    entropy: float
    valence: float
    arousal: float
    radius: float
    angle_deg: float
    label: int
    marginal: np.ndarray
    action: int
    seen_label_prob: np.ndarray
    # affective precision (social_affect.precision)
    gamma: float = float("nan")
    beta: float = float("nan")
    affective_charge: float = float("nan")


def _times_exp(weights: np.ndarray, log_factor: np.ndarray) -> np.ndarray:
    """``weights * exp(log_factor)`` up to a constant, in log space (equation (3)).

    The shift is the largest ``ln weights + log_factor`` over the states the weights allow
    (> 0), so neither a long product of small likelihoods (hundreds of labels at small ε)
    nor a large factor at a state the own outcome ruled out empties every state.
    """
    allowed = weights > 0
    if not allowed.any():
        return weights
    logs = np.full(weights.size, -np.inf)
    logs[allowed] = np.log(weights[allowed]) + log_factor[allowed]
    return np.exp(logs - logs[allowed].max())


def _tracked_evidence(
    agent: AgentSpec,
    D: np.ndarray,
    prior: np.ndarray,
    seen_labels: Sequence[int],
    seen_nodes: Sequence[int],
    seen_senders: Sequence[int] | None,
    state: tuple,
) -> tuple[np.ndarray, np.ndarray]:
    """The log factor of equation (4) over this step's labels, and each one's accuracy."""
    from .tracked import FINDER_LEAVES, tracked_log_likelihood  # tracked builds on this one

    if seen_senders is None or len(seen_senders) != len(seen_labels):
        raise ValueError("the tracked reader needs seen_senders, parallel to seen_labels")
    visits, unseen, finder_leaves, unknown = state
    readings = list(zip(seen_senders, seen_nodes, seen_labels, strict=True))
    eta = FINDER_LEAVES if finder_leaves is None else finder_leaves
    log_labels, per_label, _ = tracked_log_likelihood(
        agent, D, visits or {}, readings, unseen, eta, unknown
    )
    return log_labels, per_label @ prior


def reference_step(
    world: World,
    agent: AgentSpec,
    prior: np.ndarray,
    node: int,
    visible: bool,
    seen_labels: Sequence[int],
    seen_nodes: Sequence[int],
    draw: float,
    planner: str = "auto",
    seen_senders: Sequence[int] | None = None,
    visits: Mapping[int, Mapping[int, int]] | None = None,
    unseen: Mapping[int, int] | None = None,
    finder_leaves: float | None = None,
    unknown: Mapping[int, int] | None = None,
    beta: float | None = None,
) -> SocialStep:
    """One agent's step with the social channel, plainly: equations (1)-(3), then contagion.

    With ``tom_model = "tracked"`` the labels are read with equation (4) of
    :mod:`social_affect.tracked` in place of (1) and the product of (3).

    Parameters
    ----------
    world : World
    agent : AgentSpec
    prior : np.ndarray, shape (S,)
        The belief over the object before this step (D at t = 0).
    node : int
        Where the agent is.
    visible : bool
        Whether it sees the object.
    seen_labels, seen_nodes : sequence of int
        The labels it sees from others and the node where each was felt (parallel).
    draw : float
        The uniform draw in [0, 1) for stochastic selection.
    planner : str
        Passed to :func:`social_affect.planning.action_marginals`.
    seen_senders : sequence of int, optional
        Who showed each seen label (parallel to ``seen_labels``); the tracked reader needs it.
    visits : mapping, optional
        The tracked reader's record before this step, ``{sender: {node: visits seen}}``
        (default: none yet); :func:`social_affect.tracked.record_visits` gives the next one.
    unseen : mapping, optional
        ``{sender: g}``, the steps since the observer last saw each sender
        (:func:`social_affect.tracked.unseen_steps`; default 0).
    finder_leaves : float, optional
        The tracked reader's η, its model of a finder's moves (default
        :data:`social_affect.tracked.FINDER_LEAVES`, as the population step uses; 1: the
        labels alone, where :mod:`social_affect.tracked` claims exactness).
    unknown : mapping, optional
        ``{sender: u}``, each sender's visits the observer did not see
        (:func:`social_affect.tracked.unknown_visits`; default 0).
    beta : float, optional
        ``1 / gamma`` carried from the last step (default ``1 / agent.gamma``); the step's
        ``beta`` is the next one (:mod:`social_affect.precision`).
    """
    model = search_model(world, agent)
    prior = check_prior(model, (np.eye(world.num_nodes)[node], prior))[1]
    if len(seen_labels) != len(seen_nodes):
        raise ValueError("seen_labels and seen_nodes must be parallel (the same length)")
    outcome = 0 if visible else 1
    standin = prior if agent.tom_standin == "self" else model.D[1]
    posterior = prior * outcome_likelihood(agent, prior.size, node)[outcome]
    probabilities = np.full(len(seen_labels), np.nan)
    allowed = posterior > 0
    if agent.tom and len(seen_labels) and agent.tom_model == "tracked":
        log_labels, probabilities = _tracked_evidence(
            agent, model.D[1], prior, seen_labels, seen_nodes, seen_senders,
            (visits, unseen, finder_leaves, unknown),
        )  # fmt: skip
        posterior = _times_exp(posterior, log_labels)
    elif agent.tom and len(seen_labels):
        log_labels = np.zeros(prior.size)
        for j, (label, k) in enumerate(zip(seen_labels, seen_nodes, strict=True)):
            likelihood = tom_label_likelihood(agent, standin, int(label), int(k))
            probabilities[j] = empathic_accuracy(standin, likelihood)
            log_labels += np.log(likelihood)  # > 0: every P(ℓ | x, k) >= ε / K
        posterior = _times_exp(posterior, log_labels)
    evidence = posterior.sum()
    if not evidence > 0:
        raise ValueError(f"observation at node {node} has zero probability under the prior")
    posterior = posterior / evidence
    if agent.tom and len(seen_labels):
        # labels never rule a state out: one they put past float64's range is held at its
        # smallest normal number, as the batched step holds it (population.tom.keep_support)
        posterior[allowed & (posterior == 0)] = np.finfo(float).tiny
    utility, expected_utility, h = _own_affect(agent, prior, posterior, node, outcome)
    own_valence = utility - expected_utility
    own_arousal = float(emotion.arousal(h, prior.size))
    valence, arousal = contagion_point(own_valence, own_arousal, seen_labels, agent.contagion)
    radius, angle = emotion.polar(valence, arousal)
    qs = (np.eye(world.num_nodes)[node], posterior)
    beta = 1.0 / agent.gamma if beta is None else float(beta)
    gamma, beta, charge = _reference_precision(model, agent, (qs[0], prior), qs, valence, beta)
    marginal = action_marginals(model, qs, agent.horizon, gamma, method=planner)[0]
    if agent.selection == "deterministic":
        action = best_control(marginal)
    else:
        action = select_from_draw(marginal, agent.alpha, draw)
    return SocialStep(
        q_object=posterior,
        utility=utility,
        expected_utility=expected_utility,
        own_valence=own_valence,
        own_arousal=own_arousal,
        entropy=h,
        valence=valence,
        arousal=arousal,
        radius=float(radius),
        angle_deg=float(angle),
        label=int(emotion.label_index(angle)),
        marginal=marginal,
        action=action,
        seen_label_prob=probabilities,
        gamma=gamma,
        beta=beta,
        affective_charge=charge,
    )


def _own_affect(
    agent: AgentSpec, prior: np.ndarray, posterior: np.ndarray, node: int, outcome: int
) -> tuple[float, float, float]:
    """(U, EU, H): the utility of the own outcome, its expectation under the prior, and the
    posterior's entropy, the paper's readout before contagion."""
    log_c = agent.log_c
    p_visible = prior @ outcome_likelihood(agent, prior.size, node)[0]
    expected_utility = float(p_visible * log_c[0] + (1.0 - p_visible) * log_c[1])
    return float(log_c[outcome]), expected_utility, float(emotion.entropy(posterior))


def _reference_precision(
    model: GenerativeModel,
    agent: AgentSpec,
    before: tuple[np.ndarray, np.ndarray],
    after: tuple[np.ndarray, np.ndarray],
    valence: float,
    beta: float,
) -> tuple[float, float, float]:
    """(gamma of this step's plan, next beta, AC) for one agent (:mod:`social_affect.precision`).

    ``before`` and ``after`` are the beliefs (location, object) before this step's outcome
    and after all of its evidence; ``q_pi · G`` of each comes from the model itself
    (:func:`social_affect.planning.mean_policy_efe`).
    """
    if agent.precision == "fixed":
        return agent.gamma, beta, float("nan")
    charge = float("nan")
    drive = valence
    if agent.precision == "affective_charge":
        old_gamma = 1.0 / beta
        charge = float(
            affective_charge(
                mean_policy_efe(model, before, agent.horizon, old_gamma),
                mean_policy_efe(model, after, agent.horizon, old_gamma),
            )
        )
        drive = charge
    beta = float(
        next_beta(
            beta,
            drive,
            agent.precision_rate,
            agent.gamma_min,
            agent.gamma_max,
            agent.precision_anchor,
            1.0 / agent.gamma,
        )
    )
    return float(np.clip(1.0 / beta, agent.gamma_min, agent.gamma_max)), beta, charge
