import io
import time
import zipfile
from collections import Counter

import numpy as np
import pytest

from xar_pipeline.envs.keydoor import KeyDoorEnv
from xar_pipeline.errors import RunFolderError
from xar_pipeline.types import Transition
from xar_pipeline.world_model import ExperienceRecorder, load_experience, record, save_experience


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


# --- an experience.npz is checked against what its arrays declare (issue 27, row 7) -------

EXPERIENCE = {"room-a": Counter({Transition((1, 2), "go", (1, 3), 0.0, False): 4,
                                 Transition((1, 3), "stop", (1, 3), 0.75, True): 1})}


def with_array(path, name, header, data=b""):
    """The npz at ``path`` with its ``name`` array replaced by a .npy ``header`` (a dict, as
    numpy writes it) and ``data``: what a crafted file declares, a few bytes in all."""
    npy = io.BytesIO()
    np.lib.format.write_array_header_1_0(npy, header)
    with zipfile.ZipFile(path) as source:
        members = {info.filename: source.read(info) for info in source.infolist()}
    members[f"{name}.npy"] = npy.getvalue() + data
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as target:
        for member, content in members.items():
            target.writestr(member, content)
    return path


def refused(path) -> str:
    started = time.perf_counter()
    with pytest.raises(RunFolderError) as caught:
        load_experience(path)
    assert time.perf_counter() - started < 1
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{path}: cannot read the recorded "
                                                      "experience (")
    return message.split(" (", 1)[1].rsplit("); delete it", 1)[0]


def test_ten_trillion_rows_are_refused_before_they_are_allocated(tmp_path):
    """A state array declaring 10^13 rows (numpy's _ArrayMemoryError): refused by its header,
    as is one that declares more bytes than its member holds."""
    path = save_experience(EXPERIENCE, tmp_path / "experience.npz")
    with_array(path, "state", {"descr": "<i4", "fortran_order": False, "shape": (10**13, 2)})
    assert refused(path) == ("its 'state' array has shape (10000000000000, 2); allowed: at "
                             "most 5,000,000 rows of at most 1024 numbers")
    with_array(path, "state", {"descr": "<i4", "fortran_order": False, "shape": (4000, 2)},
               b"\0" * 16)
    assert refused(path).startswith("its 'state' array declares 32,000 bytes of data, more "
                                    "than its ")


@pytest.mark.parametrize("header, message", [
    ({"descr": "|O", "fortran_order": False, "shape": (2,)},
     "its 'reward' array is 1-dimensional of object; allowed: 1-dimensional of kind 'f'"),
    ({"descr": [("a", "<f8")], "fortran_order": False, "shape": (2,)},
     "its 'reward' array is 1-dimensional of [('a', '<f8')]; allowed: 1-dimensional of kind "
     "'f'"),
    ({"descr": "<f8", "fortran_order": False, "shape": (2, 1)},
     "its 'reward' array is 2-dimensional of float64; allowed: 1-dimensional of kind 'f'"),
])
def test_an_array_of_another_kind_is_refused(tmp_path, header, message):
    path = save_experience(EXPERIENCE, tmp_path / "experience.npz")
    assert refused(with_array(path, "reward", header, b"\0" * 16)) == message


def test_rows_that_do_not_line_up_are_refused(tmp_path):
    path = save_experience(EXPERIENCE, tmp_path / "experience.npz")
    with_array(path, "count", {"descr": "<i8", "fortran_order": False, "shape": (1,)},
               b"\1" + b"\0" * 7)
    assert refused(path) == "its 'count' array has 1 rows, its 'layout' array 2"
    path = save_experience(EXPERIENCE, tmp_path / "experience.npz")
    with_array(path, "action", {"descr": "<i2", "fortran_order": False, "shape": (2,)},
               b"\0\0\x07\0")
    assert refused(path) == "its 'action' array indexes past its 2 names"


def test_a_missing_array_many_members_or_a_big_file(tmp_path, monkeypatch):
    path = tmp_path / "experience.npz"
    np.savez(path, layout_ids=np.array(["a"]))
    assert refused(path) == "no 'action_names' array"
    np.savez(path, **{f"a{i}": np.zeros(1) for i in range(19)})
    assert refused(path).startswith("its directory lists 19 members in ")
    big = tmp_path / "big.npz"
    with open(big, "wb") as file:
        file.truncate(3 * 1024**3)
    monkeypatch.setattr(record, "MAX_FILE_BYTES", 1024**2)  # read, not stat()-ed: kept small
    with pytest.raises(RunFolderError, match=r"big.npz: over 1,048,576 bytes; allowed: an "
                                             r"experience.npz that xar wrote of at most"):
        load_experience(big)


def test_no_experience_round_trips(tmp_path):
    """An empty experience (no rows of no numbers): numpy's reshape(-1, 0) refused it."""
    assert load_experience(save_experience({}, tmp_path / "experience.npz")) == {}
