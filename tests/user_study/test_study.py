"""A study served (xar_pipeline/user_study/study.py, server.py, pages.py): a participant walks
every page in schedule order; a page sent twice is stored once; every bad request gets its
status and a one-line message naming the field, and changes nothing; a restart continues where
the answers say; the admin page needs the token; nothing but images/ is served; the export is
what xar analyze reads; a study folder edited or mixed up after answers exist is refused."""

import http.client
import json
import os
import random
import shutil
import sqlite3
from html import escape
from urllib.parse import urlencode, urlsplit

import pytest
import yaml
from fastapi.testclient import TestClient

from tests.user_study.conftest import (
    PAGE_ITEMS,
    RATING_IDS,
    answer_all,
    answer_page,
    codes,
    error_message,
    filled,
    page_url,
    read_form,
    schedule_rows,
    spec,
    stored,
    study_form,
    true_map,
    visits,
    wrong_map,
)
from xar_pipeline.ask.server import MAX_BODY_BYTES, create_app, running
from xar_pipeline.errors import StudyError
from xar_pipeline.evaluation.analyze import analyze_answers, read_answers
from xar_pipeline.user_study.study import Refused, Study

FORM = "application/x-www-form-urlencoded"


def post_pairs(client, url, pairs, content_type=FORM):
    """POST ``pairs`` (a list, so a name may repeat) as the browser encodes a form."""
    return client.post(url, content=urlencode(pairs), headers={"content-type": content_type})


def hidden_page(client, folder, code) -> int:
    page = client.get(page_url(folder, code))
    assert page.status_code == 200, page.text
    return int(read_form(page.text)[0]["page"])


# -- a whole session ----------------------------------------------------------------------


@pytest.mark.parametrize("participant", ["p001", "p002"])
def test_a_whole_session_walks_every_page_in_schedule_order(two_study, participant):
    client = TestClient(create_app([two_study]), follow_redirects=False)
    code = codes(two_study)[participant]
    url = page_url(two_study, code)
    order = visits(two_study, participant)
    assert [s for s, _ in order] == ["a", "b"]  # the six of a block share their order
    explanations = {s["id"]: s["explanations"] for s in spec(two_study)["scenarios"]}
    expected_rows = []
    for position, (scenario, condition) in enumerate(order):
        right = position == 0  # question 1 right in the first scenario, wrong in the second
        for page, items in enumerate(PAGE_ITEMS):
            if page == 1 and not right:
                items = ["q3", "q4"]  # q2 is asked only of those who chose the robot's map
            reply = client.get(url)
            assert reply.status_code == 200, reply.text
            hidden, radios = read_form(reply.text)
            assert hidden == {"scenario": scenario, "condition": condition, "page": str(page)}
            assert list(radios) == items
            assert f"situation {position + 1} of 2, page {page + 1} of 3" in reply.text
            shown = explanations[scenario][condition]
            assert f'<blockquote class="sentence">{escape(shown["text"])}</blockquote>' in \
                reply.text
            for panel in shown["panels"]:
                assert f'src="/studies/{two_study.name}/{panel}"' in reply.text
            q1 = true_map(two_study, scenario) if right else "dont_know"
            form = filled(hidden, radios, q1=q1, rating=str(page + 2))
            posted = client.post(url, data=form)
            assert posted.status_code == 303 and posted.headers["location"] == url
            expected_rows += [(participant, scenario, item, condition, form[item])
                              for item in items]
    finished = client.get(url)
    assert finished.status_code == 410 and "Thank you" in finished.text
    assert sorted(row[:5] for row in stored(two_study)) == sorted(expected_rows)
    assert len(expected_rows) == (1 + 3 + 5) + (1 + 2 + 5)


def test_the_code_page_and_start(client, study):
    base = f"/studies/{study.name}"
    page = client.get(f"{base}/")
    assert page.status_code == 200 and f'action="{base}/start"' in page.text
    assert client.get("/").headers["location"] == f"{base}/"  # a study-only server's way in
    code = codes(study)["p003"]
    start = client.get(f"{base}/start", params={"code": f" {code} "})
    assert start.status_code == 303 and start.headers["location"] == page_url(study, code)
    unknown = client.get(f"{base}/start", params={"code": "nosuchcode"})
    assert unknown.status_code == 404 and "participant code" in error_message(unknown)
    assert client.get(f"{base}/start").status_code == 404


def test_an_unknown_code_is_404_on_get(client, study):
    for code in ("zzzzzzzzzz", "ab", "x" * 65):
        reply = client.get(page_url(study, code))
        assert reply.status_code == 404
        assert "participant code" in error_message(reply)


# -- a page sent twice --------------------------------------------------------------------


def test_a_page_sent_twice_is_stored_once(client, study):
    code = codes(study)["p001"]
    url = page_url(study, code)
    form = answer_page(client, study, code, q1=true_map(study))
    before = stored(study)
    assert [row[:5] for row in before] == [("p001", "a", "q1", "wmimp", true_map(study))]
    again = client.post(url, data=form)  # a double click, a resubmit
    assert again.status_code == 303 and again.headers["location"] == url
    assert stored(study) == before  # not even answered_at changed
    assert hidden_page(client, study, code) == 1
    answer_page(client, study, code)
    after_page_1 = stored(study)
    assert len(after_page_1) == 4
    assert client.post(url, data=form).status_code == 303  # an old page replayed later
    assert stored(study) == after_page_1 and hidden_page(client, study, code) == 2
    assert Study(study).submit(code, {k: [v] for k, v in form.items()}) is False


def test_a_replay_with_other_values_is_409(client, study):
    code = codes(study)["p001"]
    url = page_url(study, code)
    form = answer_page(client, study, code, q1=true_map(study))
    page_1 = answer_page(client, study, code, rating="3")
    before = stored(study)
    for changed in ({**form, "q1": "dont_know"}, {**page_1, "q3": "4"},
                    {k: v for k, v in page_1.items() if k != "q2"}):
        reply = client.post(url, data=changed)
        assert reply.status_code == 409, reply.text
        assert "answers are final" in error_message(reply)
        assert stored(study) == before
    assert hidden_page(client, study, code) == 2


# -- every bad request ----------------------------------------------------------------------


def good_pairs(folder, page):
    pairs = [("scenario", "a"), ("condition", "wmimp"), ("page", str(page))]
    if page == 0:
        return pairs + [("q1", true_map(folder))]
    return pairs + [(item, "4") for item in PAGE_ITEMS[page]]


def replaced(name, value):
    return lambda pairs: [(n, value if n == name else v) for n, v in pairs]


def dropped(name):
    return lambda pairs: [(n, v) for n, v in pairs if n != name]


def added(name, value):
    return lambda pairs: [*pairs, (name, value)]


def unknown_code(client, url, pairs):
    return post_pairs(client, url.rsplit("/", 1)[0] + "/zzzzzzzzzz", pairs)


def as_json(client, url, pairs):
    return client.post(url, json=dict(pairs))


def as_multipart(client, url, pairs):
    return client.post(url, data=dict(pairs), files={"upload": ("a.txt", b"x")})


def as_text(client, url, pairs):
    return post_pairs(client, url, pairs, content_type="text/plain")


def too_big(client, url, pairs):
    return post_pairs(client, url, [*pairs, ("pad", "x" * MAX_BODY_BYTES)])


def not_utf8(client, url, pairs):
    return client.post(url, content=urlencode(pairs).encode() + b"&q9=\xff",
                       headers={"content-type": FORM})


# (at page, change to the page's good form, a send other than a form POST, status, words)
BAD = {
    "unknown code": (0, None, unknown_code, 404, ["participant code", "'zzzzzzzzzz'"]),
    "tampered scenario": (0, replaced("scenario", "b"), None, 400, ["scenario 'b'"]),
    "scenario missing": (0, dropped("scenario"), None, 400, ["scenario"]),
    "tampered condition": (0, replaced("condition", "imp"), None, 400, ["condition 'imp'"]),
    "unknown condition": (1, replaced("condition", "nope"), None, 400, ["condition 'nope'"]),
    "condition missing": (0, dropped("condition"), None, 400, ["condition"]),
    "page out of range": (0, replaced("page", "3"), None, 400, ["page '3'", "0 to 2"]),
    "page not a number": (0, replaced("page", "x"), None, 400, ["page 'x'"]),
    "page negative": (1, replaced("page", "-1"), None, 400, ["page '-1'"]),
    "page empty": (0, replaced("page", ""), None, 400, ["page ''"]),
    "page missing": (0, dropped("page"), None, 400, ["page"]),
    "page a superscript digit": (0, replaced("page", "\u00b2"), None, 400, ["page"]),
    "page of 5000 digits": (0, replaced("page", "9" * 5000), None, 400, ["page"]),
    "future page": (0, replaced("page", "2"), None, 409, ["not the page"]),
    "future page, its answers": (
        0, lambda pairs: good_pairs(None, 2), None, 409, ["not the page"]),
    "missing answer": (1, dropped("q3"), None, 422, ["q3", "not answered"]),
    "missing q1": (0, dropped("q1"), None, 422, ["q1", "not answered"]),
    "duplicated answer": (1, added("q3", "5"), None, 422, ["q3", "2 times"]),
    "duplicated answer, same value": (1, added("q3", "4"), None, 422, ["q3", "2 times"]),
    "duplicated q1": (0, added("q1", "dont_know"), None, 422, ["q1", "2 times"]),
    "unknown field": (1, added("q9", "1"), None, 422, ["'q9'", "not a question"]),
    "a later page's field": (1, added("likability.1", "4"), None, 422, ["'likability.1'"]),
    "an earlier page's field": (1, added("q1", "dont_know"), None, 422, ["'q1'"]),
    "rating 0": (1, replaced("q3", "0"), None, 422, ["q3", "'0'", "1 to 7"]),
    "rating 8": (1, replaced("q3", "8"), None, 422, ["q3", "'8'", "1 to 7"]),
    "rating x": (1, replaced("q3", "x"), None, 422, ["q3", "'x'"]),
    "rating empty": (1, replaced("q3", ""), None, 422, ["q3", "''"]),
    "rating 4.0": (1, replaced("q4", "4.0"), None, 422, ["q4", "'4.0'"]),
    "rating with spaces": (1, replaced("q4", " 4"), None, 422, ["q4"]),
    "map not among the options": (0, replaced("q1", "s5_k9-9_d9-9"), None, 422,
                                  ["q1", "'s5_k9-9_d9-9'", "dont_know"]),
    "map empty": (0, replaced("q1", ""), None, 422, ["q1", "''"]),
    "map DONT_KNOW": (0, replaced("q1", "DONT_KNOW"), None, 422, ["q1"]),
    "JSON body": (0, None, as_json, 415, [FORM]),
    "multipart body": (0, None, as_multipart, 415, [FORM]),
    "text body": (0, None, as_text, 415, [FORM]),
    "body too big": (0, None, too_big, 413, ["body", str(MAX_BODY_BYTES)]),
    "body not UTF-8": (0, None, not_utf8, 400, ["form"]),
}


@pytest.mark.parametrize("at_page, change, send, status, words", BAD.values(), ids=BAD.keys())
def test_a_bad_request_gets_its_status_and_changes_nothing(client, study, at_page, change,
                                                           send, status, words):
    code = codes(study)["p001"]
    if at_page == 1:
        answer_page(client, study, code, q1=true_map(study))  # page 1 then asks q2, q3, q4
    before = stored(study)
    pairs = good_pairs(study, at_page)
    if callable(change):
        pairs = change(pairs)
    reply = (send or post_pairs)(client, page_url(study, code), pairs)
    assert reply.status_code == status, reply.text
    message = error_message(reply)
    for word in words:
        assert word in message, (word, message)
    assert stored(study) == before
    assert hidden_page(client, study, code) == at_page
    # the good form is still taken afterwards
    assert post_pairs(client, page_url(study, code), good_pairs(study, at_page)
                      ).status_code == 303


def test_study_submit_refuses_with_the_same_statuses(study):
    opened = Study(study)
    code = codes(study)["p001"]
    q1 = true_map(study)
    with pytest.raises(Refused) as raised:
        opened.submit("zzzzzzzzzz", study_form("a", "wmimp", 0, q1=q1))
    assert raised.value.status == 404
    for form, status in ((study_form("b", "wmimp", 0, q1=q1), 400),
                         (study_form("a", "all", 0, q1=q1), 400),
                         (study_form("a", "wmimp", "x", q1=q1), 400),
                         (study_form("a", "wmimp", 1, q3="4", q4="4"), 409),
                         (study_form("a", "wmimp", 0), 422),
                         (study_form("a", "wmimp", 0, q1="nope"), 422)):
        with pytest.raises(Refused) as raised:
            opened.submit(code, form)
        assert raised.value.status == status, (form, str(raised.value))
    assert opened.store.all_answers() == []
    assert opened.submit(code, study_form("a", "wmimp", 0, q1=q1)) is True
    assert opened.submit(code, study_form("a", "wmimp", 0, q1=q1)) is False
    assert len(opened.store.all_answers()) == 1


def test_a_finished_participant_sending_a_new_answer_is_410(client, study):
    code = codes(study)["p001"]
    url = page_url(study, code)
    forms = [answer_page(client, study, code, q1=wrong_map(study))]
    forms += [answer_page(client, study, code) for _ in range(2)]
    assert client.get(url).status_code == 410
    before = stored(study)
    assert client.post(url, data=forms[1]).status_code == 303  # a replay: acknowledged
    for changed in ({**forms[0], "q1": true_map(study)}, {**forms[1], "q3": "1"},
                    {**forms[1], "q2": "5"}, {**forms[2], "likability.1": "7"}):
        reply = client.post(url, data=changed)
        assert reply.status_code == 410, (changed, reply.status_code, reply.text)
        assert "finished" in error_message(reply)
    assert stored(study) == before


# -- question 2 -----------------------------------------------------------------------------


@pytest.mark.parametrize("answer, asked", [("right", True), ("wrong", False),
                                           ("dont_know", False)])
def test_q2_is_asked_only_when_q1_was_right(client, study, answer, asked):
    code = codes(study)["p002"]
    url = page_url(study, code)
    q1 = {"right": true_map(study), "wrong": wrong_map(study), "dont_know": "dont_know"}[answer]
    answer_page(client, study, code, q1=q1)
    hidden, radios = read_form(client.get(url).text)
    assert list(radios) == (["q2", "q3", "q4"] if asked else ["q3", "q4"])
    if not asked:  # sent anyway: a question this page does not ask
        reply = client.post(url, data={**hidden, "q2": "5", "q3": "5", "q4": "5"})
        assert reply.status_code == 422 and "'q2'" in error_message(reply)
        assert len(stored(study)) == 1
    else:  # and it cannot be left out
        reply = client.post(url, data={**hidden, "q3": "5", "q4": "5"})
        assert reply.status_code == 422 and "q2" in error_message(reply)
    answer_page(client, study, code, rating="6")
    items = {row[2]: row[4] for row in stored(study)}
    assert ("q2" in items) == asked and items["q3"] == "6"


# -- a restart ------------------------------------------------------------------------------


def test_a_participant_continues_at_the_same_page_after_a_restart(two_study):
    code = codes(two_study)["p001"]
    first = TestClient(create_app([two_study]), follow_redirects=False)
    for _ in range(4):  # scenario a whole, then b's page 0
        answer_page(first, two_study, code, q1=true_map(two_study))
    del first
    again = TestClient(create_app([two_study]), follow_redirects=False)  # a new server
    hidden, radios = read_form(again.get(page_url(two_study, code)).text)
    assert hidden == {"scenario": "b", "condition": "imp", "page": "1"}
    assert list(radios) == ["q2", "q3", "q4"]
    participant, step = Study(two_study).where(code)
    assert (participant.id, step.visit.scenario, step.page) == ("p001", "b", 1)
    assert answer_all(again, two_study, code) == 2
    assert again.get(page_url(two_study, code)).status_code == 410
    assert len(stored(two_study)) == 18


# -- the admin page -------------------------------------------------------------------------


def test_the_admin_page_needs_the_token(client, study):
    admin = f"/studies/{study.name}/admin"
    token = (study / "admin_token").read_text().strip()
    assert len(token) >= 16
    for reply in (client.get(admin), client.get(admin, params={"token": "wrong"}),
                  client.get(admin, params={"token": token[:-1]}),
                  client.get(admin, headers={"authorization": f"Bearer {token}x"}),
                  client.get(admin, headers={"authorization": "Bearer "}),
                  client.get(admin, params={"token": "\u00e9" * 20})):
        assert reply.status_code == 403
        assert "admin_token" in error_message(reply)
        assert codes(study)["p001"] not in reply.text
    answer_all(client, study, codes(study)["p001"], q1=true_map(study))
    answer_page(client, study, codes(study)["p002"], q1="dont_know")
    assert client.get(admin, params={"token": token}).status_code == 403  # never in a URL
    for reply in (client.get(admin, headers={"x-xar-admin-token": token}),
                  client.get(admin, headers={"authorization": f"Bearer {token}"})):
        assert reply.status_code == 200
        assert "6 participants: 1 finished, 1 under way, 4 not started" in reply.text
        assert "<td>p001</td><td>3 / 3</td><td>finished</td>" in reply.text
        assert "<td>p002</td><td>1 / 3</td><td>started</td>" in reply.text
        assert "<td>p003</td><td>0 / 3</td>" in reply.text
        assert page_url(study, codes(study)["p004"]) in reply.text
    progress = {row["participant"]: row for row in Study(study).progress()}
    assert [progress[p]["answered"] for p in sorted(progress)] == [3, 1, 0, 0, 0, 0]
    assert progress["p001"]["finished"] and not progress["p002"]["finished"]
    assert progress["p003"]["last_answer"] is None and progress["p002"]["last_answer"] > 0


# -- what is served -------------------------------------------------------------------------


def test_only_the_images_are_served(client, study):
    base = f"/studies/{study.name}"
    entry = spec(study)["scenarios"][0]
    for path in [entry["situation"], *(m["image"] for m in entry["maps"]),
                 *entry["explanations"]["wmimp"]["panels"]]:
        image = client.get(f"{base}/{path}")
        assert image.status_code == 200 and image.headers["content-type"] == "image/png"
        assert image.content == (study / path).read_bytes()
    secrets = [(study / "admin_token").read_text().strip(), codes(study)["p001"],
               spec(study)["study_id"]]
    for path in ("schedule.csv", "admin_token", "answers.sqlite", "study.json",
                 "questionnaire.yaml"):
        for url in (f"{base}/{path}", f"{base}/images/%2e%2e/{path}",
                    f"{base}/images/..%2f{path}", f"{base}/images/a/%2e%2e/%2e%2e/{path}",
                    f"{base}/images/%2e%2e%2f{path}", f"{base}/images//{study}/{path}"):
            reply = client.get(url)
            assert reply.status_code in (404, 405), (url, reply.status_code)
            assert not any(secret in reply.text for secret in secrets), url
    assert client.get(f"{base}/images/").status_code == 404  # no listing
    assert client.get(f"{base}/images/a/").status_code == 404


@pytest.mark.slow
def test_dot_dot_is_refused_by_a_real_server(study):
    """A browser or curl may send ``..`` as is (TestClient's httpx would normalise it)."""
    app = create_app([study])
    with running(app) as url:
        where = urlsplit(url)
        for path in ("images/../schedule.csv", "images/../admin_token",
                     "images/a/../../answers.sqlite", "images/../study.json"):
            connection = http.client.HTTPConnection(where.hostname, where.port, timeout=10)
            connection.request("GET", f"/studies/{study.name}/{path}")
            reply = connection.getresponse()
            body = reply.read().decode("utf-8", "replace")
            connection.close()
            assert reply.status == 404, (path, reply.status)
            assert codes(study)["p001"] not in body


# -- the export -----------------------------------------------------------------------------


def test_the_export_is_what_xar_analyze_reads(study, tmp_path):
    opened = Study(study)
    code = codes(study)
    right, wrong = true_map(study), wrong_map(study)

    def walk(participant, condition, q1, q2=None, pages=3, rating="5"):
        opened.submit(code[participant], study_form("a", condition, 0, q1=q1))
        if pages > 1:
            extra = {"q2": q2} if q1 == right else {}
            opened.submit(code[participant], study_form("a", condition, 1, q3=rating,
                                                        q4=rating, **extra))
        if pages > 2:
            opened.submit(code[participant], study_form(
                "a", condition, 2, **{f"likability_{n}": str(n) for n in range(1, 6)}))

    walk("p001", "wmimp", right, q2="7")
    walk("p002", "imp", right, q2="1", rating="2")
    walk("p003", "compwm", wrong)
    walk("p004", "incompwm", "dont_know")
    walk("p005", "random", right, pages=1)  # left after question 1
    # p006 (all) never started: no row
    path, rows, _ = opened.export(tmp_path / "out" / "answers.csv")
    assert path == tmp_path / "out" / "answers.csv" and rows == 5
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[0] == ("participant,condition,scenario,true_map,q1_answer,"
                        + ",".join(RATING_IDS))
    assert lines[1:] == [
        f"p001,wmimp,a,{right},{right},7,5,5,1,2,3,4,5",
        f"p002,imp,a,{right},{right},1,2,2,1,2,3,4,5",
        f"p003,compwm,a,{right},{wrong},,5,5,1,2,3,4,5",
        f"p004,incompwm,a,{right},dont_know,,5,5,1,2,3,4,5",
        f"p005,random,a,{right},{right},,,,,,,,",
    ]
    answers = read_answers(path)
    analysis = analyze_answers(answers)
    accuracy = {c: g["mean"] for c, g in analysis["table_1"]["q1_accuracy"]["by_group"].items()}
    assert accuracy == {"wmimp": 1.0, "imp": 1.0, "compwm": 0.0, "incompwm": 0.0,
                        "random": 1.0}
    assert analysis["n_rows"] == 5 and analysis["n_participants"] == 5
    assert analysis["dont_know"] == {"wmimp": 0.0, "imp": 0.0, "compwm": 0.0,
                                     "incompwm": 1.0, "random": 0.0}
    q2 = analysis["table_1"]["q2"]["by_group"]
    assert {c: g["mean"] for c, g in q2.items()} == {"wmimp": 7.0, "imp": 1.0}
    assert answers.scales == {"likability": tuple(f"likability.{n}" for n in range(1, 6))}
    default, rows_again, _ = opened.export()
    assert default == study / "answers.csv" and rows_again == 5
    assert default.read_text(encoding="utf-8") == path.read_text(encoding="utf-8")


def test_an_export_of_a_study_without_answers_has_only_the_header(study, tmp_path):
    path, rows, _ = Study(study).export(tmp_path / "empty.csv")
    assert rows == 0
    assert path.read_text(encoding="utf-8").splitlines() == [
        "participant,condition,scenario,true_map,q1_answer," + ",".join(RATING_IDS)]


def test_an_export_to_a_folder_that_cannot_be_written_is_a_study_error(study, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(StudyError) as raised:
        Study(study).export(blocker / "answers.csv")
    assert "--out" in str(raised.value) and "\n" not in str(raised.value)


# -- a study folder that is not what its answers say ---------------------------------------


def answered(folder, participant="p001"):
    """``participant`` answers page 0 of their first scenario (question 1: the right map)."""
    scenario, condition = visits(folder, participant)[0]
    Study(folder).submit(codes(folder)[participant],
                         study_form(scenario, condition, 0, q1=true_map(folder, scenario)))
    return scenario, condition


def test_a_corrupt_answers_file_is_a_study_error(study):
    (study / "answers.sqlite").write_bytes(random.Random(0).randbytes(8192))
    with pytest.raises(StudyError) as raised:
        Study(study)
    message = str(raised.value)
    assert str(study / "answers.sqlite") in message and "\n" not in message
    with pytest.raises(StudyError):  # and the server does not start on it
        create_app([study])


def test_an_answers_file_of_another_study_is_a_study_error(study, two_study):
    answered(two_study)
    source = sqlite3.connect(two_study / "answers.sqlite")  # a whole copy, its WAL included
    target = sqlite3.connect(study / "answers.sqlite")
    source.backup(target)
    source.close(), target.close()
    assert len(stored(study)) == 1
    with pytest.raises(StudyError) as raised:
        Study(study)
    message = str(raised.value)
    assert "answers.sqlite" in message and "another study" in message
    assert spec(two_study)["study_id"] in message and spec(study)["study_id"] in message


def test_an_edited_questionnaire_after_answers_is_a_study_error(study):
    answered(study)
    path = study / "questionnaire.yaml"
    original = path.read_text(encoding="utf-8")
    data = yaml.safe_load(original)
    data["pages"][1]["items"][1]["high"] += " indeed"  # q3's wording
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(StudyError) as raised:
        Study(study)
    assert "questionnaire.yaml" in str(raised.value) and "answers.sqlite" in str(raised.value)
    path.write_text(original, encoding="utf-8")
    assert len(Study(study).store.all_answers()) == 1  # restored: served again


def test_a_questionnaire_error_names_the_study_s_file(study):
    path = study / "questionnaire.yaml"
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    data["pages"][1]["items"][1]["id"] = "condition"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(Exception) as raised:
        Study(study)
    assert str(path) in str(raised.value) and "pages[1].items[1].id" in str(raised.value)


def edit_cell(folder, row, column, value):
    """Set one cell of schedule.csv (``row`` 2 is the first participant row, as a message
    counts)."""
    rows = schedule_rows(folder)
    rows[row - 2][column] = value
    write_schedule(folder, rows)


def write_schedule(folder, rows):
    header = "participant,code,order,scenario,condition"
    lines = [",".join(r[c] for c in header.split(",")) for r in rows]
    (folder / "schedule.csv").write_text("\n".join([header, *lines]) + "\n", encoding="utf-8")


SCHEDULE_EDITS = {
    "unknown scenario": (lambda f: edit_cell(f, 3, "scenario", "zz"),
                         ["row 3", "scenario 'zz'", "allowed: a, b"]),
    "unknown condition": (lambda f: edit_cell(f, 4, "condition", "best"),
                          ["row 4", "condition 'best'"]),
    "duplicated code": (lambda f: edit_cell(f, 4, "code", schedule_rows(f)[0]["code"]),
                        ["row 4", "also participant p001"]),
    "two codes for one participant": (lambda f: edit_cell(f, 3, "code", "abcdefgh23"),
                                      ["p001", "2 codes"]),
    "order not a number": (lambda f: edit_cell(f, 5, "order", "x"), ["row 5", "order 'x'"]),
    "order a superscript digit": (lambda f: edit_cell(f, 5, "order", "\u00b2"), ["row 5",
                                                                                  "order"]),
    "order of 5000 digits": (lambda f: edit_cell(f, 5, "order", "9" * 5000), ["order"]),
    "orders with a gap": (lambda f: edit_cell(f, 3, "order", "3"), ["p001", "[1, 3]"]),
    "a scenario twice": (lambda f: edit_cell(f, 3, "scenario", "a"), ["row 3", "p001",
                                                                       "twice"]),
    "a bad code": (lambda f: edit_cell(f, 2, "code", "ab"), ["row 2", "code 'ab'"]),
    "a bad participant id": (lambda f: edit_cell(f, 2, "participant", "p 1"),
                             ["row 2", "participant 'p 1'"]),
    "a missing cell": (lambda f: (f / "schedule.csv").write_text(
        (f / "schedule.csv").read_text().replace(",a,wmimp\n", ",a\n", 1)), ["row", "4 cells"]),
    "a bad header": (lambda f: (f / "schedule.csv").write_text(
        (f / "schedule.csv").read_text().replace("condition", "cond", 1)), ["header"]),
    "no participants": (lambda f: (f / "schedule.csv").write_text(
        "participant,code,order,scenario,condition\n"), ["no participants"]),
    "not UTF-8": (lambda f: (f / "schedule.csv").write_bytes(b"\xff\xfe\x00x"), ["UTF-8"]),
}


@pytest.mark.parametrize("edit, words", SCHEDULE_EDITS.values(), ids=SCHEDULE_EDITS.keys())
def test_an_edited_schedule_is_a_study_error_naming_the_row(two_study, edit, words):
    edit(two_study)
    with pytest.raises(StudyError) as raised:
        Study(two_study)
    message = str(raised.value)
    assert message.startswith(str(two_study / "schedule.csv")) and "\n" not in message, message
    for word in words:
        assert word in message, (word, message)


def test_a_schedule_that_moved_an_answered_scenario_is_a_study_error(two_study):
    scenario, condition = answered(two_study, "p002")
    rows = schedule_rows(two_study)
    for row in rows:  # p002's answered scenario under another condition now
        if row["participant"] == "p002" and row["scenario"] == scenario:
            row["condition"] = "random" if condition != "random" else "all"
    write_schedule(two_study, rows)
    with pytest.raises(StudyError) as raised:
        Study(two_study)
    message = str(raised.value)
    assert "schedule.csv" in message and "p002" in message
    assert f"scenario {scenario} under condition {condition}" in message


def test_a_schedule_that_dropped_an_answered_participant_is_a_study_error(two_study):
    answered(two_study, "p006")
    write_schedule(two_study, [r for r in schedule_rows(two_study)
                               if r["participant"] != "p006"])
    with pytest.raises(StudyError) as raised:
        Study(two_study)
    assert "p006" in str(raised.value)


def test_a_schedule_edit_that_keeps_the_answered_visits_is_served(two_study):
    answered(two_study, "p001")
    before = visits(two_study, "p003")
    rows = schedule_rows(two_study)
    for row in rows:  # p003 (nothing answered) sees their scenarios the other way round
        if row["participant"] == "p003":
            row["order"] = "2" if row["order"] == "1" else "1"
    write_schedule(two_study, rows)
    opened = Study(two_study)
    assert [(v.scenario, v.condition) for v in opened.participants["p003"].visits] == \
        before[::-1]
    assert len(opened.store.all_answers()) == 1


def test_a_missing_or_short_admin_token_is_a_study_error(study):
    (study / "admin_token").write_text("short\n")
    with pytest.raises(StudyError) as raised:
        Study(study)
    assert "admin_token" in str(raised.value) and "16" in str(raised.value)
    os.remove(study / "admin_token")
    with pytest.raises(StudyError) as raised:
        Study(study)
    assert "admin_token" in str(raised.value)


def test_a_broken_study_json_is_a_study_error(study):
    data = spec(study)
    del data["scenarios"][0]["true_map"]
    (study / "study.json").write_text(json.dumps(data))
    with pytest.raises(StudyError) as raised:
        Study(study)
    assert "study.json" in str(raised.value) and "true_map" in str(raised.value)
    (study / "study.json").write_text("{not json")
    with pytest.raises(StudyError):
        Study(study)


def test_an_answers_database_is_written_with_wal(study):
    answered(study)
    db = sqlite3.connect(study / "answers.sqlite")
    try:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert dict(db.execute("SELECT key, value FROM study"))["study_id"] == \
            spec(study)["study_id"]
    finally:
        db.close()


# -- what a review found ----------------------------------------------------------------------

def test_a_questionnaire_edited_while_a_server_runs_cannot_slip_past_the_export(study):
    """The export never takes a questionnaire as the study's: only a server does, before
    the first answer. (Editing the file, exporting, then answering under the old one used to
    leave the answers under the new questions' fingerprint.)"""
    serving = TestClient(create_app([study]), follow_redirects=False)  # questionnaire A
    text = (study / "questionnaire.yaml").read_text(encoding="utf-8")
    (study / "questionnaire.yaml").write_text(text.replace("very concise", "concise"),
                                              encoding="utf-8")  # B
    Study(study, serving=False).export()  # no answers yet: nothing to refuse, nothing taken
    answer_page(serving, study, codes(study)["p001"])  # stored under A
    with pytest.raises(StudyError, match="other questions"):
        Study(study)


def test_the_export_needs_a_served_study(study):
    with pytest.raises(StudyError, match="no answers yet"):
        Study(study, serving=False)
    assert not (study / "answers.sqlite").exists()


def test_codes_are_read_whatever_their_case(client, study):
    code = codes(study)["p001"]
    assert client.get(page_url(study, code.upper())).status_code == 200


def test_a_bearer_token_in_any_case(client, study):
    token = (study / "admin_token").read_text().strip()
    reply = client.get(f"/studies/{study.name}/admin", headers={"Authorization": f"bearer {token}"})
    assert reply.status_code == 200


def test_a_refused_page_leads_back_to_the_participant_s_page(client, study):
    code = codes(study)["p001"]
    form = answer_page(client, study, code)
    reply = client.post(page_url(study, code), data={**form, "q1": "dont_know"}
                        if form["q1"] != "dont_know" else {**form, "q1": true_map(study)})
    assert reply.status_code == 409
    assert f'href="{page_url(study, code)}"' in reply.text
    assert "Go on to your current page" in reply.text


def test_a_study_without_its_images_is_one_line(study):
    shutil.rmtree(study / "images")
    with pytest.raises(StudyError, match="no images/ folder"):
        Study(study)


def test_a_killed_server_s_answers_are_in_the_database_file_when_reopened(client, study):
    """Answers a killed server left in answers.sqlite-wal are checkpointed into
    answers.sqlite when the study is next opened, so a copy of that file alone has them."""
    answer_page(client, study, codes(study)["p001"])
    Study(study)  # what the next server (or the export) does first
    copy = study.parent / "copy.sqlite"
    shutil.copyfile(study / "answers.sqlite", copy)
    with sqlite3.connect(copy) as db:
        assert db.execute("SELECT COUNT(*) FROM answers").fetchone()[0] >= 1
