"""Success rate and mean return of any :class:`~xar_pipeline.types.Policy` on given layouts."""

from __future__ import annotations

from typing import Callable, Protocol, Sequence

import gymnasium as gym
import numpy as np

from xar_pipeline.types import EvaluationResult, Policy, State, Transition

#: the held-out success (sampling, as the agent acts) of an agent that learned its task: below
#: it, every explanation of a run is marked as that of an agent that did not (README), and
#: training does not stop (run/training.py)
LEARNED_AT = 0.95


class Rollouts(Protocol):
    """Episodes of one env side by side, stepped together so that the policy is called once
    per step for all of them. Rows are indices ``0 .. len - 1``; ``rows`` arguments are
    integer arrays. :class:`~xar_pipeline.envs.keydoor_batch.KeyDoorBatch` steps the key/door
    room's rows as arrays; :class:`EnvRollouts` steps any env with ``state`` and
    ``set_state`` one by one."""

    max_steps: int

    def __len__(self) -> int: ...

    def begin(self, rows: np.ndarray, seeds: Sequence[int], layouts: Sequence) -> None:
        """Reset each of ``rows`` with its seed, into its layout."""

    def place(self, rows: np.ndarray, seeds: Sequence[int], state: State, step_count: int
              ) -> None:
        """Reset ``rows`` with their seeds, then put them in ``state`` ``step_count`` steps
        into the episode."""

    def states_of(self, rows: np.ndarray) -> list[State]: ...

    def observe(self, rows: np.ndarray) -> np.ndarray: ...

    def step(self, rows: np.ndarray, actions: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each row's action: ``(reward, terminated, truncated)`` over ``rows``."""

    def wait(self, rows: np.ndarray) -> np.ndarray:
        """Spend a step of each row in place; whether its episode is truncated there."""


class EnvRollouts:
    """:class:`Rollouts` over a list of gymnasium envs that offer ``state``, ``set_state``,
    ``observe`` and ``step_count`` (a MiniGrid task, the key/door env), stepped one by one."""

    def __init__(self, envs: Sequence[gym.Env]):
        self.envs = list(envs)
        self.max_steps = self.envs[0].max_steps
        self._obs: list[np.ndarray | None] = [None] * len(self.envs)

    def __len__(self) -> int:
        return len(self.envs)

    def begin(self, rows, seeds, layouts) -> None:
        for i, seed, layout in zip(rows, seeds, layouts):
            self._obs[i] = self.envs[i].reset(seed=int(seed), options={"layout": layout})[0]

    def place(self, rows, seeds, state, step_count) -> None:
        for i, seed in zip(rows, seeds):
            env = self.envs[i]
            env.reset(seed=int(seed))
            env.set_state(state)
            env.step_count = step_count
            self._obs[i] = env.observe(state)

    def states_of(self, rows) -> list[State]:
        return [self.envs[i].state for i in rows]

    def observe(self, rows) -> np.ndarray:
        return np.stack([self._obs[i] for i in rows])

    def step(self, rows, actions):
        reward, terminated, truncated = (np.zeros(len(rows)), np.zeros(len(rows), dtype=bool),
                                         np.zeros(len(rows), dtype=bool))
        for k, (i, action) in enumerate(zip(rows, actions)):
            self._obs[i], reward[k], terminated[k], truncated[k], _ = self.envs[i].step(
                int(action))
        return reward, terminated, truncated

    def wait(self, rows) -> np.ndarray:
        for i in rows:
            self.envs[i].step_count += 1
        return np.array([self.envs[i].step_count >= self.max_steps for i in rows], dtype=bool)


def choose_action(policy: Policy, observation: np.ndarray, rng: np.random.Generator | None) -> int:
    """The most probable action, or one drawn from the policy when ``rng`` is given."""
    draws = None if rng is None else rng.random(1)
    return int(choose_actions(policy, observation[None], draws)[0])


def choose_actions(policy: Policy, observations: np.ndarray,
                   draws: np.ndarray | None) -> np.ndarray:
    """Actions for a batch, with one policy call: the most probable ones when ``draws`` is
    None, else sampled by inverting each row's distribution at its uniform draw."""
    return pick_actions(policy.action_probs(observations), draws)


class RememberedPolicy:
    """A policy whose action probabilities are computed once per distinct observation.

    Rollouts from one state revisit a few states again and again: Monte Carlo estimates ask
    a fixed policy the same question thousands of times. The answers are the policy's own
    (computed in batches of the observations not seen yet)."""

    def __init__(self, policy: Policy):
        self.policy = policy
        self._row: dict[bytes, int] = {}  # observation -> its row of the table
        self._table = np.zeros((0, 0))

    def action_probs(self, observations: np.ndarray) -> np.ndarray:
        observations = np.asarray(observations)
        keys = [row.tobytes() for row in observations]
        new = {key: i for i, key in enumerate(keys) if key not in self._row}
        if new:
            probs = self.policy.action_probs(observations[list(new.values())])
            self._row.update({key: i for i, key in enumerate(new, start=len(self._row))})
            self._table = probs if not len(self._table) else np.concatenate([self._table, probs])
        return self._table[[self._row[key] for key in keys]]


def pick_actions(probs: np.ndarray, draws: np.ndarray | None) -> np.ndarray:
    """Row-wise argmax of ``probs``, or with uniform ``draws`` a sample from each row."""
    if draws is None:
        return probs.argmax(axis=1)
    cumulative = np.cumsum(probs / probs.sum(axis=1, keepdims=True), axis=1)
    return np.minimum((draws[:, None] > cumulative).sum(axis=1), probs.shape[1] - 1)


def evaluate_policy(
    policy: Policy,
    make_rollouts: Callable[[int], Rollouts],
    layouts: Sequence,
    n_episodes: int,
    seed: int,
    deterministic: bool = True,
    batch: int = 100,
) -> EvaluationResult:
    """Run ``n_episodes`` episodes spread evenly over ``layouts`` (the env draws the start).

    With ``deterministic`` the policy takes its most probable action, as SB3's
    ``evaluate_policy`` does; otherwise it samples, as it did while learning. Up to ``batch``
    episodes run side by side (``make_rollouts(n)``: :class:`Rollouts` of ``n`` rows) so that
    the policy is called once per step for all of them; each episode's layout and seed are
    fixed by its index, so the result does not depend on ``batch``.
    """
    episode_seeds = np.random.default_rng(seed).integers(2**31, size=n_episodes)
    # One generator per episode, so that sampled actions do not depend on the batching.
    action_rngs = [np.random.default_rng(s) for s in episode_seeds]
    rollouts = make_rollouts(min(batch, n_episodes))
    successes, returns = 0, []
    for first in range(0, n_episodes, len(rollouts)):
        episodes = range(first, min(first + len(rollouts), n_episodes))
        rows = np.arange(len(episodes))
        rollouts.begin(rows, [int(episode_seeds[i]) for i in episodes],
                       [layouts[i % len(layouts)] for i in episodes])
        totals = np.zeros(len(episodes))
        running = rows
        while len(running):
            draws = None if deterministic else np.array(
                [action_rngs[first + j].random() for j in running])
            actions = choose_actions(policy, rollouts.observe(running), draws)
            reward, terminated, truncated = rollouts.step(running, actions)
            totals[running] += reward
            # MiniGrid's lava also ends an episode, with no reward
            successes += int((terminated & (reward > 0)).sum())
            running = running[~(terminated | truncated)]
        returns.extend(totals.tolist())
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
