"""What the importance stage is told and what it is given: the manifest's ``importance``
section (:class:`ImportanceConfig`), how a world's states look to the agent
(:class:`SubjectiveView`) and how its world model's edges pay (:class:`RewardModel`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Protocol, Sequence

import numpy as np

from xar_pipeline.types import ConceptObject, State


@dataclass(frozen=True)
class ImportanceConfig:
    alpha: float = field(default=0.8, metadata={"min": 0.0, "max": 1.0})
    # What marks a scene important (both are computed and written; see README):
    # "policy" is Eq. C.3 under the agent's own policy, and so also measures how brittle the
    # policy is (blocked on a plain move, it rarely finds a way around); "replan" is what the
    # task loses when the agent re-plans optimally without the concept (importance/replan.py):
    # the steps that must be passed through.
    measure: str = field(default="replan", metadata={"choices": ("policy", "replan")})
    # Important: blocking the concept costs more than this share of V*(start), the best
    # reward the task can still give from the query state. A share, not an amount, so that it
    # is derived rather than tuned to one room's reward scale: 0.5 = blocking the concept
    # costs more than half of what the task can still give.
    threshold: float = field(default=0.5, metadata={"min": 0.0, "max": 1.0})
    background: int = field(default=32, metadata={"min": 1})
    baseline_depth: int = field(default=3, metadata={"min": 1})
    monte_carlo_rollouts: int = field(default=100, metadata={
        "min": 0, "max": 1000, "why": "each rollout is a copy of the env, for every step of "
        "the plan checked"})


class SubjectiveView(Protocol):
    """How an environment's states look to the agent, and how to query the policy on them."""

    feature_names: Sequence[str]
    feature_groups: Sequence[Sequence[str]]
    #: features that mark the phase of the task; SHAP's background of a step is drawn from
    #: states in the phase of its start or end (empty: the whole world model)
    context_features: Sequence[str]
    #: features that are the frame of the view rather than something in it (the agent's
    #: heading): SHAP holds them at the explained state's value, so no concept is about them
    frame_features: Sequence[str]
    #: kernel SHAP's coalitions per explained state; None enumerates all 2**n_features
    #: (exact; a few features), a number samples that many (a 7x7 view's 49 cells)
    shap_samples: int | None

    def features(self, states: Sequence[State]) -> np.ndarray: ...

    def observations(self, features: np.ndarray) -> np.ndarray: ...

    def name(self, changes: Sequence[tuple[str, float, float]], before: dict, after: dict
             ) -> str: ...

    def objects(self, changes: Sequence[tuple[str, float, float]], before: dict, after: dict
                ) -> tuple[ConceptObject, ...]:
        """What the concept is about: each object and where it lay relative to the agent."""
        ...


@dataclass(frozen=True)
class RewardModel:
    """How a world model's edges pay: ``edge_reward(edge_data) * time_weight(step)``."""

    edge_reward: Callable[[dict], float]
    time_weight: Callable[[int], float]
    horizon: int
