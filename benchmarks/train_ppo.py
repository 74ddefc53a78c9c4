"""PPO training steps per second, and seconds to reach 95% success on held-out layouts,
for the default manifest.

    .venv/bin/python benchmarks/train_ppo.py [--manifest experiments/default.yaml] [--seeds 0]

Trains as ``xar run`` does (same env, split and hyperparameters, one torch thread), but
every ``check_every`` steps evaluates the policy on the *held-out* layouts (time excluded),
both sampling its actions (as the run's ``policy.success_rate``) and greedily (its
``policy.greedy``), and reports the training seconds at the first check where each reaches
95%; it stops when both have, or with ``--full-curve`` goes on to the budget.
"""

import argparse
import time

import torch

from xar_pipeline.agents import PPOAgent, evaluate_policy, make_vec_env
from xar_pipeline.run import load_manifest
from xar_pipeline.studies.keydoor.training import split_layouts

TARGET = 0.95
MODES = {"sampling": False, "greedy": True}  # mode -> evaluate_policy's deterministic


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--manifest", default="experiments/default.yaml")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--full-curve", action="store_true",
                        help="keep training to the budget after reaching the target")
    args = parser.parse_args()
    torch.set_num_threads(1)
    manifest = load_manifest(args.manifest)
    cfg = manifest.training
    for seed in args.seeds:
        rooms = {manifest.layout(s).room.layout_id: manifest.layout(s).room
                 for s in manifest.scenarios}
        train_layouts, held_out = split_layouts(manifest, rooms, seed)
        vec = make_vec_env(lambda i: manifest.make_env(train_layouts), cfg.n_envs, seed)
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
                success = evaluate_policy(agent, lambda: manifest.make_env(held_out), held_out,
                                          args.episodes, seed, deterministic).success_rate
                point.append(f"{success:.2f}")
                if mode not in reached and success >= TARGET:
                    reached[mode] = (time.perf_counter() - started - paused, timesteps)
            curve.append(f"{timesteps // 1000}k:{'/'.join(point)}")
            paused += time.perf_counter() - pause_started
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
