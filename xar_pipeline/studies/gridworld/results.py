"""The grid-world study's results, typed: what its stages hand each other (:class:`Trained`,
:class:`Success`, :class:`Evaluation`), one task's results as ``results.json`` and the report
show them (:class:`TaskResult`), and the rows of the ``success`` tables (:func:`acting_rows`).
The runner (run.py) makes them and the report (report.py) reads them; neither is imported
here."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from xar_pipeline.agents.tabular import TabularAgent
from xar_pipeline.envs.gridworld import ACTION_NAMES, GridWorld, state_label
from xar_pipeline.importance.success import LearningBased, MemoryBased
from xar_pipeline.present import tabular

#: the talk's three estimates of the probability of success
METHODS = ("memory", "learning", "introspection")

Cell = tuple[int, int]


@dataclass(frozen=True)
class Trained:
    """What one task's training left: the agent, both estimators and the experience."""

    task: str
    world: GridWorld
    agent: TabularAgent
    memory: MemoryBased
    learning: LearningBased
    experience: Counter

    @property
    def tried(self) -> np.ndarray:
        """``(n_states, n_actions)``: the pairs taken at least once while learning."""
        return self.memory.taken > 0


@dataclass(frozen=True)
class Success:
    """Every ``(n_states, n_actions)`` table the results and figures show, by name (``METHODS``,
    ``exact``, ``q_values``, ``softmax``, ``n_transitions``), and how the methods agree over the
    pairs tried: learning- and introspection-based against memory-based (``comparison``),
    each against the exact values (``against_exact``)."""

    tables: Mapping[str, np.ndarray]
    tried: np.ndarray
    comparison: Mapping[str, dict]
    against_exact: Mapping[str, dict]

    def to_dict(self, world: GridWorld) -> dict:
        def table(name: str, mask: np.ndarray | None = self.tried) -> dict:
            return tabular.labelled_table(self.tables[name], acting_rows(world), ACTION_NAMES,
                                          mask)

        return {**{name: table(name) for name in (*METHODS, "exact", "q_values")},
                "softmax": table("softmax", None), "n_transitions": table("n_transitions"),
                "introspection_sigma": world.slip,
                "comparison": dict(self.comparison), "against_exact": dict(self.against_exact)}


@dataclass(frozen=True)
class Evaluation:
    """The final softmax policy on fresh episodes, without learning."""

    success_rate: float
    mean_return: float
    n_episodes: int


@dataclass(frozen=True)
class TaskResult:
    """One task's results, as ``results.json`` and the report show them."""

    task: str
    world: GridWorld
    training_episodes: int
    evaluation: Evaluation
    greedy_actions: Mapping[str, str]
    success: Success
    world_models: Mapping
    explanations: tuple[tuple[Cell, tabular.WhyWhyNot], ...]
    panels: Mapping[str, Path]


def acting_rows(world: GridWorld) -> dict[str, int]:
    """Cell name -> state index, over the cells the agent acts in (not terminal), in the
    world's order: the rows of the ``success`` tables."""
    return {state_label(c): world.index_of(c) for c in world.cells() if not world.is_terminal(c)}
