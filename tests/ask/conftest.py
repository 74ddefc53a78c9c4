"""The finished runs the ask tests ask, each made once per test session (the tiny key/door
run is ``tiny_run``, in tests/conftest.py)."""

import shutil
from pathlib import Path

import pytest

from xar_pipeline.run import load_manifest, run_experiment

#: questions whose plan is one or two steps (the tiny room's goal is at (3,3)), so fast
GOOD_QUESTION = "why not left at (3,2) facing south with the key, door open?"
GOOD_STATE = {"x": 3, "y": 1, "direction": "south", "key": True, "door_open": True}


@pytest.fixture(scope="module")
def served_run(tiny_run, tmp_path_factory) -> Path:
    """This module's own copy of the tiny run (questions write their panels into it)."""
    return Path(shutil.copytree(tiny_run, tmp_path_factory.mktemp("served") / "tiny"))


@pytest.fixture(scope="session")
def grid_run(tmp_path_factory) -> Path:
    """A finished tiny grid-world run: a study whose states are cells named in text (asking
    it writes nothing)."""
    from tests.studies.gridworld.test_xar_run import TINY as GRID, write

    root = tmp_path_factory.mktemp("ask-grid")
    run_experiment(load_manifest(write(root / "grid.yaml", GRID)), root / "grid",
                   log=lambda m: None)
    return root / "grid"
