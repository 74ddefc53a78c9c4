"""A key/door run with ``policy:``: an agent a separate script trained (docs/train_elsewhere.py,
plain stable-baselines3, a tiny budget) explained without training one."""

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
import yaml
from stable_baselines3 import PPO

from tests.cli import xar
from tests.tiny_manifest import TINY
import xar_pipeline.envs  # noqa: F401  (registers xar/KeyDoor-v0)
from xar_pipeline.errors import ManifestError
from xar_pipeline.run import parse_manifest
from xar_pipeline.run.registry import world_of
from xar_pipeline.run.training import (
    POLICY_FILE,
    TRAINING_MARKER,
    external_agent,
    policy_record,
)

pytestmark = pytest.mark.slow  # trains with SB3, then `xar run`

SCRIPT = Path(__file__).parents[3] / "docs" / "train_elsewhere.py"
#: the tiny manifest, explaining instead of training; no Monte Carlo check and no observers,
#: so that the run takes a few seconds whatever the tiny policy's plan
EXPLAIN = {**{k: v for k, v in TINY.items() if k not in ("training", "evaluation")},
           "training": {"eval_episodes": 10},
           "importance": {"background": 4, "monte_carlo_rollouts": 0}}
#: a 7 x 7 room's scenario, for a policy trained on 5 x 5 rooms
ROOM_7 = [{"id": "s7", "layout": {"keys": [[1, 4]], "door": [3, 2], "agent": [1, 1, 0]}}]


@pytest.fixture(scope="module")
def elsewhere(tmp_path_factory):
    """PPO zips trained by plain SB3 on the tiny manifest's 5 x 5 rooms: by the separate
    script, and (in this process, faster) on their egocentric view."""
    folder = tmp_path_factory.mktemp("elsewhere")
    # One torch thread: the tiny net gains nothing from more, and they contend with the tests.
    subprocess.run([sys.executable, str(SCRIPT), "--out", str(folder / "ppo.zip"), "--size",
                    "5", "--timesteps", "256", "--n-steps", "256", "--n-envs", "1",
                    "--eval-episodes", "1"], check=True, capture_output=True, timeout=120,
                   env={**os.environ, "OMP_NUM_THREADS": "1"})
    model = PPO("MlpPolicy", gym.make("xar/KeyDoor-v0", size=5, observation="egocentric"),
                n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(64)
    model.save(folder / "ego.zip")
    return {"ppo": folder / "ppo.zip", "egocentric": folder / "ego.zip"}


def manifest_file(path: Path, policy, **overrides) -> Path:
    path.write_text(yaml.safe_dump({**EXPLAIN, "policy": policy, **overrides}))
    return path


@pytest.fixture(scope="module")
def explained(elsewhere, tmp_path_factory):
    folder = tmp_path_factory.mktemp("explained")
    manifest = manifest_file(folder / "m.yaml", {"path": str(elsewhere["ppo"])})
    done = xar("run", manifest, "--out", folder / "out")
    return done, folder / "out"


def test_a_run_explains_the_agent_without_training(elsewhere, explained):
    done, out = explained
    assert done.returncode == 0, done.stderr
    assert "nothing is trained" in done.stderr and "train PPO" not in done.stderr
    results = json.loads((out / "results.json").read_text())
    assert results["scenarios"][0]["scenes"], "the agent's plan is explained, scene by scene"
    assert set(results["scenarios"][0]["conditions"]) >= {"wmimp", "imp", "all"}
    assert results["manifest"]["policy"] == {"path": str(elsewhere["ppo"]), "algorithm": "ppo"}
    assert "checks" not in results["policy"]  # no training: where the policy came from instead
    assert results["policy"]["source"] == {
        "path": str(elsewhere["ppo"]), "algorithm": "ppo",
        "sha256": hashlib.sha256(elsewhere["ppo"].read_bytes()).hexdigest()}
    # the run folder keeps the very file it explained, and no marker of a training
    assert (out / POLICY_FILE).read_bytes() == elsewhere["ppo"].read_bytes()
    assert not (out / TRAINING_MARKER).exists() and not (out / "experience.npz").exists()
    # the learned world model comes from exploring the scenario room with the policy
    learned = next(iter(results["world_models"].values()))["learned"]
    assert learned["transitions"] > 0 and learned["exploration_episodes"] > 0


def test_the_training_log_says_where_the_policy_came_from(elsewhere, tmp_path):
    """What results.json's policy entry records (policy_record): path, SHA-256 and algorithm
    instead of training checks; a marker of an earlier training in the folder goes."""
    manifest = parse_manifest({**EXPLAIN, "policy": {"path": str(elsewhere["ppo"])}})
    (tmp_path / TRAINING_MARKER).write_text("{}")
    agent, experience, log = external_agent(world_of(manifest), manifest, tmp_path,
                                            lambda _: None)
    assert experience == {} and agent.n_actions == 5
    assert not (tmp_path / TRAINING_MARKER).exists()
    record = policy_record(log)
    assert record == {"timesteps": 256, "path": POLICY_FILE, "source": {
        "path": str(elsewhere["ppo"]), "algorithm": "ppo",
        "sha256": hashlib.sha256(elsewhere["ppo"].read_bytes()).hexdigest()}}
    assert policy_record({"timesteps": 9, "checks": []}) == {"timesteps": 9, "checks": [],
                                                            "attempts": [],
                                                            "path": POLICY_FILE}


def one_line_error(done, *words):
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert lines[0].startswith("xar: error: ")
    for word in words:
        assert word in lines[0]


@pytest.mark.parametrize("case", ["size", "egocentric"])
def test_a_policy_for_another_env_is_one_line(elsewhere, tmp_path, case):
    """Trained on 5 x 5 rooms, run on 7 x 7 ones; trained on the egocentric view, run on the
    symbolic one: exit 2, one line naming the file, what it expects and what the env gives."""
    if case == "size":
        policy, overrides = elsewhere["ppo"], {"env": {"size": 7}, "scenarios": ROOM_7}
        expects, gives = "Box(0..4, shape (9,), float32)", "Box(0..6, shape (9,), float32)"
    else:
        policy, overrides = elsewhere["egocentric"], {}
        # SB3 trains on images channels first (VecTransposeImage), and saves that space
        expects, gives = "Box(0..255, shape (3, 7, 7), uint8)", "Box(0..4, shape (9,), float32)"
    manifest = manifest_file(tmp_path / "m.yaml", {"path": str(policy)}, **overrides)
    done = xar("run", manifest, "--out", tmp_path / "out")
    one_line_error(done, str(policy), f"expects observations {expects}", f"gives {gives}",
                   "train it on gymnasium.make('xar/KeyDoor-v0'")
    assert not (tmp_path / "out" / "results.json").exists()


def test_validate_checks_the_policy_file(elsewhere, tmp_path):
    missing = manifest_file(tmp_path / "a.yaml", {"path": str(tmp_path / "none.zip")})
    one_line_error(xar("validate", missing), "none.zip", "no such file", "current directory")
    (tmp_path / "not.zip").write_text("hello")
    garbage = manifest_file(tmp_path / "b.yaml", {"path": str(tmp_path / "not.zip")})
    one_line_error(xar("validate", garbage), "not.zip", "not a zip file", "model.save")
    named = manifest_file(tmp_path / "c.yaml", {"path": str(elsewhere["ppo"]), "algorithm": "dqn"})
    one_line_error(xar("validate", named), "PPO's, not DQN's", "set policy.algorithm: ppo")
    done = xar("validate", manifest_file(tmp_path / "d.yaml", {"path": str(elsewhere["ppo"])}))
    assert done.returncode == 0, done.stderr


def test_training_settings_beside_a_policy_are_refused(elsewhere):
    with pytest.raises(ManifestError, match="training: total_timesteps given beside policy"):
        parse_manifest({**EXPLAIN, "policy": {"path": str(elsewhere["ppo"])},
                        "training": {"total_timesteps": 10}})


def test_validate_with_a_policy_loads_no_heavy_library(elsewhere, tmp_path):
    manifest = manifest_file(tmp_path / "m.yaml", {"path": str(elsewhere["ppo"])})
    code = (f"import sys; from xar_pipeline.run import load_manifest; load_manifest({str(manifest)!r}); "
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'torch', 'stable_baselines3'}))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True).stdout.strip()
    assert loaded == "[]"
