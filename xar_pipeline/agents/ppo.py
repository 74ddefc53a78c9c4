"""PPO from stable-baselines3, wrapped so that it satisfies the :class:`~xar_pipeline.types.Policy`
protocol, trains in chunks with early stopping, and saves atomically."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import gymnasium as gym
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from xar_pipeline._files import write_atomic
from xar_pipeline.agents.ppo_config import PPOConfig
from xar_pipeline.agents.sb3 import ActorCriticAgent, PolicyZip, load_model
from xar_pipeline.envs.experience import Experience, ExperienceRecorder, merge_experience
from xar_pipeline.errors import RunFolderError


class PPOAgent(ActorCriticAgent):
    """A trained (or training) SB3 PPO model seen through the ``Policy`` protocol."""

    @classmethod
    def create(cls, env: VecEnv, config: PPOConfig, seed: int) -> "PPOAgent":
        model = PPO(
            "MlpPolicy", env, n_steps=config.n_steps, batch_size=config.batch_size,
            n_epochs=config.n_epochs, learning_rate=_schedule(config), gamma=config.gamma,
            gae_lambda=config.gae_lambda, clip_range=config.clip_range,
            ent_coef=config.ent_coef,
            # An image observation here is MiniGrid's encoding (object, colour and state
            # codes of 0..10), not pixels: SB3's division by 255 would squash it to 0..0.04,
            # and PPO on MiniGrid's DoorKey-5x5 then learns a fraction as fast.
            policy_kwargs={"net_arch": list(config.net_arch), "normalize_images": False},
            seed=seed, device="cpu", verbose=0)
        return cls(model)

    def learn(self, timesteps: int, on_step: Callable[[int], bool] | None = None) -> None:
        """Train until ``timesteps`` steps in all (those trained before included, so that a
        schedule spans the whole budget, whatever env each part was in).
        ``on_step(total_steps_so_far)`` is called after every vector step; it returns False
        to stop training early."""
        callback = _StepCallback(on_step) if on_step else None
        if self.timesteps < timesteps:
            self.model.learn(timesteps - self.timesteps, callback=callback,
                             reset_num_timesteps=False)

    def use_env(self, env: VecEnv) -> None:
        """Go on training in ``env`` (a curriculum's next stage: the same spaces and copies)."""
        self.model.set_env(env)

    @property
    def timesteps(self) -> int:
        return int(self.model.num_timesteps)

    def save(self, path: str | Path) -> Path:
        """Save the model as SB3's ``.zip``, atomically."""
        return write_atomic(path, lambda tmp: self.model.save(tmp))

    @classmethod
    def load(cls, path: str | Path, observation_space: gym.Space,
             action_space: gym.Space) -> "PPOAgent":
        """A saved model, for acting: read once and loaded as data from its counted members
        (:func:`~xar_pipeline.agents.sb3.load_model`): its network weights and settings,
        never its pickled entries (SB3 pickles schedules, spaces and classes with
        cloudpickle, and unpickling runs whatever code a file names). A
        :class:`RunFolderError` naming the file if it cannot be loaded."""
        try:
            return cls(load_model(PolicyZip.read(path), "ppo", observation_space,
                                  action_space))
        except ValueError as exc:
            raise RunFolderError(f"{path}: cannot load the saved policy ({exc}); delete it and "
                                 "the training marker beside it to train again") from None


class RecordedVecEnv(DummyVecEnv):
    """``n_envs`` copies of an env in one process (a MiniGrid step is far cheaper than a
    process hop), each counting its transitions; :attr:`experience` merges them."""

    def __init__(self, make_env: Callable[[], gym.Env], n_envs: int):
        super().__init__([lambda: ExperienceRecorder(make_env()) for _ in range(n_envs)])

    @property
    def experience(self) -> Experience:
        return merge_experience(env.experience for env in self.envs)


def _schedule(config: PPOConfig) -> float | Callable[[float], float]:
    if config.learning_rate_schedule == "constant":
        return config.learning_rate
    return lambda progress_remaining: config.learning_rate * progress_remaining


class _StepCallback(BaseCallback):
    def __init__(self, on_step: Callable[[int], bool]):
        super().__init__()
        self._report = on_step

    def _on_step(self) -> bool:
        return self._report(self.num_timesteps)
