"""A training that stalls starts again from a derived seed (issue 28, item 1): the attempts
are logged, each seed derives from the run's, the experience is the kept attempt's, and the
same seed gives the same training."""

import dataclasses

import pytest

from tests.tiny_manifest import write_tiny
from xar_pipeline.run import load_manifest, training
from xar_pipeline.run.registry import world_of
from xar_pipeline.run.seeds import derive

pytestmark = pytest.mark.slow  # tiny PPO trainings, up to four of them

SEED, CHECK_SEED = 11, 12


@pytest.fixture
def tiny(tmp_path):
    manifest = load_manifest(write_tiny(tmp_path / "tiny.yaml"))
    # as many checks of 1,024 steps as the stall rule looks at
    manifest = dataclasses.replace(manifest, training=dataclasses.replace(
        manifest.training, total_timesteps=training.STALL_CHECKS * 1024, check_every=1024))
    world = world_of(manifest)
    train, held_out = world.split(manifest.seed)
    return manifest, world, train, held_out


def test_a_training_that_never_stalls_is_one_attempt(tiny, monkeypatch):
    manifest, world, layouts, check = tiny
    monkeypatch.setattr(training, "STALL_BELOW", 0.0)  # no success rate is below 0
    _, _, log = training.train(world, manifest, layouts, check, SEED, CHECK_SEED)
    assert log["attempts"] == [{"seed": SEED, "timesteps": log["timesteps"], "stalled": False}]
    assert [c["timesteps"] for c in log["checks"]] == [
        1024 * (i + 1) for i in range(training.STALL_CHECKS)]
    assert all(0 <= c["success_rate"] <= 1 for c in log["checks"])


def test_a_stalled_training_starts_again_from_derived_seeds(tiny, monkeypatch):
    manifest, world, layouts, check = tiny
    monkeypatch.setattr(training, "STALL_BELOW", 1.01)  # every check counts as a stall
    agent, experience, log = training.train(world, manifest, layouts, check, SEED, CHECK_SEED)
    seeds = [a["seed"] for a in log["attempts"]]
    assert seeds == [SEED, *(derive(SEED, i) for i in range(1, training.MAX_ATTEMPTS))]
    assert all(a["stalled"] for a in log["attempts"])
    # the experience is the last attempt's alone: as many transitions as its steps
    assert sum(sum(counts.values()) for counts in experience.values()) \
        == log["attempts"][-1]["timesteps"]
    again = training.train(world, manifest, layouts, check, SEED, CHECK_SEED)[2]
    assert again["attempts"] == log["attempts"] and again["checks"] == log["checks"]
