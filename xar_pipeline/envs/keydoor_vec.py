"""The key/door room's batch (:class:`~xar_pipeline.envs.keydoor_batch.KeyDoorBatch`) as a
stable-baselines3 ``VecEnv`` for PPO's training, drawing each episode's room and start as
:class:`~xar_pipeline.envs.keydoor.KeyDoorEnv` does and recording the experience the learned
world models are built from.
"""

from __future__ import annotations

from collections import Counter
from typing import Any, Sequence

import numpy as np
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from xar_pipeline.envs.grid import goal_reward
from xar_pipeline.envs.keydoor import ACTION_NAMES, KeyDoorLayout, keydoor_spaces
from xar_pipeline.envs.keydoor_batch import KeyDoorBatch
from xar_pipeline.types import Transition


class KeyDoorVecEnv(VecEnv):
    """``n_envs`` key/door envs drawing from ``layouts``, as one SB3 ``VecEnv`` over a
    :class:`KeyDoorBatch`.

    What a ``DummyVecEnv`` of :class:`KeyDoorEnv` copies gives, observation for observation:
    copy ``i`` has its own generator (seeded by :meth:`seed`, as gymnasium seeds an env) and
    draws each episode's room and start from it as ``KeyDoorEnv.reset`` does; an episode that
    ends is reset at once, its last observation in ``infos[i]["terminal_observation"]``.
    Every transition is counted per room (:attr:`experience`), as
    :class:`~xar_pipeline.world_model.ExperienceRecorder` counts them.
    """

    action_names = ACTION_NAMES

    def __init__(self, layouts: Sequence[KeyDoorLayout], n_envs: int,
                 observation: str = "symbolic", max_steps: int | None = None):
        self.batch = KeyDoorBatch(layouts, n_envs, observation, max_steps)
        self.render_mode = None
        super().__init__(n_envs, *keydoor_spaces(self.batch.size, observation))
        self._rngs: list[np.random.Generator | None] = [None] * n_envs
        self._rows = np.arange(n_envs)
        self._actions = np.zeros(n_envs, dtype=np.int64)
        # one array per step: (room, state, action, next state, step if the goal was reached)
        self._steps: list[np.ndarray] = []
        self._counted: Counter = Counter()

    # -- SB3's VecEnv ------------------------------------------------------------------------

    def reset(self) -> np.ndarray:
        for i in range(self.num_envs):
            if self._seeds[i] is not None or self._rngs[i] is None:
                self._rngs[i] = seeding.np_random(self._seeds[i])[0]
            self.batch.new_episode(i, self._rngs[i], self._options[i].get("layout"))
        self._reset_seeds()
        self._reset_options()
        return self.batch.observe(self._rows)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)

    def step_wait(self):
        before = self.batch.states.copy()
        reward, terminated, truncated = self.batch.step(self._rows, self._actions)
        self._record(before, terminated)
        obs = self.batch.observe(self._rows)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{"TimeLimit.truncated": bool(t and not e)}
                                       for t, e in zip(truncated, terminated)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = obs[i].copy()
            self.batch.new_episode(int(i), self._rngs[i])
            obs[i] = self.batch.observe(np.array([i]))[0]
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError(f"KeyDoorVecEnv's copies share their settings; cannot set "
                             f"{attr_name!r} for some of them")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        raise AttributeError(f"KeyDoorVecEnv has no per-copy env to call {method_name!r} on")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)

    # -- experience -------------------------------------------------------------

    def _record(self, before: np.ndarray, reached: np.ndarray) -> None:
        goal_step = np.where(reached, self.batch.step_count, 0)
        self._steps.append(np.concatenate([self.batch.room[:, None], before, self._actions[:, None],
                                           self.batch.states, goal_step[:, None]], axis=1))
        if len(self._steps) * self.num_envs >= 200_000:  # bounded memory: count as we go
            self._count()

    def _count(self) -> None:
        if self._steps:
            rows, counts = np.unique(np.concatenate(self._steps), axis=0, return_counts=True)
            self._counted.update(dict(zip(map(tuple, rows.tolist()), counts.tolist())))
            self._steps = []

    @property
    def experience(self) -> dict[str, Counter]:
        """Every transition made so far, counted per room id (the recorder's format)."""
        self._count()
        experience: dict[str, Counter] = {}
        for row, count in self._counted.items():
            room, state, action, next_state, goal_step = (
                row[0], row[1:6], row[6], row[7:12], row[12])
            reward = goal_reward(goal_step, self.batch.max_steps) if goal_step else 0.0
            transition = Transition(state, ACTION_NAMES[action], next_state, reward,
                                    bool(goal_step))
            room_id = self.batch.layouts[room].layout_id
            experience.setdefault(room_id, Counter())[transition] += count
        return experience
