"""The MiniGrid study's manifest (issue 27): ``env.name`` is an id of gymnasium's registry,
checked as text before gymnasium sees it (its ``module:EnvId`` form imports the module), and
what the env's keyword arguments and seeds make a run allocate is bounded, the bound said."""

import sys

import pytest

from xar_pipeline.errors import ManifestError
from xar_pipeline.run import parse_manifest

BASE = {"name": "t", "env": {"id": "minigrid", "name": "MiniGrid-Empty-5x5-v0"},
        "scenarios": [{"id": "s1", "env_seed": 1}]}


def manifest(env=None, **sections):
    return {**BASE, "env": {**BASE["env"], **(env or {})}, **sections}


@pytest.fixture
def probe_module(tmp_path, monkeypatch):
    """A module on the path whose import writes a file: what `module:EnvId` would run."""
    flag = tmp_path / "imported"
    (tmp_path / "xar_probe_row1.py").write_text(f"open({str(flag)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield flag
    sys.modules.pop("xar_probe_row1", None)


@pytest.mark.parametrize("name", ["xar_probe_row1:MiniGrid-Empty-5x5-v0",
                                  "xar_probe_row1:CartPole-v1", "xar_probe_row1:"])
def test_a_module_part_is_refused_without_importing_the_module(probe_module, name):
    """Row 1: `antigravity:MiniGrid-DoorKey-5x5-v0` opened a browser during `xar validate`."""
    with pytest.raises(ManifestError, match=r"^m\.yaml: env\.name: got 'xar_probe_row1:.*'; "
                       r"allowed: a registered MiniGrid env id \(no module: part, which "
                       r"gymnasium would import\)"):
        parse_manifest(manifest(env={"name": name}), source="m.yaml")
    assert not probe_module.exists() and "xar_probe_row1" not in sys.modules


def test_the_issue_s_own_names_are_refused_naming_the_close_ids():
    for name in ("antigravity:MiniGrid-DoorKey-5x5-v0", "venv.__main__:MiniGrid-DoorKey-5x5-v0"):
        with pytest.raises(ManifestError, match=r"\(no module: part, which gymnasium would "
                           r"import\); close: MiniGrid-DoorKey-5x5-v0, "):
            parse_manifest(manifest(env={"name": name}))
    assert "antigravity" not in sys.modules and "venv.__main__" not in sys.modules


@pytest.mark.parametrize("name, message", [
    ("MiniGrid-Empty-5x5-v9", r"env\.name: got 'MiniGrid-Empty-5x5-v9'; allowed: a registered "
                              r"MiniGrid env id; close: MiniGrid-Empty-5x5-v0, "),
    ("Nothing-like-it", r"env\.name: got 'Nothing-like-it'; allowed: a registered MiniGrid env "
                        r"id, e\.g\. MiniGrid-DoorKey-8x8-v0$"),
    ("CartPole-v1", r"env\.name: got 'CartPole-v1', which is not a MiniGrid env"),
    ("xar/KeyDoor-v0", r"env\.name: got 'xar/KeyDoor-v0', one of xar's own envs"),
])
def test_names_outside_minigrid_s_registered_ids_are_one_line(name, message):
    with pytest.raises(ManifestError, match=message):
        parse_manifest(manifest(env={"name": name}))


def test_doorkey_16x16_with_its_own_max_steps_is_allowed():
    """MiniGrid's DoorKey-16x16 runs 2,560 steps: env.kwargs.max_steps may say so (the cap on
    integer keyword arguments was 64)."""
    found = parse_manifest(manifest(env={"name": "MiniGrid-DoorKey-16x16-v0",
                                         "kwargs": {"max_steps": 2560}}))
    assert found.env.kwargs == {"max_steps": 2560}
    assert parse_manifest(manifest(env={"kwargs": {"max_steps": 100_000}}))


@pytest.mark.parametrize("env, message", [
    ({"kwargs": {"max_steps": 100_001}},
     r"env\.kwargs\.max_steps: got 100001; allowed: an integer from 1 to 100000 \(every step of "
     r"an episode is kept in memory\)$"),
    ({"kwargs": {"max_steps": 0}}, r"env\.kwargs\.max_steps: got 0; allowed: an integer from 1"),
    ({"kwargs": {"max_steps": 2.5}}, r"env\.kwargs\.max_steps: got 2\.5; allowed: an integer"),
    ({"kwargs": {"size": 65}},
     r"env\.kwargs\.size: got 65; allowed: at most 64 \(MiniGrid's sizes and counts are small, "
     r"and its grid is made before it could be checked\)$"),
    # a 64 x 64 grid's layout signatures of a million seeds: 11.5 GiB
    ({"name": "MiniGrid-Empty-8x8-v0", "kwargs": {"size": 64}, "train_seeds": 1_000_000},
     r"env\.train_seeds: got 1,000,000: with held_out_seeds, 1,000,200 layouts of a 64 x 64 "
     r"grid, about 11\.5 GiB of layout signatures; allowed: at most 86,454 train seeds for "
     r"this grid \(1 GiB in all\)$"),
])
def test_what_the_env_would_allocate_is_bounded(env, message):
    with pytest.raises(ManifestError, match=message):
        parse_manifest(manifest(env=env))


def test_the_bounds_of_the_env_are_allowed():
    assert parse_manifest(manifest(env={"name": "MiniGrid-Empty-8x8-v0", "kwargs": {"size": 64},
                                        "train_seeds": 86_454}))
    assert parse_manifest(manifest(env={"train_seeds": 1_000_000}))  # the field's own bound


def test_the_rollout_buffer_is_counted_in_the_image_s_bytes():
    """MiniGrid's 7 x 7 x 3 image is uint8: 147 bytes, an int64 action, six float32."""
    assert parse_manifest(manifest(training={"n_envs": 256, "n_steps": 23_431}))
    with pytest.raises(ManifestError, match=r"training\.n_steps: got 23,432: n_envs 256 x "
                       r"n_steps = 5,998,592 transitions, 2 GiB in SB3's rollout buffer and the "
                       r"copy it trains on; allowed: at most 5,998,557 transitions \(2 GiB: 179 "
                       r"bytes each, for 147 inputs\)$"):
        parse_manifest(manifest(training={"n_envs": 256, "n_steps": 23_432}))
