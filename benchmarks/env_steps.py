"""Key/door env steps per second against MiniGrid's own DoorKey-8x8, in the same run.

    .venv/bin/python benchmarks/env_steps.py [--steps 100000]

Both are built by gymnasium.make (same wrappers) and stepped with uniformly random actions,
resetting at episode ends, on an 8 x 8 room.
"""

import argparse

import gymnasium
from machine_unit import steps_per_second  # registers MiniGrid-DoorKey-8x8-v0

import xar_pipeline.envs  # noqa: F401  (registers xar/KeyDoor-v0)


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


if __name__ == "__main__":
    main()
