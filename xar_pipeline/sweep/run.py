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

import os
import re
import time
import traceback
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Sequence

from xar_pipeline._files import folder_lock, read_json, write_json
from xar_pipeline.errors import XarError, shown
from xar_pipeline.sweep.aggregate import SWEEP_JSON, aggregate
from xar_pipeline.sweep.plan import MAX_JOBS, Job, Setting, SweepError, plan_sweep
from xar_pipeline.sweep.tasks import check_reachable, run_tasks

PLAN_FILE = "sweep-plan.json"  # every run swept into the folder, with its manifest
#: the largest plan read back: each run's resolved manifest is a few KB, and the plan keeps
#: every run swept into its folder
MAX_PLAN_BYTES = 256 * 1024**2
#: the most runs a plan may hold (each sweep into the folder adds its own)
MAX_PLANNED = 10 * MAX_JOBS
#: sweep.json, read back for its failures only
MAX_SUMMARY_BYTES = 64 * 1024**2
#: a job's name as :func:`~xar_pipeline.sweep.plan.job_name` makes it: [SETTING/]seed-N
_JOB_NAME = re.compile(r"(?:(?!\.{1,2}/)[A-Za-z0-9_.,=+\-\[\]]{1,200}/)?seed-[0-9]{1,9}")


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
        # 2. Finished ones are not redone.
        todo = [job for job in jobs if not job.finished()]
        if todo and address is not None:  # before the plan grows: Ray would wait without end
            check_reachable(address)
        planned = _merged_plan(out, jobs)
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
        unfinished = {job.name for job in jobs if not job.finished()}
        return aggregate(out, jobs, {name: error for name, error in _last_failures(out).items()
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
    would run its runs twice over (:func:`~xar_pipeline._files.folder_lock`)."""
    busy = SweepError(f"{out}: another sweep is running into this folder; wait for it, or "
                      "sweep into another --out")
    with ExitStack() as stack:
        try:
            if create:
                out.mkdir(parents=True, exist_ok=True)
            stack.enter_context(folder_lock(out, busy))
        except OSError as exc:
            raise SweepError(f"--out {out}: cannot be used as the sweep's folder "
                             f"({exc.strerror}); allowed: a folder you can write to") from None
        yield


def _read_plan(out: Path) -> list[Job] | None:
    """The runs the folder's plan holds, or None without a plan; a :class:`SweepError` of
    one line for a plan xar did not write (too big, nested too deep, not its runs)."""
    path = out / PLAN_FILE
    if not os.path.lexists(path):
        return None
    plan = read_json(path, MAX_PLAN_BYTES, SweepError, "sweep plan", "a sweep plan xar wrote")
    jobs = plan.get("jobs") if isinstance(plan, dict) else None
    if not isinstance(jobs, list) or len(jobs) > MAX_PLANNED:
        raise _not_a_plan(path, f"its 'jobs' is not a list of at most {MAX_PLANNED:,} runs")
    return [_planned_job(path, entry) for entry in jobs]


def _planned_job(path: Path, entry: Any) -> Job:
    """One run of the plan at ``path``, as :func:`_merged_plan` writes it."""
    if not (isinstance(entry, dict) and isinstance(entry.get("name"), str)
            and isinstance(entry.get("seed"), int) and isinstance(entry.get("manifest"), dict)
            and isinstance(entry.get("setting"), list)
            and all(isinstance(pair, list) and len(pair) == 2 and isinstance(pair[0], str)
                    for pair in entry["setting"])):
        raise _not_a_plan(path, f"a run {shown(entry)} is not a name, seed, setting and "
                          "manifest")
    if not _JOB_NAME.fullmatch(entry["name"]):  # a name is a folder of the sweep
        raise _not_a_plan(path, f"a run's name {shown(entry['name'])} is not SETTING/seed-N")
    setting = Setting(tuple((field, value) for field, value in entry["setting"]))
    return Job(setting, entry["seed"], entry["manifest"], path.parent / entry["name"])


def _not_a_plan(path: Path, why: str) -> SweepError:
    return SweepError(f"{path}: not a sweep plan xar wrote ({why}); move it away and sweep "
                      "again")


def _last_failures(out: Path) -> dict[str, str]:
    """The failures the folder's last ``sweep.json`` records; none where it has none to read
    (it is written again in any case)."""
    try:
        summary = read_json(out / SWEEP_JSON, MAX_SUMMARY_BYTES, SweepError, "sweep summary",
                            "a sweep.json xar wrote")
    except XarError:
        return {}
    failed = summary.get("failed") if isinstance(summary, dict) else None
    if not isinstance(failed, dict):
        return {}
    return {name: error for name, error in failed.items() if isinstance(error, str)}


def _merged_plan(out: Path, jobs: Sequence[Job]) -> list[Job]:
    """The folder's plan with ``jobs`` added (a run of the same name takes its new
    manifest), written; returns every run it holds."""
    merged = {job.name: job for job in (_read_plan(out) or [])}
    merged.update((job.name, job) for job in jobs)
    write_json(out / PLAN_FILE, {"jobs": [
        {"name": job.name, "seed": job.seed, "setting": [list(v) for v in job.setting.values],
         "manifest": job.manifest} for job in merged.values()]})
    return list(merged.values())
