"""The MiniGrid study (``env.id: minigrid``) end to end: an agent a separate script trained
(docs/train_elsewhere.py, plain stable-baselines3 on MiniGrid's own env, a tiny budget)
explained without training, from the CLI and from :func:`xar_pipeline.explain`; a tiny
training of its own; and every manifest mistake in one line."""

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import networkx as nx
import pytest
import yaml

from tests.cli import xar
from xar_pipeline import explain
from xar_pipeline.errors import ManifestError
from xar_pipeline.run import parse_manifest
from xar_pipeline.run.training import TRAINING_MARKER
from xar_pipeline.scenario.pipeline import marked, not_learned
from xar_pipeline.present.conditions import CONDITIONS

SCRIPT = Path(__file__).parents[3] / "docs" / "train_elsewhere.py"
ENV = "MiniGrid-Empty-Random-5x5-v0"
#: a small run: few seeds and episodes, no Monte Carlo check, a small SHAP background
SMALL = {"name": "mg-small", "seed": 0,
         "env": {"id": "minigrid", "name": ENV, "train_seeds": 50, "held_out_seeds": 10},
         "training": {"eval_episodes": 10},
         "world_model": {"min_transitions": 100, "max_exploration_episodes": 5},
         "importance": {"background": 4, "monte_carlo_rollouts": 0},
         "scenarios": [{"id": "s1", "env_seed": 3, "locations": {"A": [3, 3]},
                        # the user believes the goal is in the top-left corner
                        "user_model": {"true_room": {"object": "goal", "cell": [1, 1]},
                                       "queries": ["why not forward at (2,1) facing west?",
                                                   "why not forward at (1,2) facing north?"]}}]}


@pytest.fixture(scope="module")
def elsewhere(tmp_path_factory) -> Path:
    """A PPO zip trained by the separate script on MiniGrid's own env (a tiny budget)."""
    path = tmp_path_factory.mktemp("elsewhere") / "empty.zip"
    subprocess.run([sys.executable, str(SCRIPT), "--env", ENV, "--out", str(path),
                    "--timesteps", "2048", "--n-steps", "256", "--n-envs", "2",
                    "--eval-episodes", "1"], check=True, capture_output=True, timeout=120,
                   env={**os.environ, "OMP_NUM_THREADS": "1"})
    return path


@pytest.fixture(scope="module")
def explained(elsewhere, tmp_path_factory) -> Path:
    """``xar run`` of a manifest with ``policy:`` pointing at that zip."""
    folder = tmp_path_factory.mktemp("explained")
    manifest = folder / "m.yaml"
    manifest.write_text(yaml.safe_dump({**SMALL, "policy": {"path": str(elsewhere)}}))
    done = xar("run", manifest, "--out", folder / "run")
    assert done.returncode == 0, done.stderr
    return folder / "run"


@pytest.mark.slow
def test_an_agent_trained_elsewhere_is_explained_without_training(explained, elsewhere):
    results = json.loads((explained / "results.json").read_text())
    source = results["policy"]["source"]
    assert source["sha256"] == hashlib.sha256(elsewhere.read_bytes()).hexdigest()
    assert not (explained / TRAINING_MARKER).exists()
    assert results["timings"]["train"] < 30  # loaded, not trained
    assert 0 <= results["policy"]["success_rate"] <= 1
    assert results["policy"]["n_layouts"] == 10  # all held out: nothing trained, nothing checked
    assert results["policy"]["new_layouts"] is None  # which layouts it saw is not known


@pytest.mark.slow
def test_world_models_are_graphml_of_minigrid_states(explained):
    results = json.loads((explained / "results.json").read_text())
    # keyed by the room's layout id (the run-folder contract), env seed 3 here
    assert results["scenarios"][0]["layout_id"] == "seed-3"
    entry = results["world_models"]["seed-3"]
    ideal = nx.read_graphml(explained / entry["ideal"]["path"])
    # Empty-Random-5x5: 3 x 3 cells, the goal at (3, 3) in a corner: 8 cells x 4 directions,
    # and the goal reached from the west (facing east) or the north (facing south)
    assert entry["ideal"]["nodes"] == ideal.number_of_nodes() == 8 * 4 + 2
    assert entry["learned"]["nodes"] <= entry["ideal"]["nodes"]


@pytest.mark.slow
def test_scenes_conditions_panels_and_report(explained):
    results = json.loads((explained / "results.json").read_text())
    (scenario,) = results["scenarios"]
    assert scenario["scenes"], "a policy that reaches the goal from this room has a plan"
    assert scenario["scenes"][-1]["terminated"]
    for scene in scenario["scenes"]:
        assert all(c["feature"].startswith("view_") for c in scene["concept"]["changes"])
    assert set(scenario["conditions"]) == set(CONDITIONS)
    for name, condition in scenario["conditions"].items():
        assert condition["text"], name
        for panel in condition["panels"]:
            assert (explained / panel).stat().st_size > 0
    assert scenario["scenes"][-1]["concept"]["name"] == "reach the goal"
    assert "reach the goal at location A" in scenario["conditions"]["all"]["text"]
    report = (explained / "report.html").read_text()
    assert ENV in report and "Scenario s1" in report


@pytest.mark.slow
def test_the_users_map_is_estimated_and_the_conditions_compare_with_it(explained):
    results = json.loads((explained / "results.json").read_text())
    user = results["scenarios"][0]["user_model"]
    # the room, then the goal on each of the 7 other free cells (not the agent's)
    assert user["family"] == "one_object_elsewhere" and user["n_candidates"] == 8
    assert user["true"] == {"name": "goal", "cell": [1, 1]}
    # only with the goal at (1, 1) are both queries' steps optimal: the posterior finds it
    assert user["posterior"] == {"estimated": {"name": "goal", "cell": [1, 1]}, "correct": True}
    conditions = results["scenarios"][0]["conditions"]
    assert conditions["compwm"]["reason"] != "the scenario has no user model (no queries)"
    # wmimp's scene is the step onto the goal, which the user believes elsewhere: said and
    # crossed where the user believes it, the one difference between the two maps
    # (opened by what an agent that did not learn its task says first, where it did not)
    assert conditions["wmimp"]["text"] == marked("I am going to reach the goal at location A "
                                                 "because there is no goal at (1,1) now.",
                                                 not_learned(results["policy"]))
    assert conditions["wmimp"]["crossed"] == [[1, 1]]


@pytest.mark.slow
def test_explain_gives_the_typed_results_the_cli_writes(explained, elsewhere, tmp_path):
    run = explain(elsewhere, ENV, tmp_path / "api", env_seeds=[3], eval_episodes=10,
                  held_out_seeds=10, importance=SMALL["importance"],
                  world_model=SMALL["world_model"], log=lambda message: None)
    cli = json.loads((explained / "results.json").read_text())
    (scenario,) = run.scenarios
    assert scenario.to_dict() == run.results["scenarios"][0]
    # the same agent, room and settings as the CLI's run: the same plan and concepts
    assert [s["concept"] for s in run.results["scenarios"][0]["scenes"]] == \
        [s["concept"] for s in cli["scenarios"][0]["scenes"]]


@pytest.mark.slow
def test_a_tiny_training_of_its_own_is_reused_by_a_rerun(tmp_path):
    data = {**SMALL, "importance": None,
            "training": {"total_timesteps": 512, "n_steps": 64, "n_envs": 2, "batch_size": 64,
                         "check_every": 512, "check_episodes": 2, "eval_episodes": 4}}
    manifest = tmp_path / "m.yaml"
    manifest.write_text(yaml.safe_dump(data))
    first = xar("run", manifest, "--out", tmp_path / "run")
    assert first.returncode == 0, first.stderr
    marker = json.loads((tmp_path / "run" / TRAINING_MARKER).read_text())
    assert marker["timesteps"] >= 512
    new = json.loads((tmp_path / "run" / "results.json").read_text())["policy"]["new_layouts"]
    # Empty-Random-5x5 has 8 start cells x 4 directions; seeds 0-49 make 24 of them, and 4
    # of the 10 held-out seeds another
    assert new["n_layouts"] > 0 and 0 <= new["success_rate"] <= 1
    # Empty-Random-5x5 has one grid, so no held-out seed makes a new one
    assert new["new_grids"] == {"n_layouts": 0}
    again = xar("run", manifest, "--out", tmp_path / "run")
    assert again.returncode == 0 and "reusing the finished training" in again.stderr


MISTAKES = [
    ({"env": {**SMALL["env"], "name": "MiniGrid-NoSuch-v0"}}, "env.name: got 'MiniGrid-NoSuch-v0'"),
    ({"env": {**SMALL["env"], "name": "xar/KeyDoor-v0"}}, "env.name"),
    ({"env": {**SMALL["env"], "kwargs": {"sise": 5}}}, "env.kwargs"),
    ({"env": {**SMALL["env"], "name": "MiniGrid-DoorKey-5x5-v0", "kwargs": {"size": 5000}}},
     "env.kwargs.size: got 5000"),
    ({"env": {**SMALL["env"], "kwargs": {"size": [5]}}}, "env.kwargs.size"),
    ({"env": {**SMALL["env"], "name": "MiniGrid-Dynamic-Obstacles-5x5-v0"}},
     "is not deterministic"),
    ({"scenarios": []}, "scenarios: missing or empty"),
    ({"scenarios": [{"id": "s1", "env_seed": 3, "agent": [0, 0, 0]}]}, "scenarios[0].agent"),
    ({"scenarios": [{"id": "s1", "env_seed": 3}, {"id": "S1", "env_seed": 4}]},
     "scenarios[1].id"),
    ({"env": {**SMALL["env"], "name": "MiniGrid-DoorKey-5x5-v0"},
      "scenarios": [{"id": "s1", "env_seed": 0, "user_model": {
          "true_room": {"object": "yellow_key", "cell": [1, 1]},
          "queries": ["why not fly at (1,3) facing north?"]}}]},
     "scenarios[0].user_model.queries[0]"),
    ({"env": {**SMALL["env"], "name": "MiniGrid-DoorKey-5x5-v0"},
      "scenarios": [{"id": "s1", "env_seed": 0, "user_model": {
          "true_room": {"object": "red_ball", "cell": [1, 1]}}}]},
     "scenarios[0].user_model.true_room"),
]


@pytest.mark.parametrize("change, says", MISTAKES)
def test_a_manifest_mistake_is_one_line_naming_the_field(change, says):
    with pytest.raises(ManifestError) as error:
        parse_manifest({**SMALL, **change}, source="m.yaml")
    message = str(error.value)
    assert "\n" not in message and says in message, message


@pytest.mark.slow
def test_a_policy_that_does_not_fit_the_env_is_one_line(elsewhere, tmp_path):
    manifest = tmp_path / "m.yaml"
    manifest.write_text(yaml.safe_dump({
        **SMALL, "env": {**SMALL["env"], "name": "MiniGrid-DoorKey-5x5-v0"},
        "scenarios": [{"id": "s1", "env_seed": 0}], "policy": {"path": str(elsewhere)}}))
    assert xar("validate", manifest).returncode == 0  # both see MiniGrid's 7 x 7 image
    symbolic = tmp_path / "symbolic.zip"
    subprocess.run([sys.executable, str(SCRIPT), "--out", str(symbolic), "--size", "5",
                    "--timesteps", "64", "--n-steps", "64", "--n-envs", "1",
                    "--eval-episodes", "1"], check=True, capture_output=True, timeout=120,
                   env={**os.environ, "OMP_NUM_THREADS": "1"})
    manifest.write_text(yaml.safe_dump({**SMALL, "policy": {"path": str(symbolic)}}))
    done = xar("validate", manifest)
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert "policy.path" in done.stderr and "ImgObsWrapper" in done.stderr


def test_stepping_into_lava_is_no_success():
    """MiniGrid's lava ends an episode with reward 0: neither a success nor a plan's end."""
    import numpy as np

    from xar_pipeline.agents import EnvRollouts, evaluate_policy
    from xar_pipeline.agents.evaluate import plan
    from xar_pipeline.envs.minigrid_world import MiniGridLayout, MiniGridTask

    class Forward:  # LavaGapS7 seed 0: the agent at (1, 1) facing east, lava at (4, 1)
        def action_probs(self, observations):
            return np.tile(np.eye(7)[2], (len(observations), 1))

    layouts = [MiniGridLayout(0)]

    def make():
        return MiniGridTask("MiniGrid-LavaGapS7-v0", layouts)

    result = evaluate_policy(Forward(), lambda n: EnvRollouts([make() for _ in range(n)]),
                             layouts, 4, seed=0)
    assert result.success_rate == 0 and result.mean_return == 0
    assert plan(make, Forward(), (1, 1, 0, 0, 0), seed=0, tries=2) is None
