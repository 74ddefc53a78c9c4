"""Screenshots of the user study's pages (``xar study`` / ``xar serve STUDY``) for the docs.

    .venv/bin/python benchmarks/study_screenshot.py RUN [--out docs] [--participants 6]

Prepares a study from the finished key/door run RUN into a scratch folder (the run is only
read), serves it on loopback and, with the system's headless Chromium (as the browser tests
drive it; Playwright's own browser downloads are not used), saves full-page screenshots,
1100 pixels wide, of

- ``study_page.png``: the first participant's first page (the situation, the robot's
  explanation, question 1's maps);
- ``study_ratings.png``: their next page (the seven-point scales), after choosing the robot's
  map in question 1, so that question 2 is asked too;
- ``study_admin.png``: the admin page (token from ``STUDY/admin_token``) once the first
  participant has answered their first situation and the second has answered one page.
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import sys
import tempfile
from pathlib import Path

from playwright.sync_api import sync_playwright

from xar_pipeline.ask.server import create_app, running
from xar_pipeline.user_study.prepare import prepare_study

WIDTH, HEIGHT = 1100, 800
ALL_IMAGES_LOADED = "[...document.images].every(i => i.complete && i.naturalWidth > 0)"


def answer_page(page, true_map: str | None, rating: int = 5) -> None:
    """Answer the page on screen by clicking (question 1: the robot's map) and press Next."""
    if page.locator("input[name=q1]").count():
        page.locator(f"input[name=q1][value='{true_map}']").click()
    names = page.eval_on_selector_all("form input[type=radio]",
                                      "els => [...new Set(els.map(e => e.name))]")
    for name in names:
        if name != "q1":
            page.locator(f"input[name='{name}'][value='{rating}']").click()
    with page.expect_navigation():
        page.get_by_role("button", name="Next").click()


def shoot(page, path: Path) -> None:
    page.wait_for_function(ALL_IMAGES_LOADED)
    page.screenshot(path=str(path), full_page=True)
    print(f"wrote {path}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a finished run of the key/door study")
    parser.add_argument("--out", type=Path, default=Path("docs"), help="where the PNGs go")
    parser.add_argument("--participants", type=int, default=6,
                        help="participants of the scratch study (a multiple of the conditions)")
    args = parser.parse_args(argv)
    chromium = shutil.which("chromium")
    if chromium is None:
        sys.exit("no `chromium` on PATH (Debian: apt-get install chromium)")
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="xar-study-") as scratch:
        folder = prepare_study(args.run, Path(scratch) / f"{args.run.resolve().name}-study",
                               args.participants)
        spec = json.loads((folder / "study.json").read_text(encoding="utf-8"))
        true_map = {s["id"]: s["true_map"] for s in spec["scenarios"]}
        with open(folder / "schedule.csv", encoding="utf-8", newline="") as f:
            codes = list(dict.fromkeys(row["code"] for row in csv.DictReader(f)))
        token = (folder / "admin_token").read_text(encoding="utf-8").strip()
        with running(create_app([folder])) as url, sync_playwright() as playwright:
            base = f"{url}/studies/{folder.name}"
            browser = playwright.chromium.launch(executable_path=chromium, headless=True)
            page = browser.new_page(viewport={"width": WIDTH, "height": HEIGHT})
            errors: list[str] = []
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.goto(f"{base}/p/{codes[0]}")
            scenario = page.get_attribute("input[name=scenario]", "value")
            shoot(page, args.out / "study_page.png")
            answer_page(page, true_map[scenario])
            shoot(page, args.out / "study_ratings.png")
            answer_page(page, true_map[scenario])  # the ratings
            answer_page(page, true_map[scenario])  # likability: the first situation done
            page.goto(f"{base}/p/{codes[1]}")
            answer_page(page, true_map[page.get_attribute("input[name=scenario]", "value")])
            page.set_extra_http_headers({"X-Xar-Admin-Token": token})  # never in the address
            page.goto(f"{base}/admin")
            shoot(page, args.out / "study_admin.png")
            browser.close()
    if errors:
        sys.exit(f"the pages raised JavaScript errors: {errors}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
