"""A study's server killed (SIGKILL) under load and started again: every answer a participant
was told is stored is in the export, once, and nothing else is.

A short run of benchmarks/study_load.py (whose ``run_load`` this is): 8 simulated participants
for 6 s against ``xar serve`` in a subprocess, the server killed at 3 s and restarted on the
same port; a POST that failed is sent again, unchanged, until acknowledged.
"""

from __future__ import annotations

import pytest

from benchmarks.study_load import participants_for, run_load

from xar_pipeline.user_study.prepare import prepare_study

pytestmark = pytest.mark.slow  # starts and kills `xar serve`

CLIENTS, SECONDS, KILL_AT = 8, 6.0, 3.0


def test_a_killed_server_loses_nothing_and_stores_nothing_unacknowledged(tiny_run, tmp_path):
    study = prepare_study(tiny_run, tmp_path / "st",
                          participants=participants_for(tiny_run, CLIENTS, SECONDS))
    result = run_load(study, clients=CLIENTS, seconds=SECONDS, kill_at=KILL_AT,
                      work=tmp_path / "load")
    report = result.report()
    c = result.comparison
    assert (c.lost, c.duplicated, c.unacknowledged) == (0, 0, 0), report
    assert result.ok(), report  # and no wrong value, refusal, 5xx, abandoned POST ...
    assert result.pages == len(result.post_latency) > 0, report
    assert result.pages_after_kill > 0, report  # the restarted server took answers
    # the kill came while the clients were at work: requests were cut off, or sent again
    assert result.requests_in_flight_at_kill + result.post_retries + result.get_retries > 0, \
        report
    assert c.rows > 0 and result.ran_out == 0, report
