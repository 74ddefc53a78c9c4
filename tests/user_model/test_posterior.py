"""The posterior estimate (``user_model.method: posterior``): the most probable candidate given
the queries under the size principle, the CAV-moved point breaking ties; on hand-made
embeddings, labels and sizes, then on the key/door rooms."""

from dataclasses import replace

import numpy as np
import pytest

from xar_pipeline.envs.keydoor import KeyDoorDynamics, KeyDoorLayout
from xar_pipeline.errors import ManifestError
from xar_pipeline.run import parse_manifest
from xar_pipeline.scenario.pipeline import estimate_user_map
from xar_pipeline.studies.keydoor.world import KeyDoorWorld
from xar_pipeline.user_model import (
    Query,
    UserModelConfig,
    candidate_layouts,
    discriminating_queries,
    estimate_from_queries,
)
from xar_pipeline.user_model.cav import optimal_first_actions, query_labels
from xar_pipeline.user_model.estimate import (
    estimate_user_model,
    moved_point,
    posterior_estimate,
    query_posterior,
)
from xar_pipeline.world_model import enumerate_world_model

from tests.user_model.test_estimate import ROOM

T, F = True, False
# c0 the agent's own room at the origin; c1 one step east, c2 two, c3 far north
LINE = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.0, 3.0]])
EAST = np.array([1.0, 0.0])


def labels(*rows):
    return [np.array(row) for row in rows]


def estimate(cavs, rows, surprising, sizes, embeddings=LINE):
    return posterior_estimate(embeddings[0], embeddings, cavs, rows, surprising,
                              np.array(sizes), step=1.0)


def test_the_posterior_follows_the_size_principle():
    np.testing.assert_allclose(query_posterior(labels([F, T, T, F]), [T], [0, 2, 4, 9]),
                               [0, 2 / 3, 1 / 3, 0])
    # two surprising queries: (1/2)^2 against (1/4)^2
    np.testing.assert_allclose(query_posterior(labels([F, T, T, F], [F, T, T, T]), [T, T],
                                               [0, 2, 4, 9]), [0, 0.8, 0.2, 0])
    # a query the agent's room agrees with says nothing about sizes
    np.testing.assert_allclose(query_posterior(labels([T, T, T, F]), [F], [0, 2, 4, 9]),
                               [1 / 3, 1 / 3, 1 / 3, 0])
    np.testing.assert_array_equal(query_posterior(labels([F, F, F, F]), [T], [0, 2, 4, 9]),
                                  [0, 0, 0, 0])


def test_a_candidate_with_fewer_discriminating_queries_wins_over_one_with_more():
    rows = labels([F, T, T, F])
    assert estimate_user_model(LINE[0], LINE, [EAST], step=1.0) == 1   # the moved point's
    assert estimate([EAST], rows, [T], [0, 20, 5, 9]) == 2
    assert estimate([EAST], rows, [T], [0, 5, 20, 9]) == 1


def test_an_inconsistent_candidate_is_never_picked_while_a_consistent_one_exists():
    # c2 and c3 explain their queries with one alternative each, but contradict the second
    rows = labels([F, T, T, T], [F, T, F, F])
    assert estimate([EAST, EAST], rows, [T, T], [0, 50, 1, 1]) == 1


@pytest.mark.parametrize("seed", range(20))
def test_on_random_inputs_the_pick_is_the_most_probable_and_nearest_among_those(seed):
    rng = np.random.default_rng(seed)
    embeddings = rng.normal(size=(8, 4))
    cavs = [v / np.linalg.norm(v) for v in rng.normal(size=(3, 4))]
    rows = [rng.random(8) < 0.6 for _ in cavs]
    sizes = rng.integers(1, 6, size=8)
    surprising = [T, F, T]
    picked = posterior_estimate(embeddings[0], embeddings, cavs, rows, surprising, sizes)
    posterior = query_posterior(rows, surprising, sizes)
    distances = np.linalg.norm(embeddings - moved_point(embeddings[0], embeddings, cavs), axis=1)
    if posterior.any():
        assert all(row[picked] for row in rows)
        best = posterior == posterior.max()
    else:
        counts = np.sum(rows, axis=0)
        best = counts == counts.max()
    assert best[picked] and distances[picked] == distances[best].min()


def test_with_none_consistent_with_all_the_nearest_of_those_consistent_with_most_wins():
    # counts [0, 2, 2, 1]: c1 and c2 agree with two queries each; sizes do not decide, the
    # moved point (2, 0) on c2 does
    rows = labels([F, T, T, T], [F, F, T, F], [F, T, F, F])
    assert estimate([EAST, EAST], rows, [T, T, T], [0, 1, 30, 1]) == 2
    # only c1 agrees with two queries: it wins though the moved point is on c2
    rows = labels([F, T, F, T], [F, F, T, F], [F, T, F, F])
    assert estimate([EAST, EAST], rows, [T, T, T], [0, 30, 1, 1]) == 1


def test_equally_probable_candidates_go_to_the_one_nearest_the_moved_point():
    rows = labels([F, T, T, T])
    assert estimate([EAST], rows, [T], [0, 7, 7, 7]) == 1
    assert estimate([EAST, EAST], rows * 2, [T, T], [0, 7, 7, 7]) == 2
    # not surprising: no size information, so the embedding decides
    assert estimate([EAST, EAST], labels([T, T, T, F]) * 2, [F, F], [0, 1, 20, 1]) == 2
    # exactly as near: the first
    square = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, -1.0], [1.0, 0.0]])
    assert estimate([EAST], labels([F, T, T, F]), [T], [0, 3, 3, 1], square) == 1


def test_without_queries_it_is_the_cav_estimate_the_agents_own_room():
    sizes = np.array([0, 1, 2, 3])
    assert posterior_estimate(LINE[0], LINE, [], [], [], sizes) == 0
    shifted = LINE[0] + np.array([0.1, 2.8])
    assert posterior_estimate(shifted, LINE, [], [], [], sizes) == 3 == estimate_user_model(
        shifted, LINE, [])


def test_sizes_that_cannot_hold_a_surprising_query_are_an_error():
    with pytest.raises(ValueError, match="no discriminating query"):
        query_posterior(labels([F, T]), [T], [0, 0])


def test_discriminating_queries_of_a_room_by_hand():
    # door at (2,2) instead of (3,2): with the key, facing it from (1,2), open it; and through
    # the open door at (3,2) facing south, which in the agent's room is the door, go on
    door_left = KeyDoorLayout(7, ((1, 4),), (2, 2))
    assert discriminating_queries(door_left, ROOM) == [Query((1, 2, 0, 1, 0), "open"),
                                                       Query((3, 2, 1, 1, 1), "forward")]
    assert discriminating_queries(ROOM, ROOM) == []
    for query in discriminating_queries(KeyDoorLayout(7, ((1, 2),), (3, 2)), ROOM):
        assert query.action in optimal_first_actions(KeyDoorLayout(7, ((1, 2),), (3, 2)),
                                                     query.state)
        assert query.action not in optimal_first_actions(ROOM, query.state)


CONFIG = UserModelConfig(dimensions=16, epochs=50)


@pytest.mark.slow
def test_on_the_key_rooms_the_consistent_candidate_with_fewest_queries_wins():
    candidates = candidate_layouts(ROOM, "key")
    sizes = [len(discriminating_queries(c, ROOM)) for c in candidates]
    query = next(q for q in discriminating_queries(candidates[1], ROOM)
                 if query_labels(candidates, q).sum() >= 3
                 and len({sizes[i] for i in np.flatnonzero(query_labels(candidates, q))})
                 == query_labels(candidates, q).sum())
    consistent = np.flatnonzero(query_labels(candidates, query))
    estimate = estimate_from_queries(ROOM, enumerate_world_model(KeyDoorDynamics(ROOM)), "key",
                                     [query], CONFIG, seed=0)
    assert estimate.posterior == min(consistent, key=sizes.__getitem__)


@pytest.mark.parametrize("method", ["cav", "posterior"])
@pytest.mark.slow
def test_the_estimate_keeps_every_method_and_uses_the_configured_one(method):
    from tests.user_model.test_estimate import single_candidate_query

    candidates = candidate_layouts(ROOM, "key")
    query, true_index = single_candidate_query(candidates)
    estimate = estimate_from_queries(ROOM, enumerate_world_model(KeyDoorDynamics(ROOM)), "key",
                                     [query], replace(CONFIG, method=method), seed=0)
    assert estimate.method == method
    assert estimate.estimated == getattr(estimate, method)
    assert estimate.posterior == estimate.and_search == true_index   # the only consistent one


def test_the_default_method_is_posterior_and_an_unknown_one_is_a_manifest_error():
    scenario = {"id": "s", "layout": {"keys": [[1, 4]], "door": [3, 2]}}
    assert parse_manifest({"name": "t", "scenarios": [scenario]}).user_model.method == "posterior"
    assert parse_manifest({"name": "t", "scenarios": [scenario],
                           "user_model": {"method": "cav"}}).user_model.method == "cav"
    for unknown in ("nearest", "consistent"):
        with pytest.raises(ManifestError, match=rf"user_model\.method: got '{unknown}'; "
                                                r"allowed: 'cav', 'posterior'"):
            parse_manifest({"name": "t", "scenarios": [scenario],
                            "user_model": {"method": unknown}})


@pytest.mark.slow  # Graph2Vec over the candidates: 0.6 s
def test_the_runner_writes_every_method_beside_the_contracts_keys():
    manifest = parse_manifest({
        "name": "t", "user_model": {"dimensions": 16, "epochs": 50, "method": "cav"},
        "scenarios": [{"id": "s", "layout": {"keys": [[1, 4]], "door": [3, 2]},
                       "user_model": {"family": "door", "true_layout": {"keys": [[1, 4]],
                                                                        "door": [3, 4]},
                                      "queries": ["why not left at (1,3) facing east?"]}}]})
    (scenario,) = manifest.scenarios
    room = manifest.layout(scenario).room
    result = estimate_user_map(KeyDoorWorld(manifest), scenario, room,
                               enumerate_world_model(KeyDoorDynamics(room)), 0).result.to_dict()
    assert set(result) == {"estimated", "true", "correct", "method", "family", "n_candidates",
                           "queries", "cav", "posterior", "and_search"}
    assert result["method"] == "cav"
    assert result["estimated"] == result["cav"]["estimated"]
    assert result["correct"] == result["cav"]["correct"]
    for key in ("cav", "posterior", "and_search"):
        assert set(result[key]) == {"estimated", "correct"}
        estimated = result[key]["estimated"]
        assert result[key]["correct"] == (estimated is not None and KeyDoorLayout.from_dict(
            estimated).room == KeyDoorLayout.from_dict(result["true"]).room)
