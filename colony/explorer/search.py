"""Dijkstra between two temporary nodes on the link graph (paper, section 5, "Generisanje nove
putanje"): the search the path manager (`colony.explorer.planner`) and the walk home run.

The start node (ENOD) and the goal node (KNOD) are not in the graph; they come as their links,
``{node: length}``, and the search runs from one to the other through the graph's nodes.
"""

from __future__ import annotations

import math
from typing import Any

import networkx as nx

from colony.explorer.links import GOAL, START, LinkGraph

__all__ = ["GOAL", "START", "shortest_through", "shortest_verified"]


def shortest_verified(
    links: LinkGraph,
    start_links: dict[int, float],
    goal_links: dict[int, float],
    direct: float | None = None,
) -> tuple[float, list[Any]]:
    """`shortest_through` on the link graph, until the path's trail links are all verified."""
    for _ in range(64):
        length, nodes = links.shortest_through(start_links, goal_links, direct)
        if not nodes or links.verify_path(nodes[1:-1]):
            return length, nodes
    return math.inf, []  # pragma: no cover - a walked trail is almost always free


def shortest_through(
    graph: nx.Graph | LinkGraph,
    start_links: dict[int, float],
    goal_links: dict[int, float],
    direct: float | None = None,
) -> tuple[float, list[Any]]:
    """Dijkstra from a temporary start node to a temporary goal node through ``graph``.

    A `LinkGraph` (what the planner passes) runs its compiled search over its compact links,
    without networkx (`LinkGraph.shortest_through`). For a networkx graph, the two temporary
    nodes (``"start"``, ``"goal"``) are added, the path is found with
    ``networkx.bidirectional_dijkstra`` (weights ``weight``), and they are removed again; the
    two give the same lengths.

    Args:
        graph: The link graph (a networkx graph is modified only for the duration of the call).
        start_links: ``{node: length}`` of the start node.
        goal_links: ``{node: length}`` of the goal node.
        direct: Length of a direct start-goal link, if there is one.

    Returns:
        ``(length, nodes)`` with ``nodes`` from ``"start"`` to ``"goal"``, or ``(inf, [])``.
    """
    if isinstance(graph, LinkGraph):
        return graph.shortest_through(start_links, goal_links, direct)
    if not (start_links or direct is not None) or not (goal_links or direct is not None):
        return math.inf, []
    graph.add_node(START)
    graph.add_node(GOAL)
    try:
        for u, w in start_links.items():
            graph.add_edge(START, u, weight=w)
        for u, w in goal_links.items():
            if u in graph:
                graph.add_edge(u, GOAL, weight=w)
        if direct is not None:
            graph.add_edge(START, GOAL, weight=direct)
        try:
            length, nodes = nx.bidirectional_dijkstra(graph, START, GOAL, weight="weight")
        except nx.NetworkXNoPath:
            return math.inf, []
        return float(length), list(nodes)
    finally:
        graph.remove_node(START)
        graph.remove_node(GOAL)
