"""The dashboard's server over real HTTP on loopback, with the real executor and the real web process.

The access rules (cross-origin writes, session token, write token, read-only),
the checked mailbox (ranges, program refusals, whole groups, atomic at one
cycle), the stop request, the shipped assets, and the scan going on when the
web process stops reading.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import re
import signal
import socket
import time

import httpx
import pytest

from rtctl.errors import ConfigError
from rtctl.profile.loader import load_profile
from rtctl.profile.schema import WebConfig
from rtctl.scan.lifecycle import State
from rtctl.web.dashboard import WebDashboard
from rtctl.web.sessions import SESSION_BURST, SESSION_RATE
from tests.hmi.harness import PROFILE, ProportionalProgram, Run, wait_for
from tests.processes import child_pid, housekeeping_pid


@pytest.fixture(scope="module")
def profile():
    return load_profile(str(PROFILE))


def _dashboard(profile, audit=None, **web) -> WebDashboard:
    return WebDashboard(WebConfig(port=0, refresh=0.02, **{"linger": 0.0, **web}), profile, "test", audit=audit)


class Page:
    """What a page of the dashboard's own origin sends."""

    def __init__(self, dashboard: WebDashboard, token: str | None = None) -> None:
        self.origin = f"http://127.0.0.1:{dashboard.port}"
        self.http = httpx.Client(base_url=self.origin, timeout=10)
        self.session = self.http.get("/api/session").json()
        self.headers = {"Origin": self.origin, "X-Rtctl-Session": self.session["session"],
                        "Content-Type": "application/json", "Sec-Fetch-Site": "same-origin"}
        if token:
            self.headers["Authorization"] = f"Bearer {token}"

    def events(self):
        """The page's event stream (a context manager of the streamed response)."""
        return self.http.stream("GET", "/api/events", params={"session": self.session["session"]})

    def post(self, path: str, body: dict, **headers) -> httpx.Response:
        merged = {k: v for k, v in {**self.headers, **headers}.items() if v is not None}
        return self.http.post(path, json=body, headers=merged)

    def close(self) -> None:
        self.http.close()


@pytest.fixture(scope="module")
def live(profile):
    dashboard = _dashboard(profile)
    with Run([dashboard], profile=profile) as run:
        page = Page(dashboard)
        wait_for(lambda: page.http.get("/api/history").json()["status"]["state"] == "active", what="active")
        yield run, dashboard, page
        page.close()


def test_a_change_is_checked_applied_at_one_cycle_and_audited(live):
    run, dashboard, page = live
    response = page.post("/api/params", {"values": {"gain": 5.0}})
    assert response.status_code == 200, response.text
    result = response.json()
    assert result["applied"] and result["changes"] == [["gain", 5.0]] and result["before"] == [2.0]
    assert run.program.values["gain"] == 5.0
    change = dashboard.applied[-1]
    assert change.cycle == result["cycle"] and change.client.startswith("127.0.0.1:")
    # the page's next update shows the new value and the change in its audit list
    wait_for(lambda: page.http.get("/api/history").json()["status"]["params"]["gain"] == 5.0, what="new gain")
    assert any("set gain=5: applied at cycle" in e["text"] for e in page.http.get("/api/history").json()["audit"])


def test_refusals_carry_their_reason_and_change_nothing(live):
    run, dashboard, page = live
    before, calls = dict(run.program.values), len(run.program.set_calls)
    cases = [
        ("gain", 60.0, "gain: 60 above the maximum 50"),                            # the map's range
        ("setpoint", 1.7, "setpoint: 1.7 above the maximum 1.5708 rad"),
        ("setpoint", 40.0, "setpoint: 40 rad is raw 40000, outside the int16 range"),  # refused, never clamped
        # a value the word cannot hold exactly is refused, never rounded
        ("setpoint", 0.0015, "setpoint: 0.0015 rad is raw 1.5, not a whole int16 word (steps of 0.001 rad): "
                             "nearest 0.001 or 0.002 rad"),
        ("locked", 1.0, "locked is not writable"),
        ("nothing", 1.0, "no holding register named 'nothing'"),
        ("P", 0.25, "group 'pid' (P, Tik, Tdk) must be written in one request"),
    ]
    for name, value, reason in cases:
        response = page.post("/api/params", {"values": {name: value}})
        assert response.status_code == 422 and reason in response.json()["refused"], (name, response.text)
    response = page.post("/api/params", {"values": {"P": 0.25, "Tik": 9000, "Tdk": 0}})
    assert response.status_code == 422 and "Tik: PID(190)" in response.json()["refused"]
    # inside the map's range, refused by the program itself (gain <= 20)
    response = page.post("/api/params", {"values": {"gain": 30.0}})
    assert response.status_code == 422 and "refused by the program" in response.json()["refused"]
    response = page.post("/api/params", {"values": {"gain": "5"}})
    assert response.status_code == 400
    assert run.program.values == before and len(run.program.set_calls) == calls
    assert any("above the maximum 50" in r.reason for r in dashboard.refused)
    for value in (0.123, 0.0):                      # raw 123, raw 0: whole words, applied
        assert page.post("/api/params", {"values": {"setpoint": value}}).status_code == 200
        assert run.program.values["setpoint"] == value


def test_a_group_applies_whole_at_one_cycle(live):
    run, dashboard, page = live
    calls = len(run.program.set_calls)
    response = page.post("/api/params", {"values": {"Tdk": 40, "P": 0.25, "Tik": 9999}})
    assert response.status_code == 200, response.text
    assert [name for name, _ in response.json()["changes"]] == \
        ["proportional_band", "integral_constant", "derivative_constant"]
    assert run.program.set_calls[calls:] == [("proportional_band", 0.25), ("integral_constant", 9999.0),
                                             ("derivative_constant", 40.0)]


def test_cross_origin_and_sessionless_writes_are_refused(live):
    run, dashboard, page = live
    before = dict(run.program.values)
    refused = [
        page.post("/api/params", {"values": {"gain": 3.0}}, Origin="http://evil.example"),
        page.post("/api/params", {"values": {"gain": 3.0}}, **{"Sec-Fetch-Site": "cross-site"}),
        page.post("/api/params", {"values": {"gain": 3.0}}, **{"X-Rtctl-Session": None}),
        page.post("/api/params", {"values": {"gain": 3.0}}, **{"X-Rtctl-Session": "made-up"}),
        page.post("/api/stop", {}, Origin="http://evil.example"),
    ]
    assert [r.status_code for r in refused] == [403] * 5
    assert "cross-origin" in refused[0].text and "session token" in refused[2].text
    # a simple form post (no preflight) is not JSON: refused
    form = page.http.post("/api/params", content="values=1", headers={
        "Origin": page.origin, "X-Rtctl-Session": page.session["session"],
        "Content-Type": "application/x-www-form-urlencoded"})
    assert form.status_code == 415
    # DNS rebinding: a page served under another host name is refused outright, reads too
    assert page.http.get("/", headers={"Host": f"evil.example:{dashboard.port}"}).status_code == 403
    assert page.http.get("/api/session", headers={"Origin": "http://evil.example"}).status_code == 403
    assert "access-control-allow-origin" not in page.http.get("/api/session").headers
    assert run.program.values == before and run.executor.state is State.ACTIVE


def test_the_page_needs_nothing_from_the_internet(live):
    run, dashboard, page = live
    response = page.http.get("/")
    assert response.status_code == 200 and "frame-ancestors 'none'" in response.headers["content-security-policy"]
    html = response.text
    assets = re.findall(r'(?:src|href)="([^"]+)"', html)
    assert {"/static/uPlot.iife.min.js", "/static/uPlot.min.css", "/static/dashboard.js", "/static/page.js",
            "/static/charts.js", "/static/status.js", "/static/params.js", "/static/liveness.js",
            "/static/alarms.js", "/static/trend.js", "/static/dashboard.css"} <= set(assets)
    for asset in assets:
        assert asset.startswith("/static/") or asset == "data:,", asset
        if asset.startswith("/static/"):
            body = page.http.get(asset)
            assert body.status_code == 200 and len(body.content) > 0
            if asset.endswith(".js") and "uPlot" not in asset:
                assert "://" not in body.text      # no absolute URL: everything from this origin
    assert "MIT" in page.http.get("/static/uPlot.LICENSE").text


def test_a_token_is_required_when_the_profile_names_one(profile):
    dashboard = _dashboard(profile, token="s3cret-token")
    with Run([dashboard], profile=profile) as run:
        page = Page(dashboard)
        assert page.session["mode"] == "token"
        wait_for(lambda: page.http.get("/api/history").json()["status"]["state"] == "active", what="active")
        assert page.post("/api/params", {"values": {"gain": 4.0}}).status_code == 401
        assert page.post("/api/params", {"values": {"gain": 4.0}}, Authorization="Bearer wrong").status_code == 401
        assert run.program.values["gain"] == 2.0
        response = page.post("/api/params", {"values": {"gain": 4.0}}, Authorization="Bearer s3cret-token")
        assert response.status_code == 200 and run.program.values["gain"] == 4.0
        page.close()


def test_read_only_refuses_every_write_and_still_serves_the_page(profile):
    dashboard = _dashboard(profile, read_only=True)
    with Run([dashboard], profile=profile) as run:
        page = Page(dashboard)
        assert page.session["mode"] == "read-only"
        assert page.http.get("/").status_code == 200
        for path, body in (("/api/params", {"values": {"gain": 4.0}}), ("/api/stop", {})):
            response = page.post(path, body)
            assert response.status_code == 403 and "read-only" in response.text
        assert run.program.values["gain"] == 2.0 and run.executor.state is State.ACTIVE
        page.close()


def test_stop_requests_a_normal_stop(profile):
    dashboard = _dashboard(profile)
    run = Run([dashboard], profile=profile)
    with run:
        page = Page(dashboard)
        wait_for(lambda: page.http.get("/api/history").json()["status"]["state"] == "active", what="active")
        assert page.post("/api/stop", {}).status_code == 200
        run.thread.join(20)
        page.close()
    assert run.executor.state is State.STOPPED
    assert run.executor.stop_reason.startswith("stop from the web dashboard (127.0.0.1:")
    assert run.executor.applied == [0.0]


def test_the_scan_goes_on_when_the_web_process_stops_reading(profile):
    dashboard = _dashboard(profile)
    with Run([dashboard], profile=profile) as run:
        os.kill(dashboard._child.process.pid, signal.SIGSTOP)
        try:
            cycle = run.executor.cycle
            # the bridge's sends fill the socket, time out, and the web process is ended; the scan never waits
            wait_for(lambda: not dashboard._child.running, timeout=60, what="the stalled web process to be ended")
            wait_for(lambda: run.executor.cycle > cycle + 200, what="cycles after it")
            assert run.executor.state is State.ACTIVE
        finally:
            if dashboard._child.running:
                os.kill(dashboard._child.process.pid, signal.SIGCONT)


def test_bad_web_sections_are_one_line_errors(profile, monkeypatch):
    with pytest.raises(ConfigError, match=r"web.signals: expected one of input:arm_angle.*found 'input:nope'"):
        with Run([_dashboard(profile, signals=("input:nope",))], profile=profile):
            pass
    monkeypatch.delenv("RTCTL_TEST_TOKEN", raising=False)
    with pytest.raises(ConfigError, match="web.token_env: expected the environment variable RTCTL_TEST_TOKEN"):
        _dashboard(profile, token_env="RTCTL_TEST_TOKEN")
    no_hmi = dataclasses.replace(profile, hmi=None)
    assert _dashboard(no_hmi).params == ()


class _FallingProgram(ProportionalProgram):
    """Faults by name after 1500 cycles (3 s), as a program does when the pendulum falls."""

    def scan(self, t, dt, image):
        self.cycles = getattr(self, "cycles", 0) + 1
        return "test: pendulum fell" if self.cycles > 1500 else super().scan(t, dt, image)


def test_a_fault_and_its_reason_reach_the_page_as_the_run_ends(profile):
    dashboard = _dashboard(profile)
    with Run([dashboard], profile=profile, program=_FallingProgram()) as run:
        page = Page(dashboard)
        with page.events() as events:
            last = None
            for line in events.iter_lines():
                if line.startswith("data: "):
                    last = json.loads(line[6:])
                    if last["type"] == "end":
                        break
        page.close()
    assert run.executor.state is State.FAULT
    assert last["type"] == "end" and last["status"]["state"] == "fault"
    assert last["status"]["fault"] == "test: pendulum fell" and last["status"]["outputs"] == {"voltage": 0.0}


def _next_event(lines) -> dict:
    """The next event of a stream's ``iter_lines()`` (kept by the caller: dropping it closes the stream)."""
    for line in lines:
        if line.startswith("data: "):
            return json.loads(line[6:])
    raise AssertionError("the stream ended without an event")


def _raw_request(port: int, head: bytes) -> bytes:
    """One HTTP/1.1 request written byte for byte (a client library refuses control characters)."""
    with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
        sock.sendall(head + b"Connection: close\r\nContent-Length: 0\r\n\r\n")
        answer = b""
        while chunk := sock.recv(65536):
            answer += chunk
    return answer


def test_control_characters_in_a_refused_request_never_reach_the_log_raw(profile):
    """S1: an Origin or Sec-Fetch-Site with ESC sequences is refused, and its audit line is escaped."""
    audit = io.StringIO()
    dashboard = _dashboard(profile, audit=audit)
    with Run([dashboard], profile=profile):
        host = f"127.0.0.1:{dashboard.port}".encode()
        hostile = b"http://x\x1b]0;pwned\x07\x1b[2J\x9b1m\trtctl run: web: stop requested"
        answer = _raw_request(dashboard.port, b"POST /api/stop HTTP/1.1\r\nHost: " + host + b"\r\nOrigin: "
                              + hostile + b"\r\n")
        assert answer.startswith(b"HTTP/1.1 403"), answer[:200]
        wait_for(lambda: "cross-origin" in audit.getvalue(), what="the refusal's audit line")
        # no session needed, any path: a hostile Sec-Fetch-Site is refused and reported the same way
        # (refusals reach the log at most twice a second: sent again until one is reported)
        for _ in range(20):
            answer = _raw_request(dashboard.port, b"POST /api/params HTTP/1.1\r\nHost: " + host
                                  + b"\r\nSec-Fetch-Site: cross\x1b[8m\r\n")
            assert answer.startswith(b"HTTP/1.1 403"), answer[:200]
            try:
                wait_for(lambda: "Sec-Fetch-Site" in audit.getvalue(), timeout=1, what="the second audit line")
                break
            except AssertionError:
                continue
        assert "Sec-Fetch-Site" in audit.getvalue()
    written = audit.getvalue()
    assert not any(c in written for c in "\x1b\x9b\x07\t"), written
    assert r"x\x1b]0;pwned\x07\x1b[2J\x9b1m\trtctl run: web: stop requested" in written
    assert r"(Sec-Fetch-Site: cross\x1b[8m)" in written
    assert all(c.isprintable() for r in dashboard.refused for c in r.reason)


def test_a_flood_of_session_requests_leaves_the_operator_writing(live):
    """S2: 300 GETs of /api/session are rate-limited; the operator's session still applies changes."""
    run, dashboard, page = live
    started = time.monotonic()
    answers = [page.http.get("/api/session") for _ in range(300)]
    elapsed = time.monotonic() - started
    limited = [a for a in answers if a.status_code == 429]
    assert all(a.status_code in (200, 429) for a in answers)
    # a burst, then the refill rate: the flood cannot churn the table
    assert 300 - len(limited) <= SESSION_BURST + SESSION_RATE * elapsed + 1
    assert "too many new sessions from 127.0.0.1" in limited[0].json()["refused"]
    assert int(limited[0].headers["retry-after"]) >= 1
    response = page.post("/api/params", {"values": {"gain": 2.5}})
    assert response.status_code == 200, response.text


def test_event_streams_are_limited_per_address_and_a_refused_page_is_told(profile):
    """S3: streams need a session, one address gets max_clients_per_address, the refused one is told why."""
    dashboard = _dashboard(profile, max_clients=3, max_clients_per_address=2)
    with Run([dashboard], profile=profile):
        pages = [Page(dashboard) for _ in range(3)]
        with pages[0].events() as first, pages[1].events() as second:
            live = [first.iter_lines(), second.iter_lines()]
            assert [_next_event(lines)["type"] for lines in live] == ["history", "history"]   # first the trend so far
            assert [_next_event(lines)["type"] for lines in live] == ["update", "update"]
            with pages[2].events() as third:
                refused = _next_event(third.iter_lines())
            assert refused["type"] == "refused" and refused["run"] == pages[2].session["run"] == dashboard.run_id
            assert "2 pages from 127.0.0.1 are live already (web.max_clients_per_address)" in refused["reason"]
            assert [_next_event(lines)["type"] for lines in live] == ["update", "update"]   # still live
        with pages[0].http.stream("GET", "/api/events") as bare:                          # no session: no slot
            assert "no valid session" in _next_event(bare.iter_lines())["reason"]
        with pages[2].events() as third:                                                 # the slots are free again
            assert _next_event(third.iter_lines())["type"] == "history"
        for page in pages:
            page.close()


def test_a_wildcard_bind_needs_web_hosts(profile):
    """S4: --web 0.0.0.0:PORT without web.hosts refuses to start, in one line; with hosts it starts."""
    with pytest.raises(ConfigError) as refused:
        _dashboard(profile, bind="0.0.0.0", token="t")
    message = str(refused.value)
    assert "\n" not in message and "web.bind: 0.0.0.0" in message and "expected web.hosts" in message
    assert message.startswith(str(profile.path))
    assert _dashboard(profile, bind="0.0.0.0", token="t", hosts=("rig-7.plant",)).params


def test_after_the_end_the_final_state_and_history_are_served_read_only(profile):
    """web.linger: a page loaded after the run's end gets its run id, final status and whole history."""
    dashboard = _dashboard(profile, linger=30.0)
    with Run([dashboard], profile=profile) as run:
        page = Page(dashboard)
        wait_for(lambda: page.http.get("/api/history").json()["status"]["state"] == "active", what="active")
        run.executor.request_stop("test: end of the run")
        wait_for(lambda: page.http.get("/api/history").json()["ended"], what="the end")
        late = Page(dashboard)                          # a reload after the end
        snapshot = late.http.get("/api/history").json()
        assert late.session["run"] == snapshot["run"] == dashboard.run_id and late.session["linger"] == 30.0
        assert snapshot["status"]["state"] == "stopped" and snapshot["status"]["stop"] == "test: end of the run"
        assert snapshot["gone"] is None and len(snapshot["samples"]["t"]) > 10
        assert snapshot["status"]["outputs"] == {"voltage": 0.0}
        with late.events() as events:
            final = _next_event(events.iter_lines())
        assert final["type"] == "end" and final["run"] == dashboard.run_id
        refused = late.post("/api/params", {"values": {"gain": 3.0}})
        assert refused.status_code == 409 and "nothing changed" in refused.json()["refused"]
        dashboard._child.kill()                         # the test need not wait out the linger
        late.close()
        page.close()


def test_a_killed_runtime_is_said_as_gone_not_shown_as_live(tmp_path):
    """The runtime SIGKILLed: the housekeeping process ends the web process's feed with why, and the web
    process tells every page the runtime is gone, and still serves the rest."""
    from tests.web.browser import DashboardRun, wait_until_served

    run = DashboardRun(tmp_path, extra=("--web-linger", "20"))
    try:
        wait_until_served(run.url + "static/dashboard.css", run.process)
        http = httpx.Client(base_url=run.url, timeout=10)
        wait_for(lambda: (http.get("/api/history").json()["status"] or {}).get("state") == "active", what="active")
        before = http.get("/api/history").json()
        web = child_pid(housekeeping_pid(run.process.pid), "rtctl.web.endpoint")
        os.kill(run.process.pid, signal.SIGKILL)
        run.process.wait(10)
        wait_for(lambda: http.get("/api/history").json()["ended"], what="the web process to see the end")
        after = http.get("/api/history").json()
        assert after["gone"] == "runtime process ended without a stop (killed)"
        assert after["run"] == before["run"] and len(after["samples"]["t"]) >= len(before["samples"]["t"])
        http.close()
        os.kill(web, signal.SIGKILL)                    # the test need not wait out the linger
    finally:
        run.close()


def test_the_trend_exports_as_csv_with_units_and_the_run_id(live):
    run, dashboard, page = live
    wait_for(lambda: len(page.http.get("/api/history").json()["samples"]["t"]) > 20, what="some history")
    response = page.http.get("/api/trend.csv")
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/csv")
    assert f'{page.session["run"]}.csv"' in response.headers["content-disposition"]
    lines = response.text.splitlines()
    assert lines[0] == f"# rtctl dashboard trend export, run {page.session['run']}"
    header = lines[3].split(",")
    assert header[0] == "t [s]" and "arm_angle [rad] (input:arm_angle)" in header
    assert "voltage [V] (output:voltage)" in header
    rows = [[float(cell) if cell else math.nan for cell in line.split(",")] for line in lines[4:]]
    assert len(rows) > 20 and all(len(row) == len(header) for row in rows)
    t0, t1 = rows[5][0], rows[15][0]
    window = page.http.get("/api/trend.csv", params={"from": t0, "to": t1}).text.splitlines()[4:]
    assert [float(line.split(",")[0]) for line in window] == [row[0] for row in rows[5:16]]
    assert page.http.get("/api/trend.csv", params={"from": "x"}).status_code == 400


def change_refuse_and_fall(page: Page, run: Run) -> None:
    """On a live ``_FallingProgram`` run: one change applied, one refused (422), then its fault and the end."""
    wait_for(lambda: page.http.get("/api/history").json()["status"]["state"] == "active", what="active")
    assert page.post("/api/params", {"values": {"gain": 3.0}}).status_code == 200
    assert page.post("/api/params", {"values": {"gain": 60.0}}).status_code == 422
    wait_for(lambda: run.executor.state is State.FAULT, what="the fault")
    wait_for(lambda: page.http.get("/api/history").json()["ended"], what="the end")


def test_a_fault_is_an_alarm_an_operator_acknowledges_and_every_event_is_logged(profile):
    """One event list: the change, the refusal, the fault (an alarm) and its audited acknowledge."""
    audit = io.StringIO()
    dashboard = _dashboard(profile, audit=audit, linger=30.0)
    with Run([dashboard], profile=profile, program=_FallingProgram()) as run:
        page = Page(dashboard)
        change_refuse_and_fall(page, run)
        events = page.http.get("/api/history").json()["events"]
        kinds = [e["kind"] for e in events]
        assert "change" in kinds and "refusal" in kinds and kinds.index("change") < kinds.index("fault")
        fault = next(e for e in events if e["kind"] == "fault")
        assert fault["severity"] == "alarm" and fault["acked"] is None and fault["text"] == "fault: test: pendulum fell"
        assert fault["cycle"] > 1000
        other = Page(dashboard)                                  # every page gets the same list, with the alarm
        assert any(e["id"] == fault["id"] and not e["acked"] for e in other.http.get("/api/history").json()["events"])
        answer = other.post("/api/ack", {"id": fault["id"]})
        assert answer.status_code == 200 and answer.json()["event"]["acked"]["by"].startswith("127.0.0.1:")
        again = page.post("/api/ack", {"id": fault["id"]})
        assert again.status_code == 409 and "acknowledged by 127.0.0.1:" in again.json()["refused"]
        assert page.post("/api/ack", {"id": "x"}).status_code == 400
        after = page.http.get("/api/history").json()["events"]
        assert next(e for e in after if e["id"] == fault["id"])["acked"] is not None
        assert any(e["kind"] == "ack" and f"alarm {fault['id']}" in e["text"] for e in after)
        assert any("acknowledge alarm" in a["text"] for a in page.http.get("/api/history").json()["audit"])
        dashboard._child.kill()
        other.close()
        page.close()
    assert re.search(r"web: alarm fault at cycle \d+ \(t=[\d.]+ s\): fault: test: pendulum fell", audit.getvalue())
