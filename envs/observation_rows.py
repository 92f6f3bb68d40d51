"""The observation dicts of ``social_search_v0``, and reading their stacked rows back.

The env builds every agent's ``others_*`` entries (shape (n - 1,) each) as row views of one
(agents, n - 1) array per key and step, and returns the per-agent dicts in an
:class:`Observations`, a plain ``dict`` that also keeps those arrays. A policy stepping many
agents at once (``experiments.simulation.SocialPolicy``) reads them back with
:func:`stacked_rows` instead of stacking n rows again; anything else (another env's dicts,
edited or replaced entries) falls back to stacking, so the result is always what the dicts
hold. Kept apart from the env so a policy can use it without importing Gymnasium.
"""

from __future__ import annotations

import operator
from collections.abc import Mapping
from typing import Any

import numpy as np

SLOT_KEYS: tuple[str, ...] = ("others_labels", "others_locations", "others_label_nodes")
"""The per-agent ``others_*`` keys, in the observation dict's order."""


class Observations(dict):
    """The observations of one ``reset`` or ``step``: a plain ``dict`` from agent name to
    that agent's observation dict, which also keeps the stacked ``others_*`` arrays the
    agents' entries are row views of (read back by :func:`stacked_rows`).

    Parameters
    ----------
    names : list of str
        The agents, in the order of the stacked arrays' rows.
    dicts : list of dict
        Their observation dicts.
    stacked : dict of str to (np.ndarray, list of np.ndarray)
        Per ``others_*`` key, the (len(names), n - 1) array and the row views of it that
        ``dicts`` hold under that key.
    """

    def __init__(
        self,
        names: list[str],
        dicts: list[dict[str, Any]],
        stacked: dict[str, tuple[np.ndarray, list[np.ndarray]]],
    ) -> None:
        super().__init__(zip(names, dicts, strict=True))
        self._stacked = stacked
        self._names = names
        self._rows: dict[str, int] | None = None

    def _row(self, name: str) -> int:
        """The stacked arrays' row of ``name`` (KeyError for an agent not among them)."""
        if self._rows is None:
            self._rows = {agent: k for k, agent in enumerate(self._names)}
        return self._rows[name]


def stacked_rows(observations: Mapping[str, Any], names: list[str], key: str) -> np.ndarray | None:
    """The ``key`` entries of the agents ``names`` stacked, shape (len(names), n - 1), read
    without a per-agent copy when this env made them; None otherwise.

    Not None only when ``observations`` is an :class:`Observations` of this env and every
    named agent's ``observations[name][key]`` is still the very row view the env handed out
    (a replaced entry or dict fails the check). The rows are read from the array they are
    views of, so the result always equals ``np.stack([observations[a][key] for a in
    names])``, also after in-place edits of the views.
    """
    if not isinstance(observations, Observations) or key not in observations._stacked:
        return None
    block, views = observations._stacked[key]
    everyone = names == observations._names
    try:
        given = [observations[name][key] for name in names]
        picked = views if everyone else [views[observations._row(name)] for name in names]
    except (KeyError, IndexError, TypeError):  # not this env's agent, dict or entry
        return None
    if not all(map(operator.is_, given, picked)):
        return None
    if everyone:
        return block
    return block[np.array([observations._row(name) for name in names], dtype=np.int64)]


__all__ = ["SLOT_KEYS", "Observations", "stacked_rows"]
