"""Agents that learn a policy; each satisfies :class:`~xar_pipeline.types.Policy`.

The PPO agent loads torch and stable-baselines3, so it is imported on first use: a tabular
experiment, or reading a manifest, does not pay for them. :mod:`xar_pipeline.agents.sb3`
reads a model saved by SB3 elsewhere (PPO, A2C, DQN) as data; it imports torch only when
it loads one.
"""

from xar_pipeline.agents.evaluate import EnvRollouts, choose_action, evaluate_policy
from xar_pipeline.agents.ppo_config import PPOConfig
from xar_pipeline.agents.tabular import TabularAgent, TabularConfig, run_episode

_PPO_NAMES = ("PPOAgent", "RecordedVecEnv")
_SB3_NAMES = ("PolicyZip", "load_sb3")


def __getattr__(name: str):
    if name in _PPO_NAMES:
        from xar_pipeline.agents import ppo

        return getattr(ppo, name)
    if name in _SB3_NAMES:
        from xar_pipeline.agents import sb3

        return getattr(sb3, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["EnvRollouts", "PPOAgent", "PPOConfig", "PolicyZip", "RecordedVecEnv",
           "TabularAgent", "TabularConfig", "choose_action", "evaluate_policy", "load_sb3",
           "run_episode"]
