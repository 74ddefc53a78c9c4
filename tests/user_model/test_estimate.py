import numpy as np
import pytest

from xar_pipeline.envs.keydoor import ACTION_NAMES, KeyDoorDynamics, KeyDoorLayout
from xar_pipeline.errors import QueryError
from xar_pipeline.user_model import (
    Query,
    UserModelConfig,
    and_search,
    candidate_layouts,
    estimate_from_queries,
    parse_query,
)
from xar_pipeline.user_model.cav import distances_to_goal, optimal_first_actions, query_labels
from xar_pipeline.world_model import enumerate_world_model

ROOM = KeyDoorLayout(7, ((1, 4),), (3, 2))
CONFIG = UserModelConfig(dimensions=16, epochs=50)


def own_model():
    return enumerate_world_model(KeyDoorDynamics(ROOM))


def single_candidate_query(candidates):
    """A query that exactly one candidate other than the agent's room satisfies."""
    for state in sorted(distances_to_goal(ROOM)):
        for action in ACTION_NAMES:
            labels = query_labels(candidates, Query(state, action))
            if labels.sum() == 1 and not labels[0]:
                return Query(state, action), int(np.flatnonzero(labels)[0])
    raise AssertionError("no such query")


@pytest.mark.parametrize("family", ["door", "key"])
@pytest.mark.slow
def test_a_query_only_one_candidate_satisfies_is_estimated_correctly(family):
    candidates = candidate_layouts(ROOM, family)
    query, true_index = single_candidate_query(candidates)
    estimate = estimate_from_queries(ROOM, own_model(), family, [query], CONFIG, seed=0)
    assert estimate.estimated == true_index
    assert estimate.and_search == true_index


@pytest.mark.slow
def test_without_queries_the_estimate_is_the_agents_own_room():
    estimate = estimate_from_queries(ROOM, own_model(), "door", [], CONFIG, seed=0)
    assert estimate.estimated == 0 and estimate.and_search is None


@pytest.mark.slow
def test_same_seed_same_embedding_and_estimate():
    from xar_pipeline.user_model import candidate_graphs
    from xar_pipeline.user_model.embed import WorldModelEmbedder

    graphs = candidate_graphs(candidate_layouts(ROOM, "door"))
    first = WorldModelEmbedder(16, epochs=20, seed=3).fit(graphs).get_embedding()
    second = WorldModelEmbedder(16, epochs=20, seed=3).fit(graphs).get_embedding()
    np.testing.assert_array_equal(first, second)
    query = Query((2, 1, 1, 1, 0), "forward")
    estimates = {estimate_from_queries(ROOM, own_model(), "door", [query], CONFIG, 1).estimated
                 for _ in range(2)}
    assert len(estimates) == 1


def test_optimal_first_action_by_planning():
    # facing the key from one cell away: take it
    assert optimal_first_actions(ROOM, (1, 3, 1, 0, 0)) == {"pickup"}
    # standing on the key's cell is not a state of the room
    assert optimal_first_actions(ROOM, (1, 4, 1, 0, 0)) == set()


def test_and_search_keeps_only_consistent_candidates():
    labels = [np.array([True, True, False]), np.array([False, True, True])]
    assert and_search(labels, np.random.default_rng(0)) == 1
    assert and_search([np.array([True, False]), np.array([False, True])],
                      np.random.default_rng(0)) is None


def test_text_queries_parse():
    assert parse_query("why not left at (1,3) facing east?", ROOM) == Query((1, 3, 0, 0, 0), "left")
    assert parse_query("Forward at (2, 2) facing north with the key, door open", ROOM) == Query(
        (2, 2, 3, 1, 1), "forward")


@pytest.mark.parametrize("text, message", [
    ("why not jump at (1,3) facing east?", "action 'jump' does not exist; allowed: forward"),
    ("why not left at (9,3) facing east?", r"\(9,3\) is off the 7x7 grid"),
    ("why not left at (3,3) facing east?", r"\(3,3\) is on a wall cell"),
    ("why not left at (1,4) facing east?", r"\(1,4\) is on a key cell"),
    ("why not left at (1,3) facing up?", "direction 'up' is not one of east"),
    ("turn left please", "expected e.g. 'why not left at"),
    ("left at (1,3) holding the key", "expected e.g. 'why not left at"),
    ("forward at (4,4) facing east", "cannot occur in this room"),
    ("left at (1,3) facing east, door open", "cannot occur in this room"),
    # numbers and lengths are bounded before int(), which refuses 4,300 digits with ValueError
    ("why not left at (" + "1" * 5000 + ",1) facing east?",
     r"\(5033 characters\): too long; allowed: at most 200 characters"),
    ("why not left at (1,-" + "1" * 50 + ") facing east?",
     r"y = '-1111.* has 50 digits; allowed: a cell of the 7x7 grid, 0..6"),
    ("left at (\u0661,\u0663)", "expected e.g."),  # Arabic-Indic digits are no coordinates
    (None, "query None: a NoneType, not a text"),
])
def test_bad_queries_get_clear_errors(text, message):
    with pytest.raises(QueryError, match=message):
        parse_query(text, ROOM)
