"""Values that flow between the stages, and the protocols the stages rely on.

Stages see each other only through these types.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, Sequence, runtime_checkable

import networkx as nx
import numpy as np

#: An abstract state: a small tuple of ints, hashable and JSON-friendly.
State = tuple[int, ...]

#: A world model: a ``networkx.MultiDiGraph`` whose nodes are states and whose edges are keyed
#: by action name and carry ``count``, ``prob``, ``reward`` and ``terminated``.
WorldModel = nx.MultiDiGraph


@dataclass(frozen=True)
class Transition:
    """One step of experience: ``state --action--> next_state``."""

    state: State
    action: str
    next_state: State
    reward: float
    terminated: bool


@runtime_checkable
class Policy(Protocol):
    """Anything that gives action probabilities for a batch of observations.

    SB3's PPO and the tabular agents both satisfy it; every later stage needs only this.
    """

    n_actions: int

    def action_probs(self, observations: np.ndarray) -> np.ndarray:
        """Return an ``(n, n_actions)`` array of probabilities, one row per observation."""
        ...


@dataclass(frozen=True)
class EvaluationResult:
    """How a policy did on episodes it was not trained on."""

    success_rate: float
    mean_return: float
    n_episodes: int
    n_layouts: int


#: ``(feature, before, after)`` for each feature a concept is about
Changes = tuple[tuple[str, float, float], ...]


@dataclass(frozen=True)
class ConceptObject:
    """An object an action concept is about, as the view that found the concept sees it.

    ``kind`` is MiniGrid's object type ("key", "door", "goal", "lava"), ``colour`` its colour
    where the view shows one ("" where it does not). ``offset`` is where the concept puts it
    relative to the agent before the step, ``(cells ahead, cells to the right)``, or None where
    the concept says nothing of its place (the key held, the door opened, a fixed goal).
    """

    kind: str
    colour: str = ""
    offset: tuple[int, int] | None = None


@dataclass(frozen=True)
class ActionConcept:
    """The features a step changed that matter to the policy, each ``(name, before, after)``,
    and the objects they show (filled by the view; panels and the user's differences read
    them, so no stage reads a view's feature names)."""

    changes: Changes
    name: str
    #: None where no view said (a concept built by hand, or read back from results.json,
    #: which keeps its changes and name only). Not part of equality: the changes are the
    #: concept, the objects how a view reads them.
    objects: tuple[ConceptObject, ...] | None = field(default=None, compare=False)

    def realized_by(self, before: np.ndarray, after: np.ndarray,
                    feature_names: Sequence[str]) -> bool:
        """Whether the step ``before -> after`` (subjective features) realizes this concept:
        every feature of the concept goes from its ``before`` to its ``after`` value, whatever
        the other features do. An empty concept is realized by no step."""
        if not self.changes:
            return False
        return all(before[feature_names.index(n)] == b and after[feature_names.index(n)] == a
                   for n, b, a in self.changes)

    def endpoints(self, features: np.ndarray, feature_names: Sequence[str]
                  ) -> tuple[np.ndarray, np.ndarray]:
        """For rows of subjective features, which can start a step realizing this concept
        and which can end one: ``realized_by(x, y)`` is ``starts[x] and ends[y]``."""
        if not self.changes:
            none = np.zeros(len(features), dtype=bool)
            return none, none
        columns = [feature_names.index(n) for n, _, _ in self.changes]
        starts = (features[:, columns] == [b for _, b, _ in self.changes]).all(axis=1)
        ends = (features[:, columns] == [a for _, _, a in self.changes]).all(axis=1)
        return starts, ends

    def to_dict(self) -> dict:
        return {"name": self.name,
                "changes": [{"feature": n, "before": b, "after": a} for n, b, a in self.changes]}

    @classmethod
    def from_dict(cls, data: dict) -> "ActionConcept":
        """The concept :meth:`to_dict` wrote."""
        return cls(tuple((c["feature"], c["before"], c["after"]) for c in data["changes"]),
                   data["name"])

    @property
    def features(self) -> set[str]:
        """The features the concept is about."""
        return {name for name, _, _ in self.changes}


@dataclass(frozen=True)
class MonteCarloCheck:
    """An importance estimated by rollouts in the real environment, with its 95% interval."""

    importance: float
    low: float
    high: float
    rollouts: int

    def to_dict(self) -> dict:
        return {"importance": self.importance, "low": self.low, "high": self.high,
                "rollouts": self.rollouts}

    @classmethod
    def from_dict(cls, data: dict) -> "MonteCarloCheck":
        return cls(data["importance"], data["low"], data["high"], data["rollouts"])


@dataclass(frozen=True)
class Scene:
    """One step of the agent's plan from the query state to the target state, with what the
    importance stage found about it.

    ``importance`` is the value of the chosen ``measure`` (``"policy"``: Eq. C.3 under the
    agent's own policy, ``importance_policy``; ``"replan"``: what an optimal re-plan around
    the blocked concept loses, ``importance_replan``), and ``important`` says whether it
    exceeds the threshold's share of ``best_reward``, the best reward reachable from the
    query state.
    """

    step: int
    transition: Transition
    concept: ActionConcept
    importance: float
    important: bool
    baseline_importance: float
    importance_policy: float
    importance_replan: float
    measure: str
    best_reward: float
    monte_carlo: MonteCarloCheck | None = None  # a check of the policy measure

    def to_dict(self) -> dict:
        return {"step": self.step, "state": list(self.transition.state),
                "action": self.transition.action,
                "next_state": list(self.transition.next_state),
                "reward": self.transition.reward, "terminated": self.transition.terminated,
                "concept": self.concept.to_dict(), "importance": self.importance,
                "importance_policy": self.importance_policy,
                "importance_replan": self.importance_replan, "measure": self.measure,
                "best_reward": self.best_reward,
                "important": self.important, "baseline_importance": self.baseline_importance,
                "monte_carlo": None if self.monte_carlo is None else self.monte_carlo.to_dict()}

    @classmethod
    def from_dict(cls, entry: dict) -> "Scene":
        """The scene :meth:`to_dict` wrote (as ``results.json`` holds it)."""
        return cls(entry["step"], Transition(tuple(entry["state"]), entry["action"],
                                             tuple(entry["next_state"]), entry["reward"],
                                             entry["terminated"]),
                   ActionConcept.from_dict(entry["concept"]), entry["importance"], entry["important"],
                   entry["baseline_importance"], entry["importance_policy"],
                   entry["importance_replan"], entry["measure"], entry["best_reward"],
                   None if entry["monte_carlo"] is None
                   else MonteCarloCheck.from_dict(entry["monte_carlo"]))


@dataclass(frozen=True)
class Explanation:
    """What one condition shows a person: its scenes in order, its sentence, its panels, and
    the cells its first panel crosses (where the user wrongly expects an object)."""

    condition: str
    scenes: tuple[Scene, ...]
    text: str
    panel_paths: tuple[Path, ...]
    crossed: tuple[tuple[int, int], ...] = ()
