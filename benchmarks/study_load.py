"""A user study under load, with its server killed (SIGKILL) in the middle: nothing a
participant was told is stored may be lost, and nothing else may be stored.

    .venv/bin/python benchmarks/study_load.py [--run RUN] [--clients 50] [--seconds 60]
        [--kill-at SECONDS] [--participants N] [--out STUDY] [--seed 0]

Prepares a study from RUN (default: a tiny run of tests/tiny_manifest.py's TINY manifest,
trained into a temporary folder first) with enough participants that none runs out, and
starts ``xar serve STUDY --port PORT`` as a subprocess on a free loopback port. ``--clients``
threads, each a simulated participant with its own HTTP client, take a fresh participant code
each and loop: GET the page, parse its form, choose answers with a seeded rng (question 1: any
map or dont_know; ratings 1..7), POST them. A POST that fails (connection refused or reset, a
timeout, a 5xx) is sent again, byte for byte, until the server acknowledges it (303), across
the restart too; a 410 sends the client on to the next code. Every acknowledged answer is
recorded, and the latency of each acknowledged POST (its successful attempt).

At ``--kill-at`` seconds (default: half of ``--seconds``) the server process is killed with
SIGKILL and started again on the same port at once; the downtime is from the kill to the new
server's first answer. At the end the clients finish their in-flight POST and stop, the
server is stopped (SIGINT), ``xar study export`` writes the answers CSV, and it is compared
with the acknowledged answers: every acknowledged answer is there with its value, and nothing
else is (no answer that was not acknowledged, none twice); the answers database is checked
to hold no answer the export left out.

Prints the clients, seconds, pages (POSTs) and answers acknowledged and their rates, the POST
latency's p50/p95/p99 and the GET latency's p95 in ms, the retries, the kill's downtime, and
``lost: L, duplicated: D, unacknowledged stored: U``; exits 1 unless every count of a problem
is 0. tests/user_study/test_kill.py runs a short version of the same (``run_load``).
"""

from __future__ import annotations

import argparse
import csv
import html
import json
import math
import os
import random
import re
import signal
import socket
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import quote, urlencode

try:  # the test extra installs httpx2 (the same API under another name)
    import httpx2 as httpx
except ImportError:  # pragma: no cover
    import httpx

FORM_TYPE = "application/x-www-form-urlencoded"
HIDDEN = ("scenario", "condition", "page")
INPUT = re.compile(r"<input\b[^>]*>", re.IGNORECASE)
ATTRIBUTE = re.compile(r'([a-zA-Z_:-]+)\s*=\s*"([^"]*)"')
#: pages per second no run of this benchmark reaches: participants are prepared for it
MAX_PAGES_PER_SECOND = 1000
#: a POST is sent again until acknowledged; only this long after the stop does a client give
#: up on one (counted as abandoned: a failure), so a dead server does not hang the benchmark
DRAIN_SECONDS = 120.0


# -- the server ---------------------------------------------------------------------------


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Server:
    """``xar serve STUDY --port PORT`` in a subprocess (its pid is the server's own: no
    shell, and uvicorn runs in that process); each start logs to its own file."""

    def __init__(self, study: Path, port: int, logs: Path):
        self.study, self.port, self.logs = Path(study), port, Path(logs)
        self.url = f"http://127.0.0.1:{port}"
        self.base = f"{self.url}/studies/{quote(self.study.name)}"
        self.process: subprocess.Popen | None = None
        self.starts = 0

    def start(self, deadline_s: float = 120.0) -> float:
        """Start the server and wait until it answers; returns the seconds that took. A start
        that fails because the port is not free yet is tried again."""
        began = time.perf_counter()
        while True:
            self.starts += 1
            log = self.logs / f"serve-{self.starts}.log"
            with open(log, "wb") as out:
                self.process = subprocess.Popen(
                    [sys.executable, "-m", "xar_pipeline.cli", "serve", str(self.study),
                     "--port", str(self.port)], stdout=out, stderr=subprocess.STDOUT)
            if self._answers(began + deadline_s):
                return time.perf_counter() - began
            said = log.read_text(errors="replace")
            if "cannot listen" not in said or time.perf_counter() > began + deadline_s:
                raise RuntimeError(f"xar serve exited {self.process.returncode}: {said}")
            time.sleep(0.05)  # the port is still held: try again

    def _answers(self, deadline: float) -> bool:
        """True once the server answers; False if it exited first."""
        with httpx.Client(timeout=2.0, trust_env=False) as client:
            while True:
                try:
                    if client.get(f"{self.base}/").status_code == 200:
                        return True
                except httpx.TransportError:
                    pass
                if self.process.poll() is not None:
                    return False
                if time.perf_counter() > deadline:
                    self.process.kill()
                    raise RuntimeError(f"xar serve did not answer on port {self.port}")
                time.sleep(0.01)

    def kill(self) -> None:
        """SIGKILL the server process itself, and reap it."""
        pid = self.process.pid
        with open(f"/proc/{pid}/cmdline", "rb") as cmdline:  # the server, not a wrapper
            assert b"serve" in cmdline.read().split(b"\0"), "pid is not xar serve's"
        os.kill(pid, signal.SIGKILL)
        self.process.wait()

    def stop(self) -> int:
        """Stop the server as Ctrl-C does; returns its exit status."""
        if self.process is None or self.process.poll() is not None:
            return self.process.returncode if self.process else 0
        self.process.send_signal(signal.SIGINT)
        try:
            return self.process.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.process.kill()
            return self.process.wait()

    def problems(self) -> list[str]:
        """Lines of the servers' logs that tell of an error (a traceback, a 500)."""
        found = []
        for log in sorted(self.logs.glob("serve-*.log")):
            for line in log.read_text(errors="replace").splitlines():
                if re.search(r"Traceback|Error|Exception| 500 ", line):
                    found.append(f"{log.name}: {line}")
        return found


# -- a simulated participant ----------------------------------------------------------------


def parse_form(page: str) -> tuple[dict[str, str], dict[str, list[str]]]:
    """The page form's hidden fields and, per radio group, its values (in page order)."""
    hidden, radios = {}, {}
    for tag in INPUT.findall(page):
        attrs = {k.lower(): html.unescape(v) for k, v in ATTRIBUTE.findall(tag)}
        if attrs.get("type") == "hidden":
            hidden[attrs["name"]] = attrs["value"]
        elif attrs.get("type") == "radio":
            radios.setdefault(attrs["name"], []).append(attrs["value"])
    return hidden, radios


class Shared:
    """What the clients share: the codes to hand out, the stop, counters."""

    def __init__(self, codes: list[str]):
        self._codes = iter(codes)
        self._lock = threading.Lock()
        self.stop = threading.Event()
        self.give_up_at = math.inf  # set at the stop: DRAIN_SECONDS later
        self.posts_in_flight = 0
        self.requests_in_flight = 0

    def next_code(self) -> str | None:
        with self._lock:
            return next(self._codes, None)

    def add(self, name: str, delta: int) -> None:
        with self._lock:
            setattr(self, name, getattr(self, name) + delta)


@dataclass
class ClientLog:
    """What one client saw."""

    acked: list[tuple[str, str, str, str]] = field(default_factory=list)  # code, scen, item, v
    page_times: list[float] = field(default_factory=list)
    post_latency: list[float] = field(default_factory=list)
    get_latency: list[float] = field(default_factory=list)
    pages: int = 0
    post_retries: int = 0
    get_retries: int = 0
    retried_pages: int = 0      # pages acknowledged only after a failed attempt
    reply_lost: int = 0         # ... one of which was sent and got no reply (maybe stored)
    server_errors: list[str] = field(default_factory=list)  # 5xx replies (retried)
    refused: list[str] = field(default_factory=list)        # 4xx replies (a bug here)
    abandoned: int = 0
    participants: int = 0
    finished: int = 0
    ran_out: bool = False


def participant_client(base: str, shared: Shared, seed: int, log: ClientLog,
                       timeout: float) -> None:
    rng = random.Random(seed)
    with httpx.Client(timeout=timeout, trust_env=False) as client:
        while not shared.stop.is_set():
            code = shared.next_code()
            if code is None:
                log.ran_out = True
                return
            log.participants += 1
            url = f"{base}/p/{quote(code)}"
            while not shared.stop.is_set():
                reply = _get(client, url, shared, log)
                if reply is None:  # stopped while the server did not answer
                    return
                if reply.status_code == 410:
                    log.finished += 1
                    break
                if reply.status_code != 200:
                    log.refused.append(f"GET {code}: {reply.status_code} {reply.text[:200]}")
                    break
                hidden, radios = parse_form(reply.text)
                chosen = {name: rng.choice(values) for name, values in radios.items()}
                body = urlencode([*((n, hidden[n]) for n in HIDDEN), *chosen.items()]).encode()
                if not _post(client, url, body, shared, log):
                    if shared.stop.is_set():
                        return
                    break  # refused (recorded): on to the next code
                log.pages += 1
                log.page_times.append(time.perf_counter())
                for item, value in chosen.items():
                    log.acked.append((code, hidden["scenario"], item, value))


def _backoff(attempt: int) -> None:
    time.sleep(min(0.01 * 2 ** attempt, 0.25))


def _get(client, url: str, shared: Shared, log: ClientLog):
    """The page (200 or 410, or a 4xx to report); None if stopped before the server
    answered. Retried on a transport error or a 5xx."""
    attempt = 0
    while True:
        began = time.perf_counter()
        shared.add("requests_in_flight", 1)
        try:
            reply = client.get(url)
        except httpx.TransportError:
            reply = None
        finally:
            shared.add("requests_in_flight", -1)
        if reply is not None and reply.status_code < 500:
            log.get_latency.append(time.perf_counter() - began)
            return reply
        if reply is not None:
            log.server_errors.append(f"GET {url}: {reply.status_code} {reply.text[:200]}")
        if shared.stop.is_set():
            return None
        log.get_retries += 1
        _backoff(attempt)
        attempt += 1


def _post(client, url: str, body: bytes, shared: Shared, log: ClientLog) -> bool:
    """Send one page's form until the server acknowledges it (303): True. False only if it
    refused it (a 4xx, recorded) or DRAIN_SECONDS passed after the stop (abandoned)."""
    attempt, lost = 0, False
    headers = {"content-type": FORM_TYPE}
    shared.add("posts_in_flight", 1)
    try:
        while True:
            began = time.perf_counter()
            shared.add("requests_in_flight", 1)
            try:
                reply = client.post(url, content=body, headers=headers)
            except httpx.ConnectError:  # never reached the server
                reply = None
            except httpx.TransportError:  # sent, maybe stored, no reply
                reply, lost = None, True
            finally:
                shared.add("requests_in_flight", -1)
            if reply is not None and reply.status_code == 303:
                log.post_latency.append(time.perf_counter() - began)
                if attempt:
                    log.retried_pages += 1
                    log.reply_lost += lost
                return True
            if reply is not None and reply.status_code < 500:
                log.refused.append(f"POST {url} {body.decode()}: {reply.status_code} "
                                   f"{reply.text[:300]}")
                return False
            if reply is not None:
                log.server_errors.append(f"POST {url}: {reply.status_code} {reply.text[:200]}")
            if time.perf_counter() > shared.give_up_at:
                log.abandoned += 1
                return False
            log.post_retries += 1
            _backoff(attempt)
            attempt += 1
    finally:
        shared.add("posts_in_flight", -1)


# -- the comparison -----------------------------------------------------------------------


def read_schedule(study: Path) -> tuple[list[str], dict[str, str], dict[tuple[str, str], str]]:
    """Codes in schedule order, participant id -> code, (id, scenario) -> condition."""
    codes, of, conditions = [], {}, {}
    with open(study / "schedule.csv", newline="", encoding="utf-8") as f:
        for row in csv.DictReader(f):
            if row["participant"] not in of:
                codes.append(row["code"])
            of[row["participant"]] = row["code"]
            conditions[row["participant"], row["scenario"]] = row["condition"]
    return codes, of, conditions


@dataclass
class Comparison:
    lost: int = 0                 # acknowledged, not in the export (or with another value)
    duplicated: int = 0           # answers of a (participant, scenario) row exported twice
    unacknowledged: int = 0       # exported, never acknowledged
    wrong_value: int = 0          # exported with another value than acknowledged
    wrong_condition: int = 0      # a row's condition is not the schedule's
    acked_twice: int = 0          # the client was acknowledged one answer twice
    not_exported: int = 0         # in answers.sqlite, not in the export
    rows: int = 0
    examples: list[str] = field(default_factory=list)


def compare(study: Path, exported: Path, acked: list[tuple[str, str, str, str]]) -> Comparison:
    """The export (and the answers database) against the acknowledged answers."""
    result = Comparison()
    _, code_of, conditions = read_schedule(study)
    expected: dict[tuple[str, str, str], str] = {}
    for code, scenario, item, value in acked:
        if (code, scenario, item) in expected:
            result.acked_twice += 1
            result.examples.append(f"acknowledged twice: {code} {scenario} {item}")
        expected[code, scenario, item] = value
    stored: dict[tuple[str, str, str], str] = {}
    seen_rows = set()
    with open(exported, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        items = [c for c in reader.fieldnames if c not in
                 ("participant", "condition", "scenario", "true_map", "q1_answer")]
        for row in reader:
            result.rows += 1
            pid, scenario = row["participant"], row["scenario"]
            code = code_of[pid]
            if conditions.get((pid, scenario)) != row["condition"]:
                result.wrong_condition += 1
                result.examples.append(f"wrong condition: {row}")
            answers = [("q1", row["q1_answer"]), *((i, row[i]) for i in items)]
            answers = [(i, v) for i, v in answers if v != ""]
            if (pid, scenario) in seen_rows:
                result.duplicated += len(answers)
                result.examples.append(f"row twice: {pid} {scenario}")
                continue
            seen_rows.add((pid, scenario))
            for item, value in answers:
                key = (code, scenario, item)
                stored[key] = value
                if key not in expected:
                    result.unacknowledged += 1
                    result.examples.append(f"unacknowledged stored: {pid} {key} = {value}")
                elif expected[key] != value:
                    result.wrong_value += 1
                    result.examples.append(f"wrong value: {pid} {key}: acknowledged "
                                           f"{expected[key]}, exported {value}")
    for key, value in expected.items():
        if stored.get(key) != value:
            result.lost += 1
            if key not in stored:
                result.examples.append(f"lost: {key} = {value}")
    db = sqlite3.connect(f"file:{study / 'answers.sqlite'}?mode=ro", uri=True)
    try:
        for pid, scenario, item in db.execute("SELECT participant, scenario, item FROM answers"):
            if (code_of.get(pid), scenario, item) not in stored:
                result.not_exported += 1
                result.examples.append(f"not exported: {pid} {scenario} {item}")
    finally:
        db.close()
    return result


# -- the load -----------------------------------------------------------------------------


def percentile(values: list[float], q: float) -> float:
    """The q-th percentile (nearest rank); nan of nothing."""
    if not values:
        return math.nan
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, math.ceil(q / 100 * len(ordered)) - 1))]


@dataclass
class LoadResult:
    clients: int
    seconds: float               # from the clients' start until the last one stopped
    pages: int
    answers: int
    post_latency: list[float]
    get_latency: list[float]
    post_retries: int
    get_retries: int
    retried_pages: int
    reply_lost: int
    downtime: float              # SIGKILL -> the new server's first answer
    restart: float               # of that: starting the new server until it answered
    posts_in_flight_at_kill: int
    requests_in_flight_at_kill: int
    longest_pause: float         # the longest time no POST was acknowledged
    pages_after_kill: int        # POSTs acknowledged after the kill (by the new server)
    participants_started: int
    participants_finished: int
    ran_out: int                 # clients that found no code left
    server_errors: list[str]
    refused: list[str]
    abandoned: int
    server_log: list[str]
    server_exit: int
    comparison: Comparison

    def problems(self) -> dict[str, int]:
        """Every count that must be 0."""
        c = self.comparison
        return {"lost": c.lost, "duplicated": c.duplicated, "unacknowledged stored":
                c.unacknowledged, "wrong value": c.wrong_value, "wrong condition":
                c.wrong_condition, "acknowledged twice": c.acked_twice, "stored not exported":
                c.not_exported, "refused (4xx)": len(self.refused), "abandoned POSTs":
                self.abandoned, "server errors (5xx)": len(self.server_errors),
                "server log errors": len(self.server_log), "server exit status":
                self.server_exit}

    def ok(self) -> bool:
        return not any(self.problems().values())

    def report(self) -> str:
        ms = [v * 1000 for v in self.post_latency]
        gets = [v * 1000 for v in self.get_latency]
        c = self.comparison
        lines = [
            f"clients: {self.clients}, seconds: {self.seconds:.1f}",
            f"pages (POSTs) acknowledged: {self.pages}, answers acknowledged: {self.answers}",
            f"answers per second: {self.answers / self.seconds:.1f}, pages per second: "
            f"{self.pages / self.seconds:.1f}",
            f"POST latency ms: p50 {percentile(ms, 50):.1f}, p95 {percentile(ms, 95):.1f}, "
            f"p99 {percentile(ms, 99):.1f} (acknowledged attempt)",
            f"GET latency ms: p50 {percentile(gets, 50):.1f}, p95 {percentile(gets, 95):.1f}",
            f"retries: {self.post_retries} POST attempts ({self.retried_pages} pages "
            f"acknowledged after a failed attempt, {self.reply_lost} of them after a reply "
            f"lost in the kill), {self.get_retries} GET attempts",
            f"kill: downtime {self.downtime:.2f} s (restart to first answer "
            f"{self.restart:.2f} s), {self.posts_in_flight_at_kill} POSTs / "
            f"{self.requests_in_flight_at_kill} requests in flight at the kill, "
            f"{self.pages_after_kill} pages acknowledged after it, longest pause in "
            f"acknowledgements {self.longest_pause:.2f} s",
            f"participants: {self.participants_started} started, "
            f"{self.participants_finished} finished"
            + (f"; {self.ran_out} clients ran out of codes (prepare more participants)"
               if self.ran_out else ""),
            f"export: {c.rows} rows",
            f"lost: {c.lost}, duplicated: {c.duplicated}, unacknowledged stored: "
            f"{c.unacknowledged}",
        ]
        others = {k: v for k, v in self.problems().items()
                  if k not in ("lost", "duplicated", "unacknowledged stored")}
        lines.append("other checks: " + ", ".join(f"{k}: {v}" for k, v in others.items()))
        for example in (c.examples + self.refused + self.server_errors + self.server_log)[:20]:
            lines.append(f"  {example}")
        return "\n".join(lines)


def run_load(study: str | Path, clients: int = 50, seconds: float = 60.0,
             kill_at: float | None = None, seed: int = 0, port: int | None = None,
             timeout: float = 10.0, work: str | Path | None = None,
             log=lambda message: None) -> LoadResult:
    """Serve ``study`` (a prepared study folder, no answers yet), put ``clients`` simulated
    participants on it for ``seconds``, SIGKILL and restart the server at ``kill_at``
    (default: half of ``seconds``; None or negative: no kill), stop, export and compare."""
    study = Path(study).resolve()
    kill_at = seconds / 2 if kill_at is None else kill_at
    work = Path(work) if work is not None else Path(tempfile.mkdtemp(prefix="study-load-"))
    work.mkdir(parents=True, exist_ok=True)
    codes, _, _ = read_schedule(study)
    server = Server(study, port or free_port(), work)
    server.start()
    log(f"xar serve {study} on port {server.port}; {clients} clients for {seconds:g} s, "
        f"SIGKILL at {kill_at:g} s")
    shared = Shared(codes)
    logs = [ClientLog() for _ in range(clients)]
    threads = [threading.Thread(target=participant_client, name=f"participant-{i}",
                                args=(server.base, shared, seed * 100_003 + i, logs[i],
                                      timeout), daemon=True)
               for i in range(clients)]
    downtime = restart = 0.0
    killed = math.inf
    posts_at_kill = requests_at_kill = 0
    began = time.perf_counter()
    try:
        for thread in threads:
            thread.start()
        if 0 <= kill_at < seconds:
            time.sleep(max(0.0, began + kill_at - time.perf_counter()))
            posts_at_kill, requests_at_kill = shared.posts_in_flight, shared.requests_in_flight
            killed = time.perf_counter()
            server.kill()
            restart = server.start()
            downtime = time.perf_counter() - killed
            log(f"killed at {killed - began:.1f} s; answering again after {downtime:.2f} s")
        time.sleep(max(0.0, began + seconds - time.perf_counter()))
        shared.give_up_at = time.perf_counter() + DRAIN_SECONDS
        shared.stop.set()
        for thread in threads:
            thread.join(DRAIN_SECONDS + 30)
        elapsed = time.perf_counter() - began
    finally:
        shared.stop.set()
        server_exit = server.stop()
    exported = work / "answers.csv"
    done = subprocess.run([sys.executable, "-m", "xar_pipeline.cli", "study", "export",
                           str(study), "--out", str(exported)], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"xar study export exited {done.returncode}: {done.stderr}")
    acked = [a for c in logs for a in c.acked]
    times = sorted([began, *(t for c in logs for t in c.page_times), began + elapsed])
    return LoadResult(
        clients=clients, seconds=elapsed, pages=sum(c.pages for c in logs), answers=len(acked),
        post_latency=[v for c in logs for v in c.post_latency],
        get_latency=[v for c in logs for v in c.get_latency],
        post_retries=sum(c.post_retries for c in logs),
        get_retries=sum(c.get_retries for c in logs),
        retried_pages=sum(c.retried_pages for c in logs),
        reply_lost=sum(c.reply_lost for c in logs), downtime=downtime, restart=restart,
        posts_in_flight_at_kill=posts_at_kill, requests_in_flight_at_kill=requests_at_kill,
        longest_pause=max(b - a for a, b in zip(times, times[1:])),
        pages_after_kill=sum(t > killed for c in logs for t in c.page_times),
        participants_started=sum(c.participants for c in logs),
        participants_finished=sum(c.finished for c in logs),
        ran_out=sum(c.ran_out for c in logs),
        server_errors=[e for c in logs for e in c.server_errors],
        refused=[e for c in logs for e in c.refused],
        abandoned=sum(c.abandoned for c in logs) + sum(t.is_alive() for t in threads),
        server_log=server.problems(), server_exit=server_exit,
        comparison=compare(study, exported, acked))


# -- preparing ----------------------------------------------------------------------------


def participants_for(run: Path, clients: int, seconds: float) -> int:
    """Enough participants that no client runs out at MAX_PAGES_PER_SECOND, a multiple of
    the conditions (the study's design needs that)."""
    results = json.loads((Path(run) / "results.json").read_text(encoding="utf-8"))
    usable = [s for s in results["scenarios"] if s.get("user_model") and s.get("conditions")]
    conditions = len(usable[0]["conditions"])
    pages = 3 * len(usable)  # the default questionnaire's pages, every one asked
    wanted = clients + math.ceil(seconds * MAX_PAGES_PER_SECOND / pages)
    return conditions * math.ceil(wanted / conditions)


def tiny_run(root: Path) -> Path:
    """A finished run of tests/tiny_manifest.py's TINY manifest, trained into ``root``."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.tiny_manifest import write_tiny
    from xar_pipeline.run import load_manifest, run_experiment

    out = root / "tiny"
    run_experiment(load_manifest(write_tiny(root / "tiny.yaml")), out, log=lambda m: None)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, help="a finished key/door run (default: train "
                        "the tiny manifest into a temporary folder)")
    parser.add_argument("--out", type=Path, help="the study folder to prepare (new; default: "
                        "a temporary one)")
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--kill-at", type=float, help="seconds after the start to SIGKILL the "
                        "server (default: half of --seconds; negative: no kill)")
    parser.add_argument("--participants", type=int, help="default: enough for "
                        f"{MAX_PAGES_PER_SECOND} pages per second")
    parser.add_argument("--port", type=int, help="default: a free one")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    from xar_pipeline.user_study.prepare import prepare_study

    scratch = Path(tempfile.mkdtemp(prefix="study-load-"))
    run = args.run
    if run is None:
        print("training the tiny manifest ...", flush=True)
        run = tiny_run(scratch)
    participants = args.participants or participants_for(run, args.clients, args.seconds)
    study = prepare_study(run, args.out or scratch / "study", participants=participants,
                          seed=args.seed)
    print(f"study {study}: {participants} participants, from {run}", flush=True)
    result = run_load(study, args.clients, args.seconds, args.kill_at, args.seed, args.port,
                      work=scratch / "load", log=lambda m: print(m, flush=True))
    print(result.report())
    print(f"(server logs and the export in {scratch / 'load'})")
    return 0 if result.ok() else 1


if __name__ == "__main__":
    sys.exit(main())
