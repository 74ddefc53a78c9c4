"""The key/door sentences of §IV-E, on the situation of Fig. 7."""

from xar_pipeline.envs.keydoor import KeyDoorLayout
from xar_pipeline.present.conditions import choose_scenes
from xar_pipeline.present import explain_scenario
from xar_pipeline.present.verbal import explain_choice, scene_phrase
from xar_pipeline.studies.keydoor.world import KeyDoorWorld

from tests.present.scenes import model_view, scene

# Fig. 7: no key at location A near the robot; the key is at location B, further south.
ROOM = KeyDoorLayout(7, ((1, 5),), (3, 2), (1, 2, 1))
USER_ROOM = KeyDoorLayout(7, ((1, 4),), (3, 2), (1, 2, 1))
LOCATIONS = {"A": (1, 4), "B": (1, 5)}


SCENES = [
    scene(1, (1, 2, 1, 0, 0), "forward", (1, 3, 1, 0, 0), "move toward the key",
          [("key_ahead", 3, 2), ("key_right", 0, 0)], False),
    scene(2, (1, 3, 1, 0, 0), "forward", (1, 4, 1, 0, 0), "move toward the key",
          [("key_ahead", 2, 1), ("key_right", 0, 0)], False),
    scene(3, (1, 4, 1, 0, 0), "pickup", (1, 4, 1, 1, 0), "take the key",
          [("key_ahead", 1, 0), ("key_right", 0, 0)], True),
]


def test_fig7_sentences_say_what_the_papers_say(tmp_path):
    explanations = explain_scenario(SCENES, ROOM, model_view(ROOM), model_view(ROOM),
                                    model_view(USER_ROOM), LOCATIONS, tmp_path, seed=0,
                                    depiction=KeyDoorWorld(None))
    said = {c: explanation.text for c, (explanation, _) in explanations.items()}
    assert said["wmimp"] == ("I am going to get the key at location B because there is no key "
                             "at location A now.")
    assert said["imp"] == "I am going to get the key at location B."
    assert said["all"] == "After going straight south, I am going to pick up the key at location B."


def test_heading_for_an_object_is_said_as_the_intention():
    moving = SCENES[1].__class__(**{**SCENES[1].__dict__, "important": True})
    choices = choose_scenes([SCENES[0], moving, SCENES[2]], model_view(ROOM), model_view(ROOM),
                            model_view(USER_ROOM), seed=0)
    assert choices["imp"].steps == (2,)
    assert explain_choice(choices["imp"], [SCENES[0], moving, SCENES[2]], ROOM, LOCATIONS,
                          say=scene_phrase) == "I am going to get the key at location B."


def test_places_without_a_name_are_coordinates():
    choices = choose_scenes(SCENES, model_view(ROOM), model_view(ROOM), model_view(USER_ROOM), seed=0)
    assert explain_choice(choices["imp"], SCENES, ROOM, {}, say=scene_phrase) == \
        "I am going to get the key at (1,5)."


def test_the_whole_plan_names_the_door_and_the_goal():
    rest = SCENES + [
        scene(4, (1, 4, 1, 1, 0), "left", (1, 4, 0, 1, 0), "turn to face east", [], False),
        scene(5, (2, 2, 0, 1, 0), "open", (2, 2, 0, 1, 1), "open the door",
              [("door_open", 0, 1)], True),
        scene(6, (5, 4, 1, 1, 1), "forward", (5, 5, 1, 1, 1), "reach the goal",
              [("goal_ahead", 1, 0), ("goal_right", 0, 0)], True),
    ]
    choices = choose_scenes(rest, model_view(ROOM), model_view(ROOM), None, seed=0)
    assert explain_choice(choices["all"], rest, ROOM, LOCATIONS, say=scene_phrase) == (
        "After going straight south, I am going to pick up the key at location B, open the "
        "door at (3,2), and reach the goal at (5,5).")


def test_scenes_read_back_from_results_json_still_reach_the_goal():
    """The step onto the goal ends the episode; results.json keeps that (and the reward), so
    a sentence built from scenes read back says "reach the goal" as the live run does."""
    from xar_pipeline.types import Scene

    goal_step = scene(2, (5, 4, 1, 1, 1), "forward", (5, 5, 1, 1, 1), "reach the goal",
                      [("goal_ahead", 1, 0), ("goal_right", 0, 0)], True)
    before = scene(1, (5, 3, 1, 1, 1), "forward", (5, 4, 1, 1, 1), "move toward the goal",
                   [("goal_ahead", 2, 1), ("goal_right", 0, 0)], False)
    read_back = [Scene.from_dict(s.to_dict()) for s in (before, goal_step)]
    assert read_back == [before, goal_step] and read_back[1].transition.terminated
    choices = choose_scenes(read_back, model_view(ROOM), model_view(ROOM), None, seed=0)
    assert explain_choice(choices["all"], read_back, ROOM, LOCATIONS, say=scene_phrase) == (
        "I am going to go straight south and reach the goal at (5,5).")
