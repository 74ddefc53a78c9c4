"""What the property-based fuzz tests share (tests/*/test_*_fuzz.py): every input a user
hands xar (manifests: tests/run; queries: tests/user_model; answer CSVs: tests/evaluation;
GraphML world models: tests/world_model) ends in success or an :class:`XarError` (the CLI's
one-line error), within a time limit; any other exception, or a hang, is a failure that
hypothesis shrinks to a minimal example.

Generated inputs: random text, and near-valid ones, a real file (``experiments/*.yaml``,
``docs/example_answers.csv``, a saved world model) with a few hostile mutations. Runs are
derandomized, so CI sees the same cases every time. ``pytest -s -m slow -k fuzz tests`` prints
how many cases of each kind ran (``test_zz_case_counts``, in the last fuzz file collected).
"""

from __future__ import annotations

import signal
from collections import Counter
from contextlib import contextmanager
from pathlib import Path

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from xar_pipeline.errors import XarError

ROOT = Path(__file__).resolve().parents[1]
SECONDS = 10  # per input: a hang is a failure too

#: How many inputs of each kind ran in this session (printed by test_zz_case_counts).
CASES: Counter[str] = Counter()

# derandomized, so CI sees the same cases every run; one failure shrunk per test, not all
FUZZ = settings(max_examples=100, deadline=None, derandomize=True, database=None,
                report_multiple_bugs=False,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


class Hang(Exception):
    """An input took longer than :data:`SECONDS`."""


@contextmanager
def time_limit(seconds: float = SECONDS):
    def stop(*_):
        raise Hang(f"took over {seconds} s")

    previous = signal.signal(signal.SIGALRM, stop)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def ends_cleanly(kind: str, read, *args) -> None:
    """The property: ``read(*args)`` returns, or raises an XarError, in time; the error is what
    the CLI prints as its one line."""
    CASES[kind] += 1
    with time_limit():
        try:
            read(*args)
        except XarError as exc:
            message = str(exc)
            assert "\n" not in message and len(message) < 1000, message[:2000]


def mutate_text(data, text: str, pieces: list[str]) -> str:
    """``text`` with one piece inserted, a slice deleted or replaced, or the end cut off."""
    where = data.draw(st.integers(0, len(text)))
    op = data.draw(st.sampled_from(["insert", "delete", "replace", "truncate"]))
    piece = data.draw(st.sampled_from(pieces) | st.text(max_size=8))
    length = data.draw(st.integers(0, 20))
    if op == "insert":
        return text[:where] + piece + text[where:]
    if op == "delete":
        return text[:where] + text[where + length:]
    if op == "replace":
        return text[:where] + piece + text[where + length:]
    return text[:where]
