"""Hostile run folders (issue 27): a finished run with random links, hard links, FIFOs,
folders where files belong (and files where folders belong) and hostile JSON put into it,
then ``xar ask``, ``xar study``, ``xar serve`` and ``xar run`` against it. Two properties:
nothing outside the folder changes (an outside tree's hashes) or is served, and every
failure is one ``xar: error:`` line, in time. Hypothesis draws the damage; derandomized, so CI
sees the same folders every time."""

import contextlib
import hashlib
import io
import json
import os
import shutil
import tempfile
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tests.fuzz import time_limit
from tests.tiny_manifest import TINY, write_tiny
from xar_pipeline import cli

pytestmark = pytest.mark.slow  # a tiny training, then each command on each folder

SECRET = "the outside file's secret 7f3a"
QUESTION = TINY["scenarios"][0]["user_model"]["queries"][0]

#: where damage goes: files and folders of a run and of an ask session
FILES = ["results.json", "report.html", "xar-run.json", "training.json", "policy.zip",
         "experience.npz", ".xar-run.log", "panels/a_start.png", "world_models/learned.graphml",
         "ask/default/session.json", "ask/default/.lock"]
FOLDERS = ["panels", "world_models", "ask", "ask/default"]
#: JSON a stranger writes in a file xar reads back
HOSTILE_JSON = ["[" * 5000 + "]" * 5000, "[]", '{"files": "x"}', "null", "\"\\ud800\"",
                '{"scenarios": [{"id": "../../outside/x"}]}', "1e999999"]
HOSTILE_IDS = ["../../outside/owned", "/tmp/absolute", "=HYPERLINK(\"http://x\")", "CON",
               "a/../../b", "\x1b[2J"]


def tree_hashes(folder: Path) -> dict[str, str]:
    """Every entry under ``folder``: its kind and, for a file, its content's SHA-256."""
    found = {}
    for path in sorted(folder.rglob("*")):
        name = path.relative_to(folder).as_posix()
        found[name] = "link" if path.is_symlink() else "dir" if path.is_dir() else \
            hashlib.sha256(path.read_bytes()).hexdigest()
    return found


def outside_tree(root: Path) -> Path:
    outside = root / "outside"
    (outside / "folder").mkdir(parents=True)
    (outside / "secret.txt").write_text(SECRET)
    (outside / "folder" / "a_start.png").write_text(SECRET)
    return outside


def remove(path: Path) -> None:
    if path.is_symlink() or path.is_file() or path.is_fifo():
        path.unlink()
    elif path.is_dir():
        shutil.rmtree(path)


def damage(run: Path, outside: Path, target: str, kind: str, payload: str) -> None:
    """Put one kind of damage at ``run/target``."""
    path = run / target
    if kind == "id" or kind == "panel_path":
        results_file = run / "results.json"
        if results_file.is_symlink() or not results_file.is_file():
            return  # an earlier damage took it: nothing to edit (and a FIFO would block here)
        try:
            results = json.loads(results_file.read_text())
        except ValueError:  # an earlier damage wrote hostile JSON there
            return
        if not isinstance(results, dict) or not results.get("scenarios"):
            return
        scenario = results["scenarios"][0]
        if kind == "id":
            scenario["id"] = payload
        else:
            scenario["start_image"] = payload
        results_file.write_text(json.dumps(results))
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    remove(path)
    if kind == "link_file":
        path.symlink_to(outside / "secret.txt")
    elif kind == "link_folder":
        path.symlink_to(outside / "folder", target_is_directory=True)
    elif kind == "hardlink":
        os.link(outside / "secret.txt", path)
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    elif kind == "file":
        path.write_text("not a folder")
    else:  # json
        path.write_text(payload)


DAMAGE = st.one_of(
    st.tuples(st.sampled_from(FILES), st.sampled_from(["link_file", "hardlink", "fifo",
                                                        "folder"]), st.just("")),
    st.tuples(st.sampled_from(FOLDERS), st.sampled_from(["link_folder", "file"]), st.just("")),
    st.tuples(st.sampled_from(["results.json", "xar-run.json", "training.json",
                               "ask/default/session.json"]), st.just("json"),
              st.sampled_from(HOSTILE_JSON)),
    st.tuples(st.just("results.json"), st.sampled_from(["id", "panel_path"]),
              st.sampled_from(HOSTILE_IDS + ["/etc/hostname", "../outside/secret.txt"])),
)


#: how each command ended, over the examples ("run refused": 3); the test checks both happen
OUTCOMES: Counter[str] = Counter()


def xar(*args) -> tuple[int, str]:
    """``xar ARGS`` in this process, in time; its exit status and standard error."""
    err = io.StringIO()
    with time_limit(120), contextlib.redirect_stderr(err), \
            contextlib.redirect_stdout(io.StringIO()):
        status = cli.main([str(a) for a in args])
    OUTCOMES[f"{args[0]} {'done' if status == 0 else 'refused'}"] += 1
    return status, err.getvalue()


def assert_clean(status: int, err: str, command: str, logs: bool = False) -> None:
    """Success, or one ``xar: error:`` line (``xar run`` logs its stages before it)."""
    assert "Traceback" not in err and "internal error" not in err, (command, err)
    if status != 0:
        lines = err.strip().splitlines()
        assert status == 2 and lines[-1].startswith("xar: error: "), (command, err)
        assert logs or len(lines) == 1, (command, err)


def served(run: Path) -> list[str]:
    """What ``xar serve RUN`` answers to a visitor who tries every damaged name."""
    from fastapi.testclient import TestClient

    from xar_pipeline.ask.server import create_app

    try:
        app = create_app([run])
    except cli.XarError:
        return []
    client = TestClient(app)
    bodies = []
    for target in ["", "api/room", *(f"runs/{run.name}/{name}" for name in FILES + FOLDERS),
                   f"runs/{run.name}/panels/a_start.png/../../../outside/secret.txt"]:
        reply = client.get(f"/{target}")
        assert reply.status_code < 500, (target, reply.status_code, reply.text[:300])
        bodies.append(reply.text)
    return bodies


@settings(max_examples=24, deadline=None, derandomize=True, database=None,
          report_multiple_bugs=False)
@given(st.lists(DAMAGE, min_size=1, max_size=3))
# the reproductions, always tried (rows 2, 4 and 5), beside what hypothesis draws
@example([("panels", "link_folder", "")])
@example([("world_models", "link_folder", "")])
@example([("ask", "link_folder", "")])
@example([("ask/default/.lock", "link_file", "")])
@example([(".xar-run.log", "hardlink", "")])
@example([(".xar-run.log", "fifo", "")])
@example([("results.json", "panel_path", "../outside/secret.txt")])
@example([("results.json", "id", "../../outside/owned")])
def test_a_damaged_run_folder_changes_nothing_outside_and_fails_in_one_line(tiny_run, damages):
    with tempfile.TemporaryDirectory() as temp:
        root = Path(temp)
        outside = outside_tree(root)
        run = shutil.copytree(tiny_run, root / "run", symlinks=True)
        status, err = xar("ask", run, QUESTION)  # an ask session to damage
        assert status == 0, err
        OUTCOMES["ask done"] -= 1  # not a command on a damaged folder
        for target, kind, payload in damages:
            damage(run, outside, target, kind, payload)
        before = tree_hashes(outside)

        assert_clean(*xar("ask", run, QUESTION), "ask")
        assert_clean(*xar("study", run, "--out", root / "study", "--participants", "6"),
                     "study")
        assert not any(SECRET in body for body in served(run))
        manifest = write_tiny(root / "tiny.yaml")
        assert_clean(*xar("run", manifest, "--out", run), "run", logs=True)
        assert tree_hashes(outside) == before
        assert not any(SECRET in path.read_text(errors="replace")
                       for path in (root / "study").rglob("*") if path.is_file()
                       and not path.is_symlink())


def test_zz_the_damage_made_commands_both_succeed_and_refuse():
    """Not vacuous: over the examples, each command both finished and refused (a damage that
    xar repairs, one it must refuse). ``-s`` prints the counts."""
    print(dict(sorted(OUTCOMES.items())))
    for command in ("ask", "study", "run"):
        assert OUTCOMES[f"{command} done"] and OUTCOMES[f"{command} refused"], OUTCOMES
