"""``results.json``: the header every study's results start with, and the one writer.

The run-folder contract (README, "Run folder"): ``xar_version``, ``seed``, ``manifest``,
``versions`` and ``timings`` head every study's results; each study adds its own keys.
"""

from __future__ import annotations

import platform
from importlib import metadata
from pathlib import Path
from typing import Any, Mapping

from xar_pipeline._files import write_json
from xar_pipeline._version import __version__

RESULTS_FILE = "results.json"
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
    not: no folder, no results (the run did not finish), or not a file xar wrote. ``purpose``
    ends the messages: what the caller would do with the run."""
    import json

    results_file = Path(run_dir) / RESULTS_FILE
    if not Path(run_dir).is_dir():
        raise error(f"{run_dir}: no such run folder; run a manifest into it first "
                    f"(xar run MANIFEST --out DIR) {purpose}")
    if not results_file.is_file():
        raise error(f"{run_dir}: holds no results.json, so no finished run {purpose}; run the "
                    "manifest into it first (xar run MANIFEST --out DIR)")
    try:
        results = json.loads(results_file.read_text(encoding="utf-8"))
        return results, results["manifest"]["env"]["id"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise error(f"{results_file}: not the results of a run xar wrote ({exc!r}); run the "
                    "manifest again") from None
