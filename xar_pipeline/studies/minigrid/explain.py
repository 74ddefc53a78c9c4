"""``xar_pipeline.explain``: the MiniGrid study from Python, for an agent trained elsewhere.

It is the run ``xar run`` makes of a manifest with ``env.id: minigrid`` and ``policy:``: the
manifest is built from the arguments and checked by the same checks, and the model is read as
data from an SB3 zip (an in-memory model is saved to one first), so the CLI and this function
give the same run folder and the same typed results.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any, Sequence

from xar_pipeline.agents.sb3 import ALGORITHMS, PolicyZip
from xar_pipeline.errors import ManifestError


def explain(model: Any, env_id: str, out_dir: str | Path, *,
            env_seeds: Sequence[int] = (0,), env_kwargs: dict | None = None,
            algorithm: str | None = None, held_out_seeds: int = 200, eval_episodes: int = 100,
            importance: dict | None = None, world_model: dict | None = None,
            name: str | None = None, seed: int = 0, force: bool = False, log=print):
    """Explain an SB3 agent acting in a MiniGrid env: one scenario per env seed.

    Parameters
    ----------
    model
        The path of a zip SB3's ``model.save`` wrote, or a PPO, A2C or DQN model (saved to a
        temporary zip and read back as data, as a zip from elsewhere is; ``results.json``
        then names that temporary file, and its SHA-256 and the run folder's ``policy.zip``
        are the model's). It must see the env through MiniGrid's ``ImgObsWrapper`` (the
        egocentric 7 x 7 image).
    env_id, env_kwargs
        A registered MiniGrid env id and its keyword arguments.
    out_dir
        The run folder (new, empty, or an xar run folder; ``force`` for any other).
    env_seeds
        The layouts to explain, by env seed: one scenario each (``seed-<n>``).
    algorithm
        ``"ppo"``, ``"a2c"`` or ``"dqn"``; read from the model (or the zip's settings) if None.
    held_out_seeds, eval_episodes
        The evaluation: env seeds 10,000 .. 10,000 + ``held_out_seeds`` - 1, episodes run.
    importance, world_model
        Those manifest sections' settings (README, "Manifest"), e.g. ``{"background": 16}``.

    Returns
    -------
    RunResult
        ``results`` is what ``results.json`` holds; ``scenarios`` the typed
        :class:`~xar_pipeline.studies.keydoor.results.ScenarioResult` of each env seed.

    Raises
    ------
    ManifestError
        On any argument a manifest would be refused for (an env that is not MiniGrid's, a
        model whose observations are not the env's, ...), in one line naming it.
    """
    from xar_pipeline.run import parse_manifest, run_experiment

    with tempfile.TemporaryDirectory(prefix="xar-explain-") as folder:
        path, algorithm = _policy_file(model, algorithm, Path(folder))
        data = {"name": name or f"explain {env_id}", "seed": seed,
                "env": {"id": "minigrid", "name": env_id, "kwargs": dict(env_kwargs or {}),
                        "held_out_seeds": held_out_seeds},
                "training": {"eval_episodes": eval_episodes},
                "policy": {"path": str(path), "algorithm": algorithm},
                "world_model": dict(world_model or {}),
                "importance": dict(importance or {}),
                "scenarios": [{"id": f"seed-{s}", "env_seed": s} for s in env_seeds]}
        manifest = parse_manifest(data, source="explain()")
        return run_experiment(manifest, out_dir, log=log, force=force)


def _policy_file(model: Any, algorithm: str | None, folder: Path) -> tuple[Path, str]:
    """The zip to read the model from, and its algorithm."""
    if isinstance(model, (str, Path)):
        path = Path(model)
        if algorithm is None and path.is_file():
            try:
                algorithm = PolicyZip.read(path).algorithm()
            except ValueError:
                algorithm = None  # the manifest's check says what is wrong with the file
        return path, algorithm or "ppo"
    found = type(model).__name__.lower()
    if found not in ALGORITHMS or not hasattr(model, "save"):
        raise ManifestError(f"explain(): model: got a {type(model).__name__}; allowed: a path "
                            f"to an SB3 zip, or an SB3 {', '.join(ALGORITHMS.values())} model")
    path = folder / "policy.zip"
    model.save(path)
    return path, algorithm or found
