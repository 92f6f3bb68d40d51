"""Who sees whom in one observation of the shared search world, sparse (COO pairs).

:func:`seen_pairs` lists only the (observer, sender) pairs actually seen, from per-node lists:
the present agents sorted by node (a counting sort) and each node's ball as CSR rows of the
within-radius table. Its time and memory are O(agents x agents seen), never agents squared.
Re-exported by :mod:`envs.social_search`, whose engine it belongs to.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from social_affect.jit import kernel

from .config import NOT_SEEN

if TYPE_CHECKING:
    from .config import SocialSearchConfig
    from .social_search import WorldState


@dataclass(frozen=True, eq=False)
class SeenView:
    """The (observer, sender) pairs seen in one observation, as parallel arrays (COO form).

    Every array has shape (m,), dtype int64, read-only; pairs are sorted by observer, then
    sender. Pair p says: agent ``observer[p]`` sees agent ``sender[p]`` in this observation.

    Attributes
    ----------
    observer, sender : np.ndarray
        Agent indices; never equal.
    label : np.ndarray
        The label the sender displayed in the last step (``others_labels``), ``K`` when it
        displayed nothing (at reset, or with displays off).
    label_node : np.ndarray
        Where that label was felt, the sender's node before its move
        (``others_label_nodes``), ``N`` when there is no label.
    sender_node : np.ndarray
        Where the sender is now (``others_locations``).

    Notes
    -----
    The view is the world's account; which of its columns an agent actually observes depends
    on the configuration (labels need ``displays``, nodes need ``observe_locations``).
    """

    observer: np.ndarray
    sender: np.ndarray
    label: np.ndarray
    label_node: np.ndarray
    sender_node: np.ndarray

    def __post_init__(self) -> None:
        for name in ("observer", "sender", "label", "label_node", "sender_node"):
            getattr(self, name).setflags(write=False)

    def __len__(self) -> int:
        return int(self.observer.shape[0])

    @classmethod
    def empty(cls) -> SeenView:
        """No pair seen."""
        return cls(*(np.empty(0, dtype=np.int64) for _ in range(5)))

    def labelled(self) -> SeenView:
        """Only the pairs whose sender displayed a label (``label < K``), order kept."""
        keep = self.label != NOT_SEEN
        if keep.all():
            return self
        return SeenView(
            self.observer[keep],
            self.sender[keep],
            self.label[keep],
            self.label_node[keep],
            self.sender_node[keep],
        )


def seen_pairs(config: SocialSearchConfig, state: WorldState) -> SeenView:
    """Who sees whom in the observation of ``state``: :func:`seen_pairs_numpy`'s pairs, made
    for ``"radius"`` and ``"colocated"`` by one kernel (:func:`_pairs_kernel`: the per-node
    lists and every observer's pairs, in two passes over the agents and the pairs)."""
    mode = config.observe_others
    if mode not in ("radius", "colocated") or not (config.displays or config.observe_locations):
        return seen_pairs_numpy(config, state)
    if mode == "radius":
        ball_start, ball_nodes = config.within_radius_lists
    else:  # u's ball is u itself
        ball_start = np.arange(config.num_nodes + 1, dtype=np.int64)
        ball_nodes = ball_start[:-1]
    columns = _pairs_kernel(
        np.ascontiguousarray(state.positions, dtype=np.int64),
        np.ascontiguousarray(state.present, dtype=np.bool_),
        np.ascontiguousarray(ball_start, dtype=np.int64),
        np.ascontiguousarray(ball_nodes, dtype=np.int64),
        np.ascontiguousarray(state.displayed, dtype=np.int64),
        np.ascontiguousarray(state.display_nodes, dtype=np.int64),
    )
    return SeenView(*columns)


@kernel
def _pairs_kernel(positions, present, ball_start, ball_nodes, displayed, display_nodes):
    """The five :class:`SeenView` columns (``.py_func`` is the same loop, uncompiled).

    The present agents by node (a stable counting sort: index order within a node); for each
    occupied node u, the agents at the nodes of u's ball, sorted (one list per node); then
    each present observer, in index order, takes its node's list without itself.
    """
    num_nodes = ball_start.shape[0] - 1
    num_agents = positions.shape[0]
    at_node = np.zeros(num_nodes, dtype=np.int64)
    for i in range(num_agents):
        if present[i]:
            at_node[positions[i]] += 1
    node_start = np.zeros(num_nodes + 1, dtype=np.int64)
    for u in range(num_nodes):
        node_start[u + 1] = node_start[u] + at_node[u]
    by_node = np.empty(node_start[num_nodes], dtype=np.int64)
    fill = node_start[:num_nodes].copy()
    for i in range(num_agents):
        if present[i]:
            by_node[fill[positions[i]]] = i
            fill[positions[i]] += 1
    # one list per occupied node: the agents of its ball, increasing
    list_start = np.zeros(num_nodes + 1, dtype=np.int64)
    for u in range(num_nodes):
        size = 0
        if at_node[u]:
            for k in range(ball_start[u], ball_start[u + 1]):
                size += at_node[ball_nodes[k]]
        list_start[u + 1] = list_start[u] + size
    member = np.empty(list_start[num_nodes], dtype=np.int64)
    for u in range(num_nodes):
        if at_node[u]:
            j = list_start[u]
            for k in range(ball_start[u], ball_start[u + 1]):
                w = ball_nodes[k]
                for a in range(node_start[w], node_start[w + 1]):
                    member[j] = by_node[a]
                    j += 1
            member[list_start[u] : list_start[u + 1]].sort()
    total = 0
    for i in range(num_agents):
        if present[i]:
            u = positions[i]
            total += list_start[u + 1] - list_start[u] - 1
    observer = np.empty(total, dtype=np.int64)
    sender = np.empty(total, dtype=np.int64)
    label = np.empty(total, dtype=np.int64)
    label_node = np.empty(total, dtype=np.int64)
    sender_node = np.empty(total, dtype=np.int64)
    p = 0
    for i in range(num_agents):
        if present[i]:
            u = positions[i]
            for k in range(list_start[u], list_start[u + 1]):
                j = member[k]
                if j != i:
                    observer[p] = i
                    sender[p] = j
                    label[p] = displayed[j]
                    label_node[p] = display_nodes[j]
                    sender_node[p] = positions[j]
                    p += 1
    return observer, sender, label, label_node, sender_node


def seen_pairs_numpy(config: SocialSearchConfig, state: WorldState) -> SeenView:
    """Who sees whom in the observation of ``state``, sparse: only the pairs actually seen.

    Observers and senders are the agents that receive this observation (``state.present``:
    everyone at reset, afterwards the agents that acted in the last step), so the view holds
    exactly what the PettingZoo observation dicts show in their ``others_*`` slots. Nobody is
    seen when ``observe_others`` is ``"none"`` or when neither displays nor locations are
    observed.

    Agents are grouped by node (a counting sort of the present agents by node, one CSR
    "agents at node w" list). For each occupied node u, the senders an observer there sees are
    the agents at the nodes of u's ball (within ``radius`` hops: the CSR rows of
    :attr:`~envs.config.SocialSearchConfig.within_radius_lists`; u itself for
    ``"colocated"``), in index order; each observer then takes its node's list without
    itself. Cost O(U·d + L + m) in time and memory for U occupied nodes of balls of d nodes,
    L = the sum of the occupied nodes' list lengths (at most m + n) and m pairs: no (n, n)
    or (U, n) table, and no Python loop over agents or nodes. ``"everyone"`` lists every
    present agent for every observer (m = n (n - 1), as the mode says).

    Parameters
    ----------
    config : SocialSearchConfig
    state : WorldState

    Returns
    -------
    SeenView
        Pairs sorted by observer, then sender.
    """
    mode = config.observe_others
    if mode == "none" or not (config.displays or config.observe_locations):
        return SeenView.empty()
    positions, present = state.positions, state.present
    observers = np.flatnonzero(present)
    if observers.size == 0:
        return SeenView.empty()
    if mode == "everyone":
        group = np.zeros(observers.size, dtype=np.int64)
        member = observers  # one list, every present agent, in index order
        group_start = np.zeros(1, dtype=np.int64)
        group_size = np.array([observers.size], dtype=np.int64)
    else:
        group, member, group_start, group_size = _node_lists(config, positions, observers)
    sizes = group_size[group]  # (b,) each observer's list, itself included
    total = int(sizes.sum())
    offsets = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    observer = np.repeat(observers, sizes)
    sender = member[np.repeat(group_start[group], sizes) + offsets]
    keep = sender != observer  # exactly one self-pair per observer
    observer, sender = observer[keep], sender[keep].astype(np.int64, copy=False)
    return SeenView(
        observer=observer,
        sender=sender,
        label=state.displayed[sender],
        label_node=state.display_nodes[sender],
        sender_node=state.positions[sender],
    )


def _node_lists(
    config: SocialSearchConfig, positions: np.ndarray, agents: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The agents each occupied node's observers see (``"radius"`` or ``"colocated"``).

    Parameters
    ----------
    config : SocialSearchConfig
    positions : np.ndarray, shape (n,), int64
    agents : np.ndarray, shape (a,), int64
        The present agents, increasing (observers and senders alike).

    Returns
    -------
    group : np.ndarray, shape (a,), int64
        Each agent's occupied node, as an index 0..U-1 into the lists.
    member : np.ndarray, shape (L,), int64
        The lists, concatenated: list u is ``member[start[u]:start[u] + size[u]]``, the
        agents at the nodes of u's ball, increasing.
    start, size : np.ndarray, shape (U,), int64
    """
    num_nodes = config.num_nodes
    where = positions[agents]
    # agents by node: a stable counting sort keeps index order within a node
    by_node = agents[np.argsort(where, kind="stable")]
    at_node = np.bincount(where, minlength=num_nodes)
    node_start = np.cumsum(at_node) - at_node
    occupied = np.flatnonzero(at_node)  # (U,)
    group = np.searchsorted(occupied, where)
    if config.observe_others == "colocated":
        return group, by_node, node_start[occupied], at_node[occupied]
    ball_start, ball_nodes = config.within_radius_lists
    # every (occupied node u, node w of its ball), then every agent at w
    ball_size = ball_start[occupied + 1] - ball_start[occupied]
    ball_u = np.repeat(np.arange(occupied.size), ball_size)
    ball_w = ball_nodes[_ranges(ball_start[occupied], ball_size)]
    count = at_node[ball_w]
    member_u = np.repeat(ball_u, count)
    member = by_node[_ranges(node_start[ball_w], count)]
    # one sort of (u, agent) keys puts each list in index order
    n = positions.shape[0]
    keys = np.sort(member_u * n + member)
    size = np.bincount(ball_u, weights=count, minlength=occupied.size).astype(np.int64)
    return group, keys % n, np.cumsum(size) - size, size


def _ranges(starts: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """``concatenate([arange(s, s + k) for s, k in zip(starts, sizes)])``, without a loop."""
    total = int(sizes.sum())
    ends = np.cumsum(sizes)
    return np.arange(total, dtype=np.int64) + np.repeat(starts - (ends - sizes), sizes)
