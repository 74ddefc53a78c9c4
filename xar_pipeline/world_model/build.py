"""The learned world model: a state-transition graph of the agent's own experience."""

from __future__ import annotations

from collections import Counter, defaultdict
from typing import Callable, Iterable, Mapping

import networkx as nx

from xar_pipeline.types import State, Transition, WorldModel


def build_world_model(
    transitions: Iterable[Transition] | Mapping[Transition, int],
    *,
    kind: str = "learned",
    state_label: Callable[[State], str] | None = None,
) -> WorldModel:
    """Count transitions into a world model.

    Parameters
    ----------
    transitions
        Experienced transitions, as a sequence (each counts once) or as a mapping from
        transition to how often it was seen (what :class:`ExperienceRecorder` keeps).
    kind
        Stored as the graph attribute ``kind`` ("learned" or "ideal").
    state_label
        Gives each node a readable ``label`` attribute.

    Returns
    -------
    networkx.MultiDiGraph
        Nodes are states. One edge per (state, action, next_state), keyed by the action name,
        with ``count`` (times seen), ``prob`` (count over the times the action was taken in that
        state), ``reward`` (mean reward seen) and ``terminated``.
    """
    counts = transitions if isinstance(transitions, Mapping) else Counter(transitions)
    edge_count: Counter = Counter()
    edge_reward: defaultdict = defaultdict(float)
    edge_terminated: dict = {}
    taken: Counter = Counter()
    for t, n in counts.items():
        edge = (t.state, t.action, t.next_state)
        edge_count[edge] += n
        edge_reward[edge] += t.reward * n
        edge_terminated[edge] = edge_terminated.get(edge, False) or t.terminated
        taken[t.state, t.action] += n

    graph = nx.MultiDiGraph(kind=kind)
    # Sorted so that equal experience gives an identical graph (and identical GraphML).
    for edge in sorted(edge_count):
        state, action, next_state = edge
        n = edge_count[edge]
        graph.add_edge(state, next_state, key=action, count=n, prob=n / taken[state, action],
                       reward=edge_reward[edge] / n, terminated=edge_terminated[edge])
    if state_label is not None:
        for node in graph.nodes:
            graph.nodes[node]["label"] = state_label(node)
    return graph


def n_transitions(graph: WorldModel) -> int:
    """How many experienced steps a world model was built from."""
    return sum(count for _, _, count in graph.edges(data="count"))
