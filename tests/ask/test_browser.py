"""The ask page in a real browser (issue 17): Debian's Chromium, headless, driven by
Playwright against a uvicorn server on loopback. Playwright's own browser downloads are not
used: the set-up (`make setup`) installs the system `chromium` this test launches."""


import pytest
from playwright.sync_api import sync_playwright

from xar_pipeline.ask.server import create_app, running

pytestmark = pytest.mark.slow  # drives Chromium, against a trained run

#: seconds to wait for an answer: one question is about a second, more on a loaded machine
ANSWER_TIMEOUT_MS = 180_000
PANELS_LOADED = "[...document.querySelectorAll('#conditions img')].every(i => i.complete)"


@pytest.fixture(scope="module")
def browser_page(chromium, served_run):
    """A page of headless Chromium on the ask page, and the JavaScript errors it raises."""
    with running(create_app([served_run])) as url, sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=chromium, headless=True)
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        errors = []
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.goto(url + "/")
        page.wait_for_selector("#cell-3-2")
        yield page, errors
        browser.close()


def ask_why_not(page, x, y, direction, key, door_open, action):
    page.click(f"#cell-{x}-{y}")
    page.select_option("#direction", direction)
    page.set_checked("#key", key)
    page.set_checked("#door-open", door_open)
    page.select_option("#action", action)
    page.click("#ask-why-not")


def test_a_why_not_shows_the_sentence_and_every_panel(browser_page):
    page, errors = browser_page
    ask_why_not(page, 3, 2, "south", True, True, "left")
    page.wait_for_function("document.getElementById('sentence').textContent.trim().length > 0",
                           timeout=ANSWER_TIMEOUT_MS)
    assert page.inner_text("#sentence").strip()
    assert page.inner_text("#error") == ""
    assert "(3,2)" in page.inner_text("#question-shown")
    assert page.locator("#cell-3-2.selected").count() == 1
    page.wait_for_function(PANELS_LOADED)
    widths = page.eval_on_selector_all("#conditions img", "images => images.map(i => "
                                       "i.naturalWidth)")
    assert widths and all(width > 0 for width in widths), widths
    assert page.locator("#conditions .condition").count() == 6
    assert page.inner_text("#user-model-method")  # a why-not says what the user expected
    assert page.locator("#session-questions li").count() >= 1
    assert errors == []


def test_a_state_that_cannot_occur_is_shown_on_the_error_line(browser_page):
    page, errors = browser_page
    ask_why_not(page, 0, 0, "east", False, False, "left")  # a wall
    page.wait_for_function("document.getElementById('error').textContent.length > 0",
                           timeout=ANSWER_TIMEOUT_MS)
    assert "wall" in page.inner_text("#error")
    assert page.is_visible("#error") and errors == []
