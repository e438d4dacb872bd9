"""One real-browser end-to-end test: `streamlit run app/main.py` driven by Debian's Chromium.

Starts the server on a free port, waits for /_stcore/health, opens the Explore page, checks the
recorded run is drawn (graph iframe, ranking, a curve), runs Mini-Craft to its end and checks the
page lands on the end (the last event on the Moment slider and in the status strip, the finished
headline), clicks Step a few times on a small synthetic world, checks the page follows the live
run, takes the rule's pick and then another one as "Be the rule" (each headline says who chose what),
then Run to end -> Stop ("stopped at event K") -> branch at a past choice -> Compare shows the
branch next to its original -> the Tour through every stop -> Draw a world -> run it in Explore.
The Mini-Craft run ends with the event count and system probes of ``hrc run`` with the settings of
the page's "Made with" line, run beside it. No request leaves the machine, and the server log has no "missing
ScriptRunContext" warning. Screenshots of the finished Mini-Craft run, Explore, the branch and
Compare go to the pytest tmp dir (copied next to $HRC_SCREENSHOT when that is set). Skipped only
when /usr/bin/chromium is absent.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from urllib.parse import urlparse

import pytest

REPO = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]
SERVER_START_S = 60
IDLE = "[data-testid='stApp'][data-test-script-state='notRunning']"
STEPS = 5
"""Five events on a tree world: sample, discover, train, evaluate, then the first ranked choice."""
RUN_WAIT_MS = 600_000
"""Waits on page state (a run going on, a branch being made) get minutes: a loaded 2-core machine
is slow, and each wait ends as soon as the page says so."""
RUN_PAST_CHOICES_JS = """() => { const t = document.body.innerText;
    const m = t.match(/Running\u2026 (\\d+) events/);
    return (m !== null && Number(m[1]) >= 10) || t.includes('finished:'); }"""
"""The background run has stepped past a few intervention choices (its progress line), or is over."""

pytestmark = [pytest.mark.browser, pytest.mark.skipif(not Path(CHROMIUM).exists(),
                                                       reason="Debian chromium (/usr/bin/chromium) is not installed")]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


FINISHED_JS = """() => { const s = (document.querySelector('.hrc-strip') || {}).innerText || '';
    const m = s.match(/event (\\d+) of (\\d+)/); const t = document.body.innerText;
    return m !== null && m[1] === m[2] && Number(m[2]) > 10 && t.includes('finished:') && !t.includes('Running\u2026'); }"""
"""The live run is over and the page shows its last event with the finished headline."""
LOCAL_HOSTS = {"127.0.0.1", "localhost"}
SERVER_LOG: dict[str, Path] = {}
"""The running server's log file (stdout and stderr), read at the end of the walk."""


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    port = int(os.environ.get("HRC_TEST_PORT") or _free_port())  # a fixed port on shared machines
    streamlit = str(Path(sys.executable).with_name("streamlit"))
    log = tmp_path_factory.mktemp("server") / "server.log"
    out = open(log, "w")
    proc = subprocess.Popen([streamlit, "run", str(REPO / "app" / "main.py"), "--server.headless", "true",
                             "--server.port", str(port), "--browser.gatherUsageStats", "false",
                             "--server.fileWatcherType", "none"], cwd=REPO,
                            stdout=out, stderr=subprocess.STDOUT)
    SERVER_LOG["path"] = log
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + SERVER_START_S
    while True:
        try:
            if urllib.request.urlopen(url + "/_stcore/health", timeout=2).read() == b"ok":
                break
        except OSError:
            pass
        if time.monotonic() > deadline or proc.poll() is not None:
            proc.kill()
            pytest.fail("the Streamlit server did not become healthy")
        time.sleep(0.2)
    yield url
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
    out.close()


def _hrc_run_like(made_with: str, out: Path) -> subprocess.Popen:
    """Start ``hrc run`` on Mini-Craft with the rule, discovery, seed and budget of the page's "Made
    with" line, in the background (it runs beside the page's own run)."""
    m = re.search(r"rule (\S+) · discovery (\S+) · seed (\d+) · budget ([\d,]+) probes", made_with)
    assert m, made_with
    rule, discovery, seed, budget = m.group(1), m.group(2), m.group(3), m.group(4).replace(",", "")
    hrc = str(Path(sys.executable).with_name("hrc"))
    log = open(out.with_suffix(".log"), "w")
    return subprocess.Popen([hrc, "run", "--env", "minicraft", "--rule", rule, "--discovery", discovery, "--seed", seed,
                             "--budget", budget, "--out", str(out), "--quiet"], cwd=REPO, stdout=log,
                            stderr=subprocess.STDOUT)


def _idle(page, timeout_ms: int = 120_000) -> None:
    page.wait_for_timeout(300)  # let a click's rerun start before waiting for it to end
    page.wait_for_selector(IDLE, timeout=timeout_ms)


def _choose(page, selectbox, option: str, tries: int = 3) -> None:
    """Open a selectbox and pick ``option``. A rerun that redraws the sidebar while the list opens closes
    it again (seen on a loaded machine), so the list is opened again, up to ``tries`` times."""
    for k in range(tries):
        selectbox.click()
        item = page.get_by_role("option", name=option)
        try:
            item.wait_for(timeout=10_000)
        except Exception:
            if k == tries - 1:
                raise
            _idle(page)
            continue
        item.click()
        return


def test_explore_end_to_end(server, tmp_path):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1500, "height": 2400})
            outside: list[str] = []  # every request to a host other than this machine (favicon, fonts, CDNs)
            page.on("request", lambda r: outside.append(r.url) if urlparse(r.url).scheme in ("http", "https")
                    and urlparse(r.url).hostname not in LOCAL_HOSTS else None)
            page.goto(server)
            _idle(page)
            # The recorded run: graph iframe (pyvis canvas drawn), ranking, curves.
            frame = page.frame_locator("iframe").first
            frame.locator("canvas").first.wait_for(timeout=30_000)
            assert page.get_by_text("Why this intervention?").is_visible()
            page.locator("[data-testid='stDataFrame']").nth(1).wait_for(timeout=30_000)  # ranking + timeline
            page.locator(".js-plotly-plot").first.wait_for(timeout=30_000)
            assert "recorded" in page.locator(".hrc-badge").first.inner_text()

            # Mini-Craft, Run to end: the page must land on the end, not on event 1 (the bug).
            sidebar = page.get_by_test_id("stSidebar")
            sidebar.get_by_text("Environment").wait_for()
            _choose(page, sidebar.locator("[data-testid='stSelectbox']").first, "Mini-Craft")
            _idle(page)
            changed = sidebar.get_by_text("changed: Reset to apply")
            changed.first.wait_for(timeout=60_000)  # the recorded run is still shown (a loaded machine reruns late)
            assert changed.count() == 1
            page.get_by_role("button", name="Reset").click()
            changed.first.wait_for(state="detached", timeout=60_000)
            _idle(page)
            made_with = page.get_by_text("Made with: Mini-Craft").first.inner_text()
            cli = _hrc_run_like(made_with, tmp_path / "cli_minicraft")  # the same run from the command line
            page.get_by_role("button", name="Run to end").click()
            page.wait_for_function(FINISHED_JS, timeout=RUN_WAIT_MS)
            _idle(page)
            strip = page.locator(".hrc-strip").first.inner_text()
            n = int(strip.split("event ", 1)[1].split(" of ", 1)[0])
            assert f"event {n} of {n}" in strip and "not yet" not in strip  # the goal is controllable
            assert cli.wait(RUN_WAIT_MS / 1000) == 0, (tmp_path / "cli_minicraft.log").read_text()[-2000:]
            events = [json.loads(line) for line in (tmp_path / "cli_minicraft" / "events.jsonl").read_text().splitlines()]
            from app.views.style import fmt_int
            shown = re.search(r"system probes\s*\n?\s*([^\n]+)", strip, re.I).group(1).strip()
            success = [e["success"] for e in events if e["kind"] == "Evaluated"][-1]
            assert (n, shown) == (len(events), fmt_int(events[-1]["probes"])), (n, shown, len(events), events[-1]["probes"])
            assert f"success {success:.2f}" in strip, (strip, success)
            moment = page.get_by_test_id("stSlider").filter(has_text="Moment (event)")
            assert moment.get_by_test_id("stSliderThumbValue").first.inner_text() == f"event {n}"
            assert page.get_by_text("finished:").first.is_visible()
            frame = page.frame_locator("iframe").first
            frame.locator("canvas").first.wait_for(timeout=30_000)
            page.mouse.move(0, 0)
            page.wait_for_timeout(1000)
            page.screenshot(path=str(tmp_path / "app_minicraft_end.png"), full_page=True)

            # Switch to a small synthetic tree so Steps are quick, then step a few times.
            _idle(page)
            _choose(page, sidebar.locator("[data-testid='stSelectbox']").first, "Synthetic tree")
            _idle(page)
            page.get_by_role("button", name="Reset").click()  # apply it: a new live run
            _idle(page)
            for k in range(1, STEPS + 1):
                page.get_by_role("button", name="Step", exact=True).click()
                # Each Step adds one engine event: wait until the status strip says so.
                page.wait_for_function(
                    "k => (document.querySelector('.hrc-strip') || {}).innerText?.includes(`event ${k} of ${k}`)",
                    arg=k, timeout=120_000)
                _idle(page)
            strip = page.locator(".hrc-strip").first.inner_text()
            assert f"event {STEPS} of {STEPS}" in strip
            assert "live" in page.locator(".hrc-badge").first.inner_text()
            frame = page.frame_locator("iframe").first
            frame.locator("canvas").first.wait_for(timeout=30_000)
            assert page.locator(".js-plotly-plot").count() >= 1
            assert page.get_by_text("Why this intervention?").is_visible()
            assert page.get_by_text("Rule hybrid chose").count() == 1  # the ranking behind the 5th event
            page.locator("[data-testid='stDataFrame']").nth(1).wait_for(timeout=30_000)  # ranking + timeline
            page.mouse.move(0, 0)  # no tooltip in the screenshot
            page.wait_for_timeout(1000)  # vis-network draws after load
            shot = tmp_path / "app_screenshot.png"
            page.screenshot(path=str(shot), full_page=True)

            # Be the rule: take the rule's own pick once, then another candidate; each headline says so.
            page.get_by_text("Be the rule: choose the interventions yourself").click()
            _idle(page)
            said = {"same": False, "other": False}
            for _ in range(12):
                if all(said.values()):
                    break
                if page.get_by_role("button", name="Intervene").count() == 0:
                    to_choice = page.get_by_role("button", name="Step to the next choice")
                    if to_choice.count() == 0:  # the run has finished: no choice left
                        break
                    to_choice.click()
                    _idle(page)
                    continue
                turn = page.locator("p").filter(has_text="Your turn").first.inner_text().strip()
                rule_pick = re.search(r"would pick (.+?)(?: \(the next member.*)?\.$", turn).group(1)
                if said["same"]:
                    pick = page.get_by_test_id("stSelectbox").filter(has_text="Intervene on")
                    pick.click()
                    others = page.get_by_role("option").filter(has_not_text=rule_pick)
                    if others.count() == 0:  # one candidate: the rule's pick is the only choice
                        page.keyboard.press("Escape")
                        page.get_by_role("button", name="Intervene").click()
                        _idle(page)
                        continue
                    other = others.first.inner_text().strip()
                    others.first.click()
                    _idle(page)
                page.get_by_role("button", name="Intervene").click()
                _idle(page)
                if not said["same"]:
                    page.get_by_text(f"as rule hybrid would have").first.wait_for(timeout=30_000)
                    said["same"] = True
                else:
                    page.get_by_text(f"You chose {other}").filter(has_text=f"would have chosen {rule_pick}").first.wait_for(
                        timeout=30_000)
                    said["other"] = True
            assert said["same"], "Be the rule never reached a choice"
            page.screenshot(path=str(tmp_path / "app_be_the_rule.png"), full_page=True)
            page.get_by_text("Be the rule: choose the interventions yourself").click()  # off again
            _idle(page)

            # Run to end in the background, then Stop (or find it finished, on a fast machine).
            page.get_by_role("button", name="Run to end").click()
            page.wait_for_function(RUN_PAST_CHOICES_JS, timeout=RUN_WAIT_MS)
            stop = page.get_by_role("button", name="Stop", exact=True)
            stopped = False
            if stop.count():
                try:
                    stop.first.click(timeout=10_000)
                    stopped = True
                except Exception:  # the run ended between the check and the click: nothing to stop
                    pass
            if stopped:
                # said at once, then for good once the engine is back; or the run reached its end first (a
                # click on a Stop button the server has already dropped with the finished run gets no answer)
                finished = page.get_by_text("finished:")
                said = (page.get_by_text("Stopping at event").or_(page.get_by_text("Stopped at event"))
                        .or_(page.get_by_text("before Stop took effect")).or_(finished))
                try:
                    said.first.wait_for(timeout=RUN_WAIT_MS)  # seconds when quiet; a loaded 2-core machine is slower
                except Exception:
                    page.screenshot(path=str(tmp_path / "stop_not_said.png"), full_page=True)
                    raise AssertionError("Stop was not said; the page read: "
                                         + page.inner_text("body")[:3000]) from None
                page.get_by_text("Stopped at event").or_(page.get_by_text("before Stop took effect")).or_(
                    finished).first.wait_for(timeout=RUN_WAIT_MS)
            # Stopped or finished: the branch panel offers its controls once nothing runs.
            branch = page.get_by_role("button", name="Branch and run")
            branch.wait_for(timeout=RUN_WAIT_MS)
            _idle(page)
            branch.click()
            page.get_by_text("Branch made").first.wait_for(timeout=RUN_WAIT_MS)
            _idle(page)
            page.mouse.move(0, 0)
            page.wait_for_timeout(1000)
            page.screenshot(path=str(tmp_path / "app_branch.png"), full_page=True)

            # Compare: the branch is drawn next to its original, on the same world.
            page.get_by_role("link", name="Compare").click()
            page.wait_for_function(
                "() => [...document.querySelectorAll('.js-plotly-plot')].some(p => p.textContent.includes('branch at it'))",
                timeout=RUN_WAIT_MS)
            _idle(page)
            assert page.get_by_text("World: tree:b=2,d=4").count() >= 1
            page.mouse.move(0, 0)
            page.wait_for_timeout(1000)
            # Compare lists every run of the session: both live runs, the branch, the shipped ones.
            listing = page.get_by_text("Every run of this session")
            listing.wait_for(timeout=30_000)
            page.get_by_text("runs made the same 2 choices (x0 → x3)").first.wait_for(timeout=30_000)  # the tree pairs
            page.screenshot(path=str(tmp_path / "app_compare.png"), full_page=True)

            # The Tour: every stop, Next to the last (Next is then disabled), each a real event of the run.
            page.get_by_role("link", name="Tour").click()
            _idle(page)
            head = page.get_by_text(re.compile(r"^Stop 1 of \d+")).first
            head.wait_for(timeout=RUN_WAIT_MS)
            stops = int(re.search(r"of (\d+)", head.inner_text()).group(1))
            assert stops >= 6, stops
            for k in range(2, stops + 1):
                page.get_by_role("button", name="Next").click()
                page.get_by_text(re.compile(rf"^Stop {k} of {stops}")).first.wait_for(timeout=60_000)
                _idle(page)
            assert page.get_by_role("button", name="Next").is_disabled()
            page.mouse.move(0, 0)
            page.screenshot(path=str(tmp_path / "app_tour_last.png"), full_page=True)

            # Draw a world, then run HRC on it in Explore: Explore shows that world, live, and steps it.
            page.get_by_role("link", name="Draw a world").click()
            _idle(page)
            page.frame_locator("iframe").first.locator("canvas").first.wait_for(timeout=60_000)
            page.get_by_role("button", name="Run HRC on it in Explore").click()
            page.get_by_text("Made with: uploaded drawn-world.json").first.wait_for(timeout=RUN_WAIT_MS)
            _idle(page)
            page.get_by_role("button", name="Step", exact=True).click()
            page.wait_for_function(
                "() => (document.querySelector('.hrc-strip') || {}).innerText?.includes('event 1 of 1')",
                timeout=120_000)
            _idle(page)
            assert "live" in page.locator(".hrc-badge").first.inner_text()
            page.mouse.move(0, 0)
            page.wait_for_timeout(1000)
            page.screenshot(path=str(tmp_path / "app_drawn_world.png"), full_page=True)
        finally:
            browser.close()
    assert not outside, f"requests left the machine: {outside[:5]}"
    log = SERVER_LOG["path"].read_text(encoding="utf-8", errors="replace")
    assert "missing ScriptRunContext" not in log, [ln for ln in log.splitlines() if "ScriptRunContext" in ln][:3]
    assert shot.stat().st_size > 10_000
    # Keep a copy for people to look at only when asked (HRC_SCREENSHOT=path): a test run must not
    # rewrite tracked files.
    keep = os.environ.get("HRC_SCREENSHOT")
    if keep:
        Path(keep).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, keep)
        for extra in ("app_minicraft_end.png", "app_be_the_rule.png", "app_branch.png", "app_compare.png",
                      "app_tour_last.png", "app_drawn_world.png"):  # next to it
            shutil.copy(tmp_path / extra, Path(keep).with_name(Path(keep).stem + "-" + extra[len("app_"):]))
