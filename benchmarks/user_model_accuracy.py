"""Estimation accuracy of the CAV method against AND-search, by number of queries.

    PYTHONHASHSEED=0 .venv/bin/python benchmarks/user_model_accuracy.py [--draws 10]

For each room family (key moved, door moved, a second key) of two rooms, every candidate other
than the agent's own room is taken in turn as the true user model. A query is a state and an
action that is optimal there in the true model but not in the agent's room (what such a user
would say); k such queries are drawn at random, ``--draws`` times. The agent's own embedding
is that of its room's ideal world model. Prints one table row per family and k.
"""

import argparse

import numpy as np

from xar_pipeline.envs.keydoor import ACTION_NAMES, KeyDoorDynamics, KeyDoorLayout
from xar_pipeline.user_model.baselines import and_search
from xar_pipeline.user_model.candidates import FAMILIES, candidate_layouts
from xar_pipeline.user_model.cav import (
    Query,
    _distances_to_goal,
    concept_activation_vector,
    optimal_first_actions,
    query_labels,
)
from xar_pipeline.user_model.embed import WorldModelEmbedder, keydoor_state_label, labelled_graph
from xar_pipeline.user_model.estimate import estimate_user_model
from xar_pipeline.world_model import enumerate_world_model

ROOMS = (KeyDoorLayout(7, ((1, 4),), (3, 2)), KeyDoorLayout(7, ((2, 1),), (4, 4)))


def discriminating_queries(true: KeyDoorLayout, own: KeyDoorLayout) -> list[Query]:
    states = sorted(set(_distances_to_goal(true)) & set(_distances_to_goal(own)))
    return [Query(s, a) for s in states for a in sorted(optimal_first_actions(true, s))
            if a not in optimal_first_actions(own, s)]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--draws", type=int, default=10)
    parser.add_argument("--max-queries", type=int, default=3)
    args = parser.parse_args()
    print("| family | room | k queries | CAV accuracy | AND-search accuracy | AND-search 'none left' |")
    print("|---|---|---|---|---|---|")
    for family in FAMILIES:
        for room in ROOMS:
            candidates = candidate_layouts(room, family)
            graphs = [labelled_graph(enumerate_world_model(KeyDoorDynamics(
                KeyDoorLayout(c.size, c.keys, c.door))), keydoor_state_label(c)) for c in candidates]
            embeddings = WorldModelEmbedder().fit(graphs).get_embedding()
            rng = np.random.default_rng(0)
            for k in range(1, args.max_queries + 1):
                cav_hits, and_hits, and_none, trials = 0, 0, 0, 0
                for true_index in range(1, len(candidates)):
                    pool = discriminating_queries(candidates[true_index], room)
                    for _ in range(args.draws):
                        picked = [pool[i] for i in rng.choice(len(pool), size=min(k, len(pool)),
                                                              replace=False)]
                        labels = [query_labels(candidates, q) for q in picked]
                        cavs = [concept_activation_vector(embeddings, l) for l in labels]
                        cav_hits += estimate_user_model(embeddings[0], embeddings, cavs) == true_index
                        guess = and_search(labels, rng)
                        and_hits += guess == true_index
                        and_none += guess is None
                        trials += 1
                name = room.layout_id
                print(f"| {family} | {name} | {k} | {cav_hits / trials:.2f} | "
                      f"{and_hits / trials:.2f} | {and_none / trials:.2f} |")


if __name__ == "__main__":
    main()
