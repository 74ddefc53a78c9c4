"""How long the robot takes to answer a question (issue 17), three ways.

    .venv/bin/python benchmarks/ask_latency.py [RUN] [--questions 100] [--seed 0]  # runs/paper

Draws questions with a fixed seed from the first scenario's room (every floor cell, direction,
key held or not, door open or not, action, "why" or "why not"; the ones the asker refuses,
a state that cannot occur, are skipped) and answers each in a scratch copy of RUN, so the run
folder gets no ``ask/`` panels:

(a) in process, ``open_run(RUN).ask``: what ``xar ask`` runs; ``open_run`` timed on its own;
(b) ``POST /api/ask`` to a real uvicorn server on loopback (started in a thread, the app's
    start-up timed on its own), over one kept-alive HTTP connection;
(c) one ``xar ask RUN QUESTION`` subprocess, end to end (Python's start and imports included).

Prints the first answer's and the median later answer's seconds, and each in units
(``machine_unit.py``) measured right after.
"""

from __future__ import annotations

import argparse
import http.client
import json
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from urllib.parse import urlsplit

from machine_unit import unit_seconds

from xar_pipeline.ask import AskError, open_run, question_text
from xar_pipeline.ask.server import create_app, running


def draw_questions(room: dict, seed: int):
    """Every question the room's controls can make, in an order drawn with ``seed``."""
    cells = [(x, y) for y, row in enumerate(room["cells"]) for x, kind in enumerate(row)
             if kind in ("floor", "door")]
    questions = [question_text(kind, action, x, y, direction, key, door)
                 for x, y in cells for direction in room["directions"]
                 for key in (False, True) for door in (False, True)
                 for action in room["actions"] for kind in ("why", "why_not")]
    random.Random(seed).shuffle(questions)
    return questions


def answerable(asker, candidates, wanted: int, session: str):
    """The first ``wanted`` of ``candidates`` the asker answers, each answer's seconds, and
    how many it refused before."""
    chosen, seconds, refused = [], [], 0
    for question in candidates:
        started = time.perf_counter()
        try:
            asker.ask(question, session=session)
        except AskError:
            refused += 1
            continue
        seconds.append(time.perf_counter() - started)
        chosen.append(question)
        if len(chosen) == wanted:
            break
    return chosen, seconds, refused


def post_seconds(base_url: str, questions, session: str):
    """Seconds of each ``POST /api/ask`` of ``questions``, over one HTTP connection."""
    where = urlsplit(base_url)
    connection = http.client.HTTPConnection(where.hostname, where.port, timeout=300)
    seconds = []
    for question in questions:
        body = json.dumps({"question": question, "session": session})
        started = time.perf_counter()
        connection.request("POST", "/api/ask", body, {"Content-Type": "application/json"})
        reply = connection.getresponse()
        data = reply.read()
        seconds.append(time.perf_counter() - started)
        if reply.status != 200:
            raise SystemExit(f"POST /api/ask {question!r}: {reply.status} {data[:200]!r}")
    connection.close()
    return seconds


def summary(label: str, seconds, unit: float) -> str:
    first, later = seconds[0], statistics.median(seconds[1:]) if len(seconds) > 1 else float("nan")
    return (f"  {label:<32} first {first:6.2f} s ({first / unit:.3f} units)   median of the "
            f"{len(seconds) - 1} later {later:6.3f} s ({later / unit:.4f} units)")


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run", nargs="?", default="runs/paper")
    parser.add_argument("--questions", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="xar-ask-latency-") as scratch:
        run = Path(shutil.copytree(args.run, Path(scratch) / Path(args.run).resolve().name,
                                   ignore=shutil.ignore_patterns("ask")))
        started = time.perf_counter()
        asker = open_run(run)
        opened = time.perf_counter() - started
        questions, in_process, refused = answerable(asker, draw_questions(asker.room(), args.seed),
                                           args.questions, "bench-in-process")
        del asker

        started = time.perf_counter()
        app = create_app([run])
        app_start = time.perf_counter() - started
        with running(app) as url:
            over_http = post_seconds(url, questions, "bench-http")

        command = [sys.executable, "-m", "xar_pipeline.cli", "ask", str(run), questions[0],
                   "--session", "bench-cli"]
        started = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True)
        cli = time.perf_counter() - started
        if done.returncode != 0:
            raise SystemExit(f"xar ask: exit {done.returncode}: {done.stderr.strip()}")
    unit = unit_seconds()
    print(f"{args.run}: {len(questions)} questions answered, {refused} refused on the way "
          f"(seed {args.seed}); unit {unit:.1f} s for 100,000 random DoorKey-8x8 steps")
    print(f"  open_run                         {opened:6.2f} s ({opened / unit:.3f} units)")
    print(summary("(a) asker.ask, in process", in_process, unit))
    print(f"  create_app (opens the run)       {app_start:6.2f} s ({app_start / unit:.3f} units)")
    print(summary("(b) POST /api/ask, uvicorn", over_http, unit))
    print(f"  (c) xar ask subprocess           {cli:6.2f} s ({cli / unit:.3f} units), "
          "process start, open_run and one answer")


if __name__ == "__main__":
    main(sys.argv[1:])
