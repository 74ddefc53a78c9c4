"""The pet robot's manifests: what ``parse_manifest`` refuses. (Each field's one-line error
through ``xar validate``: test_run.py's test_bad_manifests_get_one_line.)"""

import pytest

from xar_pipeline.errors import ManifestError
from xar_pipeline.run import parse_manifest


@pytest.mark.parametrize("users, message", [
    ([{"name": "u" * 65, "favourite": ["shake"]}], r"users\[0\]\.name: got 'u+\.\.\. \(65 characters\)"),
    ([{"name": "Ann", "favourite": ["shake"]}, {"name": "ann", "favourite": ["turn"]}],
     r"users\[1\]\.name: got 'ann', which users\[0\]\.name already uses \('Ann'\)"),
])
def test_pet_robot_user_names_are_safe_file_names(users, message):
    with pytest.raises(ManifestError, match=message):
        parse_manifest({"name": "t", "env": {"id": "aibo_preferences"}, "users": users})


@pytest.mark.parametrize("name", ["CON", "nul", "Com1"])
def test_pet_robot_user_names_are_no_windows_device_names(name):
    users = [{"name": name, "favourite": ["shake", "turn"]}]
    with pytest.raises(ManifestError, match=rf"users\[0\]\.name: got '{name}', a name Windows "
                                            r"keeps for a device"):
        parse_manifest({"name": "t", "env": {"id": "aibo_preferences"}, "users": users})


@pytest.mark.parametrize("data, message", [
    # issue 27: every episode of every session keeps its length
    ({"env": {"id": "aibo_preferences", "session_minutes": 1e12}},
     r"env\.session_minutes: got 1e\+12, 3 sessions \(agent\.learning_sessions \+ 1\) of it make "
     r"3,000,000,000,000 minutes; allowed: at most 100,000 minutes in all \(every episode's "
     r"length is kept\)$"),
    ({"env": {"id": "aibo_preferences"}, "agent": {"learning_sessions": 10**9}},
     r"env\.session_minutes: got 120, 1,000,000,001 sessions"),
    ({"env": {"id": "aibo_survival", "max_steps": 10**9}},
     r"env\.max_steps: got 1000000000; allowed: from 1 to 100000 \(every step of an episode is "
     r"kept in memory\)$"),
    ({"env": {"id": "aibo_survival"}, "agent": {"eval_episodes": 10**9}},
     r"agent\.eval_episodes: got 1000000000; allowed: from 1 to 100000"),
])
def test_what_a_pet_robot_run_keeps_is_bounded(data, message):
    with pytest.raises(ManifestError, match=message):
        parse_manifest({"name": "t", **data})


def test_the_pet_robot_bounds_are_allowed():
    assert parse_manifest({"name": "t", "env": {"id": "aibo_preferences",
                                                "session_minutes": 100_000 / 3}})
    assert parse_manifest({"name": "t", "env": {"id": "aibo_survival", "max_steps": 100_000},
                           "agent": {"eval_episodes": 100_000}})
