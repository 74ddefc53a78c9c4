"""What `xar ask` writes and reads in a run folder that may hold someone else's links, FIFOs
and files (issue 27, row 4, and row 2 for the results it reads): the session folder, its lock
and session.json never lead outside the run; the results a run folder holds are checked field
by field. On hand-made folders: nothing here trains or answers."""

import json
import os
import threading
from types import SimpleNamespace

import pytest

from xar_pipeline._files import write_atomic, write_json
from xar_pipeline.ask import AskError, open_run
from xar_pipeline.ask.scenario import (
    SESSION_LIMIT,
    ScenarioAsker,
    _one_at_a_time,
    read_session,
)
from xar_pipeline.ask.tabular import _scenario_tables
from xar_pipeline.errors import LinkError, XarError
from xar_pipeline.studies.gridworld.run import VOCABULARY

from tests.cli import one_line, xar


@pytest.fixture
def run(tmp_path):
    """A hand-made run folder, beside a folder of someone else's files."""
    (tmp_path / "run").mkdir()
    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "keep.txt").write_text("someone else's")
    return tmp_path / "run"


def files_under(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))


# -- the session's folder, lock and file -------------------------------------------------

def test_a_session_is_locked_and_written_in_the_run(run):
    with _one_at_a_time(run, "s"):
        write_json(run / "ask" / "s" / "session.json", {"questions": []})
    assert files_under(run) == ["ask", "ask/s", "ask/s/.lock", "ask/s/session.json"]
    assert read_session(run, run / "ask" / "s" / "session.json") == []


def test_a_lock_that_links_outside_is_refused_and_the_file_kept(run):
    outside = run.parent / "outside" / "keep.txt"
    (run / "ask" / "default").mkdir(parents=True)
    (run / "ask" / "default" / ".lock").symlink_to(outside)
    with pytest.raises(LinkError, match=r"\.lock: a link, where xar keeps a file") as raised:
        with _one_at_a_time(run, "default"):
            pytest.fail("the lock was taken through the link")
    one_line(raised)
    assert outside.read_text() == "someone else's"  # not emptied, as open(..., "w") did


def test_a_lock_is_not_emptied(run):
    (run / "ask" / "s").mkdir(parents=True)
    (run / "ask" / "s" / ".lock").write_text("pid 12")
    with _one_at_a_time(run, "s"):
        pass
    assert (run / "ask" / "s" / ".lock").read_text() == "pid 12"


@pytest.mark.parametrize("link", ["ask", "ask/s"])
def test_an_ask_folder_that_links_outside_gets_nothing_written_there(run, link):
    outside = run.parent / "outside"
    (run / link).parent.mkdir(parents=True, exist_ok=True)
    (run / link).symlink_to(outside, target_is_directory=True)
    with pytest.raises(LinkError, match=f"{run / link}: a link, where xar writes a folder") \
            as raised:
        with _one_at_a_time(run, "s"):
            pytest.fail("the session folder was made through the link")
    one_line(raised)
    assert files_under(outside) == ["keep.txt"]


def test_a_question_s_panel_folder_that_links_outside_gets_nothing_written_there(run):
    outside = run.parent / "outside"
    (run / "ask" / "s").mkdir(parents=True)
    (run / "ask" / "s" / "1").symlink_to(outside, target_is_directory=True)
    with pytest.raises(LinkError, match="1: a link"):
        with _one_at_a_time(run, "s"):  # what an answer writes, it writes in here
            write_atomic(run / "ask" / "s" / "1" / "wmimp_1.png", lambda t: t.write_text("x"))
    assert files_under(outside) == ["keep.txt"]


def test_a_session_file_that_links_outside_is_neither_read_nor_written(run):
    outside = run.parent / "outside" / "keep.txt"
    path = run / "ask" / "s" / "session.json"
    path.parent.mkdir(parents=True)
    path.symlink_to(outside)
    with pytest.raises(AskError, match="session.json: leads out of") as raised:
        read_session(run, path)
    one_line(raised)
    with _one_at_a_time(run, "s"):  # written anew, the link replaced, not written through
        write_json(path, {"questions": []})
    assert outside.read_text() == "someone else's" and not path.is_symlink()


def test_a_session_fifo_is_refused_without_waiting(run):
    path = run / "ask" / "s" / "session.json"
    path.parent.mkdir(parents=True)
    os.mkfifo(path)
    done = []
    reader = threading.Thread(target=lambda: done.append(_raises(read_session, run, path)),
                              daemon=True)
    reader.start()
    reader.join(5)
    assert done and "a FIFO, not a file" in done[0] and "\n" not in done[0]


def _raises(function, *args) -> str:
    try:
        function(*args)
    except XarError as exc:
        return str(exc)
    return "no error"


@pytest.mark.parametrize("content, says", [
    ('{"questions": ' + "[" * 40 + "]" * 40 + "}", "nested deeper than 32"),
    ("{", "not JSON"),
    ('{"questions": {}}', "not a session of this run"),
    ('{"questions": [{"text": 1, "scenario": "a"}]}', "not a session of this run"),
])
def test_a_damaged_session_file_is_one_line_saying_to_delete_it(run, content, says):
    path = run / "ask" / "s" / "session.json"
    path.parent.mkdir(parents=True)
    path.write_text(content)
    with pytest.raises(AskError, match=f"session.json: {says}.*delete it") as raised:
        read_session(run, path)
    one_line(raised)


def test_a_session_file_over_the_bound_is_refused_unread(run):
    path = run / "ask" / "s" / "session.json"
    path.parent.mkdir(parents=True)
    with open(path, "wb") as sparse:
        sparse.truncate(SESSION_LIMIT + 2 * 2**20)
    with pytest.raises(AskError, match="session.json: over 8,388,608 bytes"):
        read_session(run, path)


# -- the results a key/door run folder holds ---------------------------------------------

def results_file(run, results) -> None:
    (run / "results.json").write_text(json.dumps(results))


def test_a_results_file_nested_too_deep_is_one_line(run):
    (run / "results.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(AskError, match="results.json: nested deeper than 32") as raised:
        open_run(run)
    one_line(raised)


@pytest.mark.parametrize("policy, says", [
    ("x", "manifest.policy: got 'x' (a text); allowed: a mapping or null"),
    ({"algorithm": ["ppo"]}, "manifest.policy.algorithm: got ['ppo'] (a list)"),
    ({"algorithm": "sac"}, "manifest.policy.algorithm: got 'sac'; allowed: ppo, a2c, dqn"),
])
def test_a_run_s_policy_entry_of_the_wrong_kind_is_one_line(run, policy, says):
    results_file(run, {"manifest": {"env": {"id": "keydoor"}, "policy": policy}})
    with pytest.raises(AskError) as raised:
        open_run(run)
    assert one_line(raised).startswith(f"{run / 'results.json'}: {says}"), str(raised.value)


def asker_of(run, entries):
    """A key/door asker of ``run`` that knows only its world models' entries."""
    asker = ScenarioAsker.__new__(ScenarioAsker)
    asker.run, asker._entries, asker._learned = run, entries, {}
    return asker


@pytest.mark.parametrize("entries, says", [
    ({"r": []}, "world_models.r: got [] (a list); allowed: a mapping"),
    ({"r": {"learned": "x"}}, "world_models.r.learned: got 'x' (a text)"),
    ({"r": {"learned": {"path": "/etc/hostname"}}},
     "world_models.r.learned.path: got '/etc/hostname'; allowed: a path inside the run"),
    ({"r": {"learned": {"path": "../outside/keep.txt"}}}, "world_models.r.learned.path: got"),
    ({"r": {"learned": {"path": 7}}}, "world_models.r.learned.path: got 7 (a number)"),
])
def test_a_world_model_entry_out_of_the_run_or_of_the_wrong_kind_is_one_line(run, entries,
                                                                            says):
    with pytest.raises(AskError) as raised:
        asker_of(run, entries)._learned_model(SimpleNamespace(layout_id="r"))
    assert one_line(raised).startswith(f"{run / 'results.json'}: {says}")


def test_a_world_model_that_links_out_of_the_run_is_refused(run):
    (run / "world_models").mkdir()
    (run / "world_models" / "r_learned.graphml").symlink_to(run.parent / "outside" / "keep.txt")
    with pytest.raises(AskError, match="learned.path: got 'world_models/r_learned.graphml', "
                                       "which leads out of"):
        asker_of(run, {})._learned_model(SimpleNamespace(layout_id="r"))


def test_a_policy_zip_that_links_out_of_the_run_is_refused(run):
    from xar_pipeline.ask.scenario import _load_agent

    (run / "policy.zip").symlink_to(run.parent / "outside" / "keep.txt")
    with pytest.raises(AskError, match="policy.zip: not a plain file inside the run folder"):
        _load_agent(None, run, "ppo")


# -- the results a tabular run folder holds ----------------------------------------------

def grid_results(**changes):
    """A grid world's results.json, of one cell: every table full, the greedy action known."""
    row = {a: 0.5 for a in VOCABULARY.names}
    tables = {name: {"(0,0)": dict(row)} for name in
              ("q_values", "memory", "learning", "introspection")}
    results = {"manifest": {"env": {"id": "gridworld"}}, "success": {"deterministic": tables},
               "policy": {"greedy_actions": {"deterministic": {"(0,0)": "down"}}}}
    for change in changes.values():
        change(results)
    return results


def pet_results(**entry):
    said = {"state": "P6", "action": "play", "other": "sleep", "why": "w", "why_not": "n",
            "technical": "t", "why_not_technical": "u", "cost": None, **entry}
    return {"manifest": {"env": {"id": "aibo_survival"}}, "explanations": [said]}


def test_well_formed_tabular_results_are_read(run):
    assert list(_scenario_tables("gridworld", grid_results(), run)) == ["deterministic"]
    pet = _scenario_tables("aibo_survival", pet_results(), run)["survival"]
    assert pet.states == ("P6",) and pet.actions == ("play", "sleep")


@pytest.mark.parametrize("study, results, says", [
    ("gridworld", grid_results(c=lambda r: r.update(success=[])),
     "success: got [] (a list); allowed: a mapping"),
    ("gridworld", grid_results(c=lambda r: r["success"].update({"../x": {}})),
     "success key: got '../x'"),
    ("gridworld", grid_results(c=lambda r: r["success"]["deterministic"]["memory"].clear()),
     "success.deterministic.memory.(0,0): missing"),
    ("gridworld", grid_results(c=lambda r: r["success"]["deterministic"]["q_values"]["(0,0)"]
                               .update(up="high")),
     "success.deterministic.q_values.(0,0).up: got 'high' (a text); allowed: a number or null"),
    ("gridworld", grid_results(c=lambda r: r["success"]["deterministic"]["q_values"].clear()),
     "success.deterministic.q_values: empty"),
    ("gridworld", grid_results(c=lambda r: r["policy"]["greedy_actions"].update(
        deterministic=["down"])), "policy.greedy_actions.deterministic: got ['down'] (a list)"),
    ("aibo_survival", {"explanations": {}}, "explanations: got {} (a mapping)"),
    ("aibo_survival", pet_results(why=None), "explanations[0].why: got None (null)"),
    ("aibo_survival", pet_results(state="P6\nxar: ok"), "explanations[0].state: got 'P6\\nxar"),
    ("aibo_survival", {"explanations": [[1]]}, "explanations[0]: got [1] (a list)"),
    ("aibo_preferences", {"users": {"A": {"explanations": "x"}}},
     "users.A.explanations: got 'x' (a text); allowed: a list"),
    ("aibo_preferences", {"users": {"=cmd()": {}}}, "users key: got '=cmd()'"),
])
def test_tabular_results_of_the_wrong_shape_are_one_line_naming_the_field(run, study, results,
                                                                        says):
    with pytest.raises(AskError) as raised:
        _scenario_tables(study, results, run)
    assert one_line(raised).startswith(f"{run / 'results.json'}: {says}"), str(raised.value)


def test_xar_ask_of_a_hostile_results_file_is_one_line_exit_2(run):
    (run / "results.json").symlink_to("/etc/hostname")
    done = xar("ask", run, "why not left at (1,2) facing north?")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.strip().splitlines() == [done.stderr.strip()]
    assert done.stderr.startswith(f"xar: error: {run / 'results.json'}: leads out of")
