"""How often picking up the key, opening the door and reaching the goal are important scenes
of the agent's plans in MiniGrid's DoorKey, over env seeds the policy never trained on.

    .venv/bin/xar run experiments/minigrid_doorkey.yaml --out runs/minigrid_doorkey   # once
    .venv/bin/python benchmarks/minigrid_scenes.py --run runs/minigrid_doorkey [--seeds 30]

For each held-out env seed (the first ``--seeds`` of the run's held-out ones), the study's own
stages: the ideal world model by breadth-first search through MiniGrid's step, the agent's plan
from the reset's start, and each scene's concept (kernel SHAP over the 49 view cells) and
importance (the manifest's measure; no Monte Carlo check). A plan's key scene is the step that
puts the key in the agent's hands, its door scene the one that opens the door, its goal scene
the last. Prints, for each of the three, the share of plans in which it is important and the
names its concept got; and the share of plans with all three important.
"""

import argparse
import json
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

import torch

from xar_pipeline.run import parse_manifest
from xar_pipeline.run.registry import world_of
from xar_pipeline.run.training import load_policy
from xar_pipeline.scenario.pipeline import scenario_scenes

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, default=Path("runs/minigrid_doorkey"))
    parser.add_argument("--seeds", type=int, default=30)
    args = parser.parse_args()
    torch.set_num_threads(1)
    manifest = parse_manifest(json.loads((args.run / "results.json").read_text())["manifest"])
    manifest = replace(manifest, importance=replace(manifest.importance, monte_carlo_rollouts=0))
    world = world_of(manifest)
    agent = load_policy(world, args.run / "policy.zip")
    layouts = world.split(manifest.seed)[1][:args.seeds]  # the held-out env seeds
    important, names, plans, started = Counter(), {k: Counter() for k in KINDS}, 0, time.time()
    all_three = 0
    for i, layout in enumerate(layouts):
        ideal = world.ideal_world_model(world.room(layout))
        scenes = scenario_scenes(world, manifest.importance, agent, layout, ideal, i, print)
        if not scenes:
            continue
        plans += 1
        found = {kind_of(s): s for s in scenes if kind_of(s)}
        for kind, scene in found.items():
            names[kind][scene.concept.name] += 1
            important[kind] += scene.important
        all_three += all(kind in found and found[kind].important for kind in KINDS)
    print(f"{manifest.env.name}, policy of {args.run}: {plans} plans to the goal from "
          f"{len(layouts)} held-out env seeds ({time.time() - started:.0f} s)")
    for kind in KINDS:
        print(f"  {kind:5s} scene important in {important[kind]}/{plans} plans "
              f"({important[kind] / max(plans, 1):.0%}); named {dict(names[kind])}")
    print(f"  all three important in {all_three}/{plans} plans ({all_three / max(plans, 1):.0%})")


if __name__ == "__main__":
    main()
