"""The candidate maps of a room embedded with the agent's own world model, and every
method's estimate of which one the user holds given the queries: :func:`estimate_from_queries`
(the stage's entry), :class:`CandidateMaps` (embedded once, estimated many times) and
:func:`estimate_among` (whatever the world the candidates are rooms of)."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from xar_pipeline.envs.keydoor import KeyDoorDynamics, KeyDoorLayout
from xar_pipeline.types import WorldModel
from xar_pipeline.user_model.baselines import and_search
from xar_pipeline.user_model.candidates import candidate_layouts
from xar_pipeline.user_model.cav import (
    Query,
    concept_activation_vector,
    discriminating_queries,
    optimal_first_actions,
    query_labels,
)
from xar_pipeline.user_model.config import UserModelConfig, UserModelEstimate
from xar_pipeline.user_model.embed import WorldModelEmbedder, keydoor_state_label, labelled_graph
from xar_pipeline.user_model.estimate import estimate_user_model, posterior_estimate
from xar_pipeline.world_model.enumerate import enumerate_world_model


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
    return CandidateMaps(room, own_world_model, family, config, seed).estimate(queries)


class CandidateMaps:
    """The candidate maps of one room and family, embedded once (Graph2Vec does not depend on
    the queries), and the estimate for any queries about them: a study estimates once, a
    person asking question after question (``xar ask``) many times."""

    def __init__(self, room: KeyDoorLayout, own_world_model: WorldModel, family: str,
                 config: UserModelConfig, seed: int):
        self.room, self.family, self.config, self.seed = room, family, config, seed
        self.candidates = candidate_layouts(room, family)
        self._graphs = candidate_graphs(self.candidates)
        self._own = (labelled_graph(own_world_model, keydoor_state_label(room))
                     if config.own_model == "learned" else None)
        self._embedded: tuple[np.ndarray, np.ndarray] | None = None
        self._sizes: np.ndarray | None = None

    def estimate(self, queries: Sequence[Query]) -> UserModelEstimate:
        if self._embedded is None:
            self._embedded = embed_candidates(self._graphs, self._own, self.config, self.seed)
            self._sizes = np.array([len(discriminating_queries(c, self.room))
                                    for c in self.candidates])
        labels = [query_labels(self.candidates, q) for q in queries]
        # the likelihoods are judged against the agent's room, which the user asks about
        surprising = [q.action not in optimal_first_actions(self.room, q.state) for q in queries]
        return estimate_embedded(self.candidates, *self._embedded, labels, surprising,
                                 self._sizes, self.config, self.seed)


def estimate_among(candidates: Sequence, graphs: Sequence, own_graph, labels: Sequence,
                   surprising: Sequence[bool], sizes: np.ndarray, config: UserModelConfig,
                   seed: int) -> UserModelEstimate:
    """Every method's estimate among ``candidates`` (the agent's own room first), whatever
    the world they are rooms of: Graph2Vec over their labelled ideal models (``graphs``) and
    the agent's own model (``own_graph``, embedded with them; None: the first candidate's),
    a CAV per query from its ``labels`` (which candidates make its action optimal), the
    posterior (``surprising``: the query's action is not optimal in the agent's room;
    ``sizes``: each candidate's number of discriminating queries), and AND-search."""
    return estimate_embedded(candidates, *embed_candidates(graphs, own_graph, config, seed),
                             labels, surprising, sizes, config, seed)


def embed_candidates(graphs: Sequence, own_graph, config: UserModelConfig, seed: int
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Graph2Vec over the candidates' graphs and the agent's own (None: the first
    candidate's): the candidates' embeddings and the agent's."""
    graphs = list(graphs) + ([own_graph] if own_graph is not None else [])
    embedder = WorldModelEmbedder(config.dimensions, config.wl_iterations, config.epochs, seed)
    embedding = embedder.fit(graphs).get_embedding()
    own = embedding[-1] if own_graph is not None else embedding[0]
    return embedding[:len(graphs) - (own_graph is not None)], own


def estimate_embedded(candidates: Sequence, candidate_embeddings: np.ndarray, own: np.ndarray,
                      labels: Sequence, surprising: Sequence[bool], sizes: np.ndarray,
                      config: UserModelConfig, seed: int) -> UserModelEstimate:
    """:func:`estimate_among` once the candidates are embedded."""
    cavs = [concept_activation_vector(candidate_embeddings, l, seed) for l in labels]
    estimates = {"cav": estimate_user_model(own, candidate_embeddings, cavs),
                 "posterior": posterior_estimate(own, candidate_embeddings, cavs, labels,
                                                 surprising, sizes)}
    return UserModelEstimate(
        candidates=tuple(candidates), estimated=estimates[config.method], method=config.method,
        cav=estimates["cav"], posterior=estimates["posterior"],
        and_search=and_search(labels, np.random.default_rng(seed)) if labels else None)
