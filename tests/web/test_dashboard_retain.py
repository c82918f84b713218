"""A change made on the dashboard is in the retain file by the time the page gets its answer."""

from __future__ import annotations

from rtctl.profile.loader import load_profile
from rtctl.profile.schema import WebConfig
from rtctl.retain.file import read_record
from rtctl.retain.store import RetainStore
from rtctl.web.dashboard import WebDashboard
from tests.hmi.harness import PROFILE, ProportionalProgram, Run, wait_for
from tests.web.test_dashboard import Page


def test_a_dashboard_change_is_written_before_it_is_answered(tmp_path, monkeypatch):
    monkeypatch.setenv("RTCTL_STATE_DIR", str(tmp_path))
    profile = load_profile(str(PROFILE), {"retain": {"names": ["gain", "setpoint"]}})
    program = ProportionalProgram()
    lines: list[str] = []
    store = RetainStore(profile, "hold", program, say=lines.append)
    dashboard = WebDashboard(WebConfig(port=0, refresh=0.02), profile, "hold")
    with Run([dashboard], profile=profile, program=program) as run:
        store.attach(run.executor)
        page = Page(dashboard)
        try:
            wait_for(lambda: page.http.get("/api/history").json()["status"]["state"] == "active", what="active")
            response = page.post("/api/params", {"values": {"gain": 5.0}})
            assert response.status_code == 200 and response.json()["applied"], response.text
            record = read_record(store.path)              # already on disk when the page was answered
        finally:
            page.close()
    assert record["values"] == {"gain": 5.0, "setpoint": 0.0} and record["cycle"] == response.json()["cycle"]
    assert lines == [f"retain: wrote 2 values to {store.path} (online change, cycle {record['cycle']})"]
