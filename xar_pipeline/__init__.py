"""xar: a learning robot that explains its own decisions.

Stages, each a subpackage: ``world_model`` (learned and ideal state-transition graphs),
``user_model``, ``importance``, ``present``. :func:`run_experiment` runs them from a manifest; :func:`explain` explains an SB3 agent on a
MiniGrid env.
"""

from xar_pipeline._version import __version__
from xar_pipeline.errors import LayoutError, ManifestError, QueryError, RunFolderError, XarError
from xar_pipeline.types import EvaluationResult, Policy, State, Transition, WorldModel


def __getattr__(name: str):
    """:func:`run_experiment` and :func:`explain`, handed on when first used: importing xar
    loads neither a study nor torch."""
    if name == "run_experiment":
        from xar_pipeline.run import run_experiment  # see :mod:`xar_pipeline.run`

        return run_experiment
    if name == "explain":
        # an SB3 agent acting in a MiniGrid env, explained into a run folder
        from xar_pipeline.studies.minigrid.explain import explain

        return explain
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "EvaluationResult", "LayoutError", "ManifestError", "Policy", "QueryError",
    "RunFolderError", "State", "Transition", "WorldModel", "XarError", "__version__",
    "explain", "run_experiment",
]
