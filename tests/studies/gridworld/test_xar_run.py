"""`xar run` on a tiny grid-world manifest, in a subprocess, as a user runs it."""

import base64
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from xar_pipeline.errors import ManifestError
from xar_pipeline.run import load_manifest
from xar_pipeline.run import run_experiment
from xar_pipeline.world_model import load_world_model

from tests.cli import xar

TINY = {"name": "tiny-grid", "seed": 4, "env": {"id": "gridworld", "slip": 0.2},
        "agent": {"episodes": 300, "eval_episodes": 50, "temperature": 0.2},
        "explain": [{"state": [0, 0], "why_not": "left"}, {"state": [2, 1]}]}


def write(path, data):
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="module")
def grid_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("grid")
    manifest = write(folder / "tiny.yaml", TINY)
    done = xar("run", manifest, "--out", folder / "out")
    assert done.returncode == 0, done.stderr
    return manifest, folder / "out", done


@pytest.mark.slow
def test_run_writes_the_run_folder(grid_run):
    _, out, done = grid_run
    results = json.loads((out / "results.json").read_text())
    page = (out / "report.html").read_text()
    for key in ("xar_version", "seed", "manifest", "versions", "timings", "policy", "success",
                "world_models", "explanations", "panels"):
        assert key in results
    assert results["manifest"]["env"]["id"] == "gridworld" and results["seed"] == 4
    policy = results["policy"]
    assert set(policy) >= {"success_rate", "mean_return", "n_episodes", "greedy_actions"}
    assert policy["n_episodes"] == 100 and set(policy["tasks"]) == {"deterministic", "stochastic"}
    assert set(policy["greedy_actions"]["deterministic"]) == {
        "(0,0)", "(1,0)", "(2,0)", "(3,0)", "(0,1)", "(1,1)", "(2,1)", "(0,2)", "(1,2)", "(2,2)"}
    for task in ("deterministic", "stochastic"):
        success = results["success"][task]
        assert set(success) >= {"memory", "learning", "introspection", "n_transitions",
                                "q_values", "softmax", "exact", "comparison"}
        assert success["memory"]["(0,0)"]["up"] == 0.0  # off the grid, every time
        tried = [(state, action) for state, row in success["memory"].items()
                 for action, p in row.items() if p is not None]
        for reference, methods in (("memory", ("learning", "introspection")),
                                   ("exact", ("memory", "learning", "introspection"))):
            for method in methods:
                got = success["comparison" if reference == "memory" else "against_exact"][method]
                # Pearson's r and the MSE by numpy, over the pairs the agent tried
                a, b = (np.array([success[m][s][act] for s, act in tried])
                        for m in (reference, method))
                assert got == {"pearson": pytest.approx(np.corrcoef(a, b)[0, 1]),
                               "mse": pytest.approx(np.mean((a - b) ** 2)),
                               "n_pairs": len(tried)}
        wm = results["world_models"][task]
        assert wm["ideal"]["nodes"] == 13
        assert load_world_model(out / wm["learned"]["path"]).number_of_nodes() == \
            wm["learned"]["nodes"]
        for name, path in results["panels"][task].items():
            # a PNG, embedded in the report as it is (the memory-based one twice)
            assert Image.open(out / path).format == "PNG"
            png = base64.b64encode((out / path).read_bytes()).decode()
            assert page.count(png) == (2 if name == "memory" else 1), name
    assert results["success"]["deterministic"]["introspection_sigma"] == 0.0
    assert results["success"]["stochastic"]["introspection_sigma"] == 0.2
    first = results["explanations"]["deterministic"][0]
    assert first["why_not_action"] == "left"
    assert first["why"]["technical"].startswith(f"I moved {'south' if first['action'] == 'down' else 'east'}")
    assert set(first["why"]["human_like"]) == {"memory", "learning", "introspection"}
    assert "probability of reaching the goal" in first["why"]["human_like"]["memory"]
    assert first["why_not"]["counterfactual"]["memory"].startswith(
        "I did not move west because it has 0% probability")
    # 8 figures a task, the memory-based one twice (among (a)-(d) and beside the other two)
    assert page.count("data:image/png;base64,") == 18 and "Why did you not move west" in page
    assert "deterministic: success rate" in done.stdout


@pytest.mark.slow
def test_same_seed_gives_the_same_results(grid_run, tmp_path):
    manifest, out, _ = grid_run
    again = run_experiment(load_manifest(manifest), tmp_path / "again", log=lambda m: None)
    first = json.loads((out / "results.json").read_text())
    second = json.loads((tmp_path / "again" / "results.json").read_text())
    first.pop("timings"), second.pop("timings")
    assert first == second and again.results["seed"] == 4


def test_the_experiment_manifest_is_valid():
    manifest = load_manifest(Path(__file__).parents[3] / "experiments" / "gridworld.yaml")
    assert manifest.env.id == "gridworld" and manifest.tasks == ("deterministic", "stochastic")


def test_bad_manifest_gets_one_clear_message(tmp_path):
    # In-process: the CLI's one-line printing of a ManifestError is tested in test_cli.py.
    manifest = write(tmp_path / "bad.yaml", {**TINY, "agent": {"algoritm": "sarsa"}})
    with pytest.raises(ManifestError, match=r"agent.algoritm: unknown key \(did you mean "
                                            r"'algorithm'\?\)"):
        load_manifest(manifest)
