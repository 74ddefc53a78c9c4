"""The set-up installs what every stage needs, karateclub included (with --no-deps)."""

import pytest


@pytest.mark.slow
def test_karateclub_graph2vec_imports():
    from karateclub import Graph2Vec

    assert Graph2Vec(workers=1).workers == 1


def test_console_script_is_installed():
    import shutil
    import sys
    from pathlib import Path

    assert shutil.which("xar") or (Path(sys.executable).parent / "xar").exists()
