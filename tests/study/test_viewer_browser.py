"""The report's viewer in a real browser: headless Chromium (Debian's
``chromium``) driven by Playwright for Python.

Without Chromium these tests skip, unless ``HANDEYE_REQUIRE_BROWSER`` is set
(``.ci/run`` installs Chromium and sets it), when they fail.
"""

import json
import os
import re
import shutil
from pathlib import Path

import pytest

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def _chromium() -> str | None:
    for candidate in (os.environ.get("HANDEYE_CHROMIUM"), shutil.which("chromium"), shutil.which("chromium-browser"), "/usr/bin/chromium"):
        if candidate and Path(candidate).exists():
            return candidate
    return None


@pytest.fixture(scope="module")
def browser():
    executable = _chromium()
    if executable is None:
        message = "no Chromium here (apt-get install chromium); .ci/run installs it"
        if os.environ.get("HANDEYE_REQUIRE_BROWSER"):
            pytest.fail(message)
        pytest.skip(message)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=executable, args=FLAGS)  # Playwright gives it a new empty profile
        yield chromium
        chromium.close()


@pytest.fixture()
def page(browser, small_report):
    out, done = small_report
    assert done.returncode == 0, done.stderr
    context = browser.new_context(viewport={"width": 1200, "height": 1000})
    tab = context.new_page()
    problems = []
    requests = []
    tab.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type in ("error", "warning") else None)
    tab.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    tab.on("request", lambda r: requests.append(r.url))
    tab.goto((out / "report.html").as_uri())
    tab.wait_for_function("document.body.dataset.frame !== undefined")
    tab.problems, tab.requests = problems, requests
    yield tab
    context.close()


def _data(small_report) -> dict:
    out, _ = small_report
    text = (out / "report.html").read_text()
    blob = re.search(r'<script type="application/json" id="viewer-data">(.*?)</script>', text, re.S).group(1)
    return json.loads(blob.replace("<\\/", "</"))


def _frame(tab) -> int:
    return int(tab.evaluate("document.body.dataset.frame"))


def _canvas(tab, which="v-sim") -> str:
    return tab.evaluate(f"document.getElementById('{which}').toDataURL()")


def test_the_page_loads_offline_with_no_console_error_and_a_screenshot(page, tmp_path):
    """It opens from disk, asks the network for nothing, logs no error, and shows every problem; a screenshot is saved."""
    assert page.problems == []
    assert all(url.startswith(("file:", "data:")) for url in page.requests), page.requests
    assert page.locator("#v-problem option").all_text_contents() == ["problem1", "problem2", "problem3"]
    assert page.locator("#v-run option").count() == 10  # half of problem1's 20 runs (the paper's protocol; the runs at scale are not in the viewer)
    shot = Path(os.environ.get("HANDEYE_SCREENSHOTS", tmp_path)) / "viewer.png"
    shot.parent.mkdir(parents=True, exist_ok=True)
    page.locator("#viewer").screenshot(path=str(shot))
    assert shot.stat().st_size > 20_000
    assert page.locator("#v-sexpr").text_content().startswith("(")
    assert page.locator("#v-tree circle").count() > 10


def test_play_advances_the_frames(page):
    """Play moves the arm: the frame counter rises and the picture changes; pause stops it."""
    before = _canvas(page)
    assert _frame(page) == 0
    page.click("#v-play")
    page.wait_for_function("+document.body.dataset.frame >= 3", timeout=10_000)
    page.click("#v-play")  # pause
    stopped = _frame(page)
    page.wait_for_timeout(400)
    assert _frame(page) == stopped >= 3
    assert _canvas(page) != before
    assert re.fullmatch(rf"frame {stopped} / \d+", page.text_content("#v-frame"))


def test_step_and_scrub(page):
    page.click("#v-forward")
    page.click("#v-forward")
    assert _frame(page) == 2
    page.click("#v-back")
    assert _frame(page) == 1
    last = int(page.get_attribute("#v-scrub", "max"))
    page.locator("#v-scrub").fill(str(last))
    assert _frame(page) == last > 1


def test_choosing_another_run_changes_the_animation(page, small_report):
    """Two runs whose robot programs took different paths: switching runs shows another animation."""
    data = _data(small_report)
    for p, problem in enumerate(data["problems"]):
        paths = {i: problem["sims"][r["robot"]["sim"]]["path"] for i, r in enumerate(problem["runs"]) if r["robot"]}
        pairs = [(a, b) for a in paths for b in paths if a < b and paths[a] != paths[b]]
        if pairs:
            break
    else:
        pytest.fail("no problem has two runs with different programs on the robot")
    a, b = pairs[0]
    page.select_option("#v-problem", str(p))
    page.select_option("#v-run", str(a))
    last = int(page.get_attribute("#v-scrub", "max"))
    page.locator("#v-scrub").fill(str(last))
    first_end, first_caption = _canvas(page), page.text_content("#v-sim-caption")
    page.select_option("#v-run", str(b))
    assert _frame(page) == 0
    page.locator("#v-scrub").fill(page.get_attribute("#v-scrub", "max"))
    assert _canvas(page) != first_end
    moves = problem["sims"][problem["runs"][b]["robot"]["sim"]]["moves"]
    assert f"{moves} moves" in page.text_content("#v-sim-caption")
    assert page.problems == []
    assert first_caption


def test_the_robot_side_plays_the_run_on_the_robot(page, small_report):
    """The program sent to the robot is shown on both sides; the robot's caption is its ground-truth verdict."""
    data = _data(small_report)
    run = next(r for r in data["problems"][0]["runs"] if r["robot"])  # the viewer opens on the first problem's first run sent to the robot
    caption = page.text_content("#v-robot-caption")
    assert ("succeeds" if run["robot"]["success"] else "fails") in caption
    blank = page.evaluate("(() => { const c = document.createElement('canvas'); c.width = 480; c.height = 360; return c.toDataURL(); })()")
    assert _canvas(page, "v-robot") != blank


def test_a_generation_chosen_on_the_learning_curve_shows_its_best_program(page, small_report):
    """Clicking generation g on the learning curve shows that generation's best program, as stored in the results database."""
    import sqlite3

    out, _ = small_report
    run_label = page.locator("#v-run option").nth(int(page.eval_on_selector("#v-run", "e => e.value"))).text_content()
    run = int(re.match(r"run (\d+)", run_label).group(1))
    with sqlite3.connect(out / "results.sqlite") as db:
        stored = dict(db.execute(
            "SELECT generation, g.best_program FROM generations g JOIN experiments e ON e.id = g.experiment WHERE e.name = 'problem1/table' AND g.run = ?", (run,)).fetchall())
    points = page.locator("#v-learning circle.v-point[data-x='0']")
    points.first.click()
    assert page.eval_on_selector("#v-program", "e => e.value") == "g0"
    assert page.text_content("#v-sexpr") == stored[0]
    assert "generation 0" in page.text_content("#v-program-title")
    page.select_option("#v-program", "g9")
    assert page.text_content("#v-sexpr") == stored[9]
