"""PPO's training steps per second on the paper's room, for settings side by side in one
process: the env (a DummyVecEnv of recorded KeyDoorEnv copies, as xar trained before issue 16,
or the batched KeyDoorVecEnv, which records too), the number of env copies, the rollout and minibatch sizes, and torch's
thread count. No checks: the figure is the learning loop alone.

    .venv/bin/python benchmarks/ppo_throughput.py [--steps 100000]
        [--manifest experiments/paper.yaml]

Each line is one setting; ``x`` is its speed over the first line's (the configuration of
xar before issue 16), measured minutes apart on the same machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import torch
from machine_unit import unit_seconds

from xar_pipeline.agents import PPOAgent, RecordedVecEnv
from xar_pipeline.envs.keydoor_vec import KeyDoorVecEnv
from xar_pipeline.run import load_manifest
from xar_pipeline.run.registry import world_of

#: (label, env kind, PPO settings, torch threads); the first is xar's before issue 16
SETTINGS = [
    ("before: recorded DummyVecEnv, 8 x 128, batch 256, 4 epochs", "dummy",
     dict(n_envs=8, n_steps=128, batch_size=256, n_epochs=4), 1),
    ("batched env, 8 envs x 128, batch 256, 4 epochs", "batched",
     dict(n_envs=8, n_steps=128, batch_size=256, n_epochs=4), 1),
    ("batched env, 64 envs x 64, batch 1024, 4 epochs", "batched",
     dict(n_envs=64, n_steps=64, batch_size=1024, n_epochs=4), 1),
    ("now: batched env, 64 envs x 64, batch 1024, 8 epochs", "batched",
     dict(n_envs=64, n_steps=64, batch_size=1024, n_epochs=8), 1),
    ("now, with 2 torch threads", "batched",
     dict(n_envs=64, n_steps=64, batch_size=1024, n_epochs=8), 2),
]


def steps_per_second(manifest, world, layouts, kind: str, settings: dict, threads: int,
                     steps: int) -> float:
    cfg = dataclasses.replace(manifest.training, **settings)
    if kind == "dummy":
        vec = RecordedVecEnv(lambda: world.make_env(layouts), cfg.n_envs)
    else:
        vec = KeyDoorVecEnv(layouts, cfg.n_envs, manifest.env.observation)
    vec.seed(0)
    agent = PPOAgent.create(vec, cfg, seed=0)
    torch.set_num_threads(threads)
    started = time.perf_counter()
    agent.learn(steps)
    seconds = time.perf_counter() - started
    torch.set_num_threads(1)
    return agent.timesteps / seconds


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--manifest", default="experiments/paper.yaml")
    parser.add_argument("--steps", type=int, default=100_000)
    args = parser.parse_args()
    manifest = load_manifest(args.manifest)
    world = world_of(manifest)
    layouts, _ = world.split(manifest.seed)
    first = None
    for label, kind, settings, threads in SETTINGS:
        rate = steps_per_second(manifest, world, layouts, kind, settings, threads, args.steps)
        first = first or rate
        print(f"{label:<52} {rate:8.0f} steps/s  x{rate / first:.2f}", flush=True)
    unit = unit_seconds()
    print(f"unit: {unit:.1f} s (100,000 random DoorKey-8x8 steps); the first setting runs "
          f"{first * unit:,.0f} steps a unit")


if __name__ == "__main__":
    main()
