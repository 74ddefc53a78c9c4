"""Evaluating explanations without a crowd, and analysing the answers of a real one.

- :func:`evaluate_explanations` — the stage's entry: simulated observers (one exact, one
  bounded per attention ``k``) answer the paper's question 1 for every condition of every
  scenario; tables like the paper's Table 1 (per condition) and Table 4 (per scenario).
- :mod:`~xar_pipeline.evaluation.observers` — :class:`Fact`, :class:`ExactObserver`,
  :class:`BoundedObserver`, :func:`simulate_study`.
- :mod:`~xar_pipeline.evaluation.keydoor` — the key/door study's question: the candidate
  maps of a scenario and the facts each explanation panel shows.
- :mod:`~xar_pipeline.evaluation.tables` — those tables for ``report.html``, beside the
  paper's human figures (:mod:`~xar_pipeline.evaluation.paper_figures`).
- :mod:`~xar_pipeline.evaluation.statistics` — means with t intervals, Steel's many-to-one
  test against the best condition, Cronbach's alpha.
- :mod:`~xar_pipeline.evaluation.analyze` — ``xar analyze ANSWERS.csv``: the CSV format and
  the paper's analysis of real answers.
"""

from xar_pipeline.evaluation.config import EvaluationConfig
from xar_pipeline.evaluation.evaluate import Evaluation, evaluate_explanations, study_name
from xar_pipeline.evaluation.observers import (
    BoundedObserver,
    ExactObserver,
    Fact,
    SimulatedStudy,
    StudyScenario,
    simulate_study,
)
from xar_pipeline.evaluation.paper_figures import paper_figures
from xar_pipeline.evaluation.statistics import (
    compare_with_best,
    cronbach_alpha,
    mean_interval,
    steel_test,
)

__all__ = [
    "BoundedObserver", "Evaluation", "EvaluationConfig", "ExactObserver", "Fact",
    "SimulatedStudy", "StudyScenario", "compare_with_best", "cronbach_alpha",
    "evaluate_explanations", "mean_interval", "paper_figures", "simulate_study",
    "steel_test", "study_name",
]
