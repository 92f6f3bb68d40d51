r"""The tracked reader (``tom_model = "tracked"``): reading a label against a model of the
sender's own belief, one observer at a time (the plain reference).

:mod:`social_affect.social` gives the setting and equation (1) of the like-me reader, which
explains another's label with a stand-in for its belief (the observer's own, or D). For a
searcher who has found the object that stand-in is wrong by construction: the like-me reader
reads a finder's calm as "it did not see it". The tracked reader instead keeps, for every
other agent j it has seen, a model of j's belief under each hypothesis x of where the object
is. :mod:`social_affect.population.tracked` computes the same for a whole population.

The model of j (level 1)
------------------------
j is a searcher with the observer's D, detection p and preference C (as in (1)), which
updates only on its own outcomes: it is not modelled as reading others. The observer keeps
the *visits* of j it saw: ``c_v``, how many labels of j it saw felt at node v (the visit
record, V the nodes with ``c_v > 0``), updated after every step.

Under hypothesis x, j's past outcome at each visit is the one x implies: seen iff v = x (the
world is noiseless: visible iff on the object). j's belief before its current visit is then

    b_j^x(y) ∝ D(y) prod_v P(o_v(x) | y, v)^{c_v},     o_v(x) = seen iff v = x,

with P the agents' *model* likelihood (detection p). For a static object it depends on x
only through which visited node x is, if any: with ``ρ = (1 - p) / p`` and
``w(y) = D(y) ρ^{c_y}`` (``c_y = 0`` off V),

* x not in V (an unvisited node, or "absent"): ``b(y) ∝ w(y)`` at present y, ``D(absent)``;
* x = u in V: ``b(u) ∝ D(u)``, ``b(y) ∝ ρ^{c_u} w(y)`` at other present y, 0 at "absent",

so a tracked agent has at most |V| + 1 distinct beliefs, not S.

A label j showed was felt after its outcome o at node k, the current visit, whose outcome
is marginalised as in (1) with the observer's model ``P(o | x, k)``. The predicted label
``ℓ̂_j(x, o)`` is the readout of b_j^x after o at k (valence from U and EU under b_j^x,
arousal from the entropy of the updated belief: exactly
:func:`social_affect.social.predicted_label` with b_j^x as the stand-in). The senders whose
labels the observer sees in one step felt them at the same moment, and the world shows
everyone at k the same thing, so their current outcome at k is one shared event, and only
their displays are read independently (each with its own ε):

    P({ℓ_j} | x, k) = sum_o P(o | x, k) prod_{j at k} [(1 - ε) 1(ℓ_j = ℓ̂_j(x, o)) + ε / K].  (4)

Out of sight
------------
The observer does not know where j went while it could not see it, but it knows how many
outcomes j felt: one a step, from step 0. At step t the label read was felt at t - 1, so j
felt ``t - 1`` outcomes before it, of which the record holds ``sum_v c_v``; the other

    u = t - 1 - sum_v c_v                                                          (5)

are j's *unknown visits*. The record treats each as a visit at a node the observer does not
know, drawn uniformly from the N nodes (the observer's prior over where j went: it has no
model of j's unseen moves), with the outcome a miss (the chance that a uniform visit lands on x
and j sees it there, at most 1/N a visit, is left out).
The likelihood of such a miss, summed over the node, is

    P(miss somewhere | y) = sum_v P(miss | y, v) / N = ((1 - p) + (N - 1) p) / N = μ

at every present y (p off its node, 1 - p on it) and 1 at "absent", so u unknown visits
multiply j's present states by ``μ^u`` (:func:`unknown_miss`) and leave the rest of b_j^x as
above. Under x = k or x = u in V, b_j^x holds no "absent" and ``μ^u`` cancels; it moves only
the class x not in V, where j grows surer of "absent" with every look it made, as the
sender of :mod:`tests.tom_exact` does. (This is the belief of a j that knew it missed but
not where; the true j knows where, so its belief over the present nodes is sharper than
this one. A mean over the N^u placements is exact in this model and too costly.) With j seen
at every step, u = 0 and the rule does nothing. :mod:`social_affect.tracked_paths` replaces
(5) and the dwell below by a forward filter over j's unseen path (where it can have been,
and how often it looked at x); it is a reference only, not yet in the population step.

Beyond that, one exception where it matters most: a searcher that has found the object
stays on it. So under x = k only, j may have sat
at k for any d = 0..g of the g steps since the observer last saw it (a sender never seen
counts from step 0), and the display term at x = k is averaged over d, uniformly (each d is
the record with d more visits at k). Under every other x, j is taken to have just arrived.
A finder seen calm at the object after a gap is so read as "it has been seeing it here",
which is what the like-me reader gets wrong. With j seen at every step, g = 0 and the rule
does nothing.

A finder stays
--------------
Labels alone leave one misreading: under x = u, for u a node j visited earlier, j saw the
object at u, so its belief is sure of u and a miss elsewhere is calm. A searcher calm for
any reason (its own reading of others, say) would then be read as a finder of some node it
passed, and readers reading readers would chase those nodes. But a searcher who has seen
the object, preferring to see it, stays on it; that j is seen at k, away from u, is itself
evidence against x = u. The tracked reader takes the simplest action model for it: each
step j is seen at k with u in its record, x = u (u != k) gets a factor ``η =``
:data:`FINDER_LEAVES` = 0.05, in (4) as a factor of j's display term under both outcomes,
and the dwell of "Out of sight" above. This action model is an assumption, not derived
from j's planner (a planner sure of u and preferring to see the object leaves u rarely,
which η stands for): it is not part of the model the exactness claims below are made in.
``finder_leaves = 1`` in the reference functions drops it (no η, no dwell) and reads the
labels alone.

Posterior
---------
The posterior is (3) with (4) in place of the product of (1): one factor per node where
labels were felt this step,

    q(x) ∝ prior(x) P(o_t | x, n_t) prod_k P({ℓ_j} | x, k),

computed in log space over the states the own outcome allows, support kept, as in (3). A
label's empathic accuracy is its own marginal, ``sum_x prior(x) sum_o P(o | x, k)
[(1 - ε) 1(ℓ = ℓ̂_j(x, o)) + ε / K]``. After the step, each seen label adds one visit to its
sender's record (``c_k += 1``).

Evidence counted once
---------------------
* A label the model of j predicts whatever x is (the same ``ℓ̂_j`` under every x and
  outcome) makes (4) flat in x: it moves nothing. A finder that stays on the object shows the
  label its tracked belief under x = k predicts, and the likelihood ratio is that of one more
  look, as the observer's own repeated looks count.
* Several senders seen at one node in one step share one outcome: five who all missed the
  object at k and all show the same label give at most ``P(o | x, k)`` of evidence about
  "x = k" (about one miss, (1 - p) / p, for ε small), not its fifth power, while the like-me
  reader multiplies five factors of (1). The tests build this case by hand.
* What is *not* merged: the same sender's visits in different steps are separate looks (its
  model outcome is drawn anew each step, as the observer's own), and senders at k in
  different steps are separate looks too.

What is exact, what is approximate
----------------------------------
Against the observer's generative model (x from its prior; every visit's outcome drawn with
detection p; labels the readout of j's own-outcome belief, shown with ε noise; j's path
given, its moves carrying no evidence about x), the posterior is a sum over j's outcome
sequences. At ``finder_leaves = 1`` (the labels alone) the tracked reader is exact:

* at detection p = 1 for any run in which the observer saw j at every step (then every
  outcome is the one x implies, (4) sums over nothing that differs, and g = 0), j not
  reading others (no ToM, no contagion); tests/test_tom_exact.py checks this against an
  enumeration of j's outcome sequences to 1e-9;
* for any p on the first step the observer sees j (its belief is D and (4) is then (1) with
  the stand-in D, for senders at different nodes).

With the population's η < 1 it is exact in neither case: η and the dwell are a model of the
finder's moves (finders stay), while the moves in the model above carry no evidence, so at
p = 1 the two differ wherever a sender is seen away from a node it visited. What that costs
against senders who move whatever they saw is printed by ``benchmarks/tom_exact.py``.

It approximates: at p < 1 past outcomes are taken as x implies, not summed over (the
sequences in which j's detection failed earlier are dropped, each of weight ``1 - p`` or
less); the shared outcome of (4) is a modelling choice (the exact sum over independent
per-sender outcomes multiplies the labels' evidence); and when j is out of sight, its
unseen visits are the u misses at unknown nodes of (5), beyond the dwell at k above (the
uniform node and the uniform dwell are choices, not j's action model;
``benchmarks/tom_exact.py`` prints what they cost against the exact sum over j's unseen
path). j is level 1: a sender whose feelings come from reading others (its own ToM or
contagion) is read as if they came from its own outcomes. The tracked reader ignores
``tom_standin``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .social import NUM_LABELS, outcome_likelihood, predicted_label
from .spec import AgentSpec
from .validation import require_int

FINDER_LEAVES = 0.05
"""η: the chance, per step, that a searcher who has seen the object at u is seen elsewhere."""

Visits = Mapping[int, Mapping[int, int]]
"""An observer's tracked state: sender → {node: visits seen there} (before this step)."""


def unknown_miss(agent: AgentSpec, num_nodes: int) -> float:
    """μ: a miss at a node drawn uniformly from the N nodes, ``((1 - p) + (N - 1) p) / N``, at
    every present state relative to "absent" (see "Out of sight")."""
    p = agent.detection
    return ((1.0 - p) + (num_nodes - 1) * p) / num_nodes


def tracked_belief(
    agent: AgentSpec, D: np.ndarray, counts: Mapping[int, int], x: int, unknown: int = 0
) -> np.ndarray:
    """b_j^x: j's belief before its current visit, under hypothesis x, shape (S,).

    Parameters
    ----------
    agent : AgentSpec
        The observer (its detection stands in for j's).
    D : np.ndarray, shape (S,)
        The common prior.
    counts : mapping of int to int
        j's visit record ``{v: c_v}`` (visits before the current one).
    x : int
        The hypothesis, an object state 0..S-1.
    unknown : int
        u, j's visits the observer did not see (:func:`unknown_visits`): each one a miss at
        a node unknown to the observer, ``μ^u`` (:func:`unknown_miss`) on the present states.
    """
    require_int("x", x, 0, D.size - 1)
    require_int("unknown", unknown, 0)
    with np.errstate(divide="ignore"):
        log_b = np.log(D)
        for v, c in counts.items():
            outcome = 0 if v == x else 1
            log_b = log_b + c * np.log(outcome_likelihood(agent, D.size, int(v))[outcome])
    if unknown and agent.prior.absent_state:
        num_nodes = D.size - 1
        log_b[:num_nodes] += unknown * np.log(unknown_miss(agent, num_nodes))
    top = log_b.max()
    b = np.exp(log_b - top)
    return b / b.sum()


def _display(agent: AgentSpec, label: int, shown: int) -> float:
    """``(1 - ε) 1(ℓ = ℓ̂) + ε / K``."""
    eps = agent.tom_noise
    return (1.0 - eps) * (label == shown) + eps / NUM_LABELS


def sender_terms(
    agent: AgentSpec,
    D: np.ndarray,
    counts: Mapping[int, int],
    label: int,
    node: int,
    unseen: int = 0,
    finder_leaves: float = FINDER_LEAVES,
    unknown: int = 0,
) -> np.ndarray:
    """``(1 - ε) 1(ℓ = ℓ̂_j(x, o)) + ε / K`` for every (o, x), shape (2, S) (o: seen, not),
    times η at every x in j's record other than k (``finder_leaves``; 1 leaves it out).

    At x = k (``node``) the term is averaged over the dwell d = 0..``unseen``: j's record
    with d more visits at k (the unseen steps it may have spent there, having found it).
    Both the dwell and η are the finder's action model; ``finder_leaves = 1`` drops both
    (the labels alone, the setting of the exactness claims). ``unknown`` is u of
    :func:`tracked_belief` (it matters only where j's belief keeps "absent": the dwell adds
    sightings at k, so it leaves u as it is).
    """
    require_int("label", label, 0, NUM_LABELS - 1)
    require_int("unseen", unseen, 0)
    if not 0.0 < finder_leaves <= 1.0:
        raise ValueError(f"finder_leaves (η) must be in (0, 1], got {finder_leaves}")
    terms = np.empty((2, D.size))
    for x in range(D.size):
        # the dwell is the same action model as η: at η = 1 a finder moves like anyone
        dwells = range(unseen + 1) if x == node and finder_leaves < 1.0 else (0,)
        total = np.zeros(2)
        for d in dwells:
            record = dict(counts)
            if d:
                record[node] = record.get(node, 0) + d
            belief = tracked_belief(agent, D, record, x, unknown)
            for outcome in (0, 1):
                total[outcome] += _display(
                    agent, label, predicted_label(agent, belief, node, outcome)
                )
        terms[:, x] = total / len(dwells)
        if x != node and counts.get(x, 0) > 0:
            terms[:, x] *= finder_leaves  # j saw it at x, and is seen at k all the same
    return terms


def tracked_log_likelihood(
    agent: AgentSpec,
    D: np.ndarray,
    visits: Visits,
    readings: Sequence[tuple[int, int, int]],
    unseen: Mapping[int, int] | None = None,
    finder_leaves: float = FINDER_LEAVES,
    unknown: Mapping[int, int] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``ln prod_k P({ℓ_j} | x, k)`` of one step's labels, equation (4), and each label's
    likelihood and empathic-accuracy ingredients.

    Parameters
    ----------
    agent : AgentSpec
    D : np.ndarray, shape (S,)
    visits : Visits
        The record before this step.
    readings : sequence of (sender, node, label)
        The labels seen this step (one per sender) and where each was felt.
    unseen : mapping of int to int, optional
        Each sender's g, the steps since the observer last saw it (default: 0 for all;
        :func:`unseen_steps`).
    finder_leaves : float
        η (1: labels alone, no action model).
    unknown : mapping of int to int, optional
        Each sender's u, its visits the observer did not see (default: 0 for all;
        :func:`unknown_visits`).

    Returns
    -------
    log_factor : np.ndarray, shape (S,)
        The log of the product over nodes of (4).
    per_label : np.ndarray, shape (m, S)
        Each label's own ``P(ℓ | x, k)`` (for its empathic accuracy).
    nodes : np.ndarray, shape (m,)
    """
    S = D.size
    senders = [int(j) for j, _, _ in readings]
    if len(set(senders)) != len(senders):
        raise ValueError(f"one label per sender per step, got senders {senders}")
    log_factor = np.zeros(S)
    per_label = np.empty((len(readings), S))
    by_node: dict[int, list[np.ndarray]] = {}
    for e, (j, k, label) in enumerate(readings):
        gap = 0 if unseen is None else int(unseen.get(int(j), 0))
        record = visits.get(int(j), {})
        u = 0 if unknown is None else int(unknown.get(int(j), 0))
        terms = sender_terms(agent, D, record, int(label), int(k), gap, finder_leaves, u)
        likelihood = outcome_likelihood(agent, S, int(k))
        per_label[e] = (likelihood * terms).sum(axis=0)
        by_node.setdefault(int(k), []).append(terms)
    for k, terms in by_node.items():
        likelihood = outcome_likelihood(agent, S, k)
        with np.errstate(divide="ignore"):
            logs = np.log(likelihood) + np.sum([np.log(t) for t in terms], axis=0)
        log_factor += np.logaddexp(logs[0], logs[1])
    return log_factor, per_label, np.array([k for _, k, _ in readings], dtype=np.int64)


def unseen_steps(last: Mapping[int, int], senders: Sequence[int], t: int) -> dict[int, int]:
    """Each sender's ``g = max(0, t - last - 1)`` at step t (``last`` the step the observer
    last saw it, 0 if never: labels come from step 1 on)."""
    return {int(j): max(0, t - int(last.get(int(j), 0)) - 1) for j in senders}


def unknown_visits(visits: Visits, senders: Sequence[int], t: int) -> dict[int, int]:
    """Each sender's ``u = max(0, t - 1 - sum_v c_v)`` at step t: of the t - 1 outcomes it
    felt before the one read now (steps 0..t-2), those whose label the observer did not see."""
    return {int(j): max(0, t - 1 - sum(visits.get(int(j), {}).values())) for j in senders}


def record_visits(visits: Visits, readings: Sequence[tuple[int, int, int]]) -> dict:
    """The record after a step: one more visit at k for each (sender, k, label) seen."""
    out = {int(j): dict(c) for j, c in visits.items()}
    for j, k, _ in readings:
        counts = out.setdefault(int(j), {})
        counts[int(k)] = counts.get(int(k), 0) + 1
    return out


def tracked_posterior(
    agent: AgentSpec,
    prior: np.ndarray,
    sightings: Sequence[Sequence[tuple[int, int, int]]],
    D: np.ndarray | None = None,
    finder_leaves: float = FINDER_LEAVES,
) -> np.ndarray:
    """The tracked reader's posterior over x from labels alone, step after step.

    Parameters
    ----------
    agent : AgentSpec
        The observer (detection, preference, ε; its prior's D unless ``D`` is given).
    prior : np.ndarray, shape (S,)
        The observer's belief over x before the first step.
    sightings : sequence of steps, each a sequence of (sender, node, label)
        What the observer saw at steps 1, 2, ...: each seen sender, the node where its label
        was felt (at the step before), and the label (an index into
        :data:`social_affect.emotion.LABELS`); an empty step is a step with nobody seen.
        The visit record is built from these sightings (the visits the observer saw), a
        sender missing from a step is out of sight then, and the outcomes it felt unseen
        are its unknown visits (:func:`unknown_visits`, equation (5)).
    D : np.ndarray, shape (S,), optional
        The senders' common prior (default: the observer's D).
    finder_leaves : float
        η, the finder's action model (default :data:`FINDER_LEAVES`, as the population step
        uses); 1 reads the labels alone, the setting of the exactness claims.

    Returns
    -------
    np.ndarray, shape (S,)
        ``prior * prod_t prod_k P({ℓ_j} | x, k)`` normalised (no own outcomes).
    """
    prior = np.asarray(prior, dtype=float)
    if D is None:
        D = agent.prior.vector(prior.size - int(agent.prior.absent_state))
    visits: dict = {}
    last: dict[int, int] = {}
    log_q = np.log(prior, out=np.full(prior.size, -np.inf), where=prior > 0)
    for t, readings in enumerate(sightings, start=1):
        senders = [j for j, _, _ in readings]
        unseen = unseen_steps(last, senders, t)
        unknown = unknown_visits(visits, senders, t)
        log_factor, _, _ = tracked_log_likelihood(
            agent, D, visits, readings, unseen, finder_leaves, unknown
        )
        log_q = log_q + log_factor
        visits = record_visits(visits, readings)
        last.update({int(j): t for j, _, _ in readings})
    q = np.exp(log_q - log_q[np.isfinite(log_q)].max())
    return q / q.sum()
