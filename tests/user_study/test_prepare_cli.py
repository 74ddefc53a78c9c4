"""``xar study RUN --out STUDY`` (xar_pipeline/user_study/prepare.py) and ``xar study export``:
the study folder's files; the same seed, the same study; a folder that holds anything is never
written over; every bad option is one line naming it; the command end to end, with xar
analyze."""

import csv
import hashlib
import json
import shutil
import stat

import pytest
from fastapi.testclient import TestClient

from tests.cli import xar
from tests.user_study.conftest import (
    CONDITIONS,
    codes,
    schedule_rows,
    spec,
    study_form,
    true_map,
    visits,
)
from xar_pipeline.ask.server import create_app
from xar_pipeline.cli import main
from xar_pipeline.errors import StudyError
from xar_pipeline.user_study.prepare import CODE_ALPHABET, CODE_LENGTH, prepare_study
from xar_pipeline.user_study.questionnaire import DEFAULT_YAML
from xar_pipeline.user_study.study import Study

PNG = b"\x89PNG\r\n\x1a\n"


def files_of(folder):
    """Every file under ``folder`` with the hash of its bytes."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def leftovers(parent):
    return [p.name for p in parent.iterdir() if ".preparing-" in p.name]


def test_prepare_writes_the_study_folder(study_template, tiny_run):
    folder = study_template
    assert {p.name for p in folder.iterdir()} == {"study.json", "schedule.csv",
                                                 "questionnaire.yaml", "admin_token", "images"}
    rows = schedule_rows(folder)
    assert len(rows) == 6 * 1
    assert [r["participant"] for r in rows] == [f"p{p:03d}" for p in range(1, 7)]
    assert [r["condition"] for r in rows] == CONDITIONS  # latin square: p's is (p + j) mod k
    assert {r["scenario"] for r in rows} == {"a"} and {r["order"] for r in rows} == {"1"}
    all_codes = [r["code"] for r in rows]
    assert len(set(all_codes)) == 6
    assert all(len(c) == CODE_LENGTH and set(c) <= set(CODE_ALPHABET) for c in all_codes)
    token = folder / "admin_token"
    assert stat.S_IMODE(token.stat().st_mode) == 0o600
    assert len(token.read_text().strip()) >= 16
    assert (folder / "questionnaire.yaml").read_text(encoding="utf-8") == DEFAULT_YAML
    data = spec(folder)
    assert data["design"] == "latin-square" and data["medium"] == "both" and data["seed"] == 0
    assert data["conditions"] == CONDITIONS and data["run"] == str(tiny_run.resolve())
    (scenario,) = data["scenarios"]
    assert scenario["id"] == "a" and scenario["queries"]
    assert scenario["robot"] == {"x": 1, "y": 3, "facing": "north",
                                 "next_action": scenario["robot"]["next_action"]}
    map_ids = [m["id"] for m in scenario["maps"]]
    assert scenario["true_map"] in map_ids and len(set(map_ids)) == len(map_ids) >= 2
    results = json.loads((tiny_run / "results.json").read_text())
    run_conditions = results["scenarios"][0]["conditions"]
    assert set(scenario["explanations"]) == set(CONDITIONS)
    images = [scenario["situation"], *(m["image"] for m in scenario["maps"])]
    for name, explanation in scenario["explanations"].items():
        assert explanation["text"] == run_conditions[name]["text"]
        assert len(explanation["panels"]) == len(run_conditions[name]["panels"])
        for ours, theirs in zip(explanation["panels"], run_conditions[name]["panels"]):
            assert (folder / ours).read_bytes() == (tiny_run / theirs).read_bytes()
        images += explanation["panels"]
    for image in images:
        assert image.startswith("images/a/")
        assert (folder / image).read_bytes().startswith(PNG), image
    written = {str(p.relative_to(folder)) for p in (folder / "images").rglob("*.png")}
    assert written == set(images)  # nothing else in images/
    assert leftovers(folder.parent) == []


def test_a_two_scenario_study(two_template):
    rows = schedule_rows(two_template)
    assert len(rows) == 6 * 2
    assert len(set(codes(two_template).values())) == 6
    assert all(len({r["code"] for r in rows if r["participant"] == p}) == 1
               for p in codes(two_template))
    assert visits(two_template, "p001") == [("a", "wmimp"), ("b", "imp")]
    assert visits(two_template, "p002") == [("a", "imp"), ("b", "compwm")]  # one order a block
    assert [s["id"] for s in spec(two_template)["scenarios"]] == ["a", "b"]
    assert (two_template / "images" / "b" / "situation.png").is_file()


def without_codes(folder):
    return [{k: v for k, v in row.items() if k != "code"} for row in schedule_rows(folder)]


@pytest.mark.parametrize("design", ["latin-square", "random"])
def test_the_same_seed_gives_the_same_study_apart_from_the_codes(two_run, tmp_path, design):
    first = prepare_study(two_run, tmp_path / "one", participants=12, design=design, seed=5)
    second = prepare_study(two_run, tmp_path / "two", participants=12, design=design, seed=5)
    assert without_codes(first) == without_codes(second)
    assert set(codes(first).values()).isdisjoint(codes(second).values())
    one, two = spec(first), spec(second)
    assert one["study_id"] != two["study_id"]
    assert [s["maps"] for s in one["scenarios"]] == [s["maps"] for s in two["scenarios"]]
    assert (first / "admin_token").read_text() != (second / "admin_token").read_text()
    if design == "random":  # another seed, (almost surely) another schedule
        other = prepare_study(two_run, tmp_path / "three", participants=12, design=design,
                              seed=6)
        assert without_codes(other) != without_codes(first)


def test_the_medium_and_a_chosen_scenario(two_run, tmp_path):
    folder = prepare_study(two_run, tmp_path / "st", participants=6, medium="sentence",
                           scenarios=["b"])
    assert spec(folder)["medium"] == "sentence"
    assert [s["id"] for s in spec(folder)["scenarios"]] == ["b"]
    assert {r["scenario"] for r in schedule_rows(folder)} == {"b"}
    opened = Study(folder)
    code = codes(folder)["p001"]
    page = TestClient(create_app([folder])).get(f"/studies/st/p/{code}").text
    entry = spec(folder)["scenarios"][0]["explanations"]["wmimp"]
    assert 'class="sentence"' in page and 'class="panels"' not in page
    assert opened.medium == "sentence" and entry["panels"]
    assert not any(panel in page for panel in entry["panels"])


def test_refuses_a_folder_that_is_not_empty_and_leaves_it_alone(tiny_run, tmp_path):
    out = tmp_path / "busy"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(StudyError) as raised:
        prepare_study(tiny_run, out, participants=6)
    assert "--out" in str(raised.value) and "not an empty folder" in str(raised.value)
    assert files_of(out) == {"notes.txt": hashlib.sha256(b"mine").hexdigest()}
    afile = tmp_path / "afile"
    afile.write_text("x")
    with pytest.raises(StudyError):
        prepare_study(tiny_run, afile, participants=6)
    assert afile.read_text() == "x"
    assert leftovers(tmp_path) == []


def test_refuses_an_existing_study_and_leaves_it_alone(study):
    Study(study).submit(codes(study)["p001"], study_form("a", "wmimp", 0, q1=true_map(study)))
    before = files_of(study)
    with pytest.raises(StudyError) as raised:
        prepare_study(spec(study)["run"], study, participants=6)
    message = str(raised.value)
    assert "--out" in message and "is a study" in message and "answers" in message
    assert files_of(study) == before
    assert leftovers(study.parent) == []
    assert len(Study(study).store.all_answers()) == 1


def test_an_empty_out_folder_is_used(tiny_run, tmp_path):
    out = tmp_path / "empty"
    out.mkdir()
    prepare_study(tiny_run, out, participants=6)
    assert (out / "study.json").is_file() and leftovers(tmp_path) == []


def test_a_failed_prepare_leaves_no_temporary_folder(tiny_run, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    shutil.copyfile(tiny_run / "results.json", run / "results.json")
    shutil.copytree(tiny_run / "panels", run / "panels")
    (run / "panels" / "a" / "imp_1.png").unlink()  # a panel lost: fails half way
    with pytest.raises(Exception):
        prepare_study(run, tmp_path / "st", participants=6)
    assert not (tmp_path / "st").exists()
    assert leftovers(tmp_path) == []


def test_a_run_with_a_missing_panel_is_a_study_error(tiny_run, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    shutil.copyfile(tiny_run / "results.json", run / "results.json")
    shutil.copytree(tiny_run / "panels", run / "panels")
    (run / "panels" / "a" / "imp_1.png").unlink()
    with pytest.raises(StudyError) as raised:  # a user error: one line, not a traceback
        prepare_study(run, tmp_path / "st", participants=6)
    assert "imp_1.png" in str(raised.value)
    assert leftovers(tmp_path) == []


BAD_OPTIONS = {
    "design": ({"design": "latin"}, ["--design", "'latin'", "latin-square, random"]),
    "design empty": ({"design": ""}, ["--design"]),
    "medium": ({"medium": "video"}, ["--medium", "'video'", "panels, sentence, both"]),
    "participants 0": ({"participants": 0}, ["--participants", "got 0"]),
    "participants negative": ({"participants": -6}, ["--participants", "got -6"]),
    "participants too many": ({"participants": 100_002}, ["--participants", "100,000"]),
    "participants not a multiple": ({"participants": 7}, ["--participants", "got 7",
                                                          "multiple of 6"]),
    "participants fewer than conditions": ({"participants": 3}, ["--participants",
                                                                 "multiple of 6"]),
    "scenario unknown": ({"scenarios": ["zz"]}, ["--scenarios", "'zz'", "allowed: a"]),
    "scenario twice": ({"scenarios": ["a", "a"]}, ["--scenarios", "each once"]),
    "no scenario": ({"scenarios": []}, ["--scenarios"]),
    "scenario empty": ({"scenarios": ["a", ""]}, ["--scenarios", "''"]),
}


@pytest.mark.parametrize("options, words", BAD_OPTIONS.values(), ids=BAD_OPTIONS.keys())
def test_a_bad_option_is_a_study_error_naming_it(tiny_run, tmp_path, options, words):
    with pytest.raises(StudyError) as raised:
        prepare_study(tiny_run, tmp_path / "st", **{"participants": 6, **options})
    message = str(raised.value)
    assert "\n" not in message
    for word in words:
        assert word in message, (word, message)
    assert not (tmp_path / "st").exists() and leftovers(tmp_path) == []


def test_a_run_folder_without_results_is_refused(tmp_path):
    (tmp_path / "run").mkdir()
    with pytest.raises(StudyError) as raised:
        prepare_study(tmp_path / "run", tmp_path / "st", participants=6)
    assert "results.json" in str(raised.value) and "xar run" in str(raised.value)
    assert not (tmp_path / "st").exists()


def test_a_run_of_another_study_is_refused(tiny_run, tmp_path):
    run = tmp_path / "grid"
    run.mkdir()
    results = json.loads((tiny_run / "results.json").read_text())
    results["manifest"]["env"]["id"] = "gridworld"
    (run / "results.json").write_text(json.dumps(results))
    with pytest.raises(StudyError) as raised:
        prepare_study(run, tmp_path / "st", participants=6)
    assert "'gridworld'" in str(raised.value) and "keydoor" in str(raised.value)
    assert not (tmp_path / "st").exists()


@pytest.mark.parametrize("text", ["{not json", "[]", '{"manifest": {}}',
                                  '{"manifest": {"env": {"id": "keydoor"}}, "scenarios": '
                                  '[{"id": "a"}]}'])
def test_a_broken_results_file_is_refused(tmp_path, text):
    run = tmp_path / "run"
    run.mkdir()
    (run / "results.json").write_text(text)
    with pytest.raises(StudyError) as raised:
        prepare_study(run, tmp_path / "st", participants=6)
    assert "results.json" in str(raised.value) and "\n" not in str(raised.value)


# -- the command ----------------------------------------------------------------------------


@pytest.mark.parametrize("argv, words", [
    (["--out", "{tmp}/st", "--participants", "7"], ["--participants", "multiple of 6"]),
    (["--out", "{tmp}/st", "--design", "abba"], ["--design", "'abba'"]),
    (["--out", "{tmp}/st", "--medium", "tv"], ["--medium", "'tv'"]),
    (["--out", "{tmp}/st", "--scenarios", "a,zz"], ["--scenarios", "'zz'"]),
    ([], ["--out", "missing"]),
    (["{tmp}/extra", "--out", "{tmp}/st"], ["after the run folder"]),
], ids=["participants", "design", "medium", "scenarios", "no out", "extra argument"])
def test_the_command_s_errors_are_one_line(tiny_run, tmp_path, capsys, argv, words):
    args = ["study", str(tiny_run), *(a.replace("{tmp}", str(tmp_path)) for a in argv)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("xar: error: ") and err.count("\n") == 1, err
    for word in words:
        assert word in err, (word, err)
    assert not (tmp_path / "st").exists()


@pytest.mark.parametrize("argv, words", [
    (["study", "export"], ["export", "STUDY"]),
    (["study", "export", "{tmp}"], ["study.json"]),
    (["study", "export", "{tmp}/nowhere"], ["study.json"]),
])
def test_export_errors_are_one_line(tmp_path, capsys, argv, words):
    assert main([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("xar: error: ") and err.count("\n") == 1, err
    for word in words:
        assert word in err


def test_a_bad_option_in_a_subprocess(tiny_run, tmp_path):
    done = xar("study", tiny_run, "--out", tmp_path / "st", "--medium", "video")
    assert done.returncode == 2
    assert done.stderr.startswith("xar: error: --medium") and done.stderr.count("\n") == 1
    assert "Traceback" not in done.stderr and done.stdout == ""
    assert not (tmp_path / "st").exists() and leftovers(tmp_path) == []


def test_prepare_export_and_analyze_end_to_end(tiny_run, tmp_path):
    folder = tmp_path / "st"
    done = xar("study", tiny_run, "--out", folder, "--participants", "6", "--seed", "2")
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and f"wrote {folder}" in done.stdout
    assert "6 participants" in done.stdout
    opened = Study(folder)
    right = true_map(folder)
    for participant, (q1, rating) in {"p001": (right, "6"), "p002": ("dont_know", "2"),
                                      "p003": (right, "5")}.items():
        code = codes(folder)[participant]
        ((scenario, condition),) = visits(folder, participant)
        opened.submit(code, study_form(scenario, condition, 0, q1=q1))
        ratings = {"q3": rating, "q4": rating, **({"q2": rating} if q1 == right else {})}
        opened.submit(code, study_form(scenario, condition, 1, **ratings))
    answers = tmp_path / "answers.csv"
    exported = xar("study", "export", folder, "--out", answers)
    assert exported.returncode == 0, exported.stderr
    assert f"wrote {answers} (3 rows" in exported.stdout
    with open(answers, newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["participant"], r["condition"], r["q1_answer"] == right, r["q2"]) for r in rows
            ] == [("p001", "wmimp", True, "6"), ("p002", "imp", False, ""),
                  ("p003", "compwm", True, "5")]
    analyzed = xar("analyze", answers, "--out", tmp_path / "analysis")
    assert analyzed.returncode == 0, analyzed.stderr
    assert "3 answers from 3 participants: 3 conditions, 1 scenarios" in analyzed.stdout
    analysis = json.loads((tmp_path / "analysis" / "analysis.json").read_text())
    accuracy = analysis["table_1"]["q1_accuracy"]["by_group"]
    assert {c: g["mean"] for c, g in accuracy.items()} == {"wmimp": 1.0, "imp": 0.0,
                                                           "compwm": 1.0}
    assert {c: g["mean"] for c, g in analysis["table_1"]["q3"]["by_group"].items()} == {
        "wmimp": 6.0, "imp": 2.0, "compwm": 5.0}
