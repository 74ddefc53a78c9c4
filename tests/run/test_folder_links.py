"""A run folder someone else prepared (issue 27, rows 5, 11 and 13): links, hard links and
FIFOs where xar writes, and two runs into one folder. Nothing outside the folder changes, and
each refusal is one line naming the path."""

import os
import threading
from pathlib import Path
from types import SimpleNamespace

import pytest

from xar_pipeline._files import write_atomic, write_json
from xar_pipeline.errors import LinkError, RunFolderError
from xar_pipeline.run.folder import JOURNAL, MARKER, run_folder

FAKE = SimpleNamespace(name="t", env=SimpleNamespace(id="keydoor"))  # what the folder reads


@pytest.fixture
def outside(tmp_path):
    """A folder beside the run folder, with one file; its state is what must not change."""
    folder = tmp_path / "outside"
    folder.mkdir()
    (folder / "a_start.png").write_text("someone's picture")
    return folder


def state(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): p.read_text() for p in folder.rglob("*")
            if p.is_file()}


def a_run(out: Path, force: bool = False) -> None:
    """What a study does: a panel, a world model and results, all under the run folder."""
    with run_folder(out, FAKE, force) as folder:
        write_atomic(folder / "panels" / "a_start.png", lambda tmp: tmp.write_text("panel"))
        write_json(folder / "world_models" / "learned.json", {"nodes": 1})


def replaced_by_link(path: Path, target: Path) -> None:
    for inside in sorted(path.rglob("*"), reverse=True):
        inside.unlink() if inside.is_file() else inside.rmdir()
    path.rmdir()
    path.symlink_to(target, target_is_directory=True)


@pytest.mark.parametrize("force", [False, True])
@pytest.mark.parametrize("linked", ["panels", "world_models"])
def test_a_folder_xar_writes_that_is_a_link_out_is_refused(tmp_path, outside, linked, force):
    out = tmp_path / "run"
    a_run(out)
    replaced_by_link(out / linked, outside)
    before = state(outside)
    with pytest.raises(LinkError, match=f"{linked}: a link"):
        a_run(out, force)
    assert state(outside) == before


def test_a_link_at_a_files_own_name_is_replaced_not_written_through(tmp_path, outside):
    out = tmp_path / "run"
    a_run(out)
    (out / "panels" / "a_start.png").unlink()
    (out / "panels" / "a_start.png").symlink_to(outside / "a_start.png")
    a_run(out)
    assert state(outside) == {"a_start.png": "someone's picture"}
    assert not (out / "panels" / "a_start.png").is_symlink()


def test_a_file_where_xar_writes_a_folder_is_one_line(tmp_path):
    out = tmp_path / "run"
    a_run(out)
    replaced_by_link(out / "panels", out)
    (out / "panels").unlink()
    (out / "panels").write_text("not a folder")
    with pytest.raises(LinkError, match="panels: a file, where xar writes a folder"):
        a_run(out)


@pytest.mark.parametrize("link", ["symlink", "hardlink"])
def test_a_journal_linked_to_an_outside_file_is_refused_and_not_appended(tmp_path, outside,
                                                                         link):
    out = tmp_path / "run"
    a_run(out)  # a finished run: a marker, no journal
    target = outside / "a_start.png"
    (out / JOURNAL).symlink_to(target) if link == "symlink" else os.link(target, out / JOURNAL)
    with pytest.raises(RunFolderError, match=r"\.xar-run\.log: "):
        a_run(out)
    assert state(outside) == {"a_start.png": "someone's picture"}


def test_a_journal_that_is_a_fifo_is_refused_without_waiting(tmp_path):
    out = tmp_path / "run"
    a_run(out)
    os.mkfifo(out / JOURNAL)
    with pytest.raises(RunFolderError, match="a FIFO, not a file"):
        a_run(out)


def test_a_marker_linked_out_of_the_folder_is_not_read(tmp_path, outside):
    out = tmp_path / "run"
    out.mkdir()
    write_json(outside / "marker.json", {"files": ["../outside/a_start.png"]})
    (out / MARKER).symlink_to(outside / "marker.json")
    with pytest.raises(RunFolderError, match="leads out of"):
        a_run(out)


def test_a_deep_marker_is_one_line(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / MARKER).write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(RunFolderError, match="nested deeper than"):
        a_run(out)


def test_a_second_run_into_a_folder_in_use_is_refused(tmp_path):
    out = tmp_path / "run"
    started, finish, errors = threading.Event(), threading.Event(), []

    def first():
        with run_folder(out, FAKE):
            started.set()
            finish.wait(10)

    thread = threading.Thread(target=first)
    thread.start()
    started.wait(10)
    try:
        with pytest.raises(RunFolderError, match="another xar run is writing"):
            a_run(out)
    finally:
        finish.set()
        thread.join()
    a_run(out)  # free again once the first run ended
    assert not errors


def test_one_entry_is_said_in_the_singular(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(RunFolderError, match="holds 1 entry "):
        a_run(out)
