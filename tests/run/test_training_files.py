"""A run folder's finished training read back within bounds (issue 27, rows 6 and 7): the
marker (training.json) read by read_json, the files it records checked for size before they
are hashed, the experience before the policy (it needs no torch). Hostile files are built
in tmp_path: sparse where they are "3 GB", a few bytes where they only declare much."""

import io
import json
import os
import time
import zipfile
from collections import Counter

import numpy as np
import pytest

from xar_pipeline.errors import RunFolderError
from xar_pipeline.run.training import (
    EXPERIENCE_FILE,
    MAX_MARKER_BYTES,
    POLICY_FILE,
    TRAINING_MARKER,
    file_sha256,
    load_finished_training,
)
from xar_pipeline.types import Transition
from xar_pipeline.world_model import save_experience

FINGERPRINT = "f" * 64


def marked(out, **changes) -> None:
    """A marker of FINGERPRINT in ``out`` recording the SHA-256 of the files there."""
    hashes = {name: file_sha256(out / name) for name in (POLICY_FILE, EXPERIENCE_FILE)}
    marker = {"fingerprint": FINGERPRINT, "sha256": hashes, "timesteps": 2048, "checks": [],
              "seconds": 1.0, "seconds_checking": 0.5, **changes}
    (out / TRAINING_MARKER).write_text(json.dumps(marker))


def refused(out) -> str:
    """load_finished_training's one-line refusal, in under a second, of the folder ``out``
    (no world: nothing may get as far as loading a policy)."""
    started = time.perf_counter()
    with pytest.raises(RunFolderError) as caught:
        load_finished_training(out, FINGERPRINT, world=None)
    assert time.perf_counter() - started < 1
    assert "\n" not in str(caught.value)
    return str(caught.value)


def test_a_3_gb_marker_is_refused_unread(tmp_path):
    """A sparse 3 GB training.json was read whole (MemoryError)."""
    with open(tmp_path / TRAINING_MARKER, "wb") as file:
        file.truncate(3 * 1024**3)
    assert refused(tmp_path) == (
        f"{tmp_path / TRAINING_MARKER}: over {MAX_MARKER_BYTES:,} bytes; allowed: a training "
        f"marker written by xar of at most {MAX_MARKER_BYTES:,} bytes; delete it to train again")


def test_a_deep_marker_a_fifo_a_folder_and_a_link_out_of_the_folder(tmp_path):
    marker = tmp_path / TRAINING_MARKER
    marker.write_text("[" * 50_000 + "]" * 50_000)
    assert refused(tmp_path) == (f"{marker}: nested deeper than 32; allowed: a training marker "
                                 "written by xar; delete it to train again")
    marker.unlink()
    os.mkfifo(marker)  # never waited on
    assert refused(tmp_path) == (f"{marker}: a FIFO, not a file; allowed: a training marker "
                                 "written by xar; delete it to train again")
    marker.unlink()
    marker.mkdir()  # was taken for no marker, and the unlink of it then failed
    assert refused(tmp_path) == (f"{marker}: a folder; allowed: a training marker written by "
                                 "xar; delete it to train again")
    marker.rmdir()
    (tmp_path / "elsewhere.json").write_text("{}")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / TRAINING_MARKER).symlink_to(tmp_path / "elsewhere.json")
    assert refused(tmp_path / "run").startswith(
        f"{tmp_path / 'run' / TRAINING_MARKER}: leads out of {tmp_path / 'run'} (a link)")


def test_an_experience_of_ten_trillion_rows_with_its_sha256_is_refused(tmp_path):
    """The marker records the crafted file's own SHA-256: its arrays' headers refuse it,
    before anything is allocated (numpy's _ArrayMemoryError) and before torch loads."""
    experience = {"a": Counter({Transition((1, 2), "go", (1, 3), 0.0, False): 1})}
    save_experience(experience, tmp_path / EXPERIENCE_FILE)
    npy = io.BytesIO()
    np.lib.format.write_array_header_1_0(npy, {"descr": "<i4", "fortran_order": False,
                                               "shape": (10**13, 2)})
    with zipfile.ZipFile(tmp_path / EXPERIENCE_FILE) as source:
        members = {info.filename: source.read(info) for info in source.infolist()}
    members["state.npy"] = npy.getvalue()
    with zipfile.ZipFile(tmp_path / EXPERIENCE_FILE, "w") as target:
        for name, content in members.items():
            target.writestr(name, content)
    (tmp_path / POLICY_FILE).write_bytes(b"not loaded: the experience is refused first")
    marked(tmp_path)
    assert refused(tmp_path) == (
        f"{tmp_path / EXPERIENCE_FILE}: cannot read the recorded experience (its 'state' array "
        "has shape (10000000000000, 2); allowed: at most 5,000,000 rows of at most 1024 "
        "numbers); delete it and the training marker beside it to train again")


def test_a_3_gb_policy_is_refused_before_it_is_hashed(tmp_path):
    save_experience({}, tmp_path / EXPERIENCE_FILE)
    (tmp_path / POLICY_FILE).write_bytes(b"")
    marked(tmp_path)
    with open(tmp_path / POLICY_FILE, "wb") as file:
        file.truncate(3 * 1024**3)
    assert refused(tmp_path) == (
        f"{tmp_path / POLICY_FILE}: over 536,870,912 bytes, more than xar saves; delete it and "
        f"{tmp_path / TRAINING_MARKER} to train again")


@pytest.mark.slow  # loads torch and SB3
def test_a_run_policy_zip_past_the_bounds_is_a_run_folder_error(tmp_path):
    """The run's own policy.zip goes through the policy zip's checks (16 names given twice:
    3.2 GB unpacked in 206 s before)."""
    from xar_pipeline.envs.keydoor import keydoor_spaces
    from xar_pipeline.run.training import load_policy

    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("data", "{}")
        archive.writestr("policy.pth", b"w")
        with pytest.warns(UserWarning, match="Duplicate name"):
            archive.writestr("policy.pth", b"w")
    (tmp_path / POLICY_FILE).write_bytes(buffer.getvalue())
    world = type("World", (), {"spaces": lambda self: keydoor_spaces(5, "symbolic")})()
    with pytest.raises(RunFolderError) as caught:
        load_policy(world, tmp_path / POLICY_FILE)
    assert str(caught.value) == (
        f"{tmp_path / POLICY_FILE}: cannot load the saved policy (it has two members named "
        "'policy.pth'; allowed: each name once); delete it and the training marker beside it "
        "to train again")
