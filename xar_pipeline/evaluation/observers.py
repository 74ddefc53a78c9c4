"""Simulated observers: a measurable stand-in for the paper's question 1 (§IV-B, Tables 1, 4).

The paper showed each person one condition's explanation and asked which of four maps the
robot was in. A simulated observer does the same by elimination:

- it knows the candidate maps of a scenario (world models, as
  :func:`~xar_pipeline.world_model.enumerate_world_model` makes them: ``networkx.MultiDiGraph``
  with edges keyed by action name);
- an explanation is a sequence of scenes, and a scene, as an observer sees it, is a list of
  :class:`Fact`: "in ``state``, ``action`` leads to ``next_state``" is possible, or is not;
- it keeps the maps consistent with every fact it attends to and answers one of them at
  random, or "I don't know" (``None``) when none is left.

:class:`ExactObserver` attends to every scene; :class:`BoundedObserver` only to the first
``k``, which shows what a long explanation costs a reader who stops paying attention.
:func:`simulate_study` runs many observers (each with its own seed) on every condition of
every scenario and gives accuracy (the share of answers naming the true map) beside its
closed form, and conciseness (the number of scenes shown).

A map is consistent with a fact when ``graph.has_edge(state, next_state, key=action)`` equals
``fact.possible`` (and, for a fact about a concept, the edge also lists it). A state the map
does not contain has no edges, so such a map fails every possible-fact about that state and
passes every impossible one: a picture of the agent where the map has a key (a state that map
never reaches) rules that map out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Hashable, Mapping, Sequence

import numpy as np

from xar_pipeline.types import State, WorldModel


@dataclass(frozen=True)
class Fact:
    """What one scene shows: in ``state``, ``action`` does (or does not) lead to ``next_state``.

    With a ``concept`` (any hashable label, e.g. an action concept), the fact is about what
    the move *means*: "here, this move takes the key" holds in a map whose edge lists the
    concept in its ``concepts`` attribute, and its negation where the edge is missing or does
    not list it.
    """

    state: State
    action: str
    next_state: State
    possible: bool = True
    concept: Hashable | None = None

    def holds_in(self, graph: WorldModel) -> bool:
        """Whether the map ``graph`` agrees with this fact (see the module docstring)."""
        edge = graph.get_edge_data(self.state, self.next_state, key=self.action)
        happens = edge is not None and (self.concept is None
                                        or self.concept in edge.get("concepts", ()))
        return happens == self.possible


Seed = int | np.random.SeedSequence | np.random.Generator

#: An explanation as an observer sees it: its scenes in the order shown, each a list of facts.
SceneFacts = Sequence[Fact]


class ExactObserver:
    """Keeps the maps consistent with every fact of every scene; answers one at random.

    Parameters
    ----------
    maps
        The candidate maps, by name (the names are the possible answers).
    seed
        Seed of this observer's random choices; a ``numpy.random.Generator`` is used as is
        (observers given one generator share its stream, as one person answering in turn).
    """

    def __init__(self, maps: Mapping[str, WorldModel], seed: Seed):
        if not maps:
            raise ValueError("maps: got none; an observer needs at least one candidate map")
        self.maps = dict(maps)
        self.rng = np.random.default_rng(seed)

    def attended(self, scenes: Sequence[SceneFacts]) -> Sequence[SceneFacts]:
        """The scenes this observer takes in: all of them."""
        return scenes

    def consistent(self, scenes: Sequence[SceneFacts]) -> tuple[str, ...]:
        """The names of the maps consistent with every attended fact, in the maps' order."""
        facts = [fact for scene in self.attended(scenes) for fact in scene]
        return tuple(name for name, graph in self.maps.items()
                     if all(fact.holds_in(graph) for fact in facts))

    def answer(self, scenes: Sequence[SceneFacts]) -> str | None:
        """One consistent map at random, or None ("I don't know") when none is consistent."""
        return self.choose(self.consistent(scenes))

    def choose(self, left: Sequence[str]) -> str | None:
        """One of the maps ``left`` at random, or None when there is none: the answer, once
        :meth:`consistent` has said which maps are left."""
        return left[self.rng.integers(len(left))] if left else None

    def expected_accuracy(self, scenes: Sequence[SceneFacts], true_map: str) -> float:
        """The closed form of the share of answers naming ``true_map``:
        ``1 / len(consistent)`` if the true map is consistent, else 0."""
        left = self.consistent(scenes)
        return 1.0 / len(left) if true_map in left else 0.0


class BoundedObserver(ExactObserver):
    """An :class:`ExactObserver` that attends only to the first ``k`` scenes.

    Parameters
    ----------
    maps, seed
        As for :class:`ExactObserver`.
    k
        How many scenes, from the first, the observer takes in (at least 1).
    """

    def __init__(self, maps: Mapping[str, WorldModel], seed: Seed, k: int):
        if k < 1:
            raise ValueError(f"k: got {k}; a bounded observer attends to at least 1 scene")
        super().__init__(maps, seed)
        self.k = k

    def attended(self, scenes: Sequence[SceneFacts]) -> Sequence[SceneFacts]:
        """The first ``k`` scenes."""
        return scenes[:self.k]


@dataclass(frozen=True)
class StudyScenario:
    """One scenario of a (simulated) study: its candidate maps, the true one, and the scenes
    each condition's explanation shows.

    ``explanations`` maps a condition name to its scenes, in the order shown; conditions are
    reported in that order.
    """

    id: str
    maps: Mapping[str, WorldModel]
    true_map: str
    explanations: Mapping[str, Sequence[SceneFacts]]

    def __post_init__(self) -> None:
        if self.true_map not in self.maps:
            raise ValueError(f"scenario {self.id!r}: true_map {self.true_map!r} is not one of "
                             f"its maps: {', '.join(self.maps)}")


@dataclass(frozen=True)
class CellResult:
    """How one kind of observer did on one condition of one scenario."""

    condition: str
    scenario: str
    accuracy: float            # share of sampled answers naming the true map
    expected_accuracy: float   # its closed form
    dont_know: float           # share of "I don't know" answers
    consistent: tuple[str, ...]  # the maps left after the attended scenes
    scenes_shown: int
    scenes_attended: int

    def to_dict(self) -> dict[str, Any]:
        return {"condition": self.condition, "scenario": self.scenario,
                "accuracy": self.accuracy, "expected_accuracy": self.expected_accuracy,
                "dont_know": self.dont_know, "consistent": list(self.consistent),
                "scenes_shown": self.scenes_shown, "scenes_attended": self.scenes_attended}


@dataclass(frozen=True)
class ConditionSummary:
    """One row of the simulated Table 1: a condition averaged over the scenarios."""

    condition: str
    accuracy: float
    expected_accuracy: float
    dont_know: float
    scenes_shown: float  # conciseness: the mean number of scenes shown

    def to_dict(self) -> dict[str, Any]:
        return {"accuracy": self.accuracy, "expected_accuracy": self.expected_accuracy,
                "dont_know": self.dont_know, "scenes_shown": self.scenes_shown}


@dataclass(frozen=True)
class SimulatedStudy:
    """Every answer of one kind of observer, as tables like the paper's Tables 1 and 4."""

    observer: str               # "exact", or "bounded" with k
    k: int | None
    n_observers: int
    conditions: tuple[str, ...]
    scenarios: tuple[str, ...]
    cells: tuple[CellResult, ...]

    def cell(self, condition: str, scenario: str) -> CellResult:
        """The result of ``condition`` in ``scenario`` (Table 4's cell)."""
        for cell in self.cells:
            if cell.condition == condition and cell.scenario == scenario:
                return cell
        raise KeyError(f"no result for condition {condition!r} in scenario {scenario!r}")

    def by_condition(self) -> dict[str, ConditionSummary]:
        """Table 1: each condition's means over the scenarios that have it."""
        summaries = {}
        for condition in self.conditions:
            cells = [c for c in self.cells if c.condition == condition]
            summaries[condition] = ConditionSummary(
                condition,
                accuracy=float(np.mean([c.accuracy for c in cells])),
                expected_accuracy=float(np.mean([c.expected_accuracy for c in cells])),
                dont_know=float(np.mean([c.dont_know for c in cells])),
                scenes_shown=float(np.mean([c.scenes_shown for c in cells])))
        return summaries

    def to_dict(self) -> dict[str, Any]:
        return {"observer": self.observer, "k": self.k, "n_observers": self.n_observers,
                "by_condition": {c: s.to_dict() for c, s in self.by_condition().items()},
                "by_scenario": [cell.to_dict() for cell in self.cells]}


def simulate_study(
    scenarios: Sequence[StudyScenario],
    *,
    n_observers: int,
    seed: int,
    k: int | None = None,
) -> SimulatedStudy:
    """Show every condition's explanation of every scenario to ``n_observers`` observers.

    Observer ``i`` has its own seed, the i-th child of ``SeedSequence(seed)``, and, like a
    participant, answers every cell in turn (scenarios in order, then conditions in order).

    Parameters
    ----------
    scenarios
        The scenarios, each with its maps, true map and explanations per condition.
    n_observers
        How many observers answer each cell.
    seed
        Root seed of the observers.
    k
        None for :class:`ExactObserver`; else the attention of a :class:`BoundedObserver`.

    Returns
    -------
    SimulatedStudy
        Per cell: sampled accuracy, its closed form, the "I don't know" share, the maps left,
        and the number of scenes shown and attended.
    """
    if n_observers < 1:
        raise ValueError(f"n_observers: got {n_observers}; allowed: at least 1")
    # What is left after a cell's explanation does not depend on the observer's seed: found
    # once per cell, each observer only draws its answer among it.
    probes = {scenario.id: _observer(scenario.maps, 0, k) for scenario in scenarios}
    left = {(scenario.id, condition): probes[scenario.id].consistent(scenes)
            for scenario in scenarios for condition, scenes in scenario.explanations.items()}
    answers = _answers(scenarios, left, n_observers, seed, k)
    cells = _cells(scenarios, probes, left, answers)
    conditions = tuple(dict.fromkeys(c for s in scenarios for c in s.explanations))
    return SimulatedStudy("exact" if k is None else "bounded", k, n_observers, conditions,
                          tuple(s.id for s in scenarios), tuple(cells))


#: (scenario id, condition): a cell of Table 4
CellId = tuple[str, str]


def _answers(scenarios: Sequence[StudyScenario], left: Mapping[CellId, tuple[str, ...]],
             n_observers: int, seed: int, k: int | None) -> dict[CellId, list[str | None]]:
    """Every observer's answer in every cell, observer by observer, each answering the cells
    in turn (scenarios in order, then conditions in order); ``left``: the maps each cell's
    explanation leaves."""
    answers: dict[CellId, list[str | None]] = {}
    for observer_seed in np.random.SeedSequence(seed).spawn(n_observers):
        # One generator per observer, which its observers of every scenario share.
        rng = np.random.default_rng(observer_seed)
        for scenario in scenarios:
            observer = _observer(scenario.maps, rng, k)
            for condition in scenario.explanations:
                cell = (scenario.id, condition)
                answers.setdefault(cell, []).append(observer.choose(left[cell]))
    return answers


def _cells(scenarios: Sequence[StudyScenario], probes: Mapping[str, ExactObserver],
           left: Mapping[CellId, tuple[str, ...]], answers: Mapping[CellId, list[str | None]]
           ) -> list[CellResult]:
    """Each cell's result from its answers, scenarios in order, then conditions in order."""
    cells = []
    for scenario in scenarios:
        probe = probes[scenario.id]
        for condition, scenes in scenario.explanations.items():
            given = answers[(scenario.id, condition)]
            cells.append(CellResult(
                condition, scenario.id,
                accuracy=sum(a == scenario.true_map for a in given) / len(given),
                expected_accuracy=probe.expected_accuracy(scenes, scenario.true_map),
                dont_know=sum(a is None for a in given) / len(given),
                consistent=left[(scenario.id, condition)],
                scenes_shown=len(scenes),
                scenes_attended=len(probe.attended(scenes))))
    return cells


def _observer(maps: Mapping[str, WorldModel], seed: Seed, k: int | None
              ) -> ExactObserver:
    return ExactObserver(maps, seed) if k is None else BoundedObserver(maps, seed, k)
