"""How often Q-learning with the paper's parameters learns the paper's survival policy (play
from 9 to 4, charge from 3 to 1, play at 0), over many seeds, and how fast it trains.

Each seed trains the runner's own way (``studies.petrobot.survival.train``: Boltzmann
T = 200, alpha 0.1 then 0.01 from episode 1000, gamma 0.9, 2000 episodes from P9) on the
dynamics of ``experiments/petrobot_survival.yaml``. Printed: the share of seeds whose greedy
table is the paper's (95% Wilson interval), how often each battery level's choice differs, the
mean and smallest learnt margin Q(play) - Q(charge) at the two levels nearest a switch (4 and
3) beside the optimal one (value iteration on the ideal world model), and steps per second.

Run: ``.venv/bin/python benchmarks/petrobot_survival.py --seeds 20`` (about 5 s a seed);
``--ray [--cpus N] [--address HOST:PORT]`` runs the seeds as Ray tasks (``xar sweep``'s
engine), side by side: the same numbers.
"""

from __future__ import annotations

import argparse
import math
import time
from collections import Counter
from pathlib import Path

import numpy as np

from xar_pipeline.envs.petrobot import FULL, PLAYING, SURVIVAL_ACTIONS
from xar_pipeline.run import load_manifest
from xar_pipeline.studies.petrobot.survival import PAPER_SURVIVAL_TABLE, train
from xar_pipeline.sweep.tasks import add_ray_options, map_seeds

MANIFEST = Path(__file__).resolve().parents[1] / "experiments" / "petrobot_survival.yaml"


def optimal_q(manifest, sweeps: int = 500) -> np.ndarray:
    """Q* of the ideal dynamics by value iteration (the reference the margins compare with)."""
    mdp, gamma = manifest.env.mdp(), manifest.agent.gamma
    q = np.zeros((mdp.n_states, len(SURVIVAL_ACTIONS)))
    for _ in range(sweeps):
        value = q.max(axis=1)
        q = np.array([[sum(p * (r + (0.0 if done else gamma * value[mdp.index_of(t)]))
                           for t, p, r, done in mdp.outcomes(mdp.state_of(i), a))
                       for a in range(len(SURVIVAL_ACTIONS))] for i in range(mdp.n_states)])
    return q


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    centre = (successes + z * z / 2) / (n + z * z)
    half = z * math.sqrt(successes * (n - successes) / n + z * z / 4) / (n + z * z)
    return centre - half, centre + half


def train_seed(manifest, seed: int) -> tuple[np.ndarray, int, float]:
    """One seed's learnt Q table, training steps and seconds."""
    started = time.perf_counter()
    trained, training = train(manifest, 2 * seed, 2 * seed + 1)
    return trained.agent.q, training["steps"], time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=20)
    add_ray_options(parser)
    args = parser.parse_args()
    manifest = load_manifest(MANIFEST)
    mdp = manifest.env.mdp()
    levels = list(range(FULL, -1, -1))
    rows = [mdp.index_of((PLAYING, b)) for b in levels]
    best = optimal_q(manifest)
    optimal_table = {b: SURVIVAL_ACTIONS[int(np.argmax(best[r]))] for b, r in zip(levels, rows)}
    matches, wrong, margins, steps, seconds = 0, Counter(), {4: [], 3: []}, 0, 0.0
    for q, trained_steps, trained_seconds in map_seeds(lambda seed: train_seed(manifest, seed),
                                                       range(args.seeds), args.ray,
                                                       args.address, args.cpus):
        seconds += trained_seconds
        steps += trained_steps
        table = {b: SURVIVAL_ACTIONS[int(np.argmax(q[r]))] for b, r in zip(levels, rows)}
        matches += table == PAPER_SURVIVAL_TABLE
        wrong.update(b for b in levels if table[b] != PAPER_SURVIVAL_TABLE[b])
        for b in margins:
            margins[b].append(q[mdp.index_of((PLAYING, b)), 0] - q[mdp.index_of((PLAYING, b)), 1])
    low, high = wilson(matches, args.seeds)
    print(f"optimal policy of these dynamics is the paper's: {optimal_table == PAPER_SURVIVAL_TABLE}")
    print(f"learnt table is the paper's in {matches}/{args.seeds} seeds "
          f"({matches / args.seeds:.0%}, 95% CI {low:.0%}-{high:.0%})")
    print("levels learnt differently: " + (", ".join(f"{b}: {n}" for b, n in sorted(wrong.items()))
                                            or "none"))
    for b, values in margins.items():
        r = mdp.index_of((PLAYING, b))
        print(f"Q(play) - Q(charge) at P{b}: learnt mean {np.mean(values):.1f}, smallest "
              f"{np.min(values):.1f}; optimal {best[r, 0] - best[r, 1]:.1f}")
    print(f"training: {steps / args.seeds:.0f} steps a seed, {steps / seconds:.0f} steps/s, "
          f"{seconds / args.seeds:.1f} s a seed")


if __name__ == "__main__":
    main()
