"""``xar sweep MANIFEST --seeds 0-19 [--set FIELD=V1,V2] --out DIR``: top to bottom.

1. plan the runs: one per seed and combination of ``--set`` values, each a run folder under
   ``DIR`` (:mod:`~xar_pipeline.sweep.plan`); every manifest is checked before anything runs,
   and the folder's plan (``DIR/sweep-plan.json``) gets them beside the runs earlier sweeps
   put there; the folder is locked against a second sweep;
2. skip the runs already finished (a sweep started again continues where it stopped);
3. run the others as Ray tasks (:mod:`~xar_pipeline.sweep.tasks`), each ``xar run`` of its
   manifest into its folder, its log in ``DIR/logs/``; a run that fails is retried once, then
   reported, and the others go on;
4. aggregate every run of the folder's plan into ``DIR/sweep.json`` and ``DIR/sweep.html``
   (:mod:`~xar_pipeline.sweep.aggregate`).

A run killed half-way (its worker, the machine) leaves what every run folder leaves: files
written whole, and no ``results.json``; its retry, or the next sweep, resumes it as ``xar
run`` resumes a folder (a finished training is reused).
"""

from __future__ import annotations

import fcntl
import json
import os
import time
import traceback
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Sequence

from xar_pipeline._files import write_json
from xar_pipeline.sweep.aggregate import SWEEP_JSON, aggregate
from xar_pipeline.sweep.plan import Job, Setting, SweepError, plan_sweep
from xar_pipeline.sweep.tasks import run_tasks

PLAN_FILE = "sweep-plan.json"  # every run swept into the folder, with its manifest


@dataclass(frozen=True)
class SweepResult:
    jobs: tuple[Job, ...]
    skipped: int                 # finished before this sweep started
    failed: dict[str, str]       # job name -> its error
    seconds: float
    summary: dict


def run_sweep(manifest: Path, seeds: Sequence[int], settings: Sequence[tuple[str, list]],
              out: Path, address: str | None = None, cpus: int | None = None, log=print
              ) -> SweepResult:
    """Run the sweep into ``out`` (see the module docstring)."""
    started = time.perf_counter()
    # 1. The runs, each manifest checked; the folder's plan keeps every run swept into it.
    jobs = plan_sweep(manifest, seeds, settings, out)
    with _sweep_folder(out):
        planned = _merged_plan(out, jobs)
        # 2. Finished ones are not redone.
        todo = [job for job in jobs if not job.finished()]
        log(f"{len(jobs)} runs: {len(jobs) - len(todo)} finished before, {len(todo)} to run")
        # 3. The rest as Ray tasks.
        outcomes = run_tasks(run_job, [_task(job, out) for job in todo], address=address,
                             cpus=cpus, label=lambda task: task["name"])
        failed = {o.item["name"]: o.error for o in outcomes if not o.ok}
        by_name = {job.name: job for job in todo}
        for outcome in outcomes:  # ran, but its results cannot be read from here
            if outcome.ok and not by_name[outcome.item["name"]].finished():
                failed[outcome.item["name"]] = (
                    f"it finished on its worker, but {outcome.item['folder']} holds no results "
                    "of it here: DIR must be the same path on every node and on this machine, "
                    "and every node needs this xar")
        # 4. Every run of the folder, aggregated.
        summary = aggregate(out, planned, failed)
    return SweepResult(tuple(jobs), len(jobs) - len(todo), failed,
                       time.perf_counter() - started, summary)


def aggregate_folder(out: Path) -> dict:
    """``xar sweep --aggregate DIR``: sweep.json and sweep.html again, from the runs the
    folder's plan holds (their manifests as they were swept: an edited manifest file
    changes nothing here) and the last sweep's failures of those still unfinished."""
    with _sweep_folder(out, create=False):
        jobs = _read_plan(out)
        if jobs is None:
            raise SweepError(f"{out}: no sweep plan xar wrote ({PLAN_FILE}); run the sweep "
                             "into it first (xar sweep MANIFEST --seeds ... --out DIR)")
        try:
            failed = json.loads((out / SWEEP_JSON).read_text(encoding="utf-8"))["failed"]
        except (OSError, ValueError, KeyError, TypeError):
            failed = {}
        unfinished = {job.name for job in jobs if not job.finished()}
        return aggregate(out, jobs, {name: error for name, error in dict(failed).items()
                                     if name in unfinished})


def run_job(task: dict[str, Any]) -> dict[str, Any]:
    """One run of the sweep, as a Ray task: ``xar run`` of the task's manifest into its
    folder, the log (and any error's traceback) into its log file. Returns where and how
    long."""
    from xar_pipeline.run import parse_manifest, run_experiment

    started = time.perf_counter()
    log_file = Path(task["log"])
    log_file.parent.mkdir(parents=True, exist_ok=True)
    with log_file.open("a", encoding="utf-8") as written:
        def log(message: str) -> None:
            written.write(f"{message}\n")
            written.flush()

        log(f"{time.strftime('%Y-%m-%d %H:%M:%S')}: xar run of {task['name']} into "
            f"{task['folder']}")
        try:
            manifest = parse_manifest(task["manifest"], source=task["name"])
            result = run_experiment(manifest, task["folder"], log=log)
        except BaseException:
            log(traceback.format_exc())
            raise
        for line in result.summary:
            log(line)
    return {"folder": task["folder"], "seconds": time.perf_counter() - started}


def _task(job: Job, out: Path) -> dict[str, Any]:
    """What a worker needs for ``job``: plain data, so any node of a cluster can take it."""
    return {"name": job.name, "manifest": job.manifest, "folder": str(job.folder.resolve()),
            "log": str((out / "logs" / f"{job.name}.log").resolve())}


@contextmanager
def _sweep_folder(out: Path, create: bool = True) -> Iterator[None]:
    """The sweep folder ``out`` (created), for this process alone: two sweeps into one folder
    would run its runs twice over. The lock is on the folder itself, so it leaves no file."""
    try:
        if create:
            out.mkdir(parents=True, exist_ok=True)
        folder = os.open(out, os.O_RDONLY)
    except OSError as exc:
        raise SweepError(f"--out {out}: cannot be used as the sweep's folder ({exc.strerror}); "
                         "allowed: a folder you can write to") from None
    try:
        try:
            fcntl.flock(folder, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepError(f"{out}: another sweep is running into this folder; wait for it, "
                             "or sweep into another --out") from None
        yield
    finally:
        os.close(folder)  # and the lock with it


def _read_plan(out: Path) -> list[Job] | None:
    """The runs the folder's plan holds, or None without a plan."""
    try:
        plan = json.loads((out / PLAN_FILE).read_text(encoding="utf-8"))
        return [Job(Setting(tuple((path, value) for path, value in job["setting"])),
                    job["seed"], job["manifest"], out / job["name"]) for job in plan["jobs"]]
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SweepError(f"{out / PLAN_FILE}: not a sweep plan xar wrote ({exc!r}); move it "
                         "away and sweep again") from None


def _merged_plan(out: Path, jobs: Sequence[Job]) -> list[Job]:
    """The folder's plan with ``jobs`` added (a run of the same name takes its new
    manifest), written; returns every run it holds."""
    merged = {job.name: job for job in (_read_plan(out) or [])}
    merged.update((job.name, job) for job in jobs)
    write_json(out / PLAN_FILE, {"jobs": [
        {"name": job.name, "seed": job.seed, "setting": [list(v) for v in job.setting.values],
         "manifest": job.manifest} for job in merged.values()]})
    return list(merged.values())
