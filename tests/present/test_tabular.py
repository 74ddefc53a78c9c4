"""The tabular why / why-not explainer: which actions it answers about, and what it says."""

import numpy as np

from xar_pipeline.envs.gridworld import ACTION_NAMES, DIRECTIONS
from xar_pipeline.present.tabular import Known, Vocabulary, explain, labelled_table
from xar_pipeline.present.verbal import ActionWords, never_tried

DOWN, UP, RIGHT, LEFT = range(4)
WORDS = {name: ActionWords(f"move {d}", f"moved {d}", f"moving {d}")
         for name, d in zip(ACTION_NAMES, DIRECTIONS)}
GRID = Vocabulary(ACTION_NAMES, WORDS, "reaching the goal")
METHODS = ("memory", "learning", "introspection")
WHERE = "at (0,0)"


def known(q, p_memory, taken=(10, 10, 10, 10), p_learning=None, p_introspection=None,
          allowed=None):
    p = {"memory": p_memory, "learning": p_learning or p_memory,
         "introspection": p_introspection or p_memory}
    return Known(np.array(q), {m: np.array(v) for m, v in p.items()},
                 np.array(taken) > 0, None if allowed is None else np.array(allowed))


# East has the higher Q, south the higher memory-based P_s: the agent chose by Q, so an
# answer about south must not call it the less likely one.
TALK = dict(q=[0.409, -0.794, 0.425, -0.850], p_memory=[0.952, 0.0, 0.939, 0.0],
            taken=(1000, 500, 1000, 500))


def test_the_default_alternative_is_the_runner_up_by_q_and_no_answer_argues_against_itself():
    got = explain(known(**TALK, p_learning=[0.5, 0.0, 0.9, 0.95]), GRID, WHERE)
    assert (got.action, got.other) == ("right", "down")
    assert got.question == "Why did you move east at (0,0)?"
    assert got.why_not_question == "Why did you not move south at (0,0)?"
    # The talk's form ("because it has 95.2% ..., instead moving east has 93.9%") would give
    # the higher probability as the reason against south.
    assert got.why_not["memory"] == (
        "I did not move south although it has 95.2% probability of reaching the goal, against "
        "93.9% for moving east: I chose by Q-value, 0.425 for moving east and 0.409 for moving "
        "south.")
    assert got.why["memory"].startswith("I moved east because it has the highest Q-value (0.425)")
    # Learning-based: south (0.5) is below east (0.9), so the talk's form; but west (0.95),
    # not the one asked about, beats east, so the "why" gives Q as the reason.
    assert got.why_not["learning"].startswith("I did not move south because it has 50% probability")
    assert "although moving west has 95%" in got.why["learning"]
    assert got.technical == "I moved east because it has a Q-value of 0.425."
    assert got.why_not_technical == ("I did not move south because it has a Q-value of 0.409, "
                                     "while moving east has a Q-value of 0.425.")


def test_the_default_alternative_follows_q_not_memory():
    # Q's runner-up (south), not the likeliest by memory (west), which Q ranks last.
    state = known(q=[0.3, 0.1, 0.5, -0.2], p_memory=[0.4, 0.2, 0.9, 0.6])
    got = explain(state, GRID, WHERE)
    assert got.other == "down"
    for method in METHODS:
        assert got.why_not[method].startswith("I did not move south because it has 40% probability")
    # Asking about the chosen action itself falls back to the default; another is answered.
    assert explain(state, GRID, WHERE, asked=RIGHT).other == "down"
    assert explain(state, GRID, WHERE, asked=LEFT).other == "left"


def test_an_alternative_never_tried_still_gets_a_why():
    state = known(**{**TALK, "taken": (1000, 500, 1000, 0)})
    got = explain(state, GRID, WHERE, asked=LEFT)
    assert got.why_untried is None
    assert got.technical == "I moved east because it has a Q-value of 0.425."
    assert set(got.why) == set(METHODS)
    assert got.why_not == {}
    assert got.why_not_untried == ("I never tried to move west at (0,0) while learning, so I "
                                   "cannot say how likely it is to succeed.")
    assert got.to_dict()["why_not"] == {"technical": got.why_not_untried}
    # The default alternative prefers the actions tried.
    assert explain(state, GRID, WHERE).other == "down"


def test_a_chosen_action_never_tried_cannot_be_explained_either_way():
    got = explain(known(**{**TALK, "taken": (1000, 500, 0, 500)}), GRID, WHERE)
    assert got.action == "right"
    said = ("I never tried to move east at (0,0) while learning, so I cannot say how likely it "
            "is to succeed.")
    assert (got.why_untried, got.why_not_untried, got.why, got.why_not) == (said, said, {}, {})
    assert got.to_dict()["why"] == got.to_dict()["why_not"] == {"technical": said}


def test_only_allowed_actions_are_chosen_or_answered_about():
    # Right has the highest Q but is not allowed: down is chosen, left (next by Q) the other;
    # right, asked about but not allowed, is not answered.
    state = known(q=[0.3, 0.2, 0.9, 0.25], p_memory=[0.5, 0.4, 0.9, 0.3],
                  allowed=[True, True, False, True])
    got = explain(state, GRID, WHERE, asked=RIGHT)
    assert (got.action, got.other) == ("down", "left")
    # The "why" compares with the allowed tried actions only: not with right's 90%.
    assert got.why["memory"] == ("I moved south because it has a 50% probability of reaching "
                                 "the goal.")


class Pet(Vocabulary):
    """A study with answers of its own (the pet robot's form): the technical answer where the
    chosen action is not the likelier, and nothing without the other action's experience."""

    def why(self, chosen, other, tried_others, where):
        if not other.tried:
            return never_tried(other.words, where)
        return f"I {chosen.words.past} {where}: {chosen.name} {chosen.p:.2f}, {other.p:.2f}."

    def why_not(self, other, chosen, where):
        return f"I did not {other.words.base} {where}: {other.q:.3f} < {chosen.q:.3f}."


def test_a_study_says_its_own_answers_and_asks_in_its_own_words():
    pet = Pet(ACTION_NAMES, WORDS, "being stroked")
    got = explain(known(**TALK), pet, "with my battery at 2", asked_where="with your battery at 2")
    assert got.question == "Why did you move east with your battery at 2?"
    assert got.why["memory"] == "I moved east with my battery at 2: right 0.94, 0.95."
    assert got.why_not["memory"] == "I did not move south with my battery at 2: 0.409 < 0.425."
    untried = explain(known(**{**TALK, "taken": (0, 500, 1000, 500)}), pet, "here", asked=DOWN)
    assert untried.why["memory"] == untried.why_not_untried == (
        "I never tried to move south here while learning, so I cannot say how likely it is to "
        "succeed.")



def test_a_labelled_table_names_rows_and_columns_and_leaves_out_what_is_undefined():
    table = np.array([[0.5, np.nan], [2.0, 3.0], [7.0, 8.0]])
    tried = np.array([[True, True], [False, True], [True, True]])
    rows = {"(1,0)": 1, "(0,0)": 0}  # in this order, row 2 left out
    assert labelled_table(table, rows, ("down", "up"), tried) == {
        "(1,0)": {"down": None, "up": 3.0}, "(0,0)": {"down": 0.5, "up": None}}
    assert list(labelled_table(table, rows, ("down", "up"))) == ["(1,0)", "(0,0)"]
    assert labelled_table(table, rows, ("down", "up"))["(1,0)"] == {"down": 2.0, "up": 3.0}
