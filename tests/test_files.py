import os
import stat

import pytest

from xar_pipeline._files import write_atomic, write_json


def test_a_written_file_gets_the_permissions_of_the_umask_in_force_when_it_is_written(tmp_path):
    previous = os.umask(0o027)  # not the usual 022: the umask at import time must not count
    try:
        written = write_json(tmp_path / "a.json", {"x": 1})
    finally:
        os.umask(previous)
    assert stat.S_IMODE(written.stat().st_mode) == 0o640
    assert written.read_text() == '{\n  "x": 1\n}\n'
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]  # no temporary file left


def test_a_failed_write_leaves_neither_the_file_nor_a_temporary_one(tmp_path):
    def fail(tmp):
        tmp.write_text("half")
        raise RuntimeError("interrupted")

    with pytest.raises(RuntimeError, match="interrupted"):
        write_atomic(tmp_path / "b.json", fail)
    assert list(tmp_path.iterdir()) == []
