"""The estimates: move the agent's own embedding along the queries' CAVs and take the nearest
candidate (Sakai & Nagai, arXiv 2301.03793); or the most probable candidate given the queries,
the moved point breaking ties (:func:`posterior_estimate`)."""

from __future__ import annotations

from typing import Sequence

import numpy as np


def moved_point(agent_embedding: np.ndarray, candidate_embeddings: np.ndarray,
                cavs: Sequence[np.ndarray], step: float | None = None) -> np.ndarray:
    """``agent_embedding + step * sum(cavs)``: the agent's embedding moved along the queries.

    ``step`` defaults to the median distance between candidates: one query moves the point
    about as far as candidates lie apart.
    """
    if not len(cavs):
        return agent_embedding
    if step is None:
        diffs = candidate_embeddings[:, None, :] - candidate_embeddings[None, :, :]
        distances = np.linalg.norm(diffs, axis=2)
        step = float(np.median(distances[np.triu_indices(len(candidate_embeddings), 1)]))
    return agent_embedding + step * np.sum(cavs, axis=0)


def _nearest(point: np.ndarray, candidate_embeddings: np.ndarray,
             allowed: np.ndarray | None = None) -> int:
    """Index of the candidate nearest to ``point`` (among ``allowed``; the first on a tie)."""
    distances = np.linalg.norm(candidate_embeddings - point, axis=1)
    if allowed is not None:
        distances = np.where(allowed, distances, np.inf)
    return int(np.argmin(distances))


def estimate_user_model(agent_embedding: np.ndarray, candidate_embeddings: np.ndarray,
                        cavs: Sequence[np.ndarray], step: float | None = None) -> int:
    """Index of the candidate nearest to the :func:`moved_point` (the paper's method)."""
    return _nearest(moved_point(agent_embedding, candidate_embeddings, cavs, step),
                    candidate_embeddings)


def query_posterior(labels: Sequence[np.ndarray], surprising: Sequence[bool],
                    sizes: np.ndarray) -> np.ndarray:
    """P(candidate | queries) under a uniform prior; all zeros when no candidate is
    consistent with every query.

    ``labels[q][c]``: query ``q`` holds in candidate ``c`` (its action is optimal at its state
    there). ``surprising[q]``: its action is not optimal there in the agent's own room, so a
    user who holds ``c`` asks it as one of ``c``'s ``sizes[c]`` discriminating queries, drawn
    alike: P(q | c) = [q holds in c] / sizes[c] (the size principle: a map that explains the
    query with fewer alternatives is likelier). A query that is not surprising says nothing
    about sizes: P(q | c) = [q holds in c].
    """
    sizes = np.asarray(sizes, dtype=float)
    log_likelihood = np.zeros(len(sizes))
    for holds, surprise in zip(labels, surprising):
        holds = np.asarray(holds, dtype=bool)
        if surprise and np.any(holds & (sizes < 1)):
            raise ValueError("a surprising query holds in a candidate with no discriminating "
                             "query: sizes must count the queries labels judge")
        with np.errstate(divide="ignore"):
            log_likelihood += np.where(holds, -np.log(sizes) if surprise else 0.0, -np.inf)
    if not np.isfinite(log_likelihood).any():
        return np.zeros(len(sizes))
    posterior = np.exp(log_likelihood - log_likelihood.max())
    return posterior / posterior.sum()


def posterior_estimate(agent_embedding: np.ndarray, candidate_embeddings: np.ndarray,
                       cavs: Sequence[np.ndarray], labels: Sequence[np.ndarray],
                       surprising: Sequence[bool], sizes: np.ndarray,
                       step: float | None = None) -> int:
    """Index of the most probable candidate given the queries (:func:`query_posterior`),
    the :func:`moved_point`'s nearest among equally probable ones.

    Where no candidate is consistent with every query, the nearest among those consistent
    with the most; without queries every candidate is equally probable and this is
    :func:`estimate_user_model`'s answer (the agent's own room).

    Why it is, in expectation, never less often right than AND-search: when the user's
    queries are drawn from their map's discriminating queries, the posterior of a candidate is
    the probability that it is the user's map given the queries, and the most probable one
    maximizes the chance of being right. AND-search's uniform draw among the consistent
    candidates is one of the rules it dominates; among exactly tied candidates every choice is
    right equally often, so the paper's embedding may choose.
    """
    moved = moved_point(agent_embedding, candidate_embeddings, cavs, step)
    if not len(labels):
        return _nearest(moved, candidate_embeddings)
    posterior = query_posterior(labels, surprising, sizes)
    if posterior.any():
        # equal likelihoods are equal floats (the same terms summed in the same order)
        allowed = posterior == posterior.max()
    else:
        agreed = np.sum(np.asarray(labels, dtype=int), axis=0)
        allowed = agreed == agreed.max()
    return _nearest(moved, candidate_embeddings, allowed)
