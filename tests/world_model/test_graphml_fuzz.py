"""Fuzz of GraphML world models (what ``xar compare`` reads): random bytes and mutated saved
world models end in a comparison or a one-line XarError, in time. The shared property and
settings: tests/fuzz.py."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.fuzz import CASES, FUZZ, ends_cleanly, mutate_text
from xar_pipeline.types import Transition
from xar_pipeline.world_model import (
    build_world_model,
    compare_world_models,
    load_world_model,
    save_world_model,
)

pytestmark = pytest.mark.slow  # 250 generated files


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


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
    """Last of the fuzz tests (tests/world_model is collected after tests/evaluation, tests/run
    and tests/user_model): how many inputs of each kind ran in this session, all ending
    cleanly."""
    for kind, n in sorted(CASES.items()):
        print(f"fuzz: {n:4d} {kind}")
