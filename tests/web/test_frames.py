"""The trend's transport: binary float64 blocks on the event stream, the history first (no hole on load).

Facts, not times (the figures are :mod:`benchmarks.bench_web_frames`'s):
a stream's first message is the history, every update's samples follow it
row for row, and the blocks decode to the values ``/api/history`` carries as
JSON; a page in a real Chromium holds exactly the server's rows over its range.
"""

from __future__ import annotations

import base64
import json
import math

import numpy as np
import pytest

from tests.hmi.harness import Run, wait_for
from tests.web.browser import run_beside
from tests.web.test_dashboard import Page, _dashboard, profile  # noqa: F401  (the fixture)

UPDATES = 5


def _rows(block: dict, width: int) -> np.ndarray:
    """A block's rows (N x width), decoded as the page decodes it: the columns' little-endian float64."""
    values = np.frombuffer(base64.b64decode(block["f64"]), dtype="<f8")
    return values.reshape(width, block["rows"]).T


def _same(binary: np.ndarray, json_rows: list) -> bool:
    """Rows equal value for value; a JSON null is a non-finite value of the block."""
    return len(binary) == len(json_rows) and all(
        (j is None and not math.isfinite(b)) or b == j for row, json_row in zip(binary, json_rows)
        for b, j in zip(row, json_row))


def _json_rows(samples: dict) -> list:
    return [list(row) for row in zip(samples["t"], *samples["values"])]


def test_a_stream_starts_with_the_history_and_its_blocks_decode_to_the_json_values(profile):  # noqa: F811
    dashboard = _dashboard(profile)
    with Run([dashboard], profile=profile):
        page = Page(dashboard)
        width = 1 + len(page.session["signals"])
        wait_for(lambda: len(page.http.get("/api/history").json()["samples"]["t"]) > 20, what="some history")
        messages = []
        with page.events() as events:
            for line in events.iter_lines():
                if line.startswith("data: "):
                    messages.append(json.loads(line[6:]))
                    if len(messages) > UPDATES:
                        break
        history = _json_rows(page.http.get("/api/history").json()["samples"])
        page.close()
    assert messages[0]["type"] == "history" and messages[0]["samples"]["rows"] > 20
    assert all(m["type"] == "update" for m in messages[1:])
    rows = np.concatenate([_rows(m["samples"], width) for m in messages])
    assert np.all(np.diff(rows[:, 0]) > 0), "a row twice or out of order"
    # every row the server kept from the first to the last streamed, none missing, the same values
    shown = [r for r in history if rows[0, 0] <= r[0] <= rows[-1, 0]]
    assert _same(rows, shown)


@pytest.fixture
def browser_run(chromium, tmp_path):
    with run_beside(chromium, tmp_path, duration=120.0) as pair:
        yield pair


def test_a_page_holds_every_row_of_the_server_from_its_first_frame_on(browser_run):
    run, driver = browser_run
    from selenium.webdriver.support.ui import WebDriverWait

    wait = WebDriverWait(driver, 30, poll_frequency=0.2)
    driver.get(run.url + "api/session")
    wait.until(lambda d: d.execute_script("return fetch('/api/history').then(r => r.json())"
                                          ".then(j => j.samples.t.length);") > 100)
    driver.get(run.url)
    wait.until(lambda d: d.execute_script("return window.rtctlTrend !== undefined && "
                                          "window.rtctlTrend.frames.length > 10;"))
    signals = len(driver.execute_script("return fetch('/api/session').then(r => r.json()).then(j => j.signals);"))
    page = driver.execute_script(f"""
      const trend = window.rtctlTrend;
      return [Array.from(trend.t()), ...Array.from({{length: {signals}}}, (_, i) => Array.from(trend.column(i),
        (v) => (Number.isFinite(v) ? v : null)))];""")
    history = _json_rows(driver.execute_script("return fetch('/api/history').then(r => r.json()).then(j => j.samples);"))
    rows = list(zip(*page))
    shown = [r for r in history if rows[0][0] <= r[0] <= rows[-1][0]]
    assert len(rows) > 100 and [list(r) for r in rows] == shown
