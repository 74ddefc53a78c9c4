"""An agent that did not learn its task says so (issue 28, item 4): the threshold, and the
sentence every explanation of such a run opens with."""

from xar_pipeline.scenario.pipeline import LEARNED_AT, marked, not_learned


def test_an_agent_that_learned_says_nothing_more():
    assert not_learned({"success_rate": 0.97, "learned": True, "learned_at": LEARNED_AT}) is None
    assert not_learned({"success_rate": 0.97}) is None  # a run of an older xar
    assert marked("I go left.", None) == "I go left."


def test_an_agent_that_did_not_learn_says_so_with_its_figure():
    said = not_learned({"success_rate": 0.2, "learned": False, "learned_at": 0.95})
    assert said == ("I have not learned this task: I reach the goal in 20% of the rooms I was "
                    "not trained in (a robot that has learned it: at least 95%), so what "
                    "follows explains a robot that usually fails.")
    assert marked("I go left.", said) == f"{said} I go left."


def test_learned_means_at_least_95_percent_of_held_out_episodes():
    assert LEARNED_AT == 0.95
