"""A scenario's results, typed, for every world: what the stages hand each other, what
``results.json`` holds (``to_dict``) and what reads it back (``from_dict``, given the world
that wrote it: the simulated observers, the report, ``xar study``, benchmarks on a finished
run folder).

Layouts and user maps are the world's own values (:class:`~xar_pipeline.world.Layout`,
:class:`~xar_pipeline.world.UserMap`); these types only hold them and ask the world to read
them back.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping

from xar_pipeline.present.conditions import Choice
from xar_pipeline.types import Scene
from xar_pipeline.user_model.cav import Query

if TYPE_CHECKING:
    from xar_pipeline.world import Layout, UserMap, World

#: the user-model estimates results.json keeps, in the order the report lists them
METHODS = ("cav", "posterior", "and_search")
Cell = tuple[int, int]


@dataclass(frozen=True)
class MapEstimate:
    """One method's guess of the user's map, and whether it is the true one."""

    room: UserMap | None  # None: the method found no candidate
    correct: bool

    def to_dict(self) -> dict[str, Any]:
        return {"estimated": None if self.room is None else self.room.to_dict(),
                "correct": self.correct}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], world: World) -> MapEstimate:
        return cls(world.read_map(data["estimated"]), data["correct"])


@dataclass(frozen=True)
class UserModelResult:
    """Stage 2 for one scenario: the true map, the estimate the study uses (``method``'s) and
    every method's beside it."""

    true: UserMap
    method: str
    family: str
    n_candidates: int
    queries: tuple[Query, ...]
    by_method: dict[str, MapEstimate]  # cav, posterior, and_search

    @property
    def estimate(self) -> MapEstimate:
        return self.by_method[self.method]

    def to_dict(self) -> dict[str, Any]:
        return {**self.estimate.to_dict(), "true": self.true.to_dict(), "method": self.method,
                "family": self.family, "n_candidates": self.n_candidates,
                "queries": [q.to_dict() for q in self.queries],
                **{name: e.to_dict() for name, e in self.by_method.items()}}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], world: World) -> UserModelResult:
        return cls(world.read_map(data["true"]), data["method"], data["family"],
                   data["n_candidates"],
                   tuple(Query(tuple(q["state"]), q["action"]) for q in data["queries"]),
                   {name: MapEstimate.from_dict(data[name], world) for name in METHODS})


@dataclass(frozen=True)
class ConditionResult:
    """One condition's explanation: the scenes it chose (and why), its sentence, its panels
    (paths in the run folder) and the cells its first panel crosses."""

    choice: Choice
    text: str
    panels: tuple[str, ...]
    crossed: tuple[Cell, ...]

    def to_dict(self) -> dict[str, Any]:
        return {**self.choice.to_dict(), "text": self.text, "panels": list(self.panels),
                "crossed": [list(cell) for cell in self.crossed]}

    @classmethod
    def from_dict(cls, condition: str, data: Mapping[str, Any]) -> ConditionResult:
        return cls(Choice.from_dict(condition, data), data["text"], tuple(data["panels"]),
                   tuple(tuple(cell) for cell in data["crossed"]))


@dataclass(frozen=True)
class ScenarioResult:
    """Everything the pipeline found for one scenario (``results.json["scenarios"][i]``)."""

    id: str
    layout: Layout  # the room with the query state as the agent's start
    room_id: str    # the key of its world models in the run folder
    queries: tuple[str, ...]
    locations: dict[str, Cell]
    start_image: str
    user_model: UserModelResult | None = None
    scenes: tuple[Scene, ...] | None = None  # None: the importance stage did not run
    conditions: dict[str, ConditionResult] | None = None  # None: no scenes to explain

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "layout_id": self.room_id, "layout": self.layout.to_dict(),
                "query": list(self.queries), "target": "the goal",
                "locations": {k: list(v) for k, v in self.locations.items()},
                "start_image": self.start_image,
                **({"user_model": self.user_model.to_dict()} if self.user_model else {}),
                **({"scenes": [s.to_dict() for s in self.scenes]}
                   if self.scenes is not None else {}),
                **({"conditions": {k: c.to_dict() for k, c in self.conditions.items()}}
                   if self.conditions is not None else {})}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], world: World) -> ScenarioResult:
        user, scenes, conditions = (data.get(k) for k in ("user_model", "scenes", "conditions"))
        return cls(data["id"], world.read_layout(data["layout"]), data["layout_id"],
                   tuple(data["query"]), {k: tuple(v) for k, v in data["locations"].items()},
                   data["start_image"],
                   None if user is None else UserModelResult.from_dict(user, world),
                   None if scenes is None else tuple(Scene.from_dict(s) for s in scenes),
                   None if conditions is None else {
                       name: ConditionResult.from_dict(name, c) for name, c in conditions.items()})
