"""The one registry: ``env.id`` -> the study that runs it (its manifest class, the manifest's
extra checks and its runner), and reading a manifest file into the right class.

Entries name modules as strings, imported when used: ``xar validate`` loads only the chosen
study's manifest module, and only a run loads torch.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from xar_pipeline.config import convert, read_yaml
from xar_pipeline.errors import ManifestError, shown


@dataclass(frozen=True)
class Study:
    """Where one study's parts live, each as ``"module:name"``."""

    manifest: str   # the manifest dataclass
    check: str      # check(manifest, source): what the converter cannot see (raises)
    runner: str     # run(manifest, out, log) -> RunResult
    #: world(manifest) -> a World (xar_pipeline/world.py), for the studies the scenario
    #: pipeline runs; None for the tabular ones, which explain Q-tables, not plans
    world: str | None = None

    def load(self, part: str) -> Any:
        module, name = getattr(self, part).split(":")
        return getattr(importlib.import_module(module), name)

    @property
    def has_world(self) -> bool:
        return self.world is not None


STUDIES: dict[str, Study] = {
    "keydoor": Study("xar_pipeline.studies.keydoor.manifest:Manifest",
                     "xar_pipeline.studies.keydoor.manifest:check",
                     "xar_pipeline.studies.keydoor.run:run_keydoor",
                     "xar_pipeline.studies.keydoor.world:KeyDoorWorld"),
    "minigrid": Study("xar_pipeline.studies.minigrid.manifest:MiniGridManifest",
                      "xar_pipeline.studies.minigrid.manifest:check",
                      "xar_pipeline.studies.minigrid.run:run_minigrid",
                      "xar_pipeline.studies.minigrid.world:MiniGridWorld"),
    "gridworld": Study("xar_pipeline.studies.gridworld.manifest:GridManifest",
                       "xar_pipeline.studies.gridworld.manifest:check",
                       "xar_pipeline.studies.gridworld.run:run_gridworld"),
    "aibo_survival": Study("xar_pipeline.studies.petrobot.manifest:SurvivalManifest",
                           "xar_pipeline.studies.petrobot.manifest:check_survival",
                           "xar_pipeline.studies.petrobot.survival:run_survival"),
    "aibo_preferences": Study("xar_pipeline.studies.petrobot.manifest:PreferenceManifest",
                              "xar_pipeline.studies.petrobot.manifest:check_preferences",
                              "xar_pipeline.studies.petrobot.preferences:run_preferences"),
}


def world_of(manifest: Any) -> Any:
    """The :class:`~xar_pipeline.world.World` of a manifest of a scenario-pipeline study
    (``env.id`` keydoor or minigrid); a ``ValueError`` for a tabular study's."""
    study = STUDIES[manifest.env.id]
    if not study.has_world:
        raise ValueError(f"env.id {manifest.env.id!r} is a tabular study, with no world")
    return study.load("world")(manifest)


def load_manifest(path: str | Path) -> Any:
    """Read and validate a manifest file. Raises :class:`ManifestError` on any problem."""
    path = Path(path)
    data = read_yaml(path)
    if data is None:
        raise ManifestError(f"{path}: the manifest is empty; it needs at least a name")
    return parse_manifest(data, source=str(path))


def parse_manifest(data: Any, source: str = "manifest") -> Any:
    """Validate already-parsed manifest data (a mapping); ``env.id`` picks the study."""
    if not isinstance(data, dict):
        raise ManifestError(f"{source}: top level: got {shown(data)} ({type(data).__name__}); "
                            "expected a mapping with at least a name")
    env = data.get("env", {})
    if not isinstance(env, dict):
        raise ManifestError(f"{source}: env: got {shown(env)} ({type(env).__name__}); expected a "
                            "mapping, e.g. {id: keydoor, size: 7}")
    env_id = env.get("id", "keydoor")
    if not isinstance(env_id, str) or env_id not in STUDIES:
        raise ManifestError(f"{source}: env.id: got {shown(env_id)}; allowed: "
                            f"{', '.join(map(repr, STUDIES))}")
    study = STUDIES[env_id]
    manifest = convert(data, study.load("manifest"), "", source)
    check: Callable[[Any, str], None] = study.load("check")
    check(manifest, source)
    return manifest
