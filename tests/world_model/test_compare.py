from xar_pipeline.types import Transition
from xar_pipeline.world_model import WorldModelDifference, build_world_model, compare_world_models

A, B, C = (0,), (1,), (2,)


def test_diff_of_two_known_world_models():
    first = build_world_model([
        Transition(A, "go", B, 0, False),
        Transition(B, "go", C, 1, True),
        Transition(A, "stay", A, 0, False),
    ])
    second = build_world_model([
        Transition(A, "go", B, 0, False),
        Transition(A, "go", B, 0, False),   # another count, same structure: no difference
        Transition(B, "go", A, 0, False),   # leads elsewhere
        Transition(C, "go", C, 0, False),   # unknown to the first model
    ])
    assert compare_world_models(first, second) == [
        WorldModelDifference(A, "stay", (A,), ()),
        WorldModelDifference(B, "go", (C,), (A,)),
        WorldModelDifference(C, "go", (), (C,)),
    ]
    assert compare_world_models(first, first) == []
