"""MiniGrid's egocentric view as SHAP features: codes, geometry and the names of concepts."""

import itertools

import numpy as np
import pytest
from minigrid.core.constants import COLOR_TO_IDX, OBJECT_TO_IDX, STATE_TO_IDX

from xar_pipeline.views.egocentric import (
    AGENT,
    CELL_NAMES,
    EgocentricView,
    cell_of,
    decode,
    encode,
    motion,
    offset_of,
    seen,
)
from xar_pipeline.envs.keydoor import KeyDoorLayout, transition
from xar_pipeline.envs.keydoor import egocentric_images
from xar_pipeline.envs.minigrid_world import MiniGridDynamics

ROOM = KeyDoorLayout(7, ((1, 4),), (3, 2))


def test_codes_round_trip_every_triple_and_real_views():
    triples = np.array(list(itertools.product(range(len(OBJECT_TO_IDX)), range(len(COLOR_TO_IDX)),
                                              range(len(STATE_TO_IDX)))), dtype=np.uint8)
    images = np.resize(triples, (len(triples) // 49 + 1) * 49 * 3).reshape(-1, 7, 7, 3)
    codes = encode(images)
    assert codes.shape == (len(images), 49)
    assert len(np.unique(encode(triples.reshape(-1, 1, 1, 3)))) == len(triples)  # one code each
    np.testing.assert_array_equal(decode(codes), images)
    image_of = egocentric_images(ROOM)
    views = np.stack([image_of(s) for s in [(1, 1, 0, 0, 0), (2, 2, 0, 1, 1), (4, 4, 1, 1, 1)]])
    decoded = decode(encode(views))
    assert decoded.dtype == np.uint8 and decoded.shape == (3, 7, 7, 3)
    np.testing.assert_array_equal(decoded, views)


def test_the_view_geometry_is_minigrids():
    view = EgocentricView(egocentric_images(ROOM))
    # at (1, 3) facing east the key (1, 4) lies to the agent's right, the door (3, 2) two
    # ahead and one to the left; taken, the key is in the agent's own cell
    (east, holding), = [view.features([(1, 3, 0, 0, 0), (1, 3, 1, 1, 0)])]
    names = dict(zip(CELL_NAMES, east))
    key, door = OBJECT_TO_IDX["key"], OBJECT_TO_IDX["door"]
    assert decode(east)[0][cell_of((0, 1))][0] == key
    assert decode(east)[0][cell_of((2, -1))][0] == door
    assert decode(holding)[0][AGENT][0] == key and len(names) == 49
    assert offset_of(cell_of((2, -1))) == (2, -1) and AGENT == (3, 6)


def concept_of(view, state, next_state, cells=None):
    """The name and objects of the step's concept with ``cells`` (default: every changed
    cell) as its features."""
    before, after = view.features([state, next_state])
    changes = tuple((n, b, a) for n, b, a in zip(CELL_NAMES, before, after)
                    if b != a and (cells is None or n in cells))
    named = dict(zip(CELL_NAMES, before)), dict(zip(CELL_NAMES, after))
    return view.name(changes, *named), view.objects(changes, *named)


@pytest.mark.parametrize("state, action, name", [
    ((1, 3, 1, 0, 0), 3, "pick up the yellow key"),
    ((2, 2, 0, 1, 0), 4, "open the yellow door"),
    ((2, 2, 0, 1, 1), 0, "go through the yellow door"),
    ((5, 4, 1, 1, 1), 0, "reach the goal"),
    ((1, 2, 1, 0, 0), 0, "move toward the yellow key"),
    ((1, 3, 0, 0, 0), 2, "turn toward the yellow key"),
    ((3, 2, 0, 1, 1), 0, "move toward the goal"),
])
def test_concepts_of_the_key_door_room_are_named_from_minigrids_objects(state, action, name):
    view = EgocentricView(egocentric_images(ROOM))
    assert concept_of(view, state, transition(ROOM, state, action)[0])[0] == name


def test_a_concept_of_what_an_act_revealed_is_named_by_the_act():
    """Opening the door shows the room behind it: a concept of those cells alone (the door's
    own cell not among them) is still opening the door, not standing still."""
    view = EgocentricView(egocentric_images(ROOM))
    before, after = view.features([(2, 2, 0, 1, 0), (2, 2, 0, 1, 1)])
    revealed = {n for n, b, a in zip(CELL_NAMES, before, after) if b != a} - {"view_3_5"}
    floor_and_walls = {n for n, a in zip(CELL_NAMES, after) if seen(a)[0] in ("empty", "wall")}
    name, objects = concept_of(view, (2, 2, 0, 1, 0), (2, 2, 0, 1, 1),
                               cells=revealed & floor_and_walls)
    assert name == "open the yellow door"
    # ... and about the door, so that its panel draws the door (it drew an empty room)
    assert ("door", "yellow", (1, 0)) in {(o.kind, o.colour, o.offset) for o in objects}


def test_a_concept_carries_its_objects_placed_before_the_step():
    view = EgocentricView(egocentric_images(ROOM))
    name, objects = concept_of(view, (1, 3, 1, 0, 0), (1, 3, 1, 1, 0))
    assert name == "pick up the yellow key"
    (key,) = objects
    assert (key.kind, key.colour, key.offset) == ("key", "yellow", (1, 0))  # the cell ahead
    # only the agent's own cell in the concept: the key is still the one straight ahead
    name, (key,) = concept_of(view, (1, 3, 1, 0, 0), (1, 3, 1, 1, 0), cells={"view_3_6"})
    assert name == "pick up the yellow key" and key.offset == (1, 0)
    assert concept_of(view, (1, 3, 1, 0, 0), (1, 3, 1, 0, 0)) == (
        "no change that matters to the policy", ())


@pytest.mark.slow
def test_a_minigrid_env_of_another_kind_gets_its_own_names():
    """MiniGrid's LavaGapS7, seed 0: lava down x=4 with a gap at y=4, the goal at (5, 5)."""
    world = MiniGridDynamics("MiniGrid-LavaGapS7-v0", seed=0)
    view = EgocentricView(lambda state: world.observation(state)["image"])

    def step(state, action):
        return world.outcomes(state, world.action_names.index(action))[0][0]

    south = (3, 1, 1, 0, 0)     # walking down beside the lava, which lies to its left
    assert concept_of(view, south, step(south, "forward"))[0] == "step past the lava"
    gap = (3, 4, 0, 0, 0)       # facing the gap: through it, lava above and below
    assert concept_of(view, gap, step(gap, "forward"))[0] == "step past the lava"
    above_goal = (5, 4, 1, 0, 0)
    assert concept_of(view, above_goal, step(above_goal, "forward"))[0] == "reach the goal"
    into = (3, 1, 0, 0, 0)      # facing the lava
    assert concept_of(view, into, step(into, "forward"))[0] == "step into the lava"


@pytest.mark.parametrize("state, next_state, moved", [
    ((1, 2, 1, 0, 0), (1, 3, 1, 0, 0), "forward"),
    ((1, 3, 0, 0, 0), (1, 3, 1, 0, 0), "right"),
    ((1, 3, 0, 0, 0), (1, 3, 3, 0, 0), "left"),
    ((1, 3, 1, 0, 0), (1, 3, 1, 1, 0), "still"),
])
def test_the_agents_motion_is_read_off_the_two_views(state, next_state, moved):
    view = EgocentricView(egocentric_images(ROOM))
    before, after = (f.reshape(7, 7) for f in view.features([state, next_state]))
    assert motion(before, after) == moved


@pytest.mark.slow
def test_the_motion_read_off_the_views_is_never_wrong_in_a_room():
    """Every move of one room, holding the key or not: the motion is the true one, or "turn"
    where a symmetric view cannot tell a left turn from a right one."""
    view = EgocentricView(egocentric_images(ROOM))
    starts = [(x, y, d, k, o) for x, y, d, _, _ in ROOM.start_states() for k, o in
              ((0, 0), (1, 0), (1, 1))]
    read = {}
    for state in starts:
        for action, true in ((0, "forward"), (1, "left"), (2, "right"), (3, "still"),
                             (4, "still")):
            after = transition(ROOM, state, action)[0]
            if after != state:
                grids = (f.reshape(7, 7) for f in view.features([state, after]))
                read[state, action] = (true, motion(*grids))
    assert len(read) > 250
    assert all(got == true or (got == "turn" and true in ("left", "right"))
               for true, got in read.values())
    assert sum(got == true for true, got in read.values()) > 0.95 * len(read)


@pytest.mark.slow
def test_kernel_shap_over_the_cells_of_an_additive_policy_is_each_cells_own_term():
    """A policy additive in two cells of the view (a key ahead, a key held) over real MiniGrid
    views: kernel SHAP with the view's sampled coalitions (cells absent from a coalition
    filled from background views) gives each of those cells its own term against the
    background's mean, and every other cell 0 (Shapley values of an additive function)."""
    from xar_pipeline.importance import shap_importance

    world = MiniGridDynamics("MiniGrid-DoorKey-5x5-v0", seed=0)  # the key at (1, 2)
    view = EgocentricView(lambda state: world.observation(state)["image"])
    facing_key = (1, 3, 3, 0, 0, 2, 1, 2)
    background_states = [(1, 3, 0, 0, 0, 2, 1, 2), (1, 3, 1, 0, 0, 2, 1, 2), facing_key,
                         (1, 2, 0, 5, 4, 2, -1, -1)]  # the last holds the key
    ahead, own = CELL_NAMES.index("view_3_5"), CELL_NAMES.index("view_3_6")
    key = OBJECT_TO_IDX["key"]

    def policy(features):
        images = view.observations(features)
        p = 0.2 + 0.3 * (images[:, 3, 5, 0] == key) + 0.1 * (images[:, 3, 6, 0] == key)
        return np.stack([p, 1 - p], axis=1)

    background = view.features(background_states)
    explained = view.features([(1, 2, 3, 5, 4, 2, -1, -1)])  # holding it, facing north
    values = shap_importance(policy, background, explained, [0], view.shap_samples, seed=0)[0]
    is_key = background[:, [ahead, own]] == encode(
        np.array([[[[key, COLOR_TO_IDX["yellow"], 0]] * 7] * 7]))[0, 0]
    expected = np.zeros(len(CELL_NAMES))
    expected[own] = 0.1 * (1 - is_key[:, 1].mean())
    expected[ahead] = 0.3 * (0 - is_key[:, 0].mean())
    assert np.allclose(values, expected, atol=1e-6)
