"""A sweep that cannot go on says so in one line, soon (issue 27, rows 9 and 10): an
``--address`` where nothing answers (it waited without end), a sweep folder's plan or
summary past the bounds or not xar's, a run's figure that is not a number. None of these
starts Ray."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from xar_pipeline import __version__
from xar_pipeline.sweep import run, tasks
from xar_pipeline.sweep.aggregate import run_metrics
from xar_pipeline.sweep.plan import SweepError, plan_sweep
from xar_pipeline.sweep.run import PLAN_FILE, aggregate_folder
from xar_pipeline.sweep.tasks import ClusterError, check_reachable, run_tasks

from tests.tiny_manifest import write_tiny


def closed_port() -> int:
    """A port of this machine where nothing listens (bound, then let go)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def xar(cwd: Path, *args) -> tuple[subprocess.CompletedProcess, float, bool]:
    """``xar ARGS`` as a user runs it: what it printed, its seconds, and whether it imported
    Ray by the time it exited."""
    flag = cwd / "ray-imported"
    code = ("import atexit, runpy, sys\n"
            f"atexit.register(lambda: open({str(flag)!r}, 'w').write(str('ray' in sys.modules)))\n"
            f"sys.argv = ['xar', *{[str(a) for a in args]!r}]\n"
            "runpy.run_module('xar_pipeline.cli', run_name='__main__')\n")
    started = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, cwd=cwd)
    return done, time.perf_counter() - started, flag.read_text() == "True"


def one_line(done: subprocess.CompletedProcess) -> str:
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("xar: error: "), done.stderr
    return lines[0].removeprefix("xar: error: ")


# --- --address -------------------------------------------------------------------------------

@pytest.mark.slow  # a subprocess of xar (2 s)
def test_a_sweep_to_an_address_where_nothing_listens_is_one_line_at_once(tmp_path):
    """``xar sweep tiny.yaml --seeds 0 --address 127.0.0.1:PORT``, nothing listening there:
    still waiting after 420 s before; now refused before Ray is imported."""
    port = closed_port()
    tiny = write_tiny(tmp_path / "tiny.yaml")
    done, seconds, ray_imported = xar(tmp_path, "sweep", tiny, "--seeds", "0", "--address",
                                      f"127.0.0.1:{port}", "--out", tmp_path / "out")
    assert one_line(done) == (
        f"--address '127.0.0.1:{port}': nothing answers at 127.0.0.1:{port} within 10 s "
        "(Connection refused); start a cluster there with ray start --head, or leave "
        "--address out for a local Ray")
    assert seconds < 30 and not ray_imported


def test_a_host_that_does_not_answer_is_given_up_on(monkeypatch):
    """A listening socket whose queue is full drops the next connection's SYN: the host
    does not answer, as a firewalled or vanished one does not. Given up after the limit."""
    monkeypatch.setattr(tasks, "CONNECT_SECONDS", 0.5)
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(0)
        port = server.getsockname()[1]
        queued = []
        try:
            for _ in range(4):  # fill the queue, never accepted; each connects, or times out
                client = socket.socket()
                client.settimeout(0.5)
                queued.append(client)
                try:
                    client.connect(("127.0.0.1", port))
                except OSError:
                    break
            started = time.perf_counter()
            with pytest.raises(ClusterError) as caught:
                check_reachable(f"127.0.0.1:{port}")
            assert time.perf_counter() - started < 2
        finally:
            for client in queued:
                client.close()
    # "(timed out)" where the kernel drops the SYN, as Linux does by default
    assert str(caught.value).startswith(f"--address '127.0.0.1:{port}': nothing answers at "
                                        f"127.0.0.1:{port} within 0.5 s (")


@pytest.mark.parametrize("address, message", [
    ("ray://127.0.0.1", "nothing answers at 127.0.0.1:10001 within"),
    ("[::1]:{port}", "nothing answers at ::1:{port} within"),
    ("127.0.0.1", "--address '127.0.0.1': allowed: auto, HOST:PORT or ray://HOST[:PORT]"),
    ("127.0.0.1:99999", "--address '127.0.0.1:99999': allowed: auto, HOST:PORT or"),
    ("ray://:80", "--address 'ray://:80': allowed: auto"),
    ("no-such-host.invalid:6379", "nothing answers at no-such-host.invalid:6379 within"),
])
def test_addresses_are_read_and_reached_before_ray(address, message):
    port = closed_port()
    with pytest.raises(ClusterError) as caught:
        run_tasks(print, [1], address=address.format(port=port))
    assert message.format(port=port) in str(caught.value)
    assert "\n" not in str(caught.value)
    assert "ray" not in sys.modules or not sys.modules["ray"].is_initialized()


# --- the sweep folder's files ----------------------------------------------------------------

@pytest.fixture
def swept(tmp_path):
    """A sweep folder of one finished run (the tiny manifest, seed 0) and its plan."""
    jobs = plan_sweep(write_tiny(tmp_path / "tiny.yaml"), [0], [], tmp_path / "out")
    out = tmp_path / "out"
    jobs[0].folder.mkdir(parents=True)
    (jobs[0].folder / "results.json").write_text(json.dumps(
        {"manifest": jobs[0].manifest, "xar_version": __version__,
         "policy": {"success_rate": 0.5}}))
    (out / PLAN_FILE).write_text(json.dumps({"jobs": [
        {"name": "seed-0", "seed": 0, "setting": [], "manifest": jobs[0].manifest}]}))
    return out, jobs[0]


def refused(out: Path) -> str:
    started = time.perf_counter()
    with pytest.raises(SweepError) as caught:
        aggregate_folder(out)
    assert time.perf_counter() - started < 1 and "\n" not in str(caught.value)
    return str(caught.value)


def test_a_deep_plan_a_big_plan_and_a_run_outside_the_folder(swept, monkeypatch):
    out, _ = swept
    monkeypatch.setattr(run, "MAX_PLAN_BYTES", 1024**2)  # read, not stat()-ed: kept small
    plan = out / PLAN_FILE
    plan.write_text('{"jobs": ' + "[" * 100_000 + "]" * 100_000 + "}")
    assert refused(out) == f"{plan}: nested deeper than 32; allowed: a sweep plan xar wrote"
    with open(plan, "wb") as file:
        file.truncate(3 * 1024**3)  # sparse
    assert refused(out).startswith(f"{plan}: over 1,048,576 bytes; allowed: a sweep plan")
    plan.write_text(json.dumps({"jobs": [{"name": "../elsewhere/seed-0", "seed": 0,
                                          "setting": [], "manifest": {}}]}))
    assert refused(out) == (f"{plan}: not a sweep plan xar wrote (a run's name "
                            "'../elsewhere/seed-0' is not SETTING/seed-N); move it away and "
                            "sweep again")
    plan.write_text(json.dumps({"jobs": [{"name": "seed-0", "seed": "0", "setting": [],
                                          "manifest": {}}]}))
    assert refused(out).startswith(f"{plan}: not a sweep plan xar wrote (a run {{'manifest'")


def test_a_summary_past_the_bounds_only_loses_its_failures(swept):
    """sweep.json is read back for the last sweep's failures alone, and written again."""
    out, _ = swept
    (out / "sweep.json").write_text("[" * 100_000 + "]" * 100_000)
    summary = aggregate_folder(out)
    assert summary["failed"] == {} and summary["finished"] == 1
    assert json.loads((out / "sweep.json").read_text())["finished"] == 1


@pytest.mark.parametrize("figures, plans", [
    ({"policy": {"success_rate": "high", "greedy": [1], "timesteps": 10**400}}, 0),
    ({"policy": [0.5], "timings": ["train", 3], "scenarios": {"a": 1}}, 0),
    ({"evaluation": {"observers": {"exact": {"by_condition": {"wmimp": {"accuracy": "x"}}},
                                   "bounded": [1], "other": {"by_condition": [2]}}}}, 0),
    ({"scenarios": [1, {"scenes": [{"state": "x"}]}, {"scenes": [[1, 2]]}]}, 2),
    ({"scenarios": [{"user_model": {"cav": {"correct": "yes"}, "posterior": 3}}]}, 0),
    ({"policy": {"success_rate": 1.5, "timesteps": -3}, "timings": {"train": float("inf")}}, 0),
])
def test_a_figure_that_is_not_a_number_is_left_out_of_the_aggregate(swept, figures, plans):
    """--aggregate of a run whose results hold text, lists, huge or negative numbers where
    figures go: those are no figures (they raised ValueError, TypeError, AttributeError).
    The tiny manifest's is a key/door run: its plans are counted, steps that are not key/door
    steps are not read."""
    out, job = swept
    results = {"manifest": job.manifest, "xar_version": __version__, **figures}
    (job.folder / "results.json").write_text(json.dumps(results))
    summary = aggregate_folder(out)
    assert summary["finished"] == 1
    metrics = summary["settings"]["default"]["metrics"]
    assert {group: {name: found["values"] for name, found in figures.items()}
            for group, figures in metrics.items()} == {
        "plans": {"scenarios with a plan": [float(plans)]}}


def test_a_manifest_that_is_not_a_mapping_reads_as_no_study():
    assert run_metrics({"manifest": {"env": ["keydoor"]}, "scenarios": [{"scenes": [1]}]}) == {}
    assert run_metrics({"manifest": "keydoor", "evaluation": [], "timings": None}) == {}
