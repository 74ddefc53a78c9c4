"""Questions to a finished run of a tabular study: the grid world (Cruz et al.) and the pet
robot (Castro-González et al.), answered with their own explanations.

    why right at (0,0)?          why not left at (2,1)?          (the grid world's cells)
    why play at P6?              why not charge at P2?           (the pet robot's states, as
    why shake at not acting?                                     results.json names them)

The grid world's ``results.json`` keeps, per task, the Q-table, each method's probability of
success and which actions were tried in every cell: any cell and action is answered by the
study's own explainer (:func:`~xar_pipeline.present.tabular.explain`), by Q and by each
method's probability of success. The pet robot's keeps its answers for every state it acts
in (why its action, why not the other, and what losing the action would cost): they are the
answers. ``--scenario`` picks the grid world's task (``deterministic``, ``stochastic``) or
the preference robot's user (``A``, ``B``, ...).
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from xar_pipeline.ask.questions import AskError
from xar_pipeline.errors import short_text, shown
from xar_pipeline.run.results import RESULTS_FILE, run_id, typed, value_at

_QUESTION = re.compile(r"^\s*why\s+(?P<not>not\s+)?(?P<action>[a-z_]+)\s+(?:at|in|with)\s+"
                       r"(?P<state>.+?)\s*\??\s*$", re.IGNORECASE | re.DOTALL)
MAX_LENGTH = 200
MAX_NAME_LENGTH = 64  # a state's or an action's name in results.json
#: the grid world's estimates of the probability of success, beside its Q-table
GRID_METHODS = ("memory", "learning", "introspection")


@dataclass(frozen=True)
class TabularAnswer:
    question: str
    kind: str
    state: str
    action: str
    scenario: str
    sentence: str
    technical: str
    by_method: dict
    cost: str | None
    seconds: float

    def lines(self) -> list[str]:
        """The answer as ``xar ask`` prints it: the sentence, the technical answer, each
        method's, and what losing the action would cost (the pet robot)."""
        lines = [self.sentence, f"technical: {self.technical}"]
        lines += [f"{method}: {said}" for method, said in self.by_method.items()]
        return lines + ([self.cost] if self.cost else [])

    def to_dict(self) -> dict[str, Any]:
        return {"question": self.question, "kind": self.kind, "state": self.state,
                "action": self.action, "scenario": self.scenario, "sentence": self.sentence,
                "technical": self.technical, "by_method": self.by_method, "cost": self.cost,
                "seconds": self.seconds}


class TabularAsker:
    """A finished grid-world or pet-robot run folder, ready for questions."""

    def __init__(self, run: Path, results: dict):
        self.run, self.name = run, run.name
        self.study = results["manifest"]["env"]["id"]
        self._tables = _scenario_tables(self.study, results, run)
        self.scenarios = tuple(self._tables)

    def ask(self, text: str, scenario: str | None = None, condition: str | None = None,
            session: str | None = None) -> TabularAnswer:
        """Answer ``text`` (``condition`` and ``session`` are the key/door study's; here
        there is one explainer and no user model)."""
        started = time.perf_counter()
        if condition is not None:
            raise AskError(f"condition: the {self.study} study has no conditions; leave it out")
        scenario = scenario or self.scenarios[0]
        if scenario not in self._tables:
            raise AskError(f"scenario {shown(scenario)} is not one of this run's: "
                           f"{', '.join(self.scenarios)}")
        kind, action, state = _parse(text)
        known = self._tables[scenario]
        if state not in known.states:
            raise AskError(f"question {text!r}: state {state!r} is not one the robot acts in; "
                           f"allowed: {', '.join(known.states)}")
        if action not in known.actions:
            raise AskError(f"question {text!r}: action {action!r} does not exist; allowed: "
                           f"{', '.join(known.actions)}")
        sentence, technical, by_method, cost = known.answer(state, kind, action)
        return TabularAnswer(text.strip(), kind, state, action, scenario, sentence, technical,
                             by_method, cost, time.perf_counter() - started)


def _parse(text: str) -> tuple[str, str, str]:
    if not isinstance(text, str) or len(text) > MAX_LENGTH:
        raise AskError(f"question {shown(text)}: expected a text of at most {MAX_LENGTH} "
                       "characters, e.g. 'why not left at (2,1)?'")
    match = _QUESTION.match(text)
    if not match:
        raise AskError(f"question {text!r}: expected 'why ACTION at STATE?' or 'why not ACTION "
                       "at STATE?', e.g. 'why not left at (2,1)?' or 'why play at P6?'")
    return ("why_not" if match["not"] else "why"), match["action"].lower(), \
        " ".join(match["state"].split())


class _GridTables:
    """One grid-world task's tables: any cell and action answered by the study's explainer.

    results.json leaves a pair never tried empty (None) in every table: its Q is then still
    the agent's initial Q (0, the grid world's ``TabularAgent``), and its answer "never tried",
    as in the run. The run's greedy actions check that the tables are read as it read them."""

    def __init__(self, tables: dict, greedy: dict):
        self.q = tables["q_values"]
        self.greedy = greedy
        self.p = {m: tables[m] for m in GRID_METHODS}
        self.states = tuple(self.q)
        self.actions = tuple(next(iter(self.q.values())))

    @classmethod
    def read(cls, results: dict, task: str, where: Path) -> _GridTables:
        """The task's tables in ``results``, each cell of Q and of every method's
        probability of success a number or null for every action, and the run's greedy
        actions, texts; else one line naming the field."""
        from xar_pipeline.studies.gridworld.run import VOCABULARY

        q = value_at(results, ("success", task, "q_values"), dict, where, AskError)
        if not q:
            raise AskError(f"{where}: success.{task}.q_values: empty; allowed: the Q-table "
                           "the run wrote (run its manifest again)")
        for state in q:
            _name(state, f"{where}: success.{task}.q_values key")
            for name in ("q_values", *GRID_METHODS):
                for action in VOCABULARY.names:
                    value_at(results, ("success", task, name, state, action),
                             (int, float, type(None)), where, AskError)
        greedy = value_at(results, ("policy", "greedy_actions", task), dict, where, AskError,
                          {})
        for state, action in greedy.items():
            _name(state, f"{where}: policy.greedy_actions.{task} key")
            _name(action, f"{where}: policy.greedy_actions.{task}.{state}")
        return cls(results["success"][task], greedy)

    def answer(self, state: str, kind: str, action: str):
        from xar_pipeline.present import tabular
        from xar_pipeline.studies.gridworld.run import VOCABULARY

        names = VOCABULARY.names

        def row(table: dict, empty: float) -> np.ndarray:
            return np.array([empty if table[state][a] is None else table[state][a]
                             for a in names], dtype=float)

        known = tabular.Known(row(self.q, 0.0), {m: row(t, 0.0) for m, t in self.p.items()},
                              np.array([self.p["memory"][state][a] is not None for a in names]))
        chosen = tabular.explain(known, VOCABULARY, f"at {state}").action
        if chosen != self.greedy.get(state, chosen):
            raise AskError(f"state {state!r}: the run's tables give action {chosen!r} where the "
                           f"run chose {self.greedy[state]!r}; its results.json is not one this "
                           "xar reads")
        asked = None if action == chosen else names.index(action)
        found = tabular.explain(known, VOCABULARY, f"at {state}", asked).to_dict()
        if action == chosen:
            return _said(found["why"], "human_like", "learning", kind == "why_not",
                         f"I do {VOCABULARY.words[chosen].base} at {state}: ")
        return _said(found["why_not"], "counterfactual", "learning", kind == "why",
                     f"I do not {VOCABULARY.words[action].base} at {state}: ")


class _PetAnswers:
    """The pet robot's answers for every state it acts in, as its run wrote them."""

    @classmethod
    def read(cls, explanations: Any, field: str) -> _PetAnswers:
        """The answers of ``explanations`` (results.json's ``field``), each a mapping of
        texts (its state and actions short names, its ``cost`` a text or null); else one
        line naming the field."""
        for i, entry in enumerate(typed(explanations, list, field, AskError)):
            where = f"{field}[{i}]"
            typed(entry, dict, where, AskError)
            for key in ("state", "action", "other"):
                _name(value_at(entry, (key,), str, where, AskError), f"{where}.{key}")
            for key in ("why", "why_not", "technical", "why_not_technical"):
                value_at(entry, (key,), str, where, AskError)
            value_at(entry, ("cost",), (str, type(None)), where, AskError, None)
        return cls(explanations)

    def __init__(self, explanations: list):
        self.by_state = {e["state"]: e for e in explanations}
        self.states = tuple(self.by_state)
        self.actions = tuple(dict.fromkeys(a for e in explanations
                                           for a in (e["action"], e["other"])))

    def answer(self, state: str, kind: str, action: str):
        entry = self.by_state[state]
        if action == entry["action"]:  # why its action; "why not" of it is a why
            prefix = "I do: " if kind == "why_not" else ""
            return prefix + entry["why"], entry["technical"], {}, entry.get("cost")
        if action == entry["other"]:
            prefix = "I do not: " if kind == "why" else ""
            return prefix + entry["why_not"], entry["why_not_technical"], {}, None
        raise AskError(f"action {action!r}: the robot weighs {entry['action']} against "
                       f"{entry['other']} in {state}; ask about one of them")


def _said(answer: dict, by_method_key: str, method: str, contradicts: bool, prefix: str):
    """A tabular answer's sentence (the ``method``'s, else the technical one), its
    technical one and every method's; ``prefix`` when the question assumed the opposite."""
    by_method = answer.get(by_method_key, {})
    sentence = by_method.get(method, answer["technical"])
    return (prefix if contradicts else "") + sentence, answer["technical"], by_method, None


def _scenario_tables(study: str, results: dict, run: Path) -> dict:
    """What answers each of the run's scenarios (the grid world's tasks, the preference
    robot's users, the survival robot's one), read from ``results`` with every field it
    uses checked: one line naming a field missing or of the wrong type."""
    where = run / RESULTS_FILE
    if study == "aibo_survival":
        return {"survival": _PetAnswers.read(results.get("explanations"),
                                             f"{where}: explanations")}
    key = "success" if study == "gridworld" else "users"
    found = value_at(results, (key,), dict, where, AskError)
    if not found:
        raise AskError(f"{where}: {key}: empty; allowed: the {key} the run wrote (run its "
                       "manifest again)")
    for name in found:  # each a scenario: named in messages and by --scenario
        run_id(name, f"{where}: {key} key", AskError)
    if study == "gridworld":
        return {task: _GridTables.read(results, task, where) for task in found}
    return {user: _PetAnswers.read(value_at(found, (user, "explanations"), list,
                                            f"{where}: users", AskError),
                                   f"{where}: users.{user}.explanations") for user in found}


def _name(value: Any, field: str) -> str:
    """``value`` if it is a short name one line can quote (a state, an action)."""
    short_text(value, field, MAX_NAME_LENGTH, f"a name of at most {MAX_NAME_LENGTH} "
               "characters", AskError)
    if not value.isprintable():
        raise AskError(f"{field}: got {shown(value)}; allowed: a name of printable characters")
    return value
