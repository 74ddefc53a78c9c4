"""Key/door explanations as observers see them: the four maps, panels as facts, held keys."""

import dataclasses

import pytest

from xar_pipeline.envs.keydoor import KeyDoorDynamics, KeyDoorLayout

from xar_pipeline.views.keydoor import KeyDoorView
from xar_pipeline.evaluation import ExactObserver, Fact
from xar_pipeline.studies.keydoor.observers import (
    candidate_maps,
    crossed_edges,
    observed_state,
    panel_facts,
    study_scenario,
)
from xar_pipeline.importance.concepts import ActionConcept
from xar_pipeline.present import scene_marks
from xar_pipeline.present.conditions import Choice, ModelView
from xar_pipeline.scenario.results import (
    ConditionResult,
    MapEstimate,
    ScenarioResult,
    UserModelResult,
)
from xar_pipeline.studies.keydoor.world import KeyDoorWorld
from xar_pipeline.types import Scene, Transition
from xar_pipeline.world_model import enumerate_world_model

ROOM = KeyDoorLayout(7, ((2, 5),), (3, 2), (1, 1, 0))   # scenario 3 of experiments/paper.yaml
USER = KeyDoorLayout(7, ((1, 3), (2, 5)), (3, 2))       # the user believes in a second key
#: Facing south from (2, 4), the robot takes the key at (2, 5): key_taken 1 in its room.
TAKE = ((2, 4, 1, 0, 0), "pickup", (2, 4, 1, 1, 0))
#: At (2, 4) facing east, turning right brings the key at (2, 5) from the right to ahead.
TURN = ((2, 4, 0, 0, 0), "right", (2, 4, 1, 0, 0))
TOWARD_KEY = ActionConcept((("key_ahead", 0.0, 1.0), ("key_right", 1.0, 0.0)),
                           "turn toward the key")


@pytest.mark.slow
def test_the_robots_room_first_then_the_users_then_the_family():
    maps = candidate_maps(ROOM, "two_keys", [USER])
    names = list(maps)
    assert len(names) == 4
    assert names[:2] == [ROOM.room.layout_id, USER.layout_id]
    assert all(name.startswith("s7_k") for name in names[2:])
    assert list(candidate_maps(ROOM, "two_keys", [USER, USER], n_maps=2)) == names[:2]


def test_which_key_is_held_is_not_something_a_picture_shows():
    raw_user = enumerate_world_model(KeyDoorDynamics(USER))
    # In the user's room the key at (2, 5) sorts second: taking it reads key_taken 2 ...
    assert not raw_user.has_edge(TAKE[0], TAKE[2], key="pickup")
    assert raw_user.has_edge(TAKE[0], (2, 4, 1, 2, 0), key="pickup")
    # ... so only observed states keep that map in the running after the key is taken.
    maps = candidate_maps(ROOM, "two_keys", [USER])
    left = ExactObserver(maps, seed=0).consistent(panel_facts([(None, [TAKE])]))
    assert USER.layout_id in left and ROOM.room.layout_id in left
    assert observed_state((2, 4, 1, 2, 0)) == (2, 4, 1, 1, 0)


@pytest.mark.slow
def test_a_move_means_what_the_room_makes_of_it():
    # Turning right at (2, 4) is possible everywhere; it turns toward the key only where the
    # key lies south of (2, 4).
    maps = candidate_maps(ROOM, "key", concepts=[TOWARD_KEY])
    plain = ExactObserver(maps, seed=0).consistent(panel_facts([(None, [TURN])]))
    assert plain == tuple(maps)
    meant = ExactObserver(maps, seed=0).consistent(panel_facts([(TOWARD_KEY, [TURN])]))
    assert meant == (ROOM.room.layout_id,)


def test_a_crossed_cell_on_the_first_panel_tells_the_second_key_is_not_there():
    # The panel crosses (1, 3), where the user expects a second key: taking a key there,
    # from any side, is denied.
    denied = crossed_edges(USER, [(1, 3)])
    assert {(s[:3], a) for s, a, _ in denied} == {((1, 2, 1), "pickup"), ((1, 4, 3), "pickup"),
                                                  ((2, 3, 2), "pickup")}
    missing = ((1, 2, 1, 0, 0), "pickup", (1, 2, 1, 1, 0))  # keys sort: (1, 3) is key 1
    assert missing in denied
    panels = panel_facts([(None, [TAKE]), (None, [TAKE])], impossible=[missing])
    assert panels[0] == [Fact(*TAKE, True), Fact(*missing, False)]
    assert panels[1] == [Fact(*TAKE, True)]
    maps = candidate_maps(ROOM, "two_keys", [USER])
    assert USER.layout_id not in ExactObserver(maps, seed=0).consistent(panels)
    assert ROOM.room.layout_id in ExactObserver(maps, seed=0).consistent(panels)


def test_a_results_json_scenario_becomes_a_study_scenario():
    room = ROOM.room
    view = KeyDoorView(room)
    learned = ModelView(enumerate_world_model(KeyDoorDynamics(room)), view.features,
                        view.feature_names)
    scene = Scene(1, Transition(*TURN[:2], TURN[2], 0.0, False), TOWARD_KEY, 0.5,
                  True, 0.0, importance_policy=0.7, importance_replan=0.5, measure="replan",
                  best_reward=0.9)
    concept, edges = scene_marks(scene, learned)
    assert concept == TOWARD_KEY and TURN in edges
    user = KeyDoorLayout(7, ((1, 3),), (3, 2))  # the key moved, one of family "key"
    estimate = MapEstimate(room, False)
    entry = ScenarioResult(
        "s3", ROOM, ROOM.room.layout_id, (), {}, "start.png",
        UserModelResult(user, "posterior", "key", 10, (), {
            "cav": estimate, "posterior": estimate, "and_search": estimate}),
        (scene,), {"imp": ConditionResult(Choice("imp", (1,)), "", (), ()),
                   "compwm": ConditionResult(Choice("compwm", ()), "", (), ())})
    # the typed result survives results.json: the observers read either alike
    assert ScenarioResult.from_dict(entry.to_dict(), KeyDoorWorld(None)) == entry
    scenario = study_scenario(entry, learned)
    assert scenario.true_map == room.layout_id and list(scenario.maps)[0] == room.layout_id
    assert len(scenario.maps) == 4 and list(scenario.maps)[1] == user.layout_id
    observer = ExactObserver(scenario.maps, seed=0)
    assert observer.consistent(scenario.explanations["imp"]) == (room.layout_id,)
    assert observer.expected_accuracy(scenario.explanations["compwm"], room.layout_id) == 0.25
    assert study_scenario(dataclasses.replace(entry, conditions={}), learned) is None
