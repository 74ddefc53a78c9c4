"""The key/door room as the stages see it: its reward model for the importance stage, and a
world model with its states in the agent's subjective view for the present stage."""

from __future__ import annotations

from xar_pipeline.envs.keydoor import (
    KeyDoorEnv,
    KeyDoorLayout,
    KeyDoorView,
    goal_reward,
)
from xar_pipeline.importance import RewardModel
from xar_pipeline.present import ModelView


def model_view(graph, room: KeyDoorLayout) -> ModelView:
    """A world model of ``room`` with its states seen as the agent sees them in that room."""
    view = KeyDoorView(room)
    return ModelView(graph, view.features, view.feature_names)


def scenario_rewards(env: KeyDoorEnv) -> RewardModel:
    """The key/door reward on world-model edges: 1 - 0.9 t / max_steps on reaching the goal."""
    return RewardModel(edge_reward=lambda data: float(data["terminated"]),
                       time_weight=lambda t: goal_reward(t, env.max_steps),
                       horizon=env.max_steps)
