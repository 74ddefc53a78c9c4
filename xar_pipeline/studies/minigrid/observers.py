"""A MiniGrid room's question 1 (which of these maps is the robot's?) as simulated observers
answer it, on the shared machinery of :mod:`xar_pipeline.evaluation.question`.

The maps are rooms with one object elsewhere (:mod:`xar_pipeline.user_model.minigrid`): the
robot's own room first (the right answer), then the user's map and the estimate, then the
other candidates in their order. A picture shows the agent's pose, what it carries and which
doors are open, and of the other objects only whether each lies where the room starts it, is
carried, or lies elsewhere (dropped): states are compared as :func:`observed_state` has them,
each map's against its own start. So "the agent faces the key where the room has it" is one
picture in every map (a map with the key elsewhere has no such move there), and "there is no
key at A now" is not contradicted by a map in which the robot could drop the key at A later.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Iterable, Sequence

from xar_pipeline.envs.grid import ahead_of
from xar_pipeline.envs.minigrid_world import (
    CARRIED,
    GONE,
    IN_BOX,
    MiniGridDynamics,
    tracked_objects,
)
from xar_pipeline.evaluation import question
from xar_pipeline.evaluation.observers import StudyScenario
from xar_pipeline.present.conditions import ACTED_ON, Edge, ModelView
from xar_pipeline.types import ActionConcept, State, WorldModel
from xar_pipeline.user_model.minigrid import (
    MovedObject,
    RoomAsIs,
    candidate_dynamics,
    candidate_rooms,
)
from xar_pipeline.views.egocentric import dynamics_view
from xar_pipeline.world_model import enumerate_world_model

if TYPE_CHECKING:
    from xar_pipeline.scenario.results import ScenarioResult
    from xar_pipeline.studies.minigrid.world import MiniGridWorld

#: agent x, y, direction, carried type, carried colour: then one int per door
AGENT_FIELDS = 5
#: where a movable object is, as a picture tells it: at its start cell, carried, elsewhere,
#: in its box, gone (an opened box)
AT_START, HELD, ELSEWHERE, BOXED, OPENED = range(5)


def map_id(user_map: MovedObject | RoomAsIs) -> str:
    """A file-name-safe name of a map: ``as-is``, ``yellow_key-1-3``."""
    if isinstance(user_map, MovedObject):
        return f"{user_map.name}-{user_map.cell[0]}-{user_map.cell[1]}"
    return "as-is"


def observed_state(room: MiniGridDynamics):
    """How a picture shows a state of ``room``: the agent's pose, what it carries, the doors,
    and of each movable object whether it lies at its start cell in ``room``, is carried, or
    lies elsewhere (:data:`AT_START` ...)."""
    head = AGENT_FIELDS + sum(o.type == "door" for o in tracked_objects(room.env))
    start = room.start_states()[0]
    starts = [tuple(start[i:i + 2]) for i in range(head, len(start), 2)]
    special = {CARRIED: HELD, IN_BOX: BOXED, GONE: OPENED}

    def observed(state: State) -> State:
        places = [tuple(state[i:i + 2]) for i in range(head, len(state), 2)]
        return tuple(state[:head]) + tuple(
            AT_START if place == begin else special.get(place, ELSEWHERE)
            for place, begin in zip(places, starts))
    return observed


def question_rooms(world: MiniGridWorld, room: MiniGridDynamics, believed: Sequence,
                   n_maps: int = 4) -> list[MovedObject | RoomAsIs]:
    """The ``n_maps`` maps a question 1 offers, each once: the room as it is, those in
    ``believed``, then the other candidates of the family."""
    env = world.manifest.env
    others = candidate_rooms(env.name, env.kwargs, room.seed, room.start_states()[0][:3])
    maps: dict[str, MovedObject | RoomAsIs] = {}
    for found in (RoomAsIs(), *believed, *(c or RoomAsIs() for c in others)):
        if found is not None:
            maps.setdefault(map_id(found), found)
    return list(maps.values())[:n_maps]


def map_dynamics(world: MiniGridWorld, room: MiniGridDynamics,
                 user_map: MovedObject | RoomAsIs | None) -> MiniGridDynamics:
    """The dynamics of one map of ``room``: the room itself, or with its object elsewhere."""
    if not isinstance(user_map, MovedObject):
        return room
    env = world.manifest.env
    return candidate_dynamics(env.name, env.kwargs, room.seed, room.start_states()[0][:3],
                              user_map)


def candidate_maps(world: MiniGridWorld, room: MiniGridDynamics, believed: Sequence,
                   concepts: Iterable[ActionConcept], n_maps: int = 4) -> dict[str, WorldModel]:
    """The maps of a question 1, by :func:`map_id`: observed ideal world models whose edges
    list which of ``concepts`` they realize there, seen through each map's own view."""
    concepts = list(concepts)
    maps = {}
    for user_map in question_rooms(world, room, believed, n_maps):
        dynamics = map_dynamics(world, room, user_map)
        graph = enumerate_world_model(dynamics, max_states=world.manifest.world_model.max_states)
        maps[map_id(user_map)] = question.realized_map(
            graph, ModelView.seen(graph, dynamics_view(dynamics)), concepts,
            observed_state(dynamics))
    return maps


def crossed_edges(world: MiniGridWorld, room: MiniGridDynamics, user_map,
                  crossed: Iterable[tuple[int, int]]) -> list[Edge]:
    """What a red cross at a cell denies: picking up or opening the object the user's map has
    there, as the moves that would do it in that map, in its observed states."""
    cells = {tuple(c) for c in crossed}
    if not cells:
        return []
    dynamics = map_dynamics(world, room, user_map)
    graph = enumerate_world_model(dynamics, max_states=world.manifest.world_model.max_states)
    return question.observed_edges(
        [(s, a, t) for s, t, a in graph.edges(keys=True)
         if a in ACTED_ON and s != t and ahead_of(s) in cells], observed_state(dynamics))


def study_scenario(scenario: ScenarioResult, world: MiniGridWorld, room: MiniGridDynamics,
                   learned: ModelView, n_maps: int = 4) -> StudyScenario | None:
    """One scenario of a MiniGrid run as question 1 asks it, or None without a user model or
    conditions (:func:`~xar_pipeline.evaluation.question.question_scenario`)."""
    user = scenario.user_model
    if not user:
        return None
    believed = [user.true, user.estimate.room]
    return question.question_scenario(
        scenario, learned,
        lambda cells: crossed_edges(world, room, user.estimate.room, cells),
        lambda concepts: candidate_maps(world, room, believed, concepts, n_maps),
        map_id(RoomAsIs()), observed_state(room))
