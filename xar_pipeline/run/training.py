"""Training a PPO agent on a study's layouts with experience recorded, and the finished
training a run folder keeps (``policy.zip``, ``experience.npz``, ``training.json``) and a rerun
reuses; a policy is loaded as data (:func:`load_policy`). The key/door and MiniGrid studies
use these.

The world (:class:`~xar_pipeline.world.World`) gives the env: ``world.make_vec_env(layouts,
n)`` PPO's training env, ``n`` copies drawing one of ``layouts`` at each reset and recording
every transition (the key/door room as arrays, or MiniGrid tasks), ``world.make_rollouts(
layouts, n)`` episodes side by side for the checks, and ``world.spaces()`` its observation
and action spaces; the manifest gives the settings: ``manifest.training`` is a
:class:`~xar_pipeline.agents.ppo_config.PPOConfig` with ``eval_episodes``.

With a manifest's ``policy:`` the agent was trained elsewhere: nothing is trained, the zip is
loaded as data (:func:`~xar_pipeline.agents.sb3.load_sb3`) and copied into the run folder as
its ``policy.zip``, with no training marker, so that no later run takes it for a finished
xar training. It comes with no experience: the learned world models are built from the
exploration episodes the world-model stage runs.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from tqdm import tqdm

from xar_pipeline._files import read_json, write_atomic, write_json
from xar_pipeline._version import __version__
from xar_pipeline.agents import evaluate_policy, sb3
from xar_pipeline.agents.evaluate import LEARNED_AT
from xar_pipeline.agents.policy_file import policy_error, read_policy
from xar_pipeline.errors import RunFolderError
from xar_pipeline.run.folder import keep
from xar_pipeline.run.seeds import Seeds, derive
from xar_pipeline.world_model import load_experience, record, save_experience

if TYPE_CHECKING:
    from xar_pipeline.agents.ppo import PPOAgent
    from xar_pipeline.world import World

POLICY_FILE = "policy.zip"
EXPERIENCE_FILE = "experience.npz"
TRAINING_MARKER = "training.json"  # written last: its presence means training finished
#: what the marker holds, key -> type; it records the SHA-256 of each of TRAINING_FILES
MARKER_KEYS = {"fingerprint": str, "sha256": dict, "timesteps": int, "checks": list,
               "seconds": (int, float), "seconds_checking": (int, float)}
TRAINING_FILES = (POLICY_FILE, EXPERIENCE_FILE)
#: the largest of each that is loaded
MAX_FILE_BYTES = {POLICY_FILE: sb3.MAX_FILE_BYTES, EXPERIENCE_FILE: record.MAX_FILE_BYTES}
#: the marker's format, part of the fingerprint: 2 records the files' SHA-256, so a marker
#: of an older xar (none) reads as another training, and the run trains again; 3: PPO no
#: longer divides MiniGrid's image codes by 255, so an egocentric training before it is another;
#: 4: a stalled training is started again (train), and the marker lists the attempts; 5: the
#: checks are of the sampling policy, with a held-out check (train), and a curriculum
MARKER_FORMAT = 5
#: the largest marker read back: one of a long training with a check every few steps is a
#: few MB (each check about 50 bytes)
MAX_MARKER_BYTES = 16 * 1024**2


def run_layouts(world: World, manifest, seeds: Seeds) -> tuple[list, list, list]:
    """A run's layouts: those trained on, those training checks itself on, and those the
    study evaluates the policy on (the world's held-out ones, split by :func:`hold_back`; all
    of them for a policy trained elsewhere, which xar does not train). ``seeds`` are the
    study's, with ``hold_back``."""
    train, held_out = world.split(manifest.seed)
    if manifest.policy is not None:
        return train, [], held_out
    return (train, *hold_back(held_out, seeds["hold_back"]))


def hold_back(held_out: list, seed: int) -> tuple[list, list]:
    """The held-out layouts in two: a seeded half that training checks itself on (its stop
    rule) and the rest, which the study evaluates the policy on, so that the figure a run
    reports is of rooms no decision of training looked at. A single layout serves both."""
    if len(held_out) < 2:
        return list(held_out), list(held_out)
    order = np.random.default_rng(seed).permutation(len(held_out))
    check = set(order[:len(held_out) // 2].tolist())
    return ([l for i, l in enumerate(held_out) if i in check],
            [l for i, l in enumerate(held_out) if i not in check])


def trained_agent(world: World, manifest, train_layouts: list, check_layouts: list, out: Path,
                  seeds: Seeds, log):
    """The agent, its experience and its training log: the finished training in ``out`` when
    it has the same settings, else a new one (saved, its marker written last); with the
    manifest's ``policy``, that agent (:func:`external_agent`)."""
    if manifest.policy is not None:
        return external_agent(world, manifest, out, log)
    fingerprint = training_fingerprint(manifest, train_layouts, check_layouts)
    reused = load_finished_training(out, fingerprint, world)
    if reused is not None:
        log(f"reusing the finished training in {out / TRAINING_MARKER}")
        for name in (*TRAINING_FILES, TRAINING_MARKER):
            keep(out / name)  # the run folder's own: not stale
        return reused
    # A marker of another training must not outlive this one, whatever stops it.
    (out / TRAINING_MARKER).unlink(missing_ok=True)
    agent, experience, training_log = train(world, manifest, train_layouts, check_layouts,
                                            seeds["train"], seeds["check"])
    stopped = curriculum_stop(training_log)
    if stopped:
        log(f"warning: {stopped}")
    agent.save(out / POLICY_FILE)
    save_experience(experience, out / EXPERIENCE_FILE)
    hashes = {name: file_sha256(out / name) for name in TRAINING_FILES}
    write_json(out / TRAINING_MARKER, {"fingerprint": fingerprint, "sha256": hashes,
                                       **training_log})
    return agent, experience, training_log


def external_agent(world: World, manifest, out: Path, log):
    """The agent of the manifest's ``policy`` zip, its (empty) experience and a log that says
    where it came from (``source``: path, SHA-256, algorithm) instead of training checks.

    The zip is read once: the bytes loaded are the bytes hashed and copied. A policy that does
    not fit the env is a :class:`ManifestError` naming the file, before any file of the run is
    written.
    """
    from xar_pipeline.agents.sb3 import load_sb3  # torch: only a run loads it

    started, spec = time.perf_counter(), manifest.policy
    source = f"manifest {manifest.name!r}"  # the runner is not told the manifest's file
    policy = read_policy(manifest, source)  # again: the file may have changed since
    try:
        agent = load_sb3(policy, spec.algorithm, *world.spaces())
    except ValueError as exc:
        raise policy_error(manifest, source, exc) from None
    log(f"explaining the {spec.algorithm.upper()} policy in {spec.path}; nothing is trained")
    # The folder's training, if any, is no longer the policy it explains.
    (out / TRAINING_MARKER).unlink(missing_ok=True)
    write_atomic(out / POLICY_FILE, lambda tmp: tmp.write_bytes(policy.content))
    origin = {"path": spec.path, "sha256": hashlib.sha256(policy.content).hexdigest(),
              "algorithm": spec.algorithm}
    return agent, {}, {"timesteps": policy.timesteps, "source": origin,
                       "seconds": time.perf_counter() - started}


def curriculum_stop(training_log: dict) -> str | None:
    """Where a curriculum ended before the world's own env got any training (a stage not
    passed in the budget, or passed as the budget ended), in words; None if it did not."""
    stages = training_log.get("curriculum") or []
    failed = next((s for s in stages if not s["passed"]), None)
    if failed is not None:
        return (f"the curriculum stopped at {failed['env']}, not learned within "
                f"{failed['timesteps']:,} steps: the policy never trained in the env itself")
    if stages and stages[-1]["timesteps"] >= training_log["timesteps"]:
        return "the curriculum used the whole budget: the policy never trained in the env itself"
    return None


def policy_record(training_log: dict) -> dict:
    """What results.json's ``policy`` says of where the policy came from: the training's
    steps and checks, or an external policy's ``source`` and the steps SB3 counted."""
    record = {"timesteps": training_log["timesteps"], "path": POLICY_FILE}
    if "source" in training_log:
        return {**record, "source": training_log["source"]}
    return {**record, "checks": training_log["checks"],
            "attempts": training_log.get("attempts", []),
            **({"curriculum": training_log["curriculum"]} if "curriculum" in training_log
               else {})}


def training_fingerprint(manifest, train_layouts: list, check_layouts: list) -> str:
    """What a finished training depends on; a rerun with the same fingerprint reuses it."""
    training = {k: v for k, v in manifest.to_dict()["training"].items() if k != "eval_episodes"}
    settings = {"xar_version": __version__, "env": manifest.to_dict()["env"],
                # MiniGrid generates a MiniGrid env's layouts from their seeds
                "minigrid": metadata.version("minigrid"),
                "training": training, "seed": manifest.seed,
                "layouts": [l.layout_id for l in train_layouts],
                "check_layouts": [l.layout_id for l in check_layouts], "marker": MARKER_FORMAT}
    return hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()


def load_finished_training(out: Path, fingerprint: str, world: World):
    """The finished training in ``out`` (agent, experience, log) if its marker has this
    fingerprint; None if there is none or it is another training. A marker xar did not
    write, a file missing, or one that is not the file the marker recorded (copied from
    another run, damaged) is a :class:`RunFolderError` naming it."""
    marker = out / TRAINING_MARKER
    if not marker.exists():  # anything else there (a folder, a FIFO) is read, and refused
        return None
    log = read_training_marker(marker)
    if log["fingerprint"] != fingerprint:
        return None
    check_marker(marker, log)
    for name in TRAINING_FILES:
        path = out / name
        if not path.is_file():
            raise RunFolderError(f"{path}: missing although {marker} says training "
                                 "finished; delete the marker to train again")
        if path.stat().st_size > MAX_FILE_BYTES[name]:  # not hashed: it would not be loaded
            raise RunFolderError(f"{path}: over {MAX_FILE_BYTES[name]:,} bytes, more than "
                                 f"xar saves; delete it and {marker} to train again")
        if file_sha256(path) != log["sha256"][name]:
            raise RunFolderError(f"{path}: not the file {marker.name} recorded (its SHA-256 "
                                 "differs: copied from another run, or damaged); delete "
                                 f"{marker} to train again")
    experience = load_experience(out / EXPERIENCE_FILE)  # first: it needs no torch
    return load_policy(world, out / POLICY_FILE), experience, log


class _MarkerError(RunFolderError):
    """A training marker that cannot be read: deleting it trains again."""

    def __init__(self, message: str):
        super().__init__(f"{message}; delete it to train again")


def read_training_marker(marker: Path) -> dict:
    """The marker's contents: a JSON object with a ``fingerprint``, at most
    :data:`MAX_MARKER_BYTES`, inside its run folder, else an error."""
    log = read_json(marker, MAX_MARKER_BYTES, _MarkerError, "training marker",
                    "a training marker written by xar", inside=marker.parent)
    if not isinstance(log, dict) or not isinstance(log.get("fingerprint"), str):
        raise _not_a_marker(marker, "no 'fingerprint'")
    return log


def check_marker(marker: Path, log: dict) -> None:
    """An error unless ``log`` has every key of a marker, of its type."""
    for key, kind in MARKER_KEYS.items():
        if not isinstance(log.get(key), kind):
            raise _not_a_marker(marker, f"{key!r} missing or of the wrong type")
    for name in TRAINING_FILES:
        if not isinstance(log["sha256"].get(name), str):
            raise _not_a_marker(marker, f"no SHA-256 of {name}")
    for check in log["checks"]:
        if not (isinstance(check, dict) and isinstance(check.get("timesteps"), int)
                and isinstance(check.get("success_rate"), (int, float))):
            raise _not_a_marker(marker, "'checks' holds an entry without timesteps and "
                                "success_rate")


def _not_a_marker(marker: Path, why: str) -> RunFolderError:
    return RunFolderError(f"{marker}: not a training marker written by xar ({why}); delete it "
                          "to train again")


def file_sha256(path: Path) -> str:
    with open(path, "rb") as file:
        return hashlib.file_digest(file, "sha256").hexdigest()


def load_policy(world: World, path: Path) -> PPOAgent:
    """The saved policy of a training in ``world`` (its spaces are the env's); a
    :class:`RunFolderError` naming the file if it cannot be loaded."""
    from xar_pipeline.agents.ppo import PPOAgent  # torch: only a run loads it

    return PPOAgent.load(path, *world.spaces())


#: A training that stalls is started again: if the sampling policy succeeds in under
#: STALL_BELOW of its check episodes at each of the first STALL_CHECKS checks, PPO has found no
#: reward to learn from, and the attempt is dropped for a new one whose seed derives from the
#: run's; at most MAX_ATTEMPTS in all. Chosen on paper.yaml's seeds 0-9 (README, Robustness):
#: seed 1 succeeded in 0 % at each of 9 checks (to 368k steps); of the nine others the slowest,
#: seed 0, was at 0-1 % for 3 checks and at 66 % by the 4th; 5 checks leave one to spare.
#: With a curriculum the rule holds in each stage.
STALL_CHECKS = 5
STALL_BELOW = 0.05
MAX_ATTEMPTS = 4


def train(world: World, manifest, train_layouts: list, check_layouts: list, seed: int,
          check_seed: int):
    """Train PPO on ``train_layouts`` until the agent is good (:func:`_attempt`: it succeeds
    often enough there, and on the held-out ``check_layouts``), or the budget ends; a training
    that stalls is started again with a derived seed (:data:`STALL_CHECKS`).

    Returns the agent, the experience recorded in every env copy of the world's own stage of
    the attempt kept (the policy's own), and a log of the checks and attempts.
    """
    started, attempts = time.perf_counter(), []
    for attempt in range(MAX_ATTEMPTS):
        attempt_seed = seed if attempt == 0 else derive(seed, attempt)
        agent, experience, log = _attempt(world, manifest, train_layouts, check_layouts,
                                          attempt_seed, check_seed)
        attempts.append({"seed": attempt_seed, "timesteps": agent.timesteps,
                         "stalled": log["stalled"]})
        if not log["stalled"]:
            break
    log = {"timesteps": agent.timesteps, "checks": log["checks"], "attempts": attempts,
           **({"curriculum": log["curriculum"]} if log["curriculum"] else {}),
           "seconds": time.perf_counter() - started,
           "seconds_checking": log["seconds_checking"]}
    return agent, experience, log


def _attempt(world: World, manifest, train_layouts: list, check_layouts: list, seed: int,
             check_seed: int):
    """One training from ``seed``: the agent, its experience of the world's own rooms and a
    log of its checks, its curriculum, and whether it stalled.

    The world's easier worlds come first (``world.curriculum()``: MiniGrid's smaller rooms),
    each until the sampling policy succeeds in ``stop_at_success`` of its check episodes on
    that world's training rooms; one PPO model goes through them all, within one budget. In
    the world's own stage training stops when the agent is good (:func:`_train_stage`).
    """
    from xar_pipeline.agents.ppo import PPOAgent  # torch: a run only

    log = {"checks": [], "curriculum": [], "seconds_checking": 0.0, "stalled": False}
    agent = None
    for name, stage in [*world.curriculum(), (None, world)]:
        own = stage is world
        layouts = train_layouts if own else stage.split(manifest.seed)[0]
        vec = stage.make_vec_env(layouts, manifest.training.n_envs)  # it records every step
        vec.seed(seed)
        if agent is None:
            agent = PPOAgent.create(vec, manifest.training, seed)
        else:
            agent.use_env(vec)
        passed = _train_stage(agent, stage, manifest.training, layouts,
                              check_layouts if own else None, seed, check_seed, name, log)
        if own:
            return agent, vec.experience, log
        vec.close()
        log["curriculum"].append({"env": name, "timesteps": agent.timesteps, "passed": passed})
        if not passed:  # stalled, or the budget ended: the world's own rooms are not reached
            return agent, {}, log
    raise AssertionError("the world's own stage is the last")


def _train_stage(agent, stage: World, cfg, layouts: list, check_layouts: list | None,
                 seed: int, check_seed: int, name: str | None, log: dict) -> bool:
    """Train ``agent`` in ``stage`` until it passes, stalls or the budget ends; whether it
    passed. Its checks go into ``log``.

    Every ``check_every`` steps the sampling policy (as the agent acts) is checked on the
    stage's training ``layouts``; it passes at ``stop_at_success``. With ``check_layouts``
    (the world's own stage) that is not yet enough: on those held-out rooms it must also
    succeed in :data:`LEARNED_AT` of its episodes sampling and in ``stop_greedy_at`` greedily
    (the plan a study explains is the greedy rollout).
    """
    stage_checks, passed = [], False
    log["stalled"] = False  # of this stage's checks alone

    def success(on: list, deterministic: bool) -> float:
        return evaluate_policy(agent, lambda n: stage.make_rollouts(on, n), on,
                               cfg.check_episodes, check_seed,
                               deterministic=deterministic).success_rate

    def on_step(timesteps: int) -> bool:
        """Advance the bar; every ``check_every`` steps, check and maybe stop."""
        nonlocal passed
        bar.update(timesteps - bar.n)
        if timesteps < (len(log["checks"]) + 1) * cfg.check_every:
            return True
        check_started = time.perf_counter()
        check = {"timesteps": timesteps, "success_rate": success(layouts, False),
                 **({"stage": name} if name else {})}
        passed = check["success_rate"] >= cfg.stop_at_success
        if passed and check_layouts is not None:  # good on its rooms; on rooms never seen?
            held_out = {"success_rate": success(check_layouts, False)}
            passed = held_out["success_rate"] >= LEARNED_AT
            if passed and cfg.stop_greedy_at > 0:  # a greedy policy that loops is slow to check
                held_out["greedy"] = success(check_layouts, True)
                passed = held_out["greedy"] >= cfg.stop_greedy_at
            check["held_out"] = held_out
        log["checks"].append(check)
        stage_checks.append(check)
        log["seconds_checking"] += time.perf_counter() - check_started
        bar.set_postfix(success=f"{check['success_rate']:.2f}")
        log["stalled"] = not passed and len(stage_checks) == STALL_CHECKS and all(
            c["success_rate"] < STALL_BELOW for c in stage_checks)
        return not passed and not log["stalled"]

    what = f", {name}" if name else ""
    with tqdm(total=cfg.total_timesteps, initial=agent.timesteps, unit="step",
              desc=f"train PPO (seed {seed}{what})", file=sys.stderr, disable=None,
              mininterval=1.0) as bar:
        agent.learn(cfg.total_timesteps, on_step)
    return passed
