"""The AND-search baseline: keep the candidates consistent with every query, draw one."""

from __future__ import annotations

from typing import Sequence

import numpy as np


def and_search(labels: Sequence[np.ndarray], rng: np.random.Generator) -> int | None:
    """A random candidate among those for which every query holds (``labels[q][c]``);
    None when no candidate is consistent with all of them."""
    consistent = np.flatnonzero(np.logical_and.reduce(np.asarray(labels), axis=0))
    return int(rng.choice(consistent)) if len(consistent) else None
