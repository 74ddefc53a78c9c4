"""The CLI end to end, in a subprocess, on a tiny budget (as a user runs it)."""

import json

import pytest

from tests.cli import xar
from tests.tiny_manifest import write_tiny

pytestmark = pytest.mark.slow  # `xar run` of the tiny manifest, in subprocesses


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("run")
    manifest = write_tiny(folder / "tiny.yaml")
    done = xar("run", manifest, "--out", folder / "out")
    assert done.returncode == 0, done.stderr
    return manifest, folder / "out", done


def test_run_writes_the_run_folder(tiny_run):
    _, out, done = tiny_run
    results = json.loads((out / "results.json").read_text())
    for key in ("xar_version", "seed", "manifest", "timings", "policy", "world_models",
                "scenarios"):
        assert key in results
    assert set(results["policy"]) >= {"success_rate", "mean_return", "n_episodes"}
    assert set(results["timings"]) == {"train", "evaluate", "world_models", "user_model",
                                       "importance", "present", "evaluation"}
    user = results["scenarios"][0]["user_model"]
    assert user["true"] == {"size": 5, "keys": [[1, 1]], "door": [2, 1]}
    assert set(user) >= {"estimated", "true", "correct", "and_search"}
    scenes = results["scenarios"][0]["scenes"]
    assert scenes and scenes[0]["step"] == 1
    assert set(scenes[0]) >= {"step", "state", "action", "next_state", "concept", "importance",
                              "importance_policy", "importance_replan", "measure",
                              "best_reward", "important", "baseline_importance"}
    assert all(s["measure"] == "replan" and s["importance"] == s["importance_replan"]
               and s["important"] == (s["importance"] > 0.5 * s["best_reward"]) for s in scenes)
    assert scenes[-1]["next_state"][:2] == [3, 3]  # the plan ends at the goal
    (room,) = results["world_models"]
    wm = results["world_models"][room]
    assert wm["ideal"]["nodes"] == 45 and wm["learned"]["nodes"] <= 45
    assert wm["learned"]["transitions"] >= 600  # topped up by exploration where short
    for kind in ("learned", "ideal"):
        assert (out / wm[kind]["path"]).is_file()
    assert (out / "policy.zip").is_file()
    assert "held-out layouts" in done.stdout
    conditions = results["scenarios"][0]["conditions"]
    assert list(conditions) == ["wmimp", "imp", "compwm", "incompwm", "random", "all"]
    assert conditions["all"]["scenes"] == [s["step"] for s in scenes]
    for condition in conditions.values():
        assert set(condition) >= {"scenes", "text", "panels"}
        assert len(condition["panels"]) == len(condition["scenes"])
        assert all((out / p).is_file() for p in condition["panels"])
    observers = results["evaluation"]["observers"]
    assert list(observers) == ["exact", "bounded_k1"]
    by_condition = observers["exact"]["by_condition"]
    assert set(by_condition) == set(conditions)
    # The observers are asked which map the robot is in: its room, one of the family's three.
    # The closed form is 1 / (maps left) when the room is among them, else 0; where that is 0
    # or 1 every observer answers alike. No scene shown leaves all three maps; all the scenes
    # of the plan leave the room alone.
    for cell in observers["exact"]["by_scenario"]:
        left = cell["consistent"]
        assert cell["expected_accuracy"] == pytest.approx(1 / len(left) if room in left else 0)
        if cell["expected_accuracy"] in (0.0, 1.0):
            assert cell["accuracy"] == cell["expected_accuracy"]
        assert cell["dont_know"] == (0.0 if left else 1.0)
        assert by_condition[cell["condition"]]["accuracy"] == cell["accuracy"]  # one scenario
        if cell["scenes_shown"] == 0:
            assert len(left) == 3
        if cell["condition"] == "all":
            assert left == [room] and cell["accuracy"] == 1.0
    assert by_condition["all"]["scenes_shown"] == len(scenes)
    report = (out / "report.html").read_text()
    assert report.count("data:image/png;base64,") >= len(conditions["all"]["panels"])
    assert conditions["all"]["text"] in report.replace("&#x27;", "'")


def test_rerun_reuses_the_finished_training(tiny_run):
    manifest, out, _ = tiny_run
    before = json.loads((out / "results.json").read_text())
    policy_mtime = (out / "policy.zip").stat().st_mtime_ns
    again = xar("run", manifest, "--out", out)
    assert again.returncode == 0, again.stderr
    assert "reusing the finished training" in again.stderr
    assert (out / "policy.zip").stat().st_mtime_ns == policy_mtime
    after = json.loads((out / "results.json").read_text())
    assert {k: v for k, v in after.items() if k != "timings"} == {
        k: v for k, v in before.items() if k != "timings"}


def test_same_seed_gives_the_same_results(tiny_run, tmp_path):
    manifest, out, _ = tiny_run
    fresh = xar("run", manifest, "--out", tmp_path / "again")
    assert fresh.returncode == 0, fresh.stderr
    first = json.loads((out / "results.json").read_text())
    second = json.loads((tmp_path / "again" / "results.json").read_text())
    first.pop("timings"), second.pop("timings")
    assert first == second


def test_corrupt_run_folder_gets_a_clear_error(tiny_run, tmp_path):
    manifest, out, _ = tiny_run
    broken = tmp_path / "broken"
    broken.mkdir()
    for name in ("xar-run.json", "training.json", "experience.npz"):
        (broken / name).write_bytes((out / name).read_bytes())
    (broken / "policy.zip").write_bytes(b"garbage")
    done = xar("run", manifest, "--out", broken)
    assert done.returncode == 2
    assert "policy.zip: not the file training.json recorded" in done.stderr
    assert "Traceback" not in done.stderr


def test_out_that_is_a_file_is_a_clear_error(tmp_path):
    manifest = write_tiny(tmp_path / "m.yaml")
    (tmp_path / "taken").write_text("")
    done = xar("run", manifest, "--out", tmp_path / "taken")
    assert done.returncode == 2 and "exists and is not a folder" in done.stderr


def test_validate_accepts_a_good_manifest(tmp_path):
    done = xar("validate", write_tiny(tmp_path / "m.yaml"))
    assert done.returncode == 0 and "valid (keydoor experiment" in done.stdout


@pytest.mark.parametrize("overrides, message", [
    ({"env": {"size": 5, "observaton": "symbolic"}}, "env.observaton: unknown key"),
    ({"scenarios": [{"id": "a", "layout": {"keys": [[1, 1]], "door": [2, 2]}, "user_model": {
        "family": "door", "true_layout": {"keys": [[1, 1]], "door": [2, 1]},
        "queries": ["why not fly at (1,2) facing north?"]}}]},
     "scenarios[0].user_model.queries[0]: query action 'fly' does not exist"),
    ({"scenarios": [{"id": "a", "layout": {"keys": [[2, 1]], "door": [2, 2]}}]},
     "scenarios[0].layout.keys[0]: got [2, 1]"),
])
def test_bad_manifest_gets_one_clear_line(tmp_path, overrides, message):
    manifest = write_tiny(tmp_path / "m.yaml", **overrides)
    for command in ("validate", "run"):
        args = (command, manifest) if command == "validate" else (command, manifest, "--out",
                                                                   tmp_path / "out")
        done = xar(*args)
        assert done.returncode == 2
        assert message in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "out" / "results.json").exists()


def test_compare_lists_differences(tiny_run):
    _, out, _ = tiny_run
    results = json.loads((out / "results.json").read_text())
    wm = next(iter(results["world_models"].values()))
    done = xar("compare", out / wm["learned"]["path"], out / wm["ideal"]["path"])
    assert done.returncode == 0
    lines = done.stdout.splitlines()
    assert len(lines) == wm["n_differences"]
    assert f"{len(lines)} transitions differ" in done.stderr


def test_a_run_whose_agent_did_not_learn_says_so_everywhere(tiny_run):
    """The tiny budget's agent succeeds in 20 % of held-out rooms: results.json, the report's
    top, the CLI's last line and every sentence say it did not learn the task."""
    _, out, done = tiny_run
    results = json.loads((out / "results.json").read_text())
    policy = results["policy"]
    assert policy["learned"] is False and policy["learned_at"] == 0.95
    assert policy["success_rate"] < 0.95
    caveat = (f"I have not learned this task: I reach the goal in {policy['success_rate']:.0%} "
              "of the rooms I was not trained in")
    assert done.stdout.strip().splitlines()[-1].startswith(f"warning: {caveat}")
    report = (out / "report.html").read_text()
    assert report.index('<p class="banner">I have not learned this task') < report.index(
        "<table")
    sentences = [c["text"] for s in results["scenarios"] for c in s["conditions"].values()]
    assert sentences and all(text.startswith(caveat) for text in sentences)
