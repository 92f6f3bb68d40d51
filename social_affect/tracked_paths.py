r"""The tracked reader with the sender's unseen path marginalised: the plain reference.

:mod:`social_affect.tracked` gives the tracked reader, equations (1)-(5): the observer keeps,
for each sender j, the visits of j it saw, and counts the outcomes j felt out of its sight
as misses at an unknown node (5). Between two sightings, though, the observer knows more:
where it last saw j, where j turned up next, the graph j moves on, and where j was *not*
(anywhere the observer would have seen it). This module uses that, with a model of j's moves.

The path model
--------------
j moves uniformly over its node and its neighbours (M, :func:`move_matrix`), except that a
finder (a j that has looked at the object) on the object stays there with probability
``1 - η`` more (η = ``finder_leaves``; η = 1: j moves whatever it saw). A look at x is taken
to be a sighting (its outcome as x implies, as in (4)). For a static object, j's belief under
x depends on x through the number c of looks j made at x, so the observer carries, per
sender and hypothesis x, a forward filter over j's node n and c (held at L - 1, "L - 1 or
more", L = :data:`LOOK_LEVELS`):

    α_s(x, n, c) = P(n_s = n, c_s = c, what the observer saw of j up to s | x),     (6)

advanced by one look and one move (:func:`path_advance`), and restricted at each step to
what was seen (:func:`path_constrain`): the node j was seen at, the node a label read was
felt at, or, for a j not seen, the nodes the observer could not see (its ``hidden`` mask).
The mass each restriction keeps is the moves' evidence about x (none at η = 1: the moves do
not depend on x).

A label j felt at k, read at t, is then predicted from j's belief before that look, given c:

    P(ℓ | x, k) = sum_c α(x, k, c) sum_o P(o | x, k) [(1 - ε) 1(ℓ = ℓ̂_j(x, c, o)) + ε / K], (7)

with ℓ̂_j(x, c, o) the readout of b_j^{x, c}: the record of :mod:`social_affect.tracked`
with its count at x raised to c, times the misses of the looks j made whose labels were
not read, each at a node drawn from the filter's occupancy at that step (x excluded: those
are counted in c),

    m_s^x(y) = sum_{v != x} P(n_s = v | x, n_s != x) P(miss | y, v),                 (8)

which is μ of (5) when the occupancy is uniform (``unseen_looks = "uniform"``; the default
is the filter's occupancy). Over the 200 cases of ``benchmarks/tom_exact.py``'s headline
row the occupancy gives a mean KL to the exact posterior of 0.035 (p95 0.157) against 0.051
(0.203) with uniform looks; both have rare large misses (largest 2.6 nats), where a look
placed at the wrong node flips a predicted label at small ε. Senders seen
at one node in one step share one outcome, as in (4); α is updated with each sender's own
(7).

What is exact, what is approximate
----------------------------------
Exact, against the model of tests/tom_exact.py (senders moving uniformly, η = 1): where j
is seen at every step at detection 1 (then c and the record are known, (8) is empty, and
(7) is (4)); it equals :func:`social_affect.tracked.tracked_posterior` at η = 1 wherever j
is seen at every step, at any detection. Approximate: looks taken as x implies at p < 1
(as in (4)); (8) uses the filtered occupancy, not the smoothed one, and the misses of the
looks not read as independent mixtures (the exact belief depends on which nodes j saw,
2^u placements); c is held at L - 1; the shared outcome of (4). η < 1 is a model of how
finders move, not derived from j's planner. ``benchmarks/tom_exact.py`` prints the cost
against the exact sum over j's unseen path. The population step does not use this reader yet.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .social import NUM_LABELS, outcome_likelihood, predicted_label
from .spec import AgentSpec
from .tracked import _display, record_visits, tracked_belief
from .validation import require_int

# The sender's unseen path, marginalised (see "Unseen paths" in the module notes)
# --------------------------------------------------------------------------------------------

LOOK_LEVELS = 4
"""L: the looks at x a sender's path model counts, 0..L-1 (L - 1 stands for "L - 1 or more")."""

PathSighting = tuple[int, int, int, int]
"""(sender, felt node, node now, label): one sender seen at step t, its label felt at t - 1."""


def move_matrix(adjacency: np.ndarray) -> np.ndarray:
    """M, the sender's moves: uniform over its node and its neighbours, shape (N, N)."""
    allowed = np.asarray(adjacency, dtype=bool) | np.eye(len(adjacency), dtype=bool)
    return allowed / allowed.sum(axis=1, keepdims=True)


def path_start(
    num_states: int, num_nodes: int, start: int | None, levels: int = LOOK_LEVELS
) -> np.ndarray:
    """α_0(x, n, c): the sender at ``start`` (uniform over the nodes if None), no look at x
    yet (c = 0), shape (S, N, L)."""
    alpha = np.zeros((num_states, num_nodes, levels))
    if start is None:
        alpha[:, :, 0] = 1.0 / num_nodes
    else:
        alpha[:, require_int("start", start, 0, num_nodes - 1), 0] = 1.0
    return alpha


def path_advance(alpha: np.ndarray, moves: np.ndarray, finder_leaves: float) -> np.ndarray:
    """One move of (6): a look at x (n = x) adds one to c (held at L - 1), then M, a finder
    (c > 0) on the object staying with 1 - η more.

    ``alpha`` (S, N, L) → the same at the next step, unnormalised (the moves are a
    distribution, so its total per x is kept).
    """
    S, N, levels = alpha.shape
    present = np.arange(min(S, N))
    rest = alpha.copy()
    on_x = np.zeros((present.size, levels))  # looks at x now: c + 1 after the move
    on_x[:, 1:] = alpha[present, present, :-1]
    on_x[:, -1] += alpha[present, present, -1]
    rest[present, present, :] = 0.0
    out = np.einsum("xnc,nm->xmc", rest, moves)
    # a finder on the object moves with η, else stays on it
    out[present] += finder_leaves * moves[present][:, :, None] * on_x[:, None, :]
    out[present, present, :] += (1.0 - finder_leaves) * on_x
    return out


def path_constrain(alpha: np.ndarray, allowed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Keep the nodes ``allowed`` (N,) bool and normalise per x: (α, ln of the mass kept)."""
    alpha = alpha * np.asarray(allowed, dtype=float)[None, :, None]
    mass = alpha.sum(axis=(1, 2))
    if not (mass > 0).any():
        raise ValueError("a sighting no path of the sender's moves can reach")
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(mass[:, None, None] > 0, alpha / mass[:, None, None], 0.0), np.log(mass)


def unseen_look_logs(agent: AgentSpec, occupancy: Sequence[np.ndarray]) -> np.ndarray:
    """(8): ``sum_s ln m_s^x(y)`` over j's looks the observer has no label of, (S, S) [x, y].

    ``occupancy`` holds, per such step s, ``P(n_s = v | x, what was seen)`` (S, N). Under x a
    look at v != x is a miss; the node is unknown, so the miss is the mixture
    ``m_s^x(y) = sum_{v != x} P(n_s = v | x, n_s != x) P(miss | y, v)``: ``p + P(v = y)
    (1 - 2p)`` at a present y, 1 at "absent" (uniform occupancy gives μ of
    :func:`unknown_miss`).
    """
    p = agent.detection
    S = occupancy[0].shape[0] if occupancy else 0
    if not occupancy:
        return np.zeros((0, 0))
    N = occupancy[0].shape[1]
    present = np.arange(min(S, N))
    logs = np.zeros((S, S))
    for occ in occupancy:
        occ = occ.copy()
        occ[present, present] = 0.0  # its looks at x are counted as c
        total = occ.sum(axis=1, keepdims=True)
        occ = np.divide(occ, total, out=np.zeros_like(occ), where=total > 0)
        with np.errstate(divide="ignore"):
            logs[:, :N] += np.log(np.where(total > 0, p + occ * (1.0 - 2.0 * p), 1.0))
    return logs


def finder_display_terms(
    agent: AgentSpec,
    D: np.ndarray,
    counts: Mapping[int, int],
    label: int,
    node: int,
    unseen_logs: np.ndarray,
    levels: int = LOOK_LEVELS,
    needed: np.ndarray | None = None,
) -> np.ndarray:
    """``(1 - ε) 1(ℓ = ℓ̂_j(x, c, o)) + ε / K`` for every (o, x, c), shape (2, S, L).

    c = 0: j has not looked at x before this visit, its belief b_j^x of the record times
    the unseen looks' misses (``unseen_logs``, :func:`unseen_look_logs`, (S, S) or empty);
    c > 0: it looked c times (held at L - 1), the record's count at x raised to c (the
    looks the observer did not see are sightings too). Only the (x, c) cells ``needed``
    (S, L) bool are computed (default all); the others are 1.
    """
    require_int("label", label, 0, NUM_LABELS - 1)
    S = D.size
    num_nodes = S - int(agent.prior.absent_state)
    terms = np.ones((2, S, levels))
    for x in range(S):
        for c in range(levels if x < num_nodes else 1):
            record = dict(counts)
            seen_looks = record.get(x, 0)
            if needed is not None and not needed[x, c]:
                continue  # no path of j's leads here: its weight in (7) is 0
            if c:
                record[x] = max(c, seen_looks)  # at the top level, "c or more"
            belief = tracked_belief(agent, D, record, x)
            if unseen_logs.size:
                with np.errstate(divide="ignore"):
                    log_b = np.log(belief) + unseen_logs[x]
                belief = np.exp(log_b - log_b.max())
                belief = belief / belief.sum()
            for o in (0, 1):
                terms[o, x, c] = _display(agent, label, predicted_label(agent, belief, node, o))
    return terms


def path_posterior(
    agent: AgentSpec,
    adjacency: np.ndarray,
    prior: np.ndarray,
    sightings: Sequence[Sequence[PathSighting]],
    hidden: Sequence[np.ndarray | None],
    num_senders: int,
    start: int | None = None,
    D: np.ndarray | None = None,
    finder_leaves: float = 1.0,
    levels: int = LOOK_LEVELS,
    unseen_looks: str = "occupancy",
) -> np.ndarray:
    """The tracked reader with the senders' unseen paths marginalised, (6)-(7), from labels
    and sightings alone, step after step (the plain reference).

    Parameters
    ----------
    agent : AgentSpec
        The observer (detection, preference, ε; its prior's D unless ``D`` is given).
    adjacency : np.ndarray, shape (N, N)
        The world's graph (the senders' moves: :func:`move_matrix`).
    prior : np.ndarray, shape (S,)
        The observer's belief over x before the first step.
    sightings : sequence of T steps, each a sequence of (sender, felt node, node, label)
        Step 0 must be empty (nothing is displayed before the first move).
    hidden : sequence of T bool arrays (N,) or None
        Where a sender the observer did not see at step t can be (None: anywhere).
    num_senders : int
        Senders 0..num_senders-1, each at ``start`` (or anywhere, if None) at step 0.
    finder_leaves : float
        η of (6); 1: the senders move uniformly whatever they saw.
    levels : int
        L, the looks at x counted (2: looked or not).
    unseen_looks : {"occupancy", "uniform"}
        Where a look with no label read is taken to be, for j's misses in (8): at the
        path model's occupancy of that step, or uniform over the N nodes (μ of (5)).

    Returns
    -------
    np.ndarray, shape (S,)
    """
    prior = np.asarray(prior, dtype=float)
    if D is None:
        D = agent.prior.vector(prior.size - int(agent.prior.absent_state))
    if not 0.0 < finder_leaves <= 1.0:
        raise ValueError(f"finder_leaves (η) must be in (0, 1], got {finder_leaves}")
    if len(hidden) != len(sightings) or (len(sightings) and len(sightings[0])):
        raise ValueError("one hidden mask per step, and no sightings at step 0")
    moves = move_matrix(adjacency)
    N, S = moves.shape[0], prior.size
    if unseen_looks not in ("occupancy", "uniform"):
        raise ValueError(f"unseen_looks must be 'occupancy' or 'uniform', got {unseen_looks!r}")
    require_int("levels", levels, 2)
    alphas = [path_start(S, N, start, levels) for _ in range(num_senders)]
    occupancy = [{0: alpha.sum(axis=2)} for alpha in alphas]  # looks with no label read
    log_q = np.log(prior, out=np.full(S, -np.inf), where=prior > 0)
    visits: dict = {}
    for t in range(1, len(sightings)):
        readings = {int(j): (int(k), int(m), int(label)) for j, k, m, label in sightings[t]}
        groups: dict[int, list[np.ndarray]] = {}
        for j, (k, _, label) in readings.items():
            at_k = np.zeros(N, dtype=bool)
            at_k[k] = True
            alphas[j], log_moved = path_constrain(alphas[j], at_k)
            log_q = log_q + log_moved
            occupancy[j].pop(t - 1, None)  # this look's label is read: in the record now
            looks = list(occupancy[j].values())
            if unseen_looks == "uniform":
                looks = [np.full_like(look, 1.0 / N) for look in looks]
            unseen_logs = unseen_look_logs(agent, looks)
            terms = finder_display_terms(agent, D, visits.get(j, {}), label, k, unseen_logs, levels)
            weights = alphas[j][:, k, :]  # P(c | x, what was seen of j), (S, L)
            groups.setdefault(k, []).append((terms * weights[None]).sum(axis=2))
            likelihood = outcome_likelihood(agent, S, k)
            alphas[j][:, k, :] *= np.einsum("ox,oxc->xc", likelihood, terms)
            alphas[j], _ = path_constrain(alphas[j], np.ones(N, dtype=bool))
        for k, mixed in groups.items():  # (4): one outcome per node, the senders' displays
            likelihood = outcome_likelihood(agent, S, k)
            with np.errstate(divide="ignore"):
                logs = np.log(likelihood) + np.sum([np.log(d) for d in mixed], axis=0)
            log_q = log_q + np.logaddexp(logs[0], logs[1])
        for j in range(num_senders):
            if j in readings:
                where = np.zeros(N, dtype=bool)
                where[readings[j][1]] = True
            else:
                where = np.ones(N, dtype=bool) if hidden[t] is None else hidden[t]
            moved = path_advance(alphas[j], moves, finder_leaves)
            alphas[j], log_moved = path_constrain(moved, where)
            log_q = log_q + log_moved
            occupancy[j][t] = alphas[j].sum(axis=2)
        visits = record_visits(visits, [(j, k, label) for j, (k, _, label) in readings.items()])
    q = np.exp(log_q - log_q[np.isfinite(log_q)].max())
    return q / q.sum()
