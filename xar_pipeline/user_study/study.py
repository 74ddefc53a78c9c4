"""A prepared study at run time: who is where, what a submitted page may hold, and the export.

Where a participant is comes from their stored answers alone (the first page of their
schedule not answered yet), so a server killed and started again, or a participant who
reloads, continues exactly where the answers say. A page is answered whole or not at all.

Every refusal is a :class:`Refused` with the HTTP status the server replies with:

=====  ==========================================================================
404    an unknown participant code
400    a tampered form: a scenario not in the participant's schedule, another
       condition than theirs, a page that does not exist
409    a page that is not the participant's current one (a stale tab), or one
       answered before with other values (answers are final)
410    a finished participant sending a new answer
422    a missing, repeated, unknown or out-of-range answer
=====  ==========================================================================

The same page sent again with the same values (a double submit, a replayed request) is
acknowledged and stores nothing.
"""

from __future__ import annotations

import csv
import io
import re
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Mapping, Sequence

from xar_pipeline._files import is_inside, read_bounded, read_json, write_atomic
from xar_pipeline.config import FILE_NAME
from xar_pipeline.errors import FileWriteError, StudyError, XarError, shown
from xar_pipeline.evaluation.analyze import RATING_MAX, RATING_MIN, cell_value, csv_line
from xar_pipeline.user_study.design import Visit
from xar_pipeline.user_study.questionnaire import (
    FORM_FIELDS,
    MAP_ITEM,
    Item,
    Questionnaire,
    load_questionnaire,
)
from xar_pipeline.user_study.store import AnswerStore, database_error

STUDY_FILE = "study.json"
SCHEDULE_COLUMNS = ("participant", "code", "order", "scenario", "condition")
PARTICIPANT_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}")
CODE = re.compile(r"[A-Za-z0-9]{4,64}")
MAX_STUDY_BYTES = 50_000_000
#: what a page shows of a scenario, each written by xar study
SCENARIO_FIELDS = ("situation", "robot", "queries", "true_map", "maps", "explanations")
MAX_SCHEDULE_BYTES = 50_000_000
MAX_TOKEN_BYTES = 4096
MEDIA = ("panels", "sentence", "both")


class Refused(XarError):
    """A participant's request that changes nothing, with the HTTP status to reply."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status


@dataclass(frozen=True)
class Participant:
    id: str
    code: str
    visits: tuple[Visit, ...]


@dataclass(frozen=True)
class Step:
    """One page a participant answers: the ``page``-th of the questionnaire, for the
    ``position``-th scenario of their schedule, with the items asked there."""

    position: int
    visit: Visit
    page: int
    items: tuple[Item, ...]

    def answered(self, answers: Mapping[tuple[str, str], str]) -> bool:
        return all((self.visit.scenario, item.id) in answers for item in self.items)


def is_study_folder(folder: str | Path) -> bool:
    """Whether ``folder`` holds a study (``xar serve`` tells studies from runs by it)."""
    return (Path(folder) / STUDY_FILE).is_file()


class Study:
    """The study in ``folder`` (written by ``xar study``), its answers opened or created."""

    def __init__(self, folder: str | Path, serving: bool = True):
        """``serving``: the server's (the answers are created where there are none yet);
        otherwise a reader's (``xar study export``: the answers must exist, nothing in them
        changes)."""
        self.folder = Path(folder).resolve()
        if not is_study_folder(self.folder):
            raise StudyError(f"{folder}: holds no {STUDY_FILE}, so no study; prepare one with "
                             "xar study RUN --out STUDY")
        self.name = self.folder.name
        spec = read_spec(self.folder)
        self.id, self.medium = spec["study_id"], spec["medium"]
        self.conditions = tuple(spec["conditions"])
        self.scenarios = {s["id"]: s for s in spec["scenarios"]}
        if not (self.folder / "questionnaire.yaml").is_file():
            raise StudyError(f"{self.folder}: has no questionnaire.yaml; restore it (xar study "
                             "writes the paper's questions into a new study)")
        self.questionnaire: Questionnaire = load_questionnaire(self.folder / "questionnaire.yaml")
        self.participants = read_schedule(self.folder / "schedule.csv", self.scenarios,
                                          self.conditions)
        self.by_code = {p.code.lower(): p for p in self.participants.values()}
        self.admin_token = read_token(self.folder / "admin_token")
        self._open_answers(serving)

    def _open_answers(self, serving: bool) -> None:
        """The answers (``answers.sqlite``), checked against the schedule."""
        database = self.folder / "answers.sqlite"
        if not serving and not database.is_file():
            raise StudyError(f"{self.folder}: no answers yet ({database.name} is made when the "
                             "study is first served: xar serve STUDY)")
        try:
            self.store = AnswerStore(database, self.id, self.questionnaire.fingerprint(),
                                     serving)
            self._check_stored()
        except sqlite3.DatabaseError as exc:  # a database of another schema
            raise database_error(database, exc) from None

    # -- what a participant sees ----------------------------------------------------------

    def map_ids(self, scenario: str) -> tuple[str, ...]:
        return tuple(m["id"] for m in self.scenarios[scenario]["maps"])

    def participant(self, code: str) -> Participant:
        found = self.by_code.get(code.lower()) if CODE.fullmatch(code) else None  # as typed
        if found is None:
            raise Refused(404, f"participant code {shown(code)} is not one of this study's; "
                               "check the link you were given")
        return found

    def asked(self, scenario: str, page: int, answers: Mapping[tuple[str, str], str]
              ) -> tuple[Item, ...]:
        """The items of ``page`` asked in ``scenario``: ``only_if_correct`` ones only of a
        participant whose question 1 answer there was the robot's map."""
        correct = answers.get((scenario, MAP_ITEM)) == self.scenarios[scenario]["true_map"]
        return tuple(item for item in self.questionnaire.pages[page].items
                     if correct or not item.only_if_correct)

    def steps(self, participant: Participant, answers: Mapping[tuple[str, str], str]
              ) -> Iterator[Step]:
        """Every page the participant answers, in order, given the answers so far."""
        for position, visit in enumerate(participant.visits):
            for page in range(len(self.questionnaire.pages)):
                items = self.asked(visit.scenario, page, answers)
                if items:
                    yield Step(position, visit, page, items)

    def current(self, participant: Participant, answers: Mapping[tuple[str, str], str]
                ) -> Step | None:
        """The first page not answered yet; None once the participant has finished."""
        return next((step for step in self.steps(participant, answers)
                     if not step.answered(answers)), None)

    def where(self, code: str) -> tuple[Participant, Step | None]:
        participant = self.participant(code)
        return participant, self.current(participant, self.store.answers_of(participant.id))

    # -- a submitted page -----------------------------------------------------------------

    def submit(self, code: str, form: Mapping[str, Sequence[str]]) -> bool:
        """Store one page's answers; True if stored, False if the same answers were stored
        before (a replay). A :class:`Refused` changes nothing."""
        participant = self.participant(code)
        scenario, condition, page = (_one(form, name) for name in FORM_FIELDS)
        visit = next((v for v in participant.visits if v.scenario == scenario), None)
        if visit is None:
            raise Refused(400, f"scenario {shown(scenario)} is not in participant "
                               f"{participant.id}'s schedule")
        if condition != visit.condition:
            raise Refused(400, f"condition {shown(condition)}: participant {participant.id} "
                               f"sees scenario {scenario} under another condition")
        pages = len(self.questionnaire.pages)
        if not (re.fullmatch(r"[0-9]{1,4}", page) and int(page) < pages):
            raise Refused(400, f"page {shown(page)}: allowed: 0 to {pages - 1}")
        page_number = int(page)
        try:
            with self.store.writing() as db:  # where they are is read under the write lock
                return self._store_page(db, participant, visit, page_number, form)
        except sqlite3.OperationalError as exc:  # a full disk, a lock held too long
            raise Refused(503, f"your answers were not saved ({' '.join(str(exc).split())}); "
                               "please try again in a moment") from None

    def _store_page(self, db, participant: Participant, visit: Visit, page: int,
                    form: Mapping[str, Sequence[str]]) -> bool:
        """:meth:`submit` inside its transaction."""
        answers = self.store.answers_of(participant.id, db)
        sent = Step(participant.visits.index(visit), visit, page,
                    self.asked(visit.scenario, page, answers))
        answered = bool(sent.items) and sent.answered(answers)
        if answered:
            given = {name: values for name, values in form.items() if name not in FORM_FIELDS}
            if given == {item.id: [answers[visit.scenario, item.id]] for item in sent.items}:
                return False  # a replay: acknowledged, nothing stored
        current = self.current(participant, answers)
        if current is None:
            raise Refused(410, f"participant {participant.id} has finished the study; nothing "
                               "more is stored")
        if answered:
            raise Refused(409, "this page was saved before with other answers, and answers "
                               "are final")
        if current != sent:
            raise Refused(409, "this is not the page you are on (an older tab?)")
        values = self._checked_values(form, sent.items, visit.scenario)
        self.store.insert(db, [(participant.id, visit.scenario, item.id, visit.condition,
                                values[item.id]) for item in sent.items])
        return True

    def _checked_values(self, form: Mapping[str, Sequence[str]], items: Sequence[Item],
                        scenario: str) -> dict[str, str]:
        expected = {item.id for item in items}
        for name in form:
            if name not in expected and name not in FORM_FIELDS:
                raise Refused(422, f"{shown(name)}: not a question of this page; allowed: "
                                   f"{', '.join(sorted(expected))}")
        values = {}
        for item in items:
            if item.id not in form:
                raise Refused(422, f"{item.id}: not answered; every question of the page needs "
                                   "an answer")
            value = _one(form, item.id)
            allowed = item.allowed(self.map_ids(scenario))
            if value not in allowed:
                shown_allowed = (f"{RATING_MIN} to {RATING_MAX}" if item.kind == "rating"
                                 else ", ".join(allowed))
                raise Refused(422, f"{item.id}: got {shown(value)}; allowed: {shown_allowed}")
            values[item.id] = value
        return values

    # -- the experimenter's view ----------------------------------------------------------

    def progress(self) -> list[dict]:
        """Per participant, in schedule order: pages answered of pages to answer, and when
        they last answered."""
        by_participant, last = self.store.by_participant(), self.store.last_answered()
        rows = []
        for p in self.participants.values():
            answers = by_participant.get(p.id, {})
            steps = list(self.steps(p, answers))
            done = sum(step.answered(answers) for step in steps)
            rows.append({"participant": p.id, "code": p.code, "answered": done,
                         "pages": len(steps), "finished": done == len(steps),
                         "last_answer": last.get(p.id)})
        return rows

    def seen_counts(self) -> dict[str, dict[str, int]]:
        """``{scenario: {condition: how many answered its question 1}}``: the balance the
        schedule planned, as far as the study has got."""
        counts = {s: {c: 0 for c in self.conditions} for s in self.scenarios}
        for _, scenario, item, condition, _, _ in self.store.all_answers():
            if item == MAP_ITEM:
                counts[scenario][condition] += 1
        return counts

    def export(self, path: str | Path | None = None) -> tuple[Path, int, int]:
        """Write the answers file ``xar analyze`` reads (default ``STUDY/answers.csv``): a row
        per participant and scenario whose question 1 is answered, ratings empty where not
        asked or not answered yet; a cell a spreadsheet would run is written inert
        (:func:`~xar_pipeline.evaluation.analyze.csv_line`). Returns the path, the number of
        rows and how many of them are of a scenario still in progress (some of its pages not
        answered yet)."""
        ratings = [item.id for item in self.questionnaire.items if item.kind == "rating"]
        by_participant = self.store.by_participant()
        lines = [csv_line(["participant", "condition", "scenario", "true_map", "q1_answer",
                           *ratings])]
        rows = in_progress = 0
        for p in self.participants.values():
            answers = by_participant.get(p.id, {})
            unfinished = {step.visit.scenario for step in self.steps(p, answers)
                          if not step.answered(answers)}
            for visit in p.visits:
                if (visit.scenario, MAP_ITEM) not in answers:
                    continue
                lines.append(csv_line([p.id, visit.condition, visit.scenario,
                                       self.scenarios[visit.scenario]["true_map"],
                                       answers[visit.scenario, MAP_ITEM],
                                       *(answers.get((visit.scenario, r), "")
                                         for r in ratings)]))
                rows += 1
                in_progress += visit.scenario in unfinished
        target = Path(path) if path is not None else self.folder / "answers.csv"
        try:
            write_atomic(target, lambda tmp: tmp.write_text("".join(lines), encoding="utf-8"))
        except FileWriteError as exc:  # a full disk, a read-only folder, a file for a folder
            raise StudyError(f"--out: {exc}") from None
        return target, rows, in_progress

    def _check_stored(self) -> None:
        """Every stored answer belongs to a visit of the schedule (an edited schedule that
        moved a participant's answered scenario to another condition is refused)."""
        for participant, scenario, item, condition, _, _ in self.store.all_answers():
            p = self.participants.get(participant)
            if p is None or Visit(scenario, condition) not in p.visits:
                raise StudyError(f"{self.folder / 'schedule.csv'}: participant {participant} "
                                 f"answered scenario {scenario} under condition {condition}, "
                                 "which the schedule no longer says; restore the schedule")


def file_name(value: object, what: str, where: str) -> str:
    """``value`` if it is a name by the id rule (:data:`~xar_pipeline.config.FILE_NAME`: it
    names files and folders of the study, and is part of its pages), else a
    :class:`StudyError` of one line naming ``where`` and ``what``."""
    if not isinstance(value, str) or not re.fullmatch(FILE_NAME["pattern"], value):
        raise StudyError(f"{where}: {what} {shown(value)}; allowed: "
                         f"{FILE_NAME['pattern_text']}")
    return value


def read_spec(folder: Path) -> dict:
    """``folder/study.json``, checked: its conditions and scenario ids are names by the id
    rule, the medium one of :data:`MEDIA`, every scenario has what a page shows, and every
    image is a PNG file of ``images/`` (no link out of it); a :class:`StudyError` names what
    is not."""
    path = folder / STUDY_FILE
    spec = read_json(path, MAX_STUDY_BYTES, StudyError, "study file",
                     "a study.json xar study wrote", inside=folder)
    try:
        names = [*spec["conditions"], *(s["id"] for s in spec["scenarios"])]
        medium, study_id = spec["medium"], spec["study_id"]
    except (KeyError, TypeError) as exc:
        names, missing = [], [repr(exc)]
    else:
        for name in names:
            file_name(name, "condition or scenario id", str(path))
        missing = [f"{s['id']}: {field}" for s in spec["scenarios"]
                   for field in SCENARIO_FIELDS if field not in s]
    if missing:
        raise StudyError(f"{path}: not a study file xar study wrote (missing {missing[0]}); "
                         "prepare the study again")
    if medium not in MEDIA or not isinstance(study_id, str):
        raise StudyError(f"{path}: medium {shown(medium)}, study_id {shown(study_id)}; "
                         f"allowed: a medium of {', '.join(MEDIA)}, an id of text")
    if not (folder / "images").is_dir():
        raise StudyError(f"{folder}: has no images/ folder (the pictures its pages show); "
                         "prepare the study again")
    for scenario in spec["scenarios"]:
        _check_scenario(folder, path, scenario, spec["conditions"])
    return spec


def _check_scenario(folder: Path, path: Path, scenario: dict, conditions: Sequence[str]
                    ) -> None:
    """One scenario of ``study.json``: its maps named by the id rule, the true one among them,
    and every image it shows a PNG of the study's ``images/``."""
    where = f"{path}: scenario {scenario['id']}"
    try:
        maps = {file_name(m["id"], "map", where): m["image"] for m in scenario["maps"]}
        images = [scenario["situation"], *maps.values(), *(
            panel for c in conditions for panel in scenario["explanations"][c]["panels"])]
        texts = [*scenario["queries"], scenario["robot"]["next_action"],
                 *(scenario["explanations"][c]["text"] for c in conditions)]
    except (KeyError, TypeError) as exc:
        raise StudyError(f"{where}: not as xar study writes it ({exc!r}); prepare the study "
                         "again") from None
    if scenario["true_map"] not in maps or not all(isinstance(t, str) for t in texts):
        raise StudyError(f"{where}: true_map {shown(scenario['true_map'])}; allowed: one of "
                         f"its maps ({', '.join(maps)}), and every sentence a text")
    for image in images:
        _check_image(folder, where, image)


#: an image of a study, as prepare writes it: images/SCENARIO/NAME.png
_IMAGE = re.compile(r"images/(?:[A-Za-z0-9_][A-Za-z0-9_.-]{0,127}/)*[A-Za-z0-9_][A-Za-z0-9_.-]"
                    r"{0,127}\.png")


def _check_image(folder: Path, where: str, image: object) -> None:
    """``image`` is the path of a PNG file of the study's ``images/``, no link leading out."""
    allowed = "a PNG file under the study's images/ (images/SCENARIO/NAME.png)"
    if not isinstance(image, str) or not _IMAGE.fullmatch(image):
        raise StudyError(f"{where}: image {shown(image)}; allowed: {allowed}")
    if not is_inside(folder / image, folder / "images"):
        raise StudyError(f"{where}: image {shown(image)} leads out of {folder / 'images'} (a "
                         f"link); allowed: {allowed}")
    if not (folder / image).is_file():
        raise StudyError(f"{where}: image {shown(image)}: no such file (or not a file); "
                         "prepare the study again")


def read_token(path: Path) -> str:
    """The admin page's password in ``path`` (``STUDY/admin_token``): at least 16 characters."""
    data = read_bounded(path, MAX_TOKEN_BYTES, StudyError, "admin token file",
                        "a file of the admin password (at least 16 characters)")
    try:
        token = data.decode("utf-8").strip()
    except UnicodeDecodeError:
        raise StudyError(f"{path}: not UTF-8 text; write a password of at least 16 "
                         "characters into it") from None
    if len(token) < 16:
        raise StudyError(f"{path}: the admin password is shorter than 16 characters; write a "
                         "longer one into it")
    return token


def _one(form: Mapping[str, Sequence[str]], name: str) -> str:
    values = form.get(name)
    if not values:
        raise Refused(422 if name not in FORM_FIELDS else 400,
                      f"{name}: missing from the form; reload the page")
    if len(values) > 1:
        raise Refused(422, f"{name}: sent {len(values)} times; allowed: one answer")
    return values[0]


def read_schedule(path: Path, scenarios: Mapping[str, dict], conditions: Sequence[str]
                  ) -> dict[str, Participant]:
    """The participants of ``schedule.csv``, by id, each with their visits in order; a
    :class:`StudyError` names the row and column of anything wrong."""
    data = read_bounded(path, MAX_SCHEDULE_BYTES, StudyError, "schedule", "a schedule.csv")
    try:
        rows = list(csv.reader(io.StringIO(data.decode("utf-8-sig"), newline=""), strict=True))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise StudyError(f"{path}: not a UTF-8 CSV file ({exc}); write it as xar study does")
    if not rows or tuple(c.strip() for c in rows[0]) != SCHEDULE_COLUMNS:
        raise StudyError(f"{path}: header: allowed: {', '.join(SCHEDULE_COLUMNS)}")
    visits: dict[str, list[tuple[int, Visit]]] = {}
    codes: dict[str, str] = {}          # code -> participant
    own_codes: dict[str, set[str]] = {}  # participant -> codes
    for line, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(SCHEDULE_COLUMNS):
            raise StudyError(f"{path}: row {line}: {len(row)} cells; allowed: "
                             f"{len(SCHEDULE_COLUMNS)} ({', '.join(SCHEDULE_COLUMNS)})")
        participant, code, order, scenario, condition = map(cell_value, row)
        where = f"{path}: row {line}"
        if not PARTICIPANT_ID.fullmatch(participant):
            raise StudyError(f"{where}: participant {shown(participant)}; allowed: letters, "
                             "digits, _ and -")
        if not CODE.fullmatch(code):
            raise StudyError(f"{where}: code {shown(code)}; allowed: 4 to 64 letters and "
                             "digits")
        if codes.setdefault(code, participant) != participant:
            raise StudyError(f"{where}: code {code} is also participant {codes[code]}'s; "
                             "each participant needs their own")
        own_codes.setdefault(participant, set()).add(code)
        if scenario not in scenarios:
            raise StudyError(f"{where}: scenario {shown(scenario)}; allowed: "
                             f"{', '.join(scenarios)}")
        if condition not in conditions:
            raise StudyError(f"{where}: condition {shown(condition)}; allowed: "
                             f"{', '.join(conditions)}")
        if not re.fullmatch(r"[0-9]{1,6}", order):
            raise StudyError(f"{where}: order {shown(order)}; allowed: 1, 2, 3, ...")
        seen = visits.setdefault(participant, [])
        if any(v.scenario == scenario for _, v in seen):
            raise StudyError(f"{where}: participant {participant} sees scenario {scenario} "
                             "twice; allowed: each scenario once")
        seen.append((int(order), Visit(scenario, condition)))
    participants = {}
    for participant, numbered in visits.items():
        numbered.sort(key=lambda pair: pair[0])
        if [n for n, _ in numbered] != list(range(1, len(numbered) + 1)):
            raise StudyError(f"{path}: participant {participant}: orders "
                             f"{[n for n, _ in numbered]}; allowed: 1, 2, ... each once")
        own = sorted(own_codes[participant])
        if len(own) != 1:
            raise StudyError(f"{path}: participant {participant} has {len(own)} codes "
                             f"({', '.join(own)}); allowed: one")
        participants[participant] = Participant(participant, own[0],
                                                tuple(v for _, v in numbered))
    if not participants:
        raise StudyError(f"{path}: no participants; prepare the study again")
    return participants
