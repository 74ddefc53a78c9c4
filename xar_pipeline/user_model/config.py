"""The manifest's ``user_model`` section (:class:`UserModelConfig`) and what the stage
estimates (:class:`UserModelEstimate`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from xar_pipeline.envs.keydoor import KeyDoorLayout


@dataclass(frozen=True)
class UserModelConfig:
    dimensions: int = field(default=32, metadata={
        "min": 2, "max": 1024, "why": "graph2vec keeps two vectors of this many floats for "
        "every WL feature of every candidate's world model"})
    wl_iterations: int = field(default=2, metadata={
        "min": 1, "max": 16, "why": "each adds a WL feature for every state of every "
        "candidate's world model"})
    epochs: int = field(default=100, metadata={"min": 1})
    # The agent's own model to move from. "ideal": its room's complete model, like the
    # candidates; "learned": its experience, whose gaps (unvisited states) set it apart from
    # every candidate, so that one query's step rarely leaves it (see README).
    own_model: str = field(default="ideal", metadata={"choices": ("ideal", "learned")})
    # Which estimate the study uses. "cav": the paper's, the candidate nearest to the moved
    # point, which can contradict a query that another candidate satisfies. "posterior" (the
    # default): the most probable candidate given the queries, the moved point breaking ties;
    # it never picks a candidate that contradicts a query while one consistent with all of
    # them exists, and it is at least as often right as AND-search's draw among those for
    # every family and number of queries (benchmarks/user_model_accuracy.py); CAV is not.
    method: str = field(default="posterior", metadata={"choices": ("cav", "posterior")})


@dataclass(frozen=True)
class UserModelEstimate:
    """Candidate indices: ``estimated`` is that of ``method``; every method's beside it."""

    candidates: tuple[KeyDoorLayout, ...]
    estimated: int
    method: str
    cav: int
    posterior: int
    and_search: int | None
