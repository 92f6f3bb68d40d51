"""The paper's five search scenarios as frozen values, and the model each one implies.

A :class:`SearchScenario` says everything a run needs: the world, where the agent starts,
where the object really is, what the agent believes (prior D and whether its object factor
has an "absent" state), the planner's settings and the run length. docs/design.md ("The
search task and the agent's model") gives the values.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .model import GenerativeModel, visibility_likelihood
from .validation import agent_setting, require_int, require_number
from .worlds import World, location_transitions, paper_world


@dataclass(frozen=True)
class SearchScenario:
    """One search task: the world, the truth, the agent's model and its planner.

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
    absent_state : bool
        Whether the agent's object factor has an extra "absent" state.
    remembered_node : int or None
        None for a uniform prior D over the object factor; else the node of a precise prior
        ``softmax(prior_precision * onehot(remembered_node))``.
    prior_precision : float
        Logit gap of the remembered node in the precise prior.
    detection : float
        ``P(visible | agent on the object)`` in the agent's model, in (0.5, 1].
    preference : float
        Logit of "visible" over "not visible": ``C = [preference, 0]``.
    horizon : int
        Planning horizon H >= 1.
    gamma : float
        Policy precision.
    alpha : float
        Action precision.
    selection : str
        ``"stochastic"`` (sample softmax(alpha log marginal)) or ``"deterministic"`` (argmax).
    paper_narrative : str
        The paper's Table 2 row for this scenario (empty for non-paper scenarios).
    """

    name: str
    description: str
    num_steps: int
    start_node: int = 0
    object_node: int | None = 5
    absent_state: bool = True
    remembered_node: int | None = None
    prior_precision: float = 5.0
    detection: float = 0.95
    preference: float = 1.0
    horizon: int = 4
    gamma: float = 16.0
    alpha: float = 16.0
    selection: str = "stochastic"
    paper_narrative: str = ""

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("scenario name must be non-empty")
        require_int("num_steps", self.num_steps, 1)
        for field_name in ("horizon", "detection", "preference", "gamma", "alpha", "selection"):
            agent_setting(field_name, getattr(self, field_name))
        require_int("start_node", self.start_node, 0)
        for field_name in ("object_node", "remembered_node"):
            if getattr(self, field_name) is not None:
                require_int(field_name, getattr(self, field_name), 0)
        if not isinstance(self.absent_state, bool | np.bool_):
            raise ValueError(f"absent_state must be True or False, got {self.absent_state!r}")
        require_number("prior_precision", self.prior_precision)
        if self.detection == 1.0 and self.object_node is None and not self.absent_state:
            # the agent would visit every node, miss everywhere, and meet an observation its
            # model calls impossible
            raise ValueError(
                "an absent object needs detection < 1 or an 'absent' state in the agent's model "
                "(absent_state=True): with detection 1 and no absent state, never seeing it is "
                "impossible under the model"
            )

    def with_horizon(self, horizon: int) -> SearchScenario:
        """The same scenario planned with another horizon."""
        return replace(self, horizon=horizon)


def object_prior(
    num_nodes: int, absent_state: bool, remembered_node: int | None, precision: float
) -> np.ndarray:
    """Prior D over the object factor, shape ``(N + absent_state,)``."""
    num_object = num_nodes + int(absent_state)
    if num_object < 2:
        raise ValueError(f"the object factor needs at least two states, got {num_object}")
    if remembered_node is None:
        return np.full(num_object, 1.0 / num_object)
    if not 0 <= remembered_node < num_nodes:
        raise ValueError(
            f"remembered_node must be a node in 0..{num_nodes - 1}, got {remembered_node}"
        )
    logits = np.zeros(num_object)
    logits[remembered_node] = precision
    weights = np.exp(logits - logits.max())
    return weights / weights.sum()


def search_model(world: World, scenario: SearchScenario) -> GenerativeModel:
    """The agent's generative model for a search scenario on a world.

    Factors: 0 = own location (N states, controllable with N "go to k" actions), 1 = object
    location (N states, plus "absent" when ``scenario.absent_state``; B = identity).
    Modalities: 0 = own location (A = identity), 1 = object visible / not visible.
    """
    n = world.num_nodes
    if not 0 <= scenario.start_node < n:
        raise ValueError(f"start node {scenario.start_node} is not in the graph (0..{n - 1})")
    if scenario.object_node is not None and not 0 <= scenario.object_node < n:
        raise ValueError(f"object node {scenario.object_node} is not in the graph (0..{n - 1})")
    D_object = object_prior(
        n, scenario.absent_state, scenario.remembered_node, scenario.prior_precision
    )
    num_object = D_object.size
    D_location = np.zeros(n)
    D_location[scenario.start_node] = 1.0
    object_names = tuple(str(i) for i in range(n)) + (("absent",) if scenario.absent_state else ())
    return GenerativeModel(
        A=(np.eye(n), visibility_likelihood(n, scenario.detection, scenario.absent_state)),
        A_dependencies=((0,), (0, 1)),
        B=(location_transitions(world.adjacency), np.eye(num_object)[:, :, None]),
        C=(np.zeros(n), np.array([scenario.preference, 0.0])),
        D=(D_location, D_object),
        factor_names=("location", "object"),
        modality_names=("location", "visibility"),
        state_labels=(tuple(str(i) for i in range(n)), object_names),
        outcome_labels=(tuple(str(i) for i in range(n)), ("visible", "not visible")),
    )


PAPER_SCENARIOS: dict[str, SearchScenario] = {
    s.name: s
    for s in (
        SearchScenario(
            name="paper_s1",
            num_steps=30,
            object_node=5,
            absent_state=True,
            description="object present, uniform prior",
            paper_narrative="Alert ⇒ Calm",
        ),
        SearchScenario(
            name="paper_s2",
            num_steps=30,
            object_node=5,
            absent_state=True,
            remembered_node=5,
            description="object present, correct precise prior (node 5)",
            paper_narrative="Calm ⇒ Calmer",
        ),
        SearchScenario(
            name="paper_s3",
            num_steps=30,
            object_node=5,
            absent_state=True,
            remembered_node=6,
            description="object present at 5, incorrect precise prior (node 6)",
            paper_narrative="Calm ⇒ Angry ⇒ Decreasingly alert ⇒ Relaxed ⇒ Calm",
        ),
        SearchScenario(
            name="paper_s4",
            num_steps=40,
            object_node=None,
            absent_state=True,
            description='object absent, "maybe here" (absent state in the model)',
            paper_narrative="Alert ⇒ Calm",
        ),
        SearchScenario(
            name="paper_s5",
            num_steps=44,
            object_node=None,
            absent_state=False,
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
    search_model(world, scenario)  # validates start and object nodes against the graph
    return world
