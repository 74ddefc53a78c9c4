"""``results.json``: the header every study's results start with, and the one writer.

The run-folder contract (README, "Run folder"): ``xar_version``, ``seed``, ``manifest``,
``versions`` and ``timings`` head every study's results; each study adds its own keys.
"""

from __future__ import annotations

import platform
from importlib import metadata
from pathlib import Path
from typing import Any, Mapping

from xar_pipeline import __version__
from xar_pipeline._files import write_json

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
