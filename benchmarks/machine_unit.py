"""The machine's speed as one number: seconds for 100,000 random steps of MiniGrid's own
``MiniGrid-DoorKey-8x8-v0`` (resets included), on one core.

These machines are shared and an absolute time can vary 4x between runs, so xar states times
in *units* of this workload, run at the same time on the same machine; a figure in units
holds from a laptop to a loaded CI runner within a few percent. Other benchmarks import
:func:`unit_seconds`; run alone it prints the unit and, given a command, its time in units:

    .venv/bin/python benchmarks/machine_unit.py
    .venv/bin/python benchmarks/machine_unit.py -- .venv/bin/xar run experiments/gridworld.yaml --out /tmp/gridworld
"""

from __future__ import annotations

import subprocess
import sys
import time

import gymnasium as gym
import minigrid  # noqa: F401  (registers the MiniGrid envs)
import numpy as np

STEPS = 100_000


def steps_per_second(env, n_steps: int, seed: int = 0) -> float:
    """Uniformly random steps of ``env`` per second, resetting at each episode end."""
    actions = np.random.default_rng(seed).integers(env.action_space.n, size=n_steps)
    env.reset(seed=seed)
    started = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(int(action))
        if terminated or truncated:
            env.reset()
    return n_steps / (time.perf_counter() - started)


def unit_seconds(steps: int = STEPS) -> float:
    """The unit: seconds for 100,000 random DoorKey-8x8 steps (measured on ``steps``)."""
    return STEPS / steps_per_second(gym.make("MiniGrid-DoorKey-8x8-v0"), steps)


def main(argv: list[str]) -> None:
    command = argv[argv.index("--") + 1:] if "--" in argv else []
    seconds = None
    if command:
        started = time.perf_counter()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
        seconds = time.perf_counter() - started
    unit = unit_seconds()
    print(f"unit (100,000 random DoorKey-8x8 steps): {unit:.1f} s")
    if seconds is not None:
        print(f"{' '.join(command)}: {seconds:.1f} s = {seconds / unit:.2f} units")


if __name__ == "__main__":
    main(sys.argv[1:])
