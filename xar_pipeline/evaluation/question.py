"""Question 1 of the paper's study (which of these maps is the robot's?), for any world: the
facts each explanation panel shows, and the candidate maps they are checked in.

A world says how a state looks in a picture (``observed``: what a person can tell apart, e.g.
holding a key but not which one) and which moves a red cross at a cell denies; these
functions do the rest:

- :func:`realized_map` — one candidate's world model in observed states, each edge listing
  the shown concepts it realizes there (found with that map's own view: turning left
  "turns toward the key" only where the key lies that way);
- :func:`panel_facts` — the facts of each panel: its tinted moves realize its concept (or,
  without a concept, are possible moves); a cell the first panel crosses denies the moves
  that would act on an object there;
- :func:`question_scenario` — one scenario's explanations as those facts, and the maps.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Sequence

import networkx as nx

from xar_pipeline.evaluation.observers import Fact, StudyScenario
from xar_pipeline.present import scene_marks
from xar_pipeline.present.conditions import Edge, ModelView
from xar_pipeline.types import ActionConcept, State, WorldModel

#: how a state looks in a picture
Observed = Callable[[State], State]


def observed_map(graph: WorldModel, concepts: dict[Edge, set] | None = None,
                 observed: Observed = lambda s: s) -> WorldModel:
    """``graph`` in ``observed`` states, each edge with the ``concepts`` it realizes (from
    ``concepts``, by raw edge). States a picture does not tell apart become one, and their
    edges and concepts are pooled."""
    seen = nx.MultiDiGraph()
    seen.add_nodes_from(observed(s) for s in graph.nodes)
    for state, next_state, action in graph.edges(keys=True):
        u, v = observed(state), observed(next_state)
        labels = (concepts or {}).get((state, action, next_state), set())
        if seen.has_edge(u, v, key=action):
            seen.edges[u, v, action]["concepts"] |= labels
        else:
            seen.add_edge(u, v, key=action, concepts=set(labels))
    return seen


def realized_map(graph: WorldModel, model: ModelView, concepts: Iterable[ActionConcept],
                 observed: Observed) -> WorldModel:
    """One candidate map: ``graph`` (its ideal world model, seen through ``model``, that
    map's own view) in observed states, each edge listing which ``concepts`` it realizes."""
    realized: dict[Edge, set] = {}
    for concept in dict.fromkeys(concepts):
        for edge in model.realizations(concept):
            realized.setdefault(edge, set()).add(concept)
    return observed_map(graph, realized, observed)


def panel_facts(panels: Sequence[tuple[ActionConcept | None, Iterable[Edge]]],
                impossible: Iterable[Edge] = (), observed: Observed = lambda s: s
                ) -> list[list[Fact]]:
    """The facts of each panel ``(concept, edges)``: each edge realizes the concept (or, with
    no concept, is a possible move); on the first panel, each ``impossible`` move, already in
    observed states (they are the user's map's: :func:`observed_edges`), is not a possible
    move at all (there is no object where the panel crosses a cell)."""
    facts = []
    for number, (concept, edges) in enumerate(panels):
        shown = [Fact(observed(s), a, observed(t), True, concept) for s, a, t in sorted(edges)]
        if number == 0:
            shown += [Fact(s, a, t, False) for s, a, t in impossible]
        facts.append(shown)
    return facts


def observed_edges(edges: Iterable[Edge], observed: Observed) -> list[Edge]:
    """``edges`` in observed states, in the edges' order."""
    return [(observed(s), a, observed(t)) for s, a, t in sorted(edges)]


def question_scenario(scenario: Any, learned: ModelView,
                      crossed_edges: Callable[[Sequence[tuple[int, int]]], set[Edge]],
                      maps: Callable[[list[ActionConcept]], dict[str, WorldModel]],
                      true_map: str, observed: Observed) -> StudyScenario | None:
    """One scenario as question 1 asks it, or None without a user model or conditions.
    ``scenario`` is a :class:`~xar_pipeline.scenario.results.ScenarioResult` (its
    ``user_model``, ``scenes`` and ``conditions`` are read).

    Each condition's explanation is :func:`panel_facts` of its chosen scenes (marked by
    :func:`~xar_pipeline.present.scene_marks` in ``learned``, the robot's learned model of
    the room, seen by ``observed``) and the moves its crosses deny (``crossed_edges(cells)``,
    the user's map's, in its observed states);
    ``maps(concepts)`` gives the candidate maps, by name, with the concepts shown."""
    if not scenario.user_model or not scenario.conditions:
        return None
    scenes = {s.step: s for s in scenario.scenes}
    explanations, concepts = {}, []
    for name, condition in scenario.conditions.items():
        panels = [scene_marks(scenes[step], learned) for step in condition.choice.steps]
        concepts += [concept for concept, _ in panels if concept is not None]
        explanations[name] = panel_facts(panels, crossed_edges(condition.crossed), observed)
    return StudyScenario(scenario.id, maps(concepts), true_map, explanations)
