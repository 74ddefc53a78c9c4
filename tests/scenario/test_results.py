"""A scenario's results read back from a run's results.json (issue 27, row 2): its id by
the manifests' rule, every file path inside the run folder, and a field missing or of the
wrong type one line naming the scenario; checked on hand-made run folders."""

import copy
import json
import re

import pytest

from xar_pipeline.envs.keydoor import KeyDoorLayout
from xar_pipeline.errors import RunFolderError, StudyError
from xar_pipeline.scenario.results import ScenarioResult, read_scenarios
from xar_pipeline.studies.keydoor.world import KeyDoorWorld

WORLD = KeyDoorWorld(None)
ROOM = KeyDoorLayout(5, ((1, 1),), (2, 2))
CONDITION = {"scenes": [0], "missing": [], "unexpected": [], "fallback": False, "reason": "r",
             "model": "learned", "text": "I go.", "panels": ["panels/a/imp_1.png"],
             "crossed": [[1, 2]]}
SCENARIO = {"id": "a", "layout_id": ROOM.layout_id, "layout": ROOM.to_dict(), "query": [],
            "locations": {"key": [1, 1]}, "start_image": "panels/a_start.png",
            "conditions": {"imp": CONDITION}}


@pytest.fixture
def run(tmp_path):
    folder = tmp_path / "run"
    (folder / "panels" / "a").mkdir(parents=True)
    return folder


def scenarios_with(change):
    """results.json's scenarios, the first changed by ``change(scenario)``."""
    scenario = copy.deepcopy(SCENARIO)
    change(scenario)
    return {"scenarios": [scenario]}


def refused(run, results, says):
    with pytest.raises(StudyError) as raised:
        read_scenarios(results, WORLD, run, StudyError)
    message = str(raised.value)
    assert message.startswith(f"{run / 'results.json'}: scenarios[0]"), message
    assert "\n" not in message and says in message, message
    return message


def test_a_scenario_reads_back_as_written(run):
    (found,) = read_scenarios({"scenarios": [SCENARIO]}, WORLD, run, StudyError)
    assert (found.id, found.start_image, found.layout) == ("a", "panels/a_start.png", ROOM)
    assert found.conditions["imp"].panels == ("panels/a/imp_1.png",)
    assert json.loads(json.dumps(found.to_dict()))["conditions"]["imp"]["panels"] == [
        "panels/a/imp_1.png"]


@pytest.mark.parametrize("scenario_id", ["../../x", "/abs", '=HYPERLINK("http://x","y")',
                                         "a/b", "", 3])
def test_a_hostile_scenario_id_is_one_line_naming_the_field(run, scenario_id):
    results = scenarios_with(lambda s: s.update(id=scenario_id))
    assert refused(run, results, "").startswith(f"{run / 'results.json'}: scenarios[0].id")


@pytest.mark.parametrize("panel", ["/etc/hostname", "../../outside.png", "panels/../../x.png",
                                   "", None])
def test_a_panel_path_out_of_the_run_is_one_line_naming_the_field(run, panel):
    results = scenarios_with(lambda s: s["conditions"]["imp"].update(panels=[panel]))
    assert "scenarios[0].conditions.imp.panels[0]: got" in refused(run, results, "allowed")


def test_a_panel_that_links_out_of_the_run_is_refused(run):
    (run / "panels" / "a" / "imp_1.png").symlink_to("/etc/hostname")
    message = refused(run, {"scenarios": [SCENARIO]}, "leads out of")
    assert "conditions.imp.panels[0]" in message


def test_a_start_image_out_of_the_run_is_refused(run):
    results = scenarios_with(lambda s: s.update(start_image="/etc/hostname"))
    assert "scenarios[0].start_image: got '/etc/hostname'" in refused(run, results, "allowed")


def test_without_a_run_folder_the_paths_are_still_relative_and_without_dot_dot():
    bad = scenarios_with(lambda s: s.update(start_image="../x.png"))["scenarios"][0]
    with pytest.raises(RunFolderError, match=r"^scenario\.start_image: got '\.\./x\.png'"):
        ScenarioResult.from_dict(bad, WORLD)


@pytest.mark.parametrize("change, says", [
    (lambda s: s.pop("layout"), "missing 'layout'"),
    (lambda s: s.update(locations=[1, 2]), "not a scenario as xar writes it"),
    (lambda s: s.update(conditions=["imp"]), "conditions: got ['imp'] (a list)"),
    (lambda s: s.update(conditions={"../x": CONDITION}), "conditions: got '../x'; allowed: "
                                                          "wmimp, imp"),
    (lambda s: s["conditions"]["imp"].update(panels="panels/a/imp_1.png"),
     "conditions.imp.panels: got 'panels/a/imp_1.png' (a text); allowed: a list"),
    (lambda s: s["conditions"]["imp"].pop("crossed"), "missing 'crossed'"),
    (lambda s: s.update(layout={"size": "big"}), "scenarios[0]"),
])
def test_a_field_missing_or_of_the_wrong_type_is_one_line(run, change, says):
    refused(run, scenarios_with(change), says)


def test_scenarios_that_are_not_a_list_of_mappings_are_one_line(run):
    for results, says in (({"scenarios": {}}, "scenarios: got {} (a mapping); allowed: a list"),
                          ({}, "scenarios: missing"), ({"scenarios": [[]]}, "scenarios[0]: got")):
        with pytest.raises(StudyError, match=re.escape(f"results.json: {says}")):
            read_scenarios(results, WORLD, run, StudyError)


def test_two_scenarios_with_one_id_are_refused(run):
    with pytest.raises(StudyError, match=r"scenarios\[1\]\.id: got 'a' a second time"):
        read_scenarios({"scenarios": [SCENARIO, SCENARIO]}, WORLD, run, StudyError)
