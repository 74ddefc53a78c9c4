"""Stage 2 on a MiniGrid room: candidates with one object elsewhere, queries, labels, estimate.

The room throughout is ``MiniGrid-DoorKey-5x5-v0`` with env seed 0 (rows y = 0..4, x left to
right; ``^`` the agent at (1,3) facing west, K the key, D the locked door, G the goal)::

    #####
    #.D.#      free floor: (1,1), (3,1), (3,2); the agent's start (1,3) is not free
    #K#.#      the door's wall: x = 2, y = 1..3
    #^#G#
    #####
"""

import time

import numpy as np
import pytest

from xar_pipeline.envs.minigrid_world import CARRIED, MiniGridDynamics, restore
from xar_pipeline.errors import LayoutError, QueryError
from xar_pipeline.user_model import Query, UserModelConfig
from xar_pipeline.user_model.minigrid import (
    MovedObject,
    build_candidates,
    candidate_dynamics,
    candidate_rooms,
    estimate_minigrid_user_model,
    minigrid_query_labels,
    parse_minigrid_query,
)

NAME, SEED = "MiniGrid-DoorKey-5x5-v0", 0
LOCKED, OPEN = 2, 0  # MiniGrid's STATE_TO_IDX
KEY, YELLOW = 5, 4  # OBJECT_TO_IDX["key"], COLOR_TO_IDX["yellow"]
CONFIG = UserModelConfig(dimensions=16, epochs=50)
FREE = [(1, 1), (3, 1), (3, 2)]


@pytest.fixture(scope="module")
def room():
    return MiniGridDynamics(NAME, SEED)


@pytest.fixture(scope="module")
def built(room):
    return build_candidates(room, NAME, {})


def test_the_room_is_the_one_drawn_in_the_docstring(room):
    # (agent x, y, direction, carried type, colour, door state, key x, y)
    assert room.start_states() == [(1, 3, 2, 0, 0, LOCKED, 1, 2)]
    restore(room.env, room.start_states()[0])  # the checks stepped it elsewhere
    grid = room.env.unwrapped.grid
    assert grid.get(2, 1).type == "door" and grid.get(3, 3).type == "goal"
    assert [grid.get(*c) for c in FREE] == [None, None, None]


@pytest.mark.slow
def test_candidates_hand_counted(room):
    candidates = candidate_rooms(NAME, {}, SEED)
    # the room; the door at the 2 other cells of its wall; the key and the goal each on the
    # 3 free cells (6 floor cells less the key's, the goal's and the agent's)
    assert candidates == [None,
                          MovedObject("yellow_door", (2, 2)), MovedObject("yellow_door", (2, 3)),
                          *(MovedObject("yellow_key", c) for c in FREE),
                          *(MovedObject("goal", c) for c in FREE)]
    # the agent posed elsewhere takes (1,1) too, and does not free the reset's cell (1,3),
    # where the reset's agent stands while an object is moved
    moved_agent = candidate_rooms(NAME, {}, SEED, agent=(1, 1, 0))
    assert MovedObject("yellow_key", (1, 3)) not in moved_agent
    assert MovedObject("yellow_key", (1, 1)) not in moved_agent and len(moved_agent) == 7
    room = MiniGridDynamics(NAME, SEED, agent=(1, 1, 0))
    assert len(build_candidates(room, NAME, {})) == 7  # every one of them can be built


def test_moved_object_round_trips_and_reads():
    moved = MovedObject("yellow_key", (1, 1))
    assert MovedObject.from_dict(moved.to_dict()) == moved
    assert moved.describe() == "the yellow key at (1,1)"
    with pytest.raises(LayoutError, match="allowed"):
        MovedObject.from_dict({"name": "yellow_key", "cell": [1]})


@pytest.mark.slow
def test_a_candidates_dynamics_has_the_object_moved():
    # built at all: MiniGridDynamics's determinism checks passed on the moved grid
    key = candidate_dynamics(NAME, {}, SEED, None, MovedObject("yellow_key", (1, 1)))
    assert key.start_states() == [(1, 3, 2, 0, 0, LOCKED, 1, 1)]
    door = candidate_dynamics(NAME, {}, SEED, None, MovedObject("yellow_door", (2, 3)))
    grid = door.env.unwrapped.grid
    assert grid.get(2, 3).type == "door" and grid.get(2, 1).type == "wall"
    goal = candidate_dynamics(NAME, {}, SEED, None, MovedObject("goal", (3, 1)))
    grid = goal.env.unwrapped.grid
    assert grid.get(3, 1).type == "goal" and grid.get(3, 3) is None
    with pytest.raises(LayoutError, match="allowed"):
        candidate_dynamics(NAME, {}, SEED, None, MovedObject("yellow_key", (0, 0)))


def test_good_queries_give_the_state(room):
    assert parse_minigrid_query("why not forward at (1,3) facing north?", room) == Query(
        (1, 3, 3, 0, 0, LOCKED, 1, 2), "forward")
    assert parse_minigrid_query(
        "Toggle at (1,1) facing east, carrying the yellow key and with the yellow door open",
        room) == Query((1, 1, 0, KEY, YELLOW, OPEN, *CARRIED), "toggle")
    # where the room has the key: the user may believe it elsewhere
    assert parse_minigrid_query("pickup at (1,2) facing north", room).state[:2] == (1, 2)


@pytest.mark.parametrize("text, named", [
    ("why not jump at (1,3) facing north?", "allowed: left, right, forward, pickup, drop, "
                                            "toggle, done"),
    ("forward at (1,3) facing up", "allowed: east, south, west, north"),
    ("forward at (7,3) facing north", "x = 7 is off the grid; allowed: x in 0..4"),
    ("forward at (1,1234) facing north", "4 digits; allowed: y in 0..4"),
    ("forward at (0,0) facing north", "is a wall cell; allowed"),
    ("forward at (2,1) facing east", "the yellow door, closed; allowed"),
    ("forward at (1,1) facing east carrying the red ball", "allowed: yellow key"),
    ("forward at (1,1) facing east with the red door open", "allowed: yellow"),
    ("forward at (1,1) facing east quickly", "'quickly' are not understood"),
    ("forward at (1,1)", "expected e.g."),
    ("x" * 500, "at most 200 characters"),
    (42, "not a text"),
])
def test_bad_queries_name_what_is_allowed(room, text, named):
    with pytest.raises(QueryError) as error:
        parse_minigrid_query(text, room)
    message = str(error.value)
    assert named in message and "\n" not in message and len(message) < 300


@pytest.mark.slow
def test_a_query_optimal_only_with_the_key_elsewhere(room, built):
    # facing north from the start: the key blocks the way in the room; in the room with the
    # key at (1,1) forward leads to it; behind the locked door (3,1), (3,2) it is out of reach
    query = parse_minigrid_query("why not forward at (1,3) facing north?", room)
    labels = minigrid_query_labels(built, query)
    assert [c.moved for c in np.array(built)[labels]] == [MovedObject("yellow_key", (1, 1))]
    # carrying the key with the door open, south of (3,1): forward heads for the goal at (3,3)
    # in the room, the door moved to (2,2) and the goal at (3,2); not where (3,1) is out of
    # reach (the door at (2,3) opens onto the goal) or is the goal
    query = parse_minigrid_query("forward at (3,1) facing south carrying the yellow key, "
                                 "with the yellow door open", room)
    holds = {c.moved for c, label in zip(built, minigrid_query_labels(built, query)) if label}
    assert holds == {None, MovedObject("yellow_door", (2, 2)), MovedObject("yellow_key", (1, 1)),
                     MovedObject("goal", (3, 2))}


@pytest.mark.slow
def test_the_posterior_finds_the_one_consistent_candidate(room, built):
    query = parse_minigrid_query("why not pickup at (1,2) facing north?", room)
    assert minigrid_query_labels(built, query).sum() == 1
    estimates = [estimate_minigrid_user_model(room, NAME, {}, [query], CONFIG, seed=3,
                                              candidates=built) for _ in range(2)]
    assert estimates[0] == estimates[1]
    chosen = estimates[0]
    assert chosen.candidates[chosen.posterior] == MovedObject("yellow_key", (1, 1))
    assert chosen.estimated == chosen.posterior and chosen.and_search == chosen.posterior


@pytest.mark.slow
def test_without_queries_the_estimate_is_the_room_itself(room):
    start = time.perf_counter()
    estimate = estimate_minigrid_user_model(room, NAME, {}, [], CONFIG, seed=0)
    assert estimate.estimated == 0 and estimate.candidates[0] is None
    assert estimate.and_search is None
    assert time.perf_counter() - start < 30  # builds its own candidates: about 1 s


@pytest.mark.slow
def test_learned_needs_the_agents_model(room, built):
    with pytest.raises(ValueError, match="own_world_model"):
        estimate_minigrid_user_model(room, NAME, {}, [], UserModelConfig(own_model="learned"),
                                     seed=0, candidates=built)
