"""Stage 2: the user's world model, estimated from queries (Sakai & Nagai, arXiv 2301.03793).

:func:`estimate_from_queries` is the entry: Graph2Vec embeddings of candidate world models and
of the agent's own, a concept activation vector per query, the agent's embedding moved along
them, the nearest candidate (``method: cav``), or the nearest among the candidates that agree
with the queries (``method: consistent``); the AND-search baseline beside them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from xar_pipeline.envs.keydoor import KeyDoorDynamics, KeyDoorLayout
from xar_pipeline.types import WorldModel
from xar_pipeline.user_model.baselines import and_search
from xar_pipeline.user_model.candidates import FAMILIES, candidate_layouts
from xar_pipeline.user_model.cav import (
    Query,
    check_query,
    concept_activation_vector,
    parse_query,
    query_labels,
)
from xar_pipeline.user_model.embed import WorldModelEmbedder, keydoor_state_label, labelled_graph
from xar_pipeline.user_model.estimate import consistent_estimate, estimate_user_model
from xar_pipeline.world_model import enumerate_world_model


@dataclass(frozen=True)
class UserModelConfig:
    dimensions: int = field(default=32, metadata={"min": 2})
    wl_iterations: int = field(default=2, metadata={"min": 1})
    epochs: int = field(default=100, metadata={"min": 1})
    # The agent's own model to move from. "ideal": its room's complete model, like the
    # candidates; "learned": its experience, whose gaps (unvisited states) set it apart from
    # every candidate, so that one query's step rarely leaves it (see README).
    own_model: str = field(default="ideal", metadata={"choices": ("ideal", "learned")})
    # Which estimate the study uses. "cav": the paper's, the candidate nearest to the moved
    # point, which can contradict a query that another candidate satisfies; "consistent": the
    # nearest among the candidates the queries allow (one AND-search could draw, when any is).
    method: str = field(default="consistent", metadata={"choices": ("cav", "consistent")})


@dataclass(frozen=True)
class UserModelEstimate:
    """Candidate indices: ``estimated`` is that of ``method``; every method's beside it."""

    candidates: tuple[KeyDoorLayout, ...]
    estimated: int
    method: str
    cav: int
    consistent: int
    and_search: int | None


def candidate_graphs(candidates: Sequence[KeyDoorLayout]) -> list:
    """The labelled ideal world model of every candidate, ready for Graph2Vec."""
    return [labelled_graph(enumerate_world_model(KeyDoorDynamics(c.room)), keydoor_state_label(c))
            for c in candidates]


def estimate_from_queries(
    room: KeyDoorLayout,
    own_world_model: WorldModel,
    family: str,
    queries: Sequence[Query],
    config: UserModelConfig,
    seed: int,
) -> UserModelEstimate:
    """Estimate which candidate of ``family`` the user holds, from ``queries``.

    ``own_world_model`` is the agent's learned world model of ``room``, used when
    ``config.own_model`` is "learned"; else the agent starts from its room's ideal model
    (the first candidate). Candidates are ideal world models of ``room``'s alternatives; all
    are embedded together.
    """
    candidates = candidate_layouts(room, family)
    graphs = candidate_graphs(candidates)
    if config.own_model == "learned":
        graphs.append(labelled_graph(own_world_model, keydoor_state_label(room)))
    embedder = WorldModelEmbedder(config.dimensions, config.wl_iterations, config.epochs, seed)
    embedding = embedder.fit(graphs).get_embedding()
    candidate_embeddings = embedding[:len(candidates)]
    own = embedding[-1] if config.own_model == "learned" else embedding[0]
    labels = [query_labels(candidates, q) for q in queries]
    cavs = [concept_activation_vector(candidate_embeddings, l, seed) for l in labels]
    estimates = {"cav": estimate_user_model(own, candidate_embeddings, cavs),
                 "consistent": consistent_estimate(own, candidate_embeddings, cavs, labels)}
    return UserModelEstimate(
        candidates=tuple(candidates), estimated=estimates[config.method], method=config.method,
        cav=estimates["cav"], consistent=estimates["consistent"],
        and_search=and_search(labels, np.random.default_rng(seed)) if labels else None)


__all__ = ["FAMILIES", "Query", "UserModelConfig", "UserModelEstimate", "and_search",
           "candidate_graphs", "candidate_layouts", "check_query", "consistent_estimate",
           "estimate_from_queries", "parse_query"]
