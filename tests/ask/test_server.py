"""`xar serve` (issue 17): its API's good questions by text and by the page's fields, every bad
request a 4xx of one line, the run folder's report, panels and world models served and
nothing else of it, nor anything outside it (issue 27); the command itself on loopback,
stopped by Ctrl-C."""

import json
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from tests.ask.conftest import GOOD_QUESTION, GOOD_STATE
from xar_pipeline.ask import AskError, question_text
from xar_pipeline.ask.server import (
    MAX_BODY_BYTES,
    ServeError,
    UnknownRun,
    bound_socket,
    create_app,
    run_file,
)


@pytest.fixture(scope="module")
def client(served_run):
    return TestClient(create_app([served_run]))


def assert_answer(reply, client):
    """A 200 whose chosen sentence is text and whose every panel is a PNG the server gives."""
    assert reply.status_code == 200, reply.text
    answer = reply.json()
    assert answer["sentence"].strip() and answer["kind"] in ("why", "why_not")
    panels = [url for found in answer["conditions"].values() for url in found["panels"]]
    assert panels and all(url.startswith(f"/runs/{answer['run']}/ask/") for url in panels)
    for url in panels:
        image = client.get(url)
        assert image.status_code == 200 and image.headers["content-type"] == "image/png"
        assert image.content.startswith(b"\x89PNG")
    return answer


def assert_refused(reply, status=None):
    """A 4xx (``status`` if given) whose JSON says why in one line, with no traceback."""
    assert 400 <= reply.status_code < 500, (reply.status_code, reply.text)
    if status is not None:
        assert reply.status_code == status, reply.text
    error = reply.json()["error"]
    assert error.strip() and "\n" not in error and "Traceback" not in error
    return error


def test_the_page_and_the_room(client, served_run):
    page = client.get("/")
    assert page.status_code == 200 and 'id="room"' in page.text
    assert f'"run": "{served_run.name}"' in page.text  # its config names the run
    room = client.get("/api/room").json()
    assert room["size"] == 5 and room["cells"][2][2] == "door" and room["cells"][0][0] == "wall"
    assert client.get(f"/api/room?run={served_run.name}&scenario=a").json() == room
    report = client.get(f"/runs/{served_run.name}/report.html")
    assert report.status_code == 200 and report.headers["content-type"].startswith("text/html")


def test_a_question_by_text(client):
    answer = assert_answer(client.post("/api/ask", json={"question": GOOD_QUESTION}), client)
    assert answer["question"] == GOOD_QUESTION and answer["action"] == "left"
    assert answer["state"] == [3, 2, 1, 1, 1]


def test_a_question_by_the_page_s_fields(client):
    body = {"kind": "why_not", "action": "right", "state": GOOD_STATE, "session": "page",
            "condition": "imp"}
    answer = assert_answer(client.post("/api/ask", json=body), client)
    assert answer["question"] == question_text("why_not", "right",
                                               "at (3,1) facing south with the key, door open")
    assert answer["session"] == "page" and answer["sentence"] == answer["conditions"]["imp"][
        "text"]
    assert answer["user_model"] is not None  # a why-not says what the user expected


def fields(**changes):
    """The page's fields of a good question, with ``changes`` (None removes a field)."""
    body = {"kind": "why_not", "action": "left", "state": dict(GOOD_STATE)}
    for name, value in changes.items():
        target = body["state"] if name in GOOD_STATE else body
        if value is None:
            target.pop(name)
        else:
            target[name] = value
    return body


BAD_BODIES = {
    "unknown run": ({"question": GOOD_QUESTION, "run": "nope"}, 404),
    "x a string": (fields(x="3"), 422),
    "direction up": (fields(direction="up"), 422),
    "key a text": (fields(key="yes"), 422),
    "no state": (fields(state=None), 422),
    "unknown field": ({"question": GOOD_QUESTION, "colour": "red"}, 422),
    "text and fields": ({**fields(), "question": GOOD_QUESTION}, 422),
    "question a number": ({"question": 3}, 422),
    "unknown kind": (fields(kind="how"), 422),
    "unknown action": (fields(action="jump"), 400),
    "unknown action by text": ({"question": "why not jump at (3,2) facing south?"}, 400),
    "a wall cell": (fields(x=0, y=0), 400),
    "door open without the key": (fields(key=False), 400),
    "off the grid": (fields(x=99), 400),
    "malformed text": ({"question": "tell me about the key"}, 400),
    "unknown scenario": ({"question": GOOD_QUESTION, "scenario": "nope"}, 400),
    "unknown condition": ({"question": GOOD_QUESTION, "condition": "best"}, 400),
    "bad session name": ({"question": GOOD_QUESTION, "session": "../up"}, 400),
    "why not rather than": (fields(rather_than="right"), 400),
}


@pytest.mark.parametrize("body, status", BAD_BODIES.values(), ids=BAD_BODIES)
def test_a_bad_request_is_one_line(client, body, status):
    assert_refused(client.post("/api/ask", json=body), status)


@pytest.mark.parametrize("content, content_type, says", [
    (b'{"question": ', "application/json", "malformed JSON"),
    (b"[1, 2]", "application/json", "valid dictionary"),
    (b"", "application/json", "JSON object is required"),
    (json.dumps({"question": GOOD_QUESTION}).encode(), "text/plain", "Content-Type"),
    (b"{" + b" " * MAX_BODY_BYTES + b"}", "application/json", "at most"),
])
def test_a_body_that_is_not_a_question_is_one_line(client, content, content_type, says):
    reply = client.post("/api/ask", content=content, headers={"content-type": content_type})
    assert says in assert_refused(reply)


def test_a_chunked_body_is_refused_for_its_unknown_length(client):
    chunks = (part for part in [b'{"question": ', json.dumps(GOOD_QUESTION).encode(), b"}"])
    reply = client.post("/api/ask", content=chunks, headers={"content-type": "application/json"})
    assert "Content-Length" in assert_refused(reply, 411)


@pytest.mark.parametrize("url, status", [
    ("/api/room?run=nope", 404),
    ("/?run=nope", 404),
    ("/api/room?scenario=nope", 400),
    ("/api/ask", 405),
    ("/nothing/here", 404),
])
def test_a_bad_page_or_room_request_is_one_line(client, url, status):
    assert_refused(client.get(url), status)


def test_the_server_still_answers_after_the_bad_requests(client):
    assert_answer(client.post("/api/ask", json={"question": GOOD_QUESTION.replace(
        "why not left", "why forward")}), client)


def test_nothing_outside_the_run_folder_is_served(client, served_run):
    secret = served_run.parent / "secret.txt"
    secret.write_text("not the run's")
    (served_run / "link.txt").symlink_to(secret)
    name = served_run.name
    for path in ["../secret.txt", "%2e%2e/secret.txt", "..%2fsecret.txt", "%2e%2e%2fsecret.txt",
                 "panels/../../secret.txt", "link.txt", "/etc/passwd", "%2fetc%2fpasswd"]:
        reply = client.get(f"/runs/{name}/{path}")
        assert reply.status_code == 404 and "not the run's" not in reply.text, path
        assert_refused(reply)


def test_several_runs_are_told_apart_by_name(served_run, tmp_path):
    other = Path(shutil.copytree(served_run, tmp_path / "other"))
    client = TestClient(create_app([served_run, other]))
    assert client.get("/api/room?run=other").status_code == 200
    assert "name one" in assert_refused(client.get("/api/room"), 400)
    assert '"run": "other"' in client.get("/?run=other").text
    assert '"run": "tiny"' in client.get("/").text  # the first run by default


@pytest.mark.parametrize("folders, says", [
    (["missing"], "no such run folder"),
    (["tiny", "tiny"], "two folders are named 'tiny'"),
    (["a b"], "is not one; allowed: letters, digits"),  # a run's name is part of its URLs
    ([], "no run or study folder"),
])
def test_a_folder_that_cannot_be_served_is_an_ask_error(served_run, tmp_path, folders, says):
    if "a b" in folders:
        shutil.copytree(served_run, tmp_path / "a b")
    paths = [served_run if name == "tiny" else tmp_path / name for name in folders]
    with pytest.raises(AskError, match=says):
        create_app(paths)


def test_a_port_in_use_is_one_line(tmp_path):
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen()
    port = taken.getsockname()[1]
    with pytest.raises(ServeError, match=f"127.0.0.1:{port}: .*pick another with --port"):
        bound_socket("127.0.0.1", port)
    with pytest.raises(ServeError, match="not a port"):
        bound_socket("127.0.0.1", 70000)
    taken.close()


@pytest.mark.slow
def test_xar_serve_serves_until_interrupted(served_run):
    """The command a user runs: it answers on loopback, and Ctrl-C stops it cleanly."""
    probe = bound_socket("127.0.0.1", 0)
    port = probe.getsockname()[1]
    probe.close()
    server = subprocess.Popen([sys.executable, "-m", "xar_pipeline.cli", "serve",
                               str(served_run), "--port", str(port)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url, deadline = f"http://127.0.0.1:{port}/api/room", time.monotonic() + 120
        while True:
            try:
                with urllib.request.urlopen(url, timeout=5) as reply:
                    assert json.load(reply)["size"] == 5
                break
            except OSError:
                if server.poll() is not None:
                    pytest.fail(f"xar serve exited {server.returncode}: {server.stderr.read()}")
                assert time.monotonic() < deadline, "xar serve did not answer in 120 s"
                time.sleep(0.5)
        server.send_signal(signal.SIGINT)
        out, err = server.communicate(timeout=60)
    finally:
        if server.poll() is None:
            server.kill()
            server.wait()
    assert server.returncode == 0, err
    assert out.splitlines() == [f"xar serve: http://127.0.0.1:{port}/ (1 run folder); Ctrl-C "
                                "stops it", "xar serve: stopped"]
    assert "Traceback" not in err


def test_a_tabular_run_is_asked_by_text(grid_run):
    client = TestClient(create_app([grid_run]))
    assert '"has_room": false' in client.get("/").text  # the page hides the room's controls
    assert "no room to draw" in assert_refused(client.get("/api/room"), 400)
    answer = client.post("/api/ask", json={"question": "why not left at (0,0)?"}).json()
    assert answer["sentence"] and answer["state"] == "(0,0)" and "conditions" not in answer
    assert "ask it by text" in assert_refused(client.post("/api/ask", json=fields()))


# -- what a run folder serves (issue 27, row 3) -------------------------------------------


def run_folder(root):
    """A run folder's files as a finished run and its users leave them (no asker needed)."""
    for path, data in {"report.html": b"<html>report</html>", "panels/a_start.png": PNG,
                       "panels/a/wmimp_1.png": PNG, "world_models/s5_ideal.graphml": b"<g/>",
                       "ask/alice/1/wmimp_1.png": PNG, "ask/alice/session.json": b"{}",
                       "ask/alice/.lock": b"", "policy.zip": b"PK", "experience.npz": b"PK",
                       "results.json": b"{}", "training.json": b"{}", "xar-run.json": b"{}",
                       ".xar-run.log": b"", "notes.txt": b"mine",
                       "innerstudy/admin_token": b"secret-token-of-a-study",
                       "innerstudy/schedule.csv": b"participant,code", "innerstudy/study.json":
                       b"{}", "innerstudy/answers.sqlite": b"SQLite",
                       "innerstudy/images/a/situation.png": PNG,
                       "panels/.a_start.0123456789ab.png": PNG}.items():
        (root / path).parent.mkdir(parents=True, exist_ok=True)
        (root / path).write_bytes(data)
    return root.resolve()


PNG = b"\x89PNG\r\n\x1a\n"
SERVED = ["report.html", "panels/a_start.png", "panels/a/wmimp_1.png",
          "world_models/s5_ideal.graphml", "ask/alice/1/wmimp_1.png"]
NOT_SERVED = ["policy.zip", "experience.npz", "results.json", "training.json", "xar-run.json",
              ".xar-run.log", "notes.txt", "ask/alice/session.json", "ask/alice/.lock",
              "ask/default/session.json", "innerstudy/admin_token", "innerstudy/schedule.csv",
              "innerstudy/study.json", "innerstudy/answers.sqlite",
              "innerstudy/images/a/situation.png", "panels/.a_start.0123456789ab.png",
              "panels/a", "panels/", "panels/../policy.zip", "panels/a/../../policy.zip",
              "ask/../policy.zip", "ask/alice/x/wmimp_1.png", "ask/../x/1/a.png", "",
              "/etc/hostname", "report.html/", "REPORT.HTML", "panels/a_start.png.zip",
              "panels/a\x00.png", "report.html\x00"]


@pytest.mark.parametrize("path", SERVED)
def test_a_run_serves_its_report_panels_and_world_models(tmp_path, path):
    folder = run_folder(tmp_path / "tiny")
    assert run_file(folder, "tiny", path) == folder / path


@pytest.mark.parametrize("path", NOT_SERVED)
def test_a_run_serves_nothing_else(tmp_path, path):
    folder = run_folder(tmp_path / "tiny")
    with pytest.raises(UnknownRun, match="not served; a run serves report.html"):
        run_file(folder, "tiny", path)


def test_a_link_to_a_file_not_served_is_not_served(tmp_path):
    folder = run_folder(tmp_path / "tiny")
    (folder / "panels" / "policy.png").symlink_to(folder / "policy.zip")
    (folder / "panels" / "inner.png").symlink_to(folder / "innerstudy" / "admin_token")
    (folder / "panels" / "out.png").symlink_to("/etc/hostname")
    (folder / "panels" / "fine.png").symlink_to(folder / "panels" / "a_start.png")
    for name in ("policy.png", "inner.png", "out.png"):
        with pytest.raises(UnknownRun):
            run_file(folder, "tiny", f"panels/{name}")
    assert run_file(folder, "tiny", "panels/fine.png") == folder / "panels" / "a_start.png"


def test_a_served_run_answers_its_files_and_nothing_else(client, served_run):
    """The issue's own: a study inside the run, and the run's own secrets, were all a 200."""
    study = served_run / "innerstudy"
    study.mkdir(exist_ok=True)
    for name in ("admin_token", "schedule.csv", "answers.sqlite", "study.json"):
        (study / name).write_text("secret of the study")
    name = served_run.name
    for path in ("policy.zip", "experience.npz", "ask/default/session.json",
                 "innerstudy/admin_token", "innerstudy/schedule.csv",
                 "innerstudy/answers.sqlite", "results.json"):
        reply = client.get(f"/runs/{name}/{path}")
        assert reply.status_code == 404 and "secret" not in reply.text, path
        assert "not served" in assert_refused(reply)
        assert reply.headers["cache-control"] == "no-store"
    report = client.get(f"/runs/{name}/report.html")
    assert report.status_code == 200 and report.headers["cache-control"] == "no-store"
    panel = next((served_run / "panels").rglob("*.png")).relative_to(served_run)
    image = client.get(f"/runs/{name}/{panel}")
    assert image.status_code == 200 and image.headers["content-type"] == "image/png"
    assert image.content == (served_run / panel).read_bytes()
    graph = next((served_run / "world_models").glob("*.graphml")).relative_to(served_run)
    assert client.get(f"/runs/{name}/{graph}").content == (served_run / graph).read_bytes()


def test_the_page_reads_a_session_through_the_api(client, served_run):
    client.post("/api/ask", json={"question": GOOD_QUESTION, "session": "listed"})
    reply = client.get("/api/session", params={"session": "listed"})
    assert reply.status_code == 200 and reply.headers["cache-control"] == "no-store"
    assert reply.json() == {"run": served_run.name, "session": "listed", "questions": [
        {"text": GOOD_QUESTION, "scenario": "a"}]}
    assert client.get("/api/session", params={"session": "never"}).json()["questions"] == []
    assert "session" in assert_refused(client.get("/api/session", params={"session": "../x"}),
                                       400)
    assert client.get(f"/runs/{served_run.name}/ask/listed/session.json").status_code == 404
