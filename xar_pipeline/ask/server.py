"""``xar serve FOLDER...``: the ask page and ``POST /api/ask`` of run folders, and the pages
of user studies (:mod:`xar_pipeline.user_study.server`), on a local web server.

    create_app([Path("runs/paper")])   # a FastAPI app; serve(...) runs it with uvicorn

Each run folder is opened once, at start-up, and addressed by its folder name. A bad request
(an unknown run, malformed JSON, a state that cannot occur) is a 4xx with ``{"error": "<one
line>"}``, never a traceback, and the server goes on serving. The asker is not thread-safe, so
every call into it holds one lock.

Of a run folder only what the report and the ask page show is served (:data:`RUN_FILES`): its
policy, its experience, its sessions' files and a study someone prepared inside it are a 404.
Every reply says ``Cache-Control: no-store`` (:data:`REPLY_HEADERS`): a participant's page or
the admin page is not kept by a shared computer's browser.
"""

from __future__ import annotations

import errno
import json
import logging
import os
import re
import socket
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Literal
from urllib.parse import quote

from fastapi import FastAPI, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictInt, model_validator
from starlette.exceptions import HTTPException

from xar_pipeline._files import is_inside, read_bounded
from xar_pipeline.ask.questions import AskError
from xar_pipeline.ask.run_folder import open_run
from xar_pipeline.config import FILE_NAME
from xar_pipeline.errors import XarError, clipped, shown
from xar_pipeline.user_study.server import add_study, admin_login_path
from xar_pipeline.user_study.study import Study, is_study_folder

#: Bodies larger than this are refused before they are parsed: a question is about 300 bytes.
MAX_BODY_BYTES = 16_384
#: What page.html holds in place of its config: the run shown, every run served, the conditions.
PAGE_CONFIG = "{{config}}"

#: What every reply says: nothing kept by a browser or a proxy (a participant's page, the
#: admin page), no address sent on to another site, no content type guessed.
REPLY_HEADERS = {"Cache-Control": "no-store", "Referrer-Policy": "no-referrer",
                 "X-Content-Type-Options": "nosniff"}

_PART = r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,127}"  # a file or folder name: never "..", never hidden
#: The files of a run folder ``/runs/NAME/...`` serves: the report, its panels and world models,
#: and the ask page's panels (``ask/SESSION/N/``). Nothing else: the policy, the experience,
#: a session's file, a study prepared inside the folder, anything added later.
RUN_FILES = (re.compile(r"report\.html"),
             re.compile(rf"panels/(?:{_PART}/)*{_PART}\.png"),
             re.compile(rf"world_models/(?:{_PART}/)*{_PART}\.graphml"),
             re.compile(rf"ask/{FILE_NAME['pattern']}/[0-9]{{1,9}}/{_PART}\.png"))
RUN_FILES_TEXT = "report.html, panels/*.png, world_models/*.graphml, ask/SESSION/N/*.png"
MEDIA_TYPES = {".html": "text/html; charset=utf-8", ".png": "image/png",
               ".graphml": "application/xml"}
MAX_SERVED_BYTES = 256 * 2**20  # a world model of a big room is a few MB

log = logging.getLogger("xar.serve")

#: The run folders an app serves: name -> (its asker, the folder resolved).
Askers = dict[str, tuple[object, Path]]


class State(BaseModel):
    """Where the agent is, as the page's controls give it."""

    model_config = ConfigDict(extra="forbid")
    x: StrictInt
    y: StrictInt
    direction: Literal["east", "south", "west", "north"]
    key: StrictBool = False
    door_open: StrictBool = False


class AskRequest(BaseModel):
    """The body of ``POST /api/ask``: a question as text, or the fields it is made of.

    Strict types: ``"x": "2"`` or ``"key": "yes"`` is an error, not a guess.
    """

    model_config = ConfigDict(extra="forbid")
    question: str | None = Field(None, max_length=1000)  # the asker's own limit is shorter
    kind: Literal["why", "why_not"] | None = None
    action: str | None = Field(None, max_length=64)
    rather_than: str | None = Field(None, max_length=64)
    state: State | None = None
    run: str | None = Field(None, max_length=256)
    scenario: str | None = Field(None, max_length=256)
    session: str | None = Field(None, max_length=256)
    condition: str | None = Field(None, max_length=64)

    @model_validator(mode="after")
    def _one_form(self) -> AskRequest:
        fields = {"kind": self.kind, "action": self.action, "state": self.state}
        if self.question is not None:
            given = [name for name in (*fields, "rather_than")
                     if getattr(self, name) is not None]
            if given:
                raise ValueError(f"give either 'question' or the fields kind, action and state, "
                                 f"not both (also given: {', '.join(given)})")
        elif None in fields.values():
            missing = [name for name, value in fields.items() if value is None]
            raise ValueError(f"give 'question' (a text) or kind, action and state; missing: "
                             f"{', '.join(missing)}")
        return self

    def text(self, asker) -> str:
        """The question as the asker reads it: the text, or the fields in its world's words."""
        if self.question is not None:
            return self.question
        if not hasattr(asker, "question_text"):
            raise AskError(f"run {asker.name!r}: its study has no room to point at; ask it by "
                           "text ('question')")
        s = self.state
        return asker.question_text(self.kind, self.action, s.x, s.y, s.direction, s.key,
                                   s.door_open, self.rather_than, self.scenario)


class ServeError(XarError):
    """The server cannot listen where it was asked to (a port in use, an unknown host)."""


class UnknownRun(XarError):
    """A request names a run, or a file of one, that this server does not serve (404)."""


def one_line(text: str) -> str:
    """``text`` with its whitespace runs (newlines too) made single spaces, cut short."""
    return clipped(" ".join(str(text).split()), 300)


def error_reply(status: int, message: object) -> JSONResponse:
    # the headers here too: a 500 is answered outside the middleware that adds them
    return JSONResponse({"error": one_line(message)}, status_code=status,
                        headers=REPLY_HEADERS)


def validation_message(exc: RequestValidationError) -> str:
    """FastAPI's list of validation errors as one line: ``state.x: Input should be ...``."""
    parts = []
    for error in exc.errors():
        where = ".".join(str(part) for part in error.get("loc", ())[1:]) or "body"
        message = error.get("msg", "invalid").removeprefix("Value error, ")
        kind, given = error.get("type"), error.get("input")
        if kind == "json_invalid":
            message = f"malformed JSON ({error.get('ctx', {}).get('error', 'cannot be read')})"
            where = None
        elif isinstance(given, bytes):  # a body FastAPI did not read as JSON
            message, where = "send a JSON object, with Content-Type: application/json", None
        elif kind == "missing" and where == "body":
            message, where = "a JSON object is required", None
        elif kind not in ("missing", "value_error"):  # a value_error's input is the whole body
            message += f" (got {shown(given)})"
        parts.append(f"{where}: {message}" if where else message)
    return "; ".join(parts) or "invalid request"


def create_app(folders: list[Path]) -> FastAPI:
    """The app serving ``folders``, each a run folder or a study folder (one with a
    ``study.json``), each opened now: a bad folder is an :class:`~xar_pipeline.errors.XarError`
    of one line."""
    askers, studies = open_folders(folders)
    lock = threading.Lock()  # one for all: the askers share torch's process-wide state
    app = FastAPI(title="xar: ask the robot", docs_url=None, redoc_url=None, openapi_url=None)
    add_error_handlers(app)
    add_page_routes(app, askers, studies)
    add_ask_routes(app, askers, studies, lock)
    add_run_files(app, askers, studies)
    for study in studies.values():
        add_study(app, study)
    return app


def open_folders(folders: list[Path]) -> tuple[Askers, dict[str, Study]]:
    """``folders`` opened, by name: ``{name: (asker, resolved run folder)}`` of the run folders
    and ``{name: Study}`` of the study folders; an :class:`AskError` for no folder, a name that
    cannot be part of a URL, or two folders of one name."""
    if not folders:
        raise AskError("no run or study folder given; serve at least one")
    askers, studies = {}, {}
    for folder in folders:
        opened = Study(folder) if is_study_folder(folder) else open_run(Path(folder))
        name = opened.name
        if not re.fullmatch(FILE_NAME["pattern"], name):  # it is part of every URL
            raise AskError(f"{folder}: a folder served is addressed by its name, and {name!r} "
                           "is not one; allowed: letters, digits, _ and -")
        if name in askers or name in studies:
            raise AskError(f"two folders are named {name!r}; each is addressed by its name, so "
                           "rename one")
        if isinstance(opened, Study):
            studies[name] = opened
        else:
            askers[name] = (opened, Path(folder).resolve())
    return askers, studies


def asker_of(askers: Askers, studies: dict[str, Study], name: str | None):
    """The asker of run ``name`` (``None``: the only run served); an :class:`UnknownRun` for a
    run not served, an :class:`AskError` for ``None`` when several are."""
    if not askers:
        raise UnknownRun("this server serves no run folder, only studies "
                         f"({', '.join(studies)})")
    if name is None:
        if len(askers) == 1:
            return next(iter(askers.values()))[0]
        raise AskError(f"this server serves {len(askers)} runs ({', '.join(askers)}); "
                       "name one with 'run'")
    if name not in askers:
        raise UnknownRun(f"run {shown(name)} is not served here; served: "
                         f"{', '.join(askers)}")
    return askers[name][0]


def run_url(name: str, path: str) -> str:
    """The URL of ``path`` in run ``name``'s folder, as :func:`add_run_files` serves it."""
    return f"/runs/{quote(name)}/{quote(path)}"


def add_error_handlers(app: FastAPI) -> None:
    """Every error a one-line ``{"error": ...}`` reply: 404 for an unknown run, 400 for a bad
    question, 422 for a malformed body, the status of an HTTP error, 500 (logged) for a bug;
    and a body without a Content-Length (411) or over :data:`MAX_BODY_BYTES` (413) refused."""

    @app.exception_handler(UnknownRun)
    def _unknown_run(request: Request, exc: UnknownRun):
        return error_reply(404, exc)

    @app.exception_handler(XarError)
    def _bad_question(request: Request, exc: XarError):
        return error_reply(400, exc)

    @app.exception_handler(RequestValidationError)
    def _malformed(request: Request, exc: RequestValidationError):
        return error_reply(422, validation_message(exc))

    @app.exception_handler(HTTPException)
    def _http_error(request: Request, exc: HTTPException):
        return error_reply(exc.status_code, f"{request.url.path}: {exc.detail}")

    @app.exception_handler(Exception)
    def _bug(request: Request, exc: Exception):
        # the traceback stays in the log (handlers run after the exception is handled)
        log.error("while answering %s", request.url.path, exc_info=exc)
        return error_reply(500, f"internal error ({type(exc).__name__}); the server log has "
                                "the details")

    @app.middleware("http")
    async def _limit_body(request: Request, call_next):
        if "transfer-encoding" in request.headers:  # a chunked body has no length to check
            return error_reply(411, "send the body with a Content-Length (at most "
                                    f"{MAX_BODY_BYTES} bytes), not chunked")
        size = request.headers.get("content-length", "0")
        if not size.isdigit() or int(size) > MAX_BODY_BYTES:
            return error_reply(413, f"a request body of {clipped(size, 20)} bytes; allowed: at "
                                    f"most {MAX_BODY_BYTES}")
        return await call_next(request)

    @app.middleware("http")  # added last, so outermost: on the replies above too
    async def _reply_headers(request: Request, call_next):
        reply = await call_next(request)
        reply.headers.update(REPLY_HEADERS)
        return reply


def add_page_routes(app: FastAPI, askers: Askers, studies: dict[str, Study]) -> None:
    """``GET /``: the ask page of a run, its config filled in (studies only: a redirect to the
    first study's page); ``GET /api/runs``: the runs served and their reports."""
    first = next(iter(askers), None)
    page = Path(__file__).with_name("page.html").read_text(encoding="utf-8")

    @app.get("/", response_class=HTMLResponse)
    def ask_page(run: str | None = Query(None, max_length=256)):
        if first is None:  # studies only: their participants' way in
            return RedirectResponse(f"/studies/{quote(next(iter(studies)))}/", status_code=303)
        asker = asker_of(askers, studies, first if run is None else run)
        config = json.dumps({"run": asker.name, "runs": list(askers), "scenarios": list(
            asker.scenarios), "has_room": hasattr(asker, "room"),
            "conditions": list(getattr(asker, "conditions", ()))})
        return HTMLResponse(page.replace(PAGE_CONFIG, config.replace("<", "\\u003c")))

    @app.get("/api/runs")
    def runs():
        return {"runs": [{"name": name, "report": run_url(name, "report.html")}
                         for name in askers]}


def add_ask_routes(app: FastAPI, askers: Askers, studies: dict[str, Study],
                   lock: threading.Lock) -> None:
    """``GET /api/room``: a run's room to draw; ``GET /api/session``: a session's questions
    so far; ``POST /api/ask``: a question's answer, its panels as URLs. Every call into an
    asker holds ``lock``."""

    @app.get("/api/room")
    def room(run: str | None = Query(None, max_length=256),
             scenario: str | None = Query(None, max_length=256)):
        asker = asker_of(askers, studies, run)
        if not hasattr(asker, "room"):  # the tabular studies' states are names, not cells
            raise AskError(f"run {asker.name!r}: its study has no room to draw; ask it by text "
                           "({\"question\": \"why ... at ...?\"})")
        with lock:
            return asker.room(scenario)

    @app.get("/api/session")
    def session(session: str = Query(max_length=256),
                run: str | None = Query(None, max_length=256)):
        asker = asker_of(askers, studies, run)
        return {"run": asker.name, "session": session,
                "questions": session_questions(askers[asker.name][1], session)}

    @app.post("/api/ask")
    def ask(body: AskRequest):
        asker = asker_of(askers, studies, body.run)
        text = body.text(asker)
        with lock:
            answer = asker.ask(text, scenario=body.scenario, condition=body.condition,
                               session=body.session).to_dict()
        for condition in (answer.get("conditions") or {}).values():
            condition["panels"] = [run_url(asker.name, path) for path in condition["panels"]]
        return {"run": asker.name, **answer}


def session_questions(folder: Path, session: str) -> list[dict]:
    """The questions asked so far in ``session`` of the run in ``folder``, each ``{"text",
    "scenario"}`` (none before the first): what the ask page lists, and all it is told of
    ``RUN/ask/SESSION/session.json``, which is not served itself."""
    if not re.fullmatch(FILE_NAME["pattern"], session):  # it names a folder of the run
        raise AskError(f"session: got {shown(session)}; allowed: {FILE_NAME['pattern_text']}")
    from xar_pipeline.ask.scenario import ASK_FOLDER, SESSION_FILE, read_session

    entries = read_session(folder, folder / ASK_FOLDER / session / SESSION_FILE)
    return [{"text": e["text"], "scenario": e["scenario"]} for e in entries]


def add_run_files(app: FastAPI, askers: Askers, studies: dict[str, Study]) -> None:
    """``GET /runs/NAME/PATH``: the file ``PATH`` of a run folder, if :data:`RUN_FILES` allows
    it (:func:`run_file`); anything else is a 404."""

    @app.get("/runs/{name}/{path:path}")
    def run_files(name: str, path: str):
        asker_of(askers, studies, name)  # an UnknownRun for a run not served
        found = run_file(askers[name][1], name, path)
        try:  # one open: no FIFO, nothing swapped in since the check
            data = read_bounded(found, MAX_SERVED_BYTES, XarError, "file", "a file",
                                inside=askers[name][1])
        except XarError:  # its reason names the server's own folders: not the client's
            raise UnknownRun(f"{shown(path)} of run {name}: no such file") from None
        return Response(data, media_type=MEDIA_TYPES[found.suffix])


def run_file(folder: Path, name: str, path: str) -> Path:
    """The file ``path`` names in run ``name``'s folder ``folder`` (resolved), or an
    :class:`UnknownRun` (404): a path :data:`RUN_FILES` does not allow, or one that leads, by
    a link, out of the folder or to a file it does not allow (``panels/x.png`` to
    ``policy.zip``)."""
    found = Path(os.path.realpath(folder / path)) if _allowed(path) else folder
    real = found.relative_to(folder).as_posix() if is_inside(found, folder) else ""
    if not _allowed(real):  # what the path names, its links followed
        raise UnknownRun(f"{shown(path)} of run {name}: not served; a run serves "
                         f"{RUN_FILES_TEXT}")
    return found


def _allowed(path: str) -> bool:
    return any(pattern.fullmatch(path) for pattern in RUN_FILES)


@contextmanager
def running(app: FastAPI, host: str = "127.0.0.1") -> Iterator[str]:
    """Serve ``app`` from a background thread on a free port of ``host``; yield its base URL
    (``http://127.0.0.1:PORT``) and stop the server on leaving. For tests and benchmarks that
    need a real server, not an in-process client."""
    import uvicorn

    server = uvicorn.Server(uvicorn.Config(app, host=host, port=0, log_level="warning"))
    thread = threading.Thread(target=server.run, name="xar-serve", daemon=True)
    thread.start()
    try:
        while not server.started:
            if not thread.is_alive():
                raise RuntimeError(f"the server did not start on {host}")
            time.sleep(0.02)
        port = server.servers[0].sockets[0].getsockname()[1]
        yield f"http://{host}:{port}"
    finally:
        server.should_exit = True
        thread.join(timeout=30)


def serve(folders: list[Path], host: str = "127.0.0.1", port: int = 8000) -> None:
    """Open the run and study folders and serve them until interrupted (Ctrl-C). The port
    is bound first, so one in use is a :class:`ServeError` of one line, not uvicorn's log."""
    import uvicorn

    app = create_app(folders)
    listening = bound_socket(host, port)
    where, port = f"[{host}]" if ":" in host else host, listening.getsockname()[1]
    url = f"http://{where}:{port}"
    studies = [Path(f) for f in folders if is_study_folder(f)]
    runs = len(folders) - len(studies)
    served = [f"{n} {one if n == 1 else many}" for n, one, many in
              ((runs, "run folder", "run folders"), (len(studies), "study", "studies")) if n]
    print(f"xar serve: {url}/ ({', '.join(served)}); Ctrl-C stops it", flush=True)
    for study in studies:
        name = study.resolve().name
        print(f"  study {quote(name)}: participants open {url}/studies/{quote(name)}/p/CODE "
              f"(codes in {study / 'schedule.csv'}); progress: log in once at "
              f"{url}{admin_login_path(app, name)} (or at {url}/studies/{quote(name)}/admin/"
              f"login with the token in {study / 'admin_token'})", flush=True)
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning"))
    try:
        server.run(sockets=[listening])
    except KeyboardInterrupt:  # uvicorn re-raises the Ctrl-C it stopped on: the way to stop
        pass
    print("xar serve: stopped", flush=True)


def bound_socket(host: str, port: int) -> socket.socket:
    """A listening socket on ``host:port``, or a :class:`ServeError` saying why not."""
    if not 0 <= port <= 65535:
        raise ServeError(f"--port {port}: not a port; allowed: 0..65535")
    # IPPROTO_TCP: asyncio turns on TCP_NODELAY only for sockets of that proto; without it
    # every reply after the first on a kept-alive connection waited ~40 ms (Nagle)
    listening = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET,
                              socket.SOCK_STREAM, socket.IPPROTO_TCP)
    listening.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn's own
    try:
        listening.bind((host, port))
        listening.listen()
    except OSError as exc:
        listening.close()
        hint = "; pick another with --port" if exc.errno == errno.EADDRINUSE else ""
        raise ServeError(f"cannot listen on {host}:{port}: {exc.strerror or exc}{hint}"
                         ) from None
    return listening
