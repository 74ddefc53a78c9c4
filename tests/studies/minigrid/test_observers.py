"""A MiniGrid room's question 1 as observers see it: states compared by what a picture shows,
each map against its own start, so a cross ("there is no key at A now") holds in the robot's
room although its robot could drop the key at A later.

The room is ``MiniGrid-DoorKey-5x5-v0`` with env seed 0 (tests/user_model/test_minigrid.py
draws it): the agent at (1,3) facing west, the key at (1,2), the locked door at (2,1); the
user believes the key lies at (1,1).
"""

import pytest

from xar_pipeline.envs.minigrid_world import MiniGridLayout
from xar_pipeline.evaluation import Fact
from xar_pipeline.run import parse_manifest
from xar_pipeline.studies.minigrid.observers import (
    AT_START,
    ELSEWHERE,
    HELD,
    candidate_maps,
    crossed_edges,
    map_id,
    observed_state,
    question_rooms,
)
from xar_pipeline.studies.minigrid.world import MiniGridWorld
from xar_pipeline.user_model.minigrid import MovedObject, RoomAsIs

LOCKED, KEY, YELLOW = 2, 5, 4  # MiniGrid's STATE_TO_IDX["locked"], OBJECT_TO_IDX, COLOR_TO_IDX
USER = MovedObject("yellow_key", (1, 1))
#: from (1,2) facing north, with the key where the user's map starts it, pickup takes it
TAKE_AT_A = ((1, 2, 3, 0, 0, LOCKED, AT_START), "pickup", (1, 2, 3, KEY, YELLOW, LOCKED, HELD))


@pytest.fixture(scope="module")
def world():
    return MiniGridWorld(parse_manifest({
        "name": "t", "env": {"id": "minigrid", "name": "MiniGrid-DoorKey-5x5-v0"},
        "scenarios": [{"id": "s", "env_seed": 0}]}))


@pytest.fixture(scope="module")
def room(world):
    return world.room(MiniGridLayout(0))


def test_a_picture_shows_the_pose_what_is_held_the_doors_and_whether_an_object_moved(room):
    observed = observed_state(room)
    start = room.start_states()[0]
    assert observed(start) == (1, 3, 2, 0, 0, LOCKED, AT_START)
    taken = (*start[:3], KEY, YELLOW, LOCKED, -1, -1)
    assert observed(taken)[-1] == HELD
    dropped = (3, 1, 0, 0, 0, 0, 3, 2)
    assert observed(dropped)[-1] == ELSEWHERE


def test_the_maps_are_the_room_the_users_and_then_the_family(world, room):
    maps = question_rooms(world, room, [USER], n_maps=4)
    assert maps[:2] == [RoomAsIs(), USER] and len(maps) == 4
    assert [map_id(m) for m in maps[:2]] == ["as-is", "yellow_key-1-1"]


def test_a_cross_at_a_denies_the_users_key_and_not_a_dropped_one(world, room):
    denied = crossed_edges(world, room, USER, [(1, 1)])
    assert TAKE_AT_A in denied
    maps = candidate_maps(world, room, [USER], (), n_maps=2)
    fact = Fact(*TAKE_AT_A, possible=False)
    assert fact.holds_in(maps["as-is"]) and not fact.holds_in(maps["yellow_key-1-1"])
    # the robot's own room can drop the key at (1,1) and take it again: another picture
    again = [(s, t) for s, t, a in maps["as-is"].edges(keys=True)
             if a == "pickup" and s[:5] == (1, 2, 3, 0, 0) and t[-1] == HELD]
    assert again and all(s[-1] == ELSEWHERE for s, _ in again)
