"""Why? and why not? of an agent that keeps a Q-table, in the talk's forms (Cruz et al.): the
one explainer of every tabular study (the grid world; the pet robot).

The robot is asked about one state: why it took its action there (the allowed action of
highest Q) and why not another (the one asked about, else its runner-up by Q, among the
actions it tried there if any). Each question is answered technically, with the Q-values, and
human-like, with each method's probability of success. In the talk's forms a human-like answer
never argues against itself: where another action is at least as likely to succeed (to the
0.1% the sentence shows), it says that the choice was made by Q-value
(:func:`~xar_pipeline.present.verbal.why_by_p`, :func:`~xar_pipeline.present.verbal.why_not_by_p`).
An action never tried while learning leaves nothing to cite: the answers that need it say
:func:`~xar_pipeline.present.verbal.never_tried` instead.

:func:`explain` takes what the agent knows of the state (:class:`Known`) and how the study
speaks (:class:`Vocabulary`; a study with answers of its own subclasses it, as the pet robot
does) and returns the answers (:class:`WhyWhyNot`). :func:`labelled_table` writes a
state-action table as ``results.json`` holds it, ``{state: {action: value}}``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from xar_pipeline.present.verbal import (
    ActionWords,
    never_tried,
    why_by_p,
    why_not_by_p,
    why_not_technical,
    why_technical,
)


@dataclass(frozen=True)
class Known:
    """What the agent knows of one state, one row per table: its Q-values, each method's
    probability of success of each action, the actions it tried there while learning, and
    those it may take (None: all)."""

    q: np.ndarray
    p: Mapping[str, np.ndarray]
    tried: np.ndarray
    allowed: np.ndarray | None = None


@dataclass(frozen=True)
class Option:
    """One action as an answer cites it, with one method's probability of success."""

    name: str
    words: ActionWords
    q: float
    p: float
    tried: bool


@dataclass(frozen=True)
class Vocabulary:
    """How a study says its actions (``words`` by action name) and success (``goal``: "reaching
    the goal"). Its human-like answers are the talk's; a study that answers otherwise
    subclasses it and overrides :meth:`why` and :meth:`why_not`."""

    names: Sequence[str]
    words: Mapping[str, ActionWords]
    goal: str

    def why(self, chosen: Option, other: Option, tried_others: Sequence[Option], where: str
            ) -> str:
        """The talk's human-like "why", by Q-value where a tried other action is likelier."""
        return why_by_p(chosen.words, chosen.p, chosen.q, self.goal,
                        [(o.words, o.p) for o in tried_others])

    def why_not(self, other: Option, chosen: Option, where: str) -> str:
        """The talk's counterfactual "why not", by Q-value where ``other`` is not the less
        likely to succeed."""
        return why_not_by_p(other.words, other.p, other.q, self.goal, chosen.words, chosen.p,
                            chosen.q)


@dataclass(frozen=True)
class WhyWhyNot:
    """The answers about one state. ``technical`` and ``why_not_technical`` cite Q; ``why`` and
    ``why_not`` hold each method's human-like answer, empty where ``why_untried`` /
    ``why_not_untried`` (an action the answer needs was never tried) is said instead."""

    action: str
    other: str
    question: str
    why_not_question: str
    technical: str
    why_not_technical: str
    why: Mapping[str, str]
    why_not: Mapping[str, str]
    why_untried: str | None = None
    why_not_untried: str | None = None

    def to_dict(self) -> dict:
        """Each question's answers: ``technical`` (or the never-tried sentence) and, by method,
        ``human_like`` ("why") or ``counterfactual`` ("why not")."""
        return {"action": self.action, "why_not_action": self.other, "question": self.question,
                "why_not_question": self.why_not_question,
                "why": _answer(self.why_untried, self.technical, "human_like", self.why),
                "why_not": _answer(self.why_not_untried, self.why_not_technical,
                                   "counterfactual", self.why_not)}


def _answer(untried: str | None, technical: str, key: str, by_method: Mapping[str, str]
            ) -> dict:
    return {"technical": untried} if untried else {"technical": technical, key: dict(by_method)}


def choose(known: Known, asked: int | None = None) -> tuple[int, int]:
    """The chosen action (the allowed one of highest Q, the first of equals) and the other one:
    ``asked`` where it is allowed and not the chosen one, else the allowed runner-up by Q among
    the actions tried (among all, if none was). Needs two allowed actions."""
    allowed = (np.ones(len(known.q), bool) if known.allowed is None
               else np.asarray(known.allowed, bool))
    chosen = int(np.argmax(np.where(allowed, known.q, -np.inf)))
    if asked is not None and asked != chosen and allowed[asked]:
        return chosen, asked
    others = [int(a) for a in np.flatnonzero(allowed) if a != chosen]
    candidates = [a for a in others if known.tried[a]] or others
    return chosen, max(candidates, key=lambda a: known.q[a])  # the first of equals


def explain(known: Known, vocabulary: Vocabulary, where: str, asked: int | None = None,
            asked_where: str | None = None) -> WhyWhyNot:
    """Why the agent takes its action in a state, and why not another (:func:`choose`).

    ``where`` places the answers ("at (0,0)", "with my battery at 2"), ``asked_where`` the
    questions (default ``where``). If the chosen action was never tried, both questions are
    answered :func:`never_tried`; if only the other was not, the "why" is answered and the
    "why not" is :func:`never_tried`.
    """
    chosen, other = choose(known, asked)
    names, words = vocabulary.names, vocabulary.words
    said, alternative = words[names[chosen]], words[names[other]]
    asked_where = where if asked_where is None else asked_where
    untried = [a for a in (chosen, other) if not known.tried[a]]
    why_untried = never_tried(said, where) if chosen in untried else None
    why_not_untried = never_tried(words[names[untried[0]]], where) if untried else None
    allowed = range(len(known.q)) if known.allowed is None else np.flatnonzero(known.allowed)
    tried_others = [a for a in allowed if a != chosen and known.tried[a]]

    def option(a: int, method: str) -> Option:
        return Option(names[a], words[names[a]], float(known.q[a]), float(known.p[method][a]),
                      bool(known.tried[a]))

    return WhyWhyNot(
        names[chosen], names[other], f"Why did you {said.base} {asked_where}?",
        f"Why did you not {alternative.base} {asked_where}?",
        why_technical(said, known.q[chosen]),
        why_not_technical(alternative, known.q[other], said, known.q[chosen]),
        why={} if why_untried else {
            m: vocabulary.why(option(chosen, m), option(other, m),
                              [option(a, m) for a in tried_others], where) for m in known.p},
        why_not={} if why_not_untried else {
            m: vocabulary.why_not(option(other, m), option(chosen, m), where) for m in known.p},
        why_untried=why_untried, why_not_untried=why_not_untried)


def labelled_table(table: np.ndarray, rows: Mapping[str, int], actions: Sequence[str],
                   mask: np.ndarray | None = None) -> dict:
    """``{state: {action: value}}`` of a ``(n_states, n_actions)`` table over ``rows`` (state
    name -> row of ``table``, in their order; the states the agent acts in) and ``actions``
    (the column names); None where ``mask`` is False (a pair never tried) or the value is
    undefined (not finite)."""
    return {label: {name: (None if (mask is not None and not mask[s, a])
                           or not np.isfinite(table[s, a]) else float(table[s, a]))
                    for a, name in enumerate(actions)} for label, s in rows.items()}
