"""MiniGrid, whole: one finished run of the real manifest experiments/minigrid_doorkey.yaml
(PPO on MiniGrid-DoorKey-6x6, two scenarios, a user model and simulated observers) goes
through everything a key/door run does, by the same code:

1. ``xar ask`` from the terminal: ten questions (why, why not, why A rather than B) in both
   scenarios, with the key carried and the door open, one session whose estimate of the
   user's map is reported; bad questions are one line each;
2. the ask page in a real browser (the system Chromium, headless, as tests/ask/test_browser.py
   drives it): the MiniGrid room drawn, a click and "Why not?" answered, the text box
   answered, every panel loaded, an impossible state on the error line;
3. ``xar study`` of the run taken by one participant clicking through every page, as in
   tests/user_study/test_browser.py, and ``xar study export``;
4. the report's simulated Table 1 and ``evaluation.observers`` in results.json.

A bug this found that issue "Honest about any agent" takes on is ``xfail(strict=True)`` at
the end, with its reason: once fixed, the test passes, strict makes that a failure, and the
mark is removed.

The run is made once for the module (PPO training takes minutes: slow), then only read and
asked: each test asks in a session of its own.

Room of scenario seed-0 (env seed 0; x along, y down)::

    W W W W W W
    W . . D . W      D the yellow door (3,1), K the yellow key (2,3), G the goal (4,4)
    W . . W . W      the agent starts at (1,3) facing south
    W v K W . W
    W . . W G W
    W W W W W W

Scenario seed-1 (env seed 1): the key at (1,1), the door at (2,1), the goal at (4,4), the
agent at (1,4) facing north.
"""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.user_study.test_browser import Participant, assert_no_errors, stored, take_part
from xar_pipeline.ask.server import create_app, running
from xar_pipeline.present.conditions import CONDITIONS

pytestmark = pytest.mark.slow

MANIFEST = Path(__file__).resolve().parents[3] / "experiments" / "minigrid_doorkey.yaml"
ENV = "MiniGrid-DoorKey-6x6-v0"
KEY, DOOR = " carrying the yellow key", ", with the yellow door open"
#: an answer on a loaded machine: DoorKey's plans are long, each scene explained and drawn
ASK_TIMEOUT_S = 900
ANSWER_TIMEOUT_MS = 300_000
PANELS_LOADED = "[...document.querySelectorAll('#conditions img')].every(i => i.complete)"
SENTENCE_SHOWN = "document.getElementById('sentence').textContent.trim().length > 0"

#: asked in scenario seed-0, one session
SEED_0 = [
    "why not pickup at (1,2) facing north?",  # the manifest's own query
    "why pickup at (1,3) facing east?",  # the key ahead
    f"why toggle at (2,1) facing east{KEY}?",  # the closed door ahead, the key carried
    f"why forward rather than left at (2,1) facing east{KEY}{DOOR}?",
    f"why not left at (3,1) facing east{KEY}{DOOR}?",  # in the open doorway
    f"why right rather than forward at (4,1) facing east{KEY}{DOOR}?",  # a wall ahead
    f"why not forward at (4,3) facing south{KEY}{DOOR}?",  # the goal ahead
]
#: in scenario seed-1 (no user model in the manifest), a session of its own
SEED_1 = [
    "why pickup at (1,2) facing north?",  # the key ahead
    f"why not forward at (1,1) facing east{KEY}?",  # the closed door ahead
]
#: the one question asked without --json: the answer as a person reads it
TEXT_QUESTION = f"why not right at (4,2) facing south{KEY}{DOOR}?"


def xar(*args, stdin: str | None = None, timeout: float = ASK_TIMEOUT_S
        ) -> subprocess.CompletedProcess:
    """``xar ARGS...`` as tests/cli.py runs it, with standard input and one torch thread."""
    return subprocess.run([sys.executable, "-m", "xar_pipeline.cli", *map(str, args)],
                          input=stdin, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    """``xar run experiments/minigrid_doorkey.yaml``, once: PPO trained on DoorKey-6x6."""
    out = tmp_path_factory.mktemp("minigrid-doorkey") / "doorkey"
    done = xar("run", MANIFEST, "--out", out, timeout=3600)
    assert done.returncode == 0, done.stderr[-3000:]
    return out


@pytest.fixture(scope="module")
def results(run) -> dict:
    return json.loads((run / "results.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def shots(tmp_path_factory) -> Path:
    """Where the browser tests leave screenshots of the pages, for a person to look at."""
    return tmp_path_factory.mktemp("shots")


def assert_whole(answer: dict, run: Path) -> None:
    """Every condition's sentence, each panel a file of the run folder's ask/ session."""
    assert list(answer["conditions"]) == list(CONDITIONS), answer["question"]
    for name, condition in answer["conditions"].items():
        assert condition["text"].strip(), (answer["question"], name)
        for panel in condition["panels"]:
            assert panel.startswith(f"ask/{answer['session']}/{answer['number']}/"), panel
            assert (run / panel).is_file() and (run / panel).stat().st_size > 0, panel
    # every scene of the plan is drawn for "all"
    assert len(answer["conditions"]["all"]["panels"]) == len(answer["scenes"]) > 0
    assert answer["sentence"] == answer["conditions"][answer["condition"]]["text"]
    assert answer["direct"].startswith("I ")
    assert answer["plan"] and answer["plan"][0]["state"] == answer["state"]


def ask_lines(run: Path, questions: list[str], *options: str) -> subprocess.CompletedProcess:
    """``xar ask RUN OPTIONS`` with ``questions`` on standard input, one a line."""
    return xar("ask", run, *options, stdin="".join(q + "\n" for q in questions))


# -- 1. from the terminal ----------------------------------------------------------------------

def test_ten_questions_from_the_terminal(run, results):
    assert [s["id"] for s in results["scenarios"]] == ["seed-0", "seed-1"]
    first = ask_lines(run, SEED_0, "--scenario", "seed-0", "--session", "terminal", "--json")
    assert first.returncode == 0, first.stderr
    answers = [json.loads(line) for line in first.stdout.splitlines()]
    assert [a["question"] for a in answers] == SEED_0  # each read back in its own words
    assert [a["number"] for a in answers] == list(range(1, len(SEED_0) + 1))
    assert [a["kind"] for a in answers] == ["why_not", "why", "why", "why", "why_not", "why",
                                            "why_not"]
    assert [a["rather_than"] for a in answers] == [None, None, None, "left", None, "forward",
                                                   None]
    for answer in answers:
        assert answer["scenario"] == "seed-0" and answer["session"] == "terminal"
        assert_whole(answer, run)
    # MiniGrid's state: x, y, direction, the carried object's type and colour, the door
    start, key, door = answers[0]["state"], answers[2]["state"], answers[3]["state"]
    # carried, and each door's state (MiniGrid's: 0 open, 2 locked), then the key's cell
    assert start[:3] == [1, 2, 3] and start[3:5] == [0, 0] and start[5] == 2
    assert key[:3] == [2, 1, 0] and key[3:5] != [0, 0] and key[5] == 2 and key[6:] != start[6:]
    assert door[3:5] == key[3:5] and door[5] == 0 and door[6:] == key[6:]
    # the robot's plan from the doorway, the key carried: on to the goal, through the door
    assert answers[4]["plan"][-1]["next_state"][:2] == [4, 4]
    assert "carrying the yellow key" in answers[4]["plan"][0]["words"]
    # the estimate of the user's map: each why-not and rather-than says what they expected
    expected = [(a["action"] if a["kind"] == "why_not" else a["rather_than"], a["number"])
                for a in answers if a["kind"] == "why_not" or a["rather_than"]]
    for answer in answers:
        said = [action for action, number in expected if number <= answer["number"]]
        model = answer["user_model"]
        if not said:  # nothing said yet of what the user expected
            assert model is None, answer["question"]
            continue
        assert [q["action"] for q in model["queries"]] == said, answer["question"]
        assert model["family"] == "one_object_elsewhere" and model["n_candidates"] > 1
        assert model["estimate_words"] and model["method"]
    assert answers[-1]["user_model"]["queries"][0]["words"] == "at (1,2) facing north"

    other = ask_lines(run, SEED_1, "--scenario", "seed-1", "--session", "other", "--json")
    assert other.returncode == 0, other.stderr
    answers_1 = [json.loads(line) for line in other.stdout.splitlines()]
    assert [a["question"] for a in answers_1] == SEED_1
    for answer in answers_1:
        assert answer["scenario"] == "seed-1"
        assert_whole(answer, run)
    assert answers_1[0]["direct"] == "I pick up the yellow key there."
    # seed-1 has no user model of its own: the why-not's estimate is still reported
    assert answers_1[0]["user_model"] is None and answers_1[1]["user_model"]["estimate_words"]

    # the tenth, as a person reads it: the direct answer, the chosen condition and its
    # panels, every other condition, and the estimate of the session's map
    text = xar("ask", run, TEXT_QUESTION, "--session", "terminal", "--condition", "all")
    assert text.returncode == 0, text.stderr
    lines = text.stdout.splitlines()
    assert lines[0].startswith("I would ")
    assert lines[1].startswith("all: ") and len(lines[1]) > len("all: ")
    panels = [line.removeprefix("  panel: ") for line in lines if line.startswith("  panel: ")]
    assert panels and all((run / p).is_file() for p in panels)
    for name in CONDITIONS:
        assert sum(line.startswith(f"{name}: ") for line in lines) == 1, name
    estimate = [line for line in lines if line.startswith("your map, as I estimate it")]
    assert len(estimate) == 1 and "session 'terminal'" in estimate[0], lines
    session = json.loads((run / "ask" / "terminal" / "session.json").read_text())
    assert [q["text"] for q in session["questions"]] == [*SEED_0, TEXT_QUESTION]


BAD = [
    ("why not fly at (1,2) facing north?", "action 'fly' does not exist"),
    ("why not forward at (1,2)?", "facing"),  # the direction is required
    ("why not forward at (0,0) facing north?", "wall"),
    ("why not forward at (1,2) facing north carrying the red ball?", "red ball"),
    ("why not forward at (9,2) facing north?", "off the grid"),
    ("why left rather than left at (1,2) facing north?", "rather than itself"),
]


def test_bad_questions_are_one_line_each(run):
    good = "why not left at (1,2) facing north?"
    done = ask_lines(run, [q for q, _ in BAD[:3]] + [good] + [q for q, _ in BAD[3:]],
                     "--session", "bad", "--json")
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    errors = done.stderr.strip().splitlines()
    assert len(errors) == len(BAD), errors
    for line, (question, says) in zip(errors, BAD):
        assert line.startswith(f"xar: error: question {question!r}") and says in line, line
    (answer,) = [json.loads(line) for line in done.stdout.splitlines()]  # the good one, asked
    assert answer["question"] == good and answer["number"] == 1
    # the refused ones are not part of the session
    session = json.loads((run / "ask" / "bad" / "session.json").read_text())
    assert [q["text"] for q in session["questions"]] == [good]
    for args, says in [(["tell me about the key"], "expected a why or why-not question"),
                       (["why not left at (1,2) facing north?", "--scenario", "seed-9"],
                        "scenario 'seed-9' is not one of this run's: seed-0, seed-1")]:
        bad = xar("ask", run, *args)
        assert bad.returncode == 2 and "Traceback" not in bad.stderr, bad.stderr
        assert bad.stderr.strip().splitlines() == [bad.stderr.strip()], bad.stderr
        assert bad.stderr.startswith("xar: error: ") and says in bad.stderr, bad.stderr
        assert bad.stdout == ""


# -- 2. the ask page ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def ask_page(browser, run):
    """A tab on the ask page of the run, and the JavaScript errors it raises."""
    with running(create_app([run])) as url:
        page = browser.new_page(viewport={"width": 1280, "height": 1000})
        errors = []
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.goto(url + "/")
        page.wait_for_selector("#cell-1-3.selected")
        yield page, errors
        page.close()


def wait_for_answer(page, question_part: str) -> None:
    """Until the answer to the question containing ``question_part`` is shown, its panels
    loaded."""
    page.wait_for_function(
        "part => document.getElementById('question-shown').textContent.includes(part) && "
        "document.getElementById('status').textContent === ''", arg=question_part,
        timeout=ANSWER_TIMEOUT_MS)
    page.wait_for_function(SENTENCE_SHOWN)
    page.wait_for_function(PANELS_LOADED)


def assert_panels_loaded(page) -> None:
    widths = page.eval_on_selector_all("#conditions img", "images => images.map(i => "
                                       "[i.src, i.naturalWidth])")
    assert widths and all(width > 0 for _, width in widths), widths
    assert page.locator("#conditions .condition").count() == len(CONDITIONS)
    for name in CONDITIONS:
        assert page.inner_text(f"#condition-{name} p.text").strip(), name


def set_state(page, x, y, direction, key=False, door_open=False, action="forward"):
    page.click(f"#cell-{x}-{y}")
    page.select_option("#direction", direction)
    page.set_checked("#key", key)
    page.set_checked("#door-open", door_open)
    page.select_option("#action", action)


def test_the_page_draws_the_minigrid_room(ask_page, shots):
    page, errors = ask_page
    cells = page.eval_on_selector_all("#room .cell", "cells => cells.map(c => "
                                      "[+c.dataset.x, +c.dataset.y, c.dataset.kind])")
    kinds = {(x, y): kind for x, y, kind in cells}
    assert len(kinds) == 36  # 6 x 6, walls included
    assert kinds[0, 0] == "wall" and kinds[2, 3] == "yellow key"
    assert kinds[3, 1] == "yellow door" and kinds[4, 4] == "goal" and kinds[1, 1] == "floor"
    # "the yellow door" of the sentences: the door's cell is framed in yellow
    assert "inset" in page.eval_on_selector("#cell-3-1", "c => getComputedStyle(c).boxShadow")
    assert page.inner_text("#selected-cell") == "(1,3) floor"  # the agent's start
    assert page.input_value("#direction") == "south"
    assert page.locator("#cell-1-3 .arrow").inner_text() == "\u25BC"
    assert page.inner_text("#key-label") == "carrying the yellow key"
    assert page.inner_text("#door-label") == "the yellow door open"
    actions = page.eval_on_selector_all("#action option", "os => os.map(o => o.value)")
    assert actions == ["left", "right", "forward", "pickup", "drop", "toggle", "done"]
    # the locations the sentences name are lettered on the room
    assert page.inner_text("#cell-1-1 .label") == "A"
    assert page.inner_text("#cell-2-3 .label") == "B"
    page.screenshot(path=str(shots / "ask_room.png"), full_page=True)
    assert errors == []


def test_a_click_and_why_not_answers_with_every_panel(ask_page, shots):
    page, errors = ask_page
    page.fill("#session", "page")
    set_state(page, 1, 2, "north", action="pickup")
    assert page.locator("#cell-1-2.selected .arrow").inner_text() == "\u25B2"
    page.click("#ask-why-not")
    wait_for_answer(page, "(1,2)")
    assert page.inner_text("#question-shown").startswith(
        "\u201Cwhy not pickup at (1,2) facing north?\u201D")
    assert page.inner_text("#error") == ""
    assert page.inner_text("#sentence").strip() and page.inner_text("#direct").strip()
    assert_panels_loaded(page)
    # a why-not says what the user expected: the estimate of their map is shown
    assert page.inner_text("#user-model-method")
    assert "pickup at (1,2) facing north" in page.inner_text("#user-model-queries")
    # each method's pick in words, as the estimate is ("the yellow key at (1,1)")
    picks = page.inner_text("#user-model-candidates")
    assert "yellow_key" not in picks and picks.count(" at (") == 3, picks
    assert page.locator("#plan li").count() >= 1
    assert page.locator("#session-questions li").count() >= 1
    page.screenshot(path=str(shots / "ask_why_not.png"), full_page=True)
    assert errors == []


def test_the_controls_ask_with_the_key_carried_and_the_door_open(ask_page):
    page, errors = ask_page
    set_state(page, 3, 1, "east", key=True, door_open=True, action="left")
    page.click("#ask-why")
    wait_for_answer(page, "(3,1)")
    assert page.inner_text("#question-shown").startswith(
        f"\u201Cwhy left at (3,1) facing east{KEY}{DOOR}?\u201D")
    assert_panels_loaded(page)
    assert "carrying the yellow key" in page.inner_text("#plan")
    assert errors == []


def test_the_text_box_answers(ask_page, shots):
    page, errors = ask_page
    question = f"why toggle at (2,1) facing east{KEY}?"
    before = page.locator("#session-questions li").count()
    page.fill("#question-text", question)
    page.press("#question-text", "Enter")
    wait_for_answer(page, "toggle at (2,1)")
    assert page.inner_text("#error") == ""
    assert_panels_loaded(page)
    assert page.locator("#session-questions li").count() == before + 1
    assert question in page.inner_text("#session-questions")
    page.screenshot(path=str(shots / "ask_text.png"), full_page=True)
    assert errors == []


def test_an_impossible_state_is_shown_on_the_error_line(ask_page, shots):
    page, errors = ask_page
    before = page.inner_text("#question-shown")
    set_state(page, 0, 0, "east")  # a wall
    page.click("#ask-why-not")
    page.wait_for_function("document.getElementById('error').textContent.length > 0",
                           timeout=ANSWER_TIMEOUT_MS)
    assert "wall" in page.inner_text("#error") and page.is_visible("#error")
    assert "Traceback" not in page.inner_text("#error")
    page.screenshot(path=str(shots / "ask_error.png"), full_page=True)
    # as for the key/door room, the previous answer stays, shown with its own question
    assert page.inner_text("#question-shown") == before
    # the closed door's cell, the door left closed: no state the robot can be in
    set_state(page, 3, 1, "east", key=True)
    page.click("#ask-why-not")
    page.wait_for_function("document.getElementById('error').textContent.includes('door')",
                           timeout=ANSWER_TIMEOUT_MS)
    # and a good question after it clears the error line
    page.fill("#question-text", "why not left at (1,2) facing north?")
    page.click("#ask-text")
    wait_for_answer(page, "left at (1,2)")
    assert page.inner_text("#error") == ""
    assert errors == []


def test_the_other_scenario_s_room_is_drawn_and_asked(ask_page):
    page, errors = ask_page
    page.select_option("#scenario", "seed-1")
    page.wait_for_selector("#cell-1-4.selected")
    assert page.get_attribute("#cell-1-1", "data-kind") == "yellow key"
    assert page.get_attribute("#cell-2-1", "data-kind") == "yellow door"
    assert page.input_value("#direction") == "north"
    set_state(page, 1, 2, "north", action="pickup")
    page.click("#ask-why")
    wait_for_answer(page, "why pickup at (1,2)")
    assert_panels_loaded(page)
    assert "(seed-1)" in page.inner_text("#session-questions")
    assert errors == []


# -- 3. a user study of the run ----------------------------------------------------------------

def test_a_participant_takes_the_study_and_it_exports(run, results, browser, tmp_path, shots):
    folder = tmp_path / "study"
    made = xar("study", run, "--out", folder, "--participants", len(CONDITIONS))
    assert made.returncode == 0, made.stderr
    spec = json.loads((folder / "study.json").read_text(encoding="utf-8"))
    # only seed-0 has a user model (the participant's map)
    assert [s["id"] for s in spec["scenarios"]] == ["seed-0"]
    (scenario,) = spec["scenarios"]
    assert scenario["queries"] == ["why not pickup at (1,2) facing north?"]
    assert len(scenario["maps"]) == 4 and scenario["true_map"] in {m["id"] for m in
                                                                    scenario["maps"]}
    assert set(scenario["explanations"]) == set(CONDITIONS)
    with open(folder / "schedule.csv", encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    first = rows[0]
    visits = [r for r in rows if r["participant"] == first["participant"]]
    with running(create_app([folder])) as url:
        base = f"{url}/studies/{folder.name}"
        tab = Participant(browser, base, first["code"])
        tab.page.goto(tab.link)
        tab.page.screenshot(path=str(shots / "study_q1.png"), full_page=True)
        # MiniGrid's pictures have no numbers on their edges: the page does not point to any
        assert "numbered" not in tab.page.inner_text(".situation")
        given = take_part(tab, folder, spec, visits, "true", lambda name: 6,
                          extra_checks=True)
        assert given[first["scenario"], "q1"] == scenario["true_map"]
        assert len(given) == 1 + 3 + 5  # question 1, 2 to 4, the five of likability
        assert_no_errors(tab)
        tab.close()
    answers = tmp_path / "answers.csv"
    exported = xar("study", "export", folder, "--out", answers)
    assert exported.returncode == 0, exported.stderr
    with open(answers, encoding="utf-8", newline="") as f:
        written = list(csv.DictReader(f))
    mine = [r for r in written if r["participant"] == first["participant"]]
    assert len(mine) == 1 and mine[0]["q1_answer"] == scenario["true_map"]
    assert mine[0]["condition"] == first["condition"]
    assert stored(folder, first["participant"]) == given


# -- 4. the report and results.json ------------------------------------------------------------

def test_the_report_has_the_simulated_table_1(run, results):
    observers = results["evaluation"]["observers"]
    assert list(observers) == ["exact", "bounded_k1", "bounded_k3"]  # attention: [1, 3]
    for observer in observers.values():
        assert observer["n_observers"] == 1000
        by_condition = observer["by_condition"]
        assert list(by_condition) == list(CONDITIONS)
        assert all(0 <= c["accuracy"] <= 1 for c in by_condition.values())
        assert {cell["scenario"] for cell in observer["by_scenario"]} == {"seed-0"}
    exact = observers["exact"]["by_condition"]
    scenes = next(s for s in results["scenarios"] if s["id"] == "seed-0")["scenes"]
    assert exact["all"]["scenes_shown"] == len(scenes)
    report = (run / "report.html").read_text(encoding="utf-8")
    assert ENV in report and "Scenario seed-0" in report and "Scenario seed-1" in report
    start = report.index("Evaluation: simulated question 1 per condition (Table 1)")
    table = report[start:report.index("</table>", start)]
    for header in ("accuracy (exact)", "accuracy (first 1 scenes)", "accuracy (first 3 scenes)",
                   "scenes shown"):
        assert f"<th>{header}</th>" in table, header
    for condition in CONDITIONS:
        assert f"<td>{condition}</td>" in table, condition
    assert "Evaluation: question 1 by scenario (Table 4)" in report


def test_the_robot_s_own_room_stays_consistent_with_every_explanation(results):
    """Every explanation is true of the robot's own room, so the exact observer never rules
    it out (the crossed panel of wmimp once did: with drop, the room too could take a key at
    the crossed cell, until the observers compared each map against its own start); with every
    scene shown, only the room is left."""
    for cell in results["evaluation"]["observers"]["exact"]["by_scenario"]:
        left = cell["consistent"]
        assert "as-is" in left and cell["dont_know"] == 0.0, cell
        assert cell["expected_accuracy"] == pytest.approx(1 / len(left)), cell
        if cell["condition"] == "all":
            assert left == ["as-is"] and cell["accuracy"] == 1.0, cell


# -- a known bug (xfail strict: it fails loudly once fixed, and the mark goes) ----------------

def test_a_state_that_cannot_occur_is_one_line(run):
    """Beyond the locked door without the key: the grammar reads it, the room never has it."""
    done = xar("ask", run, "why not forward at (4,2) facing east?", "--session", "beyond")
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr[-2000:]
    assert done.stderr.strip().splitlines() == [done.stderr.strip()]


@pytest.mark.xfail(strict=True, reason="MiniGrid's candidate maps with a movable object "
                   "elsewhere have the room's own world model (the key can be dropped "
                   "anywhere: the same reachable states), so compwm finds no scene that "
                   "differs and says 'we have the same map' beside an estimate that differs")
def test_compwm_does_not_say_same_map_when_the_estimate_differs(results):
    seed_0 = next(s for s in results["scenarios"] if s["id"] == "seed-0")
    assert seed_0["user_model"]["estimated"] == {"name": "yellow_key", "cell": [1, 1]}
    assert seed_0["conditions"]["compwm"]["reason"] != "no scene differs between the agent's " \
        "and the user's model"
