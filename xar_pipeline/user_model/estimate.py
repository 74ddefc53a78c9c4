"""The estimate: move the agent's own embedding along the queries' CAVs, take the nearest
candidate (Sakai & Nagai, arXiv 2301.03793)."""

from __future__ import annotations

from typing import Sequence

import numpy as np


def estimate_user_model(agent_embedding: np.ndarray, candidate_embeddings: np.ndarray,
                        cavs: Sequence[np.ndarray], step: float | None = None) -> int:
    """Index of the candidate nearest to ``agent_embedding + step * sum(cavs)``.

    ``step`` defaults to the median distance between candidates: one query moves the point
    about as far as candidates lie apart.
    """
    if step is None:
        diffs = candidate_embeddings[:, None, :] - candidate_embeddings[None, :, :]
        distances = np.linalg.norm(diffs, axis=2)
        step = float(np.median(distances[np.triu_indices(len(candidate_embeddings), 1)]))
    moved = agent_embedding + step * np.sum(cavs, axis=0) if len(cavs) else agent_embedding
    return int(np.argmin(np.linalg.norm(candidate_embeddings - moved, axis=1)))
