"""Estimation accuracy of the CAV method, of CAV among the consistent candidates
(``user_model.method: consistent``) and of AND-search, by number of queries.

    PYTHONHASHSEED=0 .venv/bin/python benchmarks/user_model_accuracy.py [--draws 10]

For each room family (key moved, door moved, a second key) of two rooms, every candidate other
than the agent's own room is taken in turn as the true user model. A query is a state and an
action that is optimal there in the true model but not in the agent's room (what such a user
would say); k such queries are drawn at random, ``--draws`` times. The agent's own embedding
is that of its room's ideal world model. Prints one table row per family and k.
"""

import argparse

import numpy as np

from xar_pipeline.envs.keydoor import KeyDoorLayout
from xar_pipeline.user_model import FAMILIES, and_search, candidate_graphs, candidate_layouts
from xar_pipeline.user_model.cav import (
    Query,
    distances_to_goal,
    concept_activation_vector,
    optimal_first_actions,
    query_labels,
)
from xar_pipeline.user_model.embed import WorldModelEmbedder
from xar_pipeline.user_model.estimate import consistent_estimate, estimate_user_model

ROOMS = (KeyDoorLayout(7, ((1, 4),), (3, 2)), KeyDoorLayout(7, ((2, 1),), (4, 4)))


def discriminating_queries(true: KeyDoorLayout, own: KeyDoorLayout) -> list[Query]:
    states = sorted(set(distances_to_goal(true)) & set(distances_to_goal(own)))
    return [Query(s, a) for s in states for a in sorted(optimal_first_actions(true, s))
            if a not in optimal_first_actions(own, s)]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--draws", type=int, default=10)
    parser.add_argument("--max-queries", type=int, default=3)
    args = parser.parse_args()
    print("| family | room | candidates | k queries | CAV accuracy | consistent accuracy | "
          "AND-search accuracy |")
    print("|---|---|---|---|---|---|---|")
    for family in FAMILIES:
        for room in ROOMS:
            candidates = candidate_layouts(room, family)
            embeddings = WorldModelEmbedder().fit(candidate_graphs(candidates)).get_embedding()
            rng = np.random.default_rng(0)
            for k in range(1, args.max_queries + 1):
                cav_hits, consistent_hits, and_hits, trials = 0, 0, 0, 0
                for true_index in range(1, len(candidates)):
                    pool = discriminating_queries(candidates[true_index], room)
                    for _ in range(args.draws):
                        picked = [pool[i] for i in rng.choice(len(pool), size=min(k, len(pool)),
                                                              replace=False)]
                        labels = [query_labels(candidates, q) for q in picked]
                        cavs = [concept_activation_vector(embeddings, l) for l in labels]
                        cav_hits += estimate_user_model(embeddings[0], embeddings, cavs) == true_index
                        consistent_hits += consistent_estimate(
                            embeddings[0], embeddings, cavs, labels) == true_index
                        # the true model satisfies every query, so AND-search never comes up empty
                        and_hits += and_search(labels, rng) == true_index
                        trials += 1
                print(f"| {family} | {room.layout_id} | {len(candidates)} | {k} | "
                      f"{cav_hits / trials:.2f} | {consistent_hits / trials:.2f} | "
                      f"{and_hits / trials:.2f} |")


if __name__ == "__main__":
    main()
