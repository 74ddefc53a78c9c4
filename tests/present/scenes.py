"""Hand-made scenes and world-model views for the stage-4 tests."""

from xar_pipeline.envs.keydoor import KeyDoorDynamics

from xar_pipeline.views.keydoor import KeyDoorView
from xar_pipeline.present.conditions import ModelView
from xar_pipeline.types import ActionConcept, Scene, Transition
from xar_pipeline.world_model import enumerate_world_model

GOAL_7X7 = (5, 5)


def scene(step, state, action, next_state, name, changes, important):
    """A scene with the concept ``changes`` = [(feature, before, after)]; the step onto the
    goal of a 7x7 room ends the episode."""
    return Scene(step, Transition(state, action, next_state, 0.0,
                                  tuple(next_state[:2]) == GOAL_7X7),
                 ActionConcept(tuple(changes), name),
                 0.9 if important else 0.0, important, 0.0,
                 importance_policy=0.9 if important else 0.0,
                 importance_replan=0.9 if important else 0.0, measure="replan", best_reward=0.9)


def model_view(room, graph=None):
    """``room``'s ideal world model (or ``graph``) seen through ``room``'s subjective view."""
    view = KeyDoorView(room)
    graph = enumerate_world_model(KeyDoorDynamics(room)) if graph is None else graph
    return ModelView(graph, view.features, view.feature_names)
