"""The admin page's token never travels in an address (issue 27, row 3): it is a header, or a
cookie set by a one-time login link or by the login form; every reply of the server says
``Cache-Control: no-store``. On a study prepared from a hand-made run (fast)."""

import http.client
import re
import signal
import subprocess
import sys

import pytest
from fastapi.testclient import TestClient

from tests.user_study.conftest import codes, error_message, page_url, spec
from tests.user_study.handmade import handmade_run
from xar_pipeline.ask.server import REPLY_HEADERS, bound_socket, create_app
from xar_pipeline.user_study.prepare import prepare_study
from xar_pipeline.user_study.server import ADMIN_COOKIE, admin_cookie, admin_login_path
from xar_pipeline.user_study.study import Study


@pytest.fixture(scope="module")
def template(tmp_path_factory):
    root = tmp_path_factory.mktemp("admin")
    return prepare_study(handmade_run(root / "run"), root / "st", participants=6)


@pytest.fixture
def study(template, tmp_path):
    import shutil

    return shutil.copytree(template, tmp_path / "st")


@pytest.fixture
def app(study):
    return create_app([study])


@pytest.fixture
def client(app):
    return TestClient(app, follow_redirects=False)


def token_of(study):
    return (study / "admin_token").read_text(encoding="utf-8").strip()


def admin(study):
    return f"/studies/{study.name}/admin"


def assert_progress(reply):
    assert reply.status_code == 200, reply.text
    assert "6 participants: 0 finished" in reply.text


def assert_refused(reply, status=403):
    assert reply.status_code == status, reply.text
    assert "p001" not in reply.text and "/p/" not in reply.text  # no participant's link
    return error_message(reply)


def test_the_token_as_a_header(client, study):
    token = token_of(study)
    assert_progress(client.get(admin(study), headers={"X-Xar-Admin-Token": token}))
    assert_progress(client.get(admin(study), headers={"Authorization": f"Bearer {token}"}))
    for headers in ({"X-Xar-Admin-Token": token[:-1]}, {"X-Xar-Admin-Token": ""},
                    {"Authorization": f"Basic {token}"}, {"Authorization": token},
                    {"X-Xar-Admin-Token": ("\u00e9" * 24).encode("latin-1")}, {}):
        message = assert_refused(client.get(admin(study), headers=headers))
        assert "admin_token" in message and "X-Xar-Admin-Token" in message


def test_the_token_in_the_address_is_refused(client, study):
    """``?token=`` was the way in: a browser's history and any log kept it."""
    assert_refused(client.get(admin(study), params={"token": token_of(study)}))


def test_the_one_time_link_sets_the_cookie_and_works_once(client, app, study):
    link = admin_login_path(app, study.name)
    assert link.startswith(f"/studies/{study.name}/admin/login?token=")
    assert token_of(study) not in link  # a nonce, not the token
    reply = client.get(link)
    assert reply.status_code == 303 and reply.headers["location"] == admin(study)
    cookie = reply.headers["set-cookie"]
    assert cookie.startswith(f"{ADMIN_COOKIE}={admin_cookie(Study(study))};")
    for attribute in ("HttpOnly", "SameSite=strict", f"Path=/studies/{study.name}"):
        assert attribute.lower() in cookie.lower(), cookie
    assert_progress(client.get(admin(study)))  # the client keeps the cookie
    assert admin_login_path(app, study.name) is None  # spent
    other = TestClient(app, follow_redirects=False)
    message = assert_refused(other.get(link))  # the same link again: no way in
    assert "used before" in message
    assert_refused(other.get(admin(study)))


def test_a_wrong_or_made_up_cookie_is_refused(client, study):
    right = admin_cookie(Study(study))
    one_off = right[:-1] + ("1" if right[-1] == "0" else "0")  # never the right one by chance
    for value in ("", "x", one_off, token_of(study)):
        client.cookies.set(ADMIN_COOKIE, value)
        assert_refused(client.get(admin(study)))
    client.cookies.set(ADMIN_COOKIE, admin_cookie(Study(study)))
    assert_progress(client.get(admin(study)))


def test_a_new_token_logs_every_browser_out(client, study):
    client.cookies.set(ADMIN_COOKIE, admin_cookie(Study(study)))
    (study / "admin_token").write_text("a new password of some length\n", encoding="utf-8")
    fresh = TestClient(create_app([study]), follow_redirects=False)
    fresh.cookies.set(ADMIN_COOKIE, client.cookies.get(ADMIN_COOKIE))
    assert_refused(fresh.get(admin(study)))


def test_the_login_form(client, study):
    form = client.get(f"{admin(study)}/login")
    assert form.status_code == 200 and 'type="password" name="token"' in form.text
    wrong = client.post(f"{admin(study)}/login", data={"token": "guess"})
    assert "not the study's token" in assert_refused(wrong)
    assert "set-cookie" not in wrong.headers
    reply = client.post(f"{admin(study)}/login", data={"token": token_of(study)})
    assert reply.status_code == 303 and reply.headers["location"] == admin(study)
    assert_progress(client.get(admin(study)))
    assert client.post(f"{admin(study)}/login", json={"token": "x"}).status_code == 415


def test_every_reply_says_no_store(client, study):
    base = f"/studies/{study.name}"
    image = spec(study)["scenarios"][0]["situation"]
    replies = [client.get(f"{base}/"), client.get(page_url(study, codes(study)["p001"])),
               client.get(f"{base}/{image}"), client.get(f"{base}/start?code=nope"),
               client.get(admin(study)), client.get(f"{base}/admin/login"),
               client.get("/nothing"), client.get(f"{base}/schedule.csv"),
               client.post(page_url(study, codes(study)["p001"]), content=b"x" * 20_000,
                           headers={"content-type": "application/x-www-form-urlencoded"}),
               client.get("/")]
    statuses = [reply.status_code for reply in replies]
    assert statuses == [200, 200, 200, 404, 403, 200, 404, 404, 413, 303]
    for reply in replies:
        for name, value in REPLY_HEADERS.items():
            assert reply.headers.get(name) == value, (reply.request.url, name)


@pytest.mark.slow  # starts xar serve
def test_xar_serve_prints_a_login_link_that_works_once(study):
    probe = bound_socket("127.0.0.1", 0)
    port = probe.getsockname()[1]
    probe.close()
    server = subprocess.Popen([sys.executable, "-m", "xar_pipeline.cli", "serve", str(study),
                               "--port", str(port)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    try:
        lines = [server.stdout.readline(), server.stdout.readline()]
        found = re.search(r"log in once at http://127\.0\.0\.1:\d+(/\S+)", lines[1])
        assert found and token_of(study) not in "".join(lines), lines
        replies = []
        for _ in range(2):
            connection = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
            connection.request("GET", found[1])
            reply = connection.getresponse()
            replies.append((reply.status, reply.getheader("location"),
                            reply.getheader("set-cookie") or "", reply.getheader("cache-control")))
            connection.close()
        server.send_signal(signal.SIGINT)
        server.communicate(timeout=60)
    finally:
        if server.poll() is None:
            server.kill()
            server.wait()
    (status, location, cookie, cache), again = replies
    assert (status, location, cache) == (303, admin(study), "no-store")
    assert cookie.startswith(f"{ADMIN_COOKIE}=") and "httponly" in cookie.lower()
    assert again[0] == 403 and not again[2]  # the link is spent
