"""Node tables the local-recursion tests share."""

from __future__ import annotations

import numpy as np

from social_affect.planning import NodeTables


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
