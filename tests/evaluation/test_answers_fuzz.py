"""Fuzz of answer CSVs (what ``xar analyze`` reads): random rows and mutated
``docs/example_answers.csv`` end in an analysis or a one-line XarError, in time. The shared
property and settings: tests/fuzz.py."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.fuzz import FUZZ, ROOT, ends_cleanly, mutate_text
from xar_pipeline.evaluation.analyze import analyze_answers, format_analysis, read_answers

pytestmark = pytest.mark.slow  # 200 generated answer files

ANSWERS = (ROOT / "docs" / "example_answers.csv").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


CELLS = ["1" * 5000, "", '"', '"x', 'x"', '""', "\0", "\r", "\n", "x" * 200_000, "7.0", "+7",
         "-0", " 7 ", "\u0667", "dont_know", "A", "1e3", "\ufeff", "\udcff", "likability.1",
         "q2", "a.b", "like." + "1" * 5000, "0" * 3 + "7", ","]


def mutated_answers(data) -> bytes:
    """``docs/example_answers.csv`` with one or two mutations of a cell, a line or its bytes."""
    lines = ANSWERS.splitlines(keepends=True)
    for _ in range(data.draw(st.integers(1, 2))):
        op = data.draw(st.sampled_from(["cell", "cell", "header", "line", "text"]))
        i = 0 if op == "header" else data.draw(st.integers(0, len(lines) - 1))
        if op in ("cell", "header"):
            cells = lines[i].rstrip("\n").split(",")
            j = data.draw(st.integers(0, len(cells) - 1))
            cells[j] = data.draw(st.sampled_from(CELLS + cells) | st.text(max_size=6))
            lines[i] = ",".join(cells) + "\n"
        elif op == "line":
            line = data.draw(st.sampled_from(["delete", "duplicate", "swap"]))
            if line == "delete":
                del lines[i]
            elif line == "duplicate":
                lines.insert(i, lines[i])
            else:
                lines[0], lines[i] = lines[i], lines[0]
        else:
            lines = [mutate_text(data, "".join(lines), CELLS)]
        if not lines:
            break
    data_bytes = "".join(lines).encode("utf-8", errors="surrogatepass")
    encoding = data.draw(st.sampled_from(["utf-8"] * 6 + ["bom", "utf-16", "bytes"]))
    if encoding == "bom":
        return b"\xef\xbb\xbf" + data_bytes
    if encoding == "utf-16":
        return "".join(lines).encode("utf-16", errors="surrogatepass")
    if encoding == "bytes":
        where = data.draw(st.integers(0, len(data_bytes)))
        return data_bytes[:where] + data.draw(st.binary(min_size=1, max_size=4)) + \
            data_bytes[where:]
    return data_bytes


def analyze(path: Path) -> None:
    """What ``xar analyze`` does with a file."""
    format_analysis(analyze_answers(read_answers(path)))


@settings(FUZZ, max_examples=150)
@given(data=st.data())
def test_mutated_answers(folder, data):
    path = folder / "answers.csv"
    path.write_bytes(mutated_answers(data))
    ends_cleanly("answers CSV (mutated docs/example_answers.csv)", analyze, path)


@settings(FUZZ, max_examples=50)
@given(data=st.binary(max_size=300) | st.text(",\"\n\r 1x").map(str.encode))
def test_random_answers(folder, data):
    path = folder / "random.csv"
    path.write_bytes(b"participant,condition,scenario,true_map,q1_answer,q2\n" + data)
    ends_cleanly("answers CSV (random rows)", analyze, path)
