"""Every env xar registers: built by ``gymnasium.make(id)`` alone, with the settings of the
study manifests in experiments/ as its defaults, passing gymnasium's env checker, and
reproducible from its seed."""

from dataclasses import replace
from pathlib import Path

import gymnasium
import numpy as np
import pytest
import yaml
from gymnasium.utils.env_checker import check_env

from xar_pipeline.envs import (
    AIBO_PREFERENCES_ID,
    AIBO_SURVIVAL_ID,
    ENVS,
    GRIDWORLD_ID,
    GRIDWORLD_STOCHASTIC_ID,
    KEYDOOR_ID,
)
from xar_pipeline.envs.petrobot import Preferences, SimulatedUser, Survival
from xar_pipeline.envs.gridworld import GridWorld
from xar_pipeline.envs.keydoor import all_layouts

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"
IDS = [KEYDOOR_ID, GRIDWORLD_ID, GRIDWORLD_STOCHASTIC_ID, AIBO_SURVIVAL_ID, AIBO_PREFERENCES_ID]


def manifest(name: str) -> dict:
    return yaml.safe_load((EXPERIMENTS / name).read_text())


def rollout(env_id: str, seed: int, steps: int = 300) -> list[tuple]:
    """``steps`` steps of uniformly random allowed actions, the env and the actions seeded
    with ``seed``, resetting at every episode's end: (obs, reward, terminated, truncated)."""
    env = gymnasium.make(env_id)
    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    trajectory = [(np.asarray(obs).tolist(),)]
    for _ in range(steps):
        mask = info.get("action_mask")
        action = env.action_space.sample(None if mask is None else mask.astype(np.int8))
        obs, reward, terminated, truncated, info = env.step(action)
        trajectory.append((np.asarray(obs).tolist(), float(reward), terminated, truncated))
        if terminated or truncated:
            obs, info = env.reset()
            trajectory.append((np.asarray(obs).tolist(),))
    return trajectory


def test_every_registered_xar_env_is_tested_here():
    assert sorted(i for i in gymnasium.registry if i.startswith("xar/")) == sorted(IDS)
    assert sorted(ENVS) == sorted(IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_builds_with_its_defaults_and_passes_the_env_checker(env_id):
    env = gymnasium.make(env_id)
    check_env(env.unwrapped)
    assert env.unwrapped.spec.id == env_id


@pytest.mark.parametrize("env_id", IDS)
def test_a_seeded_rollout_is_reproduced_and_the_seed_matters(env_id):
    first = rollout(env_id, seed=7)
    assert rollout(env_id, seed=7) == first
    assert rollout(env_id, seed=8) != first


def test_keydoor_defaults_are_the_papers_room():
    env = manifest("paper.yaml")["env"]
    room = gymnasium.make(KEYDOOR_ID).unwrapped
    assert (env["size"], env["observation"]) == (7, "symbolic")
    assert room.layouts == tuple(all_layouts(env["size"], 1))
    assert room.observation_mode == env["observation"]
    assert room.observation_space.shape == (9,)
    assert room.max_steps == 4 * 7 ** 2  # the manifest's max_steps: null


def test_gridworld_defaults_are_the_talks_two_tasks():
    env = manifest("gridworld.yaml")["env"]
    talk = GridWorld(env["width"], env["height"], tuple(env["start"]), tuple(env["goal"]),
                     tuple(map(tuple, env["aversive"])), (), 0.0, env["off_grid"],
                     env["rewards"]["goal"], env["rewards"]["fail"], env["rewards"]["step"])
    deterministic = gymnasium.make(GRIDWORLD_ID).unwrapped
    stochastic = gymnasium.make(GRIDWORLD_STOCHASTIC_ID).unwrapped
    assert deterministic.world == talk
    assert stochastic.world == replace(talk, slip=env["slip"])
    assert stochastic.world.slip == 0.2
    assert deterministic.max_steps == stochastic.max_steps == env["max_steps"] == 100


def test_survival_defaults_are_the_papers():
    env = manifest("petrobot_survival.yaml")["env"]
    robot = gymnasium.make(AIBO_SURVIVAL_ID).unwrapped
    assert robot.mdp == Survival(tuple(env["play_drain"]), tuple(env["charger_drain"]),
                                 float(env["play_reward"]))
    assert robot.max_steps == env["max_steps"] == 1000


def test_preference_defaults_are_the_studys_first_user_and_session():
    study = manifest("petrobot_preferences.yaml")
    user = study["users"][0]
    robot = gymnasium.make(AIBO_PREFERENCES_ID).unwrapped
    assert robot.mdp == Preferences(SimulatedUser(user["name"], tuple(user["favourite"])))
    assert robot.mdp.user.favourite == ("shake", "turn", "follow")
    assert robot.session_seconds == 60 * study["env"]["session_minutes"] == 7200
    assert robot.ignored_seconds == study["env"]["ignored_seconds"] == 270
