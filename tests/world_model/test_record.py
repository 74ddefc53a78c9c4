from collections import Counter

import pytest

from xar_pipeline.envs.keydoor import KeyDoorEnv
from xar_pipeline.errors import RunFolderError
from xar_pipeline.types import Transition
from xar_pipeline.world_model import ExperienceRecorder, load_experience, save_experience


def test_recorder_counts_each_step_per_layout(tiny_layout):
    env = ExperienceRecorder(KeyDoorEnv(size=5, layouts=[tiny_layout]))
    env.reset(seed=0)
    for action in (1, 2, 1, 2, 3):  # left, right, left, right, pickup
        env.step(action)
    counts = env.experience[tiny_layout.layout_id]
    start = (1, 2, 3, 0, 0)
    assert counts[Transition(start, "left", (1, 2, 2, 0, 0), 0.0, False)] == 2
    assert counts[Transition((1, 2, 2, 0, 0), "right", start, 0.0, False)] == 2
    assert counts[Transition(start, "pickup", (1, 2, 3, 1, 0), 0.0, False)] == 1
    assert sum(counts.values()) == 5


def test_experience_round_trip(tmp_path):
    experience = {
        "room-a": Counter({Transition((1, 2), "go", (1, 3), 0.0, False): 4,
                           Transition((1, 3), "stop", (1, 3), 0.75, True): 1}),
        "room-b": Counter({Transition((5, 5), "go", (5, 6), 0.0, False): 2}),
    }
    path = save_experience(experience, tmp_path / "experience.npz")
    assert load_experience(path) == experience


def test_corrupt_experience_gives_a_clear_error(tmp_path):
    bad = tmp_path / "experience.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(RunFolderError, match="cannot read the recorded experience"):
        load_experience(bad)
