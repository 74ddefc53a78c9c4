"""The CLI's one error boundary (issue 27, row 10 and build item 5): whatever fails, the user
sees one line; a failure xar did not foresee names the file holding its full traceback."""

import errno
import re

import pytest

from xar_pipeline import cli
from xar_pipeline.errors import ManifestError


def failing(exc):
    def command(args):
        raise exc
    return command


def run_failing(monkeypatch, capsys, exc):
    monkeypatch.setitem(cli.COMMANDS, "validate", failing(exc))
    status = cli.main(["validate", "m.yaml"])
    return status, capsys.readouterr().err


@pytest.mark.parametrize("exc, said", [
    (OSError(errno.ENOSPC, "No space left on device", "runs/out/panels"),
     "xar: error: runs/out/panels: No space left on device"),
    (OSError(errno.ENAMETOOLONG, "File name too long", "x" * 300),
     "File name too long"),
    (PermissionError(errno.EPERM, "Operation not permitted", "runs/immutable"),
     "runs/immutable: Operation not permitted"),
    (RecursionError("maximum recursion depth exceeded"), "xar: error: input nested too deeply"),
    (MemoryError(), "xar: error: out of memory"),
])
def test_a_foreseen_failure_is_one_line(monkeypatch, capsys, exc, said):
    status, err = run_failing(monkeypatch, capsys, exc)
    assert status == 2 and said in err and len(err.splitlines()) == 1


def test_a_bug_is_one_line_naming_the_traceback_file(monkeypatch, capsys):
    status, err = run_failing(monkeypatch, capsys, KeyError("surprise"))
    assert status == cli.BUG and len(err.splitlines()) == 1
    assert "internal error (KeyError" in err and "bug in xar" in err
    path = re.search(r"in (\S+\.txt)$", err.strip())[1]
    with open(path, encoding="utf-8") as written:
        text = written.read()
    assert text.startswith("Traceback") and "KeyError: 'surprise'" in text


def test_control_characters_of_a_users_file_are_escaped(monkeypatch, capsys):
    status, err = run_failing(monkeypatch, capsys,
                              ManifestError("m.yaml: name: got '\x1b]0;pwned\x07\x1b[2J'"))
    assert status == 2 and "\x1b" not in err and "\x07" not in err
    assert r"\x1b]0;pwned\x07\x1b[2J" in err
