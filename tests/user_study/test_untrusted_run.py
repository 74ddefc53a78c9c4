"""``xar study RUN`` trusts nothing a run folder says (issue 27, row 2): a scenario id, a
condition or a panel path that would lead a write or a copy out of the study is one line, and
nothing is written outside the study; a study is never prepared inside a run folder (row 3);
``study.json`` read back is checked the same way. Each on a run folder made by hand
(tests/user_study/handmade.py): fast, nothing trained."""

import os

import pytest

from tests.user_study.handmade import PNG, edit_results, handmade_run
from xar_pipeline.errors import StudyError, XarError
from xar_pipeline.evaluation.analyze import unprefixed
from xar_pipeline.user_study.design import Visit
from xar_pipeline.user_study.prepare import _schedule_csv, prepare_study
from xar_pipeline.user_study.study import Study, file_name
from tests.user_study.conftest import schedule_rows, spec


@pytest.fixture
def run(tmp_path):
    return handmade_run(tmp_path / "run")


def everything_under(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def refused(run, out, words):
    """prepare_study on ``run`` is one line with ``words``, and leaves nothing beside the run."""
    before = everything_under(run.parent)
    with pytest.raises(XarError) as raised:
        prepare_study(run, out, participants=6)
    message = str(raised.value)
    assert "\n" not in message and "Traceback" not in message, message
    for word in words:
        assert word in message, (word, message)
    assert everything_under(run.parent) == before  # not a folder, not a file more
    return message


def test_the_hand_made_run_makes_a_study(run, tmp_path):
    folder = prepare_study(run, tmp_path / "st", participants=6)
    (entry,) = spec(folder)["scenarios"]
    assert entry["id"] == "a" and set(entry["explanations"]) >= {"wmimp", "all"}
    assert (folder / entry["explanations"]["wmimp"]["panels"][0]).read_bytes() == PNG
    assert Study(folder).name == "st"


@pytest.mark.parametrize("hostile", ["../../../victim/dir", "/tmp/victim-of-xar", "a/../../b",
                                     '=HYPERLINK("http://evil.example","open me")', "-2+3",
                                     "", "a\x1b[2Jb", 7])
def test_a_scenario_id_that_is_not_a_name_is_refused(run, tmp_path, hostile):
    edit_results(run, lambda r: r["scenarios"][0].update(id=hostile))
    message = refused(run, tmp_path / "studies" / "st", ["scenario"])
    assert repr(hostile)[:20] in message and "id" in message
    assert not os.path.lexists("/tmp/victim-of-xar")


def test_a_condition_that_is_not_a_name_is_refused(run, tmp_path):
    def rename(results):
        conditions = results["scenarios"][0]["conditions"]
        conditions["../../escaped"] = conditions.pop("imp")
    edit_results(run, rename)
    refused(run, tmp_path / "st", ["'../../escaped'"])


@pytest.mark.parametrize("panel", ["/etc/hostname", "../outside.png", "panels/../../outside.png",
                                   "", None, ["panels/a/imp_1.png"]])
def test_a_panel_path_outside_the_run_is_refused(run, tmp_path, panel):
    (tmp_path / "outside.png").write_bytes(b"not the run's")
    edit_results(run, lambda r: r["scenarios"][0]["conditions"]["wmimp"].update(
        panels=[panel]))
    refused(run, tmp_path / "st", ["panel"])


def test_a_panel_that_links_out_of_the_run_is_refused(run, tmp_path):
    panel = run / "panels" / "a" / "wmimp_1.png"
    panel.unlink()
    panel.symlink_to("/etc/hostname")  # the issue's own: it was copied into images/ and served
    refused(run, tmp_path / "st", ["wmimp_1.png", "leads out of the run folder"])


@pytest.mark.parametrize("kind", ["folder", "fifo", "missing"])
def test_a_panel_that_is_not_a_plain_file_is_refused(run, tmp_path, kind):
    panel = run / "panels" / "a" / "wmimp_1.png"
    panel.unlink()
    if kind == "folder":
        panel.mkdir()
    elif kind == "fifo":
        os.mkfifo(panel)  # a copy would wait for a writer for ever
    refused(run, tmp_path / "st", ["wmimp_1.png", "not a file"])


def test_a_panel_linked_inside_the_run_is_copied(run, tmp_path):
    panel = run / "panels" / "a" / "wmimp_1.png"
    panel.unlink()
    panel.symlink_to(run / "panels" / "a" / "imp_1.png")
    folder = prepare_study(run, tmp_path / "st", participants=6)
    (entry,) = spec(folder)["scenarios"]
    assert (folder / entry["explanations"]["wmimp"]["panels"][0]).read_bytes() == PNG


# -- where a study may be prepared ------------------------------------------------------------


def test_a_study_inside_the_run_folder_is_refused(run):
    refused(run, run / "innerstudy", ["--out", "innerstudy", "inside the run folder", str(run)])
    refused(run, run / "panels" / "st", ["inside the run folder"])


def test_a_study_inside_another_run_folder_is_refused(run, tmp_path):
    other = handmade_run(tmp_path / "other")
    refused(run, other / "deep" / "st", ["inside the run folder", str(other)])


def test_a_study_reaching_into_a_run_by_a_link_is_refused(run, tmp_path):
    (tmp_path / "into-run").symlink_to(run)
    refused(run, tmp_path / "into-run" / "st", ["inside the run folder"])


# -- study.json read back ---------------------------------------------------------------------


@pytest.fixture
def study(run, tmp_path):
    return prepare_study(run, tmp_path / "st", participants=6)


def edit_spec(folder, edit):
    import json

    data = spec(folder)
    edit(data)
    (folder / "study.json").write_text(json.dumps(data), encoding="utf-8")


def first(data):
    return data["scenarios"][0]


@pytest.mark.parametrize("edit, words", [
    (lambda d: first(d).update(situation="/etc/hostname"), ["image '/etc/hostname'"]),
    (lambda d: first(d).update(situation="images/../schedule.csv"), ["image"]),
    (lambda d: first(d)["maps"][0].update(image="admin_token"), ["image 'admin_token'"]),
    (lambda d: first(d)["explanations"]["imp"].update(panels=["images/a/../../x.png"]),
     ["image"]),
    (lambda d: first(d)["explanations"]["imp"].update(panels=["images/a/nothing.png"]),
     ["no such file"]),
    (lambda d: first(d).update(id="../../x"), ["'../../x'"]),
    (lambda d: d.update(conditions=["=cmd", *d["conditions"]]), ["'=cmd'"]),
    (lambda d: d.update(medium="video"), ["medium 'video'"]),
    (lambda d: first(d).update(true_map="nowhere"), ["true_map 'nowhere'"]),
    (lambda d: first(d)["maps"][0].update(id="<b>"), ["map '<b>'"]),
], ids=["absolute image", "image out of images", "a secret as image", "dot-dot panel",
        "missing panel", "scenario id", "condition", "medium", "true map", "map id"])
def test_a_study_json_that_leads_out_is_refused(study, edit, words):
    edit_spec(study, edit)
    with pytest.raises(StudyError) as raised:
        Study(study)
    message = str(raised.value)
    assert message.startswith(str(study / "study.json")) and "\n" not in message, message
    for word in words:
        assert word in message, (word, message)


def test_an_image_that_links_out_of_the_study_is_refused(study, tmp_path):
    image = study / first(spec(study))["situation"]
    image.unlink()
    (tmp_path / "secret.png").write_bytes(b"not the study's")
    image.symlink_to(tmp_path / "secret.png")
    with pytest.raises(StudyError, match="leads out of"):
        Study(study)


def test_a_token_file_that_is_a_fifo_is_one_line(study):
    (study / "admin_token").unlink()
    os.mkfifo(study / "admin_token")  # read_text() would wait for a writer for ever
    with pytest.raises(StudyError, match="admin_token: a FIFO"):
        Study(study)


# -- names and cells --------------------------------------------------------------------------


def test_the_id_rule():
    assert file_name("s1-key_moved", "id", "here") == "s1-key_moved"
    for bad in ("..", "a/b", "-a", "a b", "x" * 65, None, 3):
        with pytest.raises(StudyError, match="^here: id .*; allowed: letters"):
            file_name(bad, "id", "here")


def test_the_schedule_writes_a_formula_cell_inert():
    """No scenario or condition a study holds can start like a formula (the id rule); the
    schedule's writer keeps one inert anyway, and its reader reads it back as it was."""
    text = _schedule_csv([[Visit('=HYPERLINK("http://evil.example")', "@sum"),
                           Visit("+1", "-1")]])
    lines = text.splitlines()
    assert lines[0] == "participant,code,order,scenario,condition"
    cells = lines[1].split(",", 3)
    assert cells[0] == "p001" and cells[2] == "1"
    assert cells[3] == '"\'=HYPERLINK(""http://evil.example"")","\'@sum"'
    assert lines[2].endswith(',2,"\'+1","\'-1"')
    assert unprefixed("'=HYPERLINK(\"http://evil.example\")") == '=HYPERLINK("http://evil.example")'


def test_a_schedule_cell_prefixed_by_a_spreadsheet_guard_reads_as_it_was(study):
    rows = schedule_rows(study)
    text = (study / "schedule.csv").read_text(encoding="utf-8")
    assert text.splitlines()[1] == ",".join(rows[0].values())  # nothing quoted: plain ids
    # a participant id someone typed as "'-p1": the guard is dropped on reading, and
    # "-p1" is then refused by the participant rule, naming the row
    (study / "schedule.csv").write_text(text.replace("p001,", "'-p001,", 1), encoding="utf-8")
    with pytest.raises(StudyError, match=r"row 2: participant '-p001'"):
        Study(study)
