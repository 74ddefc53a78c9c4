"""The scenario pipeline every world runs (:mod:`~xar_pipeline.scenario.pipeline`), its typed
results (:mod:`~xar_pipeline.scenario.results`) and their report sections
(:mod:`~xar_pipeline.scenario.report`)."""

from xar_pipeline.scenario.pipeline import explain_scenarios, not_learned, policy_success
from xar_pipeline.scenario.results import (
    ConditionResult,
    MapEstimate,
    ScenarioResult,
    UserModelResult,
)

__all__ = ["ConditionResult", "MapEstimate", "ScenarioResult", "UserModelResult",
           "explain_scenarios", "not_learned", "policy_success"]
