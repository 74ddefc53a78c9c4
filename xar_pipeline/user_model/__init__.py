"""Stage 2: the user's world model, estimated from queries (Sakai & Nagai, arXiv 2301.03793).

:func:`estimate_from_queries` is the entry: Graph2Vec embeddings of candidate world models and
of the agent's own, a concept activation vector per query, the agent's embedding moved along
them, the nearest candidate (``method: cav``); the most probable candidate given the queries,
the moved point breaking ties (``method: posterior``); the AND-search baseline beside them.
"""

from xar_pipeline.user_model.baselines import and_search
from xar_pipeline.user_model.candidates import FAMILIES, candidate_layouts
from xar_pipeline.user_model.cav import (
    Query,
    check_query,
    discriminating_queries,
    parse_query,
)
from xar_pipeline.user_model.config import UserModelConfig, UserModelEstimate
from xar_pipeline.user_model.estimate import posterior_estimate
from xar_pipeline.user_model.maps import (
    CandidateMaps,
    candidate_graphs,
    estimate_among,
    estimate_from_queries,
)

__all__ = ["FAMILIES", "CandidateMaps", "Query", "UserModelConfig", "UserModelEstimate",
           "and_search",
           "candidate_graphs", "candidate_layouts", "check_query", "discriminating_queries",
           "estimate_among", "estimate_from_queries", "parse_query", "posterior_estimate"]
