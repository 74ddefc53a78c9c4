"""The paper study's time in units (issue 16's yardstick).

    .venv/bin/python benchmarks/demo_speed.py [MANIFEST]   # default experiments/paper.yaml

Runs the manifest into a new scratch folder (so nothing is reused), then, in the same process
right after, the unit workload of ``machine_unit.py`` (100,000 random MiniGrid DoorKey-8x8
steps); prints seconds per stage (results.json's ``timings``), the total, the unit and each
figure in units. A time in units holds across loaded and quiet machines where seconds do not.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from machine_unit import unit_seconds

from xar_pipeline.run import load_manifest, run_experiment


def main(argv: list[str]) -> None:
    manifest = load_manifest(argv[0] if argv else "experiments/paper.yaml")
    with tempfile.TemporaryDirectory(prefix="xar-demo-speed-") as scratch:
        started = time.perf_counter()
        result = run_experiment(manifest, Path(scratch) / "run", log=lambda message: None)
        total = time.perf_counter() - started
    unit = unit_seconds()
    print(f"{manifest.name}: {total:.1f} s = {total / unit:.2f} units "
          f"(unit: {unit:.1f} s for 100,000 random DoorKey-8x8 steps)")
    for stage, seconds in result.results["timings"].items():
        print(f"  {stage:<14} {seconds:7.1f} s  {seconds / unit:5.2f} units  "
              f"{seconds / total:5.1%}")
    policy = result.results.get("policy", {})
    if "checks" in policy:
        steps, seconds = policy["timesteps"], result.results["timings"]["train"]
        print(f"PPO: {steps:,} steps in {seconds:.1f} s ({steps / seconds:,.0f} steps/s with "
              f"its checks); held-out success {policy['success_rate']:.1%} sampling, "
              f"{policy['greedy']['success_rate']:.1%} greedy")
        print("checks (steps: sampling on training rooms [held-out sampling/greedy]): " + ", ".join(
            f"{c['timesteps'] // 1000}k: {c['success_rate']:.2f}" + (
                " [" + "/".join(f"{v:.2f}" for v in c["held_out"].values()) + "]"
                if "held_out" in c else "") for c in policy["checks"]))


if __name__ == "__main__":
    main(sys.argv[1:])
