import gymnasium
import numpy as np
import pytest
from minigrid.core.constants import OBJECT_TO_IDX

import xar_pipeline.envs  # noqa: F401  (registers the env)
from xar_pipeline.envs import KEYDOOR_ID
from xar_pipeline.envs.keydoor import (
    Action,
    KeyDoorEnv,
    KeyDoorLayout,
    all_layouts,
    symbolic_observation,
    transition,
)
from xar_pipeline.errors import LayoutError

# pickup, turn east, open, through the door, on, turn south, onto the goal
SOLUTION = [Action.pickup, Action.right, Action.open, Action.forward, Action.forward,
            Action.right, Action.forward]


def fixed_env(layout, **kwargs):
    return KeyDoorEnv(size=layout.size, layouts=[layout], **kwargs)


def test_solution_reaches_goal_with_time_discounted_reward(tiny_layout):
    env = fixed_env(tiny_layout, max_steps=20)
    env.reset(seed=0)
    for i, action in enumerate(SOLUTION):
        _, reward, terminated, truncated, _ = env.step(action)
        last = i == len(SOLUTION) - 1
        assert terminated == last and not truncated
        assert reward == (pytest.approx(1 - 0.9 * 7 / 20) if last else 0.0)
    assert env.state == (3, 3, 1, 1, 1)


@pytest.mark.parametrize("action, expected", [
    (Action.left, (1, 2, 2, 0, 0)),      # north -> west
    (Action.right, (1, 2, 0, 0, 0)),     # north -> east
    (Action.forward, (1, 2, 3, 0, 0)),   # the key blocks the way
    (Action.open, (1, 2, 3, 0, 0)),      # facing the key, not the door
    (Action.pickup, (1, 2, 3, 1, 0)),    # key 1 taken
])
def test_each_action_from_the_start(tiny_layout, action, expected):
    assert transition(tiny_layout, (1, 2, 3, 0, 0), action) == (expected, False)


def test_door_needs_a_key_and_blocks_until_open(tiny_layout):
    facing_door = (1, 2, 0, 0, 0)
    assert transition(tiny_layout, facing_door, Action.open)[0] == facing_door
    assert transition(tiny_layout, facing_door, Action.forward)[0] == facing_door
    with_key = (1, 2, 0, 1, 0)
    opened = transition(tiny_layout, with_key, Action.open)[0]
    assert opened == (1, 2, 0, 1, 1)
    assert transition(tiny_layout, opened, Action.open)[0] == opened  # stays open
    assert transition(tiny_layout, opened, Action.forward)[0] == (2, 2, 0, 1, 1)


def test_walls_and_second_pickup_change_nothing(tiny_layout):
    facing_wall = (1, 3, 1, 1, 0)
    for action in (Action.forward, Action.pickup, Action.open):
        assert transition(tiny_layout, facing_wall, action)[0] == facing_wall


def test_truncates_at_max_steps(tiny_layout):
    env = fixed_env(tiny_layout, max_steps=3)
    env.reset(seed=0)
    results = [env.step(Action.left)[2:4] for _ in range(3)]
    assert results == [(False, False), (False, False), (False, True)]


@pytest.mark.parametrize("observation", ["symbolic", "egocentric"])
def test_two_copies_with_one_seed_agree_step_by_step(observation):
    envs = [gymnasium.make(KEYDOOR_ID, size=7, observation=observation) for _ in range(2)]
    obs = [env.reset(seed=123)[0] for env in envs]
    rng = np.random.default_rng(0)
    for _ in range(600):
        action = int(rng.integers(5))
        out = [env.step(action) for env in envs]
        np.testing.assert_array_equal(out[0][0], out[1][0])
        assert out[0][1:4] == out[1][1:4]
        if out[0][2] or out[0][3]:
            obs = [env.reset()[0] for env in envs]
            np.testing.assert_array_equal(obs[0], obs[1])


def test_layouts_are_drawn_anew_each_episode():
    env = gymnasium.make(KEYDOOR_ID, size=7)
    env.reset(seed=0)
    layouts = {env.unwrapped.layout for _ in range(30) if env.reset() is not None}
    assert len(layouts) > 10
    assert all(layout.goal == (5, 5) for layout in layouts)


def test_symbolic_observation_has_the_papers_nine_numbers(tiny_layout):
    np.testing.assert_array_equal(symbolic_observation(tiny_layout, (1, 2, 3, 0, 0)),
                                  [1, 1, 2, 2, 1, 2, 3, 0, 0])
    # a held key is where the agent is
    np.testing.assert_array_equal(symbolic_observation(tiny_layout, (2, 2, 0, 1, 1)),
                                  [2, 2, 2, 2, 2, 2, 0, 1, 1])


def test_symbolic_observation_shows_the_nearest_of_two_keys():
    layout = KeyDoorLayout(7, ((1, 1), (1, 5)), (3, 3))
    assert tuple(symbolic_observation(layout, (1, 4, 0, 0, 0))[:2]) == (1, 5)
    assert tuple(symbolic_observation(layout, (2, 1, 0, 0, 0))[:2]) == (1, 1)


def test_egocentric_view_shows_the_key_ahead_then_carried(tiny_layout):
    env = fixed_env(tiny_layout, observation="egocentric")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (7, 7, 3) and obs.dtype == np.uint8
    key = OBJECT_TO_IDX["key"]
    assert obs[3, 5, 0] == key   # the cell straight ahead
    assert obs[3, 6, 0] != key   # nothing carried yet
    obs, *_ = env.step(Action.pickup)
    assert obs[3, 5, 0] != key and obs[3, 6, 0] == key


@pytest.mark.slow
def test_renders_headless(tiny_layout):
    env = fixed_env(tiny_layout, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (5 * 32, 5 * 32, 3)

    def centre(x, y):
        return tuple(int(c) for c in frame[y * 32 + 16, x * 32 + 16])

    # MiniGrid's colours: walls (100, 100, 100), floor black, the goal (0, 255, 0), the key
    # (255, 255, 0), the agent (255, 0, 0). The cells the agent sees (facing north from (1,2):
    # x 0..2, y 0..2) are lightened 30 % towards white, truncated: 100 -> 146, 0 -> 76.
    assert centre(4, 4) == (100, 100, 100) and centre(0, 0) == (146, 146, 146)
    assert centre(3, 3) == (0, 255, 0)       # the goal, behind the dividing wall: unseen
    assert centre(1, 3) == (0, 0, 0)         # the floor behind the agent: unseen
    assert centre(1, 1) == (255, 255, 76)    # the key, seen
    assert centre(1, 2) == (255, 76, 76)     # the agent, in its own view


@pytest.mark.parametrize("layout, field", [
    (KeyDoorLayout(7, ((3, 2),), (3, 4)), "keys[0]"),        # key inside the dividing wall
    (KeyDoorLayout(7, ((0, 2),), (3, 4)), "keys[0]"),        # key in the outer wall
    (KeyDoorLayout(7, ((4, 2),), (3, 4)), "keys[0]"),        # key behind the door
    (KeyDoorLayout(7, ((1, 2),), (3, 0)), "door"),           # door in the outer wall
    (KeyDoorLayout(7, ((1, 2),), (1, 2)), "door"),           # door not in a dividing wall
    (KeyDoorLayout(7, ((1, 2),), (9, 9)), "door"),           # off the grid
    (KeyDoorLayout(7, ((1, 2),), (3, 4), (1, 2, 0)), "agent"),  # agent on the key
    (KeyDoorLayout(7, ((1, 2),), (3, 4), (1, 1, 7)), "agent"),  # no such direction
])
def test_impossible_layouts_name_the_field(layout, field):
    assert field in [f for f, _ in layout.problems()]
    with pytest.raises(LayoutError, match=field.replace("[", r"\[")):
        layout.check()


def test_all_layouts_are_valid_and_counted():
    layouts = all_layouts(7)
    # wall at x=2, 3, 4; 5 door rows each; 5, 10, 15 key cells
    assert len(layouts) == 5 * (5 + 10 + 15)
    assert all(not layout.problems() for layout in layouts)


@pytest.mark.slow
def test_keys_that_block_the_way_or_fill_the_room_are_impossible():
    # In a 5x5 room the column left of the wall has 3 cells; two keys on (1,1) and (1,2) wall
    # the agent at (1,3) off from the door at (2,1): it can take only one of them.
    assert "block every way" in KeyDoorLayout(5, ((1, 1), (1, 2)), (2, 1)).problems()[0][1]
    assert not KeyDoorLayout(5, ((1, 1), (1, 3)), (2, 2)).problems()
    assert "leaving none for the agent" in KeyDoorLayout(
        5, ((1, 1), (1, 2), (1, 3)), (2, 2)).problems()[0][1]
    assert all(not layout.problems() for layout in all_layouts(6, 2))


def test_key_order_does_not_change_the_room():
    a = KeyDoorLayout(7, ((1, 3), (1, 1)), (3, 2))
    b = KeyDoorLayout(7, ((1, 1), (1, 3)), (3, 2))
    assert a == b and a.layout_id == b.layout_id == "s7_k1-1_k1-3_d3-2"
