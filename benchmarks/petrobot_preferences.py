"""How often the preference learner recovers each simulated user's favourite sequence, and how
much longer the exploiting session's episodes are than the learning sessions', over many seeds.

Each seed runs the runner's own sessions (two semi-random learning sessions with Q-learning,
alpha 0.5, gamma 0.8, then one exploiting session at a low temperature) for the three users of
``experiments/petrobot_preferences.yaml``, with that manifest's settings, and reads the
favourite sequence from the learnt Q-values. Printed: per user, the share of seeds recovered
(with a 95% Wilson interval); the share of seeds where all users are; the median and 10-90%
range of the ratio of mean exploiting to mean learning episode length; and, with
``--minutes``, the same for other session lengths (``--alpha``: for another learning rate).

Run: ``.venv/bin/python benchmarks/petrobot_preferences.py`` (a few seconds for 200 seeds);
``--ray [--cpus N] [--address HOST:PORT]`` runs the seeds as Ray tasks (``xar sweep``'s
engine): the same numbers, though at a few milliseconds a seed Ray's start costs more than it
saves here.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from xar_pipeline.envs.petrobot import BEHAVIOURS, Preferences, running
from xar_pipeline.run import load_manifest
from xar_pipeline.sweep.tasks import add_ray_options, map_seeds
from xar_pipeline.studies.petrobot.preferences import (
    favourite_sequence,
    user_sessions,
)

MANIFEST = Path(__file__).resolve().parents[1] / "experiments" / "petrobot_preferences.yaml"


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    centre = (successes + z * z / 2) / (n + z * z)
    half = z * math.sqrt(successes * (n - successes) / n + z * z / 4) / (n + z * z)
    return centre - half, centre + half


def seed_outcome(manifest, seed: int) -> tuple[dict[str, bool], float]:
    """One seed: whether each user's favourite was recovered, and the exploiting session's
    mean episode length over the learning sessions'."""
    learning, exploiting, found = [], [], {}
    for i, user in enumerate(manifest.users):
        trained, sessions = user_sessions(manifest, Preferences(user), 2 * (seed * 97 + i),
                                         2 * (seed * 97 + i) + 1)
        visited, loop_to, decided = favourite_sequence(trained.agent)
        found[user.name] = bool(decided and loop_to == 1 and (
            [BEHAVIOURS[running(s)] for s in visited[1:]] == list(user.favourite)))
        learning += [x for s in sessions[:-1] for x in s["episode_lengths"]]
        exploiting += sessions[-1]["episode_lengths"]
    return found, float(np.mean(exploiting) / np.mean(learning))


def measure(manifest, seeds: int, args) -> None:
    recovered = {u.name: 0 for u in manifest.users}
    all_recovered, ratios = 0, []
    for found, ratio in map_seeds(lambda seed: seed_outcome(manifest, seed), range(seeds),
                                  args.ray, args.address, args.cpus):
        for name, ok in found.items():
            recovered[name] += ok
        all_recovered += all(found.values())
        ratios.append(ratio)
    print(f"session {manifest.env.session_minutes:g} min, {seeds} seeds:")
    for name, n in recovered.items():
        low, high = wilson(n, seeds)
        print(f"  user {name}: favourite recovered in {n / seeds:.1%} of seeds "
              f"(95% CI {low:.1%}-{high:.1%})")
    print(f"  all users at once: {all_recovered / seeds:.1%}")
    print(f"  exploiting / learning mean episode length: median {np.median(ratios):.2f}, "
          f"10-90% {np.percentile(ratios, 10):.2f}-{np.percentile(ratios, 90):.2f}, "
          f"longer in {np.mean(np.array(ratios) > 1):.1%} of seeds")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=200)
    parser.add_argument("--minutes", type=float, nargs="*", default=[],
                        help="other session lengths to compare")
    parser.add_argument("--alpha", type=float, default=None,
                        help="another learning rate than the manifest's (the paper's 0.5)")
    add_ray_options(parser)
    args = parser.parse_args()
    manifest = load_manifest(MANIFEST)
    if args.alpha is not None:
        manifest = dataclasses.replace(manifest, agent=dataclasses.replace(
            manifest.agent, alpha=args.alpha))
        print(f"alpha {args.alpha:g}")
    for minutes in [manifest.env.session_minutes, *args.minutes]:
        started = time.perf_counter()
        measure(dataclasses.replace(manifest, env=dataclasses.replace(
            manifest.env, session_minutes=minutes)), args.seeds, args)
        print(f"  ({time.perf_counter() - started:.1f} s)")


if __name__ == "__main__":
    main()
