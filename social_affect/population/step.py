"""One step of every agent (:func:`population_step`), composed of the group's steps.

Per group: own evidence (:mod:`.inference`), theory of mind (:mod:`.tom`), normalisation,
the own readout, contagion (:mod:`.contagion`), then planning and selection
(:mod:`.acting`); after the groups, every agent's mood (:mod:`social_affect.mood`), carried
in :class:`Beliefs`. The only Python loop is over groups.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import ThreadpoolController

from ..jit import kernel
from ..mood import mood_step
from ..planning import Scratch
from .acting import local_node_efe, local_step, node_efe, plan_and_select
from .contagion import felt_point
from .groups import SENDER_LIMIT, Beliefs, Group, Population, Visits
from .inference import (
    entropy_fast,
    normalise,
    own_evidence_fast,
    own_posterior_fast,
    readout_from,
    surprise_from,
)
from .own_kernels import polar_labels
from .precision import CHARGE, step_precision
from .seen import Pairs, Seen, route_pairs
from .tom import keep_support, read_labels
from .tracked import read_tracked, record_visits

# the float fields of a PopulationStep, (b,) each, filled group by group
_FLOAT_FIELDS = (
    "utility",
    "expected_utility",
    "own_valence",
    "own_arousal",
    "entropy",
    "valence",
    "arousal",
    "radius",
    "angle_deg",
    "free_energy",
)
# affective precision (social_affect.precision): the plan's gamma and AC_t
_PRECISION_FIELDS = ("gamma", "affective_charge")
_FLOAT_FIELDS += _PRECISION_FIELDS
_DTYPES = {"label": np.int64, "action": np.int64}  # the others are float


@dataclass(frozen=True, eq=False)
class PopulationStep:
    """One step of every agent; arrays over agents (b,) unless said otherwise.

    Attributes
    ----------
    utility, expected_utility : np.ndarray, float
        U and EU of the own visibility outcome under the own prior.
    own_valence, own_arousal : np.ndarray, float
        The own point, before contagion.
    entropy : np.ndarray, float
        H of the object posterior (nats), after the social evidence.
    valence, arousal, radius, angle_deg : np.ndarray, float
        The felt point, after contagion.
    label : np.ndarray, int64
        The felt label (index into :data:`social_affect.emotion.LABELS`).
    action : np.ndarray, int64
        The chosen move ("go to k").
    marginal : np.ndarray, shape (b, N)
        The action marginal.
    gamma : np.ndarray, float
        The policy precision this step's move was planned with.
    affective_charge : np.ndarray, float
        AC_t (:mod:`social_affect.precision`); NaN unless ``precision = "affective_charge"``.
    seen_label_prob : np.ndarray, shape (m,)
        Empathic accuracy ``P(ℓ | k)`` of each seen label; NaN where the observer has no ToM.
    beliefs : Beliefs
        The posteriors, which are the next step's priors (B over the object is the identity),
        and the moods.
    free_energy : np.ndarray, float
        ``F_t = -ln P(visible_t | n_t, prior)``, the surprise of the own outcome
        (:mod:`social_affect.temporal`).
    mood_valence, mood_arousal : np.ndarray, float
        The mood after this step (:mod:`social_affect.mood`).
    mood_label : np.ndarray, int64
        The mood's label.
    """

    utility: np.ndarray
    expected_utility: np.ndarray
    own_valence: np.ndarray
    own_arousal: np.ndarray
    entropy: np.ndarray
    valence: np.ndarray
    arousal: np.ndarray
    radius: np.ndarray
    angle_deg: np.ndarray
    label: np.ndarray
    action: np.ndarray
    marginal: np.ndarray
    gamma: np.ndarray
    affective_charge: np.ndarray
    seen_label_prob: np.ndarray
    beliefs: Beliefs
    free_energy: np.ndarray
    mood_valence: np.ndarray
    mood_arousal: np.ndarray
    mood_label: np.ndarray
    population: Population = field(repr=False)

    def q_object(self, i: int) -> np.ndarray:
        """Agent i's posterior over the object factor, shape (S_i,) (a copy)."""
        return _row(self.population, self.beliefs, i)


def _row(pop: Population, beliefs: Beliefs, i: int) -> np.ndarray:
    if not 0 <= int(i) < pop.num_agents:
        raise ValueError(f"agent index must be in 0..{pop.num_agents - 1}, got {i!r}")
    return beliefs.q[pop.group_of[i]][pop.row_of[i]].copy()


def _check_step_inputs(pop, beliefs, nodes, visible, seen, draws):
    b, n = pop.num_agents, pop.num_nodes
    nodes = np.asarray(nodes)
    if nodes.shape != (b,) or not np.issubdtype(nodes.dtype, np.integer):
        raise ValueError(f"nodes must be an integer array of shape ({b},), got {nodes.shape}")
    if b and (nodes.min() < 0 or nodes.max() >= n):
        raise ValueError(f"nodes must lie in 0..{n - 1}, got {nodes}")
    visible = np.asarray(visible)
    if visible.shape != (b,) or visible.dtype != bool:
        raise ValueError(f"visible must be a bool array of shape ({b},), got {visible.dtype}")
    draws = np.asarray(draws, dtype=float)
    if draws.shape != (b,) or not np.all((draws >= 0.0) & (draws < 1.0)):
        raise ValueError(f"draws must be {b} uniform numbers in [0, 1), got {draws}")
    if not isinstance(seen, Seen):
        raise ValueError(f"seen must be a Seen, got {type(seen).__name__}")
    if seen.size:
        bounds = _seen_bounds(seen.observer, seen.sender, seen.node)
        if bounds[0] < 0 or bounds[1] >= b:
            raise ValueError(f"Seen.observer must lie in 0..{b - 1}, got {seen.observer}")
        if bounds[2] < 0:
            raise ValueError(f"Seen.sender must be agent numbers >= 0, got {seen.sender}")
        if bounds[4] < 0 or bounds[5] >= n:
            raise ValueError(f"Seen.node must lie in 0..{n - 1}, got {seen.node}")
        if pop.reads_tracked.any() and bounds[3] >= SENDER_LIMIT:
            raise ValueError(
                f"Seen.sender must be below {SENDER_LIMIT} for tracked theory of mind, "
                f"got {seen.sender.max()}"
            )
    if not isinstance(beliefs, Beliefs) or len(beliefs.q) != len(pop.groups):
        raise ValueError("beliefs must come from initial_beliefs or a previous step's .beliefs")
    mood = beliefs.mood
    if mood is not None and (len(mood) != 2 or any(np.shape(m) != (b,) for m in mood)):
        raise ValueError(f"beliefs.mood must be two arrays of shape ({b},) (valence, arousal)")
    for group, q in zip(pop.groups, beliefs.q, strict=True):
        if q.shape != group.D.shape:
            raise ValueError(f"beliefs of shape {q.shape} do not fit a group of {group.D.shape}")
    return nodes.astype(np.int64, copy=False), visible, draws


@kernel
def _seen_bounds(observer, sender, node):  # pragma: no cover
    """(min, max) of each of the three int64 columns of a non-empty :class:`Seen`, in one
    pass: what six numpy reductions give."""
    o_min = o_max = observer[0]
    s_min = s_max = sender[0]
    n_min = n_max = node[0]
    for p in range(observer.shape[0]):
        o, s, w = observer[p], sender[p], node[p]
        o_min, o_max = min(o_min, o), max(o_max, o)
        s_min, s_max = min(s_min, s), max(s_max, s)
        n_min, n_max = min(n_min, w), max(n_max, w)
    return o_min, o_max, s_min, s_max, n_min, n_max


_THREADPOOLS: list[ThreadpoolController] = []


def _one_blas_thread():
    """A context running BLAS on one thread (the controller is made once, on first use).

    The products here are small, (b, N) @ (N, N): one thread is faster than several that
    contend with other work, and its results do not depend on the machine's thread count.
    """
    if not _THREADPOOLS:
        _THREADPOOLS.append(ThreadpoolController())
    return _THREADPOOLS[0].limit(limits=1, user_api="blas")


def population_step(
    pop: Population,
    beliefs: Beliefs,
    nodes: np.ndarray,
    visible: np.ndarray,
    seen: Seen,
    draws: np.ndarray,
) -> PopulationStep:
    """One step of every agent: inference (own and social), readout, contagion, planning, act.

    Parameters
    ----------
    pop : Population
    beliefs : Beliefs
        Priors over the object (:func:`initial_beliefs` at t = 0, else the previous step's
        ``.beliefs``).
    nodes : np.ndarray, shape (b,), int
        Each agent's node.
    visible : np.ndarray, shape (b,), bool
        Each agent's own visibility outcome.
    seen : Seen
        The labels each agent sees from others and where each was felt.
    draws : np.ndarray, shape (b,)
        One uniform in [0, 1) per agent, used by stochastic selection only (row t of
        ``agent_rng(seed, i).random(size=T)``).

    Returns
    -------
    PopulationStep

    Raises
    ------
    ValueError
        For inputs of the wrong shape or range, or an own observation that an agent's prior
        calls impossible (naming the agent).
    """
    nodes, visible, draws = _check_step_inputs(pop, beliefs, nodes, visible, seen, draws)
    with _one_blas_thread():
        return _population_step(pop, beliefs, nodes, visible, seen, draws)


def _population_step(
    pop: Population,
    beliefs: Beliefs,
    nodes: np.ndarray,
    visible: np.ndarray,
    seen: Seen,
    draws: np.ndarray,
) -> PopulationStep:
    """:func:`population_step` on checked inputs, one group at a time."""
    b, n = pop.num_agents, pop.num_nodes
    one_group = len(pop.groups) == 1  # its rows are the agents, in order
    out = {}
    if not one_group:
        out = {name: np.empty(b) for name in _FLOAT_FIELDS}
        out["label"] = np.empty(b, dtype=np.int64)
        out["action"] = np.empty(b, dtype=np.int64)
    marginal = None if one_group else np.empty((b, n))
    seen_label_prob = np.full(seen.size, np.nan)
    posteriors, betas, efes = [], [], []
    for gi, (group, pairs) in enumerate(zip(pop.groups, route_pairs(pop, seen), strict=True)):
        prior_efe = None if beliefs.node_efe is None else beliefs.node_efe[gi]
        posterior, fields, group_marginal, beta, efe = _group_step(
            group,
            (beliefs.q[gi], beliefs.visits, beliefs.t, beliefs.group_beta(pop, gi), prior_efe),
            (nodes, visible, draws),
            pairs,
            seen_label_prob,
            pop._scratch(gi),
        )
        posteriors.append(posterior)
        betas.append(beta)
        efes.append(efe)
        if one_group:  # fresh arrays (a copy: a field may be a group's own array)
            out = {
                name: np.array(value, dtype=_DTYPES.get(name, np.float64))
                for name, value in fields.items()
            }
            marginal = group_marginal
        else:
            for name, value in fields.items():
                out[name][group.agents] = value
            marginal[group.agents] = group_marginal
    mood = mood_step(beliefs.mood, out["valence"], out["arousal"], pop.mood_rate)
    return PopulationStep(
        **out,
        marginal=marginal,
        seen_label_prob=seen_label_prob,
        beliefs=Beliefs(
            q=tuple(posteriors),
            visits=_next_visits(pop, beliefs, seen),
            t=beliefs.t + 1,
            beta=tuple(betas),
            mood=mood,
            node_efe=tuple(efes) if any(e is not None for e in efes) else None,
        ),
        mood_valence=mood[0],
        mood_arousal=mood[1],
        mood_label=polar_labels(*mood)[2],
        population=pop,
    )


def _next_visits(pop: Population, beliefs: Beliefs, seen: Seen) -> Visits:
    """The tracked readers' visit records after this step's labels."""
    if not seen.size or not pop.reads_tracked.any():
        return beliefs.visits
    keep = pop.reads_tracked[seen.observer]
    return record_visits(
        beliefs.visits,
        seen.observer[keep],
        seen.sender[keep],
        seen.node[keep],
        pop.num_nodes,
        beliefs.t,
    )


def _group_step(
    group: Group,
    state: tuple[np.ndarray, Visits, int, np.ndarray, np.ndarray | None],
    inputs: tuple[np.ndarray, np.ndarray, np.ndarray],
    pairs: tuple[Pairs, Pairs],
    seen_label_prob: np.ndarray,
    scratch: Scratch,
) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray | None]:
    """One group's step: inference (own, then social), readout, contagion, planning, act.

    Parameters
    ----------
    group : Group
    state : (np.ndarray, Visits, int, np.ndarray, np.ndarray or None)
        The group's priors, shape (g, S), the visit records before this step, t, the
        group's beta (g,) before this step, and the priors' per-node EFE (g, N) when the last
        step kept it (:attr:`Beliefs.node_efe`).
    inputs : (np.ndarray, np.ndarray, np.ndarray)
        nodes, visible, draws, shape (b,) each: the population's, as
        :func:`population_step` takes them.
    pairs : (Pairs, Pairs)
        The labels the group reads for contagion and for theory of mind.
    seen_label_prob : np.ndarray, shape (m,)
        Receives the empathic accuracy of the labels read with ToM.
    scratch : Scratch

    Returns
    -------
    posterior : np.ndarray, shape (g, S)
    fields : dict of np.ndarray, shape (g,)
        The group's rows of the :class:`PopulationStep` fields over agents.
    marginal : np.ndarray, shape (g, N)
    beta : np.ndarray, shape (g,)
        beta after this step.
    node_efe : np.ndarray or None, shape (g, N)
        The posterior's per-node EFE, kept for the next step's affective charge (None when
        no agent of the group has ``precision = "affective_charge"``).
    """
    q, visits, t, beta, prior_efe = state
    if prior_efe is not None and prior_efe.shape != (q.shape[0], group.tables.num_states):
        prior_efe = None  # not this group's: recompute
    nodes, visible, draws = inputs
    idx = group.agents
    at, vis = nodes[idx], visible[idx]
    contagion_pairs, tom_pairs = pairs
    if tom_pairs.size:
        posterior, p_visible = own_evidence_fast(group, q, at, vis)
        allowed = posterior > 0.0
        like_me, tracked = tom_pairs.split(group.tracked[tom_pairs.rows])
        if like_me.size:
            read_labels(group, q, posterior, like_me, seen_label_prob, scratch)
        if tracked.size:
            read_tracked(group, q, posterior, tracked, visits, t, seen_label_prob, scratch)
        normalise(posterior, idx, nodes, visible)
        keep_support(posterior, allowed)
        entropy = entropy_fast(posterior)
    else:
        posterior, p_visible, entropy = own_posterior_fast(group, q, at, vis, (idx, nodes, visible))
    own = readout_from(group, p_visible, vis, entropy)
    valence, arousal = own.valence, own.arousal
    if contagion_pairs.size and (group.contagion > 0).any():  # λ = 0 gives the own point
        valence, arousal = felt_point(
            own.valence, own.arousal, contagion_pairs.label_cells(), group.contagion
        )
    radius, angle, label = polar_labels(valence, arousal)
    # with affective charge, the posterior's per-node EFE serves the plan and AC, and is kept
    # for the next step, whose prior this posterior is (the same values, row by row)
    # on graphs with small H-move neighbourhoods, planning and AC run on each agent's nodes
    # within H moves (the posterior's EFE there serves both; nothing is kept)
    local = local_step(group, at)
    efe = None
    if local is not None:
        efe = local_node_efe(posterior, local, group.detection, group.log_c)
    elif (group.precision_mode == CHARGE).any():
        tables = group.tables
        efe = node_efe(posterior, tables.num_states, group.detection, group.log_c, scratch).copy()
    gamma, beta, charge = step_precision(
        group, q, posterior, at, valence, beta, scratch, (prior_efe, efe), local
    )
    action, marginal = plan_and_select(group, posterior, at, draws[idx], scratch, gamma, efe, local)
    if local is not None:
        efe = None
    fields = {
        "utility": own.utility,
        "expected_utility": own.expected_utility,
        "own_valence": own.valence,
        "own_arousal": own.arousal,
        "entropy": own.entropy,
        "valence": valence,
        "arousal": arousal,
        "radius": radius,
        "angle_deg": angle,
        "label": label,
        "action": action,
        "gamma": gamma,
        "affective_charge": charge,
        "free_energy": surprise_from(p_visible, vis),
    }
    return posterior, fields, marginal, beta, efe
