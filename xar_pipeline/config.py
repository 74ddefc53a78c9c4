"""The strict YAML -> dataclass converter every manifest goes through.

Every section of a manifest is a frozen dataclass: its fields are the allowed keys, their types
and defaults, and ``metadata`` gives bounds (``min``, ``max``), ``choices`` and a ``pattern``.
Unknown keys, wrong types and values out of bounds raise :class:`ManifestError` naming the
field (``env.size``, ``scenarios[1].layout.door``), the value and what is allowed. Each study
defines its manifest in ``studies/<study>/manifest.py``; :mod:`xar_pipeline.run.registry`
picks the study by ``env.id``.

A manifest file is read by :func:`read_yaml`, with limits: a manifest is a hand-written page
of settings, so anything far beyond one (a huge file, deep nesting, an alias that expands
exponentially, a number of thousands of digits) is refused before it costs time or memory,
and a key written twice is an error rather than a silent choice of the last one.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

import yaml

from xar_pipeline._files import read_bounded
from xar_pipeline.errors import ManifestError, clipped, shown

#: the metadata of a field whose value names files (a scenario id, a user name): letters,
#: digits, ``_`` and ``-``, at most 64 characters. No dot, so that no id plus the suffix xar
#: adds (``_start.png``) can be another id's file.
FILE_NAME = {"pattern": r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}",
             "pattern_text": "letters, digits, _ and - (not first), at most 64 characters, "
                             "as it names files"}


@dataclass(frozen=True)
class ManifestBase:
    """What every kind of manifest has: its name and the root seed every stage's seed
    derives from. Each kind adds its sections (an ``env`` with ``id`` first)."""

    name: str = field(metadata={"max_length": 200})  # the report's title
    seed: int = field(default=0, metadata={"min": 0, "max": 2**63 - 1})

    def to_dict(self) -> dict[str, Any]:
        """The resolved manifest (defaults filled in), as plain JSON-ready data."""
        return plain(dataclasses.asdict(self))


# -- the converter: one function for every section ---------------------------------------------

SCALAR_NAMES = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}


def convert(value: Any, hint: Any, where: str, source: str) -> Any:
    def fail(expected: str) -> typing.NoReturn:
        raise ManifestError(f"{source}: {where or 'top level'}: got {shown(value)}"
                            f" ({type(value).__name__}); expected {expected}")

    origin = typing.get_origin(hint)
    if origin in (Union, types.UnionType):
        options = [h for h in typing.get_args(hint) if h is not type(None)]
        if value is None or len(options) == 1:
            return None if value is None else convert(value, options[0], where, source)
        # several scalar types (a MiniGrid env's keyword arguments): the one the value has
        matching = [h for h in options if h is type(value)]
        if not matching:
            fail(" or ".join(SCALAR_NAMES.get(h, h.__name__) for h in options))
        return convert(value, matching[0], where, source)
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            fail(f"a mapping with keys {', '.join(f.name for f in dataclasses.fields(hint))}")
        return _convert_section(value, hint, where, source)
    if origin is dict:
        key_hint, value_hint = typing.get_args(hint)
        if not isinstance(value, dict):
            fail("a mapping")
        return {convert(k, key_hint, f"{where}.{_key(k)}", source):
                convert(v, value_hint, f"{where}.{_key(k)}", source) for k, v in value.items()}
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, (list, tuple)):
            fail("a list")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(convert(v, args[0], f"{where}[{i}]", source)
                         for i, v in enumerate(value))
        if len(value) != len(args):
            fail(f"a list of {len(args)} numbers")
        return tuple(convert(v, a, f"{where}[{i}]", source)
                     for i, (v, a) in enumerate(zip(value, args)))
    if hint is bool:
        if not isinstance(value, bool):
            fail("true or false")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail("an integer")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            fail("a finite number")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            fail("a string")
        return value
    raise TypeError(f"manifest field type {hint!r} is not supported")  # a bug here, not input


def _convert_section(data: dict, cls: type, where: str, source: str) -> Any:
    prefix = f"{where}." if where else ""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in fields:
            close = difflib.get_close_matches(str(key), fields, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ManifestError(f"{source}: {prefix}{_key(key)}: unknown key{hint}; allowed: "
                                f"{', '.join(fields)}")
    hints = typing.get_type_hints(cls)
    values = {}
    for name, f in fields.items():
        path = f"{prefix}{name}"
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ManifestError(f"{source}: {path}: missing; this key is required")
            continue
        value = convert(data[name], hints[name], path, source)
        _check_bounds(value, f.metadata, path, source)
        values[name] = value
    return cls(**values)


def _check_bounds(value: Any, meta: typing.Mapping, where: str, source: str) -> None:
    if value is None:
        return
    if isinstance(value, tuple):
        for i, item in enumerate(value):
            _check_bounds(item, meta, f"{where}[{i}]", source)
        return
    if "max_length" in meta and len(value) > meta["max_length"]:
        raise ManifestError(f"{source}: {where}: got {shown(value)}; allowed: at most "
                            f"{meta['max_length']} characters")
    if "pattern" in meta and not re.fullmatch(meta["pattern"], value):
        raise ManifestError(f"{source}: {where}: got {shown(value)}; allowed: "
                            f"{meta['pattern_text']}")
    if "choices" in meta and value not in meta["choices"]:
        raise ManifestError(f"{source}: {where}: got {shown(value)}; allowed: "
                            f"{', '.join(map(repr, meta['choices']))}")
    low, high = meta.get("min"), meta.get("max")
    if (low is not None and value < low) or (high is not None and value > high):
        bounds = (f"from {low} to {high}" if low is not None and high is not None
                  else f"at least {low}" if low is not None else f"at most {high}")
        raise ManifestError(f"{source}: {where}: got {shown(value)}; allowed: {bounds}")


def plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def _key(key: Any) -> str:
    """A key as a field path shows it (``env.size``), cut short."""
    return clipped(str(key), 60)


def unique_names(names: list[str], where: str, source: str) -> None:
    """Names that name files must differ, also in case (``S1`` and ``s1`` are one file on
    macOS and Windows). ``where`` is the field, with ``{}`` for the index."""
    folded = [name.casefold() for name in names]
    for i, name in enumerate(folded):
        first = folded.index(name)
        if first != i:
            raise ManifestError(f"{source}: {where.format(i)}: got {names[i]!r}, which "
                                f"{where.format(first)} already uses ({names[first]!r}); each "
                                "must be unique, ignoring case, as it names files")


# -- reading a manifest file, with limits -----------------------------------------------------

MAX_BYTES = 256 * 1024     # the paper's six-scenario manifest is 3 KB
MAX_DEPTH = 32             # the deepest manifest field is 6 levels down
MAX_NODES = 20_000         # values after aliases are expanded
MAX_INT_DIGITS = 18        # every integer setting fits in 64 bits


def read_yaml(path: Path) -> Any:
    """The YAML document in ``path``, within the limits above; :class:`ManifestError` if it is
    missing, not UTF-8, not YAML, or past a limit (the message names the line)."""
    content = read_bounded(path, MAX_BYTES, ManifestError, "manifest file",
                           "a manifest (YAML)", " (is this the right file?)")
    try:
        text = content.decode("utf-8")
    except UnicodeDecodeError:
        raise ManifestError(f"{path}: not a UTF-8 text file") from None
    try:
        loader = _ManifestLoader(text, str(path))  # refuses control characters already
    except yaml.YAMLError as exc:
        raise ManifestError(f"{path}: not valid YAML: {_one_line(exc)}") from None
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _count_nodes(node, {}, set(), loader.source)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise ManifestError(f"{path}: not valid YAML: {_one_line(exc)}") from None
    finally:
        loader.dispose()


def _one_line(error: yaml.YAMLError) -> str:
    """PyYAML's message (several lines, with a caret under the text) as one line."""
    mark = getattr(error, "problem_mark", None) or getattr(error, "context_mark", None)
    words = [getattr(error, "context", None), getattr(error, "problem", None)]
    problem = "; ".join(w for w in words if w)
    if not problem or mark is None:  # a reader error: its first line says it all
        return str(error).splitlines()[0]
    return f"line {mark.line + 1}, column {mark.column + 1}: {problem}"


class _ManifestLoader(yaml.SafeLoader):
    """PyYAML's safe loader, with a depth limit while composing, and duplicate keys and huge
    integers refused while constructing."""

    def __init__(self, text: str, source: str):
        super().__init__(text)
        self.source, self.depth = source, 0

    def compose_node(self, parent, index):
        self.depth += 1
        try:
            if self.depth > MAX_DEPTH:
                raise ManifestError(f"{self.source}: line {self.peek_event().start_mark.line + 1}"
                                    f": nested more than {MAX_DEPTH} levels deep; a manifest "
                                    "needs at most 6")
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1

    def construct_object(self, node, deep=False):
        # An explicit tag (`!!int x`, `!!set [1]`) or a date that is not one (`2001-13-45`)
        # makes PyYAML's constructors raise what they meet; the line is what the user needs.
        try:
            return super().construct_object(node, deep)
        except (ValueError, TypeError, IndexError, KeyError, AttributeError) as exc:
            raise ManifestError(f"{self.source}: line {node.start_mark.line + 1}: cannot read "
                                f"{shown(node.value)} as {node.tag.rsplit(':', 1)[-1]} "
                                f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})"
                                ) from None

    def construct_mapping(self, node, deep=False):
        if not isinstance(node, yaml.MappingNode):
            return super().construct_mapping(node, deep)  # which says what it expected
        seen = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue  # `<<: *base` keys may be overridden, that is what they are for
            key = self.construct_object(key_node, deep=True)
            if isinstance(key, typing.Hashable):
                if key in seen:
                    raise ManifestError(f"{self.source}: line {key_node.start_mark.line + 1}: "
                                        f"key {shown(key)} appears twice in one mapping; "
                                        "write each key once")
                seen.add(key)
        return super().construct_mapping(node, deep)

    def construct_yaml_int(self, node):
        digits = re.sub(r"[^0-9a-fA-F]", "", self.construct_scalar(node))
        if len(digits) > MAX_INT_DIGITS:
            raise ManifestError(f"{self.source}: line {node.start_mark.line + 1}: an integer "
                                f"of {len(digits)} digits; allowed: at most {MAX_INT_DIGITS}")
        return super().construct_yaml_int(node)


_ManifestLoader.add_constructor("tag:yaml.org,2002:int", _ManifestLoader.construct_yaml_int)


def _count_nodes(node, counted: dict, open_nodes: set, source: str) -> int:
    """The number of values ``node`` stands for once its aliases are expanded (an alias is the
    same node object as its anchor, so each node is counted once and reused); a limit and an
    alias inside its own anchor are errors."""
    if id(node) in counted:
        return counted[id(node)]
    if id(node) in open_nodes:
        raise ManifestError(f"{source}: line {node.start_mark.line + 1}: an alias refers to "
                            "a value that contains it; a manifest cannot be recursive")
    open_nodes.add(id(node))
    children = (node.value if isinstance(node, yaml.SequenceNode)
                else [part for pair in node.value for part in pair]
                if isinstance(node, yaml.MappingNode) else [])
    total = 1 + sum(_count_nodes(child, counted, open_nodes, source) for child in children)
    open_nodes.discard(id(node))
    if total > MAX_NODES:
        raise ManifestError(f"{source}: line {node.start_mark.line + 1}: this value expands "
                            f"to more than {MAX_NODES} values (through aliases); a manifest "
                            "needs a few hundred")
    counted[id(node)] = total
    return total
