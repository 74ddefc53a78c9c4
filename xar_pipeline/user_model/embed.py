"""Graph2Vec (karateclub) embeddings of world models.

Each state becomes a node labelled with what it means to the agent: whether it holds a key,
whether the door is open, and what lies in the cell ahead. Weisfeiler-Lehman relabelling then
folds in the neighbourhood, so layouts whose transition structure differs embed apart.
"""

from __future__ import annotations

import random
import warnings
from dataclasses import dataclass, field
from typing import Callable, Sequence

import networkx as nx
import numpy as np

from xar_pipeline.envs.grid import ahead_of
from xar_pipeline.envs.keydoor import KeyDoorLayout, cell_at
from xar_pipeline.types import State, WorldModel


def keydoor_state_label(layout: KeyDoorLayout) -> Callable[[State], str]:
    """``"key1 door0 ahead:door"``: what a state of ``layout`` means to the agent."""
    def label(state: State) -> str:
        _, _, _, key_taken, door_open = state
        ahead = cell_at(layout, state, *ahead_of(state))
        return f"key{int(bool(key_taken))} door{door_open} ahead:{ahead}"
    return label


def labelled_graph(world_model: WorldModel, label: Callable[[State], str]) -> nx.DiGraph:
    """The world model as karateclub wants it: a simple directed graph on nodes ``0..n-1``
    (states in sorted order) with each node's label in the attribute ``feature``."""
    states = sorted(world_model.nodes)
    index = {s: i for i, s in enumerate(states)}
    graph = nx.DiGraph()
    graph.add_nodes_from((i, {"feature": label(s)}) for i, s in enumerate(states))
    graph.add_edges_from((index[s], index[t]) for s, t in world_model.edges() if s != t)
    return graph


@dataclass
class WorldModelEmbedder:
    """Graph2Vec over labelled world models (hyperparameters here, work in :meth:`fit`).

    The same graphs and ``seed`` give the same embedding in every process, whatever Python's
    hash seed (``PYTHONHASHSEED``); ``tests/test_reproducible.py`` checks it. Nothing on the
    way hashes a string with ``hash()`` or iterates a set of strings:

    - karateclub's Weisfeiler-Lehman features are md5 digests of each node's label and its
      neighbours' labels, sorted; nodes and neighbours come in insertion order, which
      :func:`labelled_graph` fixes (states sorted);
    - gensim (>= 4.0; pyproject asks for >= 4.3) draws Doc2Vec's initial word and document
      vectors from ``numpy.random.default_rng(seed)`` (``prep_vectors``). Its ``hashfxn``
      (default ``hash``) seeds only ``seeded_vector`` and ``infer_vector``, which
      :meth:`fit` never calls (gensim 3 seeded every vector with it); the vocabulary is
      ordered by count and order of first occurrence, and training, on one worker, draws
      from ``numpy.random.RandomState(seed)``.

    karateclub reseeds numpy's and ``random``'s global generators; their state is restored.
    """

    dimensions: int = 32
    wl_iterations: int = 2
    epochs: int = 100
    seed: int = 0
    _embedding: np.ndarray | None = field(default=None, init=False, repr=False)

    def fit(self, graphs: Sequence[nx.DiGraph]) -> "WorldModelEmbedder":
        from karateclub import Graph2Vec  # imports gensim: slow, and only this stage needs it

        model = Graph2Vec(wl_iterations=self.wl_iterations, attributed=True,
                          dimensions=self.dimensions, workers=1, epochs=self.epochs,
                          min_count=1, seed=self.seed)
        numpy_state, random_state = np.random.get_state(), random.getstate()
        try:
            with warnings.catch_warnings():  # karateclub reads gensim's renamed `docvecs`
                warnings.simplefilter("ignore", DeprecationWarning)
                model.fit([g.copy() for g in graphs])  # karateclub adds self-loops in place
        finally:
            np.random.set_state(numpy_state)
            random.setstate(random_state)
        self._embedding = model.get_embedding()
        return self

    def get_embedding(self) -> np.ndarray:
        if self._embedding is None:
            raise RuntimeError("call fit() first")
        return self._embedding
