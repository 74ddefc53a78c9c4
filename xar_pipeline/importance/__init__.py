"""Stage 3: which scenes of the agent's plan matter, and why.

:func:`explain_plan` is the entry: for each step of a plan it finds the action concept (SHAP on
the policy, in the agent's subjective view), its importance as an average treatment effect
under do-interventions (exact on a world model; optionally Monte Carlo in the real env), the
same block's cost when the agent re-plans optimally around it
(:mod:`~xar_pipeline.importance.replan`), and the 2021 random-search baseline beside them.

:mod:`~xar_pipeline.importance.success` is the other information an explanation can rest on:
the probability of success of each state–action pair, memory-, learning- and
introspection-based (Cruz et al.; seed 000's grid world), and
:mod:`~xar_pipeline.importance.removal` the importance of one action in one state of a small
indexed MDP, the return lost when it is removed there (the pet robot's, seed 002).
"""

from xar_pipeline.importance.ate import concept_importance
from xar_pipeline.importance.concepts import ActionConcept, action_concept, shap_importance
from xar_pipeline.importance.config import ImportanceConfig, RewardModel, SubjectiveView
from xar_pipeline.importance.explain import (
    concept_realizer,
    explain_plan,
    step_feature_importance,
)
from xar_pipeline.importance.replan import optimal_expected_reward, replan_importance

__all__ = ["ActionConcept", "ImportanceConfig", "RewardModel", "SubjectiveView",
           "explain_plan", "action_concept", "concept_realizer", "concept_importance",
           "optimal_expected_reward", "replan_importance", "shap_importance",
           "step_feature_importance"]
