"""``results.json``: the header every study's results start with, the one writer, and the
one reader with the checks every reader of a run's results makes.

The run-folder contract (README, "Run folder"): ``xar_version``, ``seed``, ``manifest``,
``versions`` and ``timings`` head every study's results; each study adds its own keys.

A run folder may come from anyone (a shared folder, a download), so what its results.json
says is checked before it is used: :func:`read_results` reads it bounded, and its readers
take each field through :func:`value_at` (its type), :func:`run_id` (an id that names
files) and :func:`run_file` (a path that stays in the run folder), each one line naming the
field.
"""

from __future__ import annotations

import os
import platform
import re
from importlib import metadata
from pathlib import Path, PurePosixPath
from typing import Any, Mapping

from xar_pipeline._files import is_inside, read_json, write_json
from xar_pipeline._version import __version__
from xar_pipeline.config import FILE_NAME
from xar_pipeline.errors import shown, short_text

RESULTS_FILE = "results.json"
#: the largest results.json read back: a MiniGrid run's holds about 60 kB a scenario, a
#: tabular study's under 300 kB, so a thousand scenarios fit
RESULTS_LIMIT = 64 * 2**20
RESULTS_ALLOWED = "the results.json of a run xar wrote (run the manifest again)"
MAX_ID_LENGTH = 64  # FILE_NAME's pattern allows no longer
MAX_PATH_LENGTH = 1024
PATH_ALLOWED = "a path inside the run folder, relative, without '..'"
_MISSING = object()
#: the packages whose versions results.json records
PACKAGES = ("torch", "stable-baselines3", "gymnasium", "minigrid", "networkx", "numpy")


def results_header(manifest: Any, timings: Mapping[str, float]) -> dict[str, Any]:
    """The contract's first keys, from the manifest and the stage timings."""
    return {"xar_version": __version__, "seed": manifest.seed, "manifest": manifest.to_dict(),
            "versions": versions(), "timings": dict(timings)}


def write_results(out: Path, manifest: Any, timings: Mapping[str, float],
                  body: Mapping[str, Any]) -> dict[str, Any]:
    """Write ``out/results.json`` (atomically): the contract's header, then the study's own
    keys. Returns what it wrote."""
    results = {**results_header(manifest, timings), **body}
    write_json(out / RESULTS_FILE, results)
    return results


def versions() -> dict[str, str]:
    """The Python and package versions a run used, for ``results.json``."""
    found = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def read_results(run_dir: str | Path, error: type[Exception], purpose: str) -> tuple[dict, str]:
    """A finished run's ``results.json`` and its study (``env.id``), or ``error`` saying why
    not: no folder, no results (the run did not finish), or not a file xar wrote (over
    :data:`RESULTS_LIMIT`, not JSON, nested too deep, a link out of the run folder, no
    ``manifest.env.id``). ``purpose`` ends the messages: what the caller would do with the
    run. The rest of the file is as trusted as the folder: its readers check what they use
    (:func:`value_at`, :func:`run_id`, :func:`run_file`)."""
    run = Path(run_dir)
    results_file = run / RESULTS_FILE
    if not run.is_dir():
        raise error(f"{run_dir}: no such run folder; run a manifest into it first "
                    f"(xar run MANIFEST --out DIR) {purpose}")
    if not os.path.lexists(results_file):
        raise error(f"{run_dir}: holds no results.json, so no finished run {purpose}; run the "
                    "manifest into it first (xar run MANIFEST --out DIR)")
    results = read_json(results_file, RESULTS_LIMIT, error, "results file", RESULTS_ALLOWED,
                        inside=run)
    return results, value_at(results, ("manifest", "env", "id"), str, results_file, error)


def value_at(data: Any, keys: tuple[str, ...], kind: type | tuple[type, ...], where: str | Path,
             error: type[Exception], default: Any = _MISSING) -> Any:
    """``data[keys[0]][keys[1]]...`` of a file xar wrote, if each step is a mapping and the
    value a ``kind``; ``default`` where the last key is missing, if given; else ``error``
    naming the field below ``where`` (the file, a :class:`Path`, or a field of it, a text):
    "RUN/results.json: manifest.env: got [1] (a list); allowed: a mapping, as the run wrote
    it"."""
    value = data
    for depth, key in enumerate(keys):
        typed(value, dict, _field(where, keys[:depth]), error)
        if key not in value:
            if depth == len(keys) - 1 and default is not _MISSING:
                return default
            raise error(f"{_field(where, keys[:depth + 1])}: missing; allowed: "
                        f"{_kind_name(kind)}, as the run wrote it (run the manifest again)")
        value = value[key]
    return typed(value, kind, _field(where, keys), error)


def _field(where: str | Path, keys: tuple[str, ...]) -> str:
    """The name of the field ``keys`` below ``where``: "RUN/results.json: manifest.env" below
    the file (a path), "RUN/results.json: explanations[0].state" below a field (a text)."""
    if not keys:
        return str(where)
    return f"{where}{': ' if isinstance(where, Path) else '.'}{'.'.join(keys)}"


def typed(value: Any, kind: type | tuple[type, ...], field: str, error: type[Exception]) -> Any:
    """``value`` if it is a ``kind`` (a bool is no number), else ``error`` naming ``field``
    ("RUN/results.json: scenarios[0].conditions")."""
    if isinstance(value, kind) and not (isinstance(value, bool) and bool not in _kinds(kind)):
        return value
    raise error(f"{field}: got {shown(value)} ({_kind_name(type(value))}); allowed: "
                f"{_kind_name(kind)}, as the run wrote it (run the manifest again)")


def _kinds(kind: type | tuple[type, ...]) -> tuple[type, ...]:
    return kind if isinstance(kind, tuple) else (kind,)


def _kind_name(kind: type | tuple[type, ...]) -> str:
    """"a mapping", "a list", "a text", "a number" or "a text or null", for messages."""
    names = {dict: "a mapping", list: "a list", str: "a text", int: "a number",
             float: "a number", bool: "true or false", type(None): "null"}
    return " or ".join(dict.fromkeys(names.get(k, f"a {k.__name__}") for k in _kinds(kind)))


def run_id(value: Any, field: str, error: type[Exception]) -> str:
    """``value`` if it is an id by the manifests' rule (:data:`~xar_pipeline.config.FILE_NAME`:
    ids name files and folders, and are written into pages and CSV files), else ``error``
    naming ``field`` (a scenario's "RUN/results.json: scenarios[0].id")."""
    allowed = FILE_NAME["pattern_text"]
    short_text(typed(value, str, field, error), field, MAX_ID_LENGTH, allowed, error)
    if not re.fullmatch(FILE_NAME["pattern"], value):
        raise error(f"{field}: got {shown(value)}; allowed: {allowed}")
    return value


def relative_path(value: Any, field: str, error: type[Exception]) -> str:
    """``value`` if it reads as a file of a run folder (a panel, an image, a world model):
    a relative path, no ``..``, no NUL; else ``error`` naming ``field``."""
    short_text(typed(value, str, field, error), field, MAX_PATH_LENGTH, PATH_ALLOWED, error)
    parts = PurePosixPath(value).parts
    if not parts or value.startswith(("/", "\\")) or ".." in parts or "\0" in value:
        raise error(f"{field}: got {shown(value)}; allowed: {PATH_ALLOWED}")
    return value


def run_file(run: str | Path, relative: Any, field: str, error: type[Exception]) -> Path:
    """``run / relative``, a file ``results.json`` names (a panel, an image, a world model),
    if :func:`relative_path` allows it and it stays inside ``run`` through any link; else
    ``error`` naming ``field``. Whether the file exists is its reader's to say."""
    path = Path(run) / relative_path(relative, field, error)
    if not is_inside(path, run):
        raise error(f"{field}: got {shown(relative)}, which leads out of {run} (a link); "
                    f"allowed: {PATH_ALLOWED}")
    return path
