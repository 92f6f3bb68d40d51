"""Node tables the local-recursion tests share."""

from __future__ import annotations

import numpy as np

from social_affect.planning import NodeTables, node_tables
from social_affect.scenarios import search_model
from social_affect.spec import AgentSpec
from social_affect.worlds import grid_world, random_world


def ring_without_stay(n: int) -> NodeTables:
    """A ring whose two controls always move (no self-loops): the sets reachable in l moves
    alternate in parity, so the levels are not prefixes of one another or of the union."""
    next_state = np.stack([(np.arange(n) - 1) % n, (np.arange(n) + 1) % n], axis=1)
    counts = np.zeros((n, n))
    np.add.at(counts, (np.repeat(np.arange(n), 2), next_state.ravel()), 1.0)
    return NodeTables(
        factor=0,
        likelihood=np.ones((1, n, 1)),
        outcome_entropy=np.zeros((n, 1)),
        utility=np.zeros((n, 1)),
        next_state=next_state,
        transition_counts=counts,
        static_others=True,
    )


KERNEL_TABLES = {
    "grid": lambda: node_tables(search_model(grid_world(7, 6), AgentSpec())),
    "random": lambda: node_tables(
        search_model(random_world(15, 0.2, np.random.default_rng(3)), AgentSpec())
    ),
    "ring": lambda: ring_without_stay(12),
}
"""Builders of the three tables the kernel tests run on: a 7x6 grid, a random 15-node graph,
and the 12-node ring without self-loops."""
