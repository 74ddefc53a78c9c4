"""Success rate and mean return of any :class:`~xar_pipeline.types.Policy` on given layouts."""

from __future__ import annotations

from typing import Callable, Sequence

import gymnasium as gym
import numpy as np

from xar_pipeline.types import EvaluationResult, Policy, Transition


def choose_action(policy: Policy, observation: np.ndarray, rng: np.random.Generator | None) -> int:
    """The most probable action, or one drawn from the policy when ``rng`` is given."""
    draws = None if rng is None else rng.random(1)
    return int(choose_actions(policy, observation[None], draws)[0])


def choose_actions(policy: Policy, observations: np.ndarray,
                   draws: np.ndarray | None) -> np.ndarray:
    """Actions for a batch, with one policy call: the most probable ones when ``draws`` is
    None, else sampled by inverting each row's distribution at its uniform draw."""
    return pick_actions(policy.action_probs(observations), draws)


def pick_actions(probs: np.ndarray, draws: np.ndarray | None) -> np.ndarray:
    """Row-wise argmax of ``probs``, or with uniform ``draws`` a sample from each row."""
    if draws is None:
        return probs.argmax(axis=1)
    cumulative = np.cumsum(probs / probs.sum(axis=1, keepdims=True), axis=1)
    return np.minimum((draws[:, None] > cumulative).sum(axis=1), probs.shape[1] - 1)


def evaluate_policy(
    policy: Policy,
    make_env: Callable[[], gym.Env],
    layouts: Sequence,
    n_episodes: int,
    seed: int,
    deterministic: bool = True,
    batch: int = 100,
) -> EvaluationResult:
    """Run ``n_episodes`` episodes spread evenly over ``layouts`` (the env draws the start).

    With ``deterministic`` the policy takes its most probable action, as SB3's
    ``evaluate_policy`` does; otherwise it samples, as it did while learning. Up to ``batch``
    episodes run side by side so that the policy is called once per step for all of them;
    each episode's layout and seed are fixed by its index, so the result does not depend on
    ``batch``.
    """
    episode_seeds = np.random.default_rng(seed).integers(2**31, size=n_episodes)
    # One generator per episode, so that sampled actions do not depend on the batching.
    action_rngs = [np.random.default_rng(s) for s in episode_seeds]
    envs = [make_env() for _ in range(min(batch, n_episodes))]
    successes, returns = 0, []
    for first in range(0, n_episodes, len(envs)):
        episodes = range(first, min(first + len(envs), n_episodes))
        obs = [env.reset(seed=int(episode_seeds[i]), options={"layout": layouts[i % len(layouts)]})
               [0] for env, i in zip(envs, episodes)]
        running = list(range(len(episodes)))
        totals = [0.0] * len(episodes)
        while running:
            draws = None if deterministic else np.array(
                [action_rngs[first + j].random() for j in running])
            actions = choose_actions(policy, np.stack([obs[j] for j in running]), draws)
            still_running = []
            for j, action in zip(running, actions):
                obs[j], reward, terminated, truncated, _ = envs[j].step(int(action))
                totals[j] += float(reward)
                if terminated and reward > 0:  # MiniGrid's lava also ends an episode, with 0
                    successes += 1
                if not (terminated or truncated):
                    still_running.append(j)
            running = still_running
        returns.extend(totals)
    return EvaluationResult(success_rate=successes / n_episodes,
                            mean_return=float(np.mean(returns)), n_episodes=n_episodes,
                            n_layouts=min(len(layouts), n_episodes))


def plan(make_env: Callable[[], gym.Env], policy: Policy, start: tuple, seed: int,
         tries: int = 50) -> list[Transition] | None:
    """The agent's plan from ``start``: its greedy rollout if that reaches the goal (ends the
    episode with a reward; stepping into MiniGrid's lava ends it with none), else the
    shortest of ``tries`` sampled rollouts that does (a greedy policy can loop where the
    sampling one it was trained as does not); None if none does.

    The env must offer ``set_state`` and ``state`` (the key/door env does).
    """
    rng = np.random.default_rng(seed)
    env = make_env()
    best = None
    for attempt in range(tries + 1):
        env.reset(seed=int(rng.integers(2**31)))
        env.set_state(start)
        path, done = [], False
        obs = env.observe(start)
        while not done:
            state = env.state
            action = choose_action(policy, obs, None if attempt == 0 else rng)
            obs, reward, terminated, truncated, _ = env.step(action)
            path.append(Transition(state, env.action_names[action], env.state, float(reward),
                                   bool(terminated)))
            done = terminated or truncated
        if terminated and reward > 0 and (best is None or len(path) < len(best)):
            best = path
        if attempt == 0 and best is not None:
            return best
    return best
