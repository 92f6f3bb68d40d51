"""The paper's five search scenarios as frozen values, and the model each one implies.

A :class:`SearchScenario` says everything a run needs: the world, where the agent starts,
where the object really is, the agent (an :class:`social_affect.spec.AgentSpec`: its prior D,
whether its object factor has an "absent" state, its planner's settings) and the run length.
docs/design.md ("The search task and the agent's model") gives the values.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .model import GenerativeModel, visibility_likelihood
from .spec import AgentSpec, Prior, object_prior
from .validation import require_int
from .worlds import World, location_transitions, paper_world

__all__ = [
    "PAPER_SCENARIOS",
    "SearchScenario",
    "get_scenario",
    "object_prior",
    "scenario_model",
    "scenario_world",
    "search_model",
]


@dataclass(frozen=True)
class SearchScenario:
    """One search task: the world, the truth, and the agent who searches it.

    Attributes
    ----------
    name : str
        Identifier used in traces (``paper_s1`` ...).
    description : str
        One line for reports.
    num_steps : int
        Rows per run T (observations t = 0..T-1; T - 1 moves are taken).
    start_node : int
        Where the agent starts (renumbered index).
    object_node : int or None
        Where the object really is; None when it is absent from the world.
    agent : AgentSpec
        The agent's model and settings (its prior D, detection, preference, planner).
    paper_narrative : str
        The paper's Table 2 row for this scenario (empty for non-paper scenarios).
    """

    name: str
    description: str
    num_steps: int
    start_node: int = 0
    object_node: int | None = 5
    agent: AgentSpec = field(default_factory=AgentSpec)
    paper_narrative: str = ""

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("scenario name must be non-empty")
        require_int("num_steps", self.num_steps, 1)
        require_int("start_node", self.start_node, 0)
        if self.object_node is not None:
            require_int("object_node", self.object_node, 0)
        if not isinstance(self.agent, AgentSpec):
            raise ValueError(f"agent must be an AgentSpec, got {type(self.agent).__name__}")
        if self.object_node is None and self.agent.never_seeing_is_impossible():
            raise ValueError(
                "an absent object needs detection < 1 or an 'absent' state in the agent's model "
                "(absent_state=True): with detection 1 and no absent state, never seeing it is "
                "impossible under the model"
            )

    def with_horizon(self, horizon: int) -> SearchScenario:
        """The same scenario planned with another horizon."""
        return replace(self, agent=replace(self.agent, horizon=horizon))


def search_model(world: World, agent: AgentSpec, start_node: int = 0) -> GenerativeModel:
    """An agent's generative model of a search on a world.

    Factors: 0 = own location (N states, controllable with N "go to k" actions, D one-hot at
    ``start_node``), 1 = object location (N states, plus "absent" when the prior has the
    absent state; B = identity; D from ``agent.prior``). Modalities: 0 = own location
    (A = identity), 1 = object visible / not visible, with the agent's detection.
    """
    n = world.num_nodes
    if not 0 <= start_node < n:
        raise ValueError(f"start node {start_node} is not in the graph (0..{n - 1})")
    D_object = agent.prior.vector(n)
    absent = agent.prior.absent_state
    num_object = D_object.size
    D_location = np.zeros(n)
    D_location[start_node] = 1.0
    object_names = tuple(str(i) for i in range(n)) + (("absent",) if absent else ())
    return GenerativeModel(
        A=(np.eye(n), visibility_likelihood(n, agent.detection, absent)),
        A_dependencies=((0,), (0, 1)),
        B=(location_transitions(world.adjacency), np.eye(num_object)[:, :, None]),
        C=(np.zeros(n), np.array([agent.preference, 0.0])),
        D=(D_location, D_object),
        factor_names=("location", "object"),
        modality_names=("location", "visibility"),
        state_labels=(tuple(str(i) for i in range(n)), object_names),
        outcome_labels=(tuple(str(i) for i in range(n)), ("visible", "not visible")),
    )


def scenario_model(scenario: SearchScenario, world: World | None = None) -> GenerativeModel:
    """The generative model of a scenario's agent (on its own world unless one is given)."""
    if world is None:
        world = scenario_world(scenario)
    elif scenario.object_node is not None and not 0 <= scenario.object_node < world.num_nodes:
        raise ValueError(
            f"object node {scenario.object_node} is not in the graph (0..{world.num_nodes - 1})"
        )
    return search_model(world, scenario.agent, scenario.start_node)


PAPER_SCENARIOS: dict[str, SearchScenario] = {
    s.name: s
    for s in (
        SearchScenario(
            name="paper_s1",
            num_steps=30,
            object_node=5,
            description="object present, uniform prior",
            paper_narrative="Alert ⇒ Calm",
        ),
        SearchScenario(
            name="paper_s2",
            num_steps=30,
            object_node=5,
            agent=AgentSpec(prior=Prior(kind="remembered", remembered=5)),
            description="object present, correct precise prior (node 5)",
            paper_narrative="Calm ⇒ Calmer",
        ),
        SearchScenario(
            name="paper_s3",
            num_steps=30,
            object_node=5,
            agent=AgentSpec(prior=Prior(kind="remembered", remembered=6)),
            description="object present at 5, incorrect precise prior (node 6)",
            paper_narrative="Calm ⇒ Angry ⇒ Decreasingly alert ⇒ Relaxed ⇒ Calm",
        ),
        SearchScenario(
            name="paper_s4",
            num_steps=40,
            object_node=None,
            description='object absent, "maybe here" (absent state in the model)',
            paper_narrative="Alert ⇒ Calm",
        ),
        SearchScenario(
            name="paper_s5",
            num_steps=44,
            object_node=None,
            agent=AgentSpec(prior=Prior(absent_state=False)),
            description='object absent, "definitely here" (no absent state)',
            paper_narrative="Alert ⇒ Anger ⇔ Depression",
        ),
    )
}


def get_scenario(name: str) -> SearchScenario:
    """A paper scenario by name; ValueError naming the known ones otherwise."""
    try:
        return PAPER_SCENARIOS[name]
    except KeyError:
        raise ValueError(
            f"unknown scenario {name!r}; known: {', '.join(PAPER_SCENARIOS)}"
        ) from None


def scenario_world(scenario: SearchScenario) -> World:
    """The world a scenario runs on: the paper's graph for every paper scenario.

    Raises ValueError when the scenario's start or object node is not in that graph.
    """
    world = paper_world()
    scenario_model(scenario, world)  # validates start, object and remembered nodes
    return world
