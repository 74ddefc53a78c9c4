"""PPO training steps per second, and seconds and steps to reach 95% success on held-out
layouts, for a manifest's training settings (or others given with ``--set``).

    .venv/bin/python benchmarks/train_ppo.py [--manifest experiments/paper.yaml] [--seeds 0 1 2]
        [--set n_envs=64 batch_size=1024 ...]

Trains as ``xar run`` does (same env, split and hyperparameters, one torch thread), but
every ``check_every`` steps evaluates the policy on the *held-out* layouts (time excluded),
both sampling its actions (as the run's ``policy.success_rate``) and greedily (its
``policy.greedy``), and reports the training seconds at the first check where each reaches
95%; it stops when both have, or with ``--full-curve`` goes on to the budget.
"""

import argparse
import dataclasses
import time

import torch
import yaml

from xar_pipeline.agents import PPOAgent, evaluate_policy
from xar_pipeline.run import load_manifest
from xar_pipeline.run.registry import world_of

TARGET = 0.95
MODES = {"sampling": False, "greedy": True}  # mode -> evaluate_policy's deterministic


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--manifest", default="experiments/paper.yaml")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--full-curve", action="store_true",
                        help="keep training to the budget after reaching the target")
    parser.add_argument("--max-steps", type=int, default=None,
                        help="stop there (the learning-rate schedule still spans the budget)")
    parser.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE",
                        help="training settings instead of the manifest's (YAML values)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    manifest = load_manifest(args.manifest)
    world = world_of(manifest)
    cfg = manifest.training
    if args.set:
        changes = {k: yaml.safe_load(v) for k, v in (item.split("=", 1) for item in args.set)}
        cfg = dataclasses.replace(cfg, **{k: tuple(v) if isinstance(v, list) else v
                                          for k, v in changes.items()})
        print(f"settings: {changes}")
    for seed in args.seeds:
        train_layouts, held_out = world.split(seed)
        vec = world.make_vec_env(train_layouts, cfg.n_envs)
        vec.seed(seed)
        agent = PPOAgent.create(vec, cfg, seed)
        curve, reached, paused = [], {}, 0.0
        started = time.perf_counter()

        def on_step(timesteps: int) -> bool:
            nonlocal paused
            if timesteps < (len(curve) + 1) * cfg.check_every:
                return True
            pause_started = time.perf_counter()
            point = []
            for mode, deterministic in MODES.items():
                success = evaluate_policy(agent, lambda n: world.make_rollouts(held_out, n),
                                          held_out,
                                          args.episodes, seed, deterministic).success_rate
                point.append(f"{success:.2f}")
                if mode not in reached and success >= TARGET:
                    reached[mode] = (time.perf_counter() - started - paused, timesteps)
            curve.append(f"{timesteps // 1000}k:{'/'.join(point)}")
            paused += time.perf_counter() - pause_started
            if args.max_steps and timesteps >= args.max_steps:
                return False
            return len(reached) < len(MODES) or args.full_curve

        agent.learn(cfg.total_timesteps, on_step)
        training_seconds = time.perf_counter() - started - paused
        print(f"seed {seed}: {agent.timesteps / training_seconds:,.0f} PPO steps/s")
        for mode in MODES:
            print(f"  {mode}: " + (f"{TARGET:.0%} held-out success after {reached[mode][0]:.1f} s"
                                   f" ({reached[mode][1]:,} steps)" if mode in reached else
                                   f"never reached {TARGET:.0%} in {agent.timesteps:,} steps"))
        print(f"  held-out success (sampling/greedy) by steps: {' '.join(curve)}")

if __name__ == "__main__":
    main()
