"""A population's agents grouped by shared tables, and their beliefs.

Agents with the same detection, preference and number of object states S share one
:class:`Group`: one set of planning tables (:func:`.tables.group_tables`) and one row per
agent in every per-group array.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..planning import NodeTables, Scratch
from ..precision import PRECISIONS
from ..spec import AgentSpec
from ..worlds import World
from .tables import group_tables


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
    deterministic, tom, standin_prior, tracked : np.ndarray, shape (g,), bool
        ``tracked``: ``tom_model == "tracked"``.
    precision_mode : np.ndarray, shape (g,), int64
        Index into :data:`social_affect.precision.PRECISIONS` (0 fixed).
    precision_rate, precision_anchor, gamma_min, gamma_max : np.ndarray, shape (g,), float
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
    tracked: np.ndarray
    # affective precision (social_affect.precision)
    precision_mode: np.ndarray
    precision_rate: np.ndarray
    precision_anchor: np.ndarray
    gamma_min: np.ndarray
    gamma_max: np.ndarray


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
    reads_tracked : np.ndarray, shape (b,), bool
        Agents with theory of mind and ``tom_model = "tracked"`` (who keep visit records).
    mood_rate : np.ndarray, shape (b,), float
        ρ of each agent (:mod:`social_affect.mood`).
    """

    world: World
    agents: tuple[AgentSpec, ...]
    groups: tuple[Group, ...]
    group_of: np.ndarray
    row_of: np.ndarray
    reads_tracked: np.ndarray
    mood_rate: np.ndarray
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


# a visit key is ``(observer * SENDER_LIMIT + sender) * N + node``, in int64
SENDER_LIMIT = 2**24


@dataclass(frozen=True, eq=False)
class Visits:
    """The tracked readers' visit records (:mod:`social_affect.tracked`), population-wide.

    Attributes
    ----------
    table : np.ndarray, shape (3, v), int64
        One column per (observer, sender, node) with a visit seen, in increasing key order;
        its rows are :attr:`key`, :attr:`count` and :attr:`last` (one array, so a step's new
        entries go in with one insertion).
    """

    table: np.ndarray

    @property
    def key(self) -> np.ndarray:
        """(v,): ``(observer * SENDER_LIMIT + sender) * N + node``, increasing, observer a
        population row and sender the caller's agent number, so one pair's records are
        contiguous."""
        return self.table[0]

    @property
    def count(self) -> np.ndarray:
        """(v,): how many labels the observer saw the sender feel at that node."""
        return self.table[1]

    @property
    def last(self) -> np.ndarray:
        """(v,): the step (population steps counted from 0) at which it last saw one there."""
        return self.table[2]

    @classmethod
    def empty(cls) -> Visits:
        """No visit seen yet."""
        return cls(np.zeros((3, 0), dtype=np.int64))

    @staticmethod
    def pair_base(observers: np.ndarray, senders: np.ndarray, n: int) -> np.ndarray:
        """The key of each (observer, sender) pair's node 0, shape (m,)."""
        return (observers.astype(np.int64) * SENDER_LIMIT + senders) * n

    def record(self, observer: int, sender: int, n: int) -> dict[int, int]:
        """One pair's record, ``{node: count}`` (a plain dict, for tests and references)."""
        base = int(self.pair_base(np.array([observer]), np.array([sender]), n)[0])
        lo, hi = np.searchsorted(self.key, [base, base + n])
        nodes, counts = self.key[lo:hi] - base, self.count[lo:hi]
        return {int(k): int(c) for k, c in zip(nodes, counts, strict=True)}


@dataclass(frozen=True, eq=False)
class Beliefs:
    """Every agent's belief over the object factor, one ``(g, S)`` array per group, the
    tracked readers' visit records, and every agent's mood."""

    q: tuple[np.ndarray, ...]
    visits: Visits = field(default_factory=Visits.empty)
    t: int = 0
    """How many steps led to these beliefs (0 for :func:`initial_beliefs`)."""
    beta: tuple[np.ndarray, ...] | None = None
    """``1 / gamma`` of each group's agents before this step (None: ``1 / Group.gamma``)."""
    mood: tuple[np.ndarray, np.ndarray] | None = None
    """Every agent's mood (valence, arousal), shape (b,) each, after the last step; None
    before the first (:mod:`social_affect.mood`: m_0 is the first felt point)."""
    node_efe: tuple[np.ndarray | None, ...] | None = None
    """Per group, the per-node EFE of ``q`` (:func:`.acting.node_efe`, shape (g, N)) where the
    group has ``precision = "affective_charge"`` agents, else None: the last step computed it
    for its plan, and this step's prior is that posterior, so AC's ``q_pi0 · G`` reuses it.
    None (as from :func:`initial_beliefs`) means "compute it"."""

    def group_beta(self, pop: Population, group: int) -> np.ndarray:
        """Group ``group``'s beta, shape (g,)."""
        if self.beta is None:
            return 1.0 / pop.groups[group].gamma
        return self.beta[group]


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
                tables=group_tables(world, detection, log_c, absent),
                D=np.stack([priors[i] for i in members]),
                gamma=column("gamma", float),
                alpha=column("alpha", float),
                horizon=column("horizon", np.int64),
                deterministic=np.array([a.selection == "deterministic" for a in members_params]),
                tom=column("tom", bool),
                tom_noise=column("tom_noise", float),
                standin_prior=np.array([a.tom_standin == "prior" for a in members_params]),
                contagion=column("contagion", float),
                tracked=np.array([a.tom_model == "tracked" for a in members_params]),
                precision_mode=np.array(
                    [PRECISIONS.index(a.precision) for a in members_params], dtype=np.int64
                ),
                precision_rate=column("precision_rate", float),
                precision_anchor=column("precision_anchor", float),
                gamma_min=column("gamma_min", float),
                gamma_max=column("gamma_max", float),
            )
        )
    reads_tracked = np.array([a.tom and a.tom_model == "tracked" for a in agents])
    if reads_tracked.any() and len(agents) * SENDER_LIMIT * n >= 2**62:
        raise ValueError(
            f"tracked theory of mind keys (observer, sender, node) in int64: {len(agents)} "
            f'agents on {n} nodes is too many; use tom_model = "like_me"'
        )
    return Population(
        world=world,
        agents=agents,
        groups=tuple(groups),
        group_of=group_of,
        row_of=row_of,
        reads_tracked=reads_tracked,
        mood_rate=np.array([a.mood_rate for a in agents], dtype=float),
    )


def initial_beliefs(pop: Population) -> Beliefs:
    """Every agent's D."""
    return Beliefs(q=tuple(group.D.copy() for group in pop.groups))
