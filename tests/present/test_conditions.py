"""The six conditions on a constructed scenario whose right answers are known."""

import pytest

from xar_pipeline.envs.keydoor import KeyDoorLayout
from xar_pipeline.present.conditions import CONDITIONS, ModelView, choose_scenes

from tests.present.scenes import model_view, scene

AGENT_ROOM = KeyDoorLayout(5, ((1, 1),), (2, 2), (1, 3, 3))   # key top-left
USER_ROOM = KeyDoorLayout(5, ((1, 3),), (2, 2), (1, 1, 1))    # the user: key bottom-left


# The agent's plan in its room: up one cell toward the key, take it, turn toward the door.
SCENES = [
    scene(1, (1, 3, 3, 0, 0), "forward", (1, 2, 3, 0, 0), "move toward the key",
          [("key_ahead", 2.0, 1.0), ("key_right", 0.0, 0.0)], False),
    scene(2, (1, 2, 3, 0, 0), "pickup", (1, 2, 3, 1, 0), "take the key",
          [("key_ahead", 1.0, 0.0), ("key_right", 0.0, 0.0), ("holding_key", 0.0, 1.0)], True),
    scene(3, (1, 2, 3, 1, 0), "right", (1, 2, 0, 1, 0), "turn toward the door",
          [("door_ahead", 0.0, 1.0), ("door_right", 1.0, 0.0)], True),
]


def test_every_condition_with_a_user_who_believes_the_key_elsewhere():
    ideal = model_view(AGENT_ROOM)
    choices = choose_scenes(SCENES, ideal, ideal, model_view(USER_ROOM), seed=0)
    assert list(choices) == list(CONDITIONS)
    assert choices["imp"].steps == (2,)           # the first important scene
    assert choices["wmimp"].steps == (2,)         # important, and taking the key differs
    # The user takes the key at (1,3) facing south from (1,2); the agent can not (no key there).
    assert ((1, 2, 1, 0, 0), "pickup", (1, 2, 1, 1, 0)) in choices["wmimp"].missing
    assert ((1, 2, 3, 0, 0), "pickup", (1, 2, 3, 1, 0)) in choices["wmimp"].unexpected
    assert choices["compwm"].steps == (1,)        # any scene: the first move already differs
    assert choices["incompwm"].steps == (1,)
    assert choices["all"].steps == (1, 2, 3)
    assert choices["random"].steps[0] in (1, 2, 3)
    assert choose_scenes(SCENES, ideal, ideal, model_view(USER_ROOM), seed=0)["random"] == \
        choices["random"]


def test_same_map_differs_only_where_the_learned_model_has_gaps():
    ideal = model_view(AGENT_ROOM)
    graph = ideal.graph.copy()
    # the agent never experienced stepping toward the key from two cells away
    state, next_state = SCENES[0].transition.state, SCENES[0].transition.next_state
    graph.remove_edge(state, next_state, key="forward")
    learned = ModelView(graph, ideal.features, ideal.feature_names)
    choices = choose_scenes(SCENES, learned, ideal, model_view(AGENT_ROOM), seed=0)
    assert choices["compwm"].steps == () and "no scene differs" in choices["compwm"].reason
    assert choices["incompwm"].steps == (1,)      # a gap of experience reads as a difference
    assert choices["incompwm"].unexpected == () and choices["incompwm"].missing
    assert choices["wmimp"].fallback and choices["wmimp"].steps == choices["imp"].steps


def test_without_a_user_model_the_user_conditions_pick_nothing():
    ideal = model_view(AGENT_ROOM)
    choices = choose_scenes(SCENES, ideal, ideal, None, seed=0)
    for condition in ("wmimp", "compwm", "incompwm"):
        assert choices[condition].steps == () and "no user model" in choices[condition].reason
    assert choices["imp"].steps == (2,) and choices["all"].steps == (1, 2, 3)


@pytest.mark.parametrize("important, expected", [((), ()), ((3,), (3,))])
def test_imp_is_the_first_important_scene(important, expected):
    scenes = [s.__class__(**{**s.__dict__, "important": s.step in important}) for s in SCENES]
    ideal = model_view(AGENT_ROOM)
    assert choose_scenes(scenes, ideal, ideal, None, seed=0)["imp"].steps == expected


def test_objects_the_user_expects_come_from_the_conditions_own_edges():
    from xar_pipeline.present import object_differences

    ideal, user = model_view(AGENT_ROOM), model_view(USER_ROOM)
    choice = choose_scenes(SCENES, ideal, ideal, user, seed=0)["wmimp"]
    denied, revealed = object_differences(SCENES[1].concept, choice, ideal, user)
    assert denied == [("key", (1, 3))] and revealed == [("key", (1, 1))]


def test_a_model_that_never_saw_the_key_taken_denies_the_key():
    from xar_pipeline.present import object_differences

    ideal = model_view(AGENT_ROOM)
    graph = ideal.graph.copy()
    # The key in the corner can be taken only from the south; the learned model never did.
    graph.remove_edge((1, 2, 3, 0, 0), (1, 2, 3, 1, 0), key="pickup")
    learned = ModelView(graph, ideal.features, ideal.feature_names)
    same_map = model_view(AGENT_ROOM)
    choice = choose_scenes(SCENES, learned, ideal, same_map, seed=0)["wmimp"]
    assert choice.steps == (2,) and choice.missing  # the gap reads as a difference, and
    # the learned model, knowing no way to take that key, denies it: wrong, as incompwm is
    denied, _ = object_differences(SCENES[1].concept, choice, learned, same_map)
    assert denied == [("key", (1, 1))]
    # with a second way to take it the model knows the key, and denies nothing
    choice_ideal = choose_scenes(SCENES, ideal, ideal, same_map, seed=0)["wmimp"]
    assert choice_ideal.fallback
