"""The pet robot's results, typed: what its stages hand each other, what ``results.json``
holds (``to_dict``, key for key as the contract in the README) and what reads it back
(``from_dict``: the report, tests and benchmarks on a finished run folder).

Shared by both MDPs: :class:`Explanation` (one state's answers) and :class:`Tables` (Q, P_s by
method, importance). Survival: :class:`Training`, :class:`SurvivalEvaluation`,
:class:`SurvivalResults`. Preferences: :class:`Session`, :class:`UserResult`,
:class:`PreferenceResults` (whose ``policy`` is pooled over the users when written).
A world models' entry stays the mapping that
:func:`~xar_pipeline.world_model.save_world_models` writes.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Mapping

import numpy as np

from xar_pipeline.errors import RunFolderError
from xar_pipeline.run.results import relative_path, run_id

#: ``{state name: {action: value}}``, None where undefined (never tried, not allowed)
Table = Mapping[str, Mapping[str, "float | None"]]


def _flat(value: Any) -> dict[str, Any]:
    """A dataclass of plain values as a dict, its fields in order (no deep copy)."""
    return {f.name: getattr(value, f.name) for f in fields(value)}


@dataclass(frozen=True)
class Explanation:
    """Why the robot chose ``action`` in ``state`` and why not ``other``: the questions, the
    answers (in words and technical), the values they cite and the cost of losing ``action``
    (None where the importance is undefined)."""

    state: str
    action: str
    other: str
    question: str
    why_not_question: str
    p_success: Mapping[str, float | None]
    q_values: Mapping[str, float]
    importance: float | None
    technical: str
    why_not_technical: str
    why: str
    why_not: str
    cost: str | None

    def to_dict(self) -> dict[str, Any]:
        return _flat(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Explanation":
        return cls(**data)


@dataclass(frozen=True)
class Tables:
    """The ``q_values``, ``success`` (by method) and ``importance`` entries over the states
    the robot acts in."""

    q_values: Table
    success: Mapping[str, Table]
    importance: Table

    def to_dict(self) -> dict[str, Any]:
        return _flat(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Tables":
        return cls(data["q_values"], data["success"], data["importance"])


def _explanations(data: Mapping[str, Any]) -> tuple[Explanation, ...]:
    return tuple(map(Explanation.from_dict, data["explanations"]))


def _figure(data: Mapping[str, Any], name: str) -> str:
    """The path of figure ``name`` in ``data["figures"]``: relative, no ``..`` (it is read
    below the run folder), else a :class:`RunFolderError` naming the field."""
    return relative_path(data["figures"][name], f"figures.{name}", RunFolderError)


# -- survival ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Training:
    """The survival training's ``policy.training`` entry."""

    episodes: int
    steps: int
    truncated_episodes: int
    mean_episode_length: float

    def to_dict(self) -> dict[str, Any]:
        return _flat(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Training":
        return cls(**data)


@dataclass(frozen=True)
class SurvivalEvaluation:
    """The acting policy without learning: the share of episodes alive at ``max_steps``."""

    success_rate: float
    mean_return: float
    n_episodes: int
    mean_steps_alive: float
    max_steps: int

    def to_dict(self) -> dict[str, Any]:
        return _flat(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "SurvivalEvaluation":
        return cls(**{f.name: data[f.name] for f in fields(cls)})


@dataclass(frozen=True)
class SurvivalResults:
    """A survival run's results: ``policy`` (evaluation, greedy actions, training), the learnt
    survival table beside the paper's, the tables, world models, answers and Fig. 2's path."""

    evaluation: SurvivalEvaluation
    greedy_actions: Mapping[str, str]
    training: Training
    survival_table: Mapping[str, str]  # battery level -> action while playing
    paper_survival_table: Mapping[str, str]
    tables: Tables
    world_models: Mapping[str, Any]
    explanations: tuple[Explanation, ...]
    q_figure: str  # in the run folder

    @property
    def matches_paper(self) -> bool:
        return dict(self.survival_table) == dict(self.paper_survival_table)

    def to_dict(self) -> dict[str, Any]:
        return {"policy": {**self.evaluation.to_dict(), "greedy_actions": self.greedy_actions,
                           "training": self.training.to_dict()},
                "survival_table": self.survival_table,
                "paper_survival_table": self.paper_survival_table,
                "matches_paper": self.matches_paper, **self.tables.to_dict(),
                "world_models": self.world_models,
                "explanations": [e.to_dict() for e in self.explanations],
                "figures": {"q_values": self.q_figure}}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "SurvivalResults":
        policy = data["policy"]
        return cls(SurvivalEvaluation.from_dict(policy), policy["greedy_actions"],
                   Training.from_dict(policy["training"]), data["survival_table"],
                   data["paper_survival_table"], Tables.from_dict(data), data["world_models"],
                   _explanations(data), _figure(data, "q_values"))


# -- preferences -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Session:
    """One session of one user: every episode's length (seconds of stroking), how many
    behaviours were shown and how many the user liked."""

    name: str
    episode_lengths: tuple[float, ...]
    behaviours: int
    liked: int

    @property
    def episodes(self) -> int:
        return len(self.episode_lengths)

    @property
    def mean_episode_length(self) -> float:
        return float(np.mean(self.episode_lengths))

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "episodes": self.episodes,
                "episode_lengths": list(self.episode_lengths),
                "mean_episode_length": self.mean_episode_length,
                "behaviours": self.behaviours, "liked": self.liked}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Session":
        return cls(data["name"], tuple(data["episode_lengths"]), data["behaviours"],
                   data["liked"])


@dataclass(frozen=True)
class UserResult:
    """One simulated user's ``users.<name>`` entry: the favourite and the sequence learnt
    (``recovered``: decided, equal and looping back to its first behaviour), the greedy
    actions, the sessions, the tables, world models, answers and Fig. 6's path."""

    favourite: tuple[str, ...]
    dislikes: tuple[str, ...]
    learnt_sequence: tuple[str, ...]
    decided: bool
    recovered: bool
    greedy_actions: Mapping[str, str]
    sessions: tuple[Session, ...]
    tables: Tables
    world_models: Mapping[str, Any]
    explanations: tuple[Explanation, ...]
    q_figure: str  # in the run folder

    def to_dict(self) -> dict[str, Any]:
        return {"favourite": list(self.favourite), "dislikes": list(self.dislikes),
                "learnt_sequence": list(self.learnt_sequence), "decided": self.decided,
                "recovered": self.recovered, "greedy_actions": self.greedy_actions,
                "sessions": [s.to_dict() for s in self.sessions], **self.tables.to_dict(),
                "world_models": self.world_models,
                "explanations": [e.to_dict() for e in self.explanations],
                "figures": {"q_values": self.q_figure}}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "UserResult":
        return cls(tuple(data["favourite"]), tuple(data["dislikes"]),
                   tuple(data["learnt_sequence"]), data["decided"], data["recovered"],
                   data["greedy_actions"], tuple(map(Session.from_dict, data["sessions"])),
                   Tables.from_dict(data), data["world_models"], _explanations(data),
                   _figure(data, "q_values"))


@dataclass(frozen=True)
class PreferenceResults:
    """A preferences run's results: every user's, Fig. 5's path, and the pooled ``policy``
    (the contract's keys, over the exploiting sessions of all users)."""

    users: Mapping[str, UserResult]
    episode_length_figure: str  # in the run folder

    def _lengths(self, exploiting: bool) -> list[float]:
        return [x for u in self.users.values()
                for s in (u.sessions[-1:] if exploiting else u.sessions[:-1])
                for x in s.episode_lengths]

    @property
    def learning_mean_episode_length(self) -> float:
        return float(np.mean(self._lengths(exploiting=False)))

    @property
    def exploiting_mean_episode_length(self) -> float:
        return float(np.mean(self._lengths(exploiting=True)))

    def policy(self) -> dict[str, Any]:
        """The ``policy`` entry."""
        exploiting, last = self._lengths(True), [u.sessions[-1] for u in self.users.values()]
        return {"success_rate": sum(s.liked for s in last) / sum(s.behaviours for s in last),
                "mean_return": float(np.mean(exploiting)), "n_episodes": len(exploiting),
                "greedy_actions": {name: u.greedy_actions for name, u in self.users.items()},
                "learning_mean_episode_length": self.learning_mean_episode_length,
                "exploiting_mean_episode_length": self.exploiting_mean_episode_length,
                "all_recovered": all(u.recovered for u in self.users.values())}

    def to_dict(self) -> dict[str, Any]:
        return {"policy": self.policy(),
                "users": {name: u.to_dict() for name, u in self.users.items()},
                "figures": {"episode_lengths": self.episode_length_figure}}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "PreferenceResults":
        """Read back; a user's name (an id) or a figure's path (in the run folder) that
        xar would not write is a :class:`RunFolderError` naming its field."""
        return cls({run_id(name, "users key", RunFolderError):
                    UserResult.from_dict(u) for name, u in data["users"].items()},
                   _figure(data, "episode_lengths"))
