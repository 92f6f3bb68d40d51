r"""The exact posterior of a theory-of-mind reader on small worlds, and readers to compare with it.

This module is ground truth for issue 14: it is written for clarity, not speed, and shares no
code with :mod:`social_affect.social` or :mod:`social_affect.population` beyond the emotion
readout itself (:mod:`social_affect.emotion`, which *defines* the labels) and the prior D
(:func:`social_affect.scenarios.search_model`). The tests (tests/test_tom_exact.py) and the
benchmark (benchmarks/tom_exact.py) import it.

The world
---------
N ≤ 6 nodes, S = N + 1 object states (the last one "absent"), 2–3 agents, T ≤ 8 steps. One
agent, the reader i, reads the others j. Every agent starts at ``start``. The object x does not
move. Under i's model (its detection p, preference, D and ε stand in for everyone's), an agent
at node k sees the object with

    P(seen | x, k) = p if x = k;  1 - p if x is another node;  0 if x is absent.

A sender j is a level-1 searcher: its belief b_t is D updated by its own outcomes only (it
does not read others), b_t(x) ∝ b_{t-1}(x) P(o_t | x, n_t), b_{-1} = D. Its readout after the
outcome o_t at n_t is ``V = ln P(o_t | C) - Σ_o P(o | n_t, b_{t-1}) ln P(o | C)``,
``A = 2 H(b_t) / ln S - 1``, the label ℓ̂_t the sector of atan2(A, V). It shows ℓ̂_t with its
step-t move with probability 1 - ε, a uniform label with probability ε, so
``P(ℓ | ℓ̂) = (1 - ε) 1(ℓ = ℓ̂) + ε / K``. The label is read by i at t + 1, with the node
where it was felt (n_t) and j's node then (n_{t+1}), if i sees j at t + 1: always with
``radius = None`` (``observe_others = "everyone"``), else when j is within ``radius`` hops of
i at t + 1. Nothing is displayed before the first move, so labels are read at t = 1..T-1.

Senders' moves: a sender moves uniformly at random over its allowed moves (its neighbours and
staying), independently of x and of its outcomes. Under that action model the path carries no
evidence about x, and where i sees j at every step the only hidden things are x and j's
outcomes. A case may instead have finders that stay (``Case.finder_leaves = η``, the
population's searchers, who stay on the object once they see it): a sender on the object's
node stays there with probability 1 - η and otherwise moves uniformly,

    P(n_{t+1} | n_t, x) = η / m + (1 - η) 1(n_{t+1} = n_t)   if n_t = x,   1 / m   otherwise,

m the number of allowed moves at n_t. Its moves are then evidence about x (staying on a node
is likelier under "it is here"), a vector over x that multiplies every path's weight, and the
sums below carry it. This is the move model of :mod:`social_affect.tracked_paths` at the
same η, so that reader is exact in these cases where it is at η = 1 (every step seen,
detection 1). (For senders who plan, their moves also reveal their beliefs; neither the exact
reference nor the readers use that.) With gaps, j's unseen nodes are marginalised under the
same uniform move model, constrained by what i saw: the felt node of each label read, j's
node when seen, and "not within radius" when not seen. This is the generating process of
:func:`random_case`, so the reference is exact for the cases it draws.

The exact posterior
-------------------
Given x the senders are independent (their outcomes are independent draws, their moves
independent of x), so

    P(x | everything i saw) ∝ D(x) Π_t P(o^i_t | x, n^i_t) Π_j E_j(x),
    E_j(x) = Σ_paths P(path) Σ_{o_0..o_{T-2}} Π_t P(o_t | x, n_t) Π_{t read} P(ℓ_t | ℓ̂_t(o_0..o_t)).

:func:`exact_posterior_plain` computes this literally: every path consistent with what i saw,
every one of the 2^(T-1) outcome sequences, the readout replayed along each. (The outcome at
T - 1 would only be read at T; summing over it gives 1.) :func:`exact_posterior` computes the
same sum forwards, merging branches that are in the same state: since the object is static,
j's belief after t outcomes is D times Π_k P(seen | x, k)^{s_k} P(not | x, k)^{m_k} for its
counts s_k, m_k of sightings and misses at each node k, so (node, counts) is a sufficient
state for everything after t, and branches with equal (node, counts) add their weights. Its
beliefs are recomputed from the counts in one fixed order (bits can differ from the plain
sequential update by rounding, which changes a label only at an exact sector edge). The two
agree to 1e-12 in the tests.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from social_affect import emotion
from social_affect.emotion import LABELS
from social_affect.scenarios import search_model
from social_affect.social import reference_step
from social_affect.spec import AgentSpec, Prior
from social_affect.tracked import record_visits, unknown_visits, unseen_steps
from social_affect.tracked_paths import path_posterior
from social_affect.worlds import World, random_world

NUM_LABELS = len(LABELS)
SEEN, MISSED = 0, 1  # outcome indices, as everywhere in the project


# --------------------------------------------------------------------------------------------
# The model, written out
# --------------------------------------------------------------------------------------------


def seen_probability(agent: AgentSpec, num_states: int, node: int) -> np.ndarray:
    """``P(seen | x, node)`` for every object state x, shape (S,): p, 1 - p, 0 (absent)."""
    num_nodes = num_states - 1
    probability = np.full(num_states, 1.0 - agent.detection)
    probability[node] = agent.detection
    probability[num_nodes] = 0.0  # absent: never seen
    return probability


def outcome_probability(agent: AgentSpec, num_states: int, node: int, outcome: int) -> np.ndarray:
    """``P(o | x, node)`` for every x, shape (S,)."""
    seen = seen_probability(agent, num_states, node)
    return seen if outcome == SEEN else 1.0 - seen


def readout(
    agent: AgentSpec, belief: np.ndarray, node: int, outcome: int
) -> tuple[int, np.ndarray]:
    """The label a level-1 searcher with ``belief`` feels after ``outcome`` at ``node``.

    Returns
    -------
    label : int
        ℓ̂, index into LABELS.
    after : np.ndarray, shape (S,)
        Its belief after the outcome (``belief`` itself if the outcome had probability 0).
    """
    likelihood = outcome_probability(agent, belief.size, node, outcome)
    p_seen = float(belief @ seen_probability(agent, belief.size, node))
    p_outcome = p_seen if outcome == SEEN else 1.0 - p_seen
    after = belief * likelihood / p_outcome if p_outcome > 0 else belief
    log_c = agent.log_c
    valence = log_c[outcome] - (p_seen * log_c[SEEN] + (1.0 - p_seen) * log_c[MISSED])
    arousal = emotion.arousal(emotion.entropy(after), belief.size)
    _, angle = emotion.polar(valence, arousal)
    return int(emotion.label_index(angle)), after


def shown_probability(agent: AgentSpec, label: int, predicted: int) -> float:
    """``P(ℓ | ℓ̂) = (1 - ε) 1(ℓ = ℓ̂) + ε / K``."""
    return (1.0 - agent.tom_noise) * (label == predicted) + agent.tom_noise / NUM_LABELS


def allowed_moves(world: World, node: int) -> list[int]:
    """Where an agent at ``node`` may be next: its neighbours and the node itself, sorted."""
    return sorted([node, *world.neighbours(node).tolist()])


# --------------------------------------------------------------------------------------------
# What the reader saw
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Sighting:
    """One other agent seen by the reader at step t.

    ``label`` was sent with the sender's step t - 1 move and felt at ``felt_node`` (its node
    at t - 1); ``node`` is where the sender is at t.
    """

    sender: int
    node: int
    label: int
    felt_node: int


@dataclass(frozen=True, eq=False)
class Case:
    """Everything the reader i saw, and the world it knows: the input of every reader.

    Attributes
    ----------
    world : World
    agent : AgentSpec
        The reader's settings (they stand in for the senders' too).
    start : int
        Every agent's node at t = 0.
    num_others : int
        Senders 0..num_others-1.
    radius : int or None
        None: i sees everyone at every step; else those within ``radius`` hops.
    own_nodes, own_outcomes : tuple of int, length T
        The reader's node and outcome (0 seen, 1 not seen) at each step.
    sightings : tuple of tuple of Sighting, length T
        Who it saw at each step (none at t = 0: nothing is displayed before the first move).
    finder_leaves : float or None
        The senders' action model: None, uniform moves; η in (0, 1], a sender on the
        object's node stays there with probability 1 - η (the module notes).
    """

    world: World
    agent: AgentSpec
    start: int
    num_others: int
    radius: int | None
    own_nodes: tuple[int, ...]
    own_outcomes: tuple[int, ...]
    sightings: tuple[tuple[Sighting, ...], ...]
    finder_leaves: float | None = None

    @property
    def steps(self) -> int:
        """T."""
        return len(self.own_nodes)

    @cached_property
    def prior(self) -> np.ndarray:
        """D over the object, shape (S,)."""
        return search_model(self.world, self.agent).D[1]

    @cached_property
    def distances(self) -> np.ndarray:
        """Hops between nodes, shape (N, N)."""
        return self.world.distances()

    def sighting(self, t: int, sender: int) -> Sighting | None:
        """What i saw of ``sender`` at step t, None if it did not see it."""
        for seen in self.sightings[t]:
            if seen.sender == sender:
                return seen
        return None

    def hidden_nodes(self, t: int) -> list[int]:
        """Where an unseen sender can be at t: farther than ``radius`` from the reader."""
        if self.radius is None:
            return []
        far = self.distances[self.own_nodes[t]] > self.radius
        return np.flatnonzero(far).tolist()


def move_probability(case: Case, node: int, target: int) -> float | np.ndarray:
    """``P(n_{t+1} = target | n_t = node, x)``: a float under uniform moves, else a vector
    over the object states x, shape (S,) (the module notes)."""
    uniform = 1.0 / len(allowed_moves(case.world, node))
    if case.finder_leaves is None:
        return uniform
    eta = case.finder_leaves
    probability = np.full(case.prior.size, uniform)
    probability[node] = eta * uniform + (1.0 - eta) * (target == node)
    return probability


def own_evidence(case: Case) -> np.ndarray:
    """``D(x) Π_t P(o^i_t | x, n^i_t)``, unnormalised, shape (S,)."""
    weight = case.prior.copy()
    for node, outcome in zip(case.own_nodes, case.own_outcomes, strict=True):
        weight = weight * outcome_probability(case.agent, weight.size, node, outcome)
    return weight


# --------------------------------------------------------------------------------------------
# The exact posterior: literally (every path, every outcome sequence), then forwards
# --------------------------------------------------------------------------------------------


def consistent_paths(case: Case, sender: int) -> Iterator[tuple[tuple[int, ...], float]]:
    """Every path of ``sender`` consistent with what i saw, with its probability under the
    case's move model (unnormalised over the conditioning: that constant cancels); a vector
    over x where the moves depend on it (:func:`move_probability`)."""
    candidates: list[list[int]] = [[case.start]]
    for t in range(1, case.steps):
        seen = case.sighting(t, sender)
        candidates.append([seen.node] if seen is not None else case.hidden_nodes(t))
    for path in itertools.product(*candidates):
        probability = 1.0
        for t in range(1, case.steps):
            moves = allowed_moves(case.world, path[t - 1])
            seen = case.sighting(t, sender)
            if path[t] not in moves or (seen is not None and seen.felt_node != path[t - 1]):
                probability = 0.0
                break
            probability = probability * move_probability(case, path[t - 1], path[t])
        if np.any(probability > 0):
            yield path, probability


def sequence_sum(case: Case, sender: int, path: Sequence[int]) -> np.ndarray:
    """``Σ_{o_0..o_{T-2}} Π_t P(o_t | x, n_t) Π_{t read} P(ℓ_t | ℓ̂_t)`` along a known path."""
    total = np.zeros(case.prior.size)
    for sequence in itertools.product((SEEN, MISSED), repeat=case.steps - 1):
        weight = np.ones(case.prior.size)
        belief = case.prior
        for t, outcome in enumerate(sequence):
            weight = weight * outcome_probability(case.agent, belief.size, path[t], outcome)
            predicted, belief = readout(case.agent, belief, path[t], outcome)
            seen = case.sighting(t + 1, sender)
            if seen is not None:
                weight = weight * shown_probability(case.agent, seen.label, predicted)
        total += weight
    return total


def exact_posterior_plain(case: Case) -> np.ndarray:
    """P(x | everything i saw), by enumerating every path and outcome sequence, shape (S,)."""
    posterior = own_evidence(case)
    for sender in range(case.num_others):
        evidence = np.zeros(posterior.size)
        for path, probability in consistent_paths(case, sender):
            evidence += probability * sequence_sum(case, sender, path)
        posterior = posterior * evidence
    return posterior / posterior.sum()


def belief_from_counts(case: Case, counts: np.ndarray) -> np.ndarray:
    """j's belief after ``counts[k, o]`` outcomes o at each node k, in one fixed order."""
    belief = case.prior.copy()
    for node in range(counts.shape[0]):
        seen = seen_probability(case.agent, belief.size, node)
        belief = belief * seen ** counts[node, SEEN] * (1.0 - seen) ** counts[node, MISSED]
    return belief / belief.sum()


def _next_nodes(case: Case, t: int, node: int, seen: Sighting | None) -> list[int]:
    """Where the sender can be at t + 1 given its node at t and what i saw at t + 1."""
    moves = allowed_moves(case.world, node)
    if seen is None:
        hidden = set(case.hidden_nodes(t + 1))
        return [m for m in moves if m in hidden]
    return [seen.node] if seen.felt_node == node and seen.node in moves else []


def sender_evidence(case: Case, sender: int) -> np.ndarray:
    """``E_j(x)`` of the module notes, computed forwards over (node, counts) states, (S,)."""
    num_nodes = case.world.num_nodes
    start_counts = np.zeros((num_nodes, 2), dtype=np.int64)
    frontier = {(case.start, start_counts.tobytes()): (start_counts, np.ones(case.prior.size))}
    for t in range(case.steps - 1):
        seen = case.sighting(t + 1, sender)
        following: dict[tuple[int, bytes], tuple[np.ndarray, np.ndarray]] = {}
        for (node, _), (counts, weight) in frontier.items():
            nexts = _next_nodes(case, t, node, seen)
            if not nexts:
                continue
            belief = belief_from_counts(case, counts)
            for outcome in (SEEN, MISSED):
                branch = weight * outcome_probability(case.agent, belief.size, node, outcome)
                if not branch.any():
                    continue
                if seen is not None:
                    predicted, _ = readout(case.agent, belief, node, outcome)
                    branch = branch * shown_probability(case.agent, seen.label, predicted)
                after = counts.copy()
                after[node, outcome] += 1
                for target in nexts:
                    key = (target, after.tobytes())
                    earlier = following.get(key, (after, np.zeros_like(branch)))[1]
                    move = move_probability(case, node, target)
                    following[key] = (after, earlier + move * branch)
        frontier = following
    return sum((weight for _, weight in frontier.values()), np.zeros(case.prior.size))


def exact_posterior(case: Case) -> np.ndarray:
    """P(x | everything i saw), forwards with merged states (equals the plain one), (S,)."""
    posterior = own_evidence(case)
    for sender in range(case.num_others):
        posterior = posterior * sender_evidence(case, sender)
    return posterior / posterior.sum()


# --------------------------------------------------------------------------------------------
# Random small cases, drawn from the model the reference is exact for
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Generated:
    """A drawn case with its hidden truth (never shown to a reader)."""

    case: Case
    truth: int
    paths: np.ndarray  # (num_others, T): the senders' nodes
    outcomes: np.ndarray  # (num_others, T): the senders' outcomes


Detection = float | tuple[float, float]


def _walk(
    world: World,
    start: int,
    steps: int,
    rng: np.random.Generator,
    finder: tuple[int, float] | None = None,
) -> list[int]:
    """A uniform random walk; with ``finder = (x, η)``, one that stays on node x with
    probability 1 - η at each step it is there (the module notes)."""
    path = [start]
    for _ in range(steps - 1):
        if finder is not None and path[-1] == finder[0] and rng.random() >= finder[1]:
            path.append(path[-1])
            continue
        moves = allowed_moves(world, path[-1])
        path.append(moves[int(rng.integers(len(moves)))])
    return path


def _outcomes(case_agent: AgentSpec, size: int, path: Sequence[int], truth: int, rng) -> list:
    return [
        SEEN if rng.random() < seen_probability(case_agent, size, node)[truth] else MISSED
        for node in path
    ]


def _labels(agent: AgentSpec, prior: np.ndarray, path, outcomes, rng) -> list[int]:
    """What a level-1 sender shows at each step: its readout, or with prob ε a uniform label."""
    belief, shown = prior, []
    for node, outcome in zip(path, outcomes, strict=True):
        label, belief = readout(agent, belief, node, outcome)
        if rng.random() < agent.tom_noise:
            label = int(rng.integers(NUM_LABELS))
        shown.append(label)
    return shown


def random_agent(
    rng: np.random.Generator, num_nodes: int, detection: Detection = (0.6, 0.99)
) -> AgentSpec:
    """A reader with a detection (given, or uniform in a (low, high) range), a random
    preference, ε and prior (uniform with the absent state, or a remembered node at a
    precision in [0.5, 2.5])."""
    if rng.random() < 0.5:
        prior = Prior()
    else:
        precision = float(rng.uniform(0.5, 2.5))
        prior = Prior(
            kind="remembered", remembered=int(rng.integers(num_nodes)), precision=precision
        )
    return AgentSpec(
        prior=prior,
        detection=float(rng.uniform(*detection)) if isinstance(detection, tuple) else detection,
        preference=float(rng.choice([0.5, 1.0, 2.0])),
        horizon=1,  # planning is not compared; keep the like-me reader's step cheap
        tom=True,
        tom_noise=float(rng.uniform(0.05, 0.6)),
    )


def random_case(
    rng: np.random.Generator,
    radius: int | None = None,
    max_nodes: int = 6,
    max_steps: int = 8,
    min_steps: int = 3,
    detection: Detection = (0.6, 0.99),
    world_detection: float | None = None,
    finder_leaves: float | None = None,
) -> Generated:
    """A random small case: 3..max_nodes nodes, 2–3 agents, min_steps..max_steps steps.

    Outcomes are drawn at the agents' detection (the model the reference is exact for), or
    at ``world_detection`` if given (1: the project's world, visible iff on the object).
    ``finder_leaves`` is the senders' action model (:class:`Case`): None, uniform moves.
    """
    num_nodes = int(rng.integers(3, max_nodes + 1))
    world = random_world(num_nodes, 0.5, rng)
    agent = random_agent(rng, num_nodes, detection)
    world_agent = agent if world_detection is None else replace(agent, detection=world_detection)
    prior = search_model(world, agent).D[1]
    truth = int(rng.choice(prior.size, p=prior))
    steps = int(rng.integers(min_steps, max_steps + 1))
    start = int(rng.integers(num_nodes))
    num_others = int(rng.integers(1, 3))
    own = _walk(world, start, steps, rng)
    finder = None if finder_leaves is None else (truth, finder_leaves)
    paths = [_walk(world, start, steps, rng, finder) for _ in range(num_others)]
    outcomes = [_outcomes(world_agent, prior.size, path, truth, rng) for path in paths]
    labels = [_labels(agent, prior, p, o, rng) for p, o in zip(paths, outcomes, strict=True)]
    distances = world.distances()
    sightings: list[tuple[Sighting, ...]] = [()]
    for t in range(1, steps):
        sightings.append(
            tuple(
                Sighting(j, paths[j][t], labels[j][t - 1], paths[j][t - 1])
                for j in range(num_others)
                if radius is None or distances[own[t], paths[j][t]] <= radius
            )
        )
    case = Case(
        world=world,
        agent=agent,
        start=start,
        num_others=num_others,
        radius=radius,
        own_nodes=tuple(own),
        own_outcomes=tuple(_outcomes(world_agent, prior.size, own, truth, rng)),
        sightings=tuple(sightings),
        finder_leaves=finder_leaves,
    )
    return Generated(case, truth, np.array(paths), np.array(outcomes))


# --------------------------------------------------------------------------------------------
# Readers: what i saw → its posterior over x
# --------------------------------------------------------------------------------------------

Reader = Callable[[Case], np.ndarray]


def like_me_reader(case: Case) -> np.ndarray:
    """The like-me reader (``tom_model = "like_me"``, stand-in = its own prior), as
    :func:`social_affect.social.reference_step` runs it step by step. Shape (S,).

    At step t it reads the labels sent with the step t - 1 moves, at the nodes where they were
    felt, with its own outcome at t (the env's timing, docs/design.md "The environment").
    """
    agent = _as_reader(case.agent, "like_me")
    belief = case.prior
    for t in range(case.steps):
        seen = case.sightings[t]
        step = reference_step(
            case.world,
            agent,
            belief,
            case.own_nodes[t],
            case.own_outcomes[t] == SEEN,
            [s.label for s in seen],
            [s.felt_node for s in seen],
            draw=0.5,
        )
        belief = step.q_object
    return belief


def _as_reader(agent: AgentSpec, tom_model: str) -> AgentSpec:
    """The agent with ``tom_model`` set."""
    return replace(agent, tom_model=tom_model)


def tracked_reader(case: Case, finder_leaves: float | None = None) -> np.ndarray:
    """The tracked reader (``tom_model = "tracked"``), as
    :func:`social_affect.social.reference_step` runs it: each step with the senders of the
    labels, its record of their visits (:func:`social_affect.tracked.record_visits`, the
    visits it saw, each label's felt node) and the steps since it last saw each
    (:func:`social_affect.tracked.unseen_steps`). Shape (S,).

    ``finder_leaves`` is its η (default: the population's,
    :data:`social_affect.tracked.FINDER_LEAVES`); 1 reads the labels alone, with no model of
    the finder's moves, which is the senders' action model here (they move uniformly,
    whatever they saw).
    """
    agent = _as_reader(case.agent, "tracked")
    belief, visits, last = case.prior, {}, {}
    for t in range(case.steps):
        seen = case.sightings[t]
        senders = [s.sender for s in seen]
        step = reference_step(
            case.world,
            agent,
            belief,
            case.own_nodes[t],
            case.own_outcomes[t] == SEEN,
            [s.label for s in seen],
            [s.felt_node for s in seen],
            draw=0.5,
            seen_senders=senders,
            visits=visits,
            unseen=unseen_steps(last, senders, t),
            finder_leaves=finder_leaves,
            unknown=unknown_visits(visits, senders, t),
        )
        visits = record_visits(visits, [(s.sender, s.felt_node, s.label) for s in seen])
        last.update({sender: t for sender in senders})
        belief = step.q_object
    return belief


def labels_alone_reader(case: Case) -> np.ndarray:
    """The tracked reader at η = 1 (:func:`tracked_reader`): no model of a finder's moves."""
    return tracked_reader(case, finder_leaves=1.0)


def paths_reader(case: Case, finder_leaves: float | None = None, **options) -> np.ndarray:
    """The tracked reader with the senders' unseen paths marginalised
    (:func:`social_affect.tracked_paths.path_posterior`: where each sender can be when unseen,
    farther than ``radius`` from the reader, and its start), times the reader's own
    outcomes. Shape (S,). ``finder_leaves`` is its η (default: the case's senders' own, 1
    where they move uniformly whatever they saw)."""
    if finder_leaves is None:
        finder_leaves = 1.0 if case.finder_leaves is None else case.finder_leaves
    own = own_evidence(case)
    hidden = [
        None if case.radius is None else case.distances[node] > case.radius
        for node in case.own_nodes
    ]
    sightings = [
        [(s.sender, s.felt_node, s.node, s.label) for s in seen] for seen in case.sightings
    ]
    return path_posterior(
        case.agent,
        case.world.adjacency,
        own / own.sum(),
        sightings,
        hidden,
        case.num_others,
        start=case.start,
        D=case.prior,
        finder_leaves=finder_leaves,
        **options,
    )


READERS: Mapping[str, Reader] = {
    "like_me": like_me_reader,
    "tracked": tracked_reader,
    "tracked_eta1": labels_alone_reader,
    "tracked_paths": paths_reader,
}


def kl_divergence(exact: np.ndarray, reader: np.ndarray) -> float:
    """``KL(exact || reader)`` in nats, over the states the exact posterior keeps."""
    keep = exact > 0
    return float(np.sum(exact[keep] * (np.log(exact[keep]) - np.log(reader[keep]))))
