"""The grid world of Cruz et al.: the talk's layout, the dynamics, the env, the world model."""

from collections import Counter

import pytest

from xar_pipeline.envs.gridworld import ACTION_NAMES, OFF_GRID, GridWorld, GridWorldEnv
from xar_pipeline.errors import LayoutError
from xar_pipeline.world_model import enumerate_world_model

DOWN, UP, RIGHT, LEFT = range(4)


def test_the_talks_layout_by_default():
    world = GridWorld()
    assert (world.width, world.height, world.start, world.goal) == (4, 3, (0, 0), (3, 2))
    assert world.aversive == ((3, 1),) and ACTION_NAMES == ("down", "up", "right", "left")
    assert world.n_states == 13  # 12 cells and off the grid
    assert [world.state_of(world.index_of(c)) for c in world.cells()] == world.cells()
    assert world.state_of(12) == OFF_GRID and world.index_of(OFF_GRID) == 12


@pytest.mark.parametrize("state, action, expected", [
    ((0, 0), DOWN, ((0, 1), 1.0, -0.01, False)),
    ((0, 0), RIGHT, ((1, 0), 1.0, -0.01, False)),
    ((0, 0), UP, (OFF_GRID, 1.0, -1.0, True)),      # leaving the grid fails
    ((0, 0), LEFT, (OFF_GRID, 1.0, -1.0, True)),
    ((2, 2), RIGHT, ((3, 2), 1.0, 1.0, True)),      # the goal
    ((2, 1), RIGHT, ((3, 1), 1.0, -1.0, True)),     # the aversive state
])
def test_deterministic_outcomes(state, action, expected):
    assert GridWorld().outcomes(state, action) == [expected]


def test_slip_goes_to_the_two_sides_and_merges_equal_outcomes():
    world = GridWorld(slip=0.2)
    assert sorted(world.outcomes((1, 1), DOWN)) == sorted([
        ((1, 2), 0.8, -0.01, False), ((2, 1), 0.1, -0.01, False), ((0, 1), 0.1, -0.01, False)])
    # In the corner with "stay", both off-grid directions leave the agent where it is.
    corner = GridWorld(slip=0.2, off_grid="stay")
    assert sorted(corner.outcomes((0, 0), UP)) == sorted([
        ((0, 0), pytest.approx(0.9), -0.01, False), ((1, 0), 0.1, -0.01, False)])


def test_walls_block_and_stay_mode_keeps_the_agent_on_the_grid():
    world = GridWorld(walls=((1, 1),), off_grid="stay")
    assert world.outcomes((1, 0), DOWN) == [((1, 0), 1.0, -0.01, False)]
    assert world.outcomes((0, 0), UP) == [((0, 0), 1.0, -0.01, False)]


def test_env_samples_the_outcomes():
    env = GridWorldEnv(GridWorld(slip=0.2))
    env.reset(seed=0)
    landed = Counter()
    for _ in range(4000):
        env.reset()
        obs, reward, terminated, truncated, info = env.step(DOWN)
        landed[env.world.state_of(obs)] += 1
    assert abs(landed[(0, 1)] / 4000 - 0.8) < 0.025
    assert abs(landed[(1, 0)] / 4000 - 0.1) < 0.02 and abs(landed[OFF_GRID] / 4000 - 0.1) < 0.02


def test_success_info_termination_and_truncation():
    env = GridWorldEnv(GridWorld(), max_steps=3)
    env.reset(seed=0)
    for action in (RIGHT, RIGHT, DOWN):
        obs, reward, terminated, truncated, info = env.step(action)
    assert env.state == (2, 1) and truncated and not terminated and not info["is_success"]
    env = GridWorldEnv(GridWorld())
    env.reset(seed=0)
    for action in (DOWN, DOWN, RIGHT, RIGHT, RIGHT):
        obs, reward, terminated, truncated, info = env.step(action)
    assert terminated and info["is_success"] and reward == 1.0 and obs == 11


def test_two_copies_with_one_seed_agree_step_by_step():
    first, second = (GridWorldEnv(GridWorld(slip=0.3)) for _ in range(2))
    first.reset(seed=5), second.reset(seed=5)
    for i in range(300):
        a = first.step(i % 4)
        assert a == second.step(i % 4)
        if a[2] or a[3]:
            first.reset(), second.reset()


def test_impossible_worlds_name_the_field():
    assert GridWorld(goal=(4, 2)).problems() == [
        ("goal", "got [4, 2]; a cell of the grid is x from 0 to 3, y from 0 to 2")]
    assert GridWorld(aversive=((0, 0),)).problems()[0][0] == "aversive[0]"
    with pytest.raises(LayoutError, match="walls: .* cannot be reached"):
        GridWorld(width=3, height=1, start=(0, 0), goal=(2, 0), aversive=(),
                  walls=((1, 0),)).check()


def test_a_goal_cut_off_names_what_cuts_it_off():
    line = dict(width=3, height=1, start=(0, 0), goal=(2, 0))
    # The aversive cell alone cuts the line off, and there are no walls: only it is named.
    assert GridWorld(**line, aversive=((1, 0),)).problems() == [
        ("aversive", "got [[1, 0]]; the goal cannot be reached from the start without entering "
                     "an aversive cell, which ends the episode")]
    # The talk's world with a second aversive cell beside the goal.
    assert [f for f, _ in GridWorld(aversive=((3, 1), (2, 2))).problems()] == ["aversive"]
    # Neither alone cuts it off, the two together do.
    (field, message), = GridWorld(aversive=((3, 1),), walls=((2, 2),)).problems()
    assert field == "aversive" and "together with the walls [[2, 2]]" in message
    # Each alone does.
    both = GridWorld(width=4, height=1, start=(0, 0), goal=(3, 0), aversive=((2, 0),),
                     walls=((1, 0),)).problems()
    assert [f for f, _ in both] == ["walls", "aversive"]
    with pytest.raises(LayoutError, match=r"aversive: got \[\[1, 0\]\]; the goal cannot"):
        GridWorld(**line, aversive=((1, 0),)).check()


def test_ideal_world_model_of_the_talks_world():
    graph = enumerate_world_model(GridWorld())
    # 10 cells to act in, the goal, the aversive state and off the grid
    assert graph.number_of_nodes() == 13 and graph.number_of_edges() == 40
    stochastic = enumerate_world_model(GridWorld(slip=0.2))
    for state in stochastic.nodes:
        for action in ACTION_NAMES:
            total = sum(d["prob"] for _, _, k, d in stochastic.out_edges(state, keys=True,
                                                                         data=True) if k == action)
            assert total == pytest.approx(1.0) or not stochastic.out_degree(state)
