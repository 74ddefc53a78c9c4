"""Simulated observers of a run's scenarios, for any world: question 1 (which of the maps is
the robot's?) after each condition's explanation, the world giving the maps and facts."""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

from xar_pipeline.evaluation import Evaluation, EvaluationConfig, evaluate_explanations
from xar_pipeline.run.seeds import Seeds
from xar_pipeline.run.timer import Timings
from xar_pipeline.scenario.pipeline import RoomWorldModels
from xar_pipeline.scenario.results import ScenarioResult

if TYPE_CHECKING:
    from xar_pipeline.world import World


def observe(world: World, config: EvaluationConfig | None, scenarios: Sequence[ScenarioResult],
            models: RoomWorldModels, seeds: Seeds, timings: Timings) -> Evaluation | None:
    """The manifest's ``evaluation``: every scenario with a user model and conditions, as
    the world asks its question 1, answered by simulated observers (None without one)."""
    if config is None:
        return None
    with timings.stage("evaluation"):
        studies = [world.observer_scenario(s, models.learned[s.room_id]) for s in scenarios]
        return evaluate_explanations([s for s in studies if s is not None], config,
                                     seeds["observers"])
