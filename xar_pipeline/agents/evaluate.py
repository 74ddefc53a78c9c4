"""Success rate and mean return of any :class:`~xar_pipeline.types.Policy` on given layouts."""

from __future__ import annotations

from typing import Sequence

import gymnasium as gym
import numpy as np

from xar_pipeline.types import EvaluationResult, Policy


def choose_action(policy: Policy, observation: np.ndarray, rng: np.random.Generator | None) -> int:
    """The most probable action, or one drawn from the policy when ``rng`` is given."""
    probs = policy.action_probs(observation[None])[0]
    if rng is None:
        return int(np.argmax(probs))
    return int(rng.choice(len(probs), p=probs / probs.sum()))


def evaluate_policy(
    policy: Policy,
    env: gym.Env,
    layouts: Sequence,
    n_episodes: int,
    seed: int,
    deterministic: bool = True,
) -> EvaluationResult:
    """Run ``n_episodes`` episodes spread evenly over ``layouts`` (the env draws the start).

    With ``deterministic`` the policy takes its most probable action, as SB3's
    ``evaluate_policy`` does; otherwise it samples, as it did while learning.
    """
    rng = np.random.default_rng(seed)
    action_rng = None if deterministic else rng
    successes, returns = 0, []
    for episode in range(n_episodes):
        layout = layouts[episode % len(layouts)]
        obs, _ = env.reset(seed=int(rng.integers(2**31)), options={"layout": layout})
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(choose_action(policy, obs, action_rng))
            total += float(reward)
            done = terminated or truncated
        successes += bool(terminated)
        returns.append(total)
    return EvaluationResult(success_rate=successes / n_episodes,
                            mean_return=float(np.mean(returns)), n_episodes=n_episodes,
                            n_layouts=min(len(layouts), n_episodes))
