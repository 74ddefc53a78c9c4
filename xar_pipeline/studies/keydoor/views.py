"""The key/door room as the stages see it: its reward model for the importance stage, the
agent's subjective view of it (the one its policy was trained on), and a world model with its
states in that view for the present stage."""

from __future__ import annotations

from xar_pipeline.envs.egocentric import EgocentricView
from xar_pipeline.envs.keydoor import (
    KeyDoorEnv,
    KeyDoorLayout,
    KeyDoorView,
    egocentric_images,
    goal_reward,
)
from xar_pipeline.importance import RewardModel, SubjectiveView
from xar_pipeline.present import ModelView


def subjective_view(room: KeyDoorLayout, observation: str = "symbolic") -> SubjectiveView:
    """How ``room``'s states look to an agent trained on ``observation``: MiniGrid's
    egocentric 7 x 7 image, one SHAP feature a cell (the paper's), or, for the 9 symbolic
    numbers, where each object lies relative to the agent."""
    if observation == "egocentric":
        return EgocentricView(egocentric_images(room))
    return KeyDoorView(room)


def model_view(graph, room: KeyDoorLayout, observation: str = "symbolic") -> ModelView:
    """A world model of ``room`` with its states seen as the agent sees them in that room."""
    view = subjective_view(room, observation)
    return ModelView(graph, view.features, view.feature_names)


def scenario_rewards(env: KeyDoorEnv) -> RewardModel:
    """The key/door reward on world-model edges: 1 - 0.9 t / max_steps on reaching the goal."""
    return RewardModel(edge_reward=lambda data: float(data["terminated"]),
                       time_weight=lambda t: goal_reward(t, env.max_steps),
                       horizon=env.max_steps)
