"""Property-based fuzz of every input a user hands xar: manifests, queries, answer CSVs and
GraphML world models. Each generated input ends in success or an :class:`XarError` (the CLI's
one-line error), within a time limit; any other exception, or a hang, is a failure that
hypothesis shrinks to a minimal example.

Generated inputs: random text, and near-valid ones, a real file (``experiments/*.yaml``,
``docs/example_answers.csv``, a saved world model) with a few hostile mutations. Runs are
derandomized, so CI sees the same cases every time. ``pytest -s tests/test_fuzz.py`` prints how
many cases of each kind ran (``test_zz_case_counts``).
"""

from __future__ import annotations

import re
import signal
from collections import Counter
from contextlib import contextmanager
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from xar_pipeline.envs.keydoor import ACTION_NAMES, DIRECTION_NAMES, KeyDoorLayout
from xar_pipeline.errors import XarError
from xar_pipeline.evaluation.analyze import analyze_answers, format_analysis, read_answers
from xar_pipeline.run import load_manifest
from xar_pipeline.types import Transition
from xar_pipeline.user_model import parse_query
from xar_pipeline.world_model import (
    build_world_model,
    compare_world_models,
    load_world_model,
    save_world_model,
)

ROOT = Path(__file__).resolve().parents[1]
MANIFESTS = sorted((ROOT / "experiments").glob("*.yaml"))
ANSWERS = (ROOT / "docs" / "example_answers.csv").read_text(encoding="utf-8")
ROOM = KeyDoorLayout(7, ((1, 4),), (3, 2))
SECONDS = 10  # per input: a hang is a failure too

#: How many inputs of each kind ran (printed by the last test).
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


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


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


# --- manifests --------------------------------------------------------------------------------

#: YAML values a hostile manifest puts where a number, a text or a list belongs.
HOSTILE_YAML = [
    "1" * 5000, "-" + "9" * 5000, "-1", "0", "-99999999999999999999", "1e400", ".nan", ".inf",
    "-.inf", "0x7fffffffffffffff", "0o17", "0b101", "1_000", "12:30:00", "+12", "-0.0", "true",
    "null", "~", "''", '""', "[]", "{}", "[" * 50 + "]" * 50, "[" * 20000 + "]" * 20000,
    "*undefined", "&a [1, 2]", "!!binary aGVsbG8=", "!!python/object/apply:os.system ['true']",
    "!!set {a, b}", "2001-12-14", "{a: 1, a: 2}", "x" * 10000, '"\\0"', "[1, [2, [3]]]",
    "{size: 32, n_keys: 3}", "[100000, 100000]", "{<<: {a: 1}, b: 2}", "'", "[1, 2", "@x",
    "%YAML", "? a", "- a", "|", ">", "!!float 1", "!!str", "\t1", "!!int x", "!!int", "!!float x",
    "!!bool maybe", "!!timestamp x", "2001-13-45", "!!set [1]", "!!map [1]", "\x1f", "\x85",
]
BOMB = "".join(f"b{i}: &b{i} [{', '.join([f'*b{i - 1}'] * 9)}]\n" for i in range(1, 9))
BOMB = 'b0: &b0 ["x", "x", "x", "x", "x", "x", "x", "x", "x"]\n' + BOMB


def paths(value, prefix=()):
    """Every path to a value inside nested mappings and lists."""
    yield prefix
    items = value.items() if isinstance(value, dict) else (
        enumerate(value) if isinstance(value, list) else ())
    for key, inner in items:
        yield from paths(inner, (*prefix, key))


def typo(data, key: str) -> str:
    i = data.draw(st.integers(0, max(len(key) - 1, 0)))
    return data.draw(st.sampled_from([key[:i] + key[i + 1:], key[:i] + "x" + key[i:],
                                      key.upper(), key + " ", key[::-1]]))


def mutated_manifest(data) -> str:
    """An ``experiments/*.yaml`` manifest with 1 to 3 structural mutations, then maybe one
    mutation of its text (a duplicated line, an alias bomb, a cut)."""
    doc = yaml.safe_load(data.draw(st.sampled_from(MANIFESTS)).read_text())
    hostile = {}
    for n in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(list(paths(doc))[1:]))
        *parent_path, key = path
        parent = doc
        for step in parent_path:
            parent = parent[step]
        op = data.draw(st.sampled_from(["value", "value", "typo", "delete", "unknown key"]))
        if op == "typo" and isinstance(parent, dict):
            parent[typo(data, key)] = parent.pop(key)
        elif op == "delete":
            del parent[key]
        elif op == "unknown key" and isinstance(parent, dict):
            parent[typo(data, key) + "_extra"] = 1
        else:  # a placeholder, replaced by the hostile text after dumping
            placeholder = f"HOSTILE{n}X"
            hostile[placeholder] = data.draw(
                st.sampled_from(HOSTILE_YAML) | st.integers(-10**30, 10**30).map(str))
            parent[key] = placeholder
    text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=1000)
    for placeholder, value in hostile.items():
        text = text.replace(placeholder, value)
    lines = text.splitlines(keepends=True)
    op = data.draw(st.sampled_from(["none", "none", "duplicate line", "bomb", "cut"]))
    if op == "duplicate line":  # mostly a duplicated key
        i = data.draw(st.integers(0, len(lines) - 1))
        lines.insert(i, lines[i])
    elif op == "bomb":  # row 1 of issue 14: nine levels of nine aliases under a key
        key = data.draw(st.sampled_from(["seed", "name", "env"]))
        lines = [BOMB] + [f"{key}: *b8\n" if line.startswith(f"{key}:") else line
                          for line in lines]
    elif op == "cut":
        lines = lines[:data.draw(st.integers(0, len(lines)))]
    return "".join(lines)


YAMLISH = st.lists(st.sampled_from([
    "name: ", "seed: ", "env:\n  ", "id: keydoor", "id: aibo_survival", "size: ", "scenarios:\n",
    "- ", "[", "]", "{", "}", ", ", "&a ", "*a", "<<: *a\n", "!!int ", "'", '"', "\n", "  ",
    "1" * 5000, "-1", "1e999", ".inf", "~", "? ", ": ", "#", "---\n", "...\n", "\t", "x",
]), max_size=40).map("".join)


@settings(FUZZ, max_examples=300)
@given(text=st.text(max_size=300) | YAMLISH)
def test_random_manifest_text(folder, text):
    path = folder / "random.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    ends_cleanly("manifest (random text)", load_manifest, path)


@settings(FUZZ, max_examples=300)
@given(data=st.data())
def test_mutated_manifests(folder, data):
    path = folder / "mutated.yaml"
    path.write_text(mutated_manifest(data), encoding="utf-8", errors="surrogatepass")
    ends_cleanly("manifest (mutated experiments/*.yaml)", load_manifest, path)


# --- queries ----------------------------------------------------------------------------------

HOSTILE_NUMBERS = st.integers(-10**60, 10**60).map(str) | st.sampled_from(
    ["1" * 5000, "-" + "9" * 150, "\u0663", "1_0", "+1", "0x1", "", " ", "0007", "-0"])
ODD_WORDS = st.sampled_from(["jump", "FORWARD", "", "\u017f", "K", "left left", ",,", "??",
                            " with the key" * 30, " " * 300, " with  the KEY", "why"]
                           ) | st.text(max_size=6)


def near_valid_query(data) -> str:
    """A valid-looking query, then 0 to 2 of its parts made hostile, then maybe a cut or an
    insertion anywhere."""
    parts = {"why": data.draw(st.sampled_from(["why not ", "", "WHY NOT ", "why  not "])),
             "action": data.draw(st.sampled_from(ACTION_NAMES)),
             "x": str(data.draw(st.integers(0, 6))), "y": str(data.draw(st.integers(0, 6))),
             "dir": data.draw(st.sampled_from(DIRECTION_NAMES)),
             "rest": data.draw(st.sampled_from(["", " with the key", ", door open",
                                                " with the key, door open"])),
             "end": data.draw(st.sampled_from(["", "?", " ?"]))}
    for _ in range(data.draw(st.integers(0, 2))):
        part = data.draw(st.sampled_from(sorted(parts)))
        parts[part] = data.draw(HOSTILE_NUMBERS if part in ("x", "y") else ODD_WORDS)
    text = "{why}{action} at ({x},{y}) facing {dir}{rest}{end}".format(**parts)
    if data.draw(st.integers(0, 3)) == 0:
        text = mutate_text(data, text, ["(", ")", ",", "-", "9" * 5000, " at ", "\n", "\0"])
    return text


@FUZZ
@given(text=st.text(max_size=300))
def test_random_queries(text):
    ends_cleanly("query (random text)", parse_query, text, ROOM)


@settings(FUZZ, max_examples=300)
@given(data=st.data())
def test_near_valid_queries(data):
    ends_cleanly("query (near-valid)", parse_query, near_valid_query(data), ROOM)


# --- answer CSVs ------------------------------------------------------------------------------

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


# --- GraphML ----------------------------------------------------------------------------------

#: Values a hostile GraphML file puts in an attribute or an element's text.
XML_VALUES = ["1" * 5000, "", "None", "1,2,x", "-1", "9" * 10, "1,,2", "&a;", "&lt;", "<", "true",
              "long", "boolean", "double", "string", "blob", "undirected", "directed", "edge",
              "node", "graph", "all", "d0", "d2", "group", "nan", "inf", "1e999", "\u0663",
              "]]>", "\0"]
#: Document type declarations: a billion laughs, an external entity, a quadratic blow-up.
DOCTYPES = [
    '<!DOCTYPE graphml [<!ENTITY a0 "xxxxxxxxxx">' + "".join(
        f'<!ENTITY a{i} "{f"&a{i - 1};" * 10}">' for i in range(1, 10)) + "]>",
    '<!DOCTYPE graphml [<!ENTITY a SYSTEM "file:///etc/passwd">]>',
    '<!DOCTYPE graphml [<!ENTITY a "' + "x" * 100_000 + '">]>',
    '<!DOCTYPE graphml SYSTEM "http://example.invalid/graphml.dtd">',
]


@pytest.fixture(scope="module")
def graphml(folder) -> str:
    """A small world model as save_world_model writes it."""
    learned = build_world_model([
        Transition((1, 2, 3, 0, 0), "pickup", (1, 2, 3, 1, 0), 0.0, False),
        Transition((1, 2, 3, 0, 0), "left", (1, 2, 2, 0, 0), 0.0, False),
        Transition((3, 2, 1, 1, 1), "forward", (3, 3, 1, 1, 1), 0.5, True),
    ])
    return save_world_model(learned, folder / "base.graphml").read_text()


def spot(data, pattern: str, text: str):
    """One match of ``pattern`` in ``text``, or None where there is none (after a cut)."""
    spots = list(re.finditer(pattern, text, re.DOTALL))
    return data.draw(st.sampled_from(spots)) if spots else None


def mutated_graphml(data, text: str) -> str:
    """A saved world model with 1 or 2 mutations of an attribute, a value, an element, its
    text, or a document type declaration added."""
    for _ in range(data.draw(st.integers(1, 2))):
        op = data.draw(st.sampled_from(["id", "id", "attribute", "drop attribute", "add attribute",
                                        "data", "element", "text", "doctype"]))
        if op in ("id", "attribute", "drop attribute"):
            name = r"(?:id|source|target)" if op == "id" else r"[\w.:]+"
            if (found := spot(data, rf' {name}="([^"]*)"', text)) is None:
                continue
            if op != "drop attribute":
                new = data.draw(st.sampled_from(XML_VALUES) | st.text(max_size=6))
                text = text[:found.start(1)] + new.replace('"', "&quot;") + text[found.end(1):]
            else:
                text = text[:found.start()] + text[found.end():]
        elif op == "add attribute":
            if (found := spot(data, r"<(?:node|edge|graph|key)\b", text)) is None:
                continue
            new = data.draw(st.sampled_from([' yfiles.foldertype="group"', ' directed="false"',
                                             ' directed="true"', ' id="left"', ' for="all"']))
            text = text[:found.end()] + new + text[found.end():]
        elif op == "data":
            if (found := spot(data, r">([^<]+)</data>", text)) is None:
                continue
            text = text[:found.start(1)] + data.draw(st.sampled_from(XML_VALUES)) + \
                text[found.end(1):]
        elif op == "element":  # delete, double or nest one
            if (found := spot(data, r"<(node|edge|key|data)\b[^>]*?(/>|>.*?</\1>)", text)) is None:
                continue
            how = data.draw(st.sampled_from(["delete", "double", "nest"]))
            piece = {"delete": "", "double": found[0] * 2,
                     "nest": f'<node id="9,9" yfiles.foldertype="group"><graph>{found[0]}'
                             "</graph></node>"}[how]
            text = text[:found.start()] + piece + text[found.end():]
        elif op == "doctype":
            header, _, body = text.partition("\n")
            text = f"{header}\n{data.draw(st.sampled_from(DOCTYPES))}\n{body}"
            if data.draw(st.booleans()):
                text = text.replace("</data>", "&a;</data>", 1)
        else:
            text = mutate_text(data, text, ["<", ">", "&", "&a9;", "<!--", "]]>", "\0", "é"])
    return text


def load_and_compare(path: Path, base: Path) -> None:
    """What ``xar compare`` does with a file."""
    graph = load_world_model(path)
    compare_world_models(graph, load_world_model(base))
    compare_world_models(graph, graph)


@settings(FUZZ, max_examples=200)
@given(data=st.data())
def test_mutated_graphml(folder, graphml, data):
    path = folder / "mutated.graphml"
    path.write_text(mutated_graphml(data, graphml), encoding="utf-8", errors="surrogatepass")
    ends_cleanly("GraphML (mutated world model)", load_and_compare, path, folder / "base.graphml")


@settings(FUZZ, max_examples=50)
@given(data=st.binary(max_size=300))
def test_random_graphml(folder, graphml, data):
    path = folder / "random.graphml"
    path.write_bytes(data)
    ends_cleanly("GraphML (random bytes)", load_and_compare, path, folder / "base.graphml")


def test_zz_case_counts():
    """Last in the file: how many inputs of each kind ran, all ending cleanly."""
    for kind, n in sorted(CASES.items()):
        print(f"fuzz: {n:4d} {kind}")
