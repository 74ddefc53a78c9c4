"""The estimate: move the agent's own embedding along the queries' CAVs, take the nearest
candidate (Sakai & Nagai, arXiv 2301.03793); or the nearest among the candidates that agree
with the queries (:func:`consistent_estimate`)."""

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


def consistent_estimate(agent_embedding: np.ndarray, candidate_embeddings: np.ndarray,
                        cavs: Sequence[np.ndarray], labels: Sequence[np.ndarray],
                        step: float | None = None) -> int:
    """Index of the candidate nearest to the :func:`moved_point` among those consistent with
    every query (``labels[q][c]``: query ``q`` holds in candidate ``c``).

    Where no candidate is consistent with all queries, among those consistent with the most;
    without queries, every candidate counts (it is then :func:`estimate_user_model`'s answer).
    The CAVs only rank candidates that the queries allow: an estimate never contradicts a
    query that another candidate satisfies.
    """
    allowed = None
    if len(labels):
        agreed = np.sum(np.asarray(labels, dtype=int), axis=0)
        allowed = agreed == agreed.max()
    return _nearest(moved_point(agent_embedding, candidate_embeddings, cavs, step),
                    candidate_embeddings, allowed)
