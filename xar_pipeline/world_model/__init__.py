"""Stage 1: world models, the agent's interpretable decision space.

- :func:`build_world_model` — the *learned* model, from the transitions the agent experienced.
- :func:`enumerate_world_model` — the *ideal* model, by breadth-first search of the dynamics.
- :func:`compare_world_models` — the transitions where two models differ.
- :func:`save_world_model` / :func:`load_world_model` — GraphML that round-trips;
  :func:`save_world_models` saves a learned and an ideal one and summarizes them.
- :func:`save_experience` / :func:`load_experience` — the experience the learned model is
  built from (counted by :class:`~xar_pipeline.envs.experience.ExperienceRecorder`, handed on
  here).
"""

from xar_pipeline.envs.experience import Experience, ExperienceRecorder, merge_experience
from xar_pipeline.world_model.build import build_world_model, n_transitions
from xar_pipeline.world_model.compare import WorldModelDifference, compare_world_models
from xar_pipeline.world_model.enumerate import Dynamics, enumerate_world_model, steps_to_end
from xar_pipeline.world_model.io import load_world_model, save_world_model, save_world_models
from xar_pipeline.world_model.record import load_experience, save_experience

__all__ = [
    "Dynamics", "Experience", "ExperienceRecorder", "WorldModelDifference",
    "build_world_model", "compare_world_models", "enumerate_world_model",
    "load_experience", "load_world_model", "merge_experience", "n_transitions",
    "save_experience", "save_world_model", "save_world_models", "steps_to_end",
]
