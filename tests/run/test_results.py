"""Reading a run's results.json back (issue 27, row 2): bounded, no link out of the run, and
each field a reader uses checked (its type, an id, a path in the run folder), one line each."""

import json
import os
import re
from pathlib import Path

import pytest

from tests.cli import one_line
from xar_pipeline.errors import RunFolderError
from xar_pipeline.run.results import (
    RESULTS_LIMIT,
    read_results,
    relative_path,
    run_file,
    run_id,
    value_at,
)

RESULTS = {"manifest": {"env": {"id": "keydoor"}}, "scenarios": []}


@pytest.fixture
def run(tmp_path):
    """A hand-made run folder whose results.json names a keydoor run."""
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "results.json").write_text(json.dumps(RESULTS))
    return folder


def test_a_run_s_results_and_its_study_are_read(run):
    assert read_results(run, RunFolderError, "to ask about") == (RESULTS, "keydoor")


@pytest.mark.parametrize("text, says", [
    ("[" * 40 + "]" * 40, "nested deeper than 32"),
    ('{"a": ' * 33 + "1" + "}" * 33, "nested deeper than 32"),
    ("{not json", "not JSON"),
    ("[1, 2]", "got [1, 2] (a list); allowed: a mapping"),
    ('{"manifest": []}', "manifest: got [] (a list); allowed: a mapping"),
    ('{"manifest": {"env": {}}}', "manifest.env.id: missing; allowed: a text"),
    ('{"manifest": {"env": {"id": 7}}}', "manifest.env.id: got 7 (a number); allowed: a text"),
])
def test_a_results_file_xar_did_not_write_is_one_line(run, text, says):
    (run / "results.json").write_text(text)
    with pytest.raises(RunFolderError, match=re.escape(f"results.json: {says}")) as raised:
        read_results(run, RunFolderError, "to ask about")
    one_line(raised)


def test_a_results_file_over_the_bound_is_refused_unread(run):
    with open(run / "results.json", "wb") as sparse:  # 2 MB over, no disk used
        sparse.truncate(RESULTS_LIMIT + 2 * 2**20)
    with pytest.raises(RunFolderError, match="over 67,108,864 bytes") as raised:
        read_results(run, RunFolderError, "to ask about")
    one_line(raised)


def test_a_results_file_that_leads_out_of_the_run_is_refused(run, tmp_path):
    outside = tmp_path / "elsewhere.json"
    outside.write_text(json.dumps(RESULTS))
    (run / "results.json").unlink()
    (run / "results.json").symlink_to(outside)
    with pytest.raises(RunFolderError, match="leads out of") as raised:
        read_results(run, RunFolderError, "to ask about")
    one_line(raised)


def test_a_results_fifo_is_refused_without_waiting(run):
    (run / "results.json").unlink()
    os.mkfifo(run / "results.json")  # a read would wait for a writer forever
    with pytest.raises(RunFolderError, match="a FIFO, not a file") as raised:
        read_results(run, RunFolderError, "to ask about")
    one_line(raised)


def test_a_missing_results_file_says_to_run_the_manifest(run):
    (run / "results.json").unlink()
    with pytest.raises(RunFolderError, match="holds no results.json.*xar run"):
        read_results(run, RunFolderError, "to ask about")


@pytest.mark.parametrize("value", ["../../x", "/abs", "=HYPERLINK(\"http://x\")", "a b",
                                   "a\nb", "", "-a", "a" * 65, None, ["a"]])
def test_an_id_that_could_not_name_a_file_is_one_line_naming_its_field(value):
    with pytest.raises(RunFolderError, match=r"^scenarios\[3\]\.id") as raised:
        run_id(value, "scenarios[3].id", RunFolderError)
    one_line(raised)


@pytest.mark.parametrize("value", ["/etc/hostname", "../x.png", "panels/../../x.png", "",
                                   "a\0b.png", "\\\\server\\share", 5, None])
def test_a_path_out_of_the_run_folder_is_one_line_naming_its_field(value):
    with pytest.raises(RunFolderError, match=r"^panels\[0\]: ") as raised:
        relative_path(value, "panels[0]", RunFolderError)
    one_line(raised)


def test_a_path_in_the_run_folder_is_the_run_s_file(run):
    assert relative_path("panels/a/imp_1.png", "f", RunFolderError) == "panels/a/imp_1.png"
    assert run_file(run, "panels/a/imp_1.png", "f", RunFolderError) == (
        run / "panels" / "a" / "imp_1.png")


def test_a_run_file_that_is_a_link_out_of_the_run_is_refused(run):
    (run / "panels").mkdir()
    (run / "panels" / "imp_1.png").symlink_to("/etc/hostname")
    (run.parent / "secret.txt").write_text("not the run's")
    (run / "up").symlink_to(run.parent)  # a folder link on the way out
    assert run_file(run, "up/run/results.json", "f", RunFolderError)  # and back in: the run's
    for relative in ("panels/imp_1.png", "up/secret.txt"):
        with pytest.raises(RunFolderError, match="leads out of .*(a link)") as raised:
            run_file(run, relative, "scenarios[0].start_image", RunFolderError)
        assert one_line(raised).startswith("scenarios[0].start_image: got ")


def test_value_at_names_the_field_below_a_file_or_a_field():
    data = {"users": {"A": {"explanations": {}}}}
    with pytest.raises(RunFolderError, match=r"^R/results.json: users.A.explanations: got \{\} "
                                             r"\(a mapping\); allowed: a list"):
        value_at(data, ("users", "A", "explanations"), list, Path("R/results.json"),
                 RunFolderError)
    with pytest.raises(RunFolderError, match=r"^F: explanations\[0\]\.cost: got 1 \(a number\)"):
        value_at({"cost": 1}, ("cost",), (str, type(None)), "F: explanations[0]",
                 RunFolderError)
    assert value_at({}, ("cost",), str, "F", RunFolderError, None) is None
    with pytest.raises(RunFolderError, match="true or false"):
        value_at({"n": True}, ("n",), (int, float), "F", RunFolderError)  # a bool is no number
