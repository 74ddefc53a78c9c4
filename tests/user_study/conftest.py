"""Prepared user studies for the user-study tests, and helpers that read and answer a page as
a browser would.

The studies are prepared once per session from ``tiny_run`` (tests/conftest.py) into templates;
every test gets its own copy (``study`` / ``two_study``), so its answers start empty
(``answers.sqlite`` is created when a :class:`Study` first opens the folder).
"""

from __future__ import annotations

import csv
import json
import shutil
import sqlite3
from html import unescape
from html.parser import HTMLParser
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from xar_pipeline.ask.server import create_app
from xar_pipeline.user_study.prepare import prepare_study

PARTICIPANTS = 6  # the tiny run's six conditions, each seen once per scenario
CONDITIONS = ["wmimp", "imp", "compwm", "incompwm", "random", "all"]
RATING_IDS = ["q2", "q3", "q4", *(f"likability.{n}" for n in range(1, 6))]
PAGE_ITEMS = [["q1"], ["q2", "q3", "q4"], [f"likability.{n}" for n in range(1, 6)]]


# -- the studies --------------------------------------------------------------------------


@pytest.fixture(scope="session")
def study_template(tiny_run, tmp_path_factory) -> Path:
    """A study of the tiny run (one scenario ``a``), six participants; never written to."""
    return prepare_study(tiny_run, tmp_path_factory.mktemp("study-template") / "st",
                         participants=PARTICIPANTS, seed=0)


@pytest.fixture(scope="session")
def two_run(tiny_run, tmp_path_factory) -> Path:
    """A run folder like the tiny run but with two scenarios, ``a`` and ``b`` (``b`` a copy
    of ``a``): only its results.json and panels, all a study is prepared from."""
    root = tmp_path_factory.mktemp("two-run") / "two"
    root.mkdir()
    shutil.copytree(tiny_run / "panels", root / "panels")
    results = json.loads((tiny_run / "results.json").read_text(encoding="utf-8"))
    (first,) = results["scenarios"]
    results["scenarios"] = [first, {**first, "id": "b"}]
    (root / "results.json").write_text(json.dumps(results), encoding="utf-8")
    return root


@pytest.fixture(scope="session")
def two_template(two_run, tmp_path_factory) -> Path:
    """A study of ``two_run``: two scenarios, six participants (latin-square)."""
    return prepare_study(two_run, tmp_path_factory.mktemp("two-template") / "two",
                         participants=PARTICIPANTS, seed=0)


@pytest.fixture
def study(study_template, tmp_path) -> Path:
    """This test's own copy of the one-scenario study, no answers yet."""
    return Path(shutil.copytree(study_template, tmp_path / "st"))


@pytest.fixture
def two_study(two_template, tmp_path) -> Path:
    """This test's own copy of the two-scenario study, no answers yet."""
    return Path(shutil.copytree(two_template, tmp_path / "two"))


@pytest.fixture
def client(study) -> TestClient:
    """The app serving ``study``; redirects are not followed (a POST's reply is a 303)."""
    return TestClient(create_app([study]), follow_redirects=False)


# -- reading a study folder -----------------------------------------------------------------


def schedule_rows(folder: Path) -> list[dict[str, str]]:
    with open(folder / "schedule.csv", encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


def codes(folder: Path) -> dict[str, str]:
    """participant -> code, from schedule.csv."""
    return {row["participant"]: row["code"] for row in schedule_rows(folder)}


def visits(folder: Path, participant: str) -> list[tuple[str, str]]:
    """The participant's (scenario, condition) in the order they see them."""
    rows = [r for r in schedule_rows(folder) if r["participant"] == participant]
    return [(r["scenario"], r["condition"]) for r in sorted(rows, key=lambda r: int(r["order"]))]


def spec(folder: Path) -> dict:
    return json.loads((folder / "study.json").read_text(encoding="utf-8"))


def true_map(folder: Path, scenario: str = "a") -> str:
    return next(s for s in spec(folder)["scenarios"] if s["id"] == scenario)["true_map"]


def wrong_map(folder: Path, scenario: str = "a") -> str:
    """A map of the scenario's question 1 that is not the robot's."""
    entry = next(s for s in spec(folder)["scenarios"] if s["id"] == scenario)
    return next(m["id"] for m in entry["maps"] if m["id"] != entry["true_map"])


def stored(folder: Path) -> list[tuple]:
    """Every row of answers.sqlite, sorted (read with sqlite3 itself, not the store)."""
    path = folder / "answers.sqlite"
    if not path.exists():
        return []
    db = sqlite3.connect(path)
    try:
        return sorted(db.execute("SELECT participant, scenario, item, condition, value, "
                                 "answered_at FROM answers"))
    finally:
        db.close()


# -- reading and answering a page -----------------------------------------------------------


class _FormParser(HTMLParser):
    def __init__(self):
        super().__init__()
        self.hidden: dict[str, str] = {}
        self.radios: dict[str, list[str]] = {}
        self.errors: list[str] = []
        self._in_error = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "input" and a.get("type") == "hidden":
            self.hidden[a["name"]] = a["value"]
        elif tag == "input" and a.get("type") == "radio":
            self.radios.setdefault(a["name"], []).append(a["value"])
        elif tag == "p" and "error" in (a.get("class") or "").split():
            self._in_error = True
            self.errors.append("")

    def handle_endtag(self, tag):
        if tag == "p":
            self._in_error = False

    def handle_data(self, data):
        if self._in_error:
            self.errors[-1] += data


def read_form(html: str) -> tuple[dict[str, str], dict[str, list[str]]]:
    """A page's form: its hidden fields (name -> value) and its radio groups (name -> values
    in page order)."""
    parser = _FormParser()
    parser.feed(html)
    return parser.hidden, parser.radios


def error_message(reply) -> str:
    """The one-line message of a refused request's page (or the JSON ``error`` of a request
    the app's middleware refused)."""
    if reply.headers.get("content-type", "").startswith("application/json"):
        message = reply.json()["error"]
    else:
        parser = _FormParser()
        parser.feed(reply.text)
        assert len(parser.errors) == 1, reply.text
        message = unescape(parser.errors[0])
    assert message.strip() and "\n" not in message and "Traceback" not in message, message
    return message


def page_url(folder: Path, code: str) -> str:
    return f"/studies/{folder.name}/p/{code}"


def filled(hidden: dict[str, str], radios: dict[str, list[str]], q1: str | None = None,
           rating: str = "4") -> dict[str, str]:
    """The form a participant sends: the hidden fields, ``q1`` (default: the first map
    shown) and every rating ``rating``."""
    form = dict(hidden)
    for name, values in radios.items():
        if name == "q1":
            form[name] = q1 if q1 is not None else values[0]
        else:
            assert values == [str(v) for v in range(1, 8)], (name, values)
            form[name] = rating
    return form


def answer_page(client: TestClient, folder: Path, code: str, q1: str | None = None,
                rating: str = "4") -> dict[str, str]:
    """GET the participant's page, fill it in (see :func:`filled`) and POST it; asserts the
    303 back to the page. Returns the form sent."""
    url = page_url(folder, code)
    page = client.get(url)
    assert page.status_code == 200, page.text
    form = filled(*read_form(page.text), q1=q1, rating=rating)
    reply = client.post(url, data=form)
    assert reply.status_code == 303, reply.text
    assert reply.headers["location"] == url
    return form


def answer_all(client: TestClient, folder: Path, code: str, q1: str | None = None,
               rating: str = "4") -> int:
    """Answer every page until the participant has finished; returns the pages answered."""
    pages = 0
    while client.get(page_url(folder, code)).status_code == 200:
        answer_page(client, folder, code, q1=q1, rating=rating)
        pages += 1
        assert pages < 100
    return pages


def study_form(scenario: str, condition: str, page: int | str, **answers: str
               ) -> dict[str, list[str]]:
    """A form as ``Study.submit`` takes it (parse_qs's dict of lists); ``likability_1=...``
    stands for ``likability.1``."""
    form = {"scenario": [scenario], "condition": [condition], "page": [str(page)]}
    for name, value in answers.items():
        form[name.replace("_", ".")] = [value]
    return form
