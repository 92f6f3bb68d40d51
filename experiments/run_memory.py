"""A run's memory, estimated before anything is built, and the checks that refuse a run
that would not fit (:data:`MAX_RUN_BYTES`), naming the key that makes it large.

:func:`experiments.sections.parse_sections` calls the checks; the estimate is
:func:`run_bytes`, with :func:`seen_per_agent` for how many others one agent sees.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from envs.config import format_bytes
from experiments.toml_source import show
from social_affect.spec import FIELDS as AGENT_FIELDS
from social_affect.spec import AgentSpec

if TYPE_CHECKING:
    from .sections import AgentsConfig, WorldConfig

MAX_RUN_BYTES = 16 * 2**30
"""Most memory one run may be estimated to need (:func:`run_bytes`): 16 GiB, about 13,300
nodes for one group of agents. A larger run is refused before anything is built."""

# Peak bytes of one run, per dense unit (see run_bytes): measured with tracemalloc (the peak
# of run_table) on rings of 50..4,000 nodes with 1..4,000 agents in 1..12 groups, rounded up.
RUN_BYTES_PER_NODE_PAIR = 40
RUN_BYTES_PER_NODE_PAIR_AND_GROUP = 57
RUN_BYTES_PER_AGENT_NODE = 100
RUN_BYTES_PER_AGENT_NODE_AND_STEP = 5
RUN_BYTES_PER_AGENT_PAIR_SEEN = 130
RUN_BYTES_PER_TOM_PAIR = 300
RUN_BYTES_PER_TOM_PAIR_AND_NODE = 18


def run_bytes(
    num_nodes: int,
    agents: int,
    groups: int,
    horizon: int,
    labels_seen: bool,
    tom_agents: int = 0,
    seen_per_agent: float | None = None,
) -> tuple[float, float]:
    """One run's peak memory, estimated in bytes: the graph's part and the agents' part.

    What is dense, and so what the estimate counts:

    * per node pair (i, j), ``40 + 57 * groups`` bytes: the world and the environment's
      tables (the (N, N) adjacency, move mask and within-radius table) and, for each group of
      agents that plans alike (one distinct detection, preference and absent state, as
      :func:`social_affect.population.build_population` groups them), its planning tables:
      the (N, N) next-node and transition-count tables and the (2, N, S) likelihood, (N, S)
      entropy and utility (S = N or N + 1). The (N, N, N) transition tensor B of the
      single-agent model is never built by the runner;
    * per agent and node, ``100 + 5 H`` bytes: its belief and its planning arrays;
    * per agent, ``seen_per_agent`` (default: every other agent) times 130 bytes where agents
      see each other's labels: the seen pairs of a step (observer, sender, label, node, the
      label's probability) and their trace lists. Who sees whom is built per node
      (:func:`envs.social_search.seen_pairs`), so nothing else grows with agents squared;
    * per pair of an observer reading labels with the ``tracked`` theory of mind and another
      agent whose labels it sees, ``300 + 18 N`` bytes: its record of that sender, node by
      node (the ``like_me`` reader keeps none).

    :func:`seen_per_agent` gives the agents one agent sees. The constants are peaks measured
    with tracemalloc (``RUN_BYTES_*``), rounded up.
    """
    n, b = float(num_nodes), float(agents)
    per_pair = RUN_BYTES_PER_NODE_PAIR + RUN_BYTES_PER_NODE_PAIR_AND_GROUP * groups
    per_agent_node = RUN_BYTES_PER_AGENT_NODE + RUN_BYTES_PER_AGENT_NODE_AND_STEP * horizon
    seen = max(b - 1.0, 0.0) if seen_per_agent is None else float(seen_per_agent)
    seen_pairs = b * seen if labels_seen else 0.0
    per_tom_pair = RUN_BYTES_PER_TOM_PAIR + RUN_BYTES_PER_TOM_PAIR_AND_NODE * n
    tom_pairs = float(tom_agents) * seen if labels_seen else 0.0
    agent_part = (
        per_agent_node * b * n
        + RUN_BYTES_PER_AGENT_PAIR_SEEN * seen_pairs
        + per_tom_pair * tom_pairs
    )
    return per_pair * n * n, agent_part


def seen_per_agent(world: WorldConfig, agents: int, num_nodes: int) -> float:
    """How many other agents one agent sees at a step, for :func:`run_bytes`: all of them
    with ``"everyone"`` or when agents start together (one start node, or a list); with
    ``"spread"`` starts and ``"radius"`` or ``"colocated"``, the agents of a ball,
    ``ceil(agents / N)`` per node times ``min(N, (2 radius + 1)^2)`` nodes (0 hops for
    colocated) -- a grid's or a ring's ball fits in that square. Agents that walk into one
    crowd later see more; this is an estimate, not a bound."""
    others = max(agents - 1, 0)
    if world.observe_others == "none":
        return 0.0
    if world.observe_others == "everyone" or world.start != "spread":
        return float(others)
    radius = world.radius if world.observe_others == "radius" else 0
    ball = min(num_nodes, (2 * radius + 1) ** 2)
    return float(min(others, -(-agents // num_nodes) * ball))


def planning_groups(agents: AgentsConfig) -> int:
    """How many sets of planning tables a run builds: one per distinct (detection,
    preference, absent state), the key :func:`social_affect.population.build_population`
    groups agents by."""
    return len(
        {(a.detection, a.preference, a.prior.absent_state) for a, *_ in _distinct_agents(agents)}
    )


def _check_graph_bytes(
    path: str, params: Mapping[str, Any], num_nodes: int, groups: int, agent_part: float
) -> None:
    """Refuse a graph whose run would need more than :data:`MAX_RUN_BYTES`, naming ``path``."""
    graph_part, _ = run_bytes(num_nodes, 0, groups, 0, False)
    if graph_part + agent_part <= MAX_RUN_BYTES:
        return
    per_pair = RUN_BYTES_PER_NODE_PAIR + RUN_BYTES_PER_NODE_PAIR_AND_GROUP * groups
    most = int((max(MAX_RUN_BYTES - agent_part, 0.0) / per_pair) ** 0.5)
    tables = (
        f"{groups} groups of agents that plan with their own tables (each distinct detection, "
        "preference and absent state)"
        if groups > 1
        else "one group of agents"
    )
    raise ValueError(
        f"{path} = {show(dict(params))}: a run on its {num_nodes:,} nodes needs about "
        f"{format_bytes(graph_part + agent_part)} (dense node-by-node tables, {per_pair} bytes "
        f"per node pair for the world and {tables}); the limit is "
        f"{format_bytes(MAX_RUN_BYTES)} (a graph of at most about {most:,} nodes here)"
    )


def _check_run_bytes(
    world: WorldConfig, agents: AgentsConfig, num_nodes: int, where: Callable[[str], str]
) -> None:
    """Refuse a run estimated (:func:`run_bytes`) to need more than :data:`MAX_RUN_BYTES`,
    naming the key that makes it large: the graph, or the number of agents."""
    configs = _distinct_agents(agents)
    groups = planning_groups(agents)
    labels_seen = world.observe_others != "none" and all(a.display != "none" for a, *_ in configs)
    horizon = max(a.horizon for a, *_ in configs)
    tom = sum(k for a, k, _ in configs if a.tom and a.tom_model == "tracked")
    seen = seen_per_agent(world, agents.count, num_nodes)
    graph_part, agent_part = run_bytes(
        num_nodes, agents.count, groups, horizon, labels_seen, tom, seen
    )
    if graph_part + agent_part <= MAX_RUN_BYTES:
        return
    if graph_part >= agent_part:
        path = where("world.graph_params")
        _check_graph_bytes(path, world.graph_params, num_nodes, groups, agent_part)
    seeing = f", each seeing about {seen:,.0f} others' labels" if labels_seen else ""
    seeing += f", {tom:,} tracking each sender's record" if tom and labels_seen else ""
    raise ValueError(
        f"{where('agents.count')} = {agents.count}: a run of {agents.count:,} agents on "
        f"{num_nodes:,} nodes (horizon {horizon}{seeing}) needs about "
        f"{format_bytes(graph_part + agent_part)}; the limit is {format_bytes(MAX_RUN_BYTES)}"
    )


def _distinct_agents(agents: AgentsConfig) -> list[tuple[AgentSpec, int, int]]:
    """Each distinct agent setting, how many agents have it and the first of them: the
    table's for every agent without an ``[[agents.each]]`` entry, and each overridden agent's
    own (O(entries), not O(count): a million agents are not built one by one to be checked)."""
    overridden = sorted({o.index for o in agents.each})
    configs = [(agents.agent(i), 1, i) for i in overridden]
    if agents.count > len(overridden):
        taken = set(overridden)
        first = next(i for i in range(agents.count) if i not in taken)
        base = {name: getattr(agents, name) for name in AGENT_FIELDS}
        configs.append((AgentSpec(**base), agents.count - len(overridden), first))
    return sorted(configs, key=lambda entry: entry[2])
