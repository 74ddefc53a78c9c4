import pytest

from xar_pipeline.types import Transition
from xar_pipeline.world_model import build_world_model, n_transitions

A, B, C = (0,), (1,), (2,)


def test_hand_counted_world_model():
    transitions = [
        Transition(A, "go", B, 0.0, False),
        Transition(A, "go", B, 0.0, False),
        Transition(A, "go", C, 1.0, True),
        Transition(A, "stay", A, 0.0, False),
        Transition(B, "go", C, 0.5, True),
        Transition(B, "go", C, 1.0, True),
    ]
    graph = build_world_model(transitions)
    assert sorted(graph.nodes) == [A, B, C]
    assert graph.number_of_edges() == 4
    assert graph.edges[A, B, "go"]["count"] == 2
    assert graph.edges[A, B, "go"]["prob"] == pytest.approx(2 / 3)
    assert graph.edges[A, C, "go"]["prob"] == pytest.approx(1 / 3)
    assert graph.edges[A, A, "stay"]["prob"] == 1.0
    assert graph.edges[B, C, "go"] == {"count": 2, "prob": 1.0, "reward": 0.75,
                                       "terminated": True}
    assert n_transitions(graph) == 6


def test_counts_mapping_equals_repeated_list():
    t = Transition(A, "go", B, 0.0, False)
    assert build_world_model({t: 3}).edges[A, B, "go"] == build_world_model([t] * 3).edges[
        A, B, "go"]


def test_labels_come_from_the_given_function():
    graph = build_world_model([Transition(A, "go", B, 0.0, False)], state_label=str)
    assert graph.nodes[A]["label"] == "(0,)"
