"""A study's routes in ``xar serve``'s app, under ``/studies/NAME/``:

- ``GET p/CODE``: the participant's current page (410 once they have finished);
- ``POST p/CODE``: one page's answers, as the page's form sends them; stored (committed to
  SQLite) before the reply, a 303 back to ``p/CODE``, which then shows the next page: a
  reload or a "back" never sends a page twice, and one sent twice stores it once;
- ``GET ``: a form to type a code; ``GET start?code=CODE``: on to that participant's page;
- ``GET admin``: progress, for the holder of ``STUDY/admin_token`` (``?token=`` or an
  ``Authorization: Bearer`` header; 403 without it);
- ``GET images/...``: the study's pictures (only that folder: the schedule, the codes and the
  token are never served).

A refused request gets the status :class:`~xar_pipeline.user_study.study.Refused` gives and a
page naming what was wrong, and changes nothing.
"""

from __future__ import annotations

import secrets
from urllib.parse import parse_qs, quote

from fastapi import FastAPI, Request
from fastapi.responses import HTMLResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles
from starlette.concurrency import run_in_threadpool

from xar_pipeline.user_study.pages import (
    admin_page,
    code_page,
    error_page,
    finished_page,
    participant_page,
)
from xar_pipeline.user_study.study import Refused, Study

FORM_TYPE = "application/x-www-form-urlencoded"
MAX_FORM_FIELDS = 100
FINISHED = "You have answered every question of this study. Thank you for taking part."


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
    def admin(request: Request, token: str = ""):
        scheme, _, bearer = request.headers.get("authorization", "").partition(" ")
        given = token or (bearer.strip() if scheme.lower() == "bearer" else "")
        if not secrets.compare_digest(given.encode(), study.admin_token.encode()):
            return refused(Refused(403, "the admin page needs the study's token (the file "
                                        "admin_token in the study folder): ?token=..."))
        return HTMLResponse(admin_page(study, study.progress(), study.seen_counts(), base))

    app.mount(f"{base}/images", StaticFiles(directory=study.folder / "images"), name=f"study-{study.name}")
    return base
