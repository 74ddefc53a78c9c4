"""What the pet robot's two runners share: one MDP as a :class:`Task`, what training leaves
(:class:`Trained`, fed by :func:`observe`), and the explaining stages both run the same way.

3. :func:`world_models`: the learned one (experience) and the ideal one, saved and drawn;
4. :func:`success_estimates` and :func:`action_importance`: for every state the robot acts in,
   each action's probability of success and importance;
5. :func:`explain_states`: why the chosen action, why not the other, by the one explainer of
   a tabular agent (:func:`~xar_pipeline.present.tabular.explain`) in the pet robot's words
   (:class:`PetVocabulary`).

The probability of success of an action has four columns: memory-based (Algorithm 1) and
learning-based (Algorithm 2), which estimate it for the policy that explored (near random
here); and, for the policy the robot now acts with, the exact value on its *learned* world
model (its own experience; the sentences use this one) and on the ideal one (the truth). The
introspection-based estimate (Algorithm 3) is left out: it reads Q as a discounted goal reward,
and neither MDP has a goal reward (survival pays every game, preferences every stroke).

Importance is Eq. C.3 with the concept "take action a in state s"
(:func:`~xar_pipeline.importance.removal.removal_importance`), exact on the ideal world model.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from xar_pipeline.agents.tabular import Step, TabularAgent
from xar_pipeline.envs.petrobot import Preferences, Survival
from xar_pipeline.importance.removal import removal_importance
from xar_pipeline.importance.success import LearningBased, MemoryBased, exact_success
from xar_pipeline.present import tabular
from xar_pipeline.present.plots import state_graph
from xar_pipeline.present.verbal import (
    PET_WORDS,
    blocking_cost,
    never_tried,
    shown,
    why_not_counterfactual,
    why_not_technical,
)
from xar_pipeline.studies.petrobot.results import Explanation, Tables
from xar_pipeline.types import State, WorldModel
from xar_pipeline.world_model import build_world_model, enumerate_world_model, save_world_models

SUCCESS_METHODS = ("memory", "learning", "learned_model", "ideal_model")
#: the probability of success the answers cite: the robot's own experience
SAID = "learned_model"


class PetVocabulary(tabular.Vocabulary):
    """The pet robot's words (:data:`~xar_pipeline.present.verbal.PET_WORDS`) and answers.

    "Why?" weighs the chosen action against the other one (:meth:`because`, each MDP's own), so
    it too is :func:`~xar_pipeline.present.verbal.never_tried` where the other was never tried.
    "Why not?" is the talk's counterfactual where the chosen action is the likelier to succeed;
    where it is not (the choice was made by reward: playing on a full battery), the technical
    answer with the Q-values.
    """

    def __init__(self, names: Sequence[str], goal: str):
        super().__init__(tuple(names), PET_WORDS, goal)

    def why(self, chosen: tabular.Option, other: tabular.Option,
            tried_others: Sequence[tabular.Option], where: str) -> str:
        """:meth:`because`, or the never-tried sentence of the other action."""
        if not other.tried:
            return never_tried(other.words, where)
        return self.because(chosen, other, where)

    def because(self, chosen: tabular.Option, other: tabular.Option, where: str) -> str:
        """The answer to "why?" once both actions were tried: each MDP's subclass says it."""
        raise NotImplementedError

    def why_not(self, other: tabular.Option, chosen: tabular.Option, where: str) -> str:
        if shown(chosen.p) > shown(other.p):
            return why_not_counterfactual(other.words, other.p, chosen.words, chosen.p,
                                          self.goal)
        return why_not_technical(other.words, other.q, chosen.words, chosen.q)


@dataclass(frozen=True)
class Task:
    """One MDP as the shared explaining steps need it.

    ``acted`` are the states the robot chooses in, in the order tables show them;
    ``succeeded`` says which states count as success for the exact probability (the charger;
    any behaviour the user liked); ``allowed`` the actions allowed in a state. The words:
    ``vocabulary`` (the actions, what success is, the answers), ``situation(state, whose)``
    ("with my battery at 2") and ``unit`` (of the reward).
    """

    mdp: Survival | Preferences
    label: Callable[[State], str]
    acted: tuple[State, ...]
    succeeded: Callable[[State], bool]
    allowed: Callable[[State], np.ndarray]
    gamma: float
    vocabulary: PetVocabulary
    situation: Callable[[State, str], str]
    unit: str

    @property
    def rows(self) -> dict[str, int]:
        """State name -> state index over :attr:`acted`: the rows of the tables."""
        return {self.label(s): self.mdp.index_of(s) for s in self.acted}


@dataclass(frozen=True)
class Trained:
    """What training left: the agent (at its acting temperature), both estimators of the
    probability of success, and the experience counted per transition."""

    agent: TabularAgent
    memory: MemoryBased
    learning: LearningBased
    experience: Counter

    @classmethod
    def start(cls, agent: TabularAgent, alpha: float) -> "Trained":
        """An untrained agent's: empty estimators (the learning-based one at ``alpha``)."""
        n_states, n_actions = agent.q.shape
        return cls(agent, MemoryBased(n_states, n_actions),
                   LearningBased(n_states, n_actions, alpha), Counter())


@dataclass(frozen=True)
class WorldModels:
    """The learned and the ideal world model, and their ``results.json`` entry."""

    learned: WorldModel
    ideal: WorldModel
    entry: dict


def observe(trained: Trained, step: Step, trial_over: bool) -> None:
    """Feed one training step to both estimators and to the experience counts.

    A trial of the probability of success may end before the episode does (at the charger;
    after every behaviour): the estimators then see the step as terminal, so that memory closes
    its list there and the learnt P does not bootstrap into the next trial.
    """
    trial = dataclasses.replace(step, terminated=step.terminated or trial_over)
    trained.memory.observe(trial)
    trained.learning.observe(trial)
    trained.experience[step.transition] += 1


def acting_states(mdp: Survival | Preferences) -> tuple[State, ...]:
    """The states the robot can reach and act in (not dead; for a user who never likes
    turning, not turning to sound), in the MDP's own order."""
    ideal = enumerate_world_model(mdp)
    return tuple(s for s in mdp.states() if s in ideal and ideal.out_degree(s) > 0)


# -- 3. world models ---------------------------------------------------------------------------

def world_models(task: Task, experience: Counter, out: Path, prefix: str,
                 positions: dict[State, tuple[float, float]], **drawing) -> WorldModels:
    """Both world models, saved as GraphML (:func:`save_world_models`) and drawn as PNG at
    ``positions``; their entry with the drawings' paths."""
    learned = build_world_model(experience, state_label=task.label)
    ideal = enumerate_world_model(task.mdp, state_label=task.label)
    entry = save_world_models(learned, ideal, out, prefix)
    for kind, graph in (("learned", learned), ("ideal", ideal)):
        png = state_graph(graph, positions, out / "panels" / f"{prefix}_{kind}_world_model.png",
                          title=f"{kind.capitalize()} world model ({prefix.replace('_', ' ')})",
                          action_names=task.mdp.action_names,
                          label=lambda s: task.label(s).replace(" ", "\n", 1), **drawing)
        entry[kind]["png"] = str(png.relative_to(out))
    return WorldModels(learned, ideal, entry)


# -- 4. probability of success and importance --------------------------------------------------

def allowed_table(task: Task) -> np.ndarray:
    """``(n_states, n_actions)``: the actions allowed in every state, rows by state index."""
    return np.stack([task.allowed(task.mdp.state_of(i)) for i in range(task.mdp.n_states)])


def acted_mask(task: Task) -> np.ndarray:
    """:func:`allowed_table` in the states the robot acts in, nothing elsewhere."""
    none = np.zeros(len(task.mdp.action_names), bool)
    return np.stack([task.allowed(s) if s in task.acted else none
                     for s in map(task.mdp.state_of, range(task.mdp.n_states))])


def success_estimates(task: Task, trained: Trained, models: WorldModels
                      ) -> dict[str, np.ndarray]:
    """P_s four ways (see the module docstring), by :data:`SUCCESS_METHODS`; NaN where the
    pair was never tried (and in the exact columns where the action is not allowed)."""
    tried = trained.memory.taken > 0
    probs = trained.agent.action_probs(np.arange(task.mdp.n_states), allowed_table(task))

    def exact(model: WorldModel) -> np.ndarray:
        return exact_success(model, probs, task.mdp.index_of, task.succeeded,
                             task.mdp.action_names)

    return {"memory": trained.memory.p_success,
            "learning": np.where(tried, trained.learning.p, np.nan),
            "learned_model": np.where(tried, exact(models.learned), np.nan),
            "ideal_model": np.where(acted_mask(task), exact(models.ideal), np.nan)}


def action_importance(task: Task, agent: TabularAgent, ideal: WorldModel) -> np.ndarray:
    """Eq. C.3 for "take a in s" in every state the robot acts in, under the policy it acts
    with, exactly on the ideal world model."""
    return removal_importance(ideal, agent, allowed_table(task), task.mdp.index_of, task.acted,
                              task.mdp.action_names, task.gamma)


# -- 5. explanations ---------------------------------------------------------------------------

def explain_states(task: Task, trained: Trained, success: dict[str, np.ndarray],
                   importance: np.ndarray) -> tuple[Explanation, ...]:
    """:func:`explain_state` of every state the robot acts in, in table order."""
    return tuple(explain_state(task, trained, success, importance, s) for s in task.acted)


def explain_state(task: Task, trained: Trained, success: dict[str, np.ndarray],
                  importance: np.ndarray, state: State) -> Explanation:
    """Why the robot chose its action in ``state``, and why not its best alternative
    (:func:`~xar_pipeline.present.tabular.explain` in the task's vocabulary, on the probability
    of success on the learned world model), with the values the answers cite and what losing
    the chosen action would cost."""
    s, names = task.mdp.index_of(state), task.mdp.action_names
    known = tabular.Known(trained.agent.q[s], {SAID: success[SAID][s]},
                          trained.memory.taken[s] > 0, task.allowed(state))
    situation = task.situation(state, "my")
    answers = tabular.explain(known, task.vocabulary, situation,
                              asked_where=task.situation(state, "your"))
    chosen, other = names.index(answers.action), names.index(answers.other)
    p, cost = success[SAID][s], importance[s, chosen]
    return Explanation(
        task.label(state), answers.action, answers.other, answers.question,
        answers.why_not_question, {names[a]: _number(p[a]) for a in (chosen, other)},
        {names[a]: float(known.q[a]) for a in (chosen, other)}, _number(cost),
        answers.technical, answers.why_not_technical,
        answers.why_untried or answers.why[SAID],
        answers.why_not_untried or answers.why_not[SAID],
        (blocking_cost(task.vocabulary.words[answers.action], situation, cost, task.unit)
         if np.isfinite(cost) else None))


# -- results.json entries ----------------------------------------------------------------------

def greedy_actions(task: Task, agent: TabularAgent) -> dict[str, str]:
    """State name -> the allowed action of highest Q, for every state the robot acts in."""
    return {task.label(s): task.mdp.action_names[agent.greedy_action(
        task.mdp.index_of(s), task.allowed(s))] for s in task.acted}


def visited_q(trained: Trained) -> np.ndarray:
    """The Q-table with NaN for pairs never tried (their values are the initial 0)."""
    return np.where(trained.memory.taken > 0, trained.agent.q, np.nan)


def state_action_tables(task: Task, q: np.ndarray, success: dict[str, np.ndarray],
                        importance: np.ndarray) -> Tables:
    """The ``q_values``, ``success`` (by method) and ``importance`` entries, each
    ``{state name: {action: value}}`` over the states the robot acts in
    (:func:`~xar_pipeline.present.tabular.labelled_table`); None where the value is undefined
    (never tried, not allowed)."""
    def table(values: np.ndarray) -> dict:
        return tabular.labelled_table(values, task.rows, task.mdp.action_names)

    return Tables(table(q), {m: table(success[m]) for m in SUCCESS_METHODS}, table(importance))


def _number(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None
