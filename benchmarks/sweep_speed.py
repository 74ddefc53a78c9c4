"""A sweep's wall time against the same runs one after another, measured the same day.

    .venv/bin/python benchmarks/sweep_speed.py [--manifest experiments/paper.yaml]
        [--seeds 0-4] [--cpus 2] [--out runs/sweep-speed]

First the runs one after another, each ``xar run`` of the manifest with that root seed into a
fresh folder (as a user would type them); then ``xar sweep MANIFEST --seeds ... --cpus N`` into
a fresh folder (Ray's start included). Prints both wall times, their ratio, and whether each
sweep run's results equal its sequential twin's (timings aside: the same seed gives the same
run wherever it runs). The machine's unit (``machine_unit.py``) is measured before, between
and after, and each wall time is also given in units of the units either side of it: the
machine is shared, and a ratio of seconds alone moves with its load. The sweep's folder, with
its sweep.html, is kept under ``--out``.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path

import yaml

from xar_pipeline.config import read_yaml
from xar_pipeline.sweep.plan import parse_seeds

sys.path.insert(0, str(Path(__file__).resolve().parent))
from compare_runs import compare  # noqa: E402  (the benchmarks beside this one)
from machine_unit import unit_seconds  # noqa: E402

XAR = [sys.executable, "-m", "xar_pipeline.cli"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--manifest", default="experiments/paper.yaml")
    parser.add_argument("--seeds", default="0-4")
    parser.add_argument("--cpus", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("runs/sweep-speed"))
    args = parser.parse_args()
    seeds = parse_seeds(args.seeds)
    shutil.rmtree(args.out, ignore_errors=True)
    sequential, sweep = args.out / "sequential", args.out / "sweep"
    sequential.mkdir(parents=True)

    units = [unit_seconds()]  # the machine's pace before, between and after the two
    started = time.perf_counter()
    for seed in seeds:
        manifest = read_yaml(Path(args.manifest))
        manifest["seed"] = seed
        path = sequential / f"seed-{seed}.yaml"
        path.write_text(yaml.safe_dump(manifest), encoding="utf-8")
        subprocess.run([*XAR, "run", str(path), "--out", str(sequential / f"seed-{seed}")],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        print(f"sequential: seed {seed} done at {time.perf_counter() - started:.0f} s",
              flush=True)
    one_by_one = time.perf_counter() - started
    units.append(unit_seconds())

    started = time.perf_counter()
    subprocess.run([*XAR, "sweep", args.manifest, "--seeds", args.seeds, "--cpus",
                    str(args.cpus), "--out", str(sweep)], check=True,
                   stderr=subprocess.DEVNULL)
    swept = time.perf_counter() - started
    units.append(unit_seconds())
    # each wall time in units of the mean of the units measured either side of it
    sequential_units = one_by_one / ((units[0] + units[1]) / 2)
    sweep_units = swept / ((units[1] + units[2]) / 2)

    same = [not compare(sequential / f"seed-{seed}", sweep / f"seed-{seed}") for seed in seeds]
    print(f"{len(seeds)} runs of {args.manifest}, seeds {args.seeds}")
    print(f"machine unit before, between, after: {', '.join(f'{u:.1f} s' for u in units)}")
    print(f"one after another (xar run each): {one_by_one:.0f} s = {sequential_units:.1f} units")
    print(f"xar sweep --cpus {args.cpus}: {swept:.0f} s = {sweep_units:.1f} units")
    print(f"ratio in seconds: {swept / one_by_one:.2f}; in units: "
          f"{sweep_units / sequential_units:.2f} (the sweep {sequential_units / sweep_units:.2f}x "
          "as fast)")
    print(f"results equal to the sequential run's (timings aside): {sum(same)} of {len(same)}")
    print(f"sweep report: {sweep / 'sweep.html'}")


if __name__ == "__main__":
    main()
