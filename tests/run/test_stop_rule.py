"""Training stops when the agent a study explains is good (issue 28, item 3): the sampling
policy on its training rooms, then a held-out check on rooms the evaluation never sees; and a
curriculum of easier MiniGrid envs trains first, its experience not kept."""

import dataclasses

import pytest

from tests.tiny_manifest import write_tiny
from xar_pipeline.errors import ManifestError
from xar_pipeline.run import load_manifest, parse_manifest, training
from xar_pipeline.run.registry import world_of

SEED, CHECK_SEED = 5, 6


def test_hold_back_splits_the_held_out_rooms_in_two_halves_by_seed():
    rooms = list(range(9))
    check, evaluate = training.hold_back(rooms, 1)
    assert len(check) == 4 and len(evaluate) == 5
    assert sorted(check + evaluate) == rooms and not set(check) & set(evaluate)
    assert training.hold_back(rooms, 1) == (check, evaluate)  # the same seed, the same split
    assert training.hold_back(rooms, 2) != (check, evaluate)
    assert training.hold_back([7], 1) == ([7], [7])  # one room serves both


@pytest.fixture
def tiny(tmp_path):
    manifest = load_manifest(write_tiny(tmp_path / "tiny.yaml"))
    world = world_of(manifest)
    train, held_out = world.split(manifest.seed)
    return manifest, world, train, held_out


def with_training(manifest, **changes):
    return dataclasses.replace(manifest, training=dataclasses.replace(manifest.training,
                                                                      **changes))


@pytest.mark.slow
def test_training_stops_at_the_first_check_that_passes_on_held_out_rooms(tiny, monkeypatch):
    manifest, world, train, check = tiny
    monkeypatch.setattr(training, "LEARNED_AT", 0.0)
    manifest = with_training(manifest, stop_at_success=0.0, stop_greedy_at=0.0,
                             total_timesteps=4096)
    _, _, log = training.train(world, manifest, train, check, SEED, CHECK_SEED)
    (only,) = log["checks"]  # nothing to reach: the first check passes
    # no greedy bar: the greedy policy is not checked (one that loops takes long)
    assert only["timesteps"] == 1024 and set(only["held_out"]) == {"success_rate"}


@pytest.mark.slow
def test_the_greedy_policy_must_pass_on_the_held_out_rooms_too(tiny, monkeypatch):
    manifest, world, train, check = tiny
    monkeypatch.setattr(training, "LEARNED_AT", 0.0)
    monkeypatch.setattr(training, "STALL_BELOW", 0.0)
    manifest = with_training(manifest, stop_at_success=0.0, stop_greedy_at=1.0,
                             total_timesteps=3072)
    _, _, log = training.train(world, manifest, train, check, SEED, CHECK_SEED)
    greedy = [c["held_out"]["greedy"] for c in log["checks"]]
    assert all(g < 1.0 for g in greedy[:-1])  # it went on past each check that failed
    assert greedy[-1] == 1.0 or log["timesteps"] == 3072  # and stopped at a pass, or the end


@pytest.mark.slow
def test_training_goes_on_while_the_held_out_check_fails(tiny, monkeypatch):
    manifest, world, train, check = tiny
    manifest = with_training(manifest, stop_at_success=0.0, total_timesteps=3072)
    monkeypatch.setattr(training, "LEARNED_AT", 1.01)  # no held-out success passes
    monkeypatch.setattr(training, "STALL_BELOW", 0.0)  # nor does it stall
    _, _, log = training.train(world, manifest, train, check, SEED, CHECK_SEED)
    assert [c["timesteps"] for c in log["checks"]] == [1024, 2048, 3072]
    # each passed on its training rooms, so each was checked on the held-out ones
    assert all(set(c["held_out"]) == {"success_rate"} for c in log["checks"])
    assert log["timesteps"] == 3072  # the budget, all of it


MINIGRID = {"name": "curriculum", "seed": 0,
            "env": {"id": "minigrid", "name": "MiniGrid-Empty-6x6-v0",
                    "curriculum": ["MiniGrid-Empty-5x5-v0"], "train_seeds": 4,
                    "held_out_seeds": 4},
            "training": {"total_timesteps": 2048, "n_envs": 2, "n_steps": 64,
                         "batch_size": 64, "check_every": 512, "check_episodes": 2,
                         "stop_at_success": 0.0, "stop_greedy_at": 0.0},
            "scenarios": [{"id": "s", "env_seed": 0}]}


@pytest.mark.slow
def test_a_curriculum_trains_its_envs_first_and_keeps_the_experience_of_the_last(monkeypatch):
    monkeypatch.setattr(training, "LEARNED_AT", 0.0)
    manifest = parse_manifest(MINIGRID)
    world = world_of(manifest)
    train, held_out = world.split(manifest.seed)
    _, experience, log = training.train(world, manifest, train, held_out, SEED, CHECK_SEED)
    # each stage passes at its first check: 512 steps in Empty-5x5, 512 more in Empty-6x6
    assert log["curriculum"] == [{"env": "MiniGrid-Empty-5x5-v0", "timesteps": 512,
                                  "passed": True}]
    assert [(c["timesteps"], c.get("stage")) for c in log["checks"]] == [
        (512, "MiniGrid-Empty-5x5-v0"), (1024, None)]
    # the experience is of the env's own rooms alone (the 5x5 rooms' ids are the same)
    assert sum(sum(counts.values()) for counts in experience.values()) == 1024 - 512
    again = training.train(world, manifest, train, held_out, SEED, CHECK_SEED)[2]
    assert again["checks"] == log["checks"]


@pytest.mark.slow
def test_a_curriculum_that_runs_out_of_budget_never_reaches_the_env(monkeypatch):
    monkeypatch.setattr(training, "STALL_BELOW", 0.0)
    # DoorKey-5x5, whose goal a new policy rarely reaches, at 1.0 of 20 episodes
    data = {**MINIGRID, "env": {**MINIGRID["env"], "curriculum": ["MiniGrid-DoorKey-5x5-v0"]},
            "training": {**MINIGRID["training"], "stop_at_success": 1.0,
                         "check_episodes": 20, "total_timesteps": 1024}}
    manifest = parse_manifest(data)
    world = world_of(manifest)
    train, held_out = world.split(manifest.seed)
    _, experience, log = training.train(world, manifest, train, held_out, SEED, CHECK_SEED)
    if log["curriculum"][0]["passed"]:
        pytest.fail("DoorKey-5x5 passed within 1,024 steps: raise the bar of this test")
    assert experience == {} and log["timesteps"] == 1024


@pytest.mark.parametrize("curriculum, message", [
    (["MiniGrid-NoSuch-v0"], "env.curriculum[0]: env.name: got 'MiniGrid-NoSuch-v0'"),
    (["xar/KeyDoor-v0"], "env.curriculum[0]: got 'xar/KeyDoor-v0', one of xar's own envs"),
    (["antigravity:MiniGrid-Empty-5x5-v0"], "env.curriculum[0]"),
    (["MiniGrid-Empty-5x5-v0"] * 9, "env.curriculum: got 9 envs; allowed: at most 8"),
])
def test_a_curriculum_of_envs_that_cannot_be_is_refused_in_one_line(curriculum, message):
    data = {**MINIGRID, "env": {**MINIGRID["env"], "curriculum": curriculum}}
    with pytest.raises(ManifestError) as error:
        parse_manifest(data)
    assert message in str(error.value) and "\n" not in str(error.value)


def test_a_curriculum_that_never_reached_the_env_is_said_so():
    passed = {"env": "MiniGrid-DoorKey-5x5-v0", "timesteps": 40_960, "passed": True}
    assert training.curriculum_stop({"timesteps": 81_920, "curriculum": [passed]}) is None
    assert training.curriculum_stop({"timesteps": 81_920}) is None
    assert training.curriculum_stop({"timesteps": 40_960, "curriculum": [passed]}) == (
        "the curriculum used the whole budget: the policy never trained in the env itself")
    failed = {**passed, "passed": False}
    assert training.curriculum_stop({"timesteps": 40_960, "curriculum": [failed]}) == (
        "the curriculum stopped at MiniGrid-DoorKey-5x5-v0, not learned within 40,960 steps: "
        "the policy never trained in the env itself")


def test_a_curriculum_with_a_policy_trained_elsewhere_is_refused(tmp_path):
    policy = tmp_path / "agent.zip"
    policy.write_bytes(b"PK")  # refused before the file is read
    data = {**MINIGRID, "policy": {"path": str(policy)}}
    with pytest.raises(ManifestError, match=r"env\.curriculum: a policy trained elsewhere"):
        parse_manifest(data)
