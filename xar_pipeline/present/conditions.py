"""The six conditions of Sakai, Nagai & Abe (2023, §III-C): which scenes an explanation shows.

Every condition picks from the scenes of the agent's plan, from the query state to the
target state:

- ``wmimp``: the first *important* scene whose state-transition structure differs between the
  agent's world model (the learned one, as in the paper) and the user's estimated one;
- ``imp``: the first important scene (no user model);
- ``compwm``: the first scene, important or not, whose structure differs between the agent's
  *ideal* world model and the user's;
- ``incompwm``: the same with the agent's *learned* world model;
- ``random``: one scene drawn at random (seeded);
- ``all``: every scene.

"First" is the paper's "most recent": the scene nearest the query state, the next thing the
agent is about to do. A scene's structure *differs* when its action concept is realized by
different transitions in the two models: the user expects to take a key where the agent's
model has none (``missing``), or the agent's model has a way the user does not expect
(``unexpected``). A scene without a concept compares the outcomes of its own (state, action).
When no important scene differs, ``wmimp`` shows what ``imp`` shows and says so
(``fallback``); a condition that needs a user model and has none picks nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable, Sequence

import numpy as np

from xar_pipeline.types import ActionConcept, Scene, State, WorldModel

CONDITIONS = ("wmimp", "imp", "compwm", "incompwm", "random", "all")

# Why a condition picks no scene (``Choice.reason``); verbal.py says each in words.
NO_USER_MODEL = "the scenario has no user model (no queries)"
NO_IMPORTANT_SCENE = "no scene is important"
NO_DIFFERENCE = "no scene differs between the agent's and the user's model"

#: what an action acts on, in the cell ahead: the key/door room's actions and MiniGrid's
ACTED_ON = {"pickup": "key", "open": "door", "toggle": "door"}

#: one transition of a world model: (state, action name, next state)
Edge = tuple[State, str, State]


@dataclass(frozen=True)
class ModelView:
    """A world model with the subjective features of its states (for concept matching):
    ``features(states) -> rows`` is the view of the room the model belongs to."""

    graph: WorldModel
    features: Callable[[Sequence[State]], np.ndarray]
    feature_names: Sequence[str]

    @classmethod
    def seen(cls, graph: WorldModel, view) -> "ModelView":
        """``graph`` with its states seen through ``view`` (a
        :class:`~xar_pipeline.importance.SubjectiveView`: its ``features`` and names)."""
        return cls(graph, view.features, view.feature_names)

    @cached_property
    def _node_features(self) -> tuple[dict, np.ndarray]:
        nodes = list(self.graph.nodes)
        features = self.features(nodes) if nodes else np.zeros((0, len(self.feature_names)))
        return {node: i for i, node in enumerate(nodes)}, features

    def realizations(self, concept: ActionConcept) -> frozenset[Edge]:
        """Every edge of the model that realizes ``concept``."""
        if not concept.changes or self.graph.number_of_edges() == 0:
            return frozenset()
        row, features = self._node_features
        starts, ends = concept.endpoints(features, self.feature_names)
        return frozenset((s, a, t) for s, t, a in self.graph.edges(keys=True)
                         if starts[row[s]] and ends[row[t]])

    def outcomes(self, state: State, action: str) -> frozenset[Edge]:
        if state not in self.graph:
            return frozenset()
        return frozenset((state, a, t) for _, t, a in self.graph.out_edges(state, keys=True)
                         if a == action)


@dataclass(frozen=True)
class Choice:
    """The scenes one condition shows, and what makes them differ for the user."""

    condition: str
    steps: tuple[int, ...]
    missing: tuple[Edge, ...] = ()      # the user expects these; the agent's model lacks them
    unexpected: tuple[Edge, ...] = ()   # the agent's model has these; the user's lacks them
    fallback: bool = False
    reason: str = ""
    model: str = ""                     # the agent's model compared: "learned" or "ideal"

    def to_dict(self) -> dict:
        return {"scenes": list(self.steps), "fallback": self.fallback, "reason": self.reason,
                "model": self.model,
                "missing": [_edge_dict(e) for e in self.missing],
                "unexpected": [_edge_dict(e) for e in self.unexpected]}

    @classmethod
    def from_dict(cls, condition: str, data: dict) -> "Choice":
        """The choice :meth:`to_dict` wrote for ``condition``."""
        return cls(condition, tuple(data["scenes"]),
                   tuple(_edge_from_dict(e) for e in data["missing"]),
                   tuple(_edge_from_dict(e) for e in data["unexpected"]), data["fallback"],
                   data["reason"], data["model"])


def difference(scene: Scene, agent: ModelView, user: ModelView
               ) -> tuple[frozenset[Edge], frozenset[Edge]]:
    """``(missing, unexpected)`` of ``scene`` between the agent's and the user's model."""
    concept = scene.concept
    if concept.changes:
        mine, theirs = agent.realizations(concept), user.realizations(concept)
    else:
        state, action = scene.transition.state, scene.transition.action
        mine, theirs = agent.outcomes(state, action), user.outcomes(state, action)
    return theirs - mine, mine - theirs


def choose_scenes(scenes: Sequence[Scene], learned: ModelView, ideal: ModelView,
                  user: ModelView | None, seed: int) -> dict[str, Choice]:
    """The scenes of every condition, in the order of :data:`CONDITIONS`."""
    steps = [s.step for s in scenes]
    important = [s for s in scenes if s.important]
    choices: dict[str, Choice] = {}

    def first_differing(candidates: Sequence[Scene], model: str, condition: str
                        ) -> Choice | None:
        agent = learned if model == "learned" else ideal
        for scene in candidates:
            missing, unexpected = difference(scene, agent, user)
            if missing or unexpected:
                return Choice(condition, (scene.step,), tuple(sorted(missing)),
                              tuple(sorted(unexpected)), model=model)
        return None

    imp = (Choice("imp", (important[0].step,)) if important
           else Choice("imp", (), reason=NO_IMPORTANT_SCENE))
    if user is None:
        choices["wmimp"] = Choice("wmimp", (), reason=NO_USER_MODEL)
    else:
        choices["wmimp"] = first_differing(important, "learned", "wmimp") or Choice(
            "wmimp", imp.steps, fallback=True,
            reason="no important scene differs between the learned and the user's model")
    choices["imp"] = imp
    for condition, model in (("compwm", "ideal"), ("incompwm", "learned")):
        if user is None:
            choices[condition] = Choice(condition, (), reason=NO_USER_MODEL)
        else:
            choices[condition] = first_differing(scenes, model, condition) or Choice(
                condition, (), reason=NO_DIFFERENCE)
    rng = np.random.default_rng(seed)
    choices["random"] = Choice("random", (int(rng.choice(steps)),) if steps else ())
    choices["all"] = Choice("all", tuple(steps))
    return choices


def _edge_dict(edge: Edge) -> dict:
    state, action, next_state = edge
    return {"state": list(state), "action": action, "next_state": list(next_state)}


def _edge_from_dict(data: dict) -> Edge:
    return tuple(data["state"]), data["action"], tuple(data["next_state"])
