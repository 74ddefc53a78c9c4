"""The run folder is xar's (issue 14, rows 8 and 10-13): its marker, --force, temporary and
stale files, and the training's SHA-256. One tiny training, run with --force into a folder
that holds someone else's files, serves every test; each test works on a copy of it."""

import json
import shutil
import subprocess
import sys
from types import SimpleNamespace

import pytest

from tests.cli import xar
from tests.tiny_manifest import TINY, write_tiny
from xar_pipeline._files import temp_target, write_json
from xar_pipeline.cli import main
from xar_pipeline.errors import RunFolderError
from xar_pipeline.run import load_manifest, run_experiment
from xar_pipeline.run.folder import MARKER, run_folder

#: files xar did not write, one of them named like a temporary file of notes.txt
FOREIGN = {"notes.txt": "mine", "panels/old.png": "not xar's", ".notes.0123456789ab.txt": "x"}
FAKE = SimpleNamespace(name="t", env=SimpleNamespace(id="keydoor"))  # what the folder reads


def files_under(folder):
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


def last_line(done):
    return done.stderr.strip().splitlines()[-1]


@pytest.fixture(scope="module")
def forced(tmp_path_factory):
    """A folder of someone else's files: refused, then a tiny run into it with --force."""
    root = tmp_path_factory.mktemp("forced")
    manifest, out = write_tiny(root / "tiny.yaml"), root / "out"
    for name, text in FOREIGN.items():
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_text(text)
    refused = xar("run", manifest, "--out", out)
    files_after_refusal = files_under(out)
    done = xar("run", manifest, "--out", out, "--force")
    assert done.returncode == 0, done.stderr
    return SimpleNamespace(manifest=manifest, out=out, refused=refused, done=done,
                           files_after_refusal=files_after_refusal)


@pytest.fixture
def run_copy(forced, tmp_path):
    """A copy of the finished run folder, to change and run again."""
    return shutil.copytree(forced.out, tmp_path / "out")


@pytest.mark.slow
def test_a_folder_that_is_not_an_xar_run_is_refused_and_force_uses_it(forced):
    refused = forced.refused
    assert refused.returncode == 2 and len(refused.stderr.strip().splitlines()) == 1
    error = last_line(refused)
    assert error.startswith(f"xar: error: {forced.out}: ")
    assert "not an xar run folder" in error and "--force" in error
    assert forced.files_after_refusal == set(FOREIGN)  # refused before anything was written
    # With --force: the run, its marker, and the files it did not write left alone.
    assert (forced.out / "results.json").is_file()
    assert json.loads((forced.out / MARKER).read_text())["manifest"] == "tiny"
    for name, text in FOREIGN.items():
        assert (forced.out / name).read_text() == text


@pytest.mark.slow
def test_a_changed_manifest_leaves_no_file_of_the_old_one(run_copy, tmp_path):
    """Rerun with the scenario renamed: the training is reused, the old scenario's panels go,
    the temporary files of a killed write go, files xar did not write stay."""
    temp = [run_copy / ".policy.0123456789ab.zip", run_copy / "panels/a/.all_1.abcdef012345.png"]
    for path in temp:
        path.write_bytes(b"")
    policy_mtime = (run_copy / "policy.zip").stat().st_mtime_ns
    renamed = {**TINY["scenarios"][0], "id": "b"}
    done = xar("run", write_tiny(tmp_path / "b.yaml", scenarios=[renamed]), "--out", run_copy)
    assert done.returncode == 0, done.stderr
    assert "reusing the finished training" in done.stderr
    assert (run_copy / "policy.zip").stat().st_mtime_ns == policy_mtime  # reused, kept
    assert not (run_copy / "panels/a").exists() and not (run_copy / "panels/a_start.png").exists()
    assert not any(path.exists() for path in temp)
    marker = json.loads((run_copy / MARKER).read_text())
    assert files_under(run_copy) == set(marker["files"]) | set(FOREIGN) | {MARKER}
    results = json.loads((run_copy / "results.json").read_text())
    assert all((run_copy / p).is_file() for p in results["scenarios"][0]["conditions"]["all"]
               ["panels"])


@pytest.mark.slow
def test_a_policy_copied_from_another_run_is_refused_by_name(run_copy, tmp_path):
    from xar_pipeline.agents import PPOAgent
    from xar_pipeline.envs.keydoor import all_layouts
    from xar_pipeline.envs.keydoor_vec import KeyDoorVecEnv

    manifest = load_manifest(write_tiny(tmp_path / "seed4.yaml", seed=4))
    env = KeyDoorVecEnv(all_layouts(5), manifest.training.n_envs)
    PPOAgent.create(env, manifest.training, 4).save(run_copy / "policy.zip")  # another seed's
    done = xar("run", write_tiny(tmp_path / "tiny.yaml"), "--out", run_copy)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert last_line(done).startswith(f"xar: error: {run_copy / 'policy.zip'}: not the file "
                                      "training.json recorded")
    assert "delete" in last_line(done) and "to train again" in last_line(done)


def _truncate_policy(out):
    data = (out / "policy.zip").read_bytes()
    (out / "policy.zip").write_bytes(data[:len(data) // 2])


def _empty_experience(out):
    (out / "experience.npz").write_bytes(b"")


def _marker_without(key):
    def damage(out):
        marker = json.loads((out / "training.json").read_text())
        del marker[key]
        (out / "training.json").write_text(json.dumps(marker))
    return damage


def _marker_a_list(out):
    (out / "training.json").write_text("[1, 2]")


@pytest.mark.parametrize("damage, named", [
    (_truncate_policy, "policy.zip: not the file training.json recorded"),
    (_empty_experience, "experience.npz: not the file training.json recorded"),
    (_marker_without("checks"), "training.json: not a training marker written by xar"),
    (_marker_without("sha256"), "training.json: not a training marker written by xar"),
    (_marker_a_list, "training.json: not a training marker written by xar"),
])
@pytest.mark.slow
def test_a_damaged_training_is_one_clear_line(run_copy, damage, named, capsys):
    """The CLI in process (a subprocess per case costs seconds of imports): an exception
    other than its clean exit would fail the test."""
    damage(run_copy)
    manifest = write_tiny(run_copy.parent / "tiny.yaml")
    assert main(["run", str(manifest), "--out", str(run_copy)]) == 2
    error = capsys.readouterr().err.strip().splitlines()[-1]
    assert error.startswith("xar: error: ") and named in error


@pytest.mark.slow
def test_a_retrain_killed_after_the_new_policy_leaves_no_old_results(run_copy, tmp_path,
                                                                      monkeypatch):
    """Another budget trains again; killed once the new policy is written, the folder must not
    show the old results and report beside it."""
    import xar_pipeline.run.training as training

    class Killed(BaseException):
        pass

    def killed(*_):
        raise Killed

    old_policy = (run_copy / "policy.zip").read_bytes()
    monkeypatch.setattr(training, "save_experience", killed)  # the write after the policy's
    longer = {**TINY["training"], "total_timesteps": 3072}
    manifest = load_manifest(write_tiny(tmp_path / "longer.yaml", training=longer))
    with pytest.raises(Killed):
        run_experiment(manifest, run_copy, log=lambda m: None)
    assert (run_copy / "policy.zip").read_bytes() != old_policy
    for name in ("results.json", "report.html", "training.json"):
        assert not (run_copy / name).exists()


# -- the folder's rules, in process --------------------------------------------------------------

KILLED_WRITE = """
import os, sys
from pathlib import Path
from types import SimpleNamespace
from xar_pipeline._files import write_atomic
from xar_pipeline.run.folder import run_folder

out = Path(sys.argv[1])
with run_folder(out, SimpleNamespace(name="t", env=SimpleNamespace(id="keydoor"))):
    write_atomic(out / "panels" / "a" / "x.png", lambda tmp: (tmp.write_bytes(b"half"),
                                                             os._exit(9)))
"""


@pytest.mark.slow
def test_temp_files_of_a_killed_write_are_removed_when_the_next_run_starts(tmp_path):
    out = tmp_path / "out"
    killed = subprocess.run([sys.executable, "-c", KILLED_WRITE, out], capture_output=True)
    assert killed.returncode == 9
    (left,) = (out / "panels" / "a").iterdir()
    assert temp_target(left.name) == "x.png"  # the one pattern: the name it creates
    (out / ".notes.0123456789ab.txt").write_text("named like one, of no file xar wrote")
    with run_folder(out, FAKE):
        assert not left.exists()
        assert (out / ".notes.0123456789ab.txt").exists()


def test_a_marker_never_removes_outside_the_folder(tmp_path):
    outside, elsewhere = tmp_path / "outside.txt", tmp_path / "elsewhere"
    outside.write_text("keep")
    elsewhere.mkdir()
    (elsewhere / "x.txt").write_text("keep")
    out = tmp_path / "out"
    with run_folder(out, FAKE):
        (out / "link").symlink_to(elsewhere)
    write_json(out / MARKER, {"files": ["../outside.txt", str(outside), "link/x.txt", "gone"]})
    with run_folder(out, FAKE):
        pass
    assert outside.read_text() == "keep" and (elsewhere / "x.txt").read_text() == "keep"


def test_a_marker_that_is_not_xars_is_a_clear_error(tmp_path):
    (tmp_path / MARKER).write_text("{not json")
    with pytest.raises(RunFolderError, match=f"{MARKER}: not a run-folder marker xar wrote"):
        with run_folder(tmp_path, FAKE):
            pass


def test_a_failed_run_removes_nothing(tmp_path):
    out = tmp_path / "out"
    with run_folder(out, FAKE):
        write_json(out / "panels" / "old.json", {})
    with pytest.raises(RuntimeError):
        with run_folder(out, FAKE):
            raise RuntimeError("a stage failed")
    assert (out / "panels" / "old.json").is_file()  # only a finished run removes stale files
    with run_folder(out, FAKE):
        pass
    assert not (out / "panels").exists()


@pytest.mark.slow
def test_an_older_marker_without_hashes_reads_as_another_training(run_copy):
    """A marker of an older xar (no SHA-256, another fingerprint format): train again."""
    from xar_pipeline.run.training import TRAINING_MARKER, load_finished_training

    marker = json.loads((run_copy / TRAINING_MARKER).read_text())
    old = {k: v for k, v in marker.items() if k != "sha256"} | {"fingerprint": "0" * 64}
    (run_copy / TRAINING_MARKER).write_text(json.dumps(old))
    manifest = load_manifest(write_tiny(run_copy.parent / "tiny.yaml"))
    assert load_finished_training(run_copy, marker["fingerprint"], manifest) is None


@pytest.mark.parametrize("cut", [0, 10, 1000, -10])
@pytest.mark.slow
def test_a_cut_policy_or_experience_is_a_run_folder_error(forced, tmp_path, cut):
    from xar_pipeline.agents.ppo import PPOAgent
    from xar_pipeline.envs.keydoor import keydoor_spaces
    from xar_pipeline.world_model import load_experience

    for name in ("policy.zip", "experience.npz"):
        data = (forced.out / name).read_bytes()
        (tmp_path / name).write_bytes(data[:cut])
    with pytest.raises(RunFolderError, match="policy.zip: cannot load the saved policy"):
        PPOAgent.load(tmp_path / "policy.zip", *keydoor_spaces(5, "symbolic"))
    with pytest.raises(RunFolderError, match="experience.npz: cannot read"):
        load_experience(tmp_path / "experience.npz")
