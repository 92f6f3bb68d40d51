"""A population and each agent's plain reference, stepped side by side (shared by tests).

Each step every agent sees the next two agents' labels (random labels, felt where those
agents stand); the batched step's choice moves everyone, and every agent's reference is fed
its own prior and beta, so the two must agree at every step for the walk to stay together.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np

from social_affect.population import Seen, build_population, initial_beliefs, population_step
from social_affect.social import reference_step
from social_affect.spec import AgentSpec
from social_affect.worlds import World, move_targets


def walk_against_reference(
    world: World,
    agents: Sequence[AgentSpec],
    start: Sequence[int],
    steps: int,
    seed: int,
    object_node: int,
) -> Iterator[tuple[object, int, object, object]]:
    """Yield ``(pop, i, batched, ref)`` for every agent i at every step (batched: the
    population step; ref: agent i's :func:`social_affect.social.reference_step`)."""
    pop = build_population(world, agents)
    beliefs = initial_beliefs(pop)
    count = len(agents)
    priors = [a.prior.vector(world.num_nodes) for a in agents]
    betas = [1.0 / a.gamma for a in agents]
    rng = np.random.default_rng(seed)
    targets = move_targets(world.adjacency)
    nodes = np.array(start, dtype=np.int64)
    for _ in range(steps):
        visible = nodes == object_node
        observer = np.repeat(np.arange(count), 2)
        sender = (observer + 1 + np.tile([0, 1], count)) % count
        seen = Seen(observer, sender, rng.integers(0, 8, observer.size), nodes[sender])
        draws = rng.random(count)
        batched = population_step(pop, beliefs, nodes, visible, seen, draws)
        for i, agent in enumerate(agents):
            mine = seen.observer == i
            ref = reference_step(
                world,
                agent,
                priors[i],
                int(nodes[i]),
                bool(visible[i]),
                seen.label[mine],
                seen.node[mine],
                float(draws[i]),
                beta=betas[i],
            )
            yield pop, i, batched, ref
            priors[i], betas[i] = ref.q_object, ref.beta
        beliefs = batched.beliefs
        nodes = targets[nodes, batched.action]
