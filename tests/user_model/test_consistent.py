"""The consistent estimate (``user_model.method: consistent``): the CAV-moved point's nearest
candidate among those the queries allow, on hand-made embeddings and labels."""

import numpy as np
import pytest

from xar_pipeline.envs.keydoor import KeyDoorDynamics, KeyDoorLayout
from xar_pipeline.errors import ManifestError
from xar_pipeline.manifest import parse_manifest
from xar_pipeline.runner import user_model_result
from xar_pipeline.user_model import UserModelConfig, candidate_layouts, estimate_from_queries
from xar_pipeline.user_model.cav import query_labels
from xar_pipeline.user_model.estimate import (
    consistent_estimate,
    estimate_user_model,
    moved_point,
)
from xar_pipeline.world_model import enumerate_world_model

from tests.user_model.test_estimate import ROOM, single_candidate_query

T, F = True, False
# c0 the agent's own room at the origin; c1 one step east, c2 two, c3 far north
LINE = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.0, 3.0]])
EAST = np.array([1.0, 0.0])


def labels(*rows):
    return [np.array(row) for row in rows]


def test_the_nearest_candidate_that_contradicts_a_query_is_passed_over():
    allowed = labels([F, F, T, T])
    assert estimate_user_model(LINE[0], LINE, [EAST], step=1.0) == 1   # CAV: c1, inconsistent
    assert consistent_estimate(LINE[0], LINE, [EAST], allowed, step=1.0) == 2


def test_where_the_cav_estimate_is_consistent_both_agree():
    allowed = labels([F, T, T, F], [T, T, F, F])
    assert consistent_estimate(LINE[0], LINE, [EAST, EAST * 0], allowed, step=1.0) == 1


def test_with_none_consistent_with_all_the_one_consistent_with_most_wins():
    # counts [0, 2, 1, 1]: only c1 agrees with two queries; the moved point (2, 0) is on c2
    allowed = labels([F, T, F, T], [F, F, T, F], [F, T, F, F])
    assert estimate_user_model(LINE[0], LINE, [EAST, EAST], step=1.0) == 2
    assert consistent_estimate(LINE[0], LINE, [EAST, EAST], allowed, step=1.0) == 1


def test_among_those_consistent_with_most_the_nearest_wins():
    # counts [1, 0, 1, 1]: c0, c2, c3 tie on one query each; the moved point (2, 0) is on c2
    allowed = labels([T, F, F, T], [F, F, T, F])
    assert consistent_estimate(LINE[0], LINE, [EAST, EAST], allowed, step=1.0) == 2


def test_when_no_query_holds_anywhere_every_candidate_counts():
    allowed = labels([F, F, F, F])
    assert consistent_estimate(LINE[0], LINE, [EAST], allowed, step=1.0) == 1


def test_equally_near_consistent_candidates_go_to_the_first():
    square = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, -1.0], [1.0, 0.0]])
    allowed = labels([F, T, T, F])
    assert consistent_estimate(square[0], square, [EAST], allowed, step=1.0) == 1
    assert consistent_estimate(square[0], square[[0, 2, 1, 3]], [EAST], allowed, step=1.0) == 1


def test_without_queries_it_is_the_cav_estimate_the_agents_own_room():
    assert consistent_estimate(LINE[0], LINE, [], []) == estimate_user_model(LINE[0], LINE, []) == 0
    shifted = LINE[0] + np.array([0.1, 2.8])
    assert consistent_estimate(shifted, LINE, [], []) == 3


def test_the_default_step_is_the_median_distance_between_candidates():
    points = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])   # distances 1, 3, 2
    np.testing.assert_allclose(moved_point(points[0], points, [EAST]), [2.0, 0.0])
    np.testing.assert_allclose(moved_point(points[0], points, []), points[0])


@pytest.mark.parametrize("seed", range(20))
def test_on_random_embeddings_it_agrees_with_as_many_queries_as_any_candidate(seed):
    rng = np.random.default_rng(seed)
    embeddings = rng.normal(size=(8, 4))
    cavs = [v / np.linalg.norm(v) for v in rng.normal(size=(3, 4))]
    allowed = [rng.random(8) < 0.4 for _ in cavs]
    counts = np.sum(allowed, axis=0)
    picked = consistent_estimate(embeddings[0], embeddings, cavs, allowed)
    cav = estimate_user_model(embeddings[0], embeddings, cavs)
    assert counts[picked] == counts.max()
    if counts[cav] == counts.max():
        assert picked == cav
    moved = moved_point(embeddings[0], embeddings, cavs)
    distances = np.linalg.norm(embeddings - moved, axis=1)
    assert distances[picked] == distances[counts == counts.max()].min()


CONFIG = UserModelConfig(dimensions=16, epochs=50)


@pytest.mark.parametrize("method", ["cav", "consistent"])
def test_the_estimate_keeps_every_method_and_uses_the_configured_one(method):
    from dataclasses import replace

    candidates = candidate_layouts(ROOM, "key")
    query, true_index = single_candidate_query(candidates)
    estimate = estimate_from_queries(ROOM, enumerate_world_model(KeyDoorDynamics(ROOM)), "key",
                                     [query], replace(CONFIG, method=method), seed=0)
    assert estimate.method == method
    assert estimate.estimated == getattr(estimate, method)
    assert estimate.consistent == estimate.and_search == true_index   # the only consistent one
    assert query_labels(candidates, query)[estimate.consistent]


def test_the_default_method_is_consistent_and_an_unknown_one_is_a_manifest_error():
    scenario = {"id": "s", "layout": {"keys": [[1, 4]], "door": [3, 2]}}
    assert parse_manifest({"name": "t", "scenarios": [scenario]}).user_model.method == "consistent"
    assert parse_manifest({"name": "t", "scenarios": [scenario],
                           "user_model": {"method": "cav"}}).user_model.method == "cav"
    with pytest.raises(ManifestError, match=r"user_model\.method: got 'nearest'; allowed: "
                                            r"'cav', 'consistent'"):
        parse_manifest({"name": "t", "scenarios": [scenario], "user_model": {"method": "nearest"}})


def test_the_runner_writes_every_method_beside_the_contracts_keys():
    manifest = parse_manifest({
        "name": "t", "user_model": {"dimensions": 16, "epochs": 50, "method": "cav"},
        "scenarios": [{"id": "s", "layout": {"keys": [[1, 4]], "door": [3, 2]},
                       "user_model": {"family": "door", "true_layout": {"keys": [[1, 4]],
                                                                        "door": [3, 4]},
                                      "queries": ["why not left at (1,3) facing east?"]}}]})
    (scenario,) = manifest.scenarios
    room = manifest.layout(scenario).room
    result = user_model_result(manifest, scenario,
                               {room.layout_id: enumerate_world_model(KeyDoorDynamics(room))}, 0)
    assert set(result) == {"estimated", "true", "correct", "method", "family", "n_candidates",
                           "queries", "cav", "consistent", "and_search"}
    assert result["method"] == "cav"
    assert result["estimated"] == result["cav"]["estimated"]
    assert result["correct"] == result["cav"]["correct"]
    for key in ("cav", "consistent", "and_search"):
        assert set(result[key]) == {"estimated", "correct"}
        estimated = result[key]["estimated"]
        assert result[key]["correct"] == (estimated is not None and KeyDoorLayout.from_dict(
            estimated).room == KeyDoorLayout.from_dict(result["true"]).room)
