"""xar: a learning robot that explains its own decisions.

Stages, each a subpackage: ``world_model`` (learned and ideal state-transition graphs),
``user_model``, ``importance``, ``present``. :func:`run_experiment` runs them from a manifest; :func:`explain` explains an SB3 agent on a
MiniGrid env.
"""

__version__ = "0.1.0"

from xar_pipeline.errors import LayoutError, ManifestError, QueryError, RunFolderError, XarError
from xar_pipeline.types import EvaluationResult, Policy, State, Transition, WorldModel


def run_experiment(manifest, out_dir, log=print, force=False):
    """Run ``manifest`` into the run folder ``out_dir``; see :mod:`xar_pipeline.run`."""
    from xar_pipeline.run import run_experiment as run  # torch loads only when a run starts

    return run(manifest, out_dir, log, force=force)


def explain(model, env_id, out_dir, **options):
    """Explain an SB3 agent acting in a MiniGrid env into the run folder ``out_dir``; see
    :func:`xar_pipeline.studies.minigrid.explain.explain`."""
    from xar_pipeline.studies.minigrid.explain import explain as run  # torch loads at the run

    return run(model, env_id, out_dir, **options)


__all__ = [
    "EvaluationResult", "LayoutError", "ManifestError", "Policy", "QueryError",
    "RunFolderError", "State", "Transition", "WorldModel", "XarError", "__version__",
    "explain", "run_experiment",
]
