"""Questions to a finished run of the scenario pipeline, any world (the key/door room, a
MiniGrid env): the stages of the study, run for one question.

:class:`ScenarioAsker` loads what the run left (its manifest from ``results.json``, the policy
in ``policy.zip``, the learned world models) once and builds the run's world
(:class:`~xar_pipeline.world.World`); each :meth:`~ScenarioAsker.ask` then

1. reads the question in the scenario's room, in the world's query grammar
   (:func:`~xar_pipeline.ask.questions.parse_question`);
2. adds what it says the user expected to the session's queries (kept in
   ``RUN/ask/<session>/session.json``) and estimates the user's map from all of them, the
   world's candidate maps embedded once per scenario (``world.user_maps``);
3. plans from the question's state with the robot's policy;
4. finds each step's action concept and importance, exactly on the room's ideal world model
   (no Monte Carlo check: an answer is meant to come in under a second);
5. says and draws every condition's explanation (panels in ``RUN/ask/<session>/<n>/``).

Nothing is trained, and nothing the run wrote is changed; nothing is written outside the run
folder either, whatever links someone left in it, and every file read back (results.json,
session.json, a world model) is read bounded and checked field by field.
"""

from __future__ import annotations

import dataclasses
import fcntl
import os
import re
import shutil
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

from xar_pipeline._files import confined_to, is_inside, open_owned, read_json, write_json
from xar_pipeline.agents.evaluate import RememberedPolicy
from xar_pipeline.ask.questions import AskError, Question, parse_question, question_text
from xar_pipeline.config import FILE_NAME
from xar_pipeline.envs.grid import DIRECTION_NAMES
from xar_pipeline.errors import LinkError, XarError, shown
from xar_pipeline.importance import explain_plan
from xar_pipeline.present.conditions import CONDITIONS
from xar_pipeline.run.results import RESULTS_FILE, run_file, typed, value_at
from xar_pipeline.run.seeds import Seeds, derive
from xar_pipeline.scenario.pipeline import (
    RoomWorldModels,
    UserEstimate,
    explain_conditions,
    not_learned,
    plan_or_warn,
)
from xar_pipeline.settings import process_settings
from xar_pipeline.world_model import load_world_model

ASK_FOLDER = "ask"
SESSION_FILE = "session.json"
LOCK_FILE = ".lock"
#: the largest session.json read back: about 30,000 questions
SESSION_LIMIT = 8 * 2**20
SESSION_ALLOWED = "a session file xar wrote (delete it to start the session anew)"
DEFAULT_SESSION = "default"
DEFAULT_CONDITION = "wmimp"


@dataclass(frozen=True)
class Answer:
    """The answer to one question: the robot's plan from the question's state, its scenes,
    every condition's sentence and panels (paths relative to the run folder), and the
    estimate of the user's map after this question and the session's earlier ones."""

    question: Question
    scenario: str
    session: str
    number: int
    condition: str
    direct: str
    plan: tuple
    scenes: tuple
    conditions: dict
    user_model: dict | None
    seconds: float
    state_label: str = ""
    plan_words: tuple[str, ...] = ()

    @property
    def sentence(self) -> str:
        """The chosen condition's sentence."""
        return self.conditions[self.condition]["text"]

    def lines(self) -> list[str]:
        """The answer as ``xar ask`` prints it: the direct answer, the chosen condition's
        sentence and panels, every other condition's sentence, and the user-model estimate."""
        chosen = self.conditions[self.condition]
        lines = [self.direct, f"{self.condition}: {chosen['text']}",
                 *(f"  panel: {path}" for path in chosen["panels"])]
        lines += [f"{name}: {found['text']}" for name, found in self.conditions.items()
                  if name != self.condition]
        if self.user_model is not None:
            lines.append(f"your map, as I estimate it ({self.user_model['method']}, from the "
                         f"{len(self.user_model['queries'])} question(s) of session "
                         f"{self.session!r} that said what you expected here): "
                         f"{self.user_model['estimate_words']}"
                         + (" (the room as it is)" if self.user_model["same_as_robot"] else ""))
        return lines

    def to_dict(self) -> dict[str, Any]:
        return {"question": self.question.text, "kind": self.question.kind,
                "state": list(self.question.state), "state_label": self.state_label,
                "action": self.question.action,
                "rather_than": self.question.rather_than, "scenario": self.scenario,
                "session": self.session, "number": self.number, "condition": self.condition,
                "sentence": self.sentence, "direct": self.direct,
                "plan": [{"state": list(t.state), "action": t.action,
                          "next_state": list(t.next_state), "words": words}
                         for t, words in zip(self.plan, self.plan_words)],
                "scenes": [s.to_dict() for s in self.scenes], "conditions": self.conditions,
                "user_model": self.user_model, "seconds": self.seconds}


class ScenarioAsker:
    """A finished run folder of the scenario pipeline (any world), ready for questions."""

    conditions = CONDITIONS

    def __init__(self, run: Path, results: dict):
        from xar_pipeline.run.registry import parse_manifest, world_of

        self.run, self.name = run, run.name
        where = run / RESULTS_FILE
        data = dict(value_at(results, ("manifest",), dict, where, AskError))
        # The policy the run explained is its policy.zip; the manifest's path is where it
        # came from (maybe no longer there).
        algorithm = _algorithm(typed(data.pop("policy", None), (dict, type(None)),
                                     f"{where}: manifest.policy", AskError), where)
        try:
            self.manifest = parse_manifest(data, source=str(where))
        except XarError as exc:
            raise AskError(f"{run}: its results.json holds no manifest this xar reads ({exc})"
                           ) from None
        if not self.manifest.scenarios:
            raise AskError(f"{run}: the run has no scenario, so no room to ask about")
        self.world = world_of(self.manifest)
        # the run's own seeds, stage by stage: asked from a scenario's query state, the robot
        # plans and explains as the run did
        self.seeds = Seeds(self.manifest.seed, _study_seeds(self.manifest.env.id))
        # a fixed policy asked again and again about the few states of one room (a plan's
        # sampled tries revisit them): each observation computed once, for every question
        self.agent = RememberedPolicy(_load_agent(self.world, run, algorithm))
        self._scenarios = {s.id: s for s in self.manifest.scenarios}
        self.scenarios = tuple(self._scenarios)
        self._maps: dict[str, Any] = {}
        self._learned: dict[str, Any] = {}
        self._ideal: dict[str, Any] = {}
        self._entries = value_at(results, ("world_models",), dict, where, AskError, {})
        #: what opens every sentence of a run whose agent did not learn its task, or None
        self.caveat = _caveat(value_at(results, ("policy",), dict, where, AskError, {}),
                              f"{where}: policy")

    # -- what the ask page draws -------------------------------------------------------------

    def room(self, scenario: str | None = None) -> dict[str, Any]:
        """The scenario's room as the ask page draws it."""
        spec = self._scenario(scenario)
        return {"run": self.name, "scenario": spec.id, "scenarios": list(self.scenarios),
                **self.world.page_room(self.world.scenario_layout(spec)),
                "actions": list(self.world.action_names), "directions": list(DIRECTION_NAMES),
                "conditions": list(self.conditions),
                "locations": {k: list(v) for k, v in spec.locations.items()}}

    def question_text(self, kind: str, action: str, x: int, y: int, direction: str,
                      holding: bool = False, door_open: bool = False,
                      rather_than: str | None = None, scenario: str | None = None) -> str:
        """The text of a question given by the ask page's controls, in the world's grammar."""
        room = self._room(self._scenario(scenario))
        return question_text(kind, action, self.world.form_words(room, x, y, direction, holding,
                                                                 door_open), rather_than)

    # -- one question ------------------------------------------------------------------------

    def ask(self, text: str, scenario: str | None = None, condition: str | None = None,
            session: str | None = None) -> Answer:
        """Answer ``text`` in ``scenario``'s room (default the first), saying ``condition``'s
        sentence (default ``wmimp``), as question ``n`` of ``session`` (default "default")."""
        with process_settings(self.manifest):  # one torch thread, as the run had
            return self._answer(text, scenario, condition, session)

    def _answer(self, text: str, scenario: str | None, condition: str | None,
                session: str | None) -> Answer:
        started = time.perf_counter()
        spec = self._scenario(scenario)
        condition = _checked(condition or DEFAULT_CONDITION, self.conditions, "condition")
        session = _session_name(session or DEFAULT_SESSION)
        room = self._room(spec)
        question = parse_question(text, room, self.world)
        if question.state not in self._ideal_model(room):
            raise AskError(f"question {text!r}: the robot can never be "
                           f"{self.world.state_words(room, question.state)} in this room (it "
                           "cannot get there from its start); ask about a state it can reach")
        with _one_at_a_time(self.run, session):  # across processes too; no write leaves run
            earlier, read = self._session(session)
            number = len(earlier) + 1
            steps = plan_or_warn(self.world, self.agent, room, question.state,
                                 self.seeds["importance"], log=lambda _: None)
            if steps is None:
                raise AskError(f"the robot finds no way to the goal from "
                               f"{self.world.state_words(room, question.state)}, so it has no "
                               "plan to explain")
            asked = [q.expected for e, q in [*zip(earlier, read), (None, question)]
                     if (e is None or e["scenario"] == spec.id) and q.expected is not None]
            user = self._user_model(spec, room, asked)
            scenes = explain_plan(steps, self.agent, self.world.view(room),
                                  self._ideal_model(room), self.world.action_names,
                                  self.world.rewards(room),
                                  dataclasses.replace(self.manifest.importance,
                                                      monte_carlo_rollouts=0),
                                  self.seeds["importance"])
            folder = self.run / ASK_FOLDER / session / str(number)
            shutil.rmtree(folder, ignore_errors=True)  # a session started anew reuses numbers
            models = RoomWorldModels({room.layout_id: self._learned_model(room)},
                                     {room.layout_id: self._ideal_model(room)}, {})
            explained = explain_conditions(
                self.world, room, scenes, models, None if user is None else user[0],
                spec.locations, self.run, folder,
                derive(self.seeds["present"], self.scenarios.index(spec.id)), self.caveat)
            # written last: a question the robot could not answer is not part of the session
            write_json(self.run / ASK_FOLDER / session / SESSION_FILE, {"questions": [
                *earlier, {"text": question.text, "scenario": spec.id}]})
        conditions = {name: {"text": found.text, "panels": list(found.panels)}
                      for name, found in explained.items()}
        return Answer(question, spec.id, session, number, condition,
                      self._direct(room, question, steps[0].action), tuple(steps), tuple(scenes),
                      conditions, None if user is None else user[1],
                      time.perf_counter() - started,
                      self.world.state_label(room)(question.state),
                      tuple(self.world.state_words(room, t.state) for t in steps))

    # -- the parts ---------------------------------------------------------------------------

    def _scenario(self, scenario: str | None):
        if scenario is None:
            return self._scenarios[self.scenarios[0]]
        if scenario not in self._scenarios:
            raise AskError(f"scenario {shown(scenario)} is not one of this run's: "
                           f"{', '.join(self.scenarios)}")
        return self._scenarios[scenario]

    def _room(self, spec):
        return self.world.room(self.world.scenario_layout(spec))

    def _learned_model(self, room):
        """The robot's learned world model of ``room``, as the run saved it."""
        if room.layout_id not in self._learned:
            field = f"{self.run / RESULTS_FILE}: world_models.{room.layout_id}"
            entry = typed(self._entries.get(room.layout_id, {}), dict, field, AskError)
            learned = typed(entry.get("learned", {}), dict, f"{field}.learned", AskError)
            path = run_file(self.run, learned.get(
                "path", f"world_models/{room.layout_id}_learned.graphml"),
                f"{field}.learned.path", AskError)
            self._learned[room.layout_id] = load_world_model(path)
        return self._learned[room.layout_id]

    def _ideal_model(self, room):
        if room.layout_id not in self._ideal:
            self._ideal[room.layout_id] = self.world.ideal_world_model(room)
        return self._ideal[room.layout_id]

    def _user_model(self, spec, room, asked: list):
        """The estimate of the user's map from the session's queries in this scenario, by the
        run's method, and its record; None while they have said nothing of what they
        expected."""
        if not asked:
            return None
        if spec.id not in self._maps:
            self._maps[spec.id] = self.world.user_maps(spec, room, self._learned_model(room),
                                                       self.seeds["user_model"])
        maps = self._maps[spec.id]
        estimate = maps.estimate(asked)
        found = maps.candidates[estimate.estimated]
        record = {
            "family": maps.family, "method": estimate.method,
            "queries": [{**q.to_dict(), "words": self.world.state_words(room, q.state)}
                        for q in asked],
            "estimate": found.to_dict(), "estimate_words": found.describe(),
            "same_as_robot": estimate.estimated == 0,
            "by_method": {m: maps.candidates[i].to_dict() for m, i in
                          (("cav", estimate.cav), ("posterior", estimate.posterior),
                           ("and_search", estimate.and_search)) if i is not None},
            "n_candidates": len(maps.candidates)}
        return UserEstimate(None, maps, estimate.estimated), record

    def _direct(self, room, question: Question, first: str) -> str:
        """One sentence that answers the question's own words: what the robot does there,
        and, for an action that would change nothing there, why not."""
        state, asked, words = question.state, question.action, self.world.action_words
        if first == asked:
            if question.kind == "why_not":
                return f"I would {words(room, state, asked)} there: that is my first step."
            other = question.rather_than
            return (f"I {words(room, state, asked)} there"
                    + (f", not {words(room, state, other)}" if other else "") + ".")
        futile = self.world.futile(room, state, asked)
        return (f"I would {words(room, state, first)} there, not {words(room, state, asked)}"
                + (f": {futile}." if futile else "."))

    def _session(self, session: str) -> tuple[list[dict], list[Question]]:
        """The session's earlier questions, each ``{"text", "scenario"}``, and each read again
        in its scenario's room; a file xar did not write is one line naming it."""
        path = self.run / ASK_FOLDER / session / SESSION_FILE
        entries = read_session(self.run, path)
        try:
            return entries, [parse_question(e["text"], self._room(self._scenario(
                e["scenario"])), self.world) for e in entries]
        except AskError as exc:
            raise AskError(f"{path}: not a session of this run ({exc}); delete it to start the "
                           "session anew") from None


def read_session(run: Path, path: Path) -> list[dict]:
    """The questions of the session file ``path`` in ``run``, each ``{"text", "scenario"}``
    (none where there is no file yet); one line for a file xar did not write: a link out of
    the run, a FIFO, one too big or too deep, or one not of that shape."""
    if not os.path.lexists(path):
        return []
    found = read_json(path, SESSION_LIMIT, AskError, "session file", SESSION_ALLOWED,
                      inside=run)
    entries = found.get("questions") if isinstance(found, dict) else None
    if not isinstance(entries, list) or not all(
            isinstance(e, dict) and isinstance(e.get("text"), str)
            and isinstance(e.get("scenario"), str) for e in entries):
        raise AskError(f"{path}: not a session of this run (each question must be {{text, "
                       "scenario}); delete it to start the session anew")
    return entries


def _study_seeds(study: str) -> tuple[str, ...]:
    """The seed names of the study that ran (its runner's ``SEEDS``)."""
    import importlib

    from xar_pipeline.run.registry import STUDIES

    module = STUDIES[study].runner.split(":")[0]
    return importlib.import_module(module).SEEDS


@contextmanager
def _one_at_a_time(run: Path, session: str) -> Iterator[None]:
    """Hold the session's lock: its questions are numbered and written by one answer at a
    time, whichever process asks (``xar ask`` beside ``xar serve``). Within, no write leaves
    ``run`` through a link (:func:`~xar_pipeline._files.confined_to`): the session's folder
    is made, and its lock opened (never emptied), through none."""
    with confined_to(run):
        lock = open_owned(run / ASK_FOLDER / session / LOCK_FILE, os.O_RDWR, LinkError)
        try:
            fcntl.flock(lock, fcntl.LOCK_EX)
            yield
        finally:
            os.close(lock)  # and the lock with it


def _caveat(policy: dict, where: str) -> str | None:
    """:func:`~xar_pipeline.scenario.pipeline.not_learned` of the run's ``policy`` record (a
    run of an older xar, without ``learned``, is taken for one whose agent learned)."""
    if typed(policy.get("learned", True), bool, f"{where}.learned", AskError):
        return None
    for key in ("success_rate", "learned_at"):
        typed(policy.get(key), (int, float), f"{where}.{key}", AskError)
    return not_learned(policy)


def _algorithm(policy: dict | None, where: Path) -> str:
    """The algorithm of the policy the run explained: the manifest's ``policy`` entry's,
    PPO where the run trained its own."""
    from xar_pipeline.agents.sb3 import ALGORITHMS

    if policy is None:
        return "ppo"
    found = typed(policy.get("algorithm", "ppo"), str, f"{where}: manifest.policy.algorithm",
                  AskError)
    return _checked(found, ALGORITHMS, f"{where}: manifest.policy.algorithm")


def _load_agent(world, run: Path, algorithm: str):
    """The run's policy, loaded as data."""
    path = run / "policy.zip"
    if not os.path.lexists(path):
        raise AskError(f"{path}: missing; a run folder without a policy has no robot to ask "
                       "(run the manifest first)")
    if not path.is_file() or not is_inside(path, run):
        raise AskError(f"{path}: not a plain file inside the run folder (a link out of it, "
                       "a folder, a FIFO); allowed: the policy.zip the run wrote")
    if algorithm == "ppo":
        from xar_pipeline.run.training import load_policy

        return load_policy(world, path)
    from xar_pipeline.agents.sb3 import PolicyZip, load_sb3

    try:
        return load_sb3(PolicyZip.read(path), algorithm, *world.spaces())
    except (ValueError, OSError) as exc:
        raise AskError(f"{path}: cannot load the run's {algorithm.upper()} policy ({exc})"
                       ) from None


def _checked(value: str, allowed, field: str) -> str:
    if value not in allowed:
        raise AskError(f"{field}: got {shown(value)}; allowed: {', '.join(allowed)}")
    return value


def _session_name(name: str) -> str:
    """``name`` if it may name the session's folder (an id: no ``/``, no ``..``)."""
    if not isinstance(name, str) or not re.fullmatch(FILE_NAME["pattern"], name):
        raise AskError(f"session: got {shown(name)}; allowed: {FILE_NAME['pattern_text']}")
    return name
