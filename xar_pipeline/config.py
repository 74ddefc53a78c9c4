"""The strict YAML -> dataclass converter every manifest goes through.

Every section of a manifest is a frozen dataclass: its fields are the allowed keys, their types
and defaults, and ``metadata`` gives bounds (``min``, ``max``), ``choices`` and a ``pattern``.
Unknown keys, wrong types and values out of bounds raise :class:`ManifestError` naming the
field (``env.size``, ``scenarios[1].layout.door``), the value and what is allowed. Each study
defines its manifest in ``studies/<study>/manifest.py``; :mod:`xar_pipeline.run.registry`
picks the study by ``env.id``.

A manifest file is read by :func:`read_yaml` (a ``--set`` value by :func:`parse_yaml_text`,
the same reader), with limits: a manifest is a hand-written page of settings, so anything far
beyond one (a huge file, deep nesting, an alias that expands exponentially, a number of
thousands of digits) is refused before it costs time or memory, a key written twice is an
error rather than a silent choice of the last one, and a value JSON has not (a date, a set,
bytes) is refused by its line. A number that a run allocates memory in proportion to is
bounded by what it allocates (its field's metadata, or its section's check).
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

#: the names Windows keeps for devices, in any case: ``CON.graphml`` opens the console there
WINDOWS_DEVICES = r"(?i:CON|PRN|AUX|NUL|COM[0-9]|LPT[0-9])"

#: the metadata of a field whose value names files (a scenario id, a user name): letters,
#: digits, ``_`` and ``-``, at most 64 characters, and no Windows device name. No dot, so that
#: no id plus the suffix xar adds (``_start.png``) can be another id's file.
FILE_NAME = {"pattern": rf"(?!{WINDOWS_DEVICES}\Z)[A-Za-z0-9][A-Za-z0-9_-]{{0,63}}",
             "pattern_text": "letters, digits, _ and - (not first), at most 64 characters, "
                             "not a Windows device name (CON, PRN, AUX, NUL, COM0-9, LPT0-9), "
                             "as it names files",
             "reserved": WINDOWS_DEVICES}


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
            fail("an integer" + _number_hint(value, integer=True))
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            fail("a finite number" + _number_hint(value, integer=False))
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            fail("a string")
        return value
    raise TypeError(f"manifest field type {hint!r} is not supported")  # a bug here, not input


#: a number in e-notation, which YAML 1.1 reads as a float only with a dot and a signed exponent
_E_NUMBER = re.compile(r"[-+]?[0-9][0-9_]*(\.[0-9_]*)?[eE][-+]?[0-9]+")


def _number_hint(value: Any, integer: bool) -> str:
    """What to write instead of a number YAML did not read as one: ``1e11`` is a text to
    YAML 1.1 (its floats need a dot and a signed exponent), ``1.0e+11`` is a float."""
    if isinstance(value, str) and _E_NUMBER.fullmatch(value.strip()):
        instead = "in digits" if integer else "with a dot and a signed exponent, e.g. 1.0e-3"
        return f" (YAML reads {shown(value)} as a text; write the number {instead})"
    if integer and isinstance(value, float) and value.is_integer() and abs(value) < 1e19:
        return f" (write it in digits: {int(value)})"
    return ""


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
    if "reserved" in meta and re.fullmatch(meta["reserved"], value):
        raise ManifestError(f"{source}: {where}: got {shown(value)}, a name Windows keeps for "
                            "a device (a file of that name, with any suffix, cannot be made "
                            f"there); allowed: {meta['pattern_text']}")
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
        why = f" ({meta['why']})" if "why" in meta else ""
        raise ManifestError(f"{source}: {where}: got {shown(value)}; allowed: {bounds}{why}")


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


# -- what a manifest may make a run allocate --------------------------------------------------
#
# A number that a run allocates memory in proportion to is bounded by what it allocates, so
# that `xar validate` refuses what would end in a MemoryError later: in the field's metadata
# (with a "why"), and, where fields multiply, by a check of their section (PPO's rollout
# buffer: agents.ppo_config.check_training). The limits are far past the shipped manifests.

#: the longest episode: its steps are kept, and the importance stage weighs each step of the
#: horizon (MiniGrid's DoorKey-16x16 takes 2,560 steps)
MAX_EPISODE_STEPS = 100_000
EPISODE_STEPS = {"min": 1, "max": MAX_EPISODE_STEPS,
                 "why": "every step of an episode is kept in memory"}
#: the most episodes one evaluation runs: each keeps a return, and PPO's a generator (1 KB)
EVAL_EPISODES = {"min": 1, "max": 100_000,
                 "why": "an evaluation keeps every episode's return, and PPO's a random "
                        "generator each"}


def in_bytes(count: int) -> str:
    """``count`` bytes in words: ``2 GiB``, ``7.3 TiB``, ``5,821 TiB``."""
    value = float(count)
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB"):
        if value < 1024 or unit == "TiB":
            break
        value /= 1024
    return f"{value:,.0f} {unit}" if value >= 100 or unit == "bytes" else f"{value:.3g} {unit}"


# -- reading a manifest file, with limits -----------------------------------------------------

MAX_BYTES = 256 * 1024     # the paper's six-scenario manifest is 3 KB
MAX_DEPTH = 32             # the deepest manifest field is 6 levels down
MAX_NODES = 20_000         # values after aliases are expanded
MAX_INT_DIGITS = 19        # every integer setting fits in 64 bits: 2**63 - 1 has 19 digits


def read_yaml(path: Path) -> Any:
    """The YAML document in ``path``, within the limits above; :class:`ManifestError` if it is
    missing, not UTF-8, not YAML, or past a limit (the message names the line)."""
    content = read_bounded(path, MAX_BYTES, ManifestError, "manifest file",
                           "a manifest (YAML)", " (is this the right file?)")
    try:
        text = content.decode("utf-8")
    except UnicodeDecodeError:
        raise ManifestError(f"{path}: not a UTF-8 text file") from None
    return parse_yaml_text(text, str(path))


def parse_yaml_text(text: str, source: str) -> Any:
    """The YAML document ``text`` (a manifest's, or one ``--set`` value), read as a manifest
    is: within the limits above, and holding texts, numbers, true/false, null, lists and
    mappings only. :class:`ManifestError` starting ``source:`` otherwise."""
    if len(text) > MAX_BYTES:
        raise ManifestError(f"{source}: {len(text):,} characters; allowed: at most "
                            f"{MAX_BYTES:,}")
    try:
        loader = _ManifestLoader(text, source)  # refuses control characters already
    except yaml.YAMLError as exc:
        raise ManifestError(f"{source}: not valid YAML: {_one_line(exc)}") from None
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _count_nodes(node, {}, set(), loader.source)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise ManifestError(f"{source}: not valid YAML: {_one_line(exc)}") from None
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
    """PyYAML's safe loader, with a depth limit while composing, and duplicate keys, huge
    integers and values JSON has not (dates, sets, bytes) refused while constructing."""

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
        # An explicit tag (`!!int x`, `!!float [1]`) makes PyYAML's constructors raise what
        # they meet; the line is what the user needs.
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

    def refuse_kind(self, node):
        """No manifest field is a date, bytes, a set or pairs, and none would survive the
        trip to results.json (JSON): refused by the line, saying what to write instead."""
        kind, tag = _NOT_JSON[node.tag], node.tag.rsplit(":", 1)[-1]
        if kind == "date":
            instead = f" ({shown(node.value)}); quote it for a text"
        else:
            instead = f"; write the value without its tag (!!{tag})"
        raise ManifestError(f"{self.source}: line {node.start_mark.line + 1}: a YAML {kind}"
                            f"{instead}; allowed: texts, numbers, true/false, null, lists and "
                            "mappings")


#: the types PyYAML's safe loader builds that JSON has not, by tag
_NOT_JSON = {"tag:yaml.org,2002:timestamp": "date", "tag:yaml.org,2002:binary": "binary value",
             "tag:yaml.org,2002:set": "set", "tag:yaml.org,2002:omap": "ordered map",
             "tag:yaml.org,2002:pairs": "list of pairs"}
_ManifestLoader.add_constructor("tag:yaml.org,2002:int", _ManifestLoader.construct_yaml_int)
for _tag in _NOT_JSON:
    _ManifestLoader.add_constructor(_tag, _ManifestLoader.refuse_kind)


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
