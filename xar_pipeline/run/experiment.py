"""What a run gives back (:class:`RunResult`) and :func:`run_experiment`, which hands a
manifest to its study's runner under the process-wide settings, into a run folder."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from xar_pipeline.run.folder import run_folder
from xar_pipeline.run.registry import STUDIES


@dataclass(frozen=True)
class RunResult:
    out_dir: Path
    results: dict[str, Any]
    summary: tuple[str, ...] = ()  # a few lines for the terminal
    #: the key/door and MiniGrid studies' typed results of each scenario
    #: (:class:`~xar_pipeline.studies.keydoor.results.ScenarioResult`), as results.json has them
    scenarios: tuple = ()
    #: the CLI's last line where the run's agent did not learn its task, else None
    warning: str | None = None


def run_experiment(manifest: Any, out_dir: str | Path, log=print, force: bool = False
                   ) -> RunResult:
    """Run every stage of ``manifest`` and write the run folder ``out_dir``, under the
    process-wide settings of :func:`xar_pipeline.settings.process_settings` (restored after).

    ``out_dir`` must be new, empty or an xar run folder; ``force`` uses any folder
    (:mod:`xar_pipeline.run.folder`)."""
    from xar_pipeline.settings import process_settings

    runner = STUDIES[manifest.env.id].load("runner")
    with process_settings(manifest), run_folder(out_dir, manifest, force) as out:
        return runner(manifest, out, log)
