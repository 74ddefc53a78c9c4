"""`xar ask`: questions to finished runs of the key/door study, the grid world and the pet
robot, with no retraining."""

import dataclasses
import json
import shutil
from pathlib import Path

import pytest

from xar_pipeline.ask import AskError, open_run, parse_question, question_text
from xar_pipeline.envs.keydoor import KeyDoorLayout
from xar_pipeline.errors import XarError
from xar_pipeline.present.conditions import CONDITIONS
from xar_pipeline.run import load_manifest, run_experiment
from xar_pipeline.studies.keydoor.world import KeyDoorWorld

from tests.cli import xar

ROOM = KeyDoorLayout(5, ((1, 1),), (2, 2))  # the tiny manifest's scenario room
#: the key/door world, for what the questions are read with (no manifest needed for that)
WORLD = KeyDoorWorld(None)
EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"


@pytest.fixture
def run_copy(tiny_run, tmp_path):
    """A copy of the tiny key/door run (conftest.py): asking writes into the run folder."""
    return Path(shutil.copytree(tiny_run, tmp_path / "out"))


# -- the question grammar ------------------------------------------------------------------

@pytest.mark.parametrize("text, kind, state, action, rather", [
    ("why not left at (1,2) facing north?", "why_not", (1, 2, 3, 0, 0), "left", None),
    ("Why forward at (1,3) facing north with the key?", "why", (1, 3, 3, 1, 0), "forward", None),
    ("why right rather than forward at (1,2) facing east", "why", (1, 2, 0, 0, 0), "right",
     "forward"),
    ("why open instead of pickup at (1,2) facing east with the key, door open?", "why",
     (1, 2, 0, 1, 1), "open", "pickup"),
])
def test_questions_are_read_with_what_the_user_expected(text, kind, state, action, rather):
    question = parse_question(text, ROOM, WORLD)
    assert (question.kind, question.state, question.action, question.rather_than) == (
        kind, state, action, rather)
    expected = {"why_not": action, "why": rather}[kind]
    assert (question.expected.action if question.expected else None) == expected
    assert parse_question(question.text, ROOM, WORLD) == question  # its text reads back


@pytest.mark.parametrize("text, says", [
    ("why not jump at (1,2)?", "action 'jump' does not exist"),
    ("why right rather than fly at (1,2)?", "action 'fly' does not exist"),
    ("why not left at (0,0)?", "on a wall cell"),
    ("why not left at (3,1) facing east?", "cannot occur"),        # right of the closed door
    ("why not left at (1,2) facing east, door open?", "cannot occur"),  # open without the key
    ("why not left at (1,2) facing up?", "direction 'up'"),
    ("why not left rather than right at (1,2)?", "asks two things"),
    ("why left rather than left at (1,2)?", "rather than itself"),
    ("tell me about the key", "expected a why or why-not question"),
    ("why not left at (1,2)" + " " * 300, "too long"),
])
def test_bad_questions_get_one_line_naming_what_is_wrong(text, says):
    with pytest.raises(AskError, match=says) as caught:
        parse_question(text, ROOM, WORLD)
    assert "\n" not in str(caught.value)


def test_question_text_from_the_page_s_controls():
    def text(kind, action, x, y, direction, key=False, door_open=False, rather_than=None):
        where = WORLD.form_words(ROOM, x, y, direction, key, door_open)
        return question_text(kind, action, where, rather_than)

    assert text("why_not", "left", 2, 3, "east", key=True, door_open=True) == (
        "why not left at (2,3) facing east with the key, door open?")
    assert text("why", "right", 1, 2, "north", rather_than="forward") == (
        "why right rather than forward at (1,2) facing north?")
    with pytest.raises(AskError, match="kind"):
        text("how", "left", 1, 2, "east")


# -- asking a key/door run -----------------------------------------------------------------

def test_an_answer_has_every_condition_its_panels_and_the_user_s_map(run_copy):
    asker = open_run(run_copy)
    assert asker.scenarios == ("a",) and asker.conditions == CONDITIONS
    room = asker.room()
    assert room["size"] == 5 and room["cells"][1][1] == "key" and room["cells"][2][2] == "door"
    assert room["cells"][3][3] == "goal" and room["cells"][0][0] == "wall"
    first = asker.ask("why not left at (1,2) facing north?", session="s")
    assert set(first.conditions) == set(CONDITIONS) and first.sentence
    assert first.plan[0].state == (1, 2, 3, 0, 0) and first.plan[-1].terminated
    for found in first.conditions.values():
        assert all((run_copy / p).is_file() and (run_copy / p).stat().st_size > 0
                   for p in found["panels"])
    assert first.user_model["queries"] == [{"state": [1, 2, 3, 0, 0], "action": "left",
                                            "words": "at (1,2) facing north"}]
    second = asker.ask("why right rather than pickup at (1,2) facing north?", session="s",
                       condition="all")
    assert second.number == 2 and second.condition == "all"
    assert [q["action"] for q in second.user_model["queries"]] == ["left", "pickup"]
    # a plain "why" says nothing of the user's map; another session starts anew
    assert asker.ask("why forward at (1,3) facing north?", session="t").user_model is None
    session = json.loads((run_copy / "ask" / "s" / "session.json").read_text())
    assert [q["scenario"] for q in session["questions"]] == ["a", "a"]
    answer = json.loads(json.dumps(second.to_dict()))  # JSON as --json prints it
    assert answer["sentence"] == second.conditions["all"]["text"]
    # a new asker of the same folder goes on with the session's questions
    third = open_run(run_copy).ask("why not forward at (1,3) facing north?", session="s")
    assert third.number == 3 and len(third.user_model["queries"]) == 3


def test_the_same_question_gets_the_same_answer(run_copy):
    asker = open_run(run_copy)
    one = asker.ask("why not forward at (1,2) facing north?", session="x")
    two = open_run(run_copy).ask("why not forward at (1,2) facing north?", session="y")
    assert one.conditions["all"]["text"] == two.conditions["all"]["text"]
    assert one.user_model["estimate"] == two.user_model["estimate"]


@pytest.mark.parametrize("kwargs, says", [
    ({"scenario": "zz"}, "scenario 'zz' is not one of this run's: a"),
    ({"condition": "best"}, "condition: got 'best'; allowed: wmimp"),
    ({"session": "../up"}, "session: got '../up'"),
])
def test_bad_options_are_one_line(run_copy, kwargs, says):
    with pytest.raises(AskError, match=says.replace("(", r"\(")):
        open_run(run_copy).ask("why not left at (1,2) facing north?", **kwargs)


def test_a_folder_that_cannot_be_asked_says_why(run_copy, tmp_path):
    with pytest.raises(AskError, match="no such run folder"):
        open_run(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(AskError, match="holds no results.json"):
        open_run(tmp_path / "empty")
    (run_copy / "policy.zip").unlink()
    with pytest.raises(AskError, match="policy.zip: missing"):
        open_run(run_copy)
    (run_copy / "results.json").write_text("{not json")
    with pytest.raises(AskError, match="results.json: not JSON"):
        open_run(run_copy)


def test_xar_ask_prints_the_answer_or_one_line(run_copy):
    done = xar("ask", run_copy, "why not left at (1,2) facing north?", "--json")
    assert done.returncode == 0, done.stderr
    answer = json.loads(done.stdout)
    assert answer["kind"] == "why_not" and set(answer["conditions"]) == set(CONDITIONS)
    bad = xar("ask", run_copy, "why not jump at (1,2)?")
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert bad.stderr.strip().splitlines() == [bad.stderr.strip()]
    assert bad.stderr.startswith("xar: error: question 'why not jump at (1,2)?'")


# -- the grid world and the pet robot --------------------------------------------------------

def test_the_grid_world_answers_with_its_probabilities_of_success(grid_run):
    asker = open_run(grid_run)
    assert asker.scenarios == ("deterministic", "stochastic")
    results = json.loads((grid_run / "results.json").read_text())
    said = results["explanations"]["deterministic"][0]  # the run's own answer at (0,0)
    why_not = asker.ask(f"why not {said['why_not_action']} at (0,0)?")
    assert why_not.technical == said["why_not"]["technical"]
    assert why_not.by_method == said["why_not"]["counterfactual"]
    why = asker.ask(f"why {said['action']} at (0,0)?", scenario="deterministic")
    assert why.by_method == said["why"]["human_like"]
    # asking why of the action it does not take answers why not, and says so
    flipped = asker.ask(f"why {said['why_not_action']} at (0,0)?")
    assert flipped.sentence.startswith("I do not move") and "probability" in flipped.sentence
    with pytest.raises(AskError, match="state '.9,9.' is not one the robot acts in"):
        asker.ask("why left at (9,9)?")
    with pytest.raises(AskError, match="condition"):
        asker.ask("why left at (0,0)?", condition="wmimp")


@pytest.mark.slow
def test_the_pet_robot_answers_with_its_survival_reasons(tmp_path):
    manifest = load_manifest(EXPERIMENTS / "petrobot_survival.yaml")
    manifest = dataclasses.replace(manifest, agent=dataclasses.replace(
        manifest.agent, episodes=300, eval_episodes=3))
    run_experiment(manifest, tmp_path / "out", log=lambda m: None)
    asker = open_run(tmp_path / "out")
    said = json.loads((tmp_path / "out" / "results.json").read_text())["explanations"][0]
    state = said["state"]
    assert asker.ask(f"why {said['action']} at {state}?").sentence == said["why"]
    assert asker.ask(f"why not {said['other']} at {state}?").sentence == said["why_not"]
    assert asker.ask(f"why {said['action']} at {state}?").cost == said["cost"]
    with pytest.raises(AskError, match="action 'sleep' does not exist"):
        asker.ask(f"why sleep at {state}?")


def test_asked_from_the_scenario_s_own_state_the_robot_explains_as_the_run_did(run_copy):
    results = json.loads((run_copy / "results.json").read_text())
    run_scenes = results["scenarios"][0]["scenes"]
    answer = open_run(run_copy).ask("why forward at (1,3) facing north?")  # the query state
    asked = [s.to_dict() for s in answer.scenes]
    assert len(asked) == len(run_scenes)
    for mine, run in zip(asked, run_scenes):
        assert mine.pop("monte_carlo") is None  # an answer has no Monte Carlo check
        run.pop("monte_carlo")
        # the policy's float32 probabilities can differ in the last bit with their batch
        assert mine.pop("importance_policy") == pytest.approx(run.pop("importance_policy"),
                                                              abs=1e-6)
        assert mine == run


def test_a_question_that_fails_is_not_part_of_the_session(run_copy):
    shutil.rmtree(run_copy / "world_models")
    with pytest.raises(XarError, match="learned.graphml"):
        open_run(run_copy).ask("why not left at (1,2) facing north?", session="s")
    assert not (run_copy / "ask" / "s" / "session.json").exists()


@pytest.mark.parametrize("content", ['{"questions": [1]}', '{"questions": [{"scenario": "a"}]}',
                                     '{"questions": [{"text": "hello", "scenario": "a"}]}',
                                     '{"questions": [{"text": "why left at (1,2)?", '
                                     '"scenario": "gone"}]}', "[]", "{"])
def test_a_damaged_session_is_one_line_and_stays_as_it_was(run_copy, content):
    path = run_copy / "ask" / "s" / "session.json"
    path.parent.mkdir(parents=True)
    path.write_text(content)
    with pytest.raises(AskError, match="session.json: not (a session of this run|JSON) .*"
                                       "delete it"):
        open_run(run_copy).ask("why not left at (1,2) facing north?", session="s")
    assert path.read_text() == content


def test_the_direct_answer_says_why_an_action_would_change_nothing():
    from xar_pipeline.ask.questions import Question
    from xar_pipeline.ask.scenario import ScenarioAsker

    asker = ScenarioAsker.__new__(ScenarioAsker)  # the direct answer needs only the world
    asker.world = WORLD

    def direct(kind, state, asked, first):
        return asker._direct(ROOM, Question(kind, state, asked), first)

    assert direct("why_not", (1, 2, 3, 0, 0), "forward", "pickup") == (
        "I would pick up the key there, not go forward: the key ahead is in the way.")
    assert direct("why_not", (1, 3, 0, 0, 0), "open", "left") == (
        "I would turn left there, not open: there is no door ahead.")
    assert direct("why_not", (1, 2, 0, 0, 0), "open", "left") == (
        "I would turn left there, not open the door: I have no key.")
    assert direct("why_not", (1, 2, 0, 1, 0), "pickup", "open") == (
        "I would open the door there, not pick up: I already hold a key.")
    assert direct("why_not", (1, 3, 3, 0, 0), "left", "forward") == (
        "I would go forward there, not turn left.")
    assert direct("why_not", (1, 3, 3, 0, 0), "forward", "forward") == (
        "I would go forward there: that is my first step.")
    assert direct("why", (1, 2, 3, 0, 0), "pickup", "pickup") == "I pick up the key there."


def test_the_grid_world_s_choice_is_the_run_s_in_every_cell(grid_run):
    asker = open_run(grid_run)
    greedy = json.loads((grid_run / "results.json").read_text())["policy"]["greedy_actions"]
    for task, actions in greedy.items():
        for state, action in actions.items():
            answer = asker.ask(f"why {action} at {state}?", scenario=task)
            assert not answer.sentence.startswith("I do not"), (task, state, answer.sentence)
