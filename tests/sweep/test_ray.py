"""``xar sweep`` on a real Ray, in subprocesses as a user runs it: the tiny manifest over two
seeds (each run ~10-20 s on two cores), on a local Ray (``--cpus 2``) and on a cluster started
with ``ray start --head`` (``--address``); a run's Ray worker killed half-way; a run that fails.

The local sweeps are module fixtures that run once; the cluster tests come last, so that the
cluster is up only while they run.

How the cluster is started and stopped (Ray 2.60, checked by hand):

- ``ray start --head --port PORT --num-cpus 2 --include-dashboard=false
  --disable-usage-stats --node-ip-address 127.0.0.1 --temp-dir DIR --block``, from the
  venv's ``ray`` beside ``sys.executable``, with ``RAY_ADDRESS`` and ``RAY_AUTH_MODE`` unset.
  Ray 2.60 turns token authentication on by default for a cluster it starts (it says "Token
  authentication is enabled for this Ray cluster"), with the token in ``~/.ray/auth_token``
  (made if missing). The node's IP is the machine's own (192.0.2.x here) whatever
  ``--node-ip-address`` says, but the GCS listens on every interface, so ``127.0.0.1:PORT``
  reaches it.
- A client that joins with an explicit address (``ray.init(address="HOST:PORT")``, i.e. ``xar
  sweep --address HOST:PORT``) does *not* turn token authentication on by itself (only a
  cluster found automatically, ``auto``, does): without ``RAY_AUTH_MODE=token`` in its
  environment it retries for ~20 s ("InvalidAuthToken: Authentication token is missing or
  incorrect") and fails. With ``RAY_AUTH_MODE=token`` and the same user (the same HOME, so
  the same ``~/.ray/auth_token``) it joins at once: that is how the sweep here is run.
- ``--temp-dir`` of its own: ``ray start`` writes the cluster's address to
  ``TEMP/ray_current_cluster``; in the default ``/tmp/ray`` every later ``ray.init()`` of this
  user (another test's local sweep, another session's) would try to join it, and after the
  cluster is gone, a dead one.
- Stopped by SIGTERM to that ``ray start --block`` process, which drains and ends every
  process it started (then its process group is killed, should any be left), not by ``ray
  stop``: that stops every Ray of the user on the machine, other sweeps and tests included.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from benchmarks.compare_runs import compare

from tests.tiny_manifest import write_tiny

pytestmark = pytest.mark.slow  # starts Ray (a local one and a cluster)

RAY = Path(sys.executable).with_name("ray")
SEEDS = (2, 3)  # seed 3 is the tiny manifest's own: the session's tiny_run is a plain run of it
#: a temporary file of an atomic write (xar_pipeline._files): .NAME.<12 hex>[.ext]
TEMP_FILE = re.compile(r"\..+\.[0-9a-f]{12}(\.[^.]+)?")


def ray_env(**changes: str) -> dict[str, str]:
    """This environment without a Ray address or authentication mode of the user's."""
    env = {k: v for k, v in os.environ.items() if k not in ("RAY_ADDRESS", "RAY_AUTH_MODE")}
    return {**env, **changes}


def xar_args(*args) -> list[str]:
    return [sys.executable, "-m", "xar_pipeline.cli", *map(str, args)]


def xar(*args, env: dict | None = None, timeout: float = 300):
    """``xar ARGS`` (see tests/cli.py) in the given environment; with its wall seconds."""
    started = time.perf_counter()
    done = subprocess.run(xar_args(*args), capture_output=True, text=True, timeout=timeout,
                          env=ray_env() if env is None else env)
    done.seconds = time.perf_counter() - started
    return done


def seeds_arg(seeds=SEEDS) -> str:
    return ",".join(map(str, seeds))


def results(folder: Path) -> dict:
    return json.loads((folder / "results.json").read_text())


def temp_files(root: Path) -> list[str]:
    return [os.path.join(where, name) for where, dirs, files in os.walk(root)
            for name in dirs + files if TEMP_FILE.fullmatch(name)]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    return write_tiny(tmp_path_factory.mktemp("sweep-manifest") / "tiny.yaml")


@pytest.fixture(scope="module")
def first_sweep(tiny, tmp_path_factory):
    """The tiny manifest over seeds 2 and 3 on a local Ray of 2 CPUs."""
    out = tmp_path_factory.mktemp("sweep-a") / "a"
    done = xar("sweep", tiny, "--seeds", seeds_arg(), "--cpus", 2, "--out", out)
    return SimpleNamespace(out=out, done=done)


def test_a_sweep_runs_every_seed(first_sweep):
    out, done = first_sweep.out, first_sweep.done
    assert done.returncode == 0, done.stderr
    assert "2 runs: 0 finished before, 2 to run" in done.stderr
    assert "ray: 2 CPUs, ready in" in done.stderr
    assert "2 runs (0 finished before), 0 failed, in" in done.stdout
    assert f"wrote {out / 'sweep.html'}" in done.stdout
    for seed in SEEDS:
        folder = out / f"seed-{seed}"
        assert (folder / "results.json").is_file() and (folder / "report.html").is_file()
        assert results(folder)["manifest"]["seed"] == seed
        log = (out / "logs" / f"seed-{seed}.log").read_text()
        assert log.count(f"xar run of seed-{seed} into {folder}") == 1
        assert "success rate on" in log
    summary = json.loads((out / "sweep.json").read_text())
    assert (summary["runs"], summary["finished"], summary["failed"]) == (2, 2, {})
    assert summary["settings"]["default"]["runs"] == [f"seed-{s}" for s in SEEDS]
    held_out = summary["settings"]["default"]["metrics"]["policy"]["held-out success"]
    assert held_out["n"] == 2 and held_out["values"] == [
        results(out / f"seed-{s}")["policy"]["success_rate"] for s in SEEDS]
    page = (out / "sweep.html").read_text()
    assert "2 of 2 runs finished" in page and "data:image/png;base64," in page
    assert not temp_files(out)


def test_a_sweep_run_is_the_plain_run_of_its_manifest(first_sweep, tiny_run):
    """Seed 3's run as a Ray task is ``run_experiment`` of the tiny manifest (seed 3) in this
    process (tests/conftest.py's tiny_run): every result alike, timings aside."""
    assert first_sweep.done.returncode == 0, first_sweep.done.stderr
    swept = first_sweep.out / "seed-3"
    assert results(swept)["manifest"] == results(tiny_run)["manifest"]
    assert compare(swept, tiny_run) == []


def test_a_sweep_started_again_skips_its_finished_runs(first_sweep, tiny):
    out = first_sweep.out
    assert first_sweep.done.returncode == 0, first_sweep.done.stderr
    before = {seed: (out / f"seed-{seed}" / "results.json").stat().st_mtime_ns for seed in SEEDS}
    summary = (out / "sweep.json").read_bytes()
    again = xar("sweep", tiny, "--seeds", seeds_arg(), "--cpus", 2, "--out", out)
    assert again.returncode == 0, again.stderr
    assert "2 runs: 2 finished before, 0 to run" in again.stderr
    assert "2 runs (2 finished before), 0 failed" in again.stdout
    assert "ray: " not in again.stderr  # no Ray started for nothing to run
    assert again.seconds < 20, again.seconds
    assert before == {s: (out / f"seed-{s}" / "results.json").stat().st_mtime_ns for s in SEEDS}
    assert (out / "sweep.json").read_bytes() == summary


def test_aggregate_rebuilds_the_sweep_json(first_sweep):
    out = first_sweep.out
    assert first_sweep.done.returncode == 0, first_sweep.done.stderr
    summary = (out / "sweep.json").read_bytes()
    (out / "sweep.json").unlink()
    (out / "sweep.html").unlink()
    done = xar("sweep", "--aggregate", out)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"wrote {out / 'sweep.html'} (2 of 2 runs finished)"
    assert "ray: " not in done.stderr
    assert (out / "sweep.json").read_bytes() == summary
    assert (out / "sweep.html").is_file()


def test_an_address_without_a_token_is_a_one_line_error(tiny, tmp_path):
    """``RAY_AUTH_MODE=token`` with no token to send (another HOME than the cluster's): Ray
    refuses before it connects (its AuthenticationError, no cluster needed); xar says so in
    one line, exit 2, no traceback. Something listens at the address: xar reaches it before
    Ray is started (tests/sweep/test_sweep_bounds.py), and Ray is what refuses here."""
    (tmp_path / "home").mkdir()
    env = {k: v for k, v in ray_env(RAY_AUTH_MODE="token", HOME=str(tmp_path / "home")).items()
           if k not in ("RAY_AUTH_TOKEN", "RAY_AUTH_TOKEN_PATH")}
    with socket.socket() as listening:
        listening.bind(("127.0.0.1", 0))
        listening.listen()
        address = f"127.0.0.1:{listening.getsockname()[1]}"
        done = xar("sweep", tiny, "--seeds", 9, "--address", address, "--out",
                   tmp_path / "out", env=env, timeout=120)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    error = done.stderr.splitlines()[-1]
    assert error.startswith(f"xar: error: --address '{address}': cannot join"), done.stderr
    assert "token" in error


# --- a run killed half-way ---------------------------------------------------------------------

def run_job_process(log: Path) -> int | None:
    """The Ray worker running the sweep's job whose log is ``log``: its title is
    ``ray::run_job`` while it runs the task, and it holds the job's log file open."""
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            if not Path(entry.path, "cmdline").read_bytes().startswith(b"ray::run_job"):
                continue
            files = [os.readlink(os.path.join(entry.path, "fd", fd))
                     for fd in os.listdir(os.path.join(entry.path, "fd"))]
        except OSError:  # gone, or not ours to read
            continue
        if str(log) in files:
            return int(entry.name)
    return None


def kill_a_run(out: Path, sweep: subprocess.Popen, timeout: float = 150
               ) -> tuple[int, bool]:
    """SIGKILL the worker of a run that has started (its folder claimed: ``xar-run.json``)
    and not finished (no ``results.json``): one still training (no ``training.json``) where
    one is caught so (a tiny run trains for a second or two of its ~10 s), else one past its
    training. Its seed, and whether it was killed in training."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and sweep.poll() is None:
        started = [seed for seed in SEEDS if (out / f"seed-{seed}" / "xar-run.json").exists()
                   and not (out / f"seed-{seed}" / "results.json").exists()]
        training = [seed for seed in started
                    if not (out / f"seed-{seed}" / "training.json").exists()]
        unclaimed = [seed for seed in SEEDS
                     if not (out / f"seed-{seed}" / "xar-run.json").exists()]
        past_training = not training and not unclaimed  # none left to catch in training
        for seed in training or (started if past_training else []):
            pid = run_job_process((out / "logs" / f"seed-{seed}.log").resolve())
            if pid is None:
                continue
            in_training = not (out / f"seed-{seed}" / "training.json").exists()
            os.kill(pid, signal.SIGKILL)
            assert not (out / f"seed-{seed}" / "results.json").exists()
            return seed, in_training
        time.sleep(0.05)
    pytest.fail(f"no run to kill within {timeout} s (sweep exit {sweep.poll()})")


def test_a_killed_run_is_retried_and_gives_the_same_results(tiny, first_sweep, tmp_path):
    out = tmp_path / "d"
    with open(tmp_path / "stdout", "w") as stdout, open(tmp_path / "stderr", "w") as stderr:
        sweep = subprocess.Popen(xar_args("sweep", tiny, "--seeds", seeds_arg(), "--cpus", 2,
                                          "--out", out),
                                 stdout=stdout, stderr=stderr, text=True, env=ray_env())
        try:
            killed, in_training = kill_a_run(out, sweep)
            code = sweep.wait(timeout=300)
        finally:
            if sweep.poll() is None:
                sweep.kill()
                sweep.wait()
    printed, said = (tmp_path / "stdout").read_text(), (tmp_path / "stderr").read_text()
    assert code == 0, (printed, said)
    assert "2 runs (0 finished before), 0 failed" in printed, (printed, said)
    assert "failed after" not in said
    for seed in SEEDS:
        folder = out / f"seed-{seed}"
        assert (folder / "results.json").is_file() and (folder / "report.html").is_file()
        assert not (folder / ".xar-run.log").exists()  # the journal of a run that finished
        log = (out / "logs" / f"seed-{seed}.log").read_text()
        # the killed run was run again (Ray's retry), in the same folder
        assert log.count(f"xar run of seed-{seed} into") == (2 if seed == killed else 1), log
    assert not temp_files(out), temp_files(out)
    summary = json.loads((out / "sweep.json").read_text())
    assert (summary["finished"], summary["failed"]) == (2, {})
    # the same results as the sweep that was not killed: a training killed is done again
    # from the start, with the same seed (a finished one is reused)
    log = (out / "logs" / f"seed-{killed}.log").read_text()
    if not in_training:
        assert "reusing the finished training" in log, log
    for seed in SEEDS:
        assert compare(out / f"seed-{seed}", first_sweep.out / f"seed-{seed}") == [], seed


# --- on a cluster: ray start --head, xar sweep --address -----------------------------------------

def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A Ray cluster of 2 CPUs on this machine (see the module docstring); its address."""
    temp = Path(tempfile.mkdtemp(prefix="xr", dir="/tmp"))  # short: Ray's socket paths
    port = free_port()
    output = tmp_path_factory.mktemp("ray-head") / "ray-start.txt"
    with open(output, "w") as written:
        head = subprocess.Popen(
            [RAY, "start", "--head", "--port", str(port), "--num-cpus", "2",
             "--include-dashboard=false", "--disable-usage-stats", "--node-ip-address",
             "127.0.0.1", "--temp-dir", str(temp), "--block"],
            stdout=written, stderr=subprocess.STDOUT, env=ray_env(), start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while "Ray runtime started" not in output.read_text():
            if head.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"ray start --head failed:\n{output.read_text()[-3000:]}")
            time.sleep(0.2)
        assert (temp / "ray_current_cluster").is_file()  # not /tmp/ray's
        yield f"127.0.0.1:{port}"
    finally:
        head.send_signal(signal.SIGTERM)
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            head.kill()
            head.wait()
        try:  # whatever of its processes outlived it: they are in its process group
            os.killpg(head.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        shutil.rmtree(temp, ignore_errors=True)


def foreign_folder(folder: Path) -> Path:
    """A non-empty folder that is no xar run folder: a run into it is refused."""
    folder.mkdir(parents=True)
    (folder / "notes.txt").write_text("mine, not xar's")
    return folder


@pytest.fixture(scope="module")
def cluster_sweeps(cluster, tiny, first_sweep, tmp_path_factory):
    """On the cluster: the two seeds and a third whose folder is someone else's (its run
    fails); beside it, while it runs (they wait more than they work), a sweep to the cluster
    without ``RAY_AUTH_MODE``, and a local sweep (``--cpus 1``) with the cluster's address in
    ``RAY_ADDRESS``. Those two get a run that fails at once, should they run it."""
    root = tmp_path_factory.mktemp("sweep-c")
    out = root / "c"
    foreign_folder(out / "seed-4")
    foreign_folder(root / "noauth" / "seed-5")
    foreign_folder(root / "local" / "seed-6")
    noauth = subprocess.Popen(xar_args("sweep", tiny, "--seeds", 5, "--address", cluster,
                                       "--out", root / "noauth"),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=ray_env())
    local = subprocess.Popen(xar_args("sweep", tiny, "--seeds", 6, "--cpus", 1,
                                      "--out", root / "local"),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=ray_env(RAY_ADDRESS=cluster))
    try:
        done = xar("sweep", tiny, "--seeds", seeds_arg((*SEEDS, 4)), "--address", cluster,
                   "--out", out, env=ray_env(RAY_AUTH_MODE="token"))
        others = [SimpleNamespace(returncode=p.returncode, stdout=o, stderr=e)
                  for p in (noauth, local) for o, e in [p.communicate(timeout=180)]]
    finally:
        for process in (noauth, local):
            if process.poll() is None:
                process.kill()
                process.communicate()
    return SimpleNamespace(out=out, done=done, noauth=others[0], local=others[1], root=root)


def test_a_sweep_on_a_cluster_gives_the_same_results(cluster_sweeps, first_sweep):
    out, done = cluster_sweeps.out, cluster_sweeps.done
    assert done.returncode == 1, done.stderr  # seed 4 failed; see the next test
    assert "ray: 2 CPUs, ready in" in done.stderr
    assert "note: --cpus" not in done.stderr
    for seed in SEEDS:
        assert (out / f"seed-{seed}" / "report.html").is_file()
        assert compare(out / f"seed-{seed}", first_sweep.out / f"seed-{seed}") == [], seed
    summary = json.loads((out / "sweep.json").read_text())
    assert (summary["runs"], summary["finished"]) == (3, 2)
    assert not temp_files(out)


def test_a_failing_run_is_reported_and_the_others_go_on(cluster_sweeps):
    out, done = cluster_sweeps.out, cluster_sweeps.done
    assert done.returncode == 1, done.stderr
    assert "3 runs (0 finished before), 1 failed" in done.stdout
    failed = [line for line in done.stdout.splitlines() if line.startswith("failed: ")]
    assert len(failed) == 1, done.stdout
    assert failed[0].startswith(f"failed: seed-4: RunFolderError: {out / 'seed-4'}: holds 1 "
                                "entry (e.g. 'notes.txt') but no xar-run.json, so it is not "
                                "an xar run folder"), failed[0]
    assert failed[0].endswith(f"(its log: {out / 'logs' / 'seed-4'}.log)")
    assert "failed after 2 tries: seed-4: RunFolderError" in done.stderr
    assert "Traceback" not in done.stdout
    # retried once, then left as it was; the others finished
    assert (out / "logs" / "seed-4.log").read_text().count("xar run of seed-4") == 2
    assert [p.name for p in (out / "seed-4").iterdir()] == ["notes.txt"]
    summary = json.loads((out / "sweep.json").read_text())
    assert list(summary["failed"]) == ["seed-4"]
    assert summary["failed"]["seed-4"].startswith("RunFolderError: ")
    assert summary["settings"]["default"]["missing"] == ["seed-4"]
    assert summary["settings"]["default"]["runs"] == [f"seed-{s}" for s in SEEDS]
    assert "failed: seed-4: RunFolderError" in (out / "sweep.html").read_text()


def test_a_cluster_with_token_authentication_is_joined_or_explained(cluster_sweeps):
    """``ray start --head`` of Ray 2.60 asks for a token; ``--address HOST:PORT`` does not send
    one unless ``RAY_AUTH_MODE=token`` is set. The sweep must join (its one run then fails on
    its foreign folder), or its error must say what to set: not "start one with ray start
    --head" of a cluster that is running."""
    done = cluster_sweeps.noauth
    assert "Traceback" not in done.stderr
    if done.returncode == 1:  # joined
        assert "ray: 2 CPUs" in done.stderr and "failed: seed-5: RunFolderError" in done.stdout
        return
    assert done.returncode == 2, (done.stdout, done.stderr)
    error = done.stderr.splitlines()[-1]
    assert error.startswith("xar: error: --address "), done.stderr
    assert "RAY_AUTH_MODE" in error, error


def test_a_local_sweep_starts_its_own_ray_beside_a_cluster(cluster_sweeps):
    """Without ``--address`` a sweep runs on a local Ray of ``--cpus`` CPUs, whatever Ray it
    could find: ``ray.init()`` with no address joins the cluster in ``RAY_ADDRESS`` (or the
    last one ``ray start`` started on this machine, /tmp/ray/ray_current_cluster) and then
    refuses ``num_cpus``."""
    done = cluster_sweeps.local
    assert "--address None" not in done.stderr, done.stderr
    assert "ray: 1 CPUs, ready in" in done.stderr, done.stderr
    assert done.returncode == 1 and "failed: seed-6: RunFolderError" in done.stdout
