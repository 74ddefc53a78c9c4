"""Key/door env steps per second against MiniGrid's own DoorKey-8x8, in the same run.

    .venv/bin/python benchmarks/env_steps.py [--steps 100000]

Both are built by gymnasium.make (same wrappers) and stepped with uniformly random actions,
resetting at episode ends, on an 8 x 8 room. Then the batched KeyDoorVecEnv that PPO trains
on, 64 copies stepped as arrays, against what it replaced, a DummyVecEnv of 64 KeyDoorEnv
copies each recording its experience (both record).
"""

import argparse
import time

import gymnasium
import numpy as np
from machine_unit import steps_per_second  # registers MiniGrid-DoorKey-8x8-v0

import xar_pipeline.envs  # noqa: F401  (registers xar/KeyDoor-v0)
from xar_pipeline.agents import RecordedVecEnv
from xar_pipeline.envs.keydoor import KeyDoorEnv, all_layouts
from xar_pipeline.envs.keydoor_vec import KeyDoorVecEnv


def vec_steps_per_second(vec, n_steps: int) -> float:
    """Random steps per second of a VecEnv (every copy's step counted)."""
    actions = np.random.default_rng(0).integers(5, size=(n_steps // vec.num_envs, vec.num_envs))
    vec.seed(0)
    vec.reset()
    started = time.perf_counter()
    for action in actions:
        vec.step(action)
    return actions.size / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=100_000)
    args = parser.parse_args()
    doorkey = steps_per_second(gymnasium.make("MiniGrid-DoorKey-8x8-v0"), args.steps)
    print(f"MiniGrid-DoorKey-8x8-v0           {doorkey:10.0f} steps/s")
    for observation in ("symbolic", "egocentric"):
        env = gymnasium.make("xar/KeyDoor-v0", size=8, observation=observation)
        ours = steps_per_second(env, args.steps)
        print(f"xar/KeyDoor-v0 size 8 {observation:<11} {ours:10.0f} steps/s   "
              f"ratio to DoorKey {ours / doorkey:5.2f}")
    layouts = all_layouts(8)
    copies = vec_steps_per_second(RecordedVecEnv(lambda: KeyDoorEnv(size=8, layouts=layouts), 64),
                                  args.steps)
    batched = vec_steps_per_second(KeyDoorVecEnv(layouts, 64), args.steps)
    print(f"64 recorded KeyDoorEnv copies     {copies:10.0f} steps/s   "
          f"ratio to DoorKey {copies / doorkey:5.2f}")
    print(f"KeyDoorVecEnv, 64 copies          {batched:10.0f} steps/s   "
          f"ratio to DoorKey {batched / doorkey:5.2f}   {batched / copies:5.1f}x the copies")


if __name__ == "__main__":
    main()
