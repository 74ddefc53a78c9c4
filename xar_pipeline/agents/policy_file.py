"""A manifest's ``policy:``, an agent trained elsewhere: the section, and reading its zip as
data, checked against the study's env before anything runs (no torch: ``xar validate`` uses
this). The key/door and MiniGrid studies share it; each manifest says its env's spaces
(``spaces()``) and how to train a policy that fits them (``space_fix()``)."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path

from xar_pipeline.agents.sb3 import (
    ALGORITHMS,
    AlgorithmMismatch,
    PolicyZip,
    SpaceMismatch,
    check_policy_zip,
)
from xar_pipeline.errors import ManifestError


@dataclass(frozen=True)
class PolicyConfig:
    """An agent trained elsewhere: the zip SB3's ``model.save`` wrote, explained instead of
    training one. A relative ``path`` is read from the current directory."""

    #: quoted whole in errors (a path cut short names no file), so bounded here
    path: str = field(metadata={"max_length": 1024})
    algorithm: str = field(default="ppo", metadata={"choices": tuple(ALGORITHMS)})


def read_policy(manifest, source: str) -> PolicyZip:
    """The manifest's ``policy`` zip, read as data and checked against the env as far as its
    readable settings tell; a :class:`ManifestError` naming the file and what to do otherwise.
    Beside a policy, training settings would be recorded as if they had been used, so only
    ``training.eval_episodes`` may be given."""
    training = type(manifest.training)
    unused = training(eval_episodes=manifest.training.eval_episodes)
    given = [f.name for f in dataclasses.fields(training)
             if getattr(manifest.training, f.name) != getattr(unused, f.name)]
    if given:
        raise ManifestError(f"{source}: training: {', '.join(given)} given beside policy; a run "
                            "with a policy trains nothing, so only training.eval_episodes "
                            "applies: remove the others")
    path = Path(manifest.policy.path)
    if _missing(path):
        raise ManifestError(f"{source}: policy.path: got {str(path)!r}: no such file (a "
                            f"relative path is read from the current directory, {Path.cwd()}); "
                            "allowed: a zip that stable-baselines3's model.save wrote")
    try:
        policy = PolicyZip.read(path)
        check_policy_zip(policy, manifest.policy.algorithm, *manifest.spaces())
    except ValueError as exc:
        raise policy_error(manifest, source, exc) from None
    return policy


def _missing(path: Path) -> bool:
    """Whether nothing is at ``path`` (a name too long, say, is for the read to tell)."""
    try:
        os.lstat(path)
    except FileNotFoundError:
        return True
    except OSError:
        return False
    return False


def policy_error(manifest, source: str, exc: ValueError) -> ManifestError:
    """One line: the policy file, what is wrong with it, and what to do."""
    if isinstance(exc, SpaceMismatch):
        fix = manifest.space_fix()
    elif isinstance(exc, AlgorithmMismatch):
        fix = (f"set policy.algorithm: {exc.found}" if exc.found else
               f"set policy.algorithm to the one that trained it ({', '.join(ALGORITHMS)})")
    else:
        fix = "give policy.path a zip that stable-baselines3's model.save wrote"
    return ManifestError(f"{source}: policy.path: {manifest.policy.path!r}: {exc}; {fix}")
