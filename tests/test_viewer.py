"""The interactive trace viewer (``show-trace --html``): the page itself, then a real browser.

The browser tests open the page in headless Chromium through selenium and read the DOM
after stepping with the keyboard and the buttons; they skip when chromium, chromedriver
or selenium is missing (``.ci/run`` installs them).  ``AAM_VIEWER_SCREENSHOT=PATH``
makes the 7961 test save its screenshot there (how ``docs/viewer.png`` was made).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

from checkers.cli.show_trace import main as show_trace
from checkers.traces.format import load_trace
from checkers.traces.html import viewer_page

ROOT = Path(__file__).resolve().parent.parent
T7961 = ROOT / "docs/traces/loss_of_separation-n4-00007961.json"
LIVELOCK = ROOT / "docs/traces/livelock-all-give-way-n3-00000533.json"
CHROMEDRIVER = "/usr/bin/chromedriver"


# -- the page, without a browser ------------------------------------------------------
def test_page_is_self_contained():
    page = viewer_page(load_trace(T7961))
    # no external resource of any kind: scripts and styles inline, no URL fetched
    assert not re.search(r"""<(script|link|img|iframe)[^>]*\b(src|href)=""", page)
    assert "http://" not in page.replace("http://www.w3.org/2000/svg", "") and "https://" not in page
    data = json.loads(re.search(r'<script type="application/json" id="trace-data">(.*?)</script>', page, re.DOTALL).group(1))
    assert data["trace"]["index"] == 7961 and len(data["decisions"]) == 4
    assert len(data["text"]["aircraft"]) == 4 and len(data["text"]["aircraft"][3]) == 4
    assert "keeps the give-way move SW" in data["text"]["aircraft"][3][3]
    for hook in ('id="time"', 'id="slider"', 'id="play"', 'id="pause"', 'id="prev"', 'id="next"', 'id="decision"',
                 'id="step-text"', 'id="violation-text"', 'id="cycle"', 'id="lattice"'):
        assert hook in page


def test_show_trace_html_cli(tmp_path, capsys):
    out = tmp_path / "v.html"
    assert show_trace([str(T7961), "--html", str(out)]) == 0
    assert out.read_text().startswith("<!doctype html>")
    assert show_trace([str(T7961), "--html", str(tmp_path / "v.png")]) == 2
    assert not (tmp_path / "v.png").exists()
    assert show_trace(["--html", str(tmp_path / "r.html")]) == 2
    assert capsys.readouterr().err.count("\n") == 2


def test_results_page_lists_every_counterexample(tmp_path):
    from checkers.cli.check_safety import main as check_safety

    rules = ROOT / "examples/weak-rules.toml"
    results = tmp_path / "r.jsonl"
    assert check_safety(["--n", "2", "--rules", str(rules), "--results", str(results), "--json", "--no-progress"]) == 1
    losses = [json.loads(x)["index"] for x in results.read_text().splitlines() if '"loss_of_separation"' in x]
    assert len(losses) == 21  # the README's count for the weak table
    out = tmp_path / "r.html"
    assert show_trace(["--html", str(out), "--results", str(results), "--rules", str(rules)]) == 0
    page = out.read_text()
    assert re.findall(r'<li class="counterexample" data-index="(\d+)"', page) == [str(i) for i in losses]
    # the wrong options are caught: the paper's table keeps these configurations safe
    assert show_trace(["--html", str(tmp_path / "x.html"), "--results", str(results)]) == 2
    assert not (tmp_path / "x.html").exists()


# -- a real browser ------------------------------------------------------------------
def _browser():
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.common.exceptions import WebDriverException
    from selenium.webdriver.chrome.service import Service

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None or not os.path.exists(CHROMEDRIVER):
        pytest.skip("chromium / chromedriver not installed (apt-get install chromium chromium-driver)")
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--window-size=1200,700"):
        opts.add_argument(flag)
    profile = tempfile.mkdtemp(prefix="aam-chromium-")
    opts.add_argument(f"--user-data-dir={profile}")
    try:
        driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    except WebDriverException as exc:  # a broken install: skip rather than fail the suite
        shutil.rmtree(profile, ignore_errors=True)
        pytest.skip(f"chromium does not start: {str(exc).splitlines()[0]}")
    return driver, profile


@pytest.fixture(scope="module")
def browser():
    """One headless Chromium for the module (each test loads its own page)."""
    driver, profile = _browser()
    yield driver
    driver.quit()
    shutil.rmtree(profile, ignore_errors=True)


def test_browser_tests_skip_cleanly_without_chromedriver(monkeypatch):
    monkeypatch.setattr(sys.modules[__name__], "CHROMEDRIVER", "/nonexistent/chromedriver")
    with pytest.raises(pytest.skip.Exception, match="chromium / chromedriver not installed"):
        _browser()


def _open(browser, trace: Path, tmp_path: Path):
    from selenium.webdriver.common.by import By

    page = tmp_path / "viewer.html"
    assert show_trace([str(trace), "--html", str(page)]) == 0
    browser.get(page.as_uri())
    return lambda css: browser.find_element(By.CSS_SELECTOR, css)


def test_browser_steps_to_the_violation_of_7961(browser, tmp_path):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    find = _open(browser, T7961, tmp_path)
    assert find("#time").text == "0"
    assert browser.find_elements(By.CSS_SELECTOR, ".aircraft.violation") == []
    assert len(browser.find_elements(By.CSS_SELECTOR, ".aircraft[data-id]")) == 4
    body = find("body")
    for _ in range(3):
        body.send_keys(Keys.ARROW_RIGHT)
    assert find("#time").text == "3"
    find('.aircraft[data-id="3"]').click()  # select aircraft 3: its decision at t = 3
    decision = find("#decision").text
    assert decision.startswith("aircraft 3 (priority 3): plan (-2,1) → (2,0)")
    assert "aircraft 3 (nominal SE) sees aircraft 0 at θ = 120°: give way" in decision
    assert "re-choice right 120° W to (0,1): blocked, it meets aircraft 2 at (0,1)" in decision
    assert "every re-choice is blocked: aircraft 3 keeps the give-way move SW" in decision
    find("#next").click()  # the step button
    assert find("#time").text == "4" and find("body").get_attribute("data-t") == "4"
    pair = sorted(e.get_attribute("data-id") for e in browser.find_elements(By.CSS_SELECTOR, ".aircraft.violation"))
    assert pair == ["1", "3"]
    assert len(browser.find_elements(By.CSS_SELECTOR, ".marker.violation")) == 1
    assert find("#violation-text").text == "t = 4: LOSS OF SEPARATION: aircraft 1 and 3 swap along (1,0)–(1,1)"
    assert "that led here, at t = 3" in find("#decision-label").text
    body.send_keys(Keys.ARROW_RIGHT)  # the last state: stays
    assert find("#time").text == "4"
    body.send_keys(Keys.ARROW_LEFT)
    assert find("#time").text == "3" and browser.find_elements(By.CSS_SELECTOR, ".aircraft.violation") == []
    assert [e for e in browser.get_log("browser") if e["level"] == "SEVERE"] == []  # no script error
    shot = os.environ.get("AAM_VIEWER_SCREENSHOT")
    if shot:
        find("#next").click()
        find('.aircraft[data-id="3"]')  # still selected
        browser.save_screenshot(shot)


def test_browser_play_pause_and_slider(browser, tmp_path):
    import time

    find = _open(browser, T7961, tmp_path)
    browser.execute_script("document.getElementById('slider').value = 2;"
                           "document.getElementById('slider').dispatchEvent(new Event('input'));")
    assert find("#time").text == "2"
    find("#play").click()
    deadline = time.time() + 10
    while find("#time").text != "4" and time.time() < deadline:
        time.sleep(0.1)
    assert find("#time").text == "4"  # played to the end and stopped there
    assert find("#pause").get_attribute("disabled") == "true"  # stops itself at the end
    assert find("#play").get_attribute("disabled") is None
    find("#prev").click()
    assert find("#time").text == "3"
    find("#play").click()
    find("#pause").click()  # pausing before the first tick: time stays
    time.sleep(1.2)
    assert find("#time").text == "3"


def test_browser_marks_the_repeated_state_of_a_livelock(browser, tmp_path):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    find = _open(browser, LIVELOCK, tmp_path)
    body = find("body")
    body.send_keys(Keys.END)
    assert find("#time").text == "8"
    assert find("#cycle").text == "repeated state: t = 8 is the state of t = 5 (back to state 5)"
    assert len(browser.find_elements(By.CSS_SELECTOR, ".cycle-path")) == 3  # the lap, one per aircraft
    body.send_keys(Keys.ARROW_LEFT)
    assert find("#cycle").text == ""
    for _ in range(2):
        body.send_keys(Keys.ARROW_LEFT)
    assert find("#time").text == "5" and find("#cycle").get_attribute("class") == "repeated"
    assert browser.find_elements(By.CSS_SELECTOR, ".cycle-path") == []
    assert "aircraft 2 gives way: right 60° E: leaves the lattice" in find("#step-text").text


def test_browser_hover_shows_an_aircraft_decision(browser, tmp_path):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.keys import Keys

    find = _open(browser, T7961, tmp_path)
    find("body").send_keys(Keys.ARROW_RIGHT)  # t = 1: aircraft 2 gives way head-on and re-chooses
    ActionChains(browser).move_to_element(find('.aircraft[data-id="2"]')).perform()
    box = find("#decision")
    assert box.get_attribute("data-id") == "2"
    assert "head-on: its nominal direction W is a give-way heading (W, SW, SE): give way" in box.text
    assert "re-choice right 120° NE to (1,1): free, taken" in box.text


def test_browser_results_page_opens_each_counterexample(browser, tmp_path):
    from selenium.webdriver.common.by import By

    path = ROOT / "docs/report/traces/collaborative-greedy-no-backtracking-n4/loss_of_separation-00005466.json"
    doc = json.loads(path.read_text())
    record = {"index": doc["index"], "aircraft": [{k: a[k] for k in ("origin", "destination", "priority")} for a in doc["aircraft"]],
              "outcome": doc["outcome"], "subkind": None, "flown": [], "los": None}
    results = tmp_path / "r.jsonl"
    results.write_text(json.dumps({**record, "outcome": "safe"} | {"index": 0}) + "\n" + json.dumps(record) + "\n")
    page = tmp_path / "r.html"
    assert show_trace(["--html", str(page), "--results", str(results), "--resolver", "collaborative-greedy"]) == 0
    browser.get(page.as_uri())
    rows = browser.find_elements(By.CSS_SELECTOR, ".counterexample")
    assert [r.get_attribute("data-index") for r in rows] == ["5466"]
    rows[0].find_element(By.TAG_NAME, "a").click()
    browser.switch_to.frame(browser.find_element(By.ID, "viewer"))
    assert "5466" in browser.find_element(By.ID, "title").text
    browser.execute_script("viewer.go(3)")
    browser.find_element(By.CSS_SELECTOR, '.aircraft[data-id="3"]').click()
    assert "the round" not in browser.find_element(By.ID, "decision").text  # no fallback: greedy has no backtracking
    text = browser.find_element(By.ID, "decision").text
    assert "options (best first) 0:SW 1:W 2:NW; gets option 0" in text
    assert "option 1 W blocked by aircraft 2" in text and "no option is free: keeps its first" in text
    browser.execute_script("viewer.go(4)")
    pair = sorted(e.get_attribute("data-id") for e in browser.find_elements(By.CSS_SELECTOR, ".aircraft.violation"))
    assert pair == ["0", "3"]
