"""Hypothesis helpers shared by the search-world tests: random connected graphs and agents."""

from __future__ import annotations

import networkx as nx
from hypothesis import strategies as st


@st.composite
def connected_graphs(draw, max_nodes: int = 8) -> nx.Graph:
    """A random connected graph: a random tree plus a few extra edges."""
    n = draw(st.integers(2, max_nodes))
    graph = nx.Graph()
    graph.add_nodes_from(range(n))
    for node in range(1, n):
        graph.add_edge(node, draw(st.integers(0, node - 1)))
    extra = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=n))
    graph.add_edges_from((u, v) for u, v in extra if u != v)
    return graph


def graph_and_agents(
    data: st.DataObject, max_nodes: int = 8, max_agents: int = 6
) -> tuple[nx.Graph, int, st.SearchStrategy[int]]:
    """A random connected graph, a number of agents in 1..max_agents and its node numbers."""
    graph = data.draw(connected_graphs(max_nodes=max_nodes))
    n_agents = data.draw(st.integers(1, max_agents))
    return graph, n_agents, st.integers(0, graph.number_of_nodes() - 1)


def per_agent(data: st.DataObject, elements: st.SearchStrategy, n_agents: int) -> list:
    """One draw of ``elements`` for each of ``n_agents`` agents."""
    return data.draw(st.lists(elements, min_size=n_agents, max_size=n_agents))
