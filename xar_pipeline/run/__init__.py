"""Running a study: :func:`run_experiment` hands a manifest to its study's runner (the
registry, :mod:`xar_pipeline.run.registry`) under the process-wide settings, into a run folder.

What every study shares lives here: :class:`RunResult` (:mod:`xar_pipeline.run.experiment`)
and the run folder (:mod:`xar_pipeline.run.folder`); ``results.json``'s header and writer are
:mod:`xar_pipeline.run.results`.
"""

from xar_pipeline.run.experiment import RunResult, run_experiment
from xar_pipeline.run.folder import run_folder
from xar_pipeline.run.registry import STUDIES, load_manifest, parse_manifest

__all__ = ["RunResult", "STUDIES", "load_manifest", "parse_manifest", "run_experiment",
           "run_folder"]
