"""The strict YAML -> dataclass converter every manifest goes through.

Every section of a manifest is a frozen dataclass: its fields are the allowed keys, their types
and defaults, and ``metadata`` gives bounds (``min``, ``max``), ``choices`` and a ``pattern``.
Unknown keys, wrong types and values out of bounds raise :class:`ManifestError` naming the
field (``env.size``, ``scenarios[1].layout.door``), the value and what is allowed. Each study
defines its manifest in ``studies/<study>/manifest.py``; :mod:`xar_pipeline.run.registry`
picks the study by ``env.id``.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import types
import typing
from dataclasses import dataclass, field
from typing import Any, Union

from xar_pipeline.errors import ManifestError


@dataclass(frozen=True)
class ManifestBase:
    """What every kind of manifest has: its name and the root seed every stage's seed
    derives from. Each kind adds its sections (an ``env`` with ``id`` first)."""

    name: str
    seed: int = field(default=0, metadata={"min": 0})

    def to_dict(self) -> dict[str, Any]:
        """The resolved manifest (defaults filled in), as plain JSON-ready data."""
        return plain(dataclasses.asdict(self))


# -- the converter: one function for every section ---------------------------------------------

def convert(value: Any, hint: Any, where: str, source: str) -> Any:
    def fail(expected: str) -> typing.NoReturn:
        raise ManifestError(f"{source}: {where or 'top level'}: got {value!r}"
                            f" ({type(value).__name__}); expected {expected}")

    origin = typing.get_origin(hint)
    if origin in (Union, types.UnionType):
        options = [h for h in typing.get_args(hint) if h is not type(None)]
        return None if value is None else convert(value, options[0], where, source)
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            fail(f"a mapping with keys {', '.join(f.name for f in dataclasses.fields(hint))}")
        return _convert_section(value, hint, where, source)
    if origin is dict:
        key_hint, value_hint = typing.get_args(hint)
        if not isinstance(value, dict):
            fail("a mapping")
        return {convert(k, key_hint, f"{where}.{k}", source):
                convert(v, value_hint, f"{where}.{k}", source) for k, v in value.items()}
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
            raise ManifestError(f"{source}: {prefix}{key}: unknown key{hint}; allowed: "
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
    if "pattern" in meta and not re.fullmatch(meta["pattern"], value):
        raise ManifestError(f"{source}: {where}: got {value!r}; allowed: letters, digits and "
                            "_ . - (not first), as it names files")
    if "choices" in meta and value not in meta["choices"]:
        raise ManifestError(f"{source}: {where}: got {value!r}; allowed: "
                            f"{', '.join(map(repr, meta['choices']))}")
    low, high = meta.get("min"), meta.get("max")
    if (low is not None and value < low) or (high is not None and value > high):
        bounds = (f"from {low} to {high}" if low is not None and high is not None
                  else f"at least {low}" if low is not None else f"at most {high}")
        raise ManifestError(f"{source}: {where}: got {value!r}; allowed: {bounds}")


def plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value
