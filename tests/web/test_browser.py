"""The dashboard as a person uses it: a real headless Chromium on a real ``rtctl run --web``.

The run is quanser-rip's LQR at 1 kHz on the simulated plant (with the
override in ``dashboard-override.yaml``: an hmi section naming the LQR's
online parameters, the trend signals).  The test watches the trend move and
the state read "active", changes a gain and sees it applied, sees an
out-of-range value refused with its reason, applies a group, presses Stop and
sees the run end on its safe outputs (exit code 0), reloads the page after
the end and still sees how the run ended (``--web-linger``).  A second run
kills the web process and sees the page turn to "no data" with Stop disabled,
within 1 s of its last update by the page's own clock.  A third run faults (a
40 V pulse knocks the pendulum over at 6 s): the operator acknowledges the
fault's alarm after the end, sees the acknowledge in the audit, reloads and
sees the verdict, the fault and the safe outputs, downloads the trend CSV
with the page's button (units and run id in its header), and finds the fault
and its acknowledge in the run's ``--log`` and in ``rtctl report``.

``RTCTL_DASHBOARD_SCREENSHOT=docs/dashboard.png`` saves the page's screenshot
(the one in the README).
"""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from tests.processes import child_pid, housekeeping_pid
from tests.web.browser import OVERRIDE, browser_missing, run_beside, screenshot_target

pytestmark = pytest.mark.skipif(browser_missing() is not None, reason=str(browser_missing()))

#: generous: the suite runs on a shared VM beside other jobs
WAIT = 30.0


#: after the run's end the page keeps its final state this long (the test reloads it then), s
LINGER = 8.0


@pytest.fixture
def session(chromium, tmp_path):
    with run_beside(chromium, tmp_path, extra=("--web-linger", f"{LINGER:g}")) as pair:
        yield pair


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
    """The pid of the run's web process (``python -m rtctl.web.endpoint``, a child of its housekeeping process)."""
    pid = child_pid(housekeeping_pid(run.process.pid) or -1, "rtctl.web.endpoint")
    assert pid is not None, "no web process under the run's housekeeping process"
    return pid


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
        if (window.noDataAt === null && document.getElementById('state').textContent === 'no data') {
          window.noDataAt = performance.now();
          window.noDataAge = document.getElementById('age').textContent;
        }
      }).observe(document.getElementById('state'), {childList: true, characterData: true, subtree: true});""")
    killed_at = driver.execute_script("return performance.now();")
    os.kill(_web_process(run), signal.SIGKILL)
    wait.until(lambda d: _text(d, "state") == "no data", "no data after the web process was killed")
    assert "not live" in _text(driver, "reason") and "updated" in _text(driver, "age")
    assert not driver.find_element("id", "stop").is_enabled()
    assert not driver.find_element("id", "param-apply-k_pendulum").is_enabled()
    delay = driver.execute_script("return window.noDataAt;") - killed_at
    print(f"\nweb process killed -> page shows 'no data' after {delay:.0f} ms (goal: under 1000 ms)")
    # by the page's own clock: "no data" was shown within 1 s of the last update it received
    age = re.fullmatch(r"updated (\d+\.\d) s ago", driver.execute_script("return window.noDataAge;"))
    assert age and float(age[1]) <= 1.0, age
    assert run.process.poll() is None          # the run goes on without its dashboard


#: added to dashboard-override.yaml for the fault run: a 40 V pulse on the arm motor 6 s into the run knocks
#: the balancing pendulum over, the LQR's "pendulum fell" fault
FALL = """
plant:
  disturbances:
    - {kind: pulse, target: voltage, start: 6 s, amplitude: 40, width: 0.5 s}
"""
#: the fault run's linger: the operator acknowledges, reloads and downloads within it, s
FAULT_LINGER = 20.0


def test_an_operator_acknowledges_the_fault_reloads_and_exports(chromium, tmp_path):
    downloads = tmp_path / "downloads"
    downloads.mkdir()
    log = tmp_path / "run.csv"
    override = tmp_path / "fall-override.yaml"
    override.write_text(OVERRIDE.read_text() + FALL)
    with run_beside(chromium, tmp_path, extra=("--web-linger", f"{FAULT_LINGER:g}", "--log", str(log)),
                    override=override) as (run, driver):
        wait = _Wait(driver, run)
        driver.get(run.url)
        # the fault: its alarm on top with Acknowledge, the verdict line, the safe outputs
        wait.until(lambda d: _text(d, "state") == "fault", "the fault")
        wait.until(lambda d: "ended fault" in _text(d, "verdict"), "the verdict line")
        run_id = driver.execute_script("return fetch('/api/history').then(r => r.json()).then(j => j.run);")
        assert f"run {run_id} ended fault" in _text(driver, "verdict") and "pendulum fell" in _text(driver, "verdict")
        # (a loaded host may have raised an overrun alarm too: the fault's is the one acknowledged here)
        alarm = next(a for a in driver.find_elements("css selector", "#alarms .alarm")
                     if "fault: pendulum fell" in a.text)
        alarm_id = alarm.get_attribute("id")
        button = alarm.find_element("tag name", "button")
        assert button.text == "Acknowledge"
        button.click()
        wait.until(lambda d: not d.find_elements("id", alarm_id), "the alarm acknowledged")
        wait.until(lambda d: re.search(r"fault: pendulum fell.* — acknowledged by 127\.0\.0\.1:\d+",
                                       _text(d, "events")), "the acknowledge in the event list")
        wait.until(lambda d: "acknowledge alarm" in _text(d, "audit"), "the acknowledge in the audit")
        # reloaded within the linger: the verdict, the fault, the safe outputs and the last values
        driver.refresh()
        wait.until(lambda d: _text(d, "state") == "fault" and "ended fault" in _text(d, "verdict"), "the reload")
        assert "pendulum fell" in _text(driver, "reason") and "safe outputs" in _text(driver, "outputs-note")
        assert float(_text(driver, "output-voltage")) == 0.0 and _text(driver, "value-input-pendulum_angle") != "–"
        assert "acknowledged by 127.0.0.1:" in _text(driver, "events")
        # "CSV: all" downloads the trend: a comment header with the run id, then a unit for every column
        driver.execute_cdp_cmd("Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(downloads)})
        _press(wait, driver, "csv-all")
        deadline = time.monotonic() + WAIT
        while not [p for p in downloads.iterdir() if p.suffix == ".csv"] and time.monotonic() < deadline:
            time.sleep(0.1)
        exported = next(p for p in downloads.iterdir() if p.suffix == ".csv").read_text(encoding="utf-8")
        comments = [line for line in exported.splitlines() if line.startswith("#")]
        assert comments[0] == f"# rtctl dashboard trend export, run {run_id}"
        table = list(csv.reader([line for line in exported.splitlines() if not line.startswith("#")]))
        assert table[0][:2] == ["t [s]", "θ [deg] (input:pendulum_angle)"]       # the status: entry's unit
        assert table[0][2:4] == ["α [deg] (input:arm_angle)", "u [V] (output:voltage)"]
        assert len(table) > 100 and all(len(row) == 5 for row in table)
        assert 5.0 < float(table[-1][0]) < 7.0 and abs(float(table[-1][1])) > 10     # falling, near 6 s
        assert run.process.wait(WAIT + FAULT_LINGER) == 4
    # the run's log has the fault and its acknowledge; rtctl report prints both, with who and when
    report = subprocess.run([sys.executable, "-m", "rtctl", "report", str(log), "--no-plots"], capture_output=True,
                            text=True, timeout=120)
    assert report.returncode == 0, report.stderr
    assert re.search(r"cycle \d+  \S+ \S+ UTC  fault: pendulum fell.*\[alarm, acknowledged by 127\.0\.0\.1:\d+ at ",
                     report.stdout), report.stdout
    assert "log damaged" not in report.stdout
