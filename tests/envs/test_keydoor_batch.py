"""The key/door room as arrays against the env it replaces, side by side on the same seeds and
actions: every observation, reward, done and info, and the experience recorded."""

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from xar_pipeline.envs.keydoor import KeyDoorEnv, KeyDoorLayout, all_layouts, transition
from xar_pipeline.envs.keydoor_batch import KeyDoorBatch
from xar_pipeline.envs.keydoor_vec import KeyDoorVecEnv
from xar_pipeline.world_model import ExperienceRecorder, merge_experience


def reference(layouts, n_envs, observation, max_steps):
    """What xar trained on before: a DummyVecEnv of recorded KeyDoorEnv copies."""
    recorders = []

    def make():
        recorders.append(ExperienceRecorder(KeyDoorEnv(
            size=layouts[0].size, layouts=layouts, observation=observation,
            max_steps=max_steps)))
        return recorders[-1]

    return DummyVecEnv([make for _ in range(n_envs)]), recorders


@pytest.mark.parametrize("size, n_keys, observation, max_steps", [
    (5, 1, "symbolic", 60),     # small: many goals reached, many truncations
    (7, 1, "symbolic", 150),    # the paper's room
    (6, 2, "symbolic", 100),    # two keys: the nearest one is observed, either can be taken
    (5, 1, "egocentric", 60),   # MiniGrid's 7x7 view
])
@pytest.mark.slow
def test_the_batched_env_is_the_env_step_for_step(size, n_keys, observation, max_steps):
    layouts = all_layouts(size, n_keys)[:30]
    n_envs, steps = 8, 5000
    ref, recorders = reference(layouts, n_envs, observation, max_steps)
    batched = KeyDoorVecEnv(layouts, n_envs, observation, max_steps)
    ref.seed(11)
    batched.seed(11)
    assert np.array_equal(ref.reset(), batched.reset())
    # Random actions, biased to forward, so that the goal is reached now and then.
    actions = np.random.default_rng(0).choice(5, p=[0.4, 0.15, 0.15, 0.15, 0.15],
                                              size=(steps, n_envs))
    reached = truncated = 0
    for a in actions:
        obs, reward, done, infos = ref.step(a)
        b_obs, b_reward, b_done, b_infos = batched.step(a)
        assert np.array_equal(obs, b_obs) and obs.dtype == b_obs.dtype
        assert np.array_equal(reward, b_reward) and reward.dtype == b_reward.dtype
        assert np.array_equal(done, b_done)
        for info, b_info in zip(infos, b_infos):
            assert info.keys() == b_info.keys()
            assert info["TimeLimit.truncated"] == b_info["TimeLimit.truncated"]
            if "terminal_observation" in info:
                assert np.array_equal(info["terminal_observation"], b_info["terminal_observation"])
            truncated += info["TimeLimit.truncated"]
        reached += int((reward > 0).sum())
    assert reached >= 3 and truncated >= 3  # both ways an episode ends were compared
    assert batched.experience == merge_experience(r.experience for r in recorders)


def test_the_batch_steps_every_state_and_action_as_transition():
    """Every state of two-key rooms, every action: the batch's next state and goal are
    ``transition``'s."""
    layouts = [KeyDoorLayout(6, ((1, 2), (2, 4)), (3, 3)), KeyDoorLayout(6, ((1, 1),), (2, 4))]
    cases = [(room, (x, y, d, k, o), a)
             for room, layout in enumerate(layouts)
             for x in range(1, 5) for y in range(1, 5) for d in range(4)
             for k in range(len(layout.keys) + 1) for o in (0, 1) for a in range(5)]
    batch = KeyDoorBatch(layouts, len(cases))
    rows = np.arange(len(cases))
    batch.put(rows, np.array([s for _, s, _ in cases]), np.array([r for r, _, _ in cases]))
    reward, terminated, _ = batch.step(rows, np.array([a for _, _, a in cases]))
    for row, (room, state, action) in enumerate(cases):
        expected, goal = transition(layouts[room], state, action)
        assert batch.state(row) == expected
        assert terminated[row] == goal and (reward[row] > 0) == goal


def test_bad_actions_and_rooms_are_refused():
    room = KeyDoorLayout(5, ((1, 1),), (2, 2))
    batch = KeyDoorBatch([room], 2)
    with pytest.raises(ValueError, match="actions must be 0..4"):
        batch.step(np.arange(2), np.array([0, 5]))
    with pytest.raises(ValueError, match="one size"):
        KeyDoorBatch([room, KeyDoorLayout(7, ((1, 1),), (3, 2))], 2)
    with pytest.raises(ValueError, match="not one of this batch's rooms"):
        batch.begin(np.arange(1), [0], [KeyDoorLayout(5, ((1, 2),), (2, 2))])
