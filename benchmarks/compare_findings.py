"""What two key/door runs found, side by side: the findings issue 16 must keep when only speed
changes (a new policy changes every number, so ``compare_runs.py`` cannot say).

    .venv/bin/python benchmarks/compare_findings.py RUN_A RUN_B

Per scenario: which kinds of step are important (the concept names of the important scenes),
the user-model estimate of each method (right or wrong), and each condition's sentence; then
the simulated observers' Table 1 accuracy per condition. Lines that differ are marked ``!=``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def findings(run: Path) -> dict[str, str]:
    results = json.loads((run / "results.json").read_text(encoding="utf-8"))
    found: dict[str, str] = {}
    for scenario in results["scenarios"]:
        sid = scenario["id"]
        scenes = scenario.get("scenes") or []
        found[f"{sid} important"] = ", ".join(
            sorted({s["concept"]["name"] for s in scenes if s["important"]})) or "none"
        user = scenario.get("user_model")
        if user:
            found[f"{sid} user model"] = "  ".join(
                f"{method} {'right' if user[method]['correct'] else 'wrong'}"
                for method in ("cav", "posterior", "and_search"))
        for condition, explanation in sorted((scenario.get("conditions") or {}).items()):
            found[f"{sid} {condition}"] = explanation["text"]
    observers = results.get("evaluation", {}).get("observers", {}).get("exact", {})
    for condition, row in sorted(observers.get("by_condition", {}).items()):
        found[f"observers {condition}"] = f"accuracy {row['accuracy']:.3f}"
    return found


def main(argv: list[str]) -> None:
    a, b = (findings(Path(p)) for p in argv[:2])
    same = 0
    for key in sorted(a.keys() | b.keys()):
        left, right = a.get(key, "(missing)"), b.get(key, "(missing)")
        if left == right:
            same += 1
            print(f"   {key}: {left}")
        else:
            print(f"!= {key}: {left}\n{'':>{len(key) + 5}}{right}")
    print(f"{same} of {len(a.keys() | b.keys())} findings the same")


if __name__ == "__main__":
    main(sys.argv[1:])
