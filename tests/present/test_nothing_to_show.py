"""Every condition says something: the sentences of a condition that picks no scene, and the
report showing them without panels."""

import pytest
from PIL import Image

from xar_pipeline.present import explain_scenario
from xar_pipeline.envs.keydoor import KeyDoorLayout
from xar_pipeline.present.report import render
from xar_pipeline.present.verbal import NO_PLAN, NOTHING_TO_SHOW
from xar_pipeline.scenario.report import scenario_sections
from xar_pipeline.studies.keydoor.world import KeyDoorWorld
from xar_pipeline.scenario.results import (
    ConditionResult,
    MapEstimate,
    ScenarioResult,
    UserModelResult,
)

from tests.present.scenes import model_view
from tests.present.test_conditions import AGENT_ROOM, SCENES, USER_ROOM

SAME_MAP = ("As far as I can tell we have the same map of this room, so I have nothing to "
            "point out.")
NO_USER = ("I do not know how you picture this room, so I cannot point out where your map "
           "differs from mine.")
NOT_IMPORTANT = ("No step of my plan from here stands out as important, so I have no scene to "
                 "point out.")


def said(tmp_path, scenes, user):
    ideal = model_view(AGENT_ROOM)
    explanations = explain_scenario(scenes, AGENT_ROOM.room, ideal, ideal, user, {}, tmp_path,
                                    seed=0, depiction=KeyDoorWorld(None))
    return {c: (e.text, e.scenes, e.panel_paths, choice)
            for c, (e, choice) in explanations.items()}


def unimportant(scenes):
    return [s.__class__(**{**s.__dict__, "important": False}) for s in scenes]


def test_the_wording_is_the_one_place_the_tests_read():
    assert set(NOTHING_TO_SHOW.values()) == {SAME_MAP, NO_USER, NOT_IMPORTANT}


@pytest.mark.parametrize("condition", ["compwm", "incompwm"])
def test_a_user_with_the_robots_map_is_told_so(tmp_path, condition):
    text, scenes, panels, _ = said(tmp_path, SCENES, model_view(AGENT_ROOM))[condition]
    assert (text, scenes, panels) == (SAME_MAP, (), ())


def test_without_a_user_model_the_user_conditions_say_the_robot_does_not_know(tmp_path):
    explanations = said(tmp_path, SCENES, None)
    for condition in ("wmimp", "compwm", "incompwm"):
        assert explanations[condition][:3] == (NO_USER, (), ())
    # the others still show their scene
    assert explanations["imp"][0] == "I am going to get the key at (1,1)."


def test_without_an_important_scene_imp_and_a_fallen_back_wmimp_say_so(tmp_path):
    explanations = said(tmp_path, unimportant(SCENES), model_view(USER_ROOM))
    assert explanations["imp"][:3] == (NOT_IMPORTANT, (), ())
    text, scenes, _, choice = explanations["wmimp"]
    assert choice.fallback and (text, scenes) == (NOT_IMPORTANT, ())
    # compwm does not need an important scene: it still points at the first difference
    assert explanations["compwm"][1] and explanations["compwm"][0] not in NOTHING_TO_SHOW.values()


def test_without_a_plan_every_condition_says_it_has_none(tmp_path):
    explanations = said(tmp_path, [], model_view(USER_ROOM))
    assert {c: e[0] for c, e in explanations.items()} == {c: NO_PLAN for c in explanations}


def test_the_report_shows_the_sentence_of_a_condition_without_panels(tmp_path):
    Image.new("RGB", (4, 4), "white").save(tmp_path / "start.png")
    explanations = said(tmp_path, SCENES, model_view(AGENT_ROOM))
    conditions = {c: ConditionResult(choice, text,
                                     tuple(str(p.relative_to(tmp_path)) for p in panels), ())
                  for c, (text, _, panels, choice) in explanations.items()}
    assert conditions["compwm"].panels == () and conditions["imp"].panels
    page = render("t", scenario_sections(ScenarioResult("s", AGENT_ROOM, AGENT_ROOM.layout_id, (), {}, "start.png",
                                                        conditions=conditions), tmp_path))
    compwm = page.split("compwm: first scene that differs")[1].split("<h3>")[0]
    assert SAME_MAP.replace("'", "&#x27;") in compwm
    assert '<div class="strip">' not in compwm
    assert "no scene shown: no scene differs" in compwm


def test_the_user_model_table_names_the_estimate_used(tmp_path):
    Image.new("RGB", (4, 4), "white").save(tmp_path / "start.png")
    a, b = KeyDoorLayout(5, ((1, 1),), (2, 2)), KeyDoorLayout(5, ((1, 3),), (2, 2))
    user = UserModelResult(b, "posterior", "key", 3, (), {
        "cav": MapEstimate(a, False), "posterior": MapEstimate(b, True),
        "and_search": MapEstimate(None, False)})
    page = render("t", scenario_sections(ScenarioResult("s", AGENT_ROOM, AGENT_ROOM.layout_id, (), {}, "start.png",
                                                        user_model=user), tmp_path))
    rows = [r.split("</tr>")[0] for r in page.split("<tr>")[2:]]
    assert len(rows) == 4
    assert "true" in rows[0]
    assert "(the paper&#x27;s)" in rows[1] and "the one used" not in rows[1] and ">no<" in rows[1]
    assert "the one used" in rows[2] and "keys [[1, 3]]" in rows[2] and ">yes<" in rows[2]
    assert "AND-search" in rows[3] and ">none<" in rows[3]
