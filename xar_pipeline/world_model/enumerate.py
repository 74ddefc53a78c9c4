"""The ideal world model: every transition of the true dynamics, found by breadth-first search."""

from __future__ import annotations

from collections import deque
from typing import Callable, Iterable, Protocol, Sequence

import networkx as nx

from xar_pipeline.types import State, WorldModel


class Dynamics(Protocol):
    """The true dynamics of one environment instance, as the ideal world model needs them."""

    action_names: Sequence[str]

    def start_states(self) -> Sequence[State]:
        """Every state an episode can start in."""
        ...

    def outcomes(self, state: State, action: int) -> Iterable[tuple[State, float, float, bool]]:
        """``(next_state, probability, reward, terminated)`` for each possible outcome."""
        ...


def enumerate_world_model(
    dynamics: Dynamics,
    *,
    max_states: int = 1_000_000,
    state_label: Callable[[State], str] | None = None,
) -> WorldModel:
    """Breadth-first search over ``dynamics`` from its start states.

    Terminal states are added but not expanded. Edges carry ``prob`` (the true probability),
    ``count`` 1 (each outcome is enumerated once), ``reward`` and ``terminated``, so the graph
    has the same shape as a learned one and the two can be compared edge for edge.

    Raises
    ------
    ValueError
        If more than ``max_states`` states are reachable (the search would not end in time).
    """
    graph = nx.MultiDiGraph(kind="ideal")
    frontier = deque(dict.fromkeys(dynamics.start_states()))
    seen = set(frontier)
    graph.add_nodes_from(frontier)
    while frontier:
        state = frontier.popleft()
        for action, name in enumerate(dynamics.action_names):
            for next_state, prob, reward, terminated in dynamics.outcomes(state, action):
                graph.add_edge(state, next_state, key=name, count=1, prob=float(prob),
                               reward=float(reward), terminated=bool(terminated))
                if next_state not in seen:
                    seen.add(next_state)
                    if len(seen) > max_states:
                        raise ValueError(f"more than max_states={max_states} states are "
                                         "reachable; raise max_states or use a smaller world")
                    if not terminated:
                        frontier.append(next_state)
    if state_label is not None:
        for node in graph.nodes:
            graph.nodes[node]["label"] = state_label(node)
    return graph


def steps_to_end(world_model: WorldModel, ends: Callable[[dict], bool]) -> dict[State, int]:
    """How many steps each state is from an edge that ``ends`` accepts (1: one leaves it),
    by breadth-first search backwards; a state from which none is reached is absent."""
    distance = {s: 1 for s, _, data in world_model.edges(data=True) if ends(data)}
    frontier = deque(distance)
    while frontier:
        state = frontier.popleft()
        for previous in world_model.predecessors(state):
            if previous not in distance:
                distance[previous] = distance[state] + 1
                frontier.append(previous)
    return distance
