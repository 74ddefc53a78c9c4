"""The study's answers in SQLite (``STUDY/answers.sqlite``): one row per answer.

The primary key is (participant, scenario, item), so an answer is stored once: a page sent
twice (a double click, a browser's resubmit, a client retrying after the server died before it
replied) finds its rows already there and changes nothing. WAL mode with ``synchronous=FULL``:
an answer is on disk when its page is acknowledged, so a server killed at any moment loses
nothing it said it stored, and the next one (or ``xar study export``) reads it. Each page is
written in one ``BEGIN IMMEDIATE`` transaction: where the participant is, and what they sent,
are checked under the write lock, so two copies of one page racing each other store it once.
"""

from __future__ import annotations

import sqlite3
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from xar_pipeline.errors import StudyError

SCHEMA = """
CREATE TABLE IF NOT EXISTS study (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS answers (
    participant TEXT NOT NULL,
    scenario TEXT NOT NULL,
    item TEXT NOT NULL,
    condition TEXT NOT NULL,
    value TEXT NOT NULL,
    answered_at REAL NOT NULL,
    PRIMARY KEY (participant, scenario, item)
) WITHOUT ROWID;
"""
#: how long a writer waits for another's lock before it gives up (a page's write takes ~1 ms)
BUSY_TIMEOUT_MS = 30_000


Answer = tuple[str, str, str, str, str]  # participant, scenario, item, condition, value


def database_error(path: Path, exc: sqlite3.DatabaseError) -> StudyError:
    """What is wrong with the answers database, in one line, and what to do."""
    reason = " ".join(str(exc).split())
    if "not a database" in reason or "malformed" in reason or "no such" in reason:
        return StudyError(f"{path}: not an answers database xar can read ({reason}); move it "
                          "away to start the study's answers afresh")
    return StudyError(f"{path}: cannot be opened for writing ({reason}); SQLite needs the "
                      "study folder writable (for answers.sqlite-wal and -shm beside it): copy "
                      "the whole folder somewhere writable")


class AnswerStore:
    """The answers of one study. Thread-safe: each thread has its own connection."""

    def __init__(self, path: Path, study_id: str, questionnaire: str, serving: bool = True):
        """Open (``serving``: create) the answers of study ``study_id``. ``questionnaire`` is
        the questions' fingerprint: one that differs from the answers' is refused; before the
        first answer a server takes it as the study's (an edit then is allowed), a reader
        (``xar study export``) never changes it. Raises :class:`StudyError`."""
        self.path = Path(path)
        self._local = threading.local()
        self._lock = threading.Lock()
        try:
            self._connection().executescript(SCHEMA)
            with self.writing() as db:  # read, check and update in one transaction
                for key, value in (("study_id", study_id), ("questionnaire", questionnaire)):
                    db.execute("INSERT OR IGNORE INTO study VALUES (?, ?)", (key, value))
                stored = dict(db.execute("SELECT key, value FROM study"))
                answered = db.execute("SELECT EXISTS (SELECT 1 FROM answers)").fetchone()[0]
                if (serving and not answered and stored["study_id"] == study_id
                        and stored["questionnaire"] != questionnaire):
                    db.execute("UPDATE study SET value = ? WHERE key = 'questionnaire'",
                               (questionnaire,))
                    stored["questionnaire"] = questionnaire
            # answers still in answers.sqlite-wal (a killed server's) into the file itself
            self._connection().execute("PRAGMA wal_checkpoint(TRUNCATE)")
        except sqlite3.DatabaseError as exc:
            raise database_error(self.path, exc) from None
        if stored["study_id"] != study_id:
            raise StudyError(f"{self.path}: holds the answers of another study (id "
                             f"{stored['study_id']}, this one is {study_id}); move it away "
                             "or serve the study it belongs to")
        if stored["questionnaire"] != questionnaire and answered:
            raise StudyError(f"{self.path}: its answers were given to other questions "
                             "(questionnaire.yaml's pages or items changed since the study "
                             "started); restore the questionnaire, or prepare a new study")

    def _connection(self) -> sqlite3.Connection:
        db = getattr(self._local, "db", None)
        if db is None:
            db = sqlite3.connect(self.path, isolation_level=None, timeout=BUSY_TIMEOUT_MS / 1000)
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("PRAGMA synchronous=FULL")
            self._local.db = db
        return db

    @contextmanager
    def writing(self) -> Iterator[sqlite3.Connection]:
        """The thread's connection in a write transaction (``BEGIN IMMEDIATE``: it holds the
        database's write lock from the start), committed on leaving the block, or rolled back
        if the block raises. The threads of one server queue on a lock of their own first:
        SQLite's busy handler polls with sleeps of up to 100 ms, a queue wakes the next
        writer at once."""
        db = self._connection()
        with self._lock:
            db.execute("BEGIN IMMEDIATE")
            try:
                yield db
            except BaseException:
                db.execute("ROLLBACK")
                raise
            db.execute("COMMIT")

    def answers_of(self, participant: str, db: sqlite3.Connection | None = None
                   ) -> dict[tuple[str, str], str]:
        """``{(scenario, item): value}`` of one participant."""
        rows = (db or self._connection()).execute(
            "SELECT scenario, item, value FROM answers WHERE participant = ?", (participant,))
        return {(scenario, item): value for scenario, item, value in rows}

    def insert(self, db: sqlite3.Connection, answers: list[Answer]) -> None:
        """Add answers inside the caller's transaction (none of them stored yet)."""
        now = time.time()
        db.executemany("INSERT INTO answers VALUES (?, ?, ?, ?, ?, ?)",
                       [(*answer, now) for answer in answers])

    def by_participant(self) -> dict[str, dict[tuple[str, str], str]]:
        """Every participant's answers, ``{participant: {(scenario, item): value}}``, as
        :meth:`answers_of` gives one participant's."""
        grouped: dict[str, dict[tuple[str, str], str]] = {}
        for participant, scenario, item, _, value, _ in self.all_answers():
            grouped.setdefault(participant, {})[scenario, item] = value
        return grouped

    def last_answered(self) -> dict[str, float]:
        """When each participant last answered (seconds since the epoch)."""
        return dict(self._connection().execute(
            "SELECT participant, MAX(answered_at) FROM answers GROUP BY participant"))

    def all_answers(self) -> list[tuple[str, str, str, str, str, float]]:
        """Every answer: participant, scenario, item, condition, value, time."""
        return list(self._connection().execute(
            "SELECT participant, scenario, item, condition, value, answered_at FROM answers"))
