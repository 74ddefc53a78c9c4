"""The agent's experience: how often each transition was made in each layout, counted by a
wrapper around the env while the agent acts (:class:`ExperienceRecorder`). The learned world
model is built from it (:func:`~xar_pipeline.world_model.build_world_model`) and
:mod:`xar_pipeline.world_model.record` saves it beside the policy."""

from __future__ import annotations

from collections import Counter
from typing import Iterable

import gymnasium as gym

from xar_pipeline.types import Transition

#: layout id -> how often each transition was experienced in that layout
Experience = dict[str, Counter]


class ExperienceRecorder(gym.Wrapper):
    """Counts every transition the wrapped env makes, per layout.

    The wrapped env must expose ``state`` (the abstract state), ``layout_id`` and
    ``action_names``: :class:`~xar_pipeline.envs.keydoor.KeyDoorEnv` does, and
    :class:`~xar_pipeline.envs.minigrid_world.MiniGridTask` for any MiniGrid env.
    """

    def __init__(self, env: gym.Env, experience: Experience | None = None):
        super().__init__(env)
        self.experience: Experience = {} if experience is None else experience

    def step(self, action):
        task = self.env
        state = task.state
        obs, reward, terminated, truncated, info = task.step(action)
        transition = Transition(state, task.action_names[int(action)], task.state,
                                float(reward), bool(terminated))
        self.experience.setdefault(task.layout_id, Counter())[transition] += 1
        return obs, reward, terminated, truncated, info


def merge_experience(parts: Iterable[Experience]) -> Experience:
    merged: Experience = {}
    for part in parts:
        for layout_id, counts in part.items():
            merged.setdefault(layout_id, Counter()).update(counts)
    return merged
