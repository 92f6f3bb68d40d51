"""Many search agents stepped at once, over a leading agent axis ``b``.

One call of :func:`population_step` does, for every agent, what :func:`social_affect.agent
.agent_step` does for one (inference, readout, planning, action selection) plus the social
channel of :mod:`social_affect.social` (theory of mind and contagion), in vectorised numpy:
the only Python loop is over *groups*, the agents sharing one set of tables (the same
detection, preference and number of object states on the population's graph).

The model's structure makes every per-agent cost O(N + S):

* location is observed exactly, so the object posterior is ``prior * P(o_t | n_t, x)``
  normalised (:mod:`.inference`);
* ``P(visible at i) = (1 - p) m + (2p - 1) q_i`` with m the belief's mass on present states,
  and every present state's outcome has the same entropy ``h(p)``, so the per-node EFE is
  ``g(i) = -(H[P(o | i)] - h(p) m) - E[ln P(o | C)]`` at O(N) per agent, with no (N, S) table
  (:mod:`.acting`);
* a seen label's likelihood takes three values (x = k, x another node, absent), and the
  stand-in's reweighted entropy follows in O(1) per label from per-observer sums: ToM costs
  O(m + b S) for m seen labels (:mod:`.tom`);
* planning is :func:`social_affect.planning.plan_batch` with one gamma and one horizon per
  agent, on one transition table per graph (O(N^2), never O(N^3); :mod:`.tables`); its last
  steps run along the paths from each agent's node, and selection works on the D successor
  values.

Large temporaries are reused from step to step (one :class:`~social_affect.planning.Scratch`
per group and thread); what a step returns is always fresh.

Modules: :mod:`.groups` (Population, Group, Beliefs, build_population), :mod:`.tables`,
:mod:`.seen` (Seen, which labels each group reads), :mod:`.inference` (own evidence and
readout), :mod:`.tom` (the like-me reader), :mod:`.tracked` (the tracked reader, whose visit
records ride in :class:`Beliefs`), :mod:`.contagion`, :mod:`.acting` (planning and selection) and
:mod:`.step` (population_step, composing them).

Arrays: ``b`` agents, ``N`` nodes, ``S`` object states of a group (N or N + 1), ``m`` seen
labels (sparse pairs).
"""

from .acting import select_actions
from .groups import Beliefs, Group, Population, build_population, initial_beliefs
from .seen import Seen
from .step import PopulationStep, population_step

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
