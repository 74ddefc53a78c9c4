"""The grid world's manifest (issue 27): what an episode and an evaluation keep in memory is
bounded, and the bound said."""

import pytest

from xar_pipeline.errors import ManifestError
from xar_pipeline.run import load_manifest, parse_manifest

BASE = {"name": "t", "env": {"id": "gridworld"}}


@pytest.mark.parametrize("data, message", [
    ({**BASE, "env": {"id": "gridworld", "max_steps": 10**12}},
     r"env\.max_steps: got 1000000000000; allowed: from 1 to 100000 \(every step of an episode "
     r"is kept in memory\)$"),
    ({**BASE, "agent": {"eval_episodes": 10**9}},
     r"agent\.eval_episodes: got 1000000000; allowed: from 1 to 100000 \(an evaluation keeps "
     r"every episode's return, and PPO's a random generator each\)$"),
])
def test_what_a_run_keeps_is_bounded(data, message):
    with pytest.raises(ManifestError, match=message):
        parse_manifest(data)


def test_the_bounds_and_the_shipped_manifest_are_allowed():
    at_limits = {**BASE, "env": {"id": "gridworld", "max_steps": 100_000},
                 "agent": {"eval_episodes": 100_000}}
    assert parse_manifest(at_limits).env.max_steps == 100_000
    assert load_manifest("experiments/gridworld.yaml").env.max_steps == 100
