"""The dashboard as a person uses it: a real headless Chromium on a real ``rtctl run --web``.

The run is quanser-rip's LQR at 1 kHz on the simulated plant (with the
override in ``dashboard-override.yaml``: an hmi section naming the LQR's
online parameters, the trend signals).  The test watches the trend move and
the state read "active", changes a gain and sees it applied, sees an
out-of-range value refused with its reason, applies a group, presses Stop and
sees the run end on its safe outputs (exit code 0), reloads the page after
the end and still sees how the run ended (``--web-linger``).  A second run
kills the web process and sees the page turn to "no data" with Stop disabled.

``RTCTL_DASHBOARD_SCREENSHOT=docs/dashboard.png`` saves the page's screenshot
(the one in the README).
"""

from __future__ import annotations

import json
import os
import re
import signal

import pytest

from tests.web.browser import (DashboardRun, browser_missing, profile_dir, remove, screenshot_target,
                               start_browser, wait_until_served)

pytestmark = pytest.mark.skipif(browser_missing() is not None, reason=str(browser_missing()))

#: generous: the suite runs on a shared VM beside other jobs
WAIT = 30.0


#: after the run's end the page keeps its final state this long (the test reloads it then), s
LINGER = 8.0


@pytest.fixture
def session(tmp_path):
    user_data = profile_dir()
    driver = start_browser(user_data)       # first: its start-up is the heaviest load on the machine
    run = DashboardRun(tmp_path, extra=("--web-linger", f"{LINGER:g}"))
    try:
        wait_until_served(run.url + "api/session", run.process)
        yield run, driver
    finally:
        driver.quit()
        remove(user_data)
        run.close()


def _text(driver, element_id: str) -> str:
    """The element's text as shown (read in one step: the page redraws 25 times a second)."""
    return driver.execute_script(f"return document.getElementById({element_id!r}).innerText;").strip()


class _Wait:
    """WebDriverWait that says, on a timeout, what the page and the run showed."""

    def __init__(self, driver, run) -> None:
        from selenium.webdriver.support.ui import WebDriverWait

        self.driver, self.run = driver, run
        self.wait = WebDriverWait(driver, WAIT, poll_frequency=0.1)

    def until(self, predicate, what: str = "the page") -> None:
        from selenium.common.exceptions import TimeoutException

        try:
            self.wait.until(predicate)
        except TimeoutException:
            stdout, stderr = self.run.output()
            page = self.driver.execute_script(
                "return document.body.innerText + '\\ndisabled: ' + "
                "[...document.querySelectorAll('button:disabled')].map(b => b.id).join(' ');")
            raise AssertionError(f"timed out waiting for {what}; exit code {self.run.process.poll()}\n"
                                 f"page:\n{page[:1500]}\nrun stdout:\n{stdout[-1500:]}\nrun stderr:\n{stderr[-1500:]}")


def _press(wait: _Wait, driver, element_id: str) -> None:
    """Click a button once it is enabled (the page disables Stop and Apply while its feed is stale)."""
    wait.until(lambda d: d.find_element("id", element_id).is_enabled(), f"{element_id} enabled")
    driver.find_element("id", element_id).click()


def _cycle(driver) -> int:
    return int(_text(driver, "cycle").replace(",", ""))


def _chart_pixels(driver) -> str:
    return driver.execute_script("return document.querySelector('#chart-input-pendulum_angle canvas').toDataURL();")


def test_a_technician_watches_tunes_and_stops_the_run(session):
    from selenium.webdriver.common.action_chains import ActionChains

    run, driver = session
    wait = _Wait(driver, run)
    driver.get(run.url)

    # the state reads "active" and the trend moves: the cycle counter, the latest value and the chart's pixels
    wait.until(lambda d: _text(d, "state") == "active")
    wait.until(lambda d: _text(d, "value-input-pendulum_angle") not in ("", "–"))
    cycle, pixels = _cycle(driver), _chart_pixels(driver)
    wait.until(lambda d: _cycle(d) > cycle + 500 and _chart_pixels(d) != pixels)
    # shown as the profile's status: entry says: θ from upright, in degrees, wrapped into ±180°
    angle = float(_text(driver, "value-input-pendulum_angle"))
    assert -30 < angle < 30, angle           # balancing near upright
    assert _text(driver, "label-input-pendulum_angle").startswith("θ [deg]")
    assert _text(driver, "value-trace-mode") in ("swing-up", "balance")      # a code by its name
    assert _text(driver, "label-output-voltage").startswith("u [V]")
    # the trend as CSV, as the page's "CSV: all" button downloads it: units in the header, the run id
    exported = driver.execute_script("return fetch('/api/trend.csv').then(r => r.text());").splitlines()
    run_id = driver.execute_script("return fetch('/api/history').then(r => r.json()).then(j => j.run);")
    assert exported[0].endswith(f"run {run_id}") and exported[3].startswith("t [s],θ [deg] (input:pendulum_angle)")
    assert "mode (trace:mode; 0 swing-up, 1 balance, 2 fallen)" in exported[3]
    last = exported[-1].split(",")
    assert len(last) == 5 and -30 < float(last[1]) < 30
    assert _text(driver, "stat-cycles") != "0" and "µs" in _text(driver, "stats")

    # pause holds the picture while the run goes on; a drag across a chart zooms in (and pauses);
    # a double-click goes live again
    pause = driver.find_element("id", "pause")
    pause.click()
    held, cycle = _chart_pixels(driver), _cycle(driver)
    wait.until(lambda d: _cycle(d) > cycle + 200)
    assert _chart_pixels(driver) == held and _text(driver, "pause") == "Resume"
    pause.click()
    wait.until(lambda d: _chart_pixels(d) != held)
    over = driver.find_element("css selector", "#chart-input-pendulum_angle .u-over")
    ActionChains(driver).move_to_element_with_offset(over, -over.size["width"] // 4, 0).click_and_hold() \
        .move_by_offset(over.size["width"] // 4, 0).release().perform()
    wait.until(lambda d: _text(d, "pause") == "Resume")
    zoomed, cycle = _chart_pixels(driver), _cycle(driver)
    wait.until(lambda d: _cycle(d) > cycle + 200)
    assert _chart_pixels(driver) == zoomed != held
    ActionChains(driver).double_click(over).perform()
    wait.until(lambda d: _text(d, "pause") == "Pause" and _chart_pixels(d) != zoomed)

    # change a gain: applied at a cycle boundary, and the page shows the new value
    field = driver.find_element("id", "param-input-k_pendulum")
    field.clear()
    field.send_keys("140")
    _press(wait, driver, "param-apply-k_pendulum")
    wait.until(lambda d: _text(d, "param-result-k_pendulum").startswith("applied at cycle"))
    assert "130.56 → 140" in _text(driver, "param-result-k_pendulum")
    wait.until(lambda d: _text(d, "param-value-k_pendulum") == "140")

    # an out-of-range value is refused with its reason, and changes nothing
    field.clear()
    field.send_keys("1000")
    _press(wait, driver, "param-apply-k_pendulum")
    wait.until(lambda d: _text(d, "param-result-k_pendulum").startswith("refused"))
    assert "1000 above the maximum 500" in _text(driver, "param-result-k_pendulum")
    assert _text(driver, "param-value-k_pendulum") == "140"

    # a group (k_arm, k_arm_rate) is applied together, at one cycle
    for name, value in (("k_arm", "-5"), ("k_arm_rate", "-3.5")):
        box = driver.find_element("id", f"param-input-{name}")
        box.clear()
        box.send_keys(value)
    _press(wait, driver, "group-apply-arm")
    wait.until(lambda d: _text(d, "group-result-arm").startswith("applied at cycle"))
    assert re.search(r"k_arm -6\.21 → -5, k_arm_rate -4\.22 → -3\.5", _text(driver, "group-result-arm"))
    wait.until(lambda d: "refused" in _text(d, "audit") and "applied" in _text(d, "audit"))
    # the same changes and the refusal in the run's event list
    wait.until(lambda d: "online change from 127.0.0.1" in _text(d, "events")
               and "refused (422)" in _text(d, "events"), "the event list")

    target = screenshot_target()
    if target is not None:
        wait.until(lambda d: _text(d, "param-value-k_arm") == "-5")
        driver.save_screenshot(str(target))

    # Stop: a normal stop; the page shows the safe outputs and the run exits 0
    _press(wait, driver, "stop")
    wait.until(lambda d: _text(d, "state") == "stopped")
    assert "stop from the web dashboard (127.0.0.1:" in _text(driver, "reason")
    assert float(_text(driver, "output-voltage")) == 0.0
    assert "safe outputs" in _text(driver, "outputs-note")
    wait.until(lambda d: "ended stopped" in _text(d, "verdict"), "the verdict line")
    assert _text(driver, "stop") and not driver.find_element("id", "stop").is_enabled()

    # reloaded after the end (within --web-linger): the verdict, the last values and the history, read-only
    driver.refresh()
    wait.until(lambda d: _text(d, "state") == "stopped" and "ended stopped" in _text(d, "verdict"), "the reload")
    assert run_id in _text(driver, "verdict") and "stop from the web dashboard" in _text(driver, "verdict")
    assert float(_text(driver, "output-voltage")) == 0.0 and _text(driver, "value-input-pendulum_angle") != "–"
    assert not driver.find_element("id", "stop").is_enabled()
    assert not driver.find_element("id", "param-apply-k_pendulum").is_enabled()
    assert run.process.wait(WAIT + LINGER) == 0

    stdout, stderr = run.output()
    assert "outputs left at the safe state: voltage=0" in stdout
    stats = json.loads(run.stats.read_text())
    assert stats["state"] == "stopped" and stats["stop"].startswith("stop from the web dashboard")
    assert stats["safe_outputs"] == {"voltage": 0.0} and stats["raw_written"] == [0]
    # the audit trail on the run's stderr: every change with its cycle and old -> new, the refusal with its reason
    assert re.search(r"web: change from 127\.0\.0\.1:\d+ applied at cycle \d+ .*k_pendulum 130\.56 -> 140", stderr)
    assert "k_pendulum: 1000 above the maximum 500" in stderr
    assert re.search(r"k_arm -6\.21 -> -5, k_arm_rate -4\.22 -> -3\.5", stderr)
    # the totals on stdout: the one refusal (422), no busy answer, no error
    assert "web: 2 changes applied, 1 requests refused, 0 busy answers, 0 errors (HTTP 422: 1)" in stdout.splitlines()


def _web_process(run) -> int:
    """The pid of the run's web process (``python -m rtctl.web.endpoint``, a child of ``rtctl run``)."""
    for task in os.listdir(f"/proc/{run.process.pid}/task"):
        with open(f"/proc/{run.process.pid}/task/{task}/children") as children:
            for pid in children.read().split():
                with open(f"/proc/{pid}/cmdline", "rb") as cmdline:
                    if b"rtctl.web.endpoint" in cmdline.read():
                        return int(pid)
    raise AssertionError("no web process among the run's children")


def test_a_dead_feed_never_looks_live(session):
    """The web process killed: the page says "no data" (not "active"), and Stop and Apply are disabled."""
    run, driver = session
    wait = _Wait(driver, run)
    driver.get(run.url)
    wait.until(lambda d: _text(d, "state") == "active" and driver.find_element("id", "stop").is_enabled())
    wait.until(lambda d: _text(d, "age").startswith("updated"))
    # measured, not asserted: the gaps between drawn frames and the main thread's long tasks over 3 s
    figures = driver.execute_async_script("""
      const done = arguments[arguments.length - 1];
      const frames = [], long = [];
      const observer = new PerformanceObserver((list) => { for (const e of list.getEntries()) long.push(e.duration); });
      try { observer.observe({type: "longtask", buffered: false}); } catch (error) { /* not supported */ }
      const started = performance.now();
      const tick = (now) => {
        frames.push(now);
        if (now - started < 3000) requestAnimationFrame(tick);
        else {
          observer.disconnect();
          const gaps = frames.slice(1).map((t, i) => t - frames[i]).sort((a, b) => a - b);
          done({p95: gaps[Math.floor(0.95 * (gaps.length - 1))], frames: frames.length,
                long: long.reduce((a, b) => a + b, 0) / (now - started)});
        }
      };
      requestAnimationFrame(tick);""")
    print(f"\none page, 3 s: {figures['frames']} animation frames, p95 frame gap {figures['p95']:.0f} ms, "
          f"long tasks {100 * figures['long']:.0f} % of the main thread (goal: p95 < 60 ms, < 10 %)")
    driver.execute_script("""
      window.noDataAt = null;
      new MutationObserver(() => {
        if (window.noDataAt === null && document.getElementById('state').textContent === 'no data')
          window.noDataAt = performance.now();
      }).observe(document.getElementById('state'), {childList: true, characterData: true, subtree: true});""")
    killed_at = driver.execute_script("return performance.now();")
    os.kill(_web_process(run), signal.SIGKILL)
    wait.until(lambda d: _text(d, "state") == "no data", "no data after the web process was killed")
    assert "not live" in _text(driver, "reason") and "updated" in _text(driver, "age")
    assert not driver.find_element("id", "stop").is_enabled()
    assert not driver.find_element("id", "param-apply-k_pendulum").is_enabled()
    delay = driver.execute_script("return window.noDataAt;") - killed_at
    print(f"\nweb process killed -> page shows 'no data' after {delay:.0f} ms (goal: under 1000 ms)")
    assert run.process.poll() is None          # the run goes on without its dashboard
