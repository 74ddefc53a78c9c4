"""Fuzz of manifest files (``load_manifest``): random text and mutated ``experiments/*.yaml``
end in a manifest or a one-line ManifestError, in time. The shared property and settings:
tests/fuzz.py."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.fuzz import FUZZ, ROOT, ends_cleanly
from xar_pipeline.run import load_manifest

pytestmark = pytest.mark.slow  # 600 generated manifests, several seconds

MANIFESTS = sorted((ROOT / "experiments").glob("*.yaml"))


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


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
