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
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

from xar_pipeline.errors import RunFolderError, XarError, clipped, shown
from xar_pipeline.present.conditions import CONDITIONS, Choice
from xar_pipeline.run.results import (
    RESULTS_FILE,
    relative_path,
    run_file,
    run_id,
    typed,
    value_at,
)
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
    def from_dict(cls, condition: str, data: Mapping[str, Any], run: Path | None = None,
                  where: str = "condition", error: type[Exception] = RunFolderError
                  ) -> ConditionResult:
        """Read back; each panel a path in the run folder (:func:`_file`), else ``error``
        naming it (``where``: the condition, "RUN/results.json: scenarios[0].conditions.imp")."""
        panels = typed(data["panels"], list, f"{where}.panels", error)
        return cls(Choice.from_dict(condition, data), data["text"],
                   tuple(_file(run, p, f"{where}.panels[{i}]", error)
                         for i, p in enumerate(panels)),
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
    def from_dict(cls, data: Mapping[str, Any], world: World, run: Path | None = None,
                  where: str = "scenario", error: type[Exception] = RunFolderError
                  ) -> ScenarioResult:
        """Read back what ``world`` wrote. The id and every file path are checked first, each
        ``error`` naming its field (``where``: the scenario, "RUN/results.json:
        scenarios[0]"): the id by the manifests' rule, a path inside ``run`` (or, without
        ``run``, a relative one with no ``..``). Other fields missing or of the wrong type
        raise what reading them raises (:func:`read_scenarios` says which scenario)."""
        scenario_id = run_id(data.get("id"), f"{where}.id", error)
        start_image = _file(run, data.get("start_image"), f"{where}.start_image", error)
        conditions = typed(data.get("conditions"), (dict, type(None)), f"{where}.conditions",
                           error)
        for name in conditions or ():
            if name not in CONDITIONS:
                raise error(f"{where}.conditions: got {shown(name)}; allowed: "
                            f"{', '.join(CONDITIONS)}")
        user, scenes = data.get("user_model"), data.get("scenes")
        return cls(scenario_id, world.read_layout(data["layout"]), data["layout_id"],
                   tuple(data["query"]), {k: tuple(v) for k, v in data["locations"].items()},
                   start_image,
                   None if user is None else UserModelResult.from_dict(user, world),
                   None if scenes is None else tuple(Scene.from_dict(s) for s in scenes),
                   None if conditions is None else {
                       name: ConditionResult.from_dict(name, c, run,
                                                       f"{where}.conditions.{name}", error)
                       for name, c in conditions.items()})


def read_scenarios(results: Mapping[str, Any], world: World, run: Path,
                   error: type[Exception]) -> list[ScenarioResult]:
    """Every scenario of the run ``run``'s ``results`` (as :func:`~xar_pipeline.run.results.
    read_results` read them), typed by :meth:`ScenarioResult.from_dict` with its checks; a
    field missing or of the wrong type, or two scenarios with one id, is ``error`` naming the
    scenario, in one line."""
    where = Path(run) / RESULTS_FILE
    found: list[ScenarioResult] = []
    for i, entry in enumerate(value_at(results, ("scenarios",), list, where, error)):
        field = f"{where}: scenarios[{i}]"
        try:
            scenario = ScenarioResult.from_dict(typed(entry, dict, field, error), world, run,
                                                field, error)
        except error:
            raise
        except XarError as exc:  # the world's own reader's (a layout off its grid)
            raise error(f"{field}: {exc}") from None
        except (KeyError, IndexError, TypeError, ValueError, AttributeError) as exc:
            why = f"missing {exc}" if isinstance(exc, KeyError) else \
                clipped(" ".join(str(exc).split()), 80)
            raise error(f"{field}: not a scenario as xar writes it ({why}); run the manifest "
                        "again") from None
        if any(s.id == scenario.id for s in found):
            raise error(f"{field}.id: got {shown(scenario.id)} a second time; allowed: each "
                        "scenario's own id")
        found.append(scenario)
    return found


def _file(run: Path | None, value: Any, field: str, error: type[Exception]) -> str:
    """``value``, a path in the run folder, checked: inside ``run`` (through any link) where
    it is given, else relative with no ``..``."""
    if run is None:
        return relative_path(value, field, error)
    run_file(run, value, field, error)
    return value
