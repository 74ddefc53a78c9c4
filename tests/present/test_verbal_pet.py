"""The pet robot's sentences, word for word."""

from xar_pipeline.present.verbal import (
    PET_WORDS,
    a_percent,
    battery_situation,
    behaviour_situation,
    blocking_cost,
    survival_why,
)

PLAY, CHARGE = PET_WORDS["play"], PET_WORDS["charge"]


def test_a_percent_reads_aloud():
    assert [a_percent(p) for p in (0.12, 0.8, 0.08, 0.11, 0.185, 0.018, 1.0)] == [
        "a 12%", "an 80%", "an 8%", "an 11%", "an 18.5%", "a 1.8%", "a 100%"]


def test_survival_why_by_chance_of_keeping_alive():
    at_2 = battery_situation(2, charging=False)
    assert survival_why(CHARGE, PLAY, at_2, 1.0, 0.12, rewarded=False) == (
        "I went to the charger because, with my battery at 2, playing on has only a 12% chance "
        "of keeping me alive, against 100% for going to the charger.")


def test_survival_why_when_the_charger_is_out_of_reach_or_both_are_safe():
    at_0 = battery_situation(0, charging=False)
    assert survival_why(PLAY, CHARGE, at_0, 0.0, 0.0, rewarded=True) == (
        "I played because, with my battery at 0, I cannot reach the charger in time: going to "
        "the charger has a 0% chance of keeping me alive, so I play while I can.")
    docked = battery_situation(9, charging=True)
    assert survival_why(PLAY, CHARGE, docked, 0.8, 1.0, rewarded=True) == (
        "I played because, at the charger, with my battery at 9, playing on still has an 80% "
        "chance of keeping me alive (going to the charger: 100%), and only playing earns me a "
        "reward.")
    assert survival_why(CHARGE, PLAY, battery_situation(5, False), 0.5, 0.9,
                        rewarded=False).startswith("I went to the charger because my Q-values "
                                                   "favour it, although")


def test_situations_and_costs():
    assert battery_situation(2, False, "your") == "with your battery at 2"
    assert battery_situation(9, True) == "at the charger, with my battery at 9"
    assert behaviour_situation("shaking the paw") == "after shaking the paw"
    assert behaviour_situation(None) == "to start with"
    assert blocking_cost(PET_WORDS["shake"], "to start with", 568.3, "seconds of stroking") == (
        "If I could not shake the paw to start with, I would expect 568 seconds of stroking "
        "less (discounted).")
