"""``xar sweep MANIFEST --seeds 0-19 [--set FIELD=V1,V2] --out DIR``: top to bottom.

1. plan the runs: one per seed and combination of ``--set`` values, each a run folder under
   ``DIR`` (:mod:`~xar_pipeline.sweep.plan`); every manifest is checked before anything runs;
2. skip the runs already finished (a sweep started again continues where it stopped);
3. run the others as Ray tasks (:mod:`~xar_pipeline.sweep.tasks`), each ``xar run`` of its
   manifest into its folder, its log in ``DIR/logs/``; a run that fails is retried once, then
   reported, and the others go on;
4. aggregate every finished run into ``DIR/sweep.json`` and ``DIR/sweep.html``
   (:mod:`~xar_pipeline.sweep.aggregate`).

A run killed half-way (its worker, the machine) leaves what every run folder leaves: files
written whole, and no ``results.json``; its retry, or the next sweep, resumes it as ``xar
run`` resumes a folder (a finished training is reused).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from xar_pipeline._files import write_json
from xar_pipeline.sweep.aggregate import SWEEP_JSON, aggregate
from xar_pipeline.sweep.plan import Job, SweepError, job_name, plan_sweep
from xar_pipeline.sweep.tasks import run_tasks

PLAN_FILE = "sweep-plan.json"  # the sweep's manifest, seeds and settings: --aggregate reads it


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
    # 1. The runs, each manifest checked.
    jobs = plan_sweep(manifest, seeds, settings, out)
    _write_plan(out, manifest, seeds, settings)
    # 2. Finished ones are not redone.
    todo = [job for job in jobs if not job.finished()]
    log(f"{len(jobs)} runs: {len(jobs) - len(todo)} finished before, {len(todo)} to run")
    # 3. The rest as Ray tasks.
    outcomes = run_tasks(run_job, [_task(job, out) for job in todo], address=address,
                         cpus=cpus, label=lambda task: task["name"])
    failed = {outcome.item["name"]: outcome.error for outcome in outcomes if not outcome.ok}
    # 4. Every finished run, aggregated.
    summary = aggregate(out, jobs, failed)
    return SweepResult(tuple(jobs), len(jobs) - len(todo), failed,
                       time.perf_counter() - started, summary)


def aggregate_folder(out: Path) -> dict:
    """``xar sweep --aggregate DIR``: sweep.json and sweep.html again, from the plan the
    sweep wrote and the runs finished so far."""
    try:
        plan = json.loads((out / PLAN_FILE).read_text(encoding="utf-8"))
        manifest, seeds = Path(plan["manifest"]), plan["seeds"]
        settings = [(path, values) for path, values in plan["settings"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SweepError(f"{out}: no sweep plan xar wrote ({out / PLAN_FILE}: {exc}); run the "
                         "sweep into it first (xar sweep MANIFEST --seeds ... --out DIR)") from None
    jobs = plan_sweep(manifest, seeds, settings, out)
    try:  # the last sweep's failures, of the runs still unfinished
        failed = json.loads((out / SWEEP_JSON).read_text(encoding="utf-8"))["failed"]
    except (OSError, ValueError, KeyError, TypeError):
        failed = {}
    unfinished = {job.name for job in jobs if not job.finished()}
    return aggregate(out, jobs, {name: error for name, error in dict(failed).items()
                                 if name in unfinished})


def run_job(task: dict[str, Any]) -> dict[str, Any]:
    """One run of the sweep, as a Ray task: ``xar run`` of the task's manifest into its
    folder, the log into its log file. Returns where and how long."""
    from xar_pipeline.run import parse_manifest, run_experiment

    started = time.perf_counter()
    log_file = Path(task["log"])
    log_file.parent.mkdir(parents=True, exist_ok=True)
    with log_file.open("a", encoding="utf-8") as written:
        def log(message: str) -> None:
            written.write(f"{message}\n")
            written.flush()

        log(f"xar run of {task['name']} into {task['folder']}")
        manifest = parse_manifest(task["manifest"], source=task["name"])
        result = run_experiment(manifest, task["folder"], log=log)
        for line in result.summary:
            log(line)
    return {"folder": task["folder"], "seconds": time.perf_counter() - started}


def _task(job: Job, out: Path) -> dict[str, Any]:
    """What a worker needs for ``job``: plain data, so any node of a cluster can take it."""
    return {"name": job.name, "manifest": job.manifest, "folder": str(job.folder.resolve()),
            "log": str((out / "logs" / f"{job_name(job.setting, job.seed)}.log").resolve())}


def _write_plan(out: Path, manifest: Path, seeds: Sequence[int],
                settings: Sequence[tuple[str, list]]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / PLAN_FILE, {"manifest": str(Path(manifest).resolve()), "seeds": list(seeds),
                                 "settings": [[path, values] for path, values in settings]})
