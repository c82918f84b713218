"""Issue 24: malformed bodies and URL queries are refused with 400/413 and a reason, never 500; every answer counted.

Over real HTTP on loopback against the real executor and web process
(:mod:`tests.web.live`), whose stderr must stay free of tracebacks.
"""

from __future__ import annotations

import asyncio
import json
import threading

import httpx
import pytest

from rtctl.profile.schema import WebConfig
from rtctl.web.answers import AnswerTally, answer_class
from rtctl.web.app import build_app
from rtctl.web.feed import ROW_HEAD
from rtctl.web.hub import Hub
from rtctl.web.inputs import MAX_BODY
from rtctl.web.security import AccessPolicy
from tests.hmi.harness import wait_for
from tests.web import live
from tests.web.browser import DashboardRun, wait_until_served
from tests.web.test_dashboard import Page

VALUES = '{"values": {"gain": %s}}'
#: (path, body, status, a part of the reason)
BODIES = [
    ("/api/params", VALUES % ("9" * 400), 400, "(400 characters) in the body: beyond ±2**53"),
    ("/api/params", VALUES % ("9" * 4000), 400, "(4000 characters) in the body: beyond ±2**53"),
    ("/api/params", VALUES % ("9" * 5000), 413, f"body over {MAX_BODY} bytes"),       # past int()'s 4300 digits
    ("/api/params", VALUES % (2 ** 53 + 1), 400, "beyond ±2**53"),
    ("/api/ack", '{"id": %s}' % ("9" * 400), 400, "beyond ±2**53"),
    ("/api/params", VALUES % "1e400", 400, "number '1e400' in the body overflows a float64"),
    ("/api/params", VALUES % ("1" * 400 + ".5"), 400, "overflows a float64"),
    ("/api/params", VALUES % "NaN", 400, "NaN in the body is not JSON"),
    ("/api/params", VALUES % "Infinity", 400, "Infinity in the body is not JSON"),
    ("/api/ack", '{"id": -Infinity}', 400, "-Infinity in the body is not JSON"),
    ("/api/params", "[" * 1300 + "]" * 1300, 400, "body nested 1300 levels deep: a write takes at most 8"),
    ("/api/params", "[" * 2000 + "]" * 2000, 400, "body nested 2000 levels deep"),
    ("/api/ack", '{"id": ' + '{"a":' * 600 + "1" + "}" * 601, 400, "body nested 601 levels deep"),
    ("/api/params", '{"values": {"gain": 3}, "pad": "%s"}' % ("x" * 70_000), 413, f"body over {MAX_BODY} bytes"),
    ("/api/params", b'{"values": {"ga\xffin": 3}}', 400, "body is not UTF-8: byte 0xff at offset 15"),
    ("/api/params", '{"values": {"gain": 3}}'.encode("utf-16"), 400, "body is not UTF-8: byte 0xff at offset 0"),
    ("/api/params", "", 400, "empty body: expected a JSON object"),
    ("/api/params", '{"values": {"gain": 3}', 400, "body is not JSON: Expecting ',' delimiter at line 1 column 23"),
    ("/api/params", "[1]", 400, "expected a JSON object, found an array"),
    ("/api/params", '"gain"', 400, "expected a JSON object, found a string"),
    ("/api/params", "5", 400, "expected a JSON object, found a number"),
    ("/api/ack", "null", 400, "expected a JSON object, found null"),
    ("/api/params", '{"values": {"gain": 3}, "extra": 1}', 400,
     "unknown key 'extra' in the body: this write takes \"values\""),
    ("/api/stop", '{"now": true}', 400, "unknown key 'now' in the body: this write takes none"),
    ("/api/params", '{"values": {"gain": 3, "gain": 60}}', 400, "key 'gain' given twice in one object"),
    ("/api/params", '{}', 400, 'expected {"values": {"NAME": number, ...}}, found no "values"'),
    ("/api/params", '{"values": []}', 400, "found an array"),
    ("/api/params", '{"values": {"gain": "5"}}', 400, "values: 'gain': expected a number, found a string"),
    ("/api/params", '{"values": {"gain": true}}', 400, "values: 'gain': expected a number, found true"),
    ("/api/params", '{"values": {"gain": null}}', 400, "values: 'gain': expected a number, found null"),
    ("/api/ack", '{"id": 1.5}', 400, 'expected {"id": ALARM} (an integer), found a number'),
    ("/api/ack", '{"id": "1"}', 400, "found a string"),
    ("/api/ack", '{}', 400, "found no id"),
]


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    stderr = tmp_path_factory.mktemp("web") / "web.err"
    with live.serving(stderr) as (run, dashboard, page):
        yield run, dashboard, page, stderr


@pytest.mark.parametrize("path, body, status, reason", BODIES, ids=range(len(BODIES)))
def test_a_malformed_body_is_refused_with_its_reason_and_changes_nothing(served, path, body, status, reason):
    run, dashboard, page, stderr = served
    before, calls = dict(run.program.values), len(run.program.set_calls)
    response = page.http.post(path, content=body, headers=page.headers)
    assert response.status_code == status and reason in response.json()["refused"], response.text[:300]
    assert response.json()["status"] == status
    assert run.program.values == before and len(run.program.set_calls) == calls
    assert run.executor.state.value == "active"        # a stop with a bad body is no stop
    assert not live.tracebacks(stderr)


#: (method, path, query, a part of the reason); every /api path checks its query
QUERIES = [
    ("GET", "/api/trend.csv", "from=bad&from=1", "query key 'from' given twice"),
    ("GET", "/api/trend.csv", "to=1&to=2", "query key 'to' given twice"),
    ("GET", "/api/trend.csv", "from=", "query key 'from' has no value"),
    ("GET", "/api/trend.csv", "to", "query key 'to' has no value"),
    ("GET", "/api/trend.csv", "form=1", "unknown query key 'form': /api/trend.csv takes ?from=, ?to="),
    ("GET", "/api/trend.csv", "from=nan", "?from='nan': expected seconds of scan time, a finite number"),
    ("GET", "/api/trend.csv", "to=1e400", "?to='1e400': expected seconds of scan time"),
    ("GET", "/api/trend.csv", "from=5&to=1", "?from=5 is after ?to=1"),
    ("GET", "/api/history", "x=1", "unknown query key 'x': /api/history takes no query"),
    ("GET", "/api/session", "=1", "unknown query key ''"),
    ("GET", "/api/events", "session=&session=x", "query key 'session' has no value"),
    ("GET", "/api/events", "session=a&session=b", "query key 'session' given twice"),
    ("GET", "/api/events", "page=1", "unknown query key 'page': /api/events takes ?session="),
    ("POST", "/api/params", "gain=60", "unknown query key 'gain': /api/params takes no query"),
    ("POST", "/api/stop", "now", "unknown query key 'now'"),
    ("POST", "/api/ack", "id=1&id=2", "unknown query key 'id'"),
]
GOOD_BODIES = {"/api/params": {"values": {"gain": 2.0}}, "/api/stop": {}, "/api/ack": {"id": 1}}


@pytest.mark.parametrize("method, path, query, reason", QUERIES, ids=range(len(QUERIES)))
def test_a_duplicate_empty_or_unknown_query_key_is_refused_by_name(served, method, path, query, reason):
    run, dashboard, page, stderr = served
    if method == "GET":
        response = page.http.get(f"{path}?{query}")
    else:
        response = page.http.post(f"{path}?{query}", json=GOOD_BODIES[path], headers=page.headers)
    assert response.status_code == 400 and reason in response.json()["refused"], response.text[:300]
    assert run.executor.state.value == "active"
    assert not live.tracebacks(stderr)


def test_every_refusal_busy_answer_and_error_is_counted(tmp_path):
    """The brief's undercount: refusals reached the count at most twice a second, busy answers never.

    A dashboard of its own: its count starts at zero, so it must equal what this client was answered.
    """
    with live.serving(tmp_path / "web.err") as (run, dashboard, page):
        statuses = [page.http.post("/api/params", content=body, headers=page.headers).status_code
                    for _, body, _, _ in BODIES[:10]]
        statuses += [page.post("/api/params", {"values": {"gain": 60.0}}).status_code,     # 422: the map's range
                     page.post("/api/params", {"values": {"gain": 3.0}}, Origin="http://evil.example").status_code,
                     page.http.get("/api/nothing").status_code, page.http.get("/api/params").status_code,
                     page.http.get("/api/history?x=1").status_code]
        statuses += [page.http.get("/api/session").status_code for _ in range(30)]         # 429 past the burst
        statuses += _at_once(page, 12)                                                    # 503 past 4 waiting
        with page.http.stream("GET", "/api/events", params={"session": "made-up"}) as stream:
            assert '"type": "refused"' in stream.read().decode()                          # no slot: busy
        seen = {kind: sum(answer_class(s) == kind for s in statuses) for kind in ("refused", "busy", "errors")}
        seen["busy"] += 1
        assert seen["refused"] == 15 and seen["busy"] >= 10, statuses

        def counted() -> dict:
            return {kind: dashboard.answers()[kind] for kind in seen}
        wait_for(lambda: counted() == seen, timeout=10, what=f"the runtime's count to reach {seen}")
        by_status = {str(s): statuses.count(s) for s in sorted(set(statuses)) if s >= 400}
        assert dashboard.answers()["by_status"] == by_status and dashboard.answers()["streams_refused"] == 1
        assert not live.tracebacks(tmp_path / "web.err")


def test_an_error_of_the_app_is_counted_apart_and_sent_to_the_runtime():
    """A 500 (the dashboard's own failure, e.g. a bug) is an error, not a refusal; the runtime is told."""
    sent = []
    config = WebConfig(port=8080)
    hub = Hub({"config": config, "signals": [], "columns": list(ROW_HEAD), "period": 0.001, "registers": (),
               "run": "r"}, sent.append)

    def broken():
        raise RuntimeError("a bug")
    hub.snapshot = broken
    transport = httpx.ASGITransport(build_app(hub, AccessPolicy("127.0.0.1", 8080)), raise_app_exceptions=False)

    async def get(path: str) -> int:
        async with httpx.AsyncClient(transport=transport, base_url="http://127.0.0.1:8080") as client:
            return (await client.get(path)).status_code
    assert asyncio.run(get("/api/history")) == 500
    assert asyncio.run(get("/api/history?x=1")) == 400
    hub.on_message(("status", {"state": "active"}))
    assert sent[-1] == ("answers", {"refused": 1, "busy": 0, "errors": 1, "by_status": {"400": 1, "500": 1},
                                    "streams_refused": 0})


def test_answers_are_classed_by_status():
    tally = AnswerTally()
    for status in (200, 304, 400, 404, 409, 413, 422, 429, 500, 502, 503):
        tally.answered(status)
    tally.stream_refused()
    figures = tally.figures()
    assert (figures["refused"], figures["busy"], figures["errors"]) == (5, 3, 2)
    assert json.dumps(figures)          # as --stats-json writes it


def _at_once(page, n: int) -> list[int]:
    """``n`` changes sent at the same moment from threads; their statuses."""
    statuses: list[int] = []
    start = threading.Barrier(n)

    def send(value: float) -> None:
        start.wait()
        statuses.append(page.post("/api/params", {"values": {"gain": value}}).status_code)
    threads = [threading.Thread(target=send, args=(2.0 + i / 100,)) for i in range(n)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(30)
    return statuses


def test_the_run_says_every_refusal_busy_answer_and_error_on_stdout_and_in_stats_json(tmp_path):
    """``rtctl run --web``: the summary line and ``--stats-json`` hold the three counts apart, and by status."""
    run = DashboardRun(tmp_path, duration=120.0, extra=("--web-linger", "0"))
    try:
        wait_until_served(run.url, run.process)
        page = Page(run)
        statuses = [page.http.post("/api/params", content=body, headers=page.headers).status_code
                    for _, body, _, _ in BODIES[:6]]
        statuses += [page.http.get("/api/history?x=1").status_code]
        statuses += [page.http.get("/api/session").status_code for _ in range(20)]
        statuses.append(page.post("/api/stop", {}).status_code)
        page.close()
        assert run.process.wait(60) == 0
        stdout, stderr = run.output()
    finally:
        run.close()
    refused = sum(answer_class(s) == "refused" for s in statuses)
    busy = statuses.count(429)
    assert refused == 7 and busy >= 5 and statuses[-1] == 200, statuses
    line = (f"web: 0 changes applied, {refused} requests refused, {busy} busy answers, 0 errors "
            f"(HTTP 400: {refused - 1}, 413: 1, 429: {busy})")
    assert line in stdout.splitlines(), stdout
    web = json.loads(run.stats.read_text())["web"]
    assert web == {"changes": 0, "refused": refused, "busy": busy, "errors": 0,
                   "by_status": {"400": refused - 1, "413": 1, "429": busy}, "streams_refused": 0}
    assert "Traceback" not in stderr
