"""The planning tables one group shares: one per (graph, detection, preference, S)."""

from __future__ import annotations

import numpy as np

from .. import emotion
from ..planning import NodeTables
from ..worlds import World, move_targets


def group_tables(world: World, detection: float, log_c: np.ndarray, absent: bool) -> NodeTables:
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
