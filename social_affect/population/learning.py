r"""Every agent's Dirichlet counts over the object states, updated at an episode's end, batched.

The rule is :mod:`social_affect.learning`'s, applied to all agents of a population at once:
per agent i with counts ``a_i`` (shape (S,)), final posterior ``q_i`` and summed episode
valence ``V_i``,

    eta_i = eta_i (1 - tanh(V_i))  if learning_i = "valence" else eta_i,
    a_i  <- (1 - omega_i) a_i + eta_i q_i,

and the next episode's prior is ``D_i = a_i / sum(a_i)``. The counts are held like
:class:`~social_affect.population.Beliefs` holds its posteriors: one ``(g, S)`` array per
group of the population (the groups' S may differ: N, or N + 1 with an absent state), so an
update is a few array operations per group and no loop over agents.
:func:`social_affect.learning.update_counts` and :func:`social_affect.learning.episode_rate`
are the per-agent reference, and this equals them (tests/test_learning.py).
"""

from __future__ import annotations

import numpy as np

from ..learning import LEARNINGS
from .groups import Population

Counts = tuple[np.ndarray, ...]
"""Dirichlet counts, one ``(g, S)`` array per group of a population, rows in group order."""


def initial_counts(pop: Population) -> Counts:
    """Every agent's first counts, ``a_0 = D`` (a total concentration of 1)."""
    return tuple(group.D.copy() for group in pop.groups)


def _settings(pop: Population, group: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The group's (eta, omega, modulated-by-valence) per agent, shape (g,) each."""
    specs = [pop.agents[i] for i in pop.groups[group].agents.tolist()]
    for spec in specs:
        if spec.learning not in LEARNINGS:
            raise ValueError(f"learning must be one of {LEARNINGS}, got {spec.learning!r}")
    rate = np.array([s.learning_rate for s in specs], dtype=float)
    forget = np.array([s.learning_forget for s in specs], dtype=float)
    by_valence = np.array([s.learning == "valence" for s in specs])
    return rate, forget, by_valence


def update_population_counts(
    pop: Population, counts: Counts, q_final: Counts, valence: np.ndarray
) -> Counts:
    """One episode's Dirichlet update of every agent's counts.

    Parameters
    ----------
    pop : Population
        The agents (their ``learning``, ``learning_rate`` and ``learning_forget``).
    counts : tuple of np.ndarray, shape (g, S) per group
        The counts before the update (all > 0).
    q_final : tuple of np.ndarray, shape (g, S) per group
        Each agent's final posterior over the object in the episode.
    valence : np.ndarray, shape (b,)
        Each agent's summed felt valence over the episode, ``V_i``, in population order.

    Returns
    -------
    tuple of np.ndarray, shape (g, S) per group
        Fresh arrays.
    """
    valence = np.asarray(valence, dtype=float)
    if valence.shape != (pop.num_agents,):
        raise ValueError(f"valence must have shape ({pop.num_agents},), got {valence.shape}")
    if len(counts) != len(pop.groups) or len(q_final) != len(pop.groups):
        raise ValueError(f"counts and q_final must hold one array per group ({len(pop.groups)})")
    out = []
    for g, group in enumerate(pop.groups):
        a, q = np.asarray(counts[g], dtype=float), np.asarray(q_final[g], dtype=float)
        if a.shape != group.D.shape or q.shape != group.D.shape:
            raise ValueError(
                f"group {g}: counts {a.shape} and q_final {q.shape} must be {group.D.shape}"
            )
        rate, forget, by_valence = _settings(pop, g)
        modulated = rate * (1.0 - np.tanh(valence[group.agents]))
        rate = np.where(by_valence, modulated, rate)
        out.append((1.0 - forget)[:, None] * a + rate[:, None] * q)
    return tuple(out)


def counts_priors(counts: Counts) -> Counts:
    """Each agent's next prior ``D = a / sum(a)``, per group (fresh arrays)."""
    return tuple(a / a.sum(axis=1, keepdims=True) for a in counts)


def agent_row(pop: Population, counts: Counts, i: int) -> np.ndarray:
    """Agent i's counts, shape (S_i,) (a view)."""
    return counts[pop.group_of[i]][pop.row_of[i]]
