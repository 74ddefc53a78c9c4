"""Exploring a layout with the learning policy until the experience of it is large enough."""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from xar_pipeline.agents.evaluate import choose_action
from xar_pipeline.envs.experience import ExperienceRecorder
from xar_pipeline.types import Policy


def explore(
    env: ExperienceRecorder,
    policy: Policy,
    layout: Any,
    min_transitions: int,
    max_episodes: int,
    seed: int,
) -> int:
    """Top up the experience of one layout with episodes of the learning (stochastic) policy.

    Runs episodes in ``layout`` until the recorder holds ``min_transitions`` steps of it or
    ``max_episodes`` episodes were run; returns the number of episodes run.
    """
    rng = np.random.default_rng(seed)
    layout_id = layout.layout_id
    episodes = 0
    while (sum(env.experience.get(layout_id, Counter()).values()) < min_transitions
           and episodes < max_episodes):
        obs, _ = env.reset(seed=int(rng.integers(2**31)), options={"layout": layout})
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(choose_action(policy, obs, rng))
            done = terminated or truncated
        episodes += 1
    return episodes
