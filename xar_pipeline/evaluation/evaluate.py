"""The stage's entry, :func:`evaluate_explanations`: simulated observers, one exact and one
bounded per attention ``k``, answer the paper's question 1 for every condition of every
scenario (:class:`Evaluation`, what ``results.json`` keeps of them)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from xar_pipeline.evaluation.config import EvaluationConfig
from xar_pipeline.evaluation.observers import SimulatedStudy, StudyScenario, simulate_study
from xar_pipeline.evaluation.paper_figures import paper_figures


@dataclass(frozen=True)
class Evaluation:
    """The simulated studies of one run: the exact observer's first, then one per ``k``."""

    studies: tuple[SimulatedStudy, ...]
    compare_with_paper: bool

    @property
    def exact(self) -> SimulatedStudy:
        return self.studies[0]

    @property
    def bounded(self) -> tuple[SimulatedStudy, ...]:
        return self.studies[1:]

    def to_dict(self) -> dict[str, Any]:
        """``results.json["evaluation"]``: every study by observer name, and the paper's
        figures where compared."""
        return {"observers": {study_name(s): s.to_dict() for s in self.studies},
                "paper": paper_figures() if self.compare_with_paper else None}


def study_name(study: SimulatedStudy) -> str:
    """``exact``, or ``bounded_k3`` for a bounded observer with k = 3."""
    return study.observer if study.k is None else f"{study.observer}_k{study.k}"


def evaluate_explanations(scenarios: Sequence[StudyScenario], config: EvaluationConfig,
                          seed: int) -> Evaluation:
    """Simulate the paper's question 1 with an exact observer and one bounded observer per
    ``config.attention``, each group of ``config.n_observers`` seeded from ``seed``."""
    seeds = np.random.SeedSequence(seed).spawn(1 + len(config.attention))
    kinds = (None, *config.attention)
    studies = tuple(simulate_study(scenarios, n_observers=config.n_observers,
                                   seed=int(s.generate_state(1)[0]), k=k)
                    for s, k in zip(seeds, kinds))
    return Evaluation(studies, config.compare_with_paper)
