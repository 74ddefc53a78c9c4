import re
import shutil
from pathlib import Path

import pytest

from tests.tiny_manifest import write_tiny

from xar_pipeline.envs.keydoor import KeyDoorLayout

#: Shared fixtures that train an agent or drive a browser: every test that uses one, directly
#: or through another fixture (``served_run``, ``study``, ``client``, ...), is marked slow
#: (``make check`` leaves it out) without a mark of its own. A test module's own training
#: fixture is not in here: mark the tests that use it (see the README's Tests section).
SLOW_FIXTURES = frozenset({"tiny_run", "grid_run", "chromium"})


@pytest.hookimpl(tryfirst=True)  # before -m "not slow" deselects
def pytest_collection_modifyitems(items):
    for item in items:
        if SLOW_FIXTURES.intersection(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)


#: a test module marked slow as a whole (``pytestmark = pytest.mark.slow`` at its top level)
SLOW_MODULE = re.compile(r"^pytestmark = pytest\.mark\.slow\b", re.MULTILINE)


def fast_only(config) -> bool:
    """Whether this session runs the fast tests only (``-m "not slow"``, ``make check``)."""
    return config.getoption("markexpr", "").replace(" ", "") == "notslow"


def pytest_configure(config):
    # Hypothesis' pytest plugin imports all of hypothesis at the end of every session (1 s, a
    # tenth of the fast run); only the fuzz tests use it, and they are slow.
    if fast_only(config):
        config.pluginmanager.set_blocked("hypothesispytest")


def pytest_ignore_collect(collection_path, config):
    """Under ``-m "not slow"``, a module marked slow as a whole is not even imported (its
    imports, hypothesis, Ray, playwright, are a good part of the fast run's time); pytest then
    does not count its tests as deselected."""
    if (collection_path.suffix == ".py" and collection_path.name.startswith("test_")
            and fast_only(config)
            and SLOW_MODULE.search(collection_path.read_text(encoding="utf-8"))):
        return True
    return None


@pytest.fixture
def tiny_layout() -> KeyDoorLayout:
    """5 x 5 room: key at (1,1), door at (2,2), goal at (3,3); agent at (1,2) facing north.

    ``#####``
    ``#K#.#``   K key, D door, G goal, ^ agent
    ``#^D.#``
    ``#.#G#``
    ``#####``
    """
    return KeyDoorLayout(size=5, keys=((1, 1),), door=(2, 2), agent=(1, 2, 3))


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """A finished run of the tiny manifest (tests/ask, tests/user_study); copy it before
    writing into it."""
    from xar_pipeline.run import load_manifest, run_experiment

    root = tmp_path_factory.mktemp("tiny-run")
    out = root / "tiny"
    run_experiment(load_manifest(write_tiny(root / "tiny.yaml")), out, log=lambda m: None)
    return out


@pytest.fixture(scope="session")
def chromium() -> str:
    """The system Chromium the browser tests drive; a failure, not a skip, where it is
    missing: the set-up (make test) installs it."""
    found = shutil.which("chromium")
    if found is None:
        pytest.fail("no `chromium` on PATH: the browser tests drive the system Chromium (`make "
                    "test` installs it on Debian; elsewhere install a Chromium named chromium)")
    return found


@pytest.fixture(scope="module")
def browser(chromium):
    """A headless Chromium of the system's, through Playwright, for one test module."""
    from playwright.sync_api import sync_playwright  # the browser tests only

    with sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=chromium, headless=True)
        yield launched
        launched.close()
