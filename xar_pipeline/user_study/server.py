"""A study's routes in ``xar serve``'s app, under ``/studies/NAME/``:

- ``GET p/CODE``: the participant's current page (410 once they have finished);
- ``POST p/CODE``: one page's answers, as the page's form sends them; stored (committed to
  SQLite) before the reply, a 303 back to ``p/CODE``, which then shows the next page: a
  reload or a "back" never sends a page twice, and one sent twice stores it once;
- ``GET ``: a form to type a code; ``GET start?code=CODE``: on to that participant's page;
- ``GET admin``: progress, for the holder of ``STUDY/admin_token``: sent as an
  ``X-Xar-Admin-Token`` or ``Authorization: Bearer`` header, or the cookie a login sets (403
  without it; never ``?token=``, which a browser's history and a server's log keep);
- ``GET admin/login?token=NONCE``: the one-time login link ``xar serve`` prints: it sets the
  admin cookie (HttpOnly, SameSite=Strict) and leads on to ``admin``, once (:class:`AdminLogin`);
  ``GET admin/login`` without it: a form for the token, ``POST admin/login`` its answer;
- ``GET images/...``: the study's pictures (only that folder: the schedule, the codes and the
  token are never served).

A refused request gets the status :class:`~xar_pipeline.user_study.study.Refused` gives and a
page naming what was wrong, and changes nothing.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import threading
from urllib.parse import parse_qs, quote

from fastapi import FastAPI, Query, Request
from fastapi.responses import HTMLResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles
from starlette.concurrency import run_in_threadpool

from xar_pipeline.user_study.pages import (
    admin_page,
    code_page,
    error_page,
    finished_page,
    login_page,
    participant_page,
)
from xar_pipeline.user_study.study import Refused, Study

FORM_TYPE = "application/x-www-form-urlencoded"
MAX_FORM_FIELDS = 100
FINISHED = "You have answered every question of this study. Thank you for taking part."
ADMIN_HEADER = "X-Xar-Admin-Token"
ADMIN_COOKIE = "xar_admin"
NEEDS_TOKEN = ("the admin page needs the study's token (the file admin_token in the study "
               "folder): open the login link xar serve printed, log in at admin/login, or "
               f"send it as an {ADMIN_HEADER} or Authorization: Bearer header")


class AdminLogin:
    """A study's one-time login link, ``admin/login?token=NONCE``. The nonce is drawn when
    the app is made and kept in its memory only (each ``xar serve`` prints a new one); the
    first request that shows it spends it, so a link left in a history or a log lets no one
    else in."""

    def __init__(self):
        self.nonce: str | None = secrets.token_urlsafe(24)
        self._lock = threading.Lock()  # two requests with the link: one gets in

    def spend(self, given: str) -> bool:
        """Whether ``given`` is the nonce, not spent yet; if so, it is spent now."""
        with self._lock:
            if self.nonce is None or not hmac.compare_digest(given.encode(),
                                                             self.nonce.encode()):
                return False
            self.nonce = None
            return True


def admin_login_path(app: FastAPI, name: str) -> str | None:
    """The path of study ``name``'s one-time login link in ``app`` (None once it is spent)."""
    login = app.state.admin_logins[name]
    return None if login.nonce is None else \
        f"/studies/{quote(name)}/admin/login?token={login.nonce}"


def admin_cookie(study: Study) -> str:
    """The admin cookie's value: a MAC of the study's id under its token, so a server
    restarted keeps its admin logged in, and a new token logs every browser out."""
    return hmac.new(study.admin_token.encode(), f"xar admin {study.id}".encode(),
                    hashlib.sha256).hexdigest()


def is_admin(request: Request, study: Study) -> bool:
    """Whether ``request`` carries the study's token (a header) or its admin cookie."""
    scheme, _, bearer = request.headers.get("authorization", "").partition(" ")
    given = [request.headers.get(ADMIN_HEADER, ""),
             bearer.strip() if scheme.lower() == "bearer" else ""]
    if any(_same(token, study.admin_token) for token in given if token):
        return True
    cookie = request.cookies.get(ADMIN_COOKIE, "")
    return bool(cookie) and _same(cookie, admin_cookie(study))


def _same(given: str, expected: str) -> bool:
    return hmac.compare_digest(given.encode(), expected.encode())  # in constant time


def add_study(app: FastAPI, study: Study) -> str:
    """Add ``study``'s routes to ``app``; returns their base path, ``/studies/NAME``."""
    base = f"/studies/{quote(study.name)}"

    def refused(exc: Refused, code: str | None = None) -> HTMLResponse:
        """The refusal's page; for a participant's own code, with the way back to their page."""
        known = code is not None and exc.status != 404
        return HTMLResponse(error_page(exc.status, str(exc), f"{base}/p/{quote(code)}"
                                       if known else None), status_code=exc.status)

    @app.get(f"{base}/p/{{code}}", response_class=HTMLResponse)
    def participant(code: str):
        try:
            _, step = study.where(code)
        except Refused as exc:
            return refused(exc)
        if step is None:
            return HTMLResponse(finished_page(FINISHED), status_code=410)
        return HTMLResponse(participant_page(study, code, step, base))

    @app.post(f"{base}/p/{{code}}")
    async def answer(code: str, request: Request):
        if request.headers.get("content-type", "").split(";")[0].strip() != FORM_TYPE:
            return refused(Refused(415, f"send the page's form ({FORM_TYPE})"))
        try:
            form = parse_qs((await request.body()).decode("utf-8"), keep_blank_values=True,
                            max_num_fields=MAX_FORM_FIELDS)
        except (UnicodeDecodeError, ValueError) as exc:
            return refused(Refused(400, f"the form cannot be read ({exc}); reload the page"))
        try:
            await run_in_threadpool(study.submit, code, form)  # SQLite blocks: not on the loop
        except Refused as exc:
            return refused(exc, code)
        return RedirectResponse(f"{base}/p/{quote(code)}", status_code=303)

    @app.get(f"{base}/", response_class=HTMLResponse)
    def enter_code():
        return HTMLResponse(code_page(f"{base}/start"))

    @app.get(f"{base}/start")
    def start(code: str = ""):  # its pattern (Study.participant) bounds it
        try:
            study.participant(code.strip())
        except Refused as exc:
            return refused(exc)
        return RedirectResponse(f"{base}/p/{quote(code.strip())}", status_code=303)

    @app.get(f"{base}/admin", response_class=HTMLResponse)
    def admin(request: Request):
        if not is_admin(request, study):
            return refused(Refused(403, NEEDS_TOKEN))
        return HTMLResponse(admin_page(study, study.progress(), study.seen_counts(), base))

    add_login(app, study, base)
    app.mount(f"{base}/images", StaticFiles(directory=study.folder / "images"),
              name=f"study-{study.name}")
    return base


def add_login(app: FastAPI, study: Study, base: str) -> None:
    """``GET admin/login?token=NONCE`` (the one-time link), ``GET admin/login`` (a form for
    the token) and ``POST admin/login`` (the form's answer): each way in sets the admin cookie
    and leads on to the admin page, whose address then holds no secret."""
    login = AdminLogin()
    if not hasattr(app.state, "admin_logins"):
        app.state.admin_logins = {}
    app.state.admin_logins[study.name] = login

    def logged_in() -> RedirectResponse:
        reply = RedirectResponse(f"{base}/admin", status_code=303)
        reply.set_cookie(ADMIN_COOKIE, admin_cookie(study), path=base, httponly=True,
                         samesite="strict")
        return reply

    def form(status: int = 200, message: str | None = None) -> HTMLResponse:
        return HTMLResponse(login_page(f"{base}/admin/login", message), status_code=status)

    @app.get(f"{base}/admin/login", response_class=HTMLResponse)
    def login_link(token: str = Query("", max_length=256)):
        if not token:
            return form()
        if not login.spend(token):
            return form(403, "this login link was used before, or is not this server's (each "
                             "xar serve prints a new one); log in with the study's token")
        return logged_in()

    @app.post(f"{base}/admin/login", response_class=HTMLResponse)
    async def login_form(request: Request):
        if request.headers.get("content-type", "").split(";")[0].strip() != FORM_TYPE:
            return form(415, f"send the login form ({FORM_TYPE})")
        try:
            fields = parse_qs((await request.body()).decode("utf-8", "replace"),
                              max_num_fields=MAX_FORM_FIELDS)
        except ValueError:  # more fields than any form of ours sends
            return form(400, "the form cannot be read; reload the page")
        if not _same((fields.get("token") or [""])[0].strip(), study.admin_token):
            return form(403, "not the study's token (the file admin_token in the study "
                             "folder)")
        return logged_in()
