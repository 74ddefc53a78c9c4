"""The key/door room as its agent sees it, and how the concepts of that view are named.

The agent trained on the paper's 9 symbolic numbers (:func:`~xar_pipeline.envs.keydoor.
symbolic_observation`) is explained through its *subjective* view of them: where each object
lies relative to the agent (cells ahead, cells to its right), its compass direction, and what
it holds and has opened (:data:`SUBJECTIVE_FEATURES`, :class:`KeyDoorView`). An agent trained on
MiniGrid's egocentric image is explained through that image
(:class:`~xar_pipeline.views.egocentric.EgocentricView` of
:func:`~xar_pipeline.envs.keydoor.egocentric_images`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from xar_pipeline.envs.grid import DIRECTION_NAMES, DIRECTION_VECTORS
from xar_pipeline.envs.keydoor import KeyDoorLayout, symbolic_observation
from xar_pipeline.types import ConceptObject, State

#: The agent's subjective view of a state: where each object is relative to the agent
#: (cells ahead, cells to its right), its compass direction, and what it holds / has opened.
SUBJECTIVE_FEATURES: tuple[str, ...] = (
    "key_ahead", "key_right", "door_ahead", "door_right", "goal_ahead", "goal_right",
    "direction", "holding_key", "door_open")


def subjective_features(layout: KeyDoorLayout, state: State) -> np.ndarray:
    """The state as the agent sees it (see :data:`SUBJECTIVE_FEATURES`).

    The same relation between agent and object gives the same values wherever in the room it
    happens. Together with the goal's fixed cell this is a one-to-one recoding of the
    symbolic observation, so a policy on symbolic observations can be queried on it
    (:func:`symbolic_from_subjective`). A held key is at the agent: ahead 0, right 0.
    """
    obs = symbolic_observation(layout, state)
    return _to_subjective(obs[None], layout.size)[0]


def _to_subjective(obs: np.ndarray, size: int) -> np.ndarray:
    agent, direction = obs[:, 4:6], obs[:, 6].astype(int) % 4
    ahead = np.array(DIRECTION_VECTORS, dtype=np.float32)[direction]
    right = np.array(DIRECTION_VECTORS, dtype=np.float32)[(direction + 1) % 4]
    goal = np.full_like(agent, size - 2)
    columns = []
    for cell in (obs[:, 0:2], obs[:, 2:4], goal):
        offset = cell - agent
        columns += [(offset * ahead).sum(1), (offset * right).sum(1)]
    return np.stack(columns + [obs[:, 6], obs[:, 7], obs[:, 8]], axis=1).astype(np.float32)


def symbolic_from_subjective(features: np.ndarray, size: int) -> np.ndarray:
    """The inverse of :func:`subjective_features` for a batch ``(n, 9)``: symbolic observations.

    Values need not be integers (SHAP mixes features of different states); the direction is
    rounded to the nearest compass point.
    """
    features = np.asarray(features, dtype=np.float32)
    direction = np.rint(features[:, 6]).astype(int) % 4
    ahead = np.array(DIRECTION_VECTORS, dtype=np.float32)[direction]
    right = np.array(DIRECTION_VECTORS, dtype=np.float32)[(direction + 1) % 4]

    def offset(i: int) -> np.ndarray:
        return features[:, i:i + 1] * ahead + features[:, i + 1:i + 2] * right

    agent = (size - 2) - offset(4)
    return np.concatenate([agent + offset(0), agent + offset(2), agent, features[:, 6:9]],
                          axis=1).astype(np.float32)


def name_concept(changes: Sequence[tuple[str, float, float]], before: dict, after: dict) -> str:
    """A readable name for an action concept of the key/door world.

    ``changes`` are the concept's ``(feature, before, after)``; ``before`` and ``after`` all
    subjective features by name. Taking the key and opening the door name themselves (a held
    key lies at the agent, so the key coming to the agent's own cell is taking it too, as in
    the paper's egocentric view); otherwise the concept is about where an object lies relative
    to the agent: reaching the goal or passing through the door (stepping onto it), moving
    toward or away from an object, or turning toward or away from it.
    """
    changed = {name for name, _, _ in changes}
    if after.get("holding_key", 0) > before.get("holding_key", 0) and changed & {
            "holding_key", "key_ahead", "key_right"}:
        return "take the key"
    if "door_open" in changed and after["door_open"] > before["door_open"]:
        return "open the door"

    def distances(obj: str) -> list[float]:
        return [abs(s[f"{obj}_ahead"]) + abs(s[f"{obj}_right"]) for s in (before, after)]

    moved = [obj for obj in ("goal", "door", "key") if changed & {f"{obj}_ahead", f"{obj}_right"}]
    # Stepping onto an object says more than heading for another: into the door's cell is
    # passing through it, whatever else comes nearer.
    for obj in moved:
        if distances(obj)[1] == 0:
            return "go through the door" if obj == "door" else f"reach the {obj}"
    for obj in moved:
        distance = distances(obj)
        if distance[1] != distance[0]:
            return f"move {'toward' if distance[1] < distance[0] else 'away from'} the {obj}"
        # A turn keeps the distance: say whether the object comes to lie more ahead.
        more_ahead = after[f"{obj}_ahead"] > before[f"{obj}_ahead"]
        return f"turn {'toward' if more_ahead else 'away from'} the {obj}"
    if "direction" in changed:
        return f"turn to face {DIRECTION_NAMES[int(after['direction']) % 4]}"
    return "no change that matters to the policy"


@dataclass(frozen=True)
class KeyDoorView:
    """The agent's subjective view of one room, as the importance stage needs it."""

    layout: KeyDoorLayout
    feature_names: tuple[str, ...] = SUBJECTIVE_FEATURES
    #: an object is one thing to the agent, as one cell of the egocentric view shows it:
    #: where it lies and its state (the door open, the key held) enter a concept together
    feature_groups: tuple[tuple[str, ...], ...] = (
        ("key_ahead", "key_right", "holding_key"), ("door_ahead", "door_right", "door_open"),
        ("goal_ahead", "goal_right"))
    #: the task's phases: before the key, with the key, through the open door
    context_features: tuple[str, ...] = ("holding_key", "door_open")
    #: the heading is the frame of the view, not a thing in it: the paper's egocentric 7x7
    #: view shows no compass. As a SHAP player it swamped every other feature, because
    #: turning the frame moves every object at once (goal steps lost their concept).
    frame_features: tuple[str, ...] = ("direction",)
    #: 8 players after the frame: every coalition is enumerated, SHAP is exact
    shap_samples: int | None = None

    def features(self, states: Sequence[State]) -> np.ndarray:
        return np.stack([subjective_features(self.layout, s) for s in states])

    def observations(self, features: np.ndarray) -> np.ndarray:
        return symbolic_from_subjective(features, self.layout.size)

    def name(self, changes: Sequence[tuple[str, float, float]], before: dict, after: dict
             ) -> str:
        return name_concept(changes, before, after)

    def objects(self, changes: Sequence[tuple[str, float, float]], before: dict, after: dict
                ) -> tuple[ConceptObject, ...]:
        return concept_objects(changes)


#: each object of the room: the features of its place relative to the agent, and of its state
_OBJECT_FEATURES = (("key", ("key_ahead", "key_right"), "holding_key"),
                    ("door", ("door_ahead", "door_right"), "door_open"),
                    ("goal", ("goal_ahead", "goal_right"), None))


def concept_objects(changes: Sequence[tuple[str, float, float]]) -> tuple[ConceptObject, ...]:
    """The objects a concept of :data:`SUBJECTIVE_FEATURES` is about, in the order key, door,
    goal: each whose place or state is among ``changes``, placed at its offsets before the
    step where the concept has them. The goal is never placed: it is the lower-right corner
    of every key/door room, so its place tells no user's map from another."""
    before = {name: value for name, value, _ in changes}
    found = []
    for kind, (ahead, right), state in _OBJECT_FEATURES:
        if not {ahead, right, state} & before.keys():
            continue
        placed = kind != "goal" and ahead in before and right in before
        found.append(ConceptObject(kind, offset=(int(before[ahead]), int(before[right]))
                                   if placed else None))
    return tuple(found)
