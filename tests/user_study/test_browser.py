"""The user study in a real browser: Debian's Chromium, headless, driven by Playwright against
`xar serve`'s app on loopback (uvicorn), as tests/ask/test_browser.py drives the ask page.

A scripted participant opens their link and answers every page by clicking (the map of
question 1, the seven-point scales, "Next"); every picture must load, the sentence must be
on the page, the browser must refuse a page with a question left out (HTML ``required``), and
"Back" and reloads must not store anything twice. Then six participants, one per condition,
take part; ``xar study export`` and ``xar analyze`` must give Table 1 the answers they chose.
"""

import csv
import json
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from xar_pipeline.ask.server import create_app, running
from xar_pipeline.user_study.server import admin_login_path
from xar_pipeline.evaluation.analyze import analyze_answers, read_answers
from xar_pipeline.user_study.prepare import prepare_study

pytestmark = pytest.mark.slow  # drives Chromium, against a trained run

PARTICIPANTS = 6  # the tiny run has six conditions and one scenario: one visit each
#: the one console error a finished participant's browser logs: Chromium reports any 4xx main
#: document, and the thank-you page is a 410 (Gone)
GONE = "the server responded with a status of 410"
ALL_IMAGES_LOADED = "[...document.images].every(i => i.complete)"
RADIO_GROUPS = "els => [...new Set(els.map(e => e.name))]"


def new_study(tiny_run, folder: Path) -> tuple[Path, dict, list[dict]]:
    """A study of the tiny run (medium both), its study.json and its schedule's rows."""
    prepare_study(tiny_run, folder, participants=PARTICIPANTS)
    spec = json.loads((folder / "study.json").read_text(encoding="utf-8"))
    with open(folder / "schedule.csv", encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    assert spec["medium"] == "both"
    return folder, spec, rows


def stored(folder: Path, participant: str) -> dict[tuple[str, str], str]:
    """What the study's database holds for one participant (read-only, beside the server)."""
    db = sqlite3.connect(f"file:{folder / 'answers.sqlite'}?mode=ro", uri=True)
    try:
        rows = db.execute("SELECT scenario, item, value FROM answers WHERE participant = ?",
                          (participant,)).fetchall()
    finally:
        db.close()
    assert len(rows) == len({(s, i) for s, i, _ in rows})
    return {(s, i): v for s, i, v in rows}


class Participant:
    """One person's browser tab on their link, and the errors it raised."""

    def __init__(self, browser, url: str, code: str):
        self.context = browser.new_context(viewport={"width": 1100, "height": 900})
        self.page = self.context.new_page()
        self.page_errors: list[str] = []
        self.console_errors: list[str] = []
        self.posts: list[str] = []
        self.page.on("pageerror", lambda exc: self.page_errors.append(str(exc)))
        self.page.on("console", lambda m: m.type == "error" and self.console_errors.append(
            f"{m.text} ({self.page.url})"))
        self.page.on("request", lambda r: r.method == "POST" and self.posts.append(r.url))
        self.link = f"{url}/p/{code}"

    def where(self) -> str:
        return self.page.inner_text("header .where")

    def groups(self) -> list[str]:
        return self.page.eval_on_selector_all("form input[type=radio]", RADIO_GROUPS)

    def hidden(self, name: str) -> str:
        return self.page.get_attribute(f"form input[type=hidden][name='{name}']", "value")

    def next(self) -> int:
        """Click Next; the status of the page the browser lands on (after the 303)."""
        before = len(self.posts)
        with self.page.expect_navigation() as navigation:
            self.page.get_by_role("button", name="Next").click()
        assert len(self.posts) == before + 1
        return navigation.value.status

    def close(self) -> None:
        self.context.close()


def check_page(tab: Participant, spec: dict, visit: dict) -> None:
    """Every picture loaded; the situation, the condition's panels and sentence shown; the
    form is the one of the participant's scenario and condition."""
    page = tab.page
    scenario = next(s for s in spec["scenarios"] if s["id"] == visit["scenario"])
    explanation = scenario["explanations"][visit["condition"]]
    page.wait_for_function(ALL_IMAGES_LOADED)
    widths = page.eval_on_selector_all("img", "images => images.map(i => [i.src, "
                                                 "i.naturalWidth])")
    assert widths and all(width > 0 for _, width in widths), widths
    expected = 1 + len(explanation["panels"]) + (len(scenario["maps"]) if "q1" in tab.groups()
                                                 else 0)
    assert len(widths) == expected, widths
    assert page.locator(".situation img").is_visible()
    assert page.locator(".panels img").count() == len(explanation["panels"])
    for n in range(len(explanation["panels"])):
        assert page.locator(".panels img").nth(n).bounding_box()["width"] > 0
    sentence = page.locator("blockquote.sentence")
    assert sentence.is_visible() and sentence.inner_text().strip() == explanation["text"]
    assert scenario["robot"]["next_action"] in page.inner_text(".situation")
    for query in scenario["queries"]:
        assert query in page.inner_text(".situation")
    assert (tab.hidden("scenario"), tab.hidden("condition")) == (visit["scenario"],
                                                                  visit["condition"])


def answer_q1(tab: Participant, scenario: dict, choice: str) -> str:
    """Click question 1's radio: the robot's map (``true``), another (``wrong``) or "I don't
    know"; returns the value chosen."""
    true_map = scenario["true_map"]
    value = {"true": true_map, "dont_know": "dont_know",
             "wrong": next((m["id"] for m in scenario["maps"] if m["id"] != true_map), None)
             }[choice]
    maps = tab.page.locator("form input[name=q1]")
    assert sorted(maps.evaluate_all("els => els.map(e => e.value)")) == sorted(
        [m["id"] for m in scenario["maps"]] + ["dont_know"])
    radio = tab.page.locator(f"form input[name=q1][value='{value}']")
    radio.click()
    assert radio.is_checked()
    return value


def answer_ratings(tab: Participant, value_of, leave_out: str | None = None) -> dict[str, str]:
    """Click a point of every scale on the page (but ``leave_out``'s); returns the values."""
    chosen = {}
    for name in tab.groups():
        if name == leave_out:
            continue
        value = str(value_of(name))
        radio = tab.page.locator(f"form input[name='{name}'][value='{value}']")
        radio.click()
        assert radio.is_checked()
        chosen[name] = value
    return chosen


def take_part(tab: Participant, folder: Path, spec: dict, visits: list[dict], choice: str,
              value_of, extra_checks: bool = False) -> dict[tuple[str, str], str]:
    """Answer every page of the participant's schedule by clicking; returns what they chose.
    After each page the database holds exactly the answers given so far."""
    participant = visits[0]["participant"]
    response = tab.page.goto(tab.link)
    assert response.status == 200
    given: dict[tuple[str, str], str] = {}
    status, pages = 200, 0
    while status == 200:
        pages += 1
        assert pages <= 3 * len(visits), "more pages than the questionnaire has"
        visit = next(v for v in visits if v["scenario"] == tab.hidden("scenario"))
        scenario = next(s for s in spec["scenarios"] if s["id"] == visit["scenario"])
        check_page(tab, spec, visit)
        groups = tab.groups()
        if "q1" in groups:
            assert groups == ["q1"]
            if extra_checks:  # Next with nothing chosen: the browser keeps the page
                where = tab.where()
                posts = len(tab.posts)
                tab.page.get_by_role("button", name="Next").click()
                assert tab.page.locator("form input[name=q1]").first.evaluate(
                    "e => e.validity.valueMissing")
                assert tab.where() == where and len(tab.posts) == posts
                assert stored(folder, participant) == given
            given[visit["scenario"], "q1"] = answer_q1(tab, scenario, choice)
        else:
            correct = given[visit["scenario"], "q1"] == scenario["true_map"]
            if "q3" in groups:  # the explanation's page: question 2 only after a right map
                assert ("q2" in groups) == correct, groups
            if extra_checks and len(groups) > 1:  # one scale left out: the page stays
                where, posts = tab.where(), len(tab.posts)
                answer_ratings(tab, value_of, leave_out=groups[-1])
                tab.page.get_by_role("button", name="Next").click()
                assert tab.page.locator(f"form input[name='{groups[-1]}']").first.evaluate(
                    "e => e.validity.valueMissing")
                assert tab.where() == where and len(tab.posts) == posts
            given.update({(visit["scenario"], k): v
                          for k, v in answer_ratings(tab, value_of).items()})
        status = tab.next()
        assert status in (200, 410), status
        assert stored(folder, participant) == given
        if extra_checks and status == 200 and pages == 1:
            # Back to the page just sent, then reload: the page the answers say, no resend
            where = tab.where()
            posts = len(tab.posts)
            tab.page.go_back()
            assert tab.page.reload().status == 200
            assert tab.where() == where and len(tab.posts) == posts
            assert stored(folder, participant) == given
    assert tab.page.locator("h2").inner_text() == "Thank you"
    assert "Thank you for taking part" in tab.page.inner_text("main")
    assert tab.page.locator("form").count() == 0
    return given


def assert_no_errors(tab: Participant) -> None:
    assert tab.page_errors == []
    assert all(GONE in e for e in tab.console_errors), tab.console_errors


def plan(i: int):
    """Participant ``i``'s answers: question 1 by turns right, wrong, "I don't know", and
    ratings that differ between participants and items."""
    choice = ("true", "wrong", "dont_know")[i % 3]
    return choice, lambda name: (i + sum(map(ord, name))) % 7 + 1


def test_a_participant_answers_every_page_by_clicking(browser, tiny_run, tmp_path):
    folder, spec, rows = new_study(tiny_run, tmp_path / "study")
    with running(create_app([folder])) as url:
        base = f"{url}/studies/{folder.name}"
        first = rows[0]
        visits = [r for r in rows if r["participant"] == first["participant"]]
        tab = Participant(browser, base, first["code"])
        stale = Participant(browser, base, first["code"])  # a second tab, opened early
        assert stale.page.goto(stale.link).status == 200
        given = take_part(tab, folder, spec, visits, "true", lambda name: 5, extra_checks=True)
        assert ("a", "q2") in given  # the right map: question 2 was asked
        assert len(given) == 1 + 3 + 5
        # the stale tab sends question 1 again, the same map: acknowledged, nothing stored
        scenario = spec["scenarios"][0]
        stale.page.locator(f"form input[name=q1][value='{scenario['true_map']}']").click()
        assert stale.next() == 410
        assert stored(folder, first["participant"]) == given
        # the finished link: still the thank-you page, a 410, and nothing new
        again = tab.page.reload()
        assert again.status == 410 and tab.page.locator("h2").inner_text() == "Thank you"
        assert tab.page.goto(tab.link).status == 410
        assert stored(folder, first["participant"]) == given
        for t in (tab, stale):
            assert_no_errors(t)
            t.close()


def test_six_participants_then_export_and_analyze(browser, tiny_run, tmp_path):
    folder, spec, rows = new_study(tiny_run, tmp_path / "study")
    people = list(dict.fromkeys(r["participant"] for r in rows))
    assert len(people) == PARTICIPANTS
    chosen, wanted = {}, {}
    app = create_app([folder])
    with running(app) as url:
        base = f"{url}/studies/{folder.name}"
        for i, person in enumerate(people):
            visits = [r for r in rows if r["participant"] == person]
            choice, value_of = plan(i)
            tab = Participant(browser, base, visits[0]["code"])
            chosen[person] = take_part(tab, folder, spec, visits, choice, value_of)
            wanted[person] = choice
            assert_no_errors(tab)
            tab.close()
        admin = Participant(browser, base, "")
        # the one-time link xar serve prints: its cookie (SameSite=Strict) carries the redirect
        assert admin.page.goto(url + admin_login_path(app, folder.name)).status == 200
        assert admin.page.url == f"{base}/admin"  # the address holds no secret
        assert f"{PARTICIPANTS} participants: {PARTICIPANTS} finished" in admin.page.inner_text(
            "main")
        assert_no_errors(admin)
        admin.close()

    answers = tmp_path / "answers.csv"
    subprocess.run([sys.executable, "-m", "xar_pipeline.cli", "study", "export", str(folder),
                    "--out", str(answers)], check=True, capture_output=True, text=True)
    with open(answers, encoding="utf-8", newline="") as f:
        exported = list(csv.DictReader(f))
    assert len(exported) == len(rows)
    condition_of = {(r["participant"], r["scenario"]): r["condition"] for r in rows}
    true_maps = {s["id"]: s["true_map"] for s in spec["scenarios"]}
    for row in exported:
        given = chosen[row["participant"]]
        scenario = row["scenario"]
        assert row["condition"] == condition_of[row["participant"], scenario]
        assert row["true_map"] == true_maps[scenario]
        assert row["q1_answer"] == given[scenario, "q1"]
        ratings = {k: v for k, v in row.items() if k not in
                   ("participant", "condition", "scenario", "true_map", "q1_answer")}
        assert {k: v for k, v in ratings.items() if v} == {
            item: value for (s, item), value in given.items() if s == scenario and item != "q1"}

    accuracy = {}  # per condition: the share of visits the script chose the robot's map in
    for (person, scenario), condition in condition_of.items():
        accuracy.setdefault(condition, []).append(wanted[person] == "true")
    analysis = analyze_answers(read_answers(answers))
    by_group = analysis["table_1"]["q1_accuracy"]["by_group"]
    assert set(by_group) == set(spec["conditions"])
    for condition, hits in accuracy.items():
        assert by_group[condition]["mean"] == pytest.approx(sum(hits) / len(hits))
        assert by_group[condition]["n"] == len(hits)
    q2 = analysis["table_1"]["q2"]["by_group"]  # asked only where the right map was chosen
    assert set(q2) == {c for c, hits in accuracy.items() if any(hits)}

    printed = subprocess.run([sys.executable, "-m", "xar_pipeline.cli", "analyze", str(answers)],
                             check=True, capture_output=True, text=True).stdout.splitlines()
    start = next(i for i, line in enumerate(printed) if line.startswith("Table 1"))
    header = printed[start + 1].split()
    assert header[:2] == ["condition", "q1_accuracy"]
    table = {}
    for line in printed[start + 2:]:
        if not line.strip():
            break
        table[line.split()[0]] = line.split()[1]
    assert set(table) == set(spec["conditions"])
    for condition, hits in accuracy.items():
        shown_accuracy = table[condition].rstrip("^*")
        assert float(shown_accuracy) == pytest.approx(sum(hits) / len(hits), abs=0.005)
