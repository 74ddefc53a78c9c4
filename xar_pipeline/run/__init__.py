"""Running a study: :func:`run_experiment` hands a manifest to its study's runner (the
registry, :mod:`xar_pipeline.run.registry`) under the process-wide settings, into a run folder.

What every study shares lives here: :class:`RunResult` and the run folder; ``results.json``'s
header and writer are :mod:`xar_pipeline.run.results`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from xar_pipeline.errors import RunFolderError
from xar_pipeline.run.registry import STUDIES, load_manifest, parse_manifest


@dataclass(frozen=True)
class RunResult:
    out_dir: Path
    results: dict[str, Any]
    summary: tuple[str, ...] = ()  # a few lines for the terminal


def run_experiment(manifest: Any, out_dir: str | Path, log=print) -> RunResult:
    """Run every stage of ``manifest`` and write the run folder ``out_dir``, under the
    process-wide settings of :func:`xar_pipeline.settings.process_settings` (restored after)."""
    from xar_pipeline.settings import process_settings

    runner = STUDIES[manifest.env.id].load("runner")
    with process_settings(manifest):
        return runner(manifest, run_folder(out_dir), log)


def run_folder(out_dir: str | Path) -> Path:
    """``out_dir``, created if needed; an error if it is a file."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise RunFolderError(f"{out}: exists and is not a folder; give --out a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunFolderError(f"{out}: cannot create the run folder ({exc.strerror}); give "
                             "--out a folder you can write to") from None
    return out


__all__ = ["RunResult", "STUDIES", "load_manifest", "parse_manifest", "run_experiment",
           "run_folder"]
