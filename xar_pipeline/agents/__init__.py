"""Agents that learn a policy; each satisfies :class:`~xar_pipeline.types.Policy`."""

from xar_pipeline.agents.evaluate import choose_action, evaluate_policy
from xar_pipeline.agents.ppo import PPOAgent, PPOConfig, make_vec_env

__all__ = ["PPOAgent", "PPOConfig", "choose_action", "evaluate_policy", "make_vec_env"]
