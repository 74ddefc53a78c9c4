"""A run folder made by hand, for the fast tests of ``xar study``: the tiny manifest's
``results.json`` with one scenario ``a`` (a user model and six conditions, one panel each) and
its panels, all that prepare_study reads. Nothing is trained; prepare takes about a second.

    run = handmade_run(tmp_path / "run")
    edit_results(run, lambda results: ...)   # a hostile results.json
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

from tests.tiny_manifest import write_tiny
from xar_pipeline.run import load_manifest
from xar_pipeline.run.folder import MARKER

CONDITIONS = ["wmimp", "imp", "compwm", "incompwm", "random", "all"]
#: bytes that start as a PNG does: prepare copies panels, it never decodes them
PNG = b"\x89PNG\r\n\x1a\n" + b"handmade panel"
ROOM = {"size": 5, "keys": [[1, 1]], "door": [2, 2]}
ASIS = {"estimated": ROOM, "correct": False}


def scene(step: int, action: str) -> dict:
    return {"step": step, "state": [1, 3, 3, 0, 0], "action": action,
            "next_state": [1, 3, 0, 0, 0], "reward": 0.0, "terminated": False,
            "concept": {"name": "turn toward the goal", "changes": []}, "importance": 0.0,
            "importance_policy": 0.0, "importance_replan": 0.0, "measure": "replan",
            "best_reward": 0.9, "important": False, "baseline_importance": 0.0,
            "monte_carlo": None}


def condition(name: str, scenario: str = "a") -> dict:
    return {"scenes": [1], "fallback": False, "reason": "", "model": "", "missing": [],
            "unexpected": [], "text": f"I am going to reach the goal ({name}).",
            "panels": [f"panels/{scenario}/{name}_1.png"], "crossed": []}


def scenario(sid: str = "a") -> dict:
    """One scenario as a key/door run writes it into results.json."""
    return {"id": sid, "layout_id": "s5_k1-1_d2-2",
            "layout": {**ROOM, "agent": [1, 3, 3]},
            "query": ["why not right at (1,1) facing north with the key?"],
            "target": "the goal", "locations": {}, "start_image": f"panels/{sid}_start.png",
            "user_model": {**ASIS, "true": {**ROOM, "door": [2, 1]}, "method": "posterior",
                           "family": "door", "n_candidates": 3,
                           "queries": [{"state": [1, 1, 3, 1, 0], "action": "right"}],
                           "cav": ASIS, "posterior": ASIS, "and_search": ASIS},
            "scenes": [scene(1, "right"), scene(2, "forward")],
            "conditions": {name: condition(name, sid) for name in CONDITIONS}}


def handmade_run(folder: Path) -> Path:
    """``folder`` made a finished run of the tiny manifest (its marker, results and panels)."""
    folder.mkdir(parents=True)
    manifest = load_manifest(write_tiny(folder.parent / f"{folder.name}.yaml")).to_dict()
    results = {"xar_version": "0", "seed": manifest["seed"], "manifest": manifest,
               "versions": {}, "timings": {}, "scenarios": [scenario("a")]}
    (folder / "results.json").write_text(json.dumps(results), encoding="utf-8")
    (folder / MARKER).write_text("{}", encoding="utf-8")
    (folder / "panels" / "a").mkdir(parents=True)
    for name in CONDITIONS:
        (folder / "panels" / "a" / f"{name}_1.png").write_bytes(PNG)
    return folder


def edit_results(run: Path, edit: Callable[[dict], None]) -> dict:
    """Change the run's results.json in place by ``edit(results)``; returns it."""
    path = run / "results.json"
    results = json.loads(path.read_text(encoding="utf-8"))
    edit(results)
    path.write_text(json.dumps(results), encoding="utf-8")
    return results
