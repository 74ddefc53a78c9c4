"""A MiniGrid DoorKey manifest over training seeds: how long training takes, how the policy does
on rooms it was never in, and how often taking the key, opening the door and reaching the goal
are important scenes of its plans there.

    .venv/bin/python benchmarks/minigrid_scenes.py experiments/minigrid_doorkey8.yaml \\
        [--seeds 0 1 2] [--env-seeds 30] [--cache runs/minigrid-scenes-cache] [--ray --cpus 2]

Per root seed, the manifest's agent is trained exactly as ``xar run`` trains it (its layouts,
curriculum and stop rule; the study's ``trained_agent``), kept in ``CACHE/NAME/seed-<n>/`` and
reused by later runs with the same settings. Printed: steps, the training's seconds and units
(the unit measured in the same process right after: ``machine_unit.py``; a cached training's
seconds are of when it ran), where each curriculum stage ended, and the study's evaluation
(sampling and greedy) on its held-out seeds, on those whose layout no training seed makes, and
on those whose grid none makes.

Then, for each of the first ``--env-seeds`` held-out env seeds the run evaluates on, the
study's own stages: the ideal world model by breadth-first search through MiniGrid's step, the
agent's plan from the reset's start, and each scene's concept (kernel SHAP over the 49 view
cells) and importance (the manifest's measure; no Monte Carlo check). A plan's key scene is
the step that puts the key in the agent's hands, its door scene the one that opens the door,
its goal scene the last. Printed, per seed and over seeds (mean, min..max): the share of plans
in which each of the three is important, with the names its concept got, and the share with
all three important. With ``--ray`` every (seed, env seed) is a Ray task (``xar sweep``'s
engine): the same numbers, side by side.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections import Counter
from pathlib import Path

import numpy as np
import torch
from machine_unit import unit_seconds

from xar_pipeline.run import load_manifest
from xar_pipeline.run.registry import world_of
from xar_pipeline.run.seeds import Seeds
from xar_pipeline.run.training import run_layouts, trained_agent
from xar_pipeline.scenario.pipeline import scenario_scenes
from xar_pipeline.studies.minigrid.run import SEEDS, evaluate, success_words
from xar_pipeline.sweep.tasks import add_ray_options, map_seeds

KINDS = ("key", "door", "goal")


def kind_of(scene) -> str | None:
    """Which of the three a scene is: its step takes the key, opens the door, or ends."""
    t = scene.transition
    if t.terminated:
        return "goal"
    if t.action == "pickup" and t.state[3] == 0 and t.next_state[3] != 0:
        return "key"
    if t.action == "toggle" and t.state[5] != 0 and t.next_state[5] == 0:
        return "door"
    return None


def seed_run(path: Path, seed: int, cache: Path):
    """The manifest at ``seed``, its world, layouts and trained agent (cached)."""
    manifest = dataclasses.replace(load_manifest(path), seed=seed)
    world, seeds = world_of(manifest), Seeds(seed, SEEDS)
    train, check, held_out = run_layouts(world, manifest, seeds)
    folder = cache / manifest.name / f"seed-{seed}"
    folder.mkdir(parents=True, exist_ok=True)
    agent, _, log = trained_agent(world, manifest, train, check, folder, seeds,
                                  lambda message: None)
    return manifest, world, seeds, (train, held_out), agent, log


def train_and_evaluate(path: Path, seed: int, cache: Path) -> dict:
    started = time.perf_counter()
    manifest, world, seeds, (train, held_out), agent, log = seed_run(path, seed, cache)
    cached = time.perf_counter() - started < 0.5 * log["seconds"]
    unit = unit_seconds()
    policy = evaluate(world, agent, train, held_out, seeds["evaluate"])
    return {"seed": seed, "timesteps": log["timesteps"], "seconds": log["seconds"],
            "unit": unit, "cached": cached, "curriculum": log.get("curriculum", []),
            "attempts": len(log["attempts"]), "policy": policy}


def explain_env_seed(path: Path, seed: int, index: int, cache: Path) -> dict:
    """The kinds of scene one plan has, with their importance and concept names."""
    torch.set_num_threads(1)
    manifest, world, _, (_, held_out), agent, _ = seed_run(path, seed, cache)
    importance = dataclasses.replace(manifest.importance, monte_carlo_rollouts=0)
    layout = held_out[index]
    started = time.perf_counter()
    ideal = world.ideal_world_model(world.room(layout))
    scenes = scenario_scenes(world, importance, agent, layout, ideal, index,
                             lambda message: None)
    found = {kind_of(s): s for s in scenes if kind_of(s)}
    return {"seed": seed, "env_seed": layout.env_seed, "plan": bool(scenes),
            "states": ideal.number_of_nodes(), "seconds": time.perf_counter() - started,
            "kinds": {kind: {"important": bool(s.important), "name": s.concept.name}
                      for kind, s in found.items()}}


def spread(values: list[float], form: str = ".2f") -> str:
    return (f"{np.mean(values):{form}} ({min(values):{form}}..{max(values):{form}})" if values
            else "n/a")


def rate(record: dict) -> str:
    words = success_words(record)
    return f"{words} ({record['n_layouts']} seeds)" if record["n_layouts"] else words


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("manifest", type=Path)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--env-seeds", type=int, default=30)
    parser.add_argument("--cache", type=Path, default=Path("runs/minigrid-scenes-cache"))
    add_ray_options(parser)
    args = parser.parse_args()
    torch.set_num_threads(1)
    cache, path = args.cache.resolve(), args.manifest.resolve()  # Ray's workers start elsewhere
    started = time.perf_counter()
    trainings = map_seeds(lambda seed: train_and_evaluate(path, seed, cache), args.seeds,
                          args.ray, args.address, args.cpus)
    items = [(seed, i) for seed in args.seeds for i in range(args.env_seeds)]
    plans = map_seeds(lambda item: explain_env_seed(path, *item, cache), items, args.ray,
                      args.address, args.cpus)
    name = load_manifest(path).env.name
    print(f"{name} ({args.manifest}), seeds {args.seeds}, {args.env_seeds} held-out env seeds "
          f"each ({time.perf_counter() - started:.0f} s in all)")
    shares: dict[str, list[float]] = {kind: [] for kind in (*KINDS, "all three")}
    for training in trainings:
        seed, policy = training["seed"], training["policy"]
        stages = ", ".join(f"{s['env']} to {s['timesteps']:,}" for s in training["curriculum"])
        print(f"seed {seed}: {training['timesteps']:,} steps in {training['seconds']:.0f} s = "
              f"{training['seconds'] / training['unit']:.1f} units (unit {training['unit']:.1f} s"
              f"{'; training cached' if training['cached'] else ''}), {training['attempts']} "
              f"attempt(s){'; curriculum: ' + stages if stages else ''}")
        print(f"  held out: {rate(policy)}; new layouts: {rate(policy['new_layouts'])}; new "
              f"grids: {rate(policy['new_layouts']['new_grids'])}")
        mine = [p for p in plans if p["seed"] == seed and p["plan"]]
        states = [p["states"] for p in plans if p["seed"] == seed]
        if not states:  # --env-seeds 0: the trainings alone
            continue
        print(f"  {len(mine)} plans to the goal from {args.env_seeds} env seeds (ideal world "
              f"models of {min(states):,}-{max(states):,} states, "
              f"{np.mean([p['seconds'] for p in plans if p['seed'] == seed]):.0f} s a seed)")
        for kind in KINDS:
            important = sum(p["kinds"].get(kind, {}).get("important", False) for p in mine)
            names = Counter(p["kinds"][kind]["name"] for p in mine if kind in p["kinds"])
            shares[kind].append(important / max(len(mine), 1))
            print(f"  {kind:5s} scene important in {important}/{len(mine)} plans; named "
                  f"{dict(names)}")
        every = sum(all(p["kinds"].get(k, {}).get("important", False) for k in KINDS)
                    for p in mine)
        shares["all three"].append(every / max(len(mine), 1))
        print(f"  all three important in {every}/{len(mine)} plans")
    print("over seeds, share of plans (mean, min..max):")
    for kind, values in shares.items():
        print(f"  {kind:9s} important: {spread(values)}")
    steps = [t["timesteps"] for t in trainings]
    units = [t["seconds"] / t["unit"] for t in trainings]
    grids = [t["policy"]["new_layouts"]["new_grids"] for t in trainings]
    print(f"  steps {spread(steps, ',.0f')}; training units {spread(units, '.1f')}; new-grid "
          "success sampling "
          f"{spread([g['success_rate'] for g in grids if g['n_layouts']])}, greedy "
          f"{spread([g['greedy']['success_rate'] for g in grids if g['n_layouts']])}")


if __name__ == "__main__":
    main()
