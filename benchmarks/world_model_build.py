"""Seconds to build a learned world model from 10^5 transitions.

    .venv/bin/python benchmarks/world_model_build.py [--transitions 100000]

The transitions are recorded from random actions in one 8 x 8 key/door room, so the graph has
the size a long exploration gives. Times the list form (every step a Transition) and the
counted form the runner uses (what ExperienceRecorder keeps), and the ideal model's BFS.
"""

import argparse
import time
from collections import Counter

import numpy as np

from xar_pipeline.envs.keydoor import KeyDoorDynamics, KeyDoorEnv, KeyDoorLayout
from xar_pipeline.types import Transition
from xar_pipeline.world_model import build_world_model, enumerate_world_model


def record(n: int, seed: int = 0) -> list[Transition]:
    room = KeyDoorLayout(8, ((2, 5),), (4, 3))
    env = KeyDoorEnv(size=8, layouts=[room], max_steps=400)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    transitions = []
    for action in rng.integers(5, size=n):
        state = env.state
        _, reward, terminated, truncated, _ = env.step(int(action))
        transitions.append(Transition(state, env.action_names[action], env.state, reward,
                                      terminated))
        if terminated or truncated:
            env.reset()
    return transitions


def timed(fn):
    started = time.perf_counter()
    value = fn()
    return value, time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--transitions", type=int, default=100_000)
    args = parser.parse_args()
    transitions = record(args.transitions)
    graph, from_list = timed(lambda: build_world_model(transitions))
    counts = Counter(transitions)
    _, from_counts = timed(lambda: build_world_model(counts))
    ideal, bfs = timed(lambda: enumerate_world_model(KeyDoorDynamics(
        KeyDoorLayout(8, ((2, 5),), (4, 3)))))
    print(f"{args.transitions} transitions -> learned model of {graph.number_of_nodes()} nodes, "
          f"{graph.number_of_edges()} edges")
    print(f"build from the list of transitions   {from_list:7.3f} s")
    print(f"build from counted transitions       {from_counts:7.3f} s "
          f"({len(counts)} distinct)")
    print(f"ideal model by BFS ({ideal.number_of_nodes()} nodes)       {bfs:7.3f} s")


if __name__ == "__main__":
    main()
