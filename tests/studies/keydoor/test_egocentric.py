"""The key/door room with ``env.observation: egocentric`` end to end, on a tiny budget: PPO on
MiniGrid's 7x7 image, kernel SHAP on its 49 cells, concepts named from MiniGrid's objects,
importance, the six conditions, their panels and sentences, and the report."""

import json

import pytest

from xar_pipeline.run import parse_manifest, run_experiment

from tests.tiny_manifest import TINY

pytestmark = pytest.mark.slow  # trains PPO (24,576 steps) and runs the study


@pytest.fixture(scope="module")
def egocentric_run(tmp_path_factory):
    # 24,576 steps instead of 2,048: a policy that reaches the goal (sampled success 1.0 on
    # the tiny run; 8,192 steps gave 0.1 and at times no plan at all), so a short plan (SHAP
    # on 49 cells is most of the run)
    data = {**TINY, "env": {**TINY["env"], "observation": "egocentric"},
            "training": {**TINY["training"], "total_timesteps": 24576}}
    manifest = parse_manifest(data, "tiny-egocentric")
    out = tmp_path_factory.mktemp("egocentric") / "out"
    run_experiment(manifest, out, log=lambda *_: None)
    return out, json.loads((out / "results.json").read_text())


def test_scenes_have_concepts_on_the_cells_of_the_view(egocentric_run):
    _, results = egocentric_run
    (scenario,) = results["scenarios"]
    scenes = scenario["scenes"]
    assert scenes and scenes[-1]["next_state"][:2] == [3, 3]  # the plan ends at the goal
    assert all(s["concept"]["name"] for s in scenes)
    features = {c["feature"] for s in scenes for c in s["concept"]["changes"]}
    assert features and all(f.startswith("view_") for f in features)
    named = [s["concept"]["name"] for s in scenes if s["concept"]["changes"]]
    assert named and "no change that matters to the policy" not in named
    for scene in scenes:  # where the concept holds the cell acted on, its name says the act
        cells = {c["feature"] for c in scene["concept"]["changes"]}
        if scene["action"] == "pickup" and scene["state"] != scene["next_state"] and cells:
            assert scene["concept"]["name"] == "pick up the yellow key"
        if scene["terminated"] and "view_3_5" in cells:
            assert scene["concept"]["name"] == "reach the goal"
    assert all(s["measure"] == "replan" and 0 <= s["importance_replan"] <= s["best_reward"]
               for s in scenes)


def test_every_condition_has_its_panels_and_sentence(egocentric_run):
    out, results = egocentric_run
    (scenario,) = results["scenarios"]
    conditions = scenario["conditions"]
    assert list(conditions) == ["wmimp", "imp", "compwm", "incompwm", "random", "all"]
    assert conditions["all"]["scenes"] == [s["step"] for s in scenario["scenes"]]
    for condition in conditions.values():
        assert condition["text"]
        assert len(condition["panels"]) == len(condition["scenes"])
        assert all((out / p).is_file() for p in condition["panels"])
    assert "pick up the yellow key" in (out / "report.html").read_text() or not any(
        s["action"] == "pickup" and s["concept"]["changes"] for s in scenario["scenes"])


def test_simulated_observers_read_the_maps_through_the_egocentric_view(egocentric_run):
    _, results = egocentric_run
    by_condition = results["evaluation"]["observers"]["exact"]["by_condition"]
    assert set(by_condition) == {"wmimp", "imp", "compwm", "incompwm", "random", "all"}
    assert all(0 <= c["expected_accuracy"] <= 1 for c in by_condition.values())
