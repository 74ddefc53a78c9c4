"""Estimation accuracy of the CAV method (``user_model.method: cav``), of the posterior
(``user_model.method: posterior``, the default) and of AND-search, by number of queries.

    .venv/bin/python benchmarks/user_model_accuracy.py [--draws 100] [--seed 0]

For each room family (key moved, a second key, door moved, door at another x) of two rooms,
every candidate other than the agent's own room is taken in turn as the true user model. A
query is a discriminating one of the true model: a state and an action that is optimal there
in the true model but not in the agent's room (what such a user would say); k distinct such
queries are drawn at random, ``--draws`` times. The agent's own embedding is that of its
room's ideal world model. AND-search is given as drawn and as its exact expectation on the
same queries (1 / the number of consistent candidates, the true one always among them).
Prints one table row per family, room and k.
"""

import argparse
from functools import cache

import numpy as np

from xar_pipeline.envs.keydoor import KeyDoorLayout
from xar_pipeline.user_model import FAMILIES, and_search, candidate_graphs, candidate_layouts
from xar_pipeline.user_model.cav import (
    concept_activation_vector,
    discriminating_queries,
    query_labels,
)
from xar_pipeline.user_model.embed import WorldModelEmbedder
from xar_pipeline.user_model.estimate import estimate_user_model, posterior_estimate

ROOMS = (KeyDoorLayout(7, ((1, 4),), (3, 2)), KeyDoorLayout(7, ((2, 1),), (4, 4)))
METHODS = ("CAV", "posterior", "AND drawn", "AND expected")


def accuracies(room: KeyDoorLayout, family: str, max_queries: int, draws: int,
               rng: np.random.Generator) -> tuple[int, list[dict[str, float]]]:
    """The number of candidates and, for k = 1..max_queries, each method's share of right
    estimates."""
    candidates = candidate_layouts(room, family)
    embeddings = WorldModelEmbedder().fit(candidate_graphs(candidates)).get_embedding()
    pools = [discriminating_queries(c, room) for c in candidates]
    sizes = np.array([len(pool) for pool in pools])

    @cache
    def judged(query):
        labels = query_labels(candidates, query)
        return labels, concept_activation_vector(embeddings, labels)

    rows = []
    for k in range(1, max_queries + 1):
        hits = dict.fromkeys(METHODS, 0.0)
        trials = 0
        for true_index in range(1, len(candidates)):
            pool = pools[true_index]
            for _ in range(draws):
                picked = [pool[i] for i in rng.choice(len(pool), size=min(k, len(pool)),
                                                      replace=False)]
                labels, cavs = zip(*map(judged, picked))
                consistent = np.logical_and.reduce(labels)
                hits["CAV"] += estimate_user_model(embeddings[0], embeddings, cavs) == true_index
                hits["posterior"] += posterior_estimate(
                    embeddings[0], embeddings, cavs, labels, [True] * len(picked),
                    sizes) == true_index
                # the true model satisfies every query, so AND-search never comes up empty
                hits["AND drawn"] += and_search(labels, rng) == true_index
                hits["AND expected"] += consistent[true_index] / consistent.sum()
                trials += 1
        rows.append({m: hits[m] / trials for m in METHODS})
    return len(candidates), rows


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--draws", type=int, default=100)
    parser.add_argument("--max-queries", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0, help="of the query draws")
    args = parser.parse_args()
    print("| family | room | candidates | k queries | " + " | ".join(METHODS) + " |")
    print("|---|---|---|---|" + "---|" * len(METHODS))
    below = []
    for family in FAMILIES:
        for room in ROOMS:
            n, rows = accuracies(room, family, args.max_queries, args.draws,
                                 np.random.default_rng(args.seed))
            for k, accuracy in enumerate(rows, 1):
                print(f"| {family} | {room.layout_id} | {n} | {k} | "
                      + " | ".join(f"{accuracy[m]:.2f}" for m in METHODS) + " |")
                if accuracy["posterior"] < accuracy["AND expected"]:
                    below.append(f"{family} {room.layout_id} k={k}")
    print("\nposterior below AND-search's expectation: " + (", ".join(below) or "nowhere"))


if __name__ == "__main__":
    main()
