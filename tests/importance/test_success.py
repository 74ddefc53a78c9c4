"""The probability of success three ways, with known answers, and against the exact values."""

import numpy as np
import pytest

from xar_pipeline.agents.tabular import Step, TabularAgent, TabularConfig, run_episode
from xar_pipeline.envs.gridworld import ACTION_NAMES, GridWorld, GridWorldEnv
from xar_pipeline.importance.success import (
    LearningBased,
    MemoryBased,
    compare,
    exact_success,
    introspection_success,
)
from xar_pipeline.types import Transition
from xar_pipeline.world_model import enumerate_world_model

DOWN, UP, RIGHT, LEFT = range(4)
NO_TRANSITION = Transition((0,), "a", (0,), 0.0, False)


def step(s, a, s2, a2=None, terminated=False, success=False):
    return Step(s, a, 0.0, s2, a2, terminated, False, 0.0, {"is_success": success},
                NO_TRANSITION)


def exact(world, agent):
    return exact_success(enumerate_world_model(world), agent.action_probs(
        np.arange(world.n_states)), world.index_of, lambda s: s == world.goal, ACTION_NAMES)


def train(world, episodes, seed=0, estimators=(), learn=True, agent=None, **config):
    env = GridWorldEnv(world)
    agent = agent or TabularAgent(world.n_states, 4, TabularConfig(**config), seed)
    for episode in range(episodes):
        run_episode(env, agent, learn=learn, seed=seed + 1 if episode == 0 else None,
                    on_step=lambda s: [e.observe(s) for e in estimators])
    return agent


def test_memory_counts_known_episodes():
    memory = MemoryBased(4, 2)
    # success: 0 -a0-> 1 -a1-> goal; failure: 0 -a0-> 2 -a0-> fail
    memory.observe(step(0, 0, 1, 1)), memory.observe(step(1, 1, 3, None, True, True))
    memory.observe(step(0, 0, 2, 0)), memory.observe(step(2, 0, 3, None, True, False))
    assert memory.taken[0, 0] == 2 and memory.succeeded[0, 0] == 1
    assert memory.p_success[0, 0] == 0.5 and memory.p_success[1, 1] == 1.0
    assert memory.p_success[2, 0] == 0.0 and np.isnan(memory.p_success[3, 0])
    assert memory.n_transitions[0, 0] == 2 and memory.n_transitions[1, 1] == 1
    assert np.isnan(memory.n_transitions[2, 0]) and memory.episode == []


def test_memory_counts_every_occurrence_and_the_last_one_to_the_goal():
    memory = MemoryBased(3, 1)
    for s, s2, done in ((0, 1, False), (1, 0, False), (0, 2, True)):
        memory.observe(step(s, 0, s2, None if done else 0, done, done))
    assert memory.taken[0, 0] == 2 and memory.p_success[0, 0] == 1.0
    assert memory.n_transitions[0, 0] == 1  # from its last occurrence, one step to the goal


def test_learning_based_td_update_known_answer():
    learning = LearningBased(3, 2, alpha=0.5)
    learning.p[1, 1] = 0.8
    learning.observe(step(0, 0, 1, 1))                    # 0 + 0.5 * (0 + 0.8 - 0)
    assert learning.p[0, 0] == pytest.approx(0.4)
    learning.observe(step(1, 1, 2, None, True, True))     # 0.8 + 0.5 * (1 + 0 - 0.8)
    assert learning.p[1, 1] == pytest.approx(0.9)


@pytest.mark.parametrize("q, sigma, expected", [
    (1.0, 0.0, 1.0),      # Q = R^T: log10(1) = 0
    (0.1, 0.0, 0.5),      # one decade below: 1/2 * -1 + 1
    (0.1, 0.2, 0.4),      # the stochasticity term scales it
    (0.01, 0.0, 0.0),     # two decades below: 0
    (0.001, 0.0, 0.0),    # clipped at 0
    (-0.5, 0.0, 0.0),     # the other sign: no probability
    (2.0, 0.0, 1.0),      # clipped at 1
])
def test_introspection_formula_known_answers(q, sigma, expected):
    got = introspection_success(np.array([[q]]), goal_reward=1.0, sigma=sigma,
                                normalization="none")
    assert got[0, 0] == pytest.approx(expected)
    scaled = introspection_success(np.array([[10 * q]]), 10.0, sigma, normalization="none")
    assert scaled[0, 0] == pytest.approx(expected)  # only Q / R^T matters


def test_introspection_min_max_normalization_for_negative_q():
    q = np.array([[-1.0, 0.0, 1.0], [5.0, -7.0, 0.5]])
    mask = np.array([[True, True, True], [False, False, False]])
    got = introspection_success(q, 1.0, sigma=0.2, normalization="min_max", mask=mask)
    expected = 0.8 * np.array([0.0, 0.5 * np.log10(0.5) + 1, 1.0])
    np.testing.assert_allclose(got[0], expected)
    # The row outside the mask is scaled by the masked range too, (q + 1) / 2: 5 -> 3 (above
    # the range, 0.8 * (0.5 log10 3 + 1) = 0.991, under the clip at 1), -7 -> -3 (no
    # probability), 0.5 -> 0.75.
    np.testing.assert_allclose(
        got[1], 0.8 * np.array([0.5 * np.log10(3) + 1, 0.0, 0.5 * np.log10(0.75) + 1]))
    with pytest.raises(ValueError, match="positive"):
        introspection_success(q, 0.0)


def test_exact_success_known_answer():
    # 3 x 1, aversive left, goal right, off-grid moves stay: under the uniform policy
    # V = 1/4 + 1/2 V, so V = 1/2; right succeeds, left fails, up and down stay (1/2).
    world = GridWorld(width=3, height=1, start=(1, 0), goal=(2, 0), aversive=((0, 0),),
                      off_grid="stay")
    agent = TabularAgent(world.n_states, 4, TabularConfig(), 0)
    np.testing.assert_allclose(exact(world, agent)[world.index_of((1, 0))],
                               [0.5, 0.5, 1.0, 0.0])


def test_exact_success_within_a_horizon_known_answer():
    # The same world within h steps: V_k = 1/4 + 1/2 V_{k-1}, V_0 = 0, so V_k = (1 - 2^-k) / 2,
    # and staying put with h steps allowed leaves V_{h-1}.
    world = GridWorld(width=3, height=1, start=(1, 0), goal=(2, 0), aversive=((0, 0),),
                      off_grid="stay")
    probs = TabularAgent(world.n_states, 4, TabularConfig(), 0).action_probs(
        np.arange(world.n_states))
    for horizon in (1, 2, 5, 30):
        got = exact_success(enumerate_world_model(world), probs, world.index_of,
                            lambda s: s == world.goal, ACTION_NAMES, horizon=horizon)
        stay = (1 - 2.0 ** -(horizon - 1)) / 2
        np.testing.assert_allclose(got[world.index_of((1, 0))], [stay, stay, 1.0, 0.0])
    with pytest.raises(ValueError, match="horizon"):
        exact_success(enumerate_world_model(world), probs, world.index_of,
                      lambda s: s == world.goal, ACTION_NAMES, horizon=0)


@pytest.mark.parametrize("horizon", [None, 100])
def test_exact_success_of_a_policy_that_loops(horizon):
    # 3 x 1, goal right, no aversive state, bumping at the edges; the policy always goes left,
    # so it sits at (0, 0) for ever: I - M is singular there, and the answer there is still 0.
    world = GridWorld(width=3, height=1, start=(0, 0), goal=(2, 0), aversive=(),
                      off_grid="stay")
    probs = np.zeros((world.n_states, 4))
    probs[:, LEFT] = 1.0
    got = exact_success(enumerate_world_model(world), probs, world.index_of,
                        lambda s: s == world.goal, ACTION_NAMES, horizon=horizon)
    np.testing.assert_array_equal(got[world.index_of((1, 0))], [0.0, 0.0, 1.0, 0.0])
    np.testing.assert_array_equal(got[world.index_of((0, 0))], [0.0, 0.0, 0.0, 0.0])


def test_every_path_fails_gives_zero_and_one_step_to_the_goal_gives_one():
    world = GridWorld()
    memory, learning = MemoryBased(world.n_states, 4), LearningBased(world.n_states, 4, 0.1)
    agent = train(world, 400, estimators=(memory, learning), algorithm="sarsa", alpha=0.1,
                  temperature=0.5)
    introspection = introspection_success(agent.q, 1.0, mask=memory.taken > 0)
    truth = exact(world, agent)
    start, beside_goal = world.index_of((0, 0)), world.index_of((2, 2))
    for fails in (UP, LEFT):  # off the grid, every time
        assert memory.taken[start, fails] > 10
        assert memory.p_success[start, fails] == 0.0 and learning.p[start, fails] == 0.0
        assert truth[start, fails] == 0.0 and introspection[start, fails] == 0.0
    assert memory.taken[beside_goal, RIGHT] > 10
    assert memory.p_success[beside_goal, RIGHT] == 1.0 and truth[beside_goal, RIGHT] == 1.0
    assert learning.p[beside_goal, RIGHT] == pytest.approx(1.0, abs=0.01)
    assert introspection[beside_goal, RIGHT] == pytest.approx(1.0, abs=0.02)


@pytest.mark.slow
def test_memory_and_learning_agree_after_enough_episodes_on_the_deterministic_task():
    world = GridWorld()
    agent = train(world, 300, algorithm="sarsa", alpha=0.1, temperature=0.5)
    # The policy fixed from here on: both estimate its probability of success, which
    # exact_success knows. Thresholds hold over seeds 0-3 with room to spare; a TD table with
    # alpha 0.05 keeps a spread of a few hundredths per pair, memory an average's.
    memory, learning = MemoryBased(world.n_states, 4), LearningBased(world.n_states, 4, 0.05)
    train(world, 3000, seed=7, estimators=(memory, learning), learn=False, agent=agent)
    truth = exact(world, agent)
    often = memory.taken >= 200
    assert often.sum() >= 20
    agreement = compare(memory.p_success, learning.p, often)
    assert agreement["pearson"] > 0.97 and agreement["mse"] < 0.004
    np.testing.assert_allclose(learning.p[often], memory.p_success[often], atol=0.2)
    against_truth = compare(truth, memory.p_success, often)
    assert against_truth["pearson"] > 0.99 and against_truth["mse"] < 0.002
    np.testing.assert_allclose(memory.p_success[often], truth[often], atol=0.1)


def test_compare_known_answer():
    reference = np.array([0.0, 0.5, 1.0, np.nan])
    got = compare(reference, np.array([0.1, 0.6, 1.1, 0.3]))
    assert got == {"pearson": pytest.approx(1.0), "mse": pytest.approx(0.01), "n_pairs": 3}
    assert compare(reference, np.full(4, 0.5))["pearson"] is None  # constant: undefined
