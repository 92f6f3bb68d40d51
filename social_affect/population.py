"""Many search agents stepped at once, over a leading agent axis ``b``.

One call of :func:`population_step` does, for every agent, what :func:`social_affect.agent
.agent_step` does for one (inference, readout, planning, action selection) plus the social
channel of :mod:`social_affect.social` (theory of mind and contagion), in vectorised numpy:
the only Python loop is over *groups*, the agents sharing one set of tables (the same
detection, preference and number of object states on the population's graph).

The model's structure makes every per-agent cost O(N + S):

* location is observed exactly, so the object posterior is ``prior * P(o_t | n_t, x)``
  normalised, where the likelihood is p / 1 - p / 0 (or 1 - p / p / 1) at x = n_t, at the
  other nodes and at "absent";
* ``P(visible at i) = (1 - p) m + (2p - 1) q_i`` with m the belief's mass on present states,
  and every present state's outcome has the same entropy ``h(p)``, so the per-node EFE is
  ``g(i) = -(H[P(o | i)] - h(p) m) - E[ln P(o | C)]`` at O(N) per agent, with no (N, S) table;
* a seen label's likelihood (:func:`social_affect.social.tom_label_likelihood`) takes three
  values (x = k, x another node, absent), and the stand-in's reweighted entropy ``H(b')``
  follows in O(1) per label from per-observer sums (``sum b ln b`` over present states, the
  present mass, ``b_absent``) and ``b_k``: ToM costs O(m + b S) for m seen labels;
* planning is :func:`social_affect.planning.plan_batch` with one gamma and one horizon per
  agent, on one transition table per graph (O(N^2), never O(N^3)); its last steps run along
  the paths from each agent's node, and selection works on the D successor values.

Large temporaries are reused from step to step (one :class:`~social_affect.planning.Scratch`
per group and thread); what a step returns is always fresh.

Arrays: ``b`` agents, ``N`` nodes, ``S`` object states of a group (N or N + 1), ``m`` seen
labels (sparse pairs).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import ThreadpoolController

from . import emotion
from .planning import NodeTables, Scratch, plan_batch
from .social import LABEL_UNIT_VECTORS, NO_PULL_RESULTANT, NUM_LABELS
from .spec import AgentSpec
from .worlds import World, move_targets

__all__ = [
    "Beliefs",
    "Group",
    "Population",
    "PopulationStep",
    "Seen",
    "build_population",
    "initial_beliefs",
    "population_step",
    "select_actions",
]


@dataclass(frozen=True, eq=False)
class Group:
    """Agents sharing one set of tables: the same detection, preference and S.

    Attributes
    ----------
    agents : np.ndarray, shape (g,), int64
        The group's agents (indices into the population), increasing.
    detection : float
        p.
    log_c : np.ndarray, shape (2,)
        ``ln P(o | C)`` over (visible, not visible).
    num_states : int
        S.
    absent_state : bool
    tables : NodeTables
        The planning tables (shared by the whole group).
    D : np.ndarray, shape (g, S)
    gamma, alpha, tom_noise, contagion : np.ndarray, shape (g,), float
    horizon : np.ndarray, shape (g,), int64
    deterministic, tom, standin_prior : np.ndarray, shape (g,), bool
    """

    agents: np.ndarray
    detection: float
    log_c: np.ndarray
    num_states: int
    absent_state: bool
    tables: NodeTables
    D: np.ndarray
    gamma: np.ndarray
    alpha: np.ndarray
    horizon: np.ndarray
    deterministic: np.ndarray
    tom: np.ndarray
    tom_noise: np.ndarray
    standin_prior: np.ndarray
    contagion: np.ndarray


@dataclass(frozen=True, eq=False)
class Population:
    """A population on one world, grouped for shared tables (see :func:`build_population`).

    Attributes
    ----------
    world : World
    agents : tuple of AgentSpec
    groups : tuple of Group
    group_of, row_of : np.ndarray, shape (b,), int64
        Agent i is row ``row_of[i]`` of group ``group_of[i]``.
    """

    world: World
    agents: tuple[AgentSpec, ...]
    groups: tuple[Group, ...]
    group_of: np.ndarray
    row_of: np.ndarray
    _local: threading.local = field(default_factory=threading.local, repr=False)

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        del state["_local"]  # work arrays are per process and thread: never pickled
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.__dict__["_local"] = threading.local()

    def _scratch(self, group: int) -> Scratch:
        """Work arrays of one group's step, reused from step to step (one set per thread)."""
        scratches = getattr(self._local, "scratches", None)
        if scratches is None:
            scratches = self._local.scratches = [Scratch() for _ in self.groups]
        return scratches[group]

    @property
    def num_agents(self) -> int:
        """b."""
        return len(self.agents)

    @property
    def num_nodes(self) -> int:
        """N."""
        return self.world.num_nodes


@dataclass(frozen=True, eq=False)
class Beliefs:
    """Every agent's belief over the object factor, one ``(g, S)`` array per group."""

    q: tuple[np.ndarray, ...]


@dataclass(frozen=True)
class Seen:
    """What everyone saw of the others this step, as sparse parallel arrays (COO).

    Attributes
    ----------
    observer : np.ndarray, shape (m,), int64
        The observing agent's row in the population (sorted, by convention).
    sender : np.ndarray, shape (m,), int64
        The sender's agent number (>= 0) in the caller's own numbering, e.g. the env's: the
        step never reads it, so a sender may be an agent outside this population (one driven
        by another policy).
    label : np.ndarray, shape (m,), int64
        The label shown, an index into :data:`social_affect.emotion.LABELS`.
    node : np.ndarray, shape (m,), int64
        The node where the sender felt it.
    """

    observer: np.ndarray
    sender: np.ndarray
    label: np.ndarray
    node: np.ndarray

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("observer", "sender", "label", "node"):
            array = np.asarray(getattr(self, name))
            if array.size == 0:
                array = array.astype(np.int64).reshape(0)
            if array.ndim != 1 or not np.issubdtype(array.dtype, np.integer):
                raise ValueError(
                    f"Seen.{name} must be a 1-D integer array, got {array.dtype} {array.shape}"
                )
            arrays[name] = array.astype(np.int64, copy=False)
        sizes = {a.size for a in arrays.values()}
        if len(sizes) != 1:
            raise ValueError(
                "Seen arrays must be parallel; got sizes "
                + ", ".join(f"{k}={v.size}" for k, v in arrays.items())
            )
        label = arrays["label"]
        if label.size and (label.min() < 0 or label.max() >= NUM_LABELS):
            raise ValueError(f"Seen.label must lie in 0..{NUM_LABELS - 1}, got {label}")
        for name, array in arrays.items():
            object.__setattr__(self, name, array)

    @classmethod
    def empty(cls) -> Seen:
        """Nobody saw anybody."""
        none = np.zeros(0, dtype=np.int64)
        return cls(none, none, none, none)

    @property
    def size(self) -> int:
        """m, the number of seen labels."""
        return self.observer.size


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
    seen_label_prob : np.ndarray, shape (m,)
        Empathic accuracy ``P(ℓ | k)`` of each seen label; NaN where the observer has no ToM.
    beliefs : Beliefs
        The posteriors, which are the next step's priors (B over the object is the identity).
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
    seen_label_prob: np.ndarray
    beliefs: Beliefs
    population: Population = field(repr=False)

    def q_object(self, i: int) -> np.ndarray:
        """Agent i's posterior over the object factor, shape (S_i,) (a copy)."""
        return _row(self.population, self.beliefs, i)


def _row(pop: Population, beliefs: Beliefs, i: int) -> np.ndarray:
    if not 0 <= int(i) < pop.num_agents:
        raise ValueError(f"agent index must be in 0..{pop.num_agents - 1}, got {i!r}")
    return beliefs.q[pop.group_of[i]][pop.row_of[i]].copy()


def _group_tables(world: World, detection: float, log_c: np.ndarray, absent: bool) -> NodeTables:
    """The planning tables of one group without the dense (N, N, N) B."""
    n = world.num_nodes
    next_state = move_targets(world.adjacency)
    counts = np.zeros((n, n))
    np.add.at(counts, (np.repeat(np.arange(n), n), next_state.ravel()), 1.0)
    visible = np.full((n, n + int(absent)), 1.0 - detection)
    visible[np.arange(n), np.arange(n)] = detection
    if absent:
        visible[:, -1] = 0.0
    likelihood = np.stack([visible, 1.0 - visible])  # (2, N, S)
    # the location modality (A = I, flat C) adds -ln N to every node's utility
    utility = np.tensordot(log_c, likelihood, axes=([0], [0])) - np.log(n)
    return NodeTables(
        factor=0,
        likelihood=likelihood,
        outcome_entropy=emotion.entropy(np.moveaxis(likelihood, 0, -1)),
        utility=utility,
        next_state=next_state,
        transition_counts=counts,
        static_others=True,
    )


def build_population(world: World, agents: Sequence[AgentSpec]) -> Population:
    """Group agents by (detection, preference, S) and build one set of tables per group.

    Raises
    ------
    ValueError
        If there are no agents, one is not an :class:`AgentSpec`, or its prior does not fit
        the world (a remembered node outside it, given values of another length), naming the
        agent.
    """
    agents = tuple(agents)
    if not agents:
        raise ValueError("a population needs at least one agent")
    n = world.num_nodes
    keys: dict[tuple, list[int]] = {}
    priors = []
    for i, spec in enumerate(agents):
        if not isinstance(spec, AgentSpec):
            raise ValueError(f"agent {i} must be an AgentSpec, got {type(spec).__name__}")
        try:
            priors.append(spec.prior.vector(n))
        except ValueError as error:
            raise ValueError(f"agent {i}: {error}") from None
        keys.setdefault((spec.detection, spec.preference, spec.prior.absent_state), []).append(i)
    groups = []
    group_of = np.zeros(len(agents), dtype=np.int64)
    row_of = np.zeros(len(agents), dtype=np.int64)
    for g, ((detection, _, absent), members) in enumerate(keys.items()):
        members_params = [agents[i] for i in members]
        log_c = members_params[0].log_c
        group_of[members] = g
        row_of[members] = np.arange(len(members))

        def column(name, dtype, members_params=members_params):
            return np.array([getattr(a, name) for a in members_params], dtype=dtype)

        groups.append(
            Group(
                agents=np.array(members, dtype=np.int64),
                detection=detection,
                log_c=log_c,
                num_states=n + int(absent),
                absent_state=absent,
                tables=_group_tables(world, detection, log_c, absent),
                D=np.stack([priors[i] for i in members]),
                gamma=column("gamma", float),
                alpha=column("alpha", float),
                horizon=column("horizon", np.int64),
                deterministic=np.array([a.selection == "deterministic" for a in members_params]),
                tom=column("tom", bool),
                tom_noise=column("tom_noise", float),
                standin_prior=np.array([a.tom_standin == "prior" for a in members_params]),
                contagion=column("contagion", float),
            )
        )
    return Population(
        world=world, agents=agents, groups=tuple(groups), group_of=group_of, row_of=row_of
    )


def initial_beliefs(pop: Population) -> Beliefs:
    """Every agent's D."""
    return Beliefs(q=tuple(group.D.copy() for group in pop.groups))


def _xlogx(x: np.ndarray) -> np.ndarray:
    """``x ln x`` with ``0 ln 0 = 0``."""
    x = np.asarray(x, dtype=float)
    return x * np.log(x, out=np.zeros_like(x), where=x > 0)


_TINY = np.finfo(float).tiny


def _entropy(q: np.ndarray, scratch: Scratch, name: str = "log_q") -> np.ndarray:
    """:func:`social_affect.emotion.entropy` of each row in four passes.

    ``x ln max(x, tiny)`` is ``x ln x`` for every normal x and 0 at x = 0 (and within 1e-305
    of it for subnormal x).
    """
    log_q = np.maximum(q, _TINY, out=scratch.get(name, q.shape))
    np.log(log_q, out=log_q)
    log_q *= q
    return -log_q.sum(axis=1)


def _node_efe(
    posterior: np.ndarray, n: int, p: float, log_c: np.ndarray, scratch: Scratch
) -> np.ndarray:
    """The per-node EFE ``g(i)`` of every agent, up to a constant per agent, shape (b, N).

    With ``v_i = P(visible at i) = (1 - p) m + (2p - 1) q_i`` (m the mass on present
    states), the information gain is ``H_b(v_i) - h(p) m`` and the expected utility
    ``v_i ln P(vis | C) + (1 - v_i) ln P(not | C)``, so

        g(i) = v_i ln v_i + (1 - v_i) ln(1 - v_i) - v_i (ln P(vis | C) - ln P(not | C)) + c,

    where ``c = h(p) m - ln P(not | C)`` is the same at every node. The planner's marginal
    depends on g only through ``g - min_i g``, so c is left out. The result is a scratch
    array (valid until the next call).
    """
    q_nodes = posterior[:, :n]
    shape = q_nodes.shape
    present = q_nodes.sum(axis=1)
    visible = np.multiply(q_nodes, 2.0 * p - 1.0, out=scratch.get("visible", shape))
    visible += ((1.0 - p) * present)[:, None]
    unseen = np.subtract(1.0, visible, out=scratch.get("unseen", shape))
    log_visible = scratch.get("log_visible", shape)
    log_unseen = scratch.get("log_unseen", shape)
    # v > 0 and 1 - v >= 1 - p > 0 unless p = 1 or some belief has no mass on present states
    if p >= 1.0 or not (present > 0.0).all():
        np.log(np.maximum(visible, _TINY, out=log_visible), out=log_visible)
        np.log(np.maximum(unseen, _TINY, out=log_unseen), out=log_unseen)
    else:
        np.log(visible, out=log_visible)
        np.log(unseen, out=log_unseen)
    log_unseen *= unseen
    log_visible *= visible
    log_visible += log_unseen
    visible *= float(log_c[0] - log_c[1])
    log_visible -= visible
    return log_visible


def select_actions(
    marginal: np.ndarray, alpha: np.ndarray, draws: np.ndarray, deterministic: np.ndarray
) -> np.ndarray:
    """Row-wise :func:`social_affect.planning.select_action` from given uniform draws.

    Deterministic rows take the argmax (ties to the lowest index); stochastic rows the first
    control whose cumulative ``(m / max m) ** alpha`` exceeds ``draw`` times the total, exactly
    as :func:`social_affect.planning.select_from_draw` does for one row.

    Parameters
    ----------
    marginal : np.ndarray, shape (b, U)
    alpha : np.ndarray, shape (b,)
    draws : np.ndarray, shape (b,)
    deterministic : np.ndarray, shape (b,), bool

    Returns
    -------
    np.ndarray, shape (b,), int64
    """
    action = np.argmax(marginal, axis=1).astype(np.int64)
    stochastic = np.flatnonzero(~deterministic)
    if stochastic.size:
        scaled = marginal[stochastic] / marginal[stochastic].max(axis=1, keepdims=True)
        weights = np.empty_like(scaled)
        exponents = alpha[stochastic]
        for value in np.unique(exponents):  # a scalar exponent, as the one-agent path uses
            rows = exponents == value
            weights[rows] = scaled[rows] ** float(value)
        cdf = np.cumsum(weights, axis=1)
        target = draws[stochastic] * cdf[:, -1]
        chosen = (cdf <= target[:, None]).sum(axis=1)  # searchsorted(cdf, target, "right")
        action[stochastic] = np.minimum(chosen, marginal.shape[1] - 1)
    return action


def _select_batch(
    values: np.ndarray,
    marginal: np.ndarray,
    failed: np.ndarray,
    current: np.ndarray,
    tables: NodeTables,
    alpha: np.ndarray,
    draws: np.ndarray,
    deterministic: np.ndarray,
    scratch: Scratch,
) -> np.ndarray:
    """:func:`select_actions` on the output of :func:`social_affect.planning.plan_batch`.

    A marginal row holds only D distinct values (one per successor of the current node), so
    the scaling and the power run on ``values`` (b, D) and are spread over the controls; the
    cumulative sum runs over the U controls in order, exactly as
    :func:`social_affect.planning.select_from_draw` does.
    """
    b, num_controls = marginal.shape
    action = np.empty(b, dtype=np.int64)
    if deterministic.any():
        action[deterministic] = np.argmax(marginal[deterministic], axis=1)
    generic = ~deterministic & failed  # marginals from the log path: no per-successor values
    if generic.any():
        rows = np.flatnonzero(generic)
        action[rows] = select_actions(
            marginal[rows], alpha[rows], draws[rows], np.zeros(rows.size, dtype=bool)
        )
    stochastic = ~(deterministic | failed)
    if not stochastic.any():
        return action
    every = bool(stochastic.all())
    rows = slice(None) if every else np.flatnonzero(stochastic)
    successor_values = values[rows]
    scaled = successor_values / successor_values.max(axis=1, keepdims=True)
    exponents = alpha[rows]
    first = float(exponents[0])
    if (exponents == first).all():  # a scalar exponent, as the one-agent path uses
        scaled = scaled**first
    else:
        for value in np.unique(exponents):
            chosen = exponents == value
            scaled[chosen] = scaled[chosen] ** float(value)
    count = scaled.shape[0]
    weights = tables.spread_over_controls(
        scaled, current[rows], out=scratch.get("weights", (count, num_controls))
    )
    cdf = np.cumsum(weights, axis=1, out=scratch.get("cdf", (count, num_controls)))
    target = draws[rows] * cdf[:, -1]
    below = np.less_equal(
        cdf, target[:, None], out=scratch.get("below", (count, num_controls), bool)
    )
    # searchsorted(cdf, target, "right") for each row
    action[rows] = np.minimum(np.count_nonzero(below, axis=1), num_controls - 1)
    return action


def _predicted_labels(
    b_k: np.ndarray,
    present: np.ndarray,
    sum_blogb: np.ndarray,
    b_absent: np.ndarray,
    detection: float,
    log_c: np.ndarray,
    num_states: int,
) -> tuple[np.ndarray, np.ndarray]:
    """ℓ̂(seen, k) and ℓ̂(not seen, k) for every seen label, from per-observer sums.

    For an outcome whose likelihood is ``w_k`` at x = k, ``w_r`` at the other nodes and
    ``w_a`` at "absent", ``b' = b w / Z`` with ``Z = w_k b_k + w_r R + w_a b_a`` and
    ``R = present - b_k``, and

        H(b') = ln Z - (sum_x b w ln b + sum_x b w ln w) / Z,

    where ``sum b w ln b = w_k b_k ln b_k + w_r (sum_present b ln b - b_k ln b_k)
    + w_a b_a ln b_a`` and ``sum b w ln w = b_k w_k ln w_k + R w_r ln w_r + b_a w_a ln w_a``.
    """
    p = detection
    rest = present - b_k
    p_seen = p * b_k + (1.0 - p) * rest  # P(seen | k, b); "absent" is never seen
    p_unseen = (1.0 - p) * b_k + p * rest + b_absent
    expected = p_seen * log_c[0] + p_unseen * log_c[1]
    xlogx_k, xlogx_absent = _xlogx(b_k), _xlogx(b_absent)
    prior_entropy = -(sum_blogb + xlogx_absent)
    labels = []
    for outcome, (w_k, w_r, w_a), z in (
        (0, (p, 1.0 - p, 0.0), p_seen),
        (1, (1.0 - p, p, 1.0), p_unseen),
    ):
        weighted_log_b = w_k * xlogx_k + w_r * (sum_blogb - xlogx_k) + w_a * xlogx_absent
        weighted_log_w = (
            b_k * _xlogx(np.float64(w_k)) + rest * _xlogx(np.float64(w_r))
        ) + b_absent * _xlogx(np.float64(w_a))
        with np.errstate(divide="ignore", invalid="ignore"):
            h = np.log(z) - (weighted_log_b + weighted_log_w) / z
        # an outcome the stand-in calls impossible leaves b unchanged (see social.py)
        h = np.where(z > 0, h, prior_entropy)
        arousal = emotion.arousal(h, num_states)
        _, angle = emotion.polar(log_c[outcome] - expected, arousal)
        labels.append(emotion.label_index(angle))
    return labels[0], labels[1]


_NO_PAIRS = np.zeros(0, dtype=np.int64)


class _AllPairs:
    """Marks "every seen pair" without an index array (``size`` is only tested for > 0)."""

    size = 1


_ALL_PAIRS = _AllPairs()

# log-likelihood exponents beyond this are rescaled row by row before exp (e^600 * S stays
# far below the float64 maximum, and e^-600 far above its smallest normal number)
_SAFE_EXPONENT = 600.0


def _theory_of_mind(
    group: Group,
    q: np.ndarray,
    posterior: np.ndarray,
    r: np.ndarray,
    k: np.ndarray,
    shown: np.ndarray,
    prob: np.ndarray,
    scratch: Scratch,
) -> None:
    """Multiply every label's likelihood into ``posterior`` and write its empathic accuracy.

    Parameters
    ----------
    group : Group
    q : np.ndarray, shape (g, S)
        The priors (the stand-in b is the prior, or D with ``tom_standin = "prior"``).
    posterior : np.ndarray, shape (g, S)
        The prior times the own likelihood, updated in place (not normalised).
    r, k, shown : np.ndarray, shape (m,), int
        Each seen label's observer row in the group, the node where it was felt, the label.
    prob : np.ndarray, shape (m,)
        Receives ``P(ℓ | k) = sum_x b(x) P(ℓ | x, k)``.

    Notes
    -----
    ``P(ℓ | x, k)`` takes three values (x = k, another node, absent) set by the observer's ε
    and by whether ℓ matches ``ℓ̂(seen, k)`` and ``ℓ̂(not seen, k)`` (a code 0..3), and ℓ̂
    depends on (observer, k) only. So everything is computed once per distinct (observer, k)
    "key" and label, and the labels enter only as counts per (key, label): the O(m) work is
    a few integer passes. In log space each row's sum is ``E_r`` (the "elsewhere" logs of all
    its labels) at every present node, plus ``A`` at the nodes it saw labels at, and the
    absent logs at "absent"; ``E_r`` is common to the row and cancels in the normalisation,
    so only the keyed nodes and "absent" are multiplied.
    """
    g, num_states = q.shape
    n = group.tables.num_states
    p, log_c = group.detection, group.log_c
    standin = np.where(group.standin_prior[:, None], group.D, q) if group.standin_prior.any() else q
    present = standin[:, :n].sum(axis=1)
    sum_blogb = -_entropy(standin[:, :n], scratch, "standin_log")
    b_absent = standin[:, n] if group.absent_state else np.zeros(g)
    # distinct (observer, k) keys, found without sorting through a (g, N) presence table
    key = r * n + k
    present_keys = scratch.get("present_keys", (g * n,), bool)
    present_keys[:] = False
    present_keys[key] = True
    unique_keys = np.flatnonzero(present_keys)
    position = scratch.get("key_position", (g * n,), np.int64)
    position[unique_keys] = np.arange(unique_keys.size)
    inverse = position[key]
    r_u, k_u = np.divmod(unique_keys, n)
    b_k_u = standin[r_u, k_u]
    seen_u, unseen_u = _predicted_labels(
        b_k_u, present[r_u], sum_blogb[r_u], b_absent[r_u], p, log_c, group.num_states
    )
    # the likelihood's three values per (observer, code): a (g, 4, 3) table from each ε
    eps = group.tom_noise[:, None]
    match, miss = 1.0 - eps + eps / NUM_LABELS, eps / NUM_LABELS
    m_seen = np.concatenate([miss, miss, match, match], axis=1)  # code 2 ms + mu
    m_unseen = np.concatenate([miss, match, miss, match], axis=1)
    values = np.stack(
        [p * m_seen + (1.0 - p) * m_unseen, (1.0 - p) * m_seen + p * m_unseen, m_unseen]
    ).reshape(3, g * 4)  # (value at k / elsewhere / absent, observer * 4 + code)
    logs = np.log(values)
    labels = np.arange(NUM_LABELS)
    code = 2 * (labels == seen_u[:, None]) + (labels == unseen_u[:, None])  # (keys, K)
    cell_table = r_u[:, None] * 4 + code
    at_k, elsewhere, absent_value = (np.take(table, cell_table) for table in values)
    # empathic accuracy of every (key, label), then of every seen label
    accuracy = (
        b_k_u[:, None] * at_k
        + (present[r_u] - b_k_u)[:, None] * elsewhere
        + b_absent[r_u][:, None] * absent_value
    )
    cell = inverse * NUM_LABELS + shown
    np.take(accuracy.ravel(), cell, out=prob)
    # how many of each label were read at each key
    count = np.bincount(cell, minlength=unique_keys.size * NUM_LABELS).reshape(-1, NUM_LABELS)
    log_at_k, log_elsewhere, log_absent = (np.take(table, cell_table) for table in logs)
    extra = (count * (log_at_k - log_elsewhere)).sum(axis=1)  # A at each key
    common = np.bincount(r_u, weights=(count * log_elsewhere).sum(axis=1), minlength=g)
    absent_extra = (
        np.bincount(r_u, weights=(count * log_absent).sum(axis=1), minlength=g) - common
        if group.absent_state
        else np.zeros(g)
    )
    wild = np.zeros(g, dtype=bool)
    wild[r_u[np.abs(extra) > _SAFE_EXPONENT]] = True
    wild |= np.abs(absent_extra) > _SAFE_EXPONENT
    if wild.any():  # rare (tiny ε, many labels): shift each such row's logs by its maximum
        rows = np.flatnonzero(wild)
        log_tom = np.zeros((rows.size, num_states))
        if group.absent_state:
            log_tom[:, n] = absent_extra[rows]
        where = np.flatnonzero(wild[r_u])
        slot = np.searchsorted(rows, r_u[where])
        log_tom[slot, k_u[where]] = extra[where]
        posterior[rows] *= np.exp(log_tom - log_tom.max(axis=1, keepdims=True))
        tame = np.flatnonzero(~wild[r_u])
        posterior.ravel()[r_u[tame] * num_states + k_u[tame]] *= np.exp(extra[tame])
        if group.absent_state:
            calm = ~wild
            posterior[calm, n] *= np.exp(absent_extra[calm])
        return
    posterior.ravel()[r_u * num_states + k_u] *= np.exp(extra)
    if group.absent_state:
        posterior[:, n] *= np.exp(absent_extra)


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
        if seen.observer.min() < 0 or seen.observer.max() >= b:
            raise ValueError(f"Seen.observer must lie in 0..{b - 1}, got {seen.observer}")
        if seen.sender.min() < 0:
            raise ValueError(f"Seen.sender must be agent numbers >= 0, got {seen.sender}")
        if seen.node.min() < 0 or seen.node.max() >= n:
            raise ValueError(f"Seen.node must lie in 0..{n - 1}, got {seen.node}")
    if not isinstance(beliefs, Beliefs) or len(beliefs.q) != len(pop.groups):
        raise ValueError("beliefs must come from initial_beliefs or a previous step's .beliefs")
    for group, q in zip(pop.groups, beliefs.q, strict=True):
        if q.shape != group.D.shape:
            raise ValueError(f"beliefs of shape {q.shape} do not fit a group of {group.D.shape}")
    return nodes.astype(np.int64, copy=False), visible, draws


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
    b, n = pop.num_agents, pop.num_nodes
    out = {
        name: np.empty(b)
        for name in (
            "utility",
            "expected_utility",
            "own_valence",
            "own_arousal",
            "entropy",
            "valence",
            "arousal",
            "radius",
            "angle_deg",
        )
    }
    label = np.empty(b, dtype=np.int64)
    action = np.empty(b, dtype=np.int64)
    one_group = len(pop.groups) == 1  # its rows are the agents, in order
    marginal = None if one_group else np.empty((b, n))
    seen_label_prob = np.full(seen.size, np.nan)
    social = [
        bool(seen.size) and bool(group.tom.any() or (group.contagion > 0).any())
        for group in pop.groups
    ]
    if not any(social):  # nobody reads labels: no O(m) work at all
        seen_group = seen_row = None
    elif len(pop.groups) == 1:  # one group holds every agent in order: rows are agents
        seen_group, seen_row = None, seen.observer
    else:
        seen_group, seen_row = pop.group_of[seen.observer], pop.row_of[seen.observer]
    posteriors = []
    for gi, group in enumerate(pop.groups):
        scratch = pop._scratch(gi)
        q = beliefs.q[gi]
        idx = group.agents
        rows = np.arange(idx.size)
        at, vis = nodes[idx], visible[idx]
        p, log_c = group.detection, group.log_c
        # --- own evidence: P(o_t | n_t, x) is p or 1 - p at x = n_t, the other at the other
        # nodes, and 0 (visible) or 1 at "absent"
        posterior = q * np.where(vis, 1.0 - p, p)[:, None]
        posterior[rows, at] = q[rows, at] * np.where(vis, p, 1.0 - p)
        if group.absent_state:
            posterior[:, n] = np.where(vis, 0.0, q[:, n])
        # --- theory of mind: equations (1)-(3) of social.py, three values per label
        if not social[gi]:
            pairs = tom_pairs = _NO_PAIRS
        elif seen_group is None:  # one group: every pair is this group's
            pairs = _ALL_PAIRS
            tom_pairs = pairs if group.tom.all() else np.flatnonzero(group.tom[seen_row])
        else:
            pairs = np.flatnonzero(seen_group == gi)
            tom_pairs = pairs if group.tom.all() else pairs[group.tom[seen_row[pairs]]]
        if tom_pairs is _ALL_PAIRS:
            _theory_of_mind(
                group, q, posterior, seen_row, seen.node, seen.label, seen_label_prob, scratch
            )
        elif tom_pairs.size:
            prob = np.empty(tom_pairs.size)
            r, k, shown = seen_row[tom_pairs], seen.node[tom_pairs], seen.label[tom_pairs]
            _theory_of_mind(group, q, posterior, r, k, shown, prob, scratch)
            seen_label_prob[tom_pairs] = prob
        evidence = posterior.sum(axis=1)
        if not (evidence > 0).all():
            bad = int(idx[np.flatnonzero(~(evidence > 0))[0]])
            raise ValueError(
                f"agent {bad}: observation at node {int(nodes[bad])} (visible="
                f"{bool(visible[bad])}) has zero probability under its prior"
            )
        posterior /= evidence[:, None]
        posteriors.append(posterior)
        # --- own readout: U and EU under the prior, arousal from the posterior
        prior_present = q[:, :n].sum(axis=1)
        q_at = q[rows, at]
        p_visible = (1.0 - p) * (prior_present - q_at) + p * q_at
        utility = np.where(vis, log_c[0], log_c[1])
        expected = p_visible * log_c[0] + (1.0 - p_visible) * log_c[1]
        own_valence = utility - expected
        h = _entropy(posterior, scratch)
        own_arousal = emotion.arousal(h, group.num_states)
        # --- contagion: every seen label pulls, whether or not the observer has ToM
        valence, arousal = own_valence, own_arousal
        if pairs is _ALL_PAIRS:
            pair_cells = seen_row * NUM_LABELS + seen.label
        elif pairs.size:
            pair_cells = seen_row[pairs] * NUM_LABELS + seen.label[pairs]
        if pairs.size and (group.contagion > 0).any():  # lambda = 0 gives the own point exactly
            per_label = np.bincount(pair_cells, minlength=idx.size * NUM_LABELS).reshape(
                idx.size, NUM_LABELS
            )
            count = per_label.sum(axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                mean_cos = (per_label * LABEL_UNIT_VECTORS[:, 0]).sum(axis=1) / count
                mean_sin = (per_label * LABEL_UNIT_VECTORS[:, 1]).sum(axis=1) / count
            resultant = np.hypot(mean_cos, mean_sin)
            pull = (count > 0) & (resultant >= NO_PULL_RESULTANT)
            if pull.any():
                scale = np.hypot(own_valence[pull], own_arousal[pull]) / resultant[pull]
                lam = group.contagion[pull]
                valence, arousal = own_valence.copy(), own_arousal.copy()
                valence[pull] = (1.0 - lam) * own_valence[pull] + lam * (scale * mean_cos[pull])
                arousal[pull] = (1.0 - lam) * own_arousal[pull] + lam * (scale * mean_sin[pull])
        radius, angle = emotion.polar(valence, arousal)
        # --- planning on the posterior: g(i) in O(N) per agent, then the recursion
        node_efe = _node_efe(posterior, n, p, log_c, scratch)
        successor_values, group_marginal, failed = plan_batch(
            node_efe[:, None, :], at, group.tables, group.gamma, group.horizon, scratch
        )
        action[idx] = _select_batch(
            successor_values,
            group_marginal,
            failed,
            at,
            group.tables,
            group.alpha,
            draws[idx],
            group.deterministic,
            scratch,
        )
        if one_group:
            marginal = group_marginal
        else:
            marginal[idx] = group_marginal
        for name, value in (
            ("utility", utility),
            ("expected_utility", expected),
            ("own_valence", own_valence),
            ("own_arousal", own_arousal),
            ("entropy", h),
            ("valence", valence),
            ("arousal", arousal),
            ("radius", radius),
            ("angle_deg", angle),
        ):
            out[name][idx] = value
        label[idx] = emotion.label_index(angle)
    return PopulationStep(
        **out,
        label=label,
        action=action,
        marginal=marginal,
        seen_label_prob=seen_label_prob,
        beliefs=Beliefs(q=tuple(posteriors)),
        population=pop,
    )
